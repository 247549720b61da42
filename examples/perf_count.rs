//! The regions `packaging/perf-count` counts instructions of under callgrind. Each mode sets up
//! a recorded closed loop outside the count (see benches/common), then runs one region
//! `N` times inside `perf_region`, the one function callgrind collects
//! (`--toggle-collect=perf_region`). Everything is deterministic, so the counts are exact and
//! repeat to the instruction.
//!
//! ```text
//! cargo build --release --example perf_count   (the ABI modes need packaging/build-fmu first)
//! valgrind --tool=callgrind --toggle-collect=perf_region target/release/examples/perf_count MODE
//! ```
//!
//! Modes: `empty` (the region's own loop, subtracted from the in-process rows), `plain` (the
//! plain reference loop), `core_1us`, `core_100us` (`Drive::step`, IFSMO, paper and digital-10k
//! profiles), `core_auto_1us` (the FMU's defaults: auto tuning), `model_1us` (the controller model's `do_step` with h = T_s, no C ABI), `plant_1us`, `plant_100us` (`Plant::step_ab` per communication step of each
//! profile's plant), `plant_100us_10us` (the same with ten exponential 10 µs sub-steps), `abi` (fmi2SetReal of 5
//! inputs, fmi2DoStep with h = T_s, fmi2GetReal of 5 outputs through the C ABI of
//! target/release/libIfsmoController.so, paper profile), `dostep_1000` (one fmi2DoStep over
//! 1000 samples after restoring the locked state), and `abi_defaults`, `dostep_1000_defaults`
//! (the same two at the FMU's defaults, the plant's J given). The first line printed is `n = N`, the
//! number of region runs, and for the plant rows `substeps = S` (sub-steps per run).

#[path = "../benches/common/mod.rs"]
mod common;

use common::{plain_sample, RawFmu, Trace, INPUTS, RING, SPEED_REF};
use ifsmo_fmu::model::controller::Controller;
use ifsmo_fmu::model::profiles::digital_10k_plant;
use ifsmo_fmu::model::{var_by_name, Model, VarType};
use ifsmo_fmu::numeric::{Drive, DriveParams, IntegrationMethod, Plant, PlantParams};
use std::hint::black_box;
use std::path::Path;

/// The counted region: `f(0)`, …, `f(n - 1)`.
#[no_mangle]
#[inline(never)]
pub fn perf_region(n: usize, f: &mut dyn FnMut(usize)) {
    for i in 0..n {
        f(i);
    }
}

/// The outputs a master reads every sample.
const OUTPUTS: [&str; 5] = ["u_a", "u_b", "u_c", "speed_est", "theta_est"];

fn vrs(names: &[&str]) -> Vec<u32> {
    names
        .iter()
        .map(|n| var_by_name::<Controller>(n).expect(n).vr)
        .collect()
}

/// The controller FMU binary at the paper profile (tuning.mode = manual) or, with `defaults`, at
/// the FMU's defaults with the plant's J given (as the `core_auto_1us` trace), stepped through
/// the C ABI for the trace's `warm` samples, so that it is in the locked state of the ring's
/// start.
fn locked_controller(tr: &Trace, defaults: bool) -> RawFmu {
    // PERF_COUNT_LIB_DIR: another build of the binary (e.g. one with debug info, for
    // callgrind_annotate of the source lines)
    let dir = std::env::var("PERF_COUNT_LIB_DIR")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/target/release").into());
    let so = Path::new(&dir).join("libIfsmoController.so");
    assert!(
        so.exists(),
        "{} missing: run packaging/build-fmu first",
        so.display()
    );
    let fmu = RawFmu::load(&so, &Controller::guid());
    let mode = var_by_name::<Controller>("tuning.mode").unwrap();
    let VarType::Enumeration(e) = mode.ty else {
        panic!("tuning.mode is an enumeration")
    };
    let manual = e.value_of("manual").unwrap();
    let j = var_by_name::<Controller>("motor.J").unwrap();
    // SAFETY: an instance of the controller in Initialization Mode; one value each.
    unsafe {
        if defaults {
            assert_eq!((fmu.set_real)(fmu.comp, &j.vr, 1, &tr.params.motor.j), 0);
        } else {
            assert_eq!((fmu.set_integer)(fmu.comp, &mode.vr, 1, &manual), 0);
        }
    }
    fmu.exit_init();
    let inputs = vrs(&INPUTS);
    let t_s = tr.params.control.t_s;
    for k in 0..tr.warm {
        let v = tr.fmu_values(k);
        // SAFETY: 5 references and 5 values.
        unsafe {
            assert_eq!((fmu.set_real)(fmu.comp, inputs.as_ptr(), 5, v.as_ptr()), 0);
            assert_eq!((fmu.do_step)(fmu.comp, k as f64 * t_s, t_s, 1), 0);
        }
    }
    fmu
}

fn main() {
    let mode = std::env::args().nth(1).expect("usage: perf_count MODE");
    let paper = || Trace::record(DriveParams::default(), PlantParams::default(), 30_000);
    let digital = || Trace::record(DriveParams::digital_10k(), digital_10k_plant(), 30_000);
    // the FMU's defaults: the paper's motor with auto tuning (J known, so that the recorded loop
    // settles like the manual one)
    let defaults = || {
        let mut p = Controller::default().params;
        p.motor.j = PlantParams::default().j;
        Trace::record(p, PlantParams::default(), 30_000)
    };
    let plant_row = |tr: Trace, plant: PlantParams| {
        let mut pl = Plant::new(plant).unwrap();
        pl.set_state(tr.plant_start);
        let ring = &tr.u_ab[tr.warm..];
        let t_s = tr.params.control.t_s;
        println!("n = {RING}");
        println!("substeps = {}", (t_s / plant.h_int).ceil().max(1.0) as u64);
        perf_region(RING, &mut |i| pl.step_ab(black_box(ring[i]), 0.0, t_s));
        black_box(pl.state());
    };
    let core_row = |tr: Trace| {
        assert!(tr.locked, "the recorded loop must be locked");
        let mut d = Drive::new(tr.params).unwrap();
        d.set_state(tr.start);
        let ring = tr.ring();
        println!("n = {RING}");
        perf_region(RING, &mut |i| {
            black_box(d.step(black_box(&ring[i])).unwrap().u_ab);
        });
    };
    match mode.as_str() {
        "empty" => {
            println!("n = {RING}");
            perf_region(RING, &mut |i| {
                black_box(i);
            });
        }
        "plain" => {
            let tr = paper();
            let mut x = tr.plain_start();
            let ring = tr.ring();
            println!("n = {RING}");
            perf_region(RING, &mut |i| {
                black_box(plain_sample(&mut x, black_box(ring[i].i_abc), SPEED_REF));
            });
        }
        "core_1us" => core_row(paper()),
        "core_auto_1us" => core_row(defaults()),
        "core_100us" => core_row(digital()),
        "plant_1us" => {
            let tr = paper();
            let p = tr.plant;
            plant_row(tr, p)
        }
        "plant_100us" => {
            let tr = digital();
            let p = tr.plant;
            plant_row(tr, p)
        }
        "plant_100us_10us" => {
            let tr = digital();
            // for comparison, the profile's plant before the one-step methods: ten exponential
            // sub-steps
            let p = PlantParams {
                h_int: 10e-6,
                method: IntegrationMethod::Exponential,
                ..tr.plant
            };
            plant_row(tr, p)
        }
        "model_1us" => {
            // the controller model through the Model trait, without the C ABI (what the glue's
            // fmi2DoStep wraps): inputs written to the model, one do_step of h = T_s
            let tr = paper();
            assert!(tr.locked, "the recorded loop must be locked");
            let mut m = Controller {
                params: tr.params,
                ..Default::default()
            };
            m.start(0.0).unwrap();
            m.drive.set_state(tr.start);
            let t_s = tr.params.control.t_s;
            println!("n = {RING}");
            perf_region(RING, &mut |i| {
                let k = tr.warm + i;
                m.inputs = *black_box(&tr.inputs[k]);
                black_box(m.do_step(k as f64 * t_s, t_s)).unwrap();
            });
        }
        "abi" => abi_row(paper(), false),
        "abi_defaults" => abi_row(defaults(), true),
        "dostep_1000" => dostep_1000_row(paper(), false),
        "dostep_1000_defaults" => dostep_1000_row(defaults(), true),
        m => panic!("unknown mode {m}"),
    }
}

/// fmi2SetReal of 5 inputs, fmi2DoStep with h = T_s, fmi2GetReal of 5 outputs, per sample of
/// the trace's ring, through the C ABI.
fn abi_row(tr: Trace, defaults: bool) {
    assert!(tr.locked, "the recorded loop must be locked");
    let fmu = locked_controller(&tr, defaults);
    let (inputs, outputs) = (vrs(&INPUTS), vrs(&OUTPUTS));
    let t_s = tr.params.control.t_s;
    let mut out = [0.0; 5];
    let mut failed = false;
    println!("n = {RING}");
    perf_region(RING, &mut |i| {
        let k = tr.warm + i;
        let v = tr.fmu_values(k);
        // SAFETY: 5 references and 5 values each way.
        unsafe {
            (fmu.set_real)(fmu.comp, inputs.as_ptr(), 5, black_box(v.as_ptr()));
            failed |= (fmu.do_step)(fmu.comp, k as f64 * t_s, t_s, 1) != 0;
            (fmu.get_real)(fmu.comp, outputs.as_ptr(), 5, out.as_mut_ptr());
        }
        black_box(out[0]);
    });
    assert!(!failed, "an fmi2DoStep failed");
}

/// One fmi2DoStep over 1000 samples after restoring the locked state, inputs held.
fn dostep_1000_row(tr: Trace, defaults: bool) {
    let fmu = locked_controller(&tr, defaults);
    let (inputs, outputs) = (vrs(&INPUTS), vrs(&OUTPUTS));
    let t_s = tr.params.control.t_s;
    let mut snap = std::ptr::null_mut();
    // SAFETY: the instance and a state pointer it fills.
    unsafe { assert_eq!((fmu.get_state)(fmu.comp, &mut snap), 0) };
    let held = tr.fmu_values(tr.warm);
    let t0 = tr.warm as f64 * t_s;
    let mut out = [0.0; 5];
    let mut failed = false;
    let n = 8;
    println!("n = {n}");
    println!("samples = 1000");
    perf_region(n, &mut |_| {
        // SAFETY: the state belongs to this instance; 5 references and values each way.
        unsafe {
            (fmu.set_state)(fmu.comp, snap);
            (fmu.set_real)(fmu.comp, inputs.as_ptr(), 5, black_box(held.as_ptr()));
            failed |= (fmu.do_step)(fmu.comp, t0, 1000.0 * t_s, 1) != 0;
            (fmu.get_real)(fmu.comp, outputs.as_ptr(), 5, out.as_mut_ptr());
        }
        black_box(out[0]);
    });
    assert!(!failed, "an fmi2DoStep failed");
    // SAFETY: freed once.
    unsafe { (fmu.free_state)(fmu.comp, &mut snap) };
}
