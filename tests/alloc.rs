//! Allocation accounting with a counting global allocator: zero heap allocations per step (core
//! and through the FMI glue, with the Set/DoStep/Get calls a master makes every sample), and the
//! heap an instance holds.

use ifsmo_fmu::fmi2::glue;
use ifsmo_fmu::fmi2::types::*;
use ifsmo_fmu::model::controller::Controller;
use ifsmo_fmu::model::plant::PlantModel;
use ifsmo_fmu::model::Model;
use ifsmo_fmu::numeric::{Drive, DriveInputs, DriveParams, Plant, PlantParams};
use std::alloc::{GlobalAlloc, Layout, System};
use std::ffi::c_int;
use std::sync::atomic::{AtomicIsize, AtomicUsize, Ordering::SeqCst};

mod common;
use common::{new_instance, vrs};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
static BYTES: AtomicIsize = AtomicIsize::new(0);

thread_local! {
    /// Only the test's own thread is counted: the test harness's threads allocate when they
    /// like (a run under load counted two allocations of theirs inside the sample loop).
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn counted() -> bool {
    COUNTED.try_with(|c| c.get()).unwrap_or(false)
}

// SAFETY: forwards to the system allocator and only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if counted() {
            ALLOCS.fetch_add(1, SeqCst);
            BYTES.fetch_add(l.size() as isize, SeqCst);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        if counted() {
            BYTES.fetch_sub(l.size() as isize, SeqCst);
        }
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if counted() {
            ALLOCS.fetch_add(1, SeqCst);
            BYTES.fetch_add(n as isize, SeqCst);
            BYTES.fetch_sub(l.size() as isize, SeqCst);
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// Instantiate and initialize; returns the instance and the heap bytes it holds.
fn instance<M: Model>() -> (fmi2Component, usize) {
    let before = BYTES.load(SeqCst);
    let c = new_instance::<M>("a", &[]);
    (c, (BYTES.load(SeqCst) - before).max(0) as usize)
}

#[test]
fn no_allocation_per_step_and_small_instances() {
    COUNTED.with(|c| c.set(true));
    // core: drive + plant in closed loop
    let mut d = Drive::new(DriveParams::default()).unwrap();
    let mut p = Plant::new(PlantParams::default()).unwrap();
    let mut inp = DriveInputs {
        speed_ref: 104.7,
        ..Default::default()
    };
    let before = ALLOCS.load(SeqCst);
    for _ in 0..20_000 {
        inp.i_abc = p.i_abc();
        let u = d.step(&inp).unwrap().u_abc;
        p.step(u, 0.0, 1e-6);
    }
    let n_alloc = ALLOCS.load(SeqCst) - before;
    assert_eq!(n_alloc, 0, "core step allocates ({n_alloc} allocations)");

    // through the glue: what a master calls every sample
    let (c, c_bytes) = instance::<Controller>();
    let (pl, p_bytes) = instance::<PlantModel>();
    let c_in = vrs::<Controller>(&["i_a", "i_b", "i_c", "u_dc", "speed_ref"]);
    let c_out = vrs::<Controller>(&["u_a", "u_b", "u_c", "theta_est", "speed_est"]);
    let p_in = vrs::<PlantModel>(&["u_a", "u_b", "u_c", "load_torque"]);
    let p_out = vrs::<PlantModel>(&["i_a", "i_b", "i_c", "theta_e", "omega_m"]);
    let (mut y, mut o) = ([0.0; 5], [0.0; 5]);
    let mut before = ALLOCS.load(SeqCst);
    let mut at_start = 0;
    for k in 0..60_000u64 {
        if k == 1000 {
            // The first samples raise a logged event (the start-up phase becomes closed_loop
            // once the current sensors' offsets are measured, 64 samples or more): a log message
            // allocates, by design. From here on nothing may.
            at_start = ALLOCS.load(SeqCst) - before;
            before = ALLOCS.load(SeqCst);
        }
        let t = k as f64 * 1e-6;
        // SAFETY: live instances, arrays of the stated lengths.
        unsafe {
            let x = [y[0], y[1], y[2], 300.0, 104.7];
            assert_eq!(
                glue::set_real::<Controller>(c, c_in.as_ptr(), 5, x.as_ptr()),
                0
            );
            assert_eq!(glue::do_step::<Controller>(c, t, 1e-6, 1) as c_int, 0);
            let u = [o[0], o[1], o[2], 0.0];
            assert_eq!(
                glue::set_real::<PlantModel>(pl, p_in.as_ptr(), 4, u.as_ptr()),
                0
            );
            assert_eq!(glue::do_step::<PlantModel>(pl, t, 1e-6, 1), 0);
            assert_eq!(
                glue::get_real::<Controller>(c, c_out.as_ptr(), 5, o.as_mut_ptr()),
                0
            );
            assert_eq!(
                glue::get_real::<PlantModel>(pl, p_out.as_ptr(), 5, y.as_mut_ptr()),
                0
            );
        }
    }
    assert_eq!(
        ALLOCS.load(SeqCst) - before,
        0,
        "a sample through the glue allocates"
    );
    assert!(
        (o[4] * 60.0 / std::f64::consts::TAU - 1000.0).abs() < 20.0,
        "the loop ran: {o:?}"
    );
    println!(
        "heap per instance: controller {c_bytes} B, plant {p_bytes} B; {at_start} allocations for the start-up event"
    );
    assert!(
        at_start <= 16,
        "{at_start} allocations for one logged event"
    );
    // 5.25 KiB: since auto tuning the controller keeps the configuration as set and the one in
    // use (2 × 424 B), and 32 more variables (the tuned.* outputs) in its dispatch tables (it was
    // 3778 B before, docs/performance.md); self-commissioning adds its state to the drive's
    // (about 0.55 KiB: the injection's 16 current bins, the measurement windows, the values
    // identified and the ones in use) and 8 outputs: 5146 B. 5.5 KiB: the IFSMO's switching
    // function prepared per parameter set (core::fastmath::BoundaryLayer, 752 B of tables in
    // place of PowGamma's 560 B) and the per-sample products and quotients of parameters held in
    // the drive's coefficients (+120 B), for 0.58 x the core step's instructions: 5458 B. 5 KiB:
    // the glue's copied table of read accessors dropped (the general path reads the static
    // variable table) and its direct tables sized by the references they serve: 4746 B.
    // 5.25 KiB: the current sensors' offset calibration (window sums, first sample and offsets,
    // 9 f64 and its flags), the I/f integral and the convergence check's two means: 5206 B.
    // 5.5 KiB: the flying start (its state, 15 numbers and flags; its coefficients, 9 numbers,
    // in the drive's coefficients), the sensors' noise measured with their offsets, the two
    // start-up parameters in both configurations and three more variables: 5506 B.
    // 5.75 KiB: a salient rotor (L_d, L_q in both configurations, the per-axis current gain,
    // the observer's last inputs) and the speed estimate's noise measure (its state and
    // coefficients, the noise limit in both configurations): 5702 B; the identified blanking
    // time (its value twice and its uncertainty, what the user gave, a new output): 5810 B
    assert!(
        c_bytes <= 5888,
        "controller instance holds {c_bytes} B of heap (budget 5.75 KiB)"
    );
    assert!(
        p_bytes <= 4096,
        "plant instance holds {p_bytes} B of heap (target 4 KiB)"
    );
    // SAFETY: live instances, freed once.
    unsafe {
        glue::free_instance::<Controller>(c);
        glue::free_instance::<PlantModel>(pl);
    }
}
