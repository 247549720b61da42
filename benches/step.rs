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
use ifsmo_fmu::core::{Drive, DriveInputs, DriveParams, ObserverKind, Plant, PlantParams};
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
    let (_, mut plant, _) = running_drive(ObserverKind::Ifsmo);
    g.bench_function("plant_rk4_1us", |b| {
        b.iter(|| plant.step(black_box([10.0, -5.0, -5.0]), 0.0, 1e-6))
    });
    g.finish();
}

struct Quiet;
impl Logger for Quiet {
    fn log_call(&self, _: fmi2Status, _: &str) {}
    fn log_message(&self, _: fmi2Status, _: &str, _: &str) {}
}

fn abi(c: &mut Criterion) {
    let fmu_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fmu/IfsmoController.fmu");
    if !fmu_file.exists() {
        eprintln!("skipping ABI benchmarks: run packaging/build-fmu first");
        return;
    }
    let dir = std::env::temp_dir().join(format!("ifsmo-bench-{}", std::process::id()));
    fmi_rs::zip::extract_zip_archive(&fmu_file, &dir).unwrap();
    let md = ModelDescription::from_path(&dir.join("modelDescription.xml")).unwrap();
    let vr = |n: &str| md.variable_by_name(n).unwrap().valueReference;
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
    let inputs: Vec<u32> = ["i_a", "i_b", "i_c", "u_dc", "speed_ref"]
        .iter()
        .map(|n| vr(n))
        .collect();
    let outputs: Vec<u32> = [
        "u_a",
        "u_b",
        "u_c",
        "theta_est",
        "speed_est",
        "e_alpha_est",
        "e_beta_est",
    ]
    .iter()
    .map(|n| vr(n))
    .collect();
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
    let dir = std::env::temp_dir().join(format!("ifsmo-bench-raw-{}", std::process::id()));
    let fmu_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fmu/IfsmoController.fmu");
    if !fmu_file.exists() {
        return;
    }
    fmi_rs::zip::extract_zip_archive(&fmu_file, &dir).unwrap();
    let md = ModelDescription::from_path(&dir.join("modelDescription.xml")).unwrap();
    let vr = |n: &str| md.variable_by_name(n).unwrap().valueReference;
    let inputs: Vec<u32> = ["i_a", "i_b", "i_c", "u_dc", "speed_ref"]
        .iter()
        .map(|n| vr(n))
        .collect();
    let outputs: Vec<u32> = [
        "u_a",
        "u_b",
        "u_c",
        "theta_est",
        "speed_est",
        "e_alpha_est",
        "e_beta_est",
    ]
    .iter()
    .map(|n| vr(n))
    .collect();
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

criterion_group!(benches, core_step, abi, abi_raw);
criterion_main!(benches);
