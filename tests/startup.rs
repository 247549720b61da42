//! Start-up (`if_ramp`), supervision and the digital-10k targets of issue 5, asserted on the
//! plant's TRUE speed, angle and current (in process, `ifsmo_fmu::sim`). The figures in the
//! comments are the measured ones (docs/tuning.md, "digital-10k and start-up").

use ifsmo_fmu::numeric::{FaultAction, FaultKind, LossOfLockAction, StartupPhase};
use ifsmo_fmu::sim::{self, scenario::S8_ANGLES_DEG, Event, Metrics, Scenario, StartupSummary};

fn run(sc: &Scenario) -> (sim::Trace, Metrics) {
    let tr = sim::run(sc).expect("valid parameters");
    let m = Metrics::compute(sc, &tr);
    assert!(m.finite, "{}: non-finite values", sc.name);
    (tr, m)
}

fn named(name: &str) -> Scenario {
    Scenario::named(name, ifsmo_fmu::numeric::ObserverKind::Ifsmo).expect("known scenario")
}

/// S7 (digital-10k, if_ramp start): steady angle error ≤ 0.2° at 1000 r/min and ≤ 0.5° at
/// 100 r/min, steady fluctuation ≤ 1 r/min, locked. Measured: 0.048° / 0.083°, 0.001 / 0.010 r/min.
#[test]
fn s7_steady_targets() {
    for (name, max_deg) in [("S7a", 0.2), ("S7b", 0.5)] {
        let (_, m) = run(&named(name));
        let s = m.first();
        let deg = s.angle_err_max.to_degrees();
        assert!(
            deg <= max_deg,
            "{name}: steady angle error {deg}° > {max_deg}°"
        );
        assert!(
            s.fluctuation <= 1.0,
            "{name}: steady fluctuation {} r/min > 1",
            s.fluctuation
        );
        assert_eq!(s.locked_fraction, 1.0, "{name}: not locked");
        assert!(s.convergence.is_some(), "{name}: not in the 2 % band");
    }
}

/// S8: rotor at rest at 12 angles around the circle, both directions, start to ±1000 r/min with
/// digital-10k: every start reaches the 2 % band and is locked within 0.5 s, never turns against
/// the command after the align phase by more than 1 % of the target, no fault, and the current
/// stays below speed_ctrl.i_max. Measured: band 0.194 s, locked 0.184 s, i_peak 30.7 A for every
/// angle; the worst backward speed after align is 5.96 r/min (rotor 90° from the final axis: it
/// reaches the ramp start still settling). The align itself turns the rotor by up to 90° el. at
/// up to 145 r/min, in either direction (reported, not a start going the wrong way).
#[test]
fn s8_every_initial_angle_both_directions() {
    for &n_ref in &[1000.0, -1000.0] {
        for &a in S8_ANGLES_DEG {
            let mut sc = Scenario::s8(a, n_ref);
            sc.duration = 0.5;
            let (tr, _) = run(&sc);
            let s = StartupSummary::compute(&tr);
            let tag = format!("S8 {a}° {n_ref} r/min");
            assert_eq!(s.faults, 0, "{tag}: faults {:?}", tr.events);
            let tb = s.t_band.expect("reaches the 2 % band");
            let tl = s.t_locked.expect("locked at the end");
            assert!(tb <= 0.5 && tl <= 0.5, "{tag}: band {tb} s, locked {tl} s");
            assert!(
                s.wrong_way >= -0.01 * n_ref.abs(),
                "{tag}: turned {} r/min against the command after align",
                s.wrong_way
            );
            let i_max = sc.drive.speed.i_max;
            assert!(
                s.i_peak <= i_max,
                "{tag}: i_peak {} A > {i_max} A",
                s.i_peak
            );
            // the final speed has the commanded sign and the estimate the true angle
            let k = tr.n.len() - 1;
            assert!(tr.n[k] * n_ref > 0.0, "{tag}");
            assert!(
                tr.angle_error(k).abs() < 0.01,
                "{tag}: {}",
                tr.angle_error(k)
            );
        }
    }
}

/// The phases follow in order: stopped → align → open loop → handover → closed loop, and the
/// handover has no torque step: the true q current (∝ torque) changes by less than 2 A from one
/// sample to the next around the handover (measured 0.15 A), against a 30 A open-loop current.
#[test]
fn phases_in_order_and_bumpless_handover() {
    let mut sc = Scenario::s8(200.0, 1000.0);
    sc.duration = 0.25;
    let tr = sim::run(&sc).unwrap();
    let mut seq = vec![tr.phase[0]];
    for p in &tr.phase {
        if seq.last() != Some(p) {
            seq.push(*p);
        }
    }
    use StartupPhase::*;
    assert_eq!(seq, vec![Align, OpenLoop, Handover, ClosedLoop]);
    let kh = tr.phase.iter().position(|p| *p == Handover).unwrap();
    let kc = tr.phase.iter().position(|p| *p == ClosedLoop).unwrap();
    // i_q in the estimated frame: from the handover on the drive reports it there, and the
    // estimate is locked (θ̂ within 0.01 rad of θ), so it is the torque current to < 1 %
    let mut worst = 0.0f64;
    for k in kh - 20..kc {
        if tr.phase[k] == OpenLoop && tr.phase[k + 1] == OpenLoop {
            continue; // the open-loop i_q is in the forced frame
        }
        worst = worst.max((tr.i_q[k + 1] - tr.i_q[k]).abs());
    }
    assert!(worst < 2.0, "i_q step {worst} A at the handover");
    assert!(tr.locked[kh], "handover only when locked");
}

/// Reversal through zero speed with if_ramp configured (S10): +500 → −500 → +100 r/min, rotor
/// at 135°: every segment reaches the 2 % band, stays locked, no fault.
#[test]
fn reversal_through_zero_with_if_ramp() {
    let (tr, m) = run(&named("S10"));
    assert!(tr.events.is_empty(), "{:?}", tr.events);
    for s in &m.segments {
        let tag = format!("S10 n* = {}", s.n_ref);
        assert!(s.convergence.is_some(), "{tag}: not in the 2 % band");
        assert_eq!(s.locked_fraction, 1.0, "{tag}: not locked");
        assert!(s.angle_err_max < 0.01, "{tag}: {}", s.angle_err_max);
    }
}

fn stall_detection(sc: &Scenario) -> (f64, FaultKind, FaultAction, sim::Trace) {
    let t_load = sc
        .events
        .iter()
        .find_map(|(t, e)| matches!(e, Event::Load(_)).then_some(*t))
        .unwrap();
    let tr = sim::run(sc).unwrap();
    let (t, e) = tr
        .events
        .iter()
        .find(|(t, _)| *t > t_load)
        .copied()
        .expect("stall detected");
    (t - t_load, e.kind, e.action, tr)
}

/// A load 20 % above the torque limit at 1000 r/min is detected within 50 ms (measured 12.7 ms)
/// and handled as configured: restart re-enters the start through the flying start (the rotor
/// may still turn; docs/flying-start.md); stop gives the safe state (gates off), the fault phase
/// and observer_locked false.
#[test]
fn stall_is_detected_within_50_ms_and_handled_as_configured() {
    let mut sc = named("S9");
    sc.duration = 0.45;
    let (dt, kind, action, tr) = stall_detection(&sc);
    assert!(dt <= 0.05, "stall detected after {dt} s");
    assert_eq!(kind, FaultKind::Stall);
    assert_eq!(action, FaultAction::Restart);
    let k = tr.t.partition_point(|&t| t <= 0.4 + dt + 1e-9);
    assert_eq!(tr.phase[k + 1], StartupPhase::Catch);
    assert!(!tr.locked[k]);

    let mut sc = named("S9s");
    sc.duration = 0.45;
    assert_eq!(sc.drive.startup.on_loss_of_lock, LossOfLockAction::Stop);
    let (dt, kind, action, tr) = stall_detection(&sc);
    assert!(dt <= 0.05, "stall detected after {dt} s");
    assert_eq!(kind, FaultKind::Stall);
    assert_eq!(action, FaultAction::Stop);
    let k = tr.t.partition_point(|&t| t <= 0.4 + dt + 1e-9);
    for j in k + 1..tr.t.len() {
        assert_eq!(tr.phase[j], StartupPhase::Fault);
        assert!(!tr.locked[j]);
    }
}

/// No false alarm: the S8/S10 runs above raise none, and neither does a load step within the
/// limit (S3-like at 10 kHz, 2 N·m).
#[test]
fn no_false_stall_under_a_normal_load_step() {
    let mut sc = named("S7a");
    sc.events.push((0.3, Event::Load(2.0)));
    let (tr, m) = run(&sc);
    assert!(tr.events.is_empty(), "{:?}", tr.events);
    assert!(m.last().convergence.is_some());
}
