//! The soak run behind `cargo run --release --bin soak` (docs/hardening.md): the drive and the
//! plant in closed loop for N samples with a repeating speed and load profile ([`profile`]).
//! Checks at every sample: every output and state finite, the estimated and the true angle
//! wrapped to [0, 2π), the PI integrators bounded, the sample counter exact; and the resident
//! memory before, half-way and after ([`resident_kib`]), for the caller to judge.

use crate::numeric::{Drive, DriveInputs, DriveParams, Plant, PlantParams};
use std::f64::consts::TAU;
use std::time::Instant;

/// Resident memory of this process (KiB, from /proc/self/statm; 0 where there is none).
pub fn resident_kib() -> u64 {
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
pub fn profile(t: f64) -> (f64, f64) {
    let rpm = 2.0 * std::f64::consts::PI / 60.0;
    let c = t % 2.0;
    match c {
        x if x < 0.5 => (1000.0 * rpm, if x > 0.3 { 0.5 } else { 0.0 }),
        x if x < 1.0 => (-800.0 * rpm, 0.2),
        x if x < 1.6 => (1500.0 * rpm, if x > 1.3 { 1.0 } else { 0.0 }),
        _ => (300.0 * rpm, 0.0),
    }
}

/// What a soak run that passed every per-sample check measured.
#[derive(Clone, Copy, Debug)]
pub struct SoakReport {
    pub samples: u64,
    /// The sample period (s).
    pub t_s: f64,
    /// Wall-clock time of the loop (s).
    pub secs: f64,
    /// The drive's own sample counter at the end.
    pub counted: u64,
    /// Largest |i_α|, |i_β| (A) and the bound it was held to.
    pub max_i: f64,
    pub i_bound: f64,
    /// Largest |integral| of the speed PI and of the current PIs.
    pub max_speed_int: f64,
    pub max_cur_int: f64,
    /// Resident memory at the start, half-way and at the end (KiB).
    pub mem0: u64,
    pub mem_mid: u64,
    pub mem1: u64,
}

/// The first sample that failed a check, and why.
#[derive(Clone, Debug)]
pub struct SoakFailure {
    pub sample: u64,
    pub why: String,
}

/// Run `n` samples at the default parameters; stops at the first failed check.
pub fn run(n: u64) -> Result<SoakReport, SoakFailure> {
    let fail = |k: u64, why: String| SoakFailure { sample: k, why };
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
            Err(e) => return Err(fail(k, format!("drive refused a sample: {e}"))),
        };
        plant.step(out.u_abc, load, t_s);
        let st = drive.state();
        if st.k != k + 1 {
            return Err(fail(k, format!("sample counter {} != {}", st.k, k + 1)));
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
            return Err(fail(k, "a non-finite output or state".into()));
        }
        let th = out.theta_est;
        let tp = plant.theta_e();
        if !((0.0..TAU).contains(&th) && (0.0..TAU).contains(&tp)) {
            return Err(fail(
                k,
                format!("angle not wrapped: theta_est {th}, theta_e {tp}"),
            ));
        }
        max_speed_int = max_speed_int.max(st.speed_pi.integral.abs());
        max_cur_int = max_cur_int
            .max(st.current_pi.integral.d.abs())
            .max(st.current_pi.integral.q.abs());
        max_i = max_i.max(ps.i_ab.alpha.abs()).max(ps.i_ab.beta.abs());
        if max_i > i_bound || !max_speed_int.is_finite() || max_cur_int > 1e6 {
            return Err(fail(
                k,
                format!("unbounded: |i| {max_i}, speed-PI integral {max_speed_int}, current-PI integral {max_cur_int}"),
            ));
        }
        if k == n / 2 {
            mem_mid = resident_kib();
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    let mem1 = resident_kib();
    Ok(SoakReport {
        samples: n,
        t_s,
        secs,
        counted: drive.samples(),
        max_i,
        i_bound,
        max_speed_int,
        max_cur_int,
        mem0,
        mem_mid,
        mem1,
    })
}
