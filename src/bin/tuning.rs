//! Tuning study of the values the paper does not give (docs/tuning.md): sweeps of the boundary
//! layer Δ, the PLL bandwidth λ0, the PLL error shaping, the reading of the speed PI and the
//! back-EMF feed-forward over S1–S3 at T_s = 1 µs (paper profile), IFSMO beside FSMO, and a sweep
//! of the digital-10k profile (S7a/S7b). Prints markdown tables.
//!
//! ```text
//! cargo run --release --bin tuning            # everything (≈ 1 min on 2 cores)
//! cargo run --release --bin tuning -- grid pi # only some sections: grid shaping pi kp digital
//! ```
//!
//! Every run uses the current defaults of `DriveParams` except what the row changes.

use ifsmo_fmu::sim::tuning_study;
use std::io::Write;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let want = |s: &str| args.is_empty() || args.iter().any(|a| a == s || a == "all");
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(2);
    let mut out = std::io::stdout().lock();
    tuning_study::run(&mut out, want, threads).expect("write to stdout");
    out.flush().expect("write to stdout");
}
