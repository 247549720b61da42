//! Table 3 with the `table3` profile (docs/speed-observer.md): the paper's motor and scenarios
//! S1–S5, ideal inverter, T_s = 1 µs, through the in-process closed loop (bit-identical to the
//! FMU co-simulation, `sim`). Bounds are the paper's (Table 3) and the issue's.
//!
//! `cargo test --release --test table3 -- --nocapture` prints every figure.

use ifsmo_fmu::core::{DriveParams, ObserverKind, TuningMode};
use ifsmo_fmu::model::table3::table3;
use ifsmo_fmu::sim::zoo::longest_false_lock;
use ifsmo_fmu::sim::{self, Metrics, Scenario};

fn scenario(name: &str, drive: DriveParams) -> Scenario {
    let mut sc = Scenario::named(name, ObserverKind::Ifsmo).expect("known scenario");
    sc.drive = drive;
    sc
}

/// Metrics and the longest false lock (|θ̂ − θ| > 0.3 rad with the flag set, s).
fn run(sc: &Scenario) -> (Metrics, f64) {
    let tr = sim::run(sc).expect("valid parameters");
    let m = Metrics::compute(sc, &tr);
    assert!(m.finite, "{}: non-finite values", sc.name);
    let fl = longest_false_lock(&tr, 0.3, sc.drive.control.t_s);
    (m, fl)
}

fn print(tag: &str, m: &Metrics) {
    for s in &m.segments {
        eprintln!(
            "{tag:<14} n*={:>6.0} conv={:>7} ms fluct={:.4} err_tr={:.3} err_st={:.4} angle_max={:.5} drop={:.2} over={:.2} locked={:.2}",
            s.n_ref,
            s.convergence.map_or("never".into(), |c| format!("{:.3}", c * 1e3)),
            s.fluctuation,
            s.max_speed_err_transient,
            s.max_speed_err_steady,
            s.angle_err_max,
            s.max_drop,
            s.overshoot,
            s.locked_fraction
        );
    }
}

#[test]
#[ignore = "prints the figures of every design on S1-S5"]
fn print_all() {
    let mut auto = DriveParams::default();
    auto.tuning.mode = TuningMode::Auto;
    auto.motor.j = 0.0015;
    for name in ["S1", "S2", "S3", "S4", "S5"] {
        for (tag, d) in [("paper", DriveParams::default()), ("auto", auto), ("table3", table3())] {
            let (m, fl) = run(&scenario(name, d));
            print(&format!("{name} {tag}"), &m);
            eprintln!("   false lock {:.2} ms", fl * 1e3);
        }
    }
}

#[test]
#[ignore = "prints a trace of S1 with table3"]
fn trace_s1() {
    for name in ["S1", "S2"] {
        let sc = scenario(name, table3());
        let tr = sim::run(&sc).unwrap();
        for k in (0..tr.t.len()).step_by(250).take(48) {
            eprintln!(
                "{name} t={:.4} n={:.3} n_est={:.3} i_q={:.3} i_q_ref={:.3} locked={}",
                tr.t[k], tr.n[k], tr.n_est[k], tr.i_q[k], tr.i_q_ref[k], tr.locked[k]
            );
        }
    }
}
