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

criterion_group!(benches, core_step, abi);
criterion_main!(benches);
