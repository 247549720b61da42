//! Soak run (issue 6): the drive and the plant in closed loop for N samples (default 10^8, i.e.
//! 100 s at T_s = 1 µs) with a repeating speed and load profile. Checks at every sample: every
//! output and state finite, the estimated and the true angle wrapped to [0, 2π), the PI
//! integrators bounded, the sample counter exact; and resident memory flat
//! (/proc/self/statm before and after). Exits non-zero on the first violation.
//!
//!     cargo run --release --bin soak [-- SAMPLES]

use ifsmo_fmu::numeric::{Drive, DriveInputs, DriveParams, Plant, PlantParams};
use std::f64::consts::TAU;
use std::time::Instant;

fn resident_kib() -> u64 {
    let s = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: u64 = s
        .split_whitespace()
        .nth(1)
        .and_then(|x| x.parse().ok())
        .unwrap_or(0);
    pages * 4
}

/// Speed reference (rad/s, mechanical) and load torque (N·m) at time t: a 2 s cycle of start,
/// steady 1000 r/min with a load step, a reversal to -800 r/min, 1500 r/min, stop.
fn profile(t: f64) -> (f64, f64) {
    let rpm = 2.0 * std::f64::consts::PI / 60.0;
    let c = t % 2.0;
    match c {
        x if x < 0.5 => (1000.0 * rpm, if x > 0.3 { 0.5 } else { 0.0 }),
        x if x < 1.0 => (-800.0 * rpm, 0.2),
        x if x < 1.6 => (1500.0 * rpm, if x > 1.3 { 1.0 } else { 0.0 }),
        _ => (300.0 * rpm, 0.0),
    }
}

fn main() {
    let n: u64 = std::env::args()
        .nth(1)
        .map(|s| s.replace('_', "").parse().expect("SAMPLES: an integer"))
        .unwrap_or(100_000_000);
    let params = DriveParams::default();
    let t_s = params.control.t_s;
    let i_bound = params.speed.i_max * 10.0;
    let mut drive = Drive::new(params).expect("default parameters");
    let mut plant = Plant::new(PlantParams::default()).expect("default plant");
    let mem0 = resident_kib();
    let t0 = Instant::now();
    let mut max_speed_int = 0.0f64;
    let mut max_cur_int = 0.0f64;
    let mut max_i = 0.0f64;
    let mut mem_mid = 0;
    for k in 0..n {
        let t = k as f64 * t_s;
        let (speed_ref, load) = profile(t);
        let inp = DriveInputs {
            i_abc: plant.i_abc(),
            u_dc: 300.0,
            speed_ref,
            enable: true,
        };
        let out = match drive.step(&inp) {
            Ok(o) => *o,
            Err(e) => fail(k, &format!("drive refused a sample: {e}")),
        };
        plant.step(out.u_abc, load, t_s);
        let st = drive.state();
        if st.k != k + 1 {
            fail(k, &format!("sample counter {} != {}", st.k, k + 1));
        }
        let ps = plant.state();
        let finite = out.u_abc.iter().all(|x| x.is_finite())
            && out.omega_est.is_finite()
            && out.e_ab_est.alpha.is_finite()
            && out.e_ab_est.beta.is_finite()
            && ps.i_ab.alpha.is_finite()
            && ps.i_ab.beta.is_finite()
            && ps.omega_m.is_finite();
        if !finite {
            fail(k, "a non-finite output or state");
        }
        let th = out.theta_est;
        let tp = plant.theta_e();
        if !((0.0..TAU).contains(&th) && (0.0..TAU).contains(&tp)) {
            fail(
                k,
                &format!("angle not wrapped: theta_est {th}, theta_e {tp}"),
            );
        }
        max_speed_int = max_speed_int.max(st.speed_pi.integral.abs());
        max_cur_int = max_cur_int
            .max(st.current_pi.integral.d.abs())
            .max(st.current_pi.integral.q.abs());
        max_i = max_i.max(ps.i_ab.alpha.abs()).max(ps.i_ab.beta.abs());
        if max_i > i_bound || !max_speed_int.is_finite() || max_cur_int > 1e6 {
            fail(
                k,
                &format!("unbounded: |i| {max_i}, speed-PI integral {max_speed_int}, current-PI integral {max_cur_int}"),
            );
        }
        if k == n / 2 {
            mem_mid = resident_kib();
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    let mem1 = resident_kib();
    println!(
        "soak: {n} samples ({:.1} s simulated) in {secs:.1} s ({:.0} ns/sample); sample counter {} exact",
        n as f64 * t_s,
        secs * 1e9 / n as f64,
        drive.samples()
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

fn fail(k: u64, why: &str) -> ! {
    eprintln!("soak FAILED at sample {k}: {why}");
    std::process::exit(1);
}
