//! Soak run (issue 6): the drive and the plant in closed loop for N samples (default 10^8, i.e.
//! 100 s at T_s = 1 µs) with a repeating speed and load profile. Checks at every sample: every
//! output and state finite, the estimated and the true angle wrapped to [0, 2π), the PI
//! integrators bounded, the sample counter exact; and resident memory flat
//! (/proc/self/statm before and after). Exits non-zero on the first violation.
//!
//!     cargo run --release --bin soak [-- SAMPLES]

use ifsmo_fmu::sim::soak;

fn main() {
    let n: u64 = std::env::args()
        .nth(1)
        .map(|s| s.replace('_', "").parse().expect("SAMPLES: an integer"))
        .unwrap_or(100_000_000);
    let r = match soak::run(n) {
        Ok(r) => r,
        Err(f) => {
            eprintln!("soak FAILED at sample {}: {}", f.sample, f.why);
            std::process::exit(1);
        }
    };
    let (secs, i_bound) = (r.secs, r.i_bound);
    let (max_i, max_speed_int, max_cur_int) = (r.max_i, r.max_speed_int, r.max_cur_int);
    let (mem0, mem_mid, mem1) = (r.mem0, r.mem_mid, r.mem1);
    println!(
        "soak: {n} samples ({:.1} s simulated) in {secs:.1} s ({:.0} ns/sample); sample counter {} exact",
        n as f64 * r.t_s,
        secs * 1e9 / n as f64,
        r.counted
    );
    println!(
        "  max |i| {max_i:.3} A (bound {i_bound} A), max |speed-PI integral| {max_speed_int:.4}, max |current-PI integral| {max_cur_int:.4}"
    );
    println!(
        "  resident memory: {mem0} KiB at start, {mem_mid} KiB half-way, {mem1} KiB at the end"
    );
    if mem_mid > 0 && mem1 > mem_mid + 64 {
        eprintln!("soak FAILED: resident memory grew from {mem_mid} to {mem1} KiB");
        std::process::exit(1);
    }
    println!("soak passed");
}
