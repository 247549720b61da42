//! The packaged FMUs loaded through a real importer (the fmi-rs crate): controller + plant in
//! closed loop, compared sample by sample with the in-process runner, and the metrics of
//! docs/design.md §7
//! asserted on the plant's true angle and speed.
//!
//! Needs `packaging/build-fmu` to have run (`.ci/run` does); fails with that hint otherwise.

use fmi_rs::fmi2::log::Logger;
use fmi_rs::fmi2::types::{fmi2Status, fmi2True};
use fmi_rs::fmi2::{CS, FMU2};
use fmi_rs::model_description::fmi2::ModelDescription;
use ifsmo_fmu::numeric::ObserverKind;
use ifsmo_fmu::sim::{self, Metrics, Scenario, Trace, RAD_S_TO_RPM};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

#[derive(Default)]
struct Capture {
    messages: Mutex<Vec<(fmi2Status, String, String)>>,
}

impl Logger for Capture {
    fn log_call(&self, _status: fmi2Status, _message: &str) {}
    fn log_message(&self, status: fmi2Status, category: &str, message: &str) {
        self.messages
            .lock()
            .unwrap()
            .push((status, category.to_string(), message.to_string()));
    }
}

struct Loaded {
    fmu: Arc<FMU2<CS>>,
    md: ModelDescription,
    log: Arc<Capture>,
    _dir: TempDir,
}

struct TempDir(PathBuf);
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn fmu_path(id: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("target/fmu/{id}.fmu"));
    assert!(
        p.exists(),
        "{} missing: run packaging/build-fmu first",
        p.display()
    );
    p
}

fn load(id: &str, instance: &str) -> Loaded {
    load_with(id, instance, false)
}

fn load_with(id: &str, instance: &str, logging_on: bool) -> Loaded {
    static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!("ifsmo-fmu-test-{}-{id}-{n}", std::process::id()));
    fmi_rs::zip::extract_zip_archive(fmu_path(id), &dir).expect("unzip");
    let md = ModelDescription::from_path(&dir.join("modelDescription.xml")).expect("xml");
    let log = Arc::new(Capture::default());
    let fmu = FMU2::<CS>::new(
        &dir,
        id,
        instance,
        &md.guid,
        false,
        logging_on,
        false,
        log.clone(),
        false,
    )
    .expect("instantiate");
    Loaded {
        fmu,
        md,
        log,
        _dir: TempDir(dir),
    }
}

impl Loaded {
    fn vr(&self, name: &str) -> u32 {
        self.md.variable_by_name(name).expect(name).valueReference
    }
    fn vrs(&self, names: &[&str]) -> Vec<u32> {
        names.iter().map(|n| self.vr(n)).collect()
    }
}

fn ok(s: fmi2Status) {
    assert!(matches!(s, fmi2Status::Ok), "FMI call returned {s:?}");
}

/// Run a scenario through the two FMUs with a Jacobi master at h = T_s; returns the trace in
/// the runner's format so that the same metrics apply.
fn run_fmus(sc: &Scenario) -> Trace {
    let ctrl = load("IfsmoController", "controller");
    let plant = load("SpmsmPlant", "plant");
    for l in [&ctrl, &plant] {
        ok(l.fmu.setupExperiment(None, 0.0, Some(sc.duration)));
        ok(l.fmu.enterInitializationMode());
    }
    // the scenarios are the paper profile: Table 2's gains (the FMU's default is auto tuning)
    ok(ctrl.fmu.setInteger(
        &[ctrl.vr("observer.kind"), ctrl.vr("tuning.mode")],
        &[sc.drive.observer.kind as i32, sc.drive.tuning.mode as i32],
    ));
    ok(ctrl.fmu.exitInitializationMode());
    ok(plant.fmu.exitInitializationMode());
    let t_s = {
        let mut v = [0.0];
        ok(ctrl.fmu.getReal(&[ctrl.vr("control.Ts")], &mut v));
        v[0]
    };
    assert_eq!(
        t_s, sc.drive.control.t_s,
        "FMU default T_s = the scenario's"
    );
    ok(ctrl.fmu.setBoolean(&[ctrl.vr("enable")], &[fmi2True]));
    let c_in = ctrl.vrs(&["i_a", "i_b", "i_c", "u_dc", "speed_ref"]);
    let c_out = ctrl.vrs(&[
        "u_a",
        "u_b",
        "u_c",
        "speed_est",
        "theta_est",
        "e_alpha_est",
        "e_beta_est",
        "i_q",
        "i_q_ref",
    ]);
    let p_in = plant.vrs(&["u_a", "u_b", "u_c", "load_torque"]);
    let p_out = plant.vrs(&["i_a", "i_b", "i_c", "theta_e", "omega_m"]);
    let lock = [ctrl.vr("observer_locked")];
    let n = (sc.duration / t_s).round() as usize;
    let mut tr = Trace::default();
    let (mut y, mut o, mut u) = ([0.0; 5], [0.0; 9], [0.0; 3]);
    ok(plant.fmu.getReal(&p_out, &mut y));
    for k in 0..n {
        let t = k as f64 * t_s;
        let (n_ref, load) = sc.references_at(t);
        ok(ctrl
            .fmu
            .setReal(&c_in, &[y[0], y[1], y[2], sc.u_dc, n_ref / RAD_S_TO_RPM]));
        ok(ctrl.fmu.doStep(t, t_s, fmi2True));
        ok(plant.fmu.setReal(&p_in, &[u[0], u[1], u[2], load]));
        ok(plant.fmu.doStep(t, t_s, fmi2True));
        ok(ctrl.fmu.getReal(&c_out, &mut o));
        ok(plant.fmu.getReal(&p_out, &mut y));
        let mut l = [0];
        ok(ctrl.fmu.getBoolean(&lock, &mut l));
        u = [o[0], o[1], o[2]];
        tr.t.push((k + 1) as f64 * t_s);
        tr.n_ref.push(n_ref);
        tr.n.push(y[4] * RAD_S_TO_RPM);
        tr.n_est.push(o[3] * RAD_S_TO_RPM);
        tr.theta.push(y[3]);
        tr.theta_est.push(o[4]);
        tr.e_alpha.push(o[5]);
        tr.e_beta.push(o[6]);
        tr.i_q.push(o[7]);
        tr.i_q_ref.push(o[8]);
        tr.load.push(load);
        tr.locked.push(l[0] != 0);
    }
    ok(ctrl.fmu.terminate());
    ok(plant.fmu.terminate());
    tr
}

fn short(name: &str, kind: ObserverKind, duration: f64) -> Scenario {
    let mut sc = Scenario::named(name, kind).unwrap();
    sc.duration = duration;
    sc
}

/// The FMUs reproduce the in-process closed loop bit for bit: the controller FMU wraps the same
/// core, the in-process runner passes the same phase quantities (u_a..c, i_a..c) between drive
/// and plant as the FMU interface does, and the master is the same Jacobi loop.
#[test]
fn fmus_reproduce_the_in_process_loop_sample_by_sample() {
    let sc = short("S1", ObserverKind::Ifsmo, 0.02);
    let fmu = run_fmus(&sc);
    let rust = sim::run(&sc).unwrap();
    assert_eq!(fmu.t.len(), rust.t.len());
    let mut worst = 0.0f64;
    for k in 0..fmu.t.len() {
        worst = worst.max((fmu.n[k] - rust.n[k]).abs());
        let da = ifsmo_fmu::numeric::math::frames::wrap_pi(fmu.theta_est[k] - rust.theta_est[k]);
        assert!(
            da.abs() < 1e-6,
            "angle estimates differ by {da} rad at sample {k}"
        );
    }
    assert!(worst < 1e-6, "speed traces differ by up to {worst} r/min");
}

/// S1 through the FMUs: the estimate is locked and accurate on the plant's true quantities.
#[test]
fn s1_through_the_fmus_meets_the_steady_targets() {
    let sc = short("S1", ObserverKind::Ifsmo, 0.06);
    let tr = run_fmus(&sc);
    let m = Metrics::compute(&sc, &tr);
    let s = m.first();
    assert!(s.convergence.is_some(), "never settled in the 2 % band");
    assert!(
        s.angle_err_max < 0.01,
        "steady angle error {} rad",
        s.angle_err_max
    );
    assert!(
        s.max_speed_err_steady < 0.55,
        "steady |n̂ − n| {} r/min",
        s.max_speed_err_steady
    );
    assert!(
        s.fluctuation < 0.15 * 10.0,
        "steady fluctuation {} r/min",
        s.fluctuation
    );
    assert_eq!(
        s.locked_fraction, 1.0,
        "observer_locked in the steady window"
    );
}

#[test]
fn wrong_guid_is_refused_with_a_message() {
    let dir = std::env::temp_dir().join(format!("ifsmo-fmu-guid-{}", std::process::id()));
    fmi_rs::zip::extract_zip_archive(fmu_path("SpmsmPlant"), &dir).unwrap();
    let log = Arc::new(Capture::default());
    let r = FMU2::<CS>::new(
        &dir,
        "SpmsmPlant",
        "bad",
        "{00000000-0000-0000-0000-000000000000}",
        false,
        false,
        false,
        log.clone(),
        false,
    );
    assert!(r.is_err(), "instantiation with a wrong GUID must fail");
    let msgs = log.messages.lock().unwrap();
    assert!(
        msgs.iter()
            .any(|m| m.2.contains("wrong GUID") && m.1 == "logStatusError"),
        "{msgs:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn refused_calls_log_and_leave_the_instance_usable() {
    let c = load("IfsmoController", "c");
    // DoStep before initialization
    assert!(matches!(
        c.fmu.doStep(0.0, 1e-6, fmi2True),
        fmi2Status::Error
    ));
    ok(c.fmu.setupExperiment(None, 0.0, None));
    ok(c.fmu.enterInitializationMode());
    // L_s < 0 is out of range
    assert!(matches!(
        c.fmu.setReal(&[c.vr("motor.L_s")], &[-1e-4]),
        fmi2Status::Error
    ));
    ok(c.fmu.exitInitializationMode());
    // fixed parameter after initialization
    assert!(matches!(
        c.fmu.setReal(&[c.vr("control.Ts")], &[1e-5]),
        fmi2Status::Error
    ));
    // NaN input
    assert!(matches!(
        c.fmu.setReal(&[c.vr("i_a")], &[f64::NAN]),
        fmi2Status::Error
    ));
    ok(c.fmu.doStep(0.0, 1e-6, fmi2True));
    // wrong communication point
    assert!(matches!(
        c.fmu.doStep(0.5, 1e-6, fmi2True),
        fmi2Status::Error
    ));
    ok(c.fmu.doStep(1e-6, 1e-6, fmi2True));
    let msgs = c.log.messages.lock().unwrap();
    let all: Vec<&str> = msgs.iter().map(|m| m.2.as_str()).collect();
    for needle in [
        "illegal call in state Instantiated",
        "motor.L_s = -0.0001 is below its minimum",
        "control.Ts is a fixed parameter",
        "i_a = NaN",
        "does not match the FMU's time",
    ] {
        assert!(
            all.iter().any(|m| m.contains(needle)),
            "no message with {needle:?} in {all:?}"
        );
    }
}

/// Set every controller parameter of a profile through the FMI setters (by variable type).
fn apply_controller_profile(l: &Loaded, name: &str) {
    use ifsmo_fmu::model::{controller::Controller, profiles, Causality, Model, VarType};
    let prof = profiles::all()
        .into_iter()
        .find(|p| p.name == name)
        .unwrap();
    for v in Controller::vars() {
        if v.causality != Causality::Parameter {
            continue;
        }
        let x = (v.get)(&prof.controller);
        let vr = [l.vr(v.name)];
        match v.ty {
            VarType::Real => ok(l.fmu.setReal(&vr, &[x])),
            VarType::Integer | VarType::Enumeration(_) => ok(l.fmu.setInteger(&vr, &[x as i32])),
            VarType::Boolean => ok(l.fmu.setBoolean(&vr, &[x as i32])),
        }
    }
}

/// Issue 5 through the FMUs: digital-10k (if_ramp) with the rotor at 200°, start to 1000 r/min,
/// then a load 20 % above the torque limit with `startup.on_loss_of_lock = stop`: the start
/// succeeds on the true plant (2 % band and locked before the load), the phases are logged in
/// `logController`, the stall is logged there as a warning within 50 ms, observer_locked goes
/// false, and DoStep returns fmi2Discard with fmi2Terminated = true.
#[test]
fn stall_with_stop_terminates_the_fmu_with_a_logged_warning() {
    use fmi_rs::fmi2::types::fmi2StatusKind;
    let ctrl = load_with("IfsmoController", "controller", true);
    let plant = load("SpmsmPlant", "plant");
    for l in [&ctrl, &plant] {
        ok(l.fmu.setupExperiment(None, 0.0, None));
        ok(l.fmu.enterInitializationMode());
    }
    apply_controller_profile(&ctrl, "digital-10k");
    ok(ctrl
        .fmu
        .setInteger(&[ctrl.vr("startup.on_loss_of_lock")], &[3]));
    ok(plant
        .fmu
        .setReal(&[plant.vr("theta0")], &[200f64.to_radians()]));
    ok(ctrl.fmu.exitInitializationMode());
    ok(plant.fmu.exitInitializationMode());
    let t_s = 100e-6;
    let t_load = 0.4;
    let load_tl = 1.2 * 1.5 * 4.0 * 0.25 * 100.0;
    let c_in = ctrl.vrs(&["i_a", "i_b", "i_c", "u_dc", "speed_ref"]);
    let c_out = ctrl.vrs(&["u_a", "u_b", "u_c"]);
    let p_in = plant.vrs(&["u_a", "u_b", "u_c", "load_torque"]);
    let p_out = plant.vrs(&["i_a", "i_b", "i_c", "theta_e", "omega_m"]);
    let lock = [ctrl.vr("observer_locked")];
    let (mut y, mut u) = ([0.0; 5], [0.0; 3]);
    ok(plant.fmu.getReal(&p_out, &mut y));
    let mut t_in_band = None;
    let mut locked_before_load = false;
    let mut discard_at = None;
    for k in 0..6000 {
        let t = k as f64 * t_s;
        let load = if t >= t_load { load_tl } else { 0.0 };
        ok(ctrl
            .fmu
            .setReal(&c_in, &[y[0], y[1], y[2], 300.0, 1000.0 / RAD_S_TO_RPM]));
        let st = ctrl.fmu.doStep(t, t_s, fmi2True);
        if matches!(st, fmi2Status::Discard) {
            discard_at = Some(t + t_s);
            let mut term = 0;
            ok(ctrl
                .fmu
                .getBooleanStatus(&fmi2StatusKind::Terminated, &mut term));
            assert_eq!(term, fmi2True, "Terminated = true after the discard");
            let mut l = [1];
            ok(ctrl.fmu.getBoolean(&lock, &mut l));
            assert_eq!(l[0], 0, "observer_locked false after the stop");
            break;
        }
        assert!(
            matches!(st, fmi2Status::Ok | fmi2Status::Warning),
            "DoStep {st:?} at {t}"
        );
        ok(ctrl.fmu.getReal(&c_out, &mut u));
        ok(plant.fmu.setReal(&p_in, &[u[0], u[1], u[2], load]));
        ok(plant.fmu.doStep(t, t_s, fmi2True));
        ok(plant.fmu.getReal(&p_out, &mut y));
        let n = y[4] * RAD_S_TO_RPM;
        if t < t_load {
            if (n - 1000.0).abs() > 20.0 {
                t_in_band = None;
            } else if t_in_band.is_none() {
                t_in_band = Some(t + t_s);
            }
            let mut l = [0];
            ok(ctrl.fmu.getBoolean(&lock, &mut l));
            locked_before_load = l[0] != 0;
        }
    }
    let tb = t_in_band.expect("in the 2 % band before the load step");
    assert!(tb <= 0.3, "into the band at {tb} s");
    assert!(locked_before_load);
    let td = discard_at.expect("fmi2Discard after the stall");
    assert!(
        td - t_load <= 0.05,
        "stall stopped {} s after the load",
        td - t_load
    );
    let msgs = ctrl.log.messages.lock().unwrap();
    let ctl: Vec<_> = msgs.iter().filter(|m| m.1 == "logController").collect();
    assert!(
        ctl.iter().any(|m| m.2.contains("open_loop -> handover")),
        "{ctl:?}"
    );
    assert!(
        ctl.iter()
            .any(|m| matches!(m.0, fmi2Status::Warning) && m.2.contains("stall")),
        "no stall warning in logController: {ctl:?}"
    );
}
