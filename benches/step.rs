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
use ifsmo_fmu::model::profiles::digital_10k_plant;
use ifsmo_fmu::numeric::{Drive, DriveParams, IntegrationMethod, ObserverKind, Plant, PlantParams};
use std::path::Path;
use std::sync::Arc;

mod common;

use common::{plain_sample, RawFmu, Trace, INPUTS, RING, SPEED_REF};

/// The outputs a master reads every sample.
const OUTPUTS: [&str; 7] = [
    "u_a",
    "u_b",
    "u_c",
    "theta_est",
    "speed_est",
    "e_alpha_est",
    "e_beta_est",
];

fn reference(c: &mut Criterion) {
    // The plain loop replays the paper-profile ring from the drive's state at its start.
    let tr = Trace::record(DriveParams::default(), PlantParams::default(), 30_000);
    assert!(tr.locked, "the paper-profile loop must be locked");
    let x0 = tr.plain_start();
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
    // digital-10k: its one coupled 100 µs sub-step, and for comparison ten exponential
    // sub-steps of 10 µs and one exponential 100 µs sub-step
    plant_row(&mut g, "plant_coupled_100us", digital, digital.plant);
    let exp = |h_int| PlantParams {
        h_int,
        method: IntegrationMethod::Exponential,
        ..digital.plant
    };
    plant_row(&mut g, "plant_exp_100us", digital, exp(10e-6));
    plant_row(&mut g, "plant_exp_100us_1sub", digital, exp(100e-6));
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
    let Some((dir, md, inputs, outputs)) = extracted_controller("raw") else {
        return;
    };
    let tr = Trace::record(DriveParams::default(), PlantParams::default(), 30_000);
    assert!(tr.locked, "the paper-profile loop must be locked");
    let fmu = RawFmu::load(&dir.join("binaries/linux64/IfsmoController.so"), &md.guid);
    fmu.exit_init();
    let comp = fmu.comp;
    let t_s = tr.params.control.t_s;
    // SAFETY: the instance of this library; 5 input and 7 output references and values.
    unsafe {
        for k in 0..tr.warm {
            let v = tr.fmu_values(k);
            (fmu.set_real)(comp, inputs.as_ptr(), 5, v.as_ptr());
            assert_eq!((fmu.do_step)(comp, k as f64 * t_s, t_s, 1), 0);
        }
        let mut snap = std::ptr::null_mut();
        assert_eq!((fmu.get_state)(comp, &mut snap), 0);
        let mut out = [0.0f64; 7];
        let mut i = 0;
        let mut failed = false;
        c.bench_function("abi_raw/sample_h_eq_Ts", |b| {
            b.iter(|| {
                if i == RING {
                    (fmu.set_state)(comp, snap);
                    i = 0;
                }
                let k = tr.warm + i;
                let v = tr.fmu_values(k);
                (fmu.set_real)(comp, inputs.as_ptr(), 5, black_box(v.as_ptr()));
                failed |= (fmu.do_step)(comp, k as f64 * t_s, t_s, 1) != 0;
                (fmu.get_real)(comp, outputs.as_ptr(), 7, out.as_mut_ptr());
                i += 1;
                black_box(out[0]);
            })
        });
        assert!(!failed, "an fmi2DoStep of the raw ABI row failed");
        (fmu.free_state)(comp, &mut snap);
    }
    drop(fmu);
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, reference, core_step, abi, abi_raw);
criterion_main!(benches);
