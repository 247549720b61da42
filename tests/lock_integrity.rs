//! `observer_locked` never says "locked" while the estimate is wrong: the longest stretch with the
//! flag true and |wrap(θ̂ − θ)| > 0.3 rad stays ≤ 5 ms, in the cases that used to lie (the PLL's
//! θ̂ = θ + π equilibrium in closed loop and in the open-loop start), and the drive leaves that
//! equilibrium instead of running away.

use ifsmo_fmu::numeric::control::params::{DriveParams, MotorParams, StartupMode, TuningMode};
use ifsmo_fmu::numeric::math::frames::wrap_2pi;
use ifsmo_fmu::numeric::{Drive, DriveInputs, Plant, PlantParams};
use ifsmo_fmu::sim::zoo::longest_false_lock;
use ifsmo_fmu::sim::{run, Event, Scenario, RAD_S_TO_RPM};

const FALSE_LOCK_ANGLE: f64 = 0.3;
const FALSE_LOCK_TIME: f64 = 5e-3;

fn bldc_plant() -> PlantParams {
    PlantParams {
        r_s: 0.4,
        l_s: 0.6e-3,
        psi_f: 0.0105,
        pole_pairs: 4,
        j: 4.8e-6,
        b: 0.0,
        ..Default::default()
    }
}

/// The case that ran away: a 24 V BLDC's R, L, ψ_f and p typed into the paper profile (manual
/// gains), T_s = 10 µs, 0 → +2000 r/min, direct start from θ = 0. Before the signed lock test the
/// estimate settled in θ̂ = θ + π, the rotor ran to −3692 r/min and the flag said "locked" for
/// 587 ms. Now the flag never says "locked" on a wrong estimate; and with the nameplate (auto
/// tuning) the same motor runs at the reference.
#[test]
fn bldc_with_paper_gains_is_never_falsely_locked_and_runs_from_its_nameplate() {
    let mut d = DriveParams::default();
    d.motor.r_s = 0.4;
    d.motor.l_s = 0.6e-3;
    d.motor.psi_f = 0.0105;
    d.control.t_s = 10e-6;
    let sc = Scenario {
        name: "bldc-paper".into(),
        title: String::new(),
        duration: 0.6,
        events: vec![(0.0, Event::Speed(2000.0))],
        drive: d,
        plant: PlantParams {
            h_int: 1e-6,
            ..bldc_plant()
        },
        u_dc: 24.0,
    };
    let tr = run(&sc).unwrap();
    let fl = longest_false_lock(&tr, FALSE_LOCK_ANGLE, d.control.t_s);
    assert!(fl <= FALSE_LOCK_TIME, "false lock for {:.1} ms", fl * 1e3);
    // the paper's gains cannot run this motor: the estimate never settles, and the flag says so
    // (the direct start has no supervision to stop the drive; if_ramp with restart/stop does)
    let locked = tr.locked.iter().filter(|&&l| l).count();
    assert!(locked * 10 < tr.t.len(), "locked for {locked} samples");
    // the same motor from its nameplate (auto tuning) runs at the reference, locked
    let mut auto = d;
    auto.tuning.mode = TuningMode::Auto;
    auto.motor.j = 4.8e-6;
    auto.motor.i_rated = 3.5;
    auto.motor.n_rated = 2000.0 / RAD_S_TO_RPM;
    let tr = run(&Scenario {
        drive: auto,
        duration: 0.3,
        ..sc
    })
    .unwrap();
    let fl = longest_false_lock(&tr, FALSE_LOCK_ANGLE, d.control.t_s);
    assert!(
        fl <= FALSE_LOCK_TIME,
        "auto: false lock for {:.1} ms",
        fl * 1e3
    );
    let k = tr.t.len() - 1;
    assert!((tr.n[k] - 2000.0).abs() < 20.0, "auto: {} r/min", tr.n[k]);
    assert!(tr.locked[k] && tr.angle_error(k).abs() < 0.05);
}

/// The paper motor, digital-10k (manual), I/f start from θ0 = 2.5 rad: the flag said "locked"
/// for 69 ms while θ̂ was π away during the open-loop phase. Every start angle is checked.
#[test]
fn if_ramp_start_never_locks_on_the_mirror_estimate() {
    for k in 0..16 {
        let theta0 = 2.5 + k as f64 * core::f64::consts::TAU / 16.0;
        let sc = Scenario {
            name: "S8-like".into(),
            title: String::new(),
            duration: 0.5,
            events: vec![(0.0, Event::Speed(1000.0))],
            drive: DriveParams::digital_10k(),
            plant: PlantParams {
                theta0: wrap_2pi(theta0),
                h_int: 10e-6,
                ..Default::default()
            },
            u_dc: 300.0,
        };
        let tr = run(&sc).unwrap();
        let fl = longest_false_lock(&tr, FALSE_LOCK_ANGLE, 100e-6);
        assert!(
            fl <= FALSE_LOCK_TIME,
            "θ0 = {theta0:.3}: false lock for {:.1} ms",
            fl * 1e3
        );
    }
}

/// Put a locked drive into the mirror equilibrium by hand (θ̂ += π, σ = −σ: the PLL's second
/// stable point) and run on: the flag drops at once, the drive turns its frame back within the
/// lock time, re-locks on the right angle and keeps the speed (no runaway), for both the paper
/// motor at 100 µs and a 400 W servo in auto mode.
#[test]
fn injected_mirror_estimate_is_detected_and_corrected() {
    let servo = MotorParams {
        r_s: 2.368,
        l_s: 8.366e-3,
        psi_f: 0.06216,
        pole_pairs: 4,
        j: 3.1e-5,
        i_rated: 3.41,
        n_rated: 3000.0 / RAD_S_TO_RPM,
        ..Default::default()
    };
    let mut auto = DriveParams {
        motor: servo,
        ..Default::default()
    };
    auto.tuning.mode = TuningMode::Auto;
    auto.control.t_s = 100e-6;
    auto.startup.mode = StartupMode::Direct;
    let servo_plant = PlantParams {
        r_s: servo.r_s,
        l_s: servo.l_s,
        psi_f: servo.psi_f,
        pole_pairs: 4,
        j: servo.j,
        h_int: 10e-6,
        ..Default::default()
    };
    let mut paper = DriveParams::digital_10k();
    paper.startup.mode = StartupMode::Direct;
    for (name, params, plant, rpm) in [
        ("paper", paper, PlantParams::default(), 1000.0),
        ("servo", auto, servo_plant, 1500.0),
    ] {
        let t_s = params.control.t_s;
        let mut drive = Drive::new(params).unwrap();
        let lock_time = drive.params().startup.lock_time;
        let mut plant = Plant::new(PlantParams {
            h_int: 10e-6,
            ..plant
        })
        .unwrap();
        let mut u = [0.0; 3];
        let inp = |plant: &Plant| DriveInputs {
            i_abc: plant.i_abc(),
            speed_ref: rpm / RAD_S_TO_RPM,
            u_dc: 300.0,
            enable: true,
        };
        let step = |drive: &mut Drive, plant: &mut Plant, u: &mut [f64; 3]| {
            let out = *drive.step(&inp(plant)).unwrap();
            plant.step(*u, 0.0, t_s);
            *u = out.u_abc;
            let err = ifsmo_fmu::numeric::math::frames::wrap_pi(out.theta_est - plant.theta_e());
            (
                out.observer_locked,
                err,
                plant.state().omega_m * RAD_S_TO_RPM,
            )
        };
        let n_settle = (0.4 / t_s) as usize;
        for _ in 0..n_settle {
            step(&mut drive, &mut plant, &mut u);
        }
        let (locked, err, n) = step(&mut drive, &mut plant, &mut u);
        assert!(
            locked && err.abs() < 0.05,
            "{name}: not locked before the injection"
        );
        assert!(
            (n - rpm).abs() < 0.02 * rpm,
            "{name}: {n} r/min before the injection"
        );
        let mut st = *drive.state();
        st.pll.theta = wrap_2pi(st.pll.theta + core::f64::consts::PI);
        st.pll.sigma = -st.pll.sigma;
        drive.set_state(st);
        let (mut false_run, mut worst, mut corrected_at) = (0usize, 0usize, None);
        let n_after = (0.2 / t_s) as usize;
        let mut n_min = f64::INFINITY;
        for k in 0..n_after {
            let (locked, err, n) = step(&mut drive, &mut plant, &mut u);
            n_min = n_min.min(n);
            if locked && err.abs() > FALSE_LOCK_ANGLE {
                false_run += 1;
                worst = worst.max(false_run);
            } else {
                false_run = 0;
            }
            if corrected_at.is_none() && err.abs() < FALSE_LOCK_ANGLE {
                corrected_at = Some(k);
            }
        }
        let worst_s = worst as f64 * t_s;
        assert!(worst_s <= FALSE_LOCK_TIME, "{name}: false lock {worst_s} s");
        let at = corrected_at.expect("the mirror estimate was never corrected") as f64 * t_s;
        assert!(
            at <= 2.0 * lock_time + 2e-3,
            "{name}: corrected only after {at} s (lock time {lock_time} s)"
        );
        let (locked, err, n) = step(&mut drive, &mut plant, &mut u);
        assert!(
            locked && err.abs() < 0.05,
            "{name}: not re-locked: err {err}"
        );
        assert!((n - rpm).abs() < 0.02 * rpm, "{name}: {n} r/min at the end");
        assert!(n_min > 0.0, "{name}: the rotor reversed ({n_min} r/min)");
    }
}

/// Every scenario of the reproduction and of the start-up study (S1–S10), with each observer:
/// the longest stretch with `observer_locked` true while the angle is more than 0.3 rad off.
#[test]
fn no_false_lock_in_any_scenario() {
    use ifsmo_fmu::numeric::control::params::ObserverKind;
    use ifsmo_fmu::sim::scenario::NAMES;
    let mut worst = (0.0f64, String::new());
    for name in NAMES {
        for kind in [
            ObserverKind::Ifsmo,
            ObserverKind::Fsmo,
            ObserverKind::SmoLpf,
        ] {
            let sc = Scenario::named(name, kind).unwrap();
            let tr = run(&sc).unwrap();
            let fl = longest_false_lock(&tr, FALSE_LOCK_ANGLE, sc.drive.control.t_s);
            if fl > worst.0 {
                worst = (fl, format!("{name} {kind:?}"));
            }
        }
    }
    println!(
        "longest false lock over all scenarios: {} s ({})",
        worst.0, worst.1
    );
    assert!(
        worst.0 <= FALSE_LOCK_TIME,
        "false lock {} s in {}",
        worst.0,
        worst.1
    );
}
