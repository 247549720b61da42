//! Cost of one controller sample: the core step per observer, the plant step, and one sample
//! through the C ABI of the packaged FMU (SetReal of the inputs, DoStep with h = T_s, GetReal of
//! the outputs) loaded by the fmi-rs importer, and per sample of a DoStep covering 1000 samples.
//!
//! `cargo bench --bench step` (the ABI rows need `packaging/build-fmu` first).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use fmi_rs::fmi2::log::Logger;
use fmi_rs::fmi2::types::{fmi2Status, fmi2True};
use fmi_rs::fmi2::{CS, FMU2};
use fmi_rs::model_description::fmi2::ModelDescription;
use ifsmo_fmu::core::{
    Drive, DriveInputs, DriveParams, IntegrationMethod, ObserverKind, Plant, PlantParams,
};
use std::path::Path;
use std::sync::Arc;

/// A drive brought to 1000 r/min in closed loop, so that the benchmark measures the locked
/// steady state, not the start.
fn running_drive(kind: ObserverKind) -> (Drive, Plant, DriveInputs) {
    let mut p = DriveParams::default();
    p.observer.kind = kind;
    let mut d = Drive::new(p).unwrap();
    let mut plant = Plant::new(PlantParams::default()).unwrap();
    let mut inp = DriveInputs {
        speed_ref: 104.72,
        ..Default::default()
    };
    let mut u = ifsmo_fmu::core::frames::AlphaBeta::ZERO;
    for _ in 0..30_000 {
        inp.i_abc = plant.i_abc();
        let o = *d.step(&inp).unwrap();
        plant.step_ab(u, 0.0, 1e-6);
        u = o.u_ab;
    }
    (d, plant, inp)
}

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
    let mut x = [0.0; 12];
    x[5] = 418.9;
    x[2] = -0.0;
    x[3] = 104.7;
    c.bench_function("reference/plain_loop_ifsmo", |b| {
        b.iter(|| black_box(plain_sample(&mut x, black_box([3.0, -1.5, -1.5]), 104.72)))
    });
}

fn core_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("core_step");
    for kind in [
        ObserverKind::Ifsmo,
        ObserverKind::Fsmo,
        ObserverKind::SmoLpf,
    ] {
        let (mut d, _, inp) = running_drive(kind);
        g.bench_function(format!("{kind:?}"), |b| {
            b.iter(|| {
                let o = d.step(black_box(&inp)).unwrap();
                black_box(o.u_ab);
            })
        });
    }
    let (_, plant, _) = running_drive(ObserverKind::Ifsmo);
    let mut rk4 = Plant::new(PlantParams {
        method: IntegrationMethod::Rk4,
        ..*plant.params()
    })
    .unwrap();
    rk4.set_state(*plant.state());
    g.bench_function("plant_rk4_1us", |b| {
        b.iter(|| rk4.step(black_box([10.0, -5.0, -5.0]), 0.0, 1e-6))
    });
    let mut exp = Plant::new(PlantParams {
        method: IntegrationMethod::Exponential,
        ..*plant.params()
    })
    .unwrap();
    exp.set_state(*plant.state());
    g.bench_function("plant_exp_1us", |b| {
        b.iter(|| exp.step(black_box([10.0, -5.0, -5.0]), 0.0, 1e-6))
    });
    // One 100 µs sample of the digital-10k profile's plant (its integration_step).
    let mut exp100 = Plant::new(ifsmo_fmu::model::profiles::digital_10k_plant()).unwrap();
    exp100.set_state(*plant.state());
    g.bench_function("plant_exp_100us", |b| {
        b.iter(|| exp100.step(black_box([10.0, -5.0, -5.0]), 0.0, 100e-6))
    });
    // The same with one sub-step per sample (integration_step = 100 µs), for comparison.
    let mut exp100_1 = Plant::new(PlantParams {
        h_int: 100e-6,
        ..ifsmo_fmu::model::profiles::digital_10k_plant()
    })
    .unwrap();
    exp100_1.set_state(*plant.state());
    g.bench_function("plant_exp_100us_1sub", |b| {
        b.iter(|| exp100_1.step(black_box([10.0, -5.0, -5.0]), 0.0, 100e-6))
    });
    g.finish();
}

struct Quiet;
impl Logger for Quiet {
    fn log_call(&self, _: fmi2Status, _: &str) {}
    fn log_message(&self, _: fmi2Status, _: &str, _: &str) {}
}

/// The packaged controller FMU extracted into a fresh directory, with the value references of
/// the inputs a master sets and the outputs it reads each sample; None before packaging.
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
    let inputs = vrs(&["i_a", "i_b", "i_c", "u_dc", "speed_ref"]);
    let outputs = vrs(&[
        "u_a",
        "u_b",
        "u_c",
        "theta_est",
        "speed_est",
        "e_alpha_est",
        "e_beta_est",
    ]);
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
    let t_s = 1e-6;
    let mut t = 0.0;
    let mut k: u64 = 0;
    let mut out = [0.0; 7];
    let mut g = c.benchmark_group("abi");
    g.bench_function("sample_h_eq_Ts", |b| {
        b.iter(|| {
            fmu.setReal(&inputs, black_box(&[3.0, -1.5, -1.5, 300.0, 104.72]));
            fmu.doStep(t, t_s, fmi2True);
            fmu.getReal(&outputs, &mut out);
            k += 1;
            t = k as f64 * t_s;
            black_box(out[0]);
        })
    });
    g.bench_function("doStep_1000_samples", |b| {
        b.iter(|| {
            fmu.setReal(&inputs, black_box(&[3.0, -1.5, -1.5, 300.0, 104.72]));
            fmu.doStep(t, 1000.0 * t_s, fmi2True);
            fmu.getReal(&outputs, &mut out);
            k += 1000;
            t = k as f64 * t_s;
            black_box(out[0]);
        })
    });
    g.finish();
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
        let t_s = 1e-6;
        let mut k: u64 = 0;
        let mut out = [0.0f64; 7];
        let vals = [3.0, -1.5, -1.5, 300.0, 104.72];
        c.bench_function("abi_raw/sample_h_eq_Ts", |b| {
            b.iter(|| {
                let t = k as f64 * t_s;
                set_real(comp, inputs.as_ptr(), 5, black_box(vals.as_ptr()));
                do_step(comp, t, t_s, 1);
                get_real(comp, outputs.as_ptr(), 7, out.as_mut_ptr());
                k += 1;
                black_box(out[0]);
            })
        });
        free(comp);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, reference, core_step, abi, abi_raw);
criterion_main!(benches);
