//! Digests of the full-precision behaviour: every scenario, the motor zoo (plain and with
//! self-commissioning), identification, the realistic (switched-inverter) profile, a closed loop
//! through the FMI glue with its serialised FMU states, and the generated descriptions. Each line
//! is `digest NAME HEX`: an FNV-1a hash of the exact bits of every value the run produced, so
//! two versions of the code behave identically exactly when their lines are equal.
//!
//! `packaging/behaviour-digest` runs it (and compares with a file of earlier lines); by hand:
//! `cargo test --release --test behaviour_digest -- --ignored --nocapture`.

use ifsmo_fmu::fmi2::glue;
use ifsmo_fmu::fmi2::types::*;
use ifsmo_fmu::model::controller::Controller;
use ifsmo_fmu::model::plant::PlantModel;
use ifsmo_fmu::model::{doc::index_html, profiles, xml::model_description, Model, VarType};
use ifsmo_fmu::numeric::{DriveOutputs, DriveParams, InverterParams, PlantParams, SensorParams};
use ifsmo_fmu::sim::scenario::{NAMES, S8_ANGLES_DEG};
use ifsmo_fmu::sim::zoo::{run_one, runs, runs_identify, Motor};
use ifsmo_fmu::sim::{self, Scenario, Trace};
use std::sync::mpsc;

mod common;
use common::{new_instance, vrs};
mod inverter_loop;

/// FNV-1a, 64 bits: stable across toolchains and platforms (unlike the std hasher).
#[derive(Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn f64(&mut self, x: f64) {
        self.bytes(&x.to_bits().to_le_bytes());
    }
    fn f64s(&mut self, xs: &[f64]) {
        for &x in xs {
            self.f64(x);
        }
    }
    /// A value by its `Debug` text: exact for f64 (the shortest text that reads back the same bits).
    fn debug(&mut self, x: &impl std::fmt::Debug) {
        self.bytes(format!("{x:?}").as_bytes());
    }
}

fn line(name: &str, h: Fnv) -> String {
    format!("digest {name} {:016x}", h.0)
}

fn trace(h: &mut Fnv, tr: &Trace) {
    for v in [
        &tr.t,
        &tr.n_ref,
        &tr.n,
        &tr.n_est,
        &tr.theta,
        &tr.theta_est,
        &tr.e_alpha,
        &tr.e_beta,
        &tr.i_q,
        &tr.i_q_ref,
        &tr.load,
    ] {
        h.f64s(v);
    }
    h.bytes(&tr.locked.iter().map(|&b| b as u8).collect::<Vec<_>>());
    h.debug(&tr.phase);
    h.debug(&tr.events);
    h.f64(tr.i_peak);
    h.debug(&tr.non_finite);
    // as before the identified blanking time existed, where none was identified (so that a
    // baseline from older code still compares)
    let identified = format!("{:?}", tr.identified).replace(", dead_time: 0.0", "");
    h.bytes(identified.as_bytes());
    h.debug(&tr.identified_at);
}

fn outputs(h: &mut Fnv, o: &DriveOutputs) {
    // as before `pwm_enable` existed (tests/flying_start.rs and the unit tests check that
    // output), so that a baseline from older code still compares
    let text = format!("{o:?}");
    let text = text
        .replace(", pwm_enable: true", "")
        .replace(", pwm_enable: false", "");
    h.bytes(text.as_bytes());
}

/// Run `jobs` on two threads; the lines come back in the jobs' order.
fn parallel(jobs: Vec<(String, Box<dyn FnOnce() -> Fnv + Send>)>) -> Vec<String> {
    let n = jobs.len();
    let (tx, rx) = mpsc::channel();
    let queue = std::sync::Mutex::new(jobs.into_iter().enumerate().collect::<Vec<_>>());
    std::thread::scope(|s| {
        for _ in 0..2 {
            let tx = tx.clone();
            let queue = &queue;
            s.spawn(move || loop {
                let job = queue.lock().unwrap().pop();
                let Some((i, (name, f))) = job else { break };
                tx.send((i, line(&name, f()))).unwrap();
            });
        }
    });
    drop(tx);
    let mut out: Vec<(usize, String)> = rx.iter().collect();
    assert_eq!(out.len(), n);
    out.sort();
    out.into_iter().map(|(_, l)| l).collect()
}

type Job = (String, Box<dyn FnOnce() -> Fnv + Send>);

fn scenario_job(name: String, sc: Scenario) -> Job {
    (
        name,
        Box::new(move || {
            let mut h = Fnv::new();
            trace(&mut h, &sim::run(&sc).expect("scenario runs"));
            h
        }),
    )
}

/// Every scenario of docs/design.md §7 with each observer; the S8 family with the IFSMO.
fn scenario_jobs() -> Vec<Job> {
    use ifsmo_fmu::numeric::ObserverKind::*;
    let mut jobs = Vec::new();
    for &name in NAMES.iter().filter(|&&n| n != "S8") {
        for kind in [Ifsmo, Fsmo, SmoLpf] {
            let sc = Scenario::named(name, kind).expect("known scenario");
            jobs.push(scenario_job(format!("scenario/{name}/{kind:?}"), sc));
        }
    }
    for &n in &[1000.0, -1000.0] {
        for &a in S8_ANGLES_DEG {
            jobs.push(scenario_job(
                format!("scenario/S8/{a}/{n}"),
                Scenario::s8(a, n),
            ));
        }
    }
    jobs
}

fn motors() -> Vec<Motor> {
    Motor::load_dir(std::path::Path::new("packaging/motors")).unwrap()
}

/// The whole zoo as `packaging/zoo` runs it: every motor at 100 µs, and at 20 µs where the
/// rated electrical frequency exceeds 500 Hz; each with its 12 starts and the profile, plain and
/// with self-commissioning (`startup.mode = identify`).
fn zoo_jobs() -> Vec<Job> {
    let mut jobs: Vec<Job> = Vec::new();
    for m in motors() {
        let mut ts = vec![100e-6];
        if m.f_e_rated() > 500.0 {
            ts.push(20e-6);
        }
        for t_s in ts {
            let mut all = runs(&m, t_s, &[]).unwrap();
            all.extend(runs_identify(&m, t_s, &[]).unwrap());
            for r in all {
                jobs.push((
                    format!("zoo/{}/{t_s}/{}", r.scenario.name, r.identify),
                    Box::new(move || {
                        let mut h = Fnv::new();
                        let (tr, res) = run_one(&r).expect("zoo run");
                        trace(&mut h, &tr);
                        h.debug(&res);
                        h
                    }),
                ));
            }
        }
    }
    jobs
}

/// The realistic profile (switched 10 kHz inverter, blanking, noise) and auto tuning against a
/// switched inverter with and without compensation: every controller output and the plant's
/// currents and mechanical state of every sample.
fn realistic_jobs() -> Vec<Job> {
    /// name, controller, plant, inverter, sensor, speed (r/min), load (N·m), duration (s)
    type Case = (
        String,
        DriveParams,
        PlantParams,
        InverterParams,
        SensorParams,
        f64,
        f64,
        f64,
    );
    let mut cases: Vec<Case> = Vec::new();
    let (pl, inv, sen) = profiles::realistic_10k_plant();
    for rpm in [1000.0, 100.0] {
        cases.push((
            format!("realistic_10k/{rpm}"),
            profiles::realistic_10k(),
            pl,
            inv,
            sen,
            rpm,
            2.0,
            0.8,
        ));
    }
    for comp in [true, false] {
        let mut p = inverter_loop::auto_paper_motor();
        p.control.dead_time = 1e-6;
        p.control.dead_time_comp = comp;
        let inv = inverter_loop::switched(1e-6);
        let sen = SensorParams {
            noise_rms: 0.1,
            seed: 7,
            ..Default::default()
        };
        let plant = PlantParams {
            h_int: 10e-6,
            theta0: 2.5,
            ..Default::default()
        };
        cases.push((
            format!("realistic_auto/{comp}"),
            p,
            plant,
            inv,
            sen,
            1000.0,
            2.0,
            1.5,
        ));
    }
    cases
        .into_iter()
        .map(|(name, p, pl, inv, sen, rpm, load, dur)| -> Job {
            (
                name,
                Box::new(move || {
                    let mut h = Fnv::new();
                    let n = (dur / p.control.t_s).round() as usize;
                    let t_s = p.control.t_s;
                    inverter_loop::run(
                        p,
                        pl,
                        inv,
                        sen,
                        n,
                        rpm / sim::RAD_S_TO_RPM,
                        |t| if t > 0.4 { load } else { 0.0 },
                        |_, out, sys| {
                            outputs(&mut h, out);
                            h.f64s(&sys.i_meas());
                            let s = sys.plant.state();
                            h.debug(&s);
                        },
                    );
                    h.f64(t_s);
                    h
                }),
            )
        })
        .collect()
}

/// Self-commissioning of three motors in the core loop (drive + reference plant): every output,
/// every identification event, and the identified values.
fn identify_jobs() -> Vec<Job> {
    use ifsmo_fmu::numeric::math::frames::AlphaBeta;
    use ifsmo_fmu::numeric::{Drive, DriveInputs, Plant};
    let all = motors();
    ["paper", "industrial-2k2", "drone-dji2312-920kv"]
        .into_iter()
        .map(|name| -> Job {
            let m = all.iter().find(|m| m.name == name).unwrap().clone();
            (
                format!("identify/{name}"),
                Box::new(move || {
                    let mut h = Fnv::new();
                    let p = m.identify_params(100e-6, &[]).unwrap();
                    let t_s = p.control.t_s;
                    let mut drive = Drive::new(p).unwrap();
                    let mut plant = Plant::new(m.plant).unwrap();
                    let mut u = AlphaBeta::ZERO;
                    let speed_ref = 0.5 * m.n_rated_rpm() / sim::RAD_S_TO_RPM;
                    for _ in 0..(4.0 / t_s) as usize {
                        let inp = DriveInputs {
                            i_abc: plant.i_abc(),
                            u_dc: m.u_dc,
                            speed_ref,
                            enable: true,
                        };
                        let out = *drive.step(&inp).unwrap();
                        outputs(&mut h, &out);
                        h.debug(&drive.id_event());
                        plant.step_ab(u, 0.0, t_s);
                        u = out.u_ab;
                        h.debug(&plant.state());
                    }
                    h.debug(&drive.identified());
                    h
                }),
            )
        })
        .collect()
}

/// Every Real, Integer and Boolean variable of an instance, by the glue's getters.
unsafe fn all_values<M: Model>(h: &mut Fnv, c: fmi2Component) {
    for v in M::vars() {
        unsafe {
            match v.ty {
                VarType::Real => {
                    let mut x = [0.0];
                    assert_eq!(glue::get_real::<M>(c, &v.vr, 1, x.as_mut_ptr()), 0);
                    h.f64(x[0]);
                }
                VarType::Boolean => {
                    let mut x = [0];
                    assert_eq!(glue::get_boolean::<M>(c, &v.vr, 1, x.as_mut_ptr()), 0);
                    h.bytes(&x[0].to_le_bytes());
                }
                _ => {
                    let mut x = [0];
                    assert_eq!(glue::get_integer::<M>(c, &v.vr, 1, x.as_mut_ptr()), 0);
                    h.bytes(&x[0].to_le_bytes());
                }
            }
        }
    }
}

/// The serialised FMU state of an instance.
unsafe fn serialized<M: Model>(c: fmi2Component) -> Vec<u8> {
    unsafe {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(glue::get_fmu_state::<M>(c, &mut s), 0);
        let mut n = 0usize;
        assert_eq!(glue::serialized_fmu_state_size::<M>(c, s, &mut n), 0);
        let mut buf = vec![0u8; n];
        assert_eq!(
            glue::serialize_fmu_state::<M>(c, s, buf.as_mut_ptr().cast(), n),
            0
        );
        assert_eq!(glue::free_fmu_state::<M>(c, &mut s), 0);
        buf
    }
}

/// The two FMUs through the glue at their defaults (auto tuning, I/f start) at h = T_s with a
/// speed step and a load step: every exchanged value, every variable and the serialised FMU
/// states at three instants, and the run continued from a restored state.
fn glue_job(startup_identify: bool) -> Job {
    (
        format!("glue/identify={startup_identify}"),
        Box::new(move || unsafe {
            let mut h = Fnv::new();
            let c = new_instance::<Controller>("digest", &[]);
            let pl = new_instance::<PlantModel>("digest", &[]);
            if startup_identify {
                assert_eq!(glue::reset::<Controller>(c), 0);
                assert_eq!(
                    glue::setup_experiment::<Controller>(c, 0, 0.0, 0.0, 0, 0.0),
                    0
                );
                assert_eq!(glue::enter_initialization_mode::<Controller>(c), 0);
                let vr = vrs::<Controller>(&["startup.mode"]);
                let e = Controller::vars()
                    .iter()
                    .find(|v| v.name == "startup.mode")
                    .unwrap();
                let VarType::Enumeration(en) = e.ty else {
                    panic!("startup.mode enum")
                };
                let code = en.value_of("identify").unwrap();
                assert_eq!(glue::set_integer::<Controller>(c, vr.as_ptr(), 1, &code), 0);
                assert_eq!(glue::exit_initialization_mode::<Controller>(c), 0);
            }
            let mut t_s = [0.0];
            let ts_vr = vrs::<Controller>(&["control.Ts"]);
            assert_eq!(
                glue::get_real::<Controller>(c, ts_vr.as_ptr(), 1, t_s.as_mut_ptr()),
                0
            );
            let t_s = t_s[0];
            let en = vrs::<Controller>(&["enable"]);
            assert_eq!(
                glue::set_boolean::<Controller>(c, en.as_ptr(), 1, &fmi2True),
                0
            );
            let c_in = vrs::<Controller>(&["i_a", "i_b", "i_c", "u_dc", "speed_ref"]);
            let c_out = vrs::<Controller>(&["u_a", "u_b", "u_c", "theta_est", "speed_est"]);
            let p_in = vrs::<PlantModel>(&["u_a", "u_b", "u_c", "load_torque"]);
            let p_out = vrs::<PlantModel>(&["i_a", "i_b", "i_c", "theta_e", "omega_m"]);
            let dur = if startup_identify { 4.0 } else { 0.6 };
            let n = (dur / t_s).round() as usize;
            // samples k0..k1 from the exchanged values `io` (controller outputs, plant outputs)
            let run = |k0: usize, k1: usize, io: &mut ([f64; 5], [f64; 5]), h: &mut Fnv| {
                let (o, y) = io;
                for k in k0..k1 {
                    let t = k as f64 * t_s;
                    let n_ref = if t < 0.3 * dur { 50.0 } else { 100.0 };
                    let load = if t < 0.6 * dur { 0.0 } else { 2.0 };
                    let x = [y[0], y[1], y[2], 300.0, n_ref];
                    assert_eq!(
                        glue::set_real::<Controller>(c, c_in.as_ptr(), 5, x.as_ptr()),
                        0
                    );
                    let s = glue::do_step::<Controller>(c, t, t_s, 1);
                    h.bytes(&(s as i32).to_le_bytes());
                    let u = [o[0], o[1], o[2], load];
                    assert_eq!(
                        glue::set_real::<PlantModel>(pl, p_in.as_ptr(), 4, u.as_ptr()),
                        0
                    );
                    assert_eq!(glue::do_step::<PlantModel>(pl, t, t_s, 1), 0);
                    assert_eq!(
                        glue::get_real::<Controller>(c, c_out.as_ptr(), 5, o.as_mut_ptr()),
                        0
                    );
                    assert_eq!(
                        glue::get_real::<PlantModel>(pl, p_out.as_ptr(), 5, y.as_mut_ptr()),
                        0
                    );
                    h.f64s(o);
                    h.f64s(y);
                }
            };
            let mut io = ([0.0; 5], [0.0; 5]);
            run(0, n / 2, &mut io, &mut h);
            let (sc, sp) = (serialized::<Controller>(c), serialized::<PlantModel>(pl));
            h.bytes(&sc);
            h.bytes(&sp);
            all_values::<Controller>(&mut h, c);
            all_values::<PlantModel>(&mut h, pl);
            let mid = io;
            let mut second = Fnv::new();
            run(n / 2, n, &mut io, &mut second);
            h.bytes(&serialized::<Controller>(c));
            h.bytes(&serialized::<PlantModel>(pl));
            all_values::<Controller>(&mut h, c);
            all_values::<PlantModel>(&mut h, pl);
            // back to the middle through the serialised states: the second half again, the same
            let mut st: fmi2FMUstate = std::ptr::null_mut();
            let len = sc.len();
            assert_eq!(
                glue::deserialize_fmu_state::<Controller>(c, sc.as_ptr().cast(), len, &mut st),
                0
            );
            assert_eq!(glue::set_fmu_state::<Controller>(c, st), 0);
            assert_eq!(glue::free_fmu_state::<Controller>(c, &mut st), 0);
            let len = sp.len();
            assert_eq!(
                glue::deserialize_fmu_state::<PlantModel>(pl, sp.as_ptr().cast(), len, &mut st),
                0
            );
            assert_eq!(glue::set_fmu_state::<PlantModel>(pl, st), 0);
            assert_eq!(glue::free_fmu_state::<PlantModel>(pl, &mut st), 0);
            let mut again = Fnv::new();
            io = mid;
            run(n / 2, n, &mut io, &mut again);
            assert_eq!(second.0, again.0, "a restored state continues identically");
            h.bytes(&second.0.to_le_bytes());
            all_values::<Controller>(&mut h, c);
            all_values::<PlantModel>(&mut h, pl);
            glue::free_instance::<Controller>(c);
            glue::free_instance::<PlantModel>(pl);
            h
        }),
    )
}

/// The committed modelDescription files and everything generated from the variable tables.
fn descriptions() -> Vec<String> {
    let mut out = Vec::new();
    let mut h = Fnv::new();
    for f in ["IfsmoController.xml", "SpmsmPlant.xml"] {
        h.bytes(&std::fs::read(format!("modelDescription/{f}")).unwrap());
    }
    out.push(line("modelDescription/*.xml", h));
    let mut h = Fnv::new();
    h.bytes(model_description::<Controller>().as_bytes());
    h.bytes(model_description::<PlantModel>().as_bytes());
    h.bytes(index_html::<Controller>().as_bytes());
    h.bytes(index_html::<PlantModel>().as_bytes());
    h.bytes(Controller::guid().as_bytes());
    h.bytes(PlantModel::guid().as_bytes());
    for (name, text) in profiles::files() {
        h.bytes(name.as_bytes());
        h.bytes(text.as_bytes());
    }
    out.push(line("generated/xml+html+guid+profiles", h));
    out
}

#[test]
#[ignore = "digests for comparing two versions (packaging/behaviour-digest), not assertions"]
fn behaviour_digest() {
    let mut jobs = scenario_jobs();
    jobs.extend(zoo_jobs());
    jobs.extend(realistic_jobs());
    jobs.extend(identify_jobs());
    jobs.push(glue_job(false));
    jobs.push(glue_job(true));
    let mut lines = descriptions();
    lines.extend(parallel(jobs));
    let mut all = Fnv::new();
    println!(); // the harness's "test behaviour_digest ..." stands on its own line
    for l in &lines {
        println!("{l}");
        all.bytes(l.as_bytes());
    }
    println!("{}", line("ALL", all));
}
