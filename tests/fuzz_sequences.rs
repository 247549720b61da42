//! The libFuzzer target's call-sequence interpreter (`fuzz/interp.rs`) as a plain test, for
//! machines without cargo-fuzz: seeded pseudo-random byte strings, the committed corpus
//! (`fuzz/corpus/fmi_calls/`) are each run as a
//! sequence of FMI calls on controller and plant instances with the invariants checked.
//!
//! `FUZZ_SEQUENCES=N` sets the number of random sequences (default 3000); `FUZZ_REPLAY=FILE`
//! runs one input (with `FUZZ_LOG=1`: every call and logged message printed).

include!("../fuzz/interp.rs");

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

fn files(dir: &str) -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn seeded_random_call_sequences() {
    if let Some(f) = std::env::var_os("FUZZ_REPLAY") {
        run(&std::fs::read(f).expect("FUZZ_REPLAY file"));
        return;
    }
    let n: u64 = std::env::var("FUZZ_SEQUENCES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000);
    let mut rng = Rng(0x1f5a_0c0f_fee5_eed5);
    let mut buf = Vec::new();
    for _ in 0..n {
        let len = (rng.next() % 384) as usize;
        buf.clear();
        buf.extend((0..len).map(|_| rng.next() as u8));
        run(&buf);
    }
}

#[test]
fn committed_corpus() {
    let mut count = 0;
    for f in files("fuzz/corpus/fmi_calls") {
        let data = std::fs::read(&f).unwrap();
        let r = std::panic::catch_unwind(|| run(&data));
        assert!(r.is_ok(), "{} fails", f.display());
        count += 1;
    }
    assert!(count > 0, "no corpus found");
}

/// Inputs the fuzzer found: (1) fmi2OK with a NaN output (a denormal or absurd u_dc/current made
/// 1/u_dc or the Clarke sum overflow), fixed by the physical input ranges of the table and a
/// DC-link floor in the modulator; (2) an intact FMU state saved before initialization, with
/// parameters not yet coherent, refused by fmi2DeSerializeFMUstate, fixed by checking coherence
/// only for states after initialization. Each must now pass every invariant.
#[test]
fn fuzzer_findings_stay_fixed() {
    let mut count = 0;
    for f in files("fuzz/regressions") {
        let data = std::fs::read(&f).unwrap();
        let r = std::panic::catch_unwind(|| run(&data));
        assert!(r.is_ok(), "{} fails again", f.display());
        count += 1;
    }
    assert!(count >= 28, "regression inputs missing");
}
