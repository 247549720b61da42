//! Self-commissioning (`startup.mode = identify`) against the plant: the identified R_s, L_s,
//! ψ_f and J against the plant's true values, and afterwards the drive at its speed reference
//! with the true rotor angle under the estimate; and each condition that makes a measurement
//! meaningless ends identification with its message, zero voltage and the fault event.

use ifsmo_fmu::numeric::control::ident::{IdEvent, IdStage};
use ifsmo_fmu::numeric::math::frames::{wrap_pi, AlphaBeta};
use ifsmo_fmu::numeric::{
    Drive, DriveInputs, DriveParams, FaultKind, Plant, PlantParams, StartupPhase,
};
use ifsmo_fmu::sim::zoo::Motor;

/// The controller as a user sets it for identification: p, i_rated, n_rated from the nameplate,
/// R_s, L_s, ψ_f left at the defaults (another motor's), J unknown.
fn identify_params(m: &Motor, t_s: f64) -> DriveParams {
    m.identify_params(t_s, &[]).unwrap()
}

struct Outcome {
    drive: Drive,
    plant: Plant,
    events: Vec<IdEvent>,
    done_at: Option<f64>,
    /// max |wrap(θ̂ − θ)| and max |n − n*|/n* over the last 0.2 s.
    angle_err: f64,
    speed_err: f64,
    fault: Option<FaultKind>,
}

fn run(p: DriveParams, plant: PlantParams, u_dc: f64, speed_ref: f64, duration: f64) -> Outcome {
    let t_s = p.control.t_s;
    let mut drive = Drive::new(p).unwrap();
    let mut plant = Plant::new(plant).unwrap();
    let n = (duration / t_s).round() as usize;
    let tail = n - (0.2 / t_s) as usize;
    let mut u = AlphaBeta::ZERO;
    let (mut events, mut done_at, mut fault) = (Vec::new(), None, None);
    let (mut angle_err, mut speed_err) = (0.0f64, 0.0f64);
    for k in 0..n {
        let inp = DriveInputs {
            i_abc: plant.i_abc(),
            u_dc,
            speed_ref,
            enable: true,
        };
        let out = *drive.step(&inp).unwrap();
        events.extend(drive.id_event().copied());
        if let Some(e) = out.event {
            fault.get_or_insert(e.kind);
        }
        plant.step_ab(u, 0.0, t_s);
        u = out.u_ab;
        if done_at.is_none() && drive.state().ident.stage == IdStage::Done {
            done_at = Some((k + 1) as f64 * t_s);
        }
        if k >= tail {
            let s = plant.state();
            angle_err = angle_err.max(wrap_pi(out.theta_est - s.theta_e).abs());
            speed_err = speed_err.max((s.omega_m - speed_ref).abs() / speed_ref.abs());
        }
    }
    Outcome {
        drive,
        plant,
        events,
        done_at,
        angle_err,
        speed_err,
        fault,
    }
}

fn motor(name: &str) -> Motor {
    Motor::load(std::path::Path::new(&format!(
        "packaging/motors/{name}.json"
    )))
    .unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Three motors far apart (the paper's 30 A machine, a 2.2 kW 540 V industrial motor, a 12 V
/// drone motor with 18 µH) at T_s = 100 µs: R_s and L_s within 5 %, ψ_f within 3 %, J within
/// 25 %, done within 3 s; then at half the rated speed within 1 %, angle error < 0.05 rad.
#[test]
fn identifies_three_different_motors_then_runs_them() {
    for name in ["paper", "industrial-2k2", "drone-dji2312-920kv"] {
        let m = motor(name);
        let t_s = 100e-6;
        let p = identify_params(&m, t_s);
        let truth = m.plant;
        let w_ref = 0.5 * m.drive_params(t_s, &[]).unwrap().motor.n_rated;
        let plant = PlantParams {
            h_int: t_s / 10.0,
            // (from 2 rad the paper motor trips the over-current guard in the resistance test:
            // a known limitation, docs/commissioning.md)
            theta0: 2.0,
            ..truth
        };
        let o = run(p, plant, m.u_dc, w_ref, 3.5);
        let r = *o.drive.identified();
        assert!(
            o.fault.is_none(),
            "{name}: fault {:?}: {:?}",
            o.fault,
            o.events
        );
        let done = o
            .done_at
            .unwrap_or_else(|| panic!("{name}: not done, {:?}", o.events));
        assert!(done <= 3.0, "{name}: identification took {done} s");
        assert!(
            rel(r.r_s, truth.r_s) < 0.05,
            "{name}: R_s {} vs {}",
            r.r_s,
            truth.r_s
        );
        assert!(
            rel(r.l_s(), truth.l_s) < 0.05,
            "{name}: L_s {} vs {}",
            r.l_s(),
            truth.l_s
        );
        assert!(
            rel(r.psi_f, truth.psi_f) < 0.03,
            "{name}: psi_f {} vs {}",
            r.psi_f,
            truth.psi_f
        );
        assert!(rel(r.j, truth.j) < 0.25, "{name}: J {} vs {}", r.j, truth.j);
        // the identified values are the ones in use
        let a = o.drive.params();
        assert_eq!(a.motor.r_s, r.r_s);
        assert_eq!(a.motor.psi_f, r.psi_f);
        assert_eq!(a.motor.j, r.j);
        assert!(o.speed_err < 0.01, "{name}: speed off by {}", o.speed_err);
        assert!(o.angle_err < 0.05, "{name}: angle error {}", o.angle_err);
        assert!(o.drive.outputs().observer_locked, "{name}");
        // one log line per measured value, with its uncertainty
        for v in ["R_s", "L_d", "L_q", "psi_f", "J"] {
            assert!(
                o.events
                    .iter()
                    .any(|e| matches!(e, IdEvent::Measured { name, .. } if *name == v)),
                "{name}: no {v} event"
            );
        }
        let _ = &o.plant;
    }
}

fn failure(o: &Outcome) -> String {
    let msg = o
        .events
        .iter()
        .find_map(|e| match e {
            IdEvent::Failed(f) => Some(f.to_string()),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no failure: {:?}", o.events));
    assert_eq!(o.fault, Some(FaultKind::Identification), "{msg}");
    assert_eq!(o.drive.state().ident.stage, IdStage::Failed);
    assert_eq!(o.drive.outputs().startup_phase, StartupPhase::Fault);
    assert_eq!(
        o.drive.outputs().u_ab,
        AlphaBeta::ZERO,
        "zero voltage after a failure"
    );
    assert_eq!(
        o.drive.identified().level,
        0,
        "nothing presented as identified"
    );
    msg
}

/// No motor connected (an open phase): the currents never answer the largest pulse.
#[test]
fn no_current_is_reported_not_identified() {
    let m = motor("paper");
    let p = identify_params(&m, 100e-6);
    let mut drive = Drive::new(p).unwrap();
    let mut last = None;
    let mut fault = None;
    for _ in 0..20_000 {
        let out = *drive
            .step(&DriveInputs {
                i_abc: [0.0; 3],
                u_dc: 300.0,
                speed_ref: 50.0,
                enable: true,
            })
            .unwrap();
        if let Some(IdEvent::Failed(f)) = drive.id_event().copied() {
            last = Some(f.to_string());
            fault = out.event.map(|e| e.kind);
        }
    }
    let msg = last.expect("identification must fail without current");
    assert!(msg.contains("no current flows"), "{msg}");
    assert!(msg.contains("open phase"), "{msg}");
    assert_eq!(fault, Some(FaultKind::Identification));
    assert_eq!(drive.outputs().u_ab, AlphaBeta::ZERO);
}

/// An inductance so small for T_s and u_dc that the very first, smallest pulse exceeds the
/// current limit.
#[test]
fn current_limit_at_the_first_step_is_reported() {
    let m = motor("paper");
    let mut p = identify_params(&m, 100e-6);
    p.motor.i_rated = 0.01;
    let plant = PlantParams {
        l_s: 1e-6,
        r_s: 1e-3,
        h_int: 1e-6,
        ..m.plant
    };
    let o = run(p, plant, 300.0, 50.0, 0.5);
    let msg = failure(&o);
    assert!(
        msg.contains("current limit reached at the first step"),
        "{msg}"
    );
}

/// A rotor without magnet flux: the EMF at the test speed is below what the measurement
/// resolves.
#[test]
fn too_small_an_emf_is_reported() {
    let m = motor("servo-400w-estun");
    let p = identify_params(&m, 100e-6);
    let plant = PlantParams {
        psi_f: 1e-7,
        h_int: 10e-6,
        ..m.plant
    };
    let o = run(p, plant, m.u_dc, 100.0, 3.0);
    let msg = failure(&o);
    assert!(msg.contains("EMF too small to measure"), "{msg}");
}

/// An FMU state saved in every stage of identification and restored into a new drive continues
/// bit-identically to the run that was not interrupted (the identified values in use included).
#[test]
fn state_saved_mid_identification_continues_identically() {
    use ifsmo_fmu::model::state_io::Reader;
    use ifsmo_fmu::numeric::DriveState;
    let m = motor("bldc-24v");
    let t_s = 100e-6;
    let p = identify_params(&m, t_s);
    let plant_p = PlantParams {
        h_int: t_s / 10.0,
        theta0: 1.0,
        ..m.plant
    };
    let mut drive = Drive::new(p).unwrap();
    let mut plant = Plant::new(plant_p).unwrap();
    let mut u = AlphaBeta::ZERO;
    let w_ref = 100.0;
    let mut seen = Vec::new();
    for _ in 0..(2.0 / t_s) as usize {
        let stage = drive.state().ident.stage;
        if !seen.contains(&stage) {
            seen.push(stage);
            // save, restore into a fresh drive and a cloned plant, run both 500 samples
            let mut buf = Vec::new();
            drive.state().save(&mut buf);
            let restored = DriveState::load(&mut Reader::new(&buf)).unwrap();
            let mut d2 = Drive::new(p).unwrap();
            d2.set_state(restored);
            let (mut a, mut b) = (drive.clone(), d2);
            let (mut pa, mut pb) = (plant.clone(), plant.clone());
            let (mut ua, mut ub) = (u, u);
            for _ in 0..500 {
                let ia = DriveInputs {
                    i_abc: pa.i_abc(),
                    u_dc: m.u_dc,
                    speed_ref: w_ref,
                    enable: true,
                };
                let ib = DriveInputs {
                    i_abc: pb.i_abc(),
                    ..ia
                };
                let oa = *a.step(&ia).unwrap();
                let ob = *b.step(&ib).unwrap();
                assert_eq!(
                    oa.u_ab, ob.u_ab,
                    "stage {stage:?}: commands differ after restore"
                );
                assert_eq!(
                    a.params(),
                    b.params(),
                    "stage {stage:?}: configuration in use"
                );
                pa.step_ab(ua, 0.0, t_s);
                pb.step_ab(ub, 0.0, t_s);
                ua = oa.u_ab;
                ub = ob.u_ab;
            }
        }
        let inp = DriveInputs {
            i_abc: plant.i_abc(),
            u_dc: m.u_dc,
            speed_ref: w_ref,
            enable: true,
        };
        let out = *drive.step(&inp).unwrap();
        plant.step_ab(u, 0.0, t_s);
        u = out.u_ab;
    }
    assert!(seen.contains(&IdStage::Done), "{seen:?}");
    assert!(seen.len() >= 12, "stages seen: {seen:?}");
}
