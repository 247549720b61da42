//! libFuzzer target: the input bytes are a sequence of FMI calls with arguments on controller
//! and plant instances through the glue functions; see `../interp.rs` for the invariants.
#![no_main]

use libfuzzer_sys::fuzz_target;

include!("../interp.rs");

fuzz_target!(|data: &[u8]| {
    run(data);
});
