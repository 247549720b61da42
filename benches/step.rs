//! Cost of one controller sample: the core step per observer and sample period, the plant step,
//! one sample through the C ABI of the packaged FMU (SetReal of the inputs, DoStep with h = T_s,
//! GetReal of the outputs) from a C-like host and through the fmi-rs importer, per sample of a
//! DoStep covering 1000 samples, and the plain reference loop the ratios refer to.
//!
//! Every controller row replays the same recorded closed loop: the drive and the plant run in
//! process until the drive is locked at 1000 r/min, then the controller's inputs of the next
//! `RING` samples are recorded. A row restores the controller's state at the start of the ring
//! and feeds it those inputs, so it runs exactly the locked steady state of the closed loop
//! (with frozen inputs the observer would leave it within a few samples and a row would time a
//! saturated, unrepresentative regime).
//!
//! `cargo bench --bench step` (the ABI rows need `packaging/build-fmu` first);
//! `packaging/perf-table` prints the rows with their ratios and issue 7's targets.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fmi_rs::fmi2::log::Logger;
use fmi_rs::fmi2::types::{fmi2FMUstate, fmi2Status, fmi2True};
use fmi_rs::fmi2::{CS, FMU2};
use fmi_rs::model_description::fmi2::ModelDescription;
use ifsmo_fmu::core::frames::AlphaBeta;
use ifsmo_fmu::core::{
    Drive, DriveInputs, DriveParams, DriveState, IntegrationMethod, ObserverKind, Plant,
    PlantParams, PlantState,
};
use ifsmo_fmu::model::profiles::digital_10k_plant;
use std::path::Path;
use std::sync::Arc;

/// Samples replayed per row before the state is restored.
const RING: usize = 4096;
/// 1000 r/min (mechanical rad/s).
const SPEED_REF: f64 = 104.72;

/// A recorded closed loop: the controller inputs of `warm` samples from standstill to the locked
/// state, followed by `RING` samples in it, and the drive's state at the start of the ring.
struct Trace {
    params: DriveParams,
    warm: usize,
    inputs: Vec<DriveInputs>,
    start: DriveState,
    /// The plant: its parameters, the voltage it was given at every sample, its state at the
    /// start of the ring.
    plant: PlantParams,
    u_ab: Vec<AlphaBeta>,
    plant_start: PlantState,
    /// Locked at both ends of the ring.
    locked: bool,
}

impl Trace {
    /// Drive and plant at 1000 r/min; `warm` samples must reach the locked state.
    fn record(params: DriveParams, plant_params: PlantParams, warm: usize) -> Self {
        let t_s = params.control.t_s;
        let mut d = Drive::new(params).unwrap();
        let mut plant = Plant::new(plant_params).unwrap();
        let mut inputs = Vec::with_capacity(warm + RING);
        let mut u_ab = Vec::with_capacity(warm + RING);
        let mut start = *d.state();
        let mut plant_start = *plant.state();
        let mut u = AlphaBeta::ZERO;
        for k in 0..warm + RING {
            if k == warm {
                start = *d.state();
                plant_start = *plant.state();
            }
            let inp = DriveInputs {
                i_abc: plant.i_abc(),
                speed_ref: SPEED_REF,
                ..Default::default()
            };
            inputs.push(inp);
            let o = *d.step(&inp).unwrap();
            plant.step_ab(u, 0.0, t_s);
            u_ab.push(u);
            u = o.u_ab;
        }
        Trace {
            params,
            warm,
            inputs,
            start,
            plant: plant_params,
            u_ab,
            plant_start,
            locked: d.outputs().observer_locked && start.out.observer_locked,
        }
    }

    fn ring(&self) -> &[DriveInputs] {
        &self.inputs[self.warm..]
    }

    /// The FMU's input values of sample k (the order of `INPUTS`).
    fn fmu_values(&self, k: usize) -> [f64; 5] {
        let i = &self.inputs[k];
        [i.i_abc[0], i.i_abc[1], i.i_abc[2], i.u_dc, i.speed_ref]
    }
}

/// The FMU inputs a master sets and the outputs it reads every sample.
const INPUTS: [&str; 5] = ["i_a", "i_b", "i_c", "u_dc", "speed_ref"];
const OUTPUTS: [&str; 7] = [
    "u_a",
    "u_b",
    "u_c",
    "theta_est",
    "speed_est",
    "e_alpha_est",
    "e_beta_est",
];

/// The baseline the ratios refer to (issue 7): one IFSMO controller sample written as plainly as
/// possible — the same arithmetic as `Drive::step` in the locked steady state (Clarke, Park,
/// speed and current PI, inverse Park, SVPWM, IFSMO current/EMF update with powf and tanh, EMF
/// rotation, normalised PLL with asin), no structs, no checks, no supervision.
#[inline(never)]
fn plain_sample(x: &mut [f64; 12], i_abc: [f64; 3], speed_ref: f64) -> [f64; 3] {
    let (r, l, psi, p, ts) = (0.205, 1e-4, 0.25, 4.0, 1e-6);
    let (k, m, chi, gam, delta) = (200.0, 125.0, 2.0, 0.6, 50.0);
    let (lam, wcrit) = (6000.0, 10.0);
    // x: i_hat a/b, e_hat a/b, theta, omega, int_speed, int_d, int_q, u_prev a/b, unused
    let ia = (2.0 / 3.0) * (i_abc[0] - 0.5 * i_abc[1] - 0.5 * i_abc[2]);
    let ib = (i_abc[1] - i_abc[2]) * 0.577_350_269_189_625_8;
    let (sn, cs) = x[4].sin_cos();
    let id = cs * ia + sn * ib;
    let iq = -sn * ia + cs * ib;
    let err_w = speed_ref - x[5] / p;
    x[6] += 62.5 * ts * err_w;
    let iq_ref = (0.5 * err_w + x[6]).clamp(-100.0, 100.0);
    let ed = cs * x[2] + sn * x[3];
    let eq = -sn * x[2] + cs * x[3];
    x[7] += 400.0 * ts * (0.0 - id);
    x[8] += 400.0 * ts * (iq_ref - iq);
    let ud = 0.3 * (0.0 - id) + x[7] + ed - x[5] * l * iq;
    let uq = 0.3 * (iq_ref - iq) + x[8] + eq + x[5] * l * id;
    let ua = cs * ud - sn * uq;
    let ub = sn * ud + cs * uq;
    let pa = ua;
    let pb = -0.5 * ua + 0.866_025_403_784_438_6 * ub;
    let pc = -0.5 * ua - 0.866_025_403_784_438_6 * ub;
    let u0 = -0.5 * (pa.max(pb).max(pc) + pa.min(pb).min(pc));
    let duty = [
        0.5 + (pa + u0) / 300.0,
        0.5 + (pb + u0) / 300.0,
        0.5 + (pc + u0) / 300.0,
    ];
    let gamma = |e: f64| {
        let s = e + chi * e.abs().powf(gam) * e.signum();
        if s.abs() >= delta {
            s.signum()
        } else {
            (std::f64::consts::PI * s / delta).tanh()
        }
    };
    let (ga, gb) = (gamma(x[0] - ia), gamma(x[1] - ib));
    let (ea, eb) = (x[2], x[3]);
    x[0] += ts / l * (-r * x[0] + x[9] - ea - k * ga);
    x[1] += ts / l * (-r * x[1] + x[10] - eb - k * gb);
    let (rs, rc) = (x[5] * ts).sin_cos();
    x[2] = rc * ea - rs * eb + m * ts / l * ga;
    x[3] = rs * ea + rc * eb + m * ts / l * gb;
    let eps = (-ea * cs - eb * sn) / (psi * x[5].abs().max(wcrit) * x[5].signum());
    let dth = eps.clamp(-1.0, 1.0).asin();
    let w = x[5];
    x[5] += ts * lam * lam * dth;
    x[4] = (x[4] + ts * (w + 2.0 * lam * dth)).rem_euclid(std::f64::consts::TAU);
    x[9] = ua;
    x[10] = ub;
    duty
}

fn reference(c: &mut Criterion) {
    // The plain loop replays the paper-profile ring from the drive's state at its start.
    let tr = Trace::record(DriveParams::default(), PlantParams::default(), 30_000);
    assert!(tr.locked, "the paper-profile loop must be locked");
    let st = &tr.start;
    let mut x0 = [0.0; 12];
    x0[0] = st.observer.i_hat.alpha;
    x0[1] = st.observer.i_hat.beta;
    x0[2] = st.observer.e_hat.alpha;
    x0[3] = st.observer.e_hat.beta;
    x0[4] = st.pll.theta;
    x0[5] = st.pll.omega;
    x0[6] = st.speed_pi.integral;
    x0[7] = st.current_pi.integral.d;
    x0[8] = st.current_pi.integral.q;
    x0[9] = st.u_applied.alpha;
    x0[10] = st.u_applied.beta;
    let mut x = x0;
    let ring = tr.ring();
    let mut i = 0;
    c.bench_function("reference/plain_loop_ifsmo", |b| {
        b.iter(|| {
            if i == ring.len() {
                x = x0;
                i = 0;
            }
            let d = plain_sample(&mut x, black_box(ring[i].i_abc), SPEED_REF);
            i += 1;
            black_box(d)
        })
    });
}

/// The profiles the core rows run: the paper's (T_s = 1 µs) and the sampled drive (100 µs,
/// plant sub-step 10 µs), each with the number of samples that reach the locked state.
fn profiles() -> [(&'static str, DriveParams, PlantParams, usize); 2] {
    [
        (
            "1us",
            DriveParams::default(),
            PlantParams::default(),
            30_000,
        ),
        (
            "100us",
            DriveParams::digital_10k(),
            digital_10k_plant(),
            30_000,
        ),
    ]
}

/// One plant row: `plant` replays the trace's voltages from its state at the ring's start.
fn plant_row(
    g: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    name: &str,
    tr: &Trace,
    plant: PlantParams,
) {
    let mut pl = Plant::new(plant).unwrap();
    pl.set_state(tr.plant_start);
    let ring = &tr.u_ab[tr.warm..];
    let t_s = tr.params.control.t_s;
    let mut i = 0;
    g.bench_function(name, |b| {
        b.iter(|| {
            if i == ring.len() {
                pl.set_state(tr.plant_start);
                i = 0;
            }
            pl.step_ab(black_box(ring[i]), 0.0, t_s);
            i += 1;
        })
    });
}

fn core_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("core_step");
    let mut traces = Vec::new();
    for (ts_name, base, plant, warm) in profiles() {
        for kind in [
            ObserverKind::Ifsmo,
            ObserverKind::Fsmo,
            ObserverKind::SmoLpf,
        ] {
            let mut p = base;
            p.observer.kind = kind;
            let tr = Trace::record(p, plant, warm);
            if !tr.locked {
                // (SMO+LPF at 100 µs does not hold lock at 1000 r/min: docs/tuning.md, S7a)
                eprintln!("skipping core_step/{kind:?}_{ts_name}: the recorded loop is not locked");
                continue;
            }
            let mut d = Drive::new(tr.params).unwrap();
            d.set_state(tr.start);
            let ring = tr.ring();
            let mut i = 0;
            g.bench_function(format!("{kind:?}_{ts_name}"), |b| {
                b.iter(|| {
                    if i == ring.len() {
                        d.set_state(tr.start);
                        i = 0;
                    }
                    let o = d.step(black_box(&ring[i])).unwrap();
                    i += 1;
                    black_box(o.u_ab);
                })
            });
            if kind == ObserverKind::Ifsmo {
                traces.push((ts_name, tr));
            }
        }
    }
    // The plant of the same closed loops, per controller sample.
    let trace = |name: &str| {
        &traces
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("the IFSMO loop at {name} is not locked"))
            .1
    };
    let (paper, digital) = (trace("1us"), trace("100us"));
    let rk4 = PlantParams {
        method: IntegrationMethod::Rk4,
        ..paper.plant
    };
    plant_row(&mut g, "plant_rk4_1us", paper, rk4);
    plant_row(&mut g, "plant_exp_1us", paper, paper.plant);
    // digital-10k: its integration_step of 10 µs, and one 100 µs sub-step for comparison
    plant_row(&mut g, "plant_exp_100us", digital, digital.plant);
    let one_sub = PlantParams {
        h_int: 100e-6,
        ..digital.plant
    };
    plant_row(&mut g, "plant_exp_100us_1sub", digital, one_sub);
    g.finish();
}

struct Quiet;
impl Logger for Quiet {
    fn log_call(&self, _: fmi2Status, _: &str) {}
    fn log_message(&self, _: fmi2Status, _: &str, _: &str) {}
}

/// The packaged controller FMU extracted into a fresh directory, with the value references of
/// `INPUTS` and `OUTPUTS`; None before packaging.
fn extracted_controller(
    tag: &str,
) -> Option<(std::path::PathBuf, ModelDescription, Vec<u32>, Vec<u32>)> {
    let fmu_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fmu/IfsmoController.fmu");
    if !fmu_file.exists() {
        eprintln!("skipping ABI benchmarks: run packaging/build-fmu first");
        return None;
    }
    let dir = std::env::temp_dir().join(format!("ifsmo-bench-{tag}-{}", std::process::id()));
    fmi_rs::zip::extract_zip_archive(&fmu_file, &dir).unwrap();
    let md = ModelDescription::from_path(&dir.join("modelDescription.xml")).unwrap();
    let vrs = |names: &[&str]| -> Vec<u32> {
        names
            .iter()
            .map(|n| md.variable_by_name(n).unwrap().valueReference)
            .collect()
    };
    let (inputs, outputs) = (vrs(&INPUTS), vrs(&OUTPUTS));
    Some((dir, md, inputs, outputs))
}

fn abi(c: &mut Criterion) {
    let Some((dir, md, inputs, outputs)) = extracted_controller("fmi-rs") else {
        return;
    };
    let fmu = FMU2::<CS>::new(
        &dir,
        "IfsmoController",
        "bench",
        &md.guid,
        false,
        false,
        false,
        Arc::new(Quiet),
        false,
    )
    .unwrap();
    fmu.setupExperiment(None, 0.0, None);
    fmu.enterInitializationMode();
    fmu.exitInitializationMode();
    // the FMU's start values are the paper profile: replay its recorded closed loop
    let tr = Trace::record(DriveParams::default(), PlantParams::default(), 30_000);
    assert!(tr.locked, "the paper-profile loop must be locked");
    let t_s = tr.params.control.t_s;
    let mut out = [0.0; 7];
    for k in 0..tr.warm {
        fmu.setReal(&inputs, &tr.fmu_values(k));
        assert_eq!(fmu.doStep(k as f64 * t_s, t_s, fmi2True), fmi2Status::Ok);
    }
    let mut snap: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(fmu.getFMUstate(&mut snap), fmi2Status::Ok);
    let mut i = 0;
    // a timed call that fails would be timed silently: remembered and asserted after the rows
    let mut failed = false;
    let mut g = c.benchmark_group("abi");
    g.bench_function("sample_h_eq_Ts", |b| {
        b.iter(|| {
            if i == RING {
                fmu.setFMUstate(snap);
                i = 0;
            }
            let k = tr.warm + i;
            fmu.setReal(&inputs, black_box(&tr.fmu_values(k)));
            failed |= fmu.doStep(k as f64 * t_s, t_s, fmi2True) != fmi2Status::Ok;
            fmu.getReal(&outputs, &mut out);
            i += 1;
            black_box(out[0]);
        })
    });
    // One DoStep over 1000 samples with the inputs of the ring's first sample held (a coarse
    // master): the state is restored before every call, so each one starts locked.
    let held = tr.fmu_values(tr.warm);
    let t0 = tr.warm as f64 * t_s;
    g.bench_function("doStep_1000_samples", |b| {
        b.iter(|| {
            fmu.setFMUstate(snap);
            fmu.setReal(&inputs, black_box(&held));
            failed |= fmu.doStep(t0, 1000.0 * t_s, fmi2True) != fmi2Status::Ok;
            fmu.getReal(&outputs, &mut out);
            black_box(out[0]);
        })
    });
    g.finish();
    assert!(!failed, "an fmi2DoStep of the ABI rows failed");
    fmu.freeFMUstate(&mut snap);
    drop(fmu);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The same sample through the raw C symbols (dlopen + function pointers, as a C host calls
/// them), without an importer crate's wrappers.
fn abi_raw(c: &mut Criterion) {
    use std::ffi::{c_char, c_int, c_void};
    type Comp = *mut c_void;
    #[repr(C)]
    struct Callbacks {
        // Declared with the one string argument our FMU passes ("%s", message): a Rust function
        // cannot be variadic; on x86-64 SysV the call through the variadic pointer is the same.
        logger: unsafe extern "C" fn(
            *mut c_void,
            *const c_char,
            c_int,
            *const c_char,
            *const c_char,
            *const c_char,
        ),
        alloc: *const c_void,
        free: *const c_void,
        step_finished: *const c_void,
        env: *mut c_void,
    }
    unsafe extern "C" fn quiet(
        _: *mut c_void,
        _: *const c_char,
        _: c_int,
        _: *const c_char,
        _: *const c_char,
        _: *const c_char,
    ) {
    }
    let Some((dir, md, inputs, outputs)) = extracted_controller("raw") else {
        return;
    };
    let tr = Trace::record(DriveParams::default(), PlantParams::default(), 30_000);
    assert!(tr.locked, "the paper-profile loop must be locked");
    // SAFETY: the library is our FMU; the signatures are those of FMI 2.0.
    unsafe {
        let lib =
            libloading::Library::new(dir.join("binaries/linux64/IfsmoController.so")).unwrap();
        let inst: libloading::Symbol<
            unsafe extern "C" fn(
                *const c_char,
                c_int,
                *const c_char,
                *const c_char,
                *const Callbacks,
                c_int,
                c_int,
            ) -> Comp,
        > = lib.get(b"fmi2Instantiate").unwrap();
        let setup: libloading::Symbol<
            unsafe extern "C" fn(Comp, c_int, f64, f64, c_int, f64) -> c_int,
        > = lib.get(b"fmi2SetupExperiment").unwrap();
        let enter: libloading::Symbol<unsafe extern "C" fn(Comp) -> c_int> =
            lib.get(b"fmi2EnterInitializationMode").unwrap();
        let exit: libloading::Symbol<unsafe extern "C" fn(Comp) -> c_int> =
            lib.get(b"fmi2ExitInitializationMode").unwrap();
        let set_real: libloading::Symbol<
            unsafe extern "C" fn(Comp, *const u32, usize, *const f64) -> c_int,
        > = lib.get(b"fmi2SetReal").unwrap();
        let get_real: libloading::Symbol<
            unsafe extern "C" fn(Comp, *const u32, usize, *mut f64) -> c_int,
        > = lib.get(b"fmi2GetReal").unwrap();
        let do_step: libloading::Symbol<unsafe extern "C" fn(Comp, f64, f64, c_int) -> c_int> =
            lib.get(b"fmi2DoStep").unwrap();
        let get_state: libloading::Symbol<unsafe extern "C" fn(Comp, *mut *mut c_void) -> c_int> =
            lib.get(b"fmi2GetFMUstate").unwrap();
        let set_state: libloading::Symbol<unsafe extern "C" fn(Comp, *mut c_void) -> c_int> =
            lib.get(b"fmi2SetFMUstate").unwrap();
        let free_state: libloading::Symbol<unsafe extern "C" fn(Comp, *mut *mut c_void) -> c_int> =
            lib.get(b"fmi2FreeFMUstate").unwrap();
        let free: libloading::Symbol<unsafe extern "C" fn(Comp)> =
            lib.get(b"fmi2FreeInstance").unwrap();
        let cb = Callbacks {
            logger: quiet,
            alloc: std::ptr::null(),
            free: std::ptr::null(),
            step_finished: std::ptr::null(),
            env: std::ptr::null_mut(),
        };
        let guid = std::ffi::CString::new(md.guid.clone()).unwrap();
        let comp = inst(
            c"raw".as_ptr(),
            1,
            guid.as_ptr(),
            std::ptr::null(),
            &cb,
            0,
            0,
        );
        assert!(!comp.is_null());
        assert_eq!(setup(comp, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(enter(comp), 0);
        assert_eq!(exit(comp), 0);
        let t_s = tr.params.control.t_s;
        for k in 0..tr.warm {
            let v = tr.fmu_values(k);
            set_real(comp, inputs.as_ptr(), 5, v.as_ptr());
            assert_eq!(do_step(comp, k as f64 * t_s, t_s, 1), 0);
        }
        let mut snap: *mut c_void = std::ptr::null_mut();
        assert_eq!(get_state(comp, &mut snap), 0);
        let mut out = [0.0f64; 7];
        let mut i = 0;
        let mut failed = false;
        c.bench_function("abi_raw/sample_h_eq_Ts", |b| {
            b.iter(|| {
                if i == RING {
                    set_state(comp, snap);
                    i = 0;
                }
                let k = tr.warm + i;
                let v = tr.fmu_values(k);
                set_real(comp, inputs.as_ptr(), 5, black_box(v.as_ptr()));
                failed |= do_step(comp, k as f64 * t_s, t_s, 1) != 0;
                get_real(comp, outputs.as_ptr(), 7, out.as_mut_ptr());
                i += 1;
                black_box(out[0]);
            })
        });
        assert!(!failed, "an fmi2DoStep of the raw ABI row failed");
        free_state(comp, &mut snap);
        free(comp);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, reference, core_step, abi, abi_raw);
criterion_main!(benches);
