//! The FMI boundary through the generic glue functions (the code behind every exported symbol),
//! in-process: instances stepped on several threads at once give bit-identical results to the
//! same instances run one after another, and one model's instance or FMU state passed to the
//! other model's functions is refused.

use ifsmo_fmu::fmi2::glue;
use ifsmo_fmu::fmi2::types::*;
use ifsmo_fmu::model::controller::Controller;
use ifsmo_fmu::model::plant::PlantModel;
use std::ffi::c_int;
use std::sync::Barrier;

mod common;
use common::{new_instance, vr};

const T_S: f64 = 1e-6;
const OK: c_int = Status::Ok as c_int;
const ERROR: c_int = Status::Error as c_int;

/// Shared Send wrapper for an instance pointer handed to one thread.
struct Comp(fmi2Component);
// SAFETY: each instance is used by exactly one thread at a time (the FMUs have no global state).
unsafe impl Send for Comp {}

/// One closed loop (controller + plant instances) for `n` samples with speed reference `rpm`;
/// returns the bits of every output at every sample.
fn closed_loop(rpm: f64, r_s: f64, n: u64, start: Option<&Barrier>) -> Vec<u64> {
    let ctrl = Comp(new_instance::<Controller>("ctrl", &[("motor.R_s", r_s)]));
    let plant = Comp(new_instance::<PlantModel>("plant", &[("R_s", r_s)]));
    if let Some(b) = start {
        b.wait();
    }
    let c_in: Vec<u32> = ["i_a", "i_b", "i_c", "u_dc", "speed_ref"]
        .iter()
        .map(|n| vr::<Controller>(n))
        .collect();
    let c_out: Vec<u32> = ["u_a", "u_b", "u_c", "theta_est", "speed_est", "i_q"]
        .iter()
        .map(|n| vr::<Controller>(n))
        .collect();
    let p_in: Vec<u32> = ["u_a", "u_b", "u_c", "load_torque"]
        .iter()
        .map(|n| vr::<PlantModel>(n))
        .collect();
    let p_out: Vec<u32> = ["i_a", "i_b", "i_c", "theta_e", "omega_m"]
        .iter()
        .map(|n| vr::<PlantModel>(n))
        .collect();
    let mut trace = Vec::with_capacity(n as usize * 11);
    let (mut y, mut u) = ([0.0f64; 5], [0.0f64; 6]);
    // SAFETY: live instances, arrays of the stated lengths.
    unsafe {
        for k in 0..n {
            let t = k as f64 * T_S;
            assert_eq!(
                glue::get_real::<PlantModel>(plant.0, p_out.as_ptr(), 5, y.as_mut_ptr()),
                OK
            );
            assert_eq!(
                glue::get_real::<Controller>(ctrl.0, c_out.as_ptr(), 6, u.as_mut_ptr()),
                OK
            );
            let ci = [y[0], y[1], y[2], 300.0, rpm / 9.549_296_585_513_72];
            let pi = [u[0], u[1], u[2], if k > n / 2 { 0.5 } else { 0.0 }];
            assert_eq!(
                glue::set_real::<Controller>(ctrl.0, c_in.as_ptr(), 5, ci.as_ptr()),
                OK
            );
            assert_eq!(
                glue::set_real::<PlantModel>(plant.0, p_in.as_ptr(), 4, pi.as_ptr()),
                OK
            );
            let sc = glue::do_step::<Controller>(ctrl.0, t, T_S, fmi2True);
            assert!(
                sc == OK || sc == Status::Warning as c_int,
                "controller step {k}: {sc}"
            );
            assert_eq!(glue::do_step::<PlantModel>(plant.0, t, T_S, fmi2True), OK);
            trace.extend(y.iter().chain(u.iter()).map(|x| x.to_bits()));
        }
        glue::free_instance::<Controller>(ctrl.0);
        glue::free_instance::<PlantModel>(plant.0);
    }
    trace
}

#[test]
fn concurrent_instances_are_bit_identical_to_sequential_runs() {
    let cases = [
        (500.0, 0.205),
        (1000.0, 0.205),
        (-800.0, 0.25),
        (1500.0, 0.18),
    ];
    let n = 30_000;
    let sequential: Vec<Vec<u64>> = cases
        .iter()
        .map(|&(rpm, r)| closed_loop(rpm, r, n, None))
        .collect();
    for round in 0..2 {
        let barrier = Barrier::new(cases.len());
        let concurrent: Vec<Vec<u64>> = std::thread::scope(|s| {
            let hs: Vec<_> = cases
                .iter()
                .map(|&(rpm, r)| {
                    let b = &barrier;
                    s.spawn(move || closed_loop(rpm, r, n, Some(b)))
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for (i, (a, b)) in sequential.iter().zip(&concurrent).enumerate() {
            assert_eq!(a.len(), b.len());
            assert!(
                a == b,
                "case {i} differs between sequential and concurrent (round {round})"
            );
        }
    }
    // and the cases really are different runs
    assert_ne!(sequential[0], sequential[1]);
}

#[test]
fn another_models_instance_or_state_is_refused() {
    let c = new_instance::<Controller>("ctrl", &[]);
    let p = new_instance::<PlantModel>("plant", &[]);
    // SAFETY: live instances; the cross-model calls must be refused by the header check.
    unsafe {
        assert_eq!(glue::do_step::<PlantModel>(c, 0.0, T_S, fmi2True), ERROR);
        assert_eq!(glue::do_step::<Controller>(p, 0.0, T_S, fmi2True), ERROR);
        assert_eq!(glue::reset::<PlantModel>(c), ERROR);
        glue::free_instance::<PlantModel>(c); // not the plant's: a no-op
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(glue::get_fmu_state::<Controller>(c, &mut s), OK);
        assert_eq!(glue::set_fmu_state::<PlantModel>(p, s), ERROR);
        let mut size = 0usize;
        assert_eq!(
            glue::serialized_fmu_state_size::<PlantModel>(p, s, &mut size),
            ERROR
        );
        let mut alias = s;
        assert_eq!(glue::free_fmu_state::<PlantModel>(p, &mut alias), ERROR);
        assert_eq!(alias, s, "a refused free leaves the pointer");
        // both instances and the state are intact
        assert_eq!(glue::set_fmu_state::<Controller>(c, s), OK);
        assert_eq!(glue::free_fmu_state::<Controller>(c, &mut s), OK);
        assert!(s.is_null());
        assert_eq!(glue::do_step::<Controller>(c, 0.0, T_S, fmi2True), OK);
        assert_eq!(glue::do_step::<PlantModel>(p, 0.0, T_S, fmi2True), OK);
        glue::free_instance::<Controller>(c);
        glue::free_instance::<PlantModel>(p);
    }
}
