//! The field tables against the variables' accessors.

use super::*;
use crate::model::controller::Controller;
use crate::model::plant::PlantModel;

/// The f64 at a field of a model, as the per-sample fmi2GetReal reads it.
fn at<M>(m: &M, f: crate::model::var::Field) -> f64 {
    // SAFETY: `Field`s come from f64_field!, the offset of an f64 inside M.
    unsafe {
        (m as *const M as *const u8)
            .add(f.offset())
            .cast::<f64>()
            .read()
    }
}

/// Every variable with a field reads there what its `get` returns; a value written at the
/// field is what `get` then returns and no other variable's `get` changes (so a field cannot
/// be a neighbour's, even one that always holds the same value, like u_a and u_alpha); an
/// input's `set` stores to its field. Over a model stepped into a running state.
fn fields_agree<M: Model>(m: &mut M) {
    let vars = M::vars();
    let with_field: Vec<_> = vars.iter().filter(|v| v.field.is_some()).collect();
    assert!(!with_field.is_empty());
    m.validate().unwrap();
    m.start(0.0).unwrap();
    for v in vars.iter().filter(|v| v.field.is_some() && v.set.is_some()) {
        (v.set.unwrap())(m, 0.25 + v.vr as f64 / 64.0);
    }
    for k in 0..200 {
        m.do_step(k as f64 * m.time_resolution(), m.time_resolution())
            .unwrap();
    }
    for v in &with_field {
        let f = v.field.unwrap();
        assert_eq!(v.ty, crate::model::VarType::Real, "{}", v.name);
        assert_eq!(at(m, f).to_bits(), (v.get)(m).to_bits(), "{}", v.name);
        let before: Vec<u64> = vars.iter().map(|w| (w.get)(m).to_bits()).collect();
        let mark = 12345.678 + v.vr as f64;
        // SAFETY: as `at`, for a write to the f64.
        unsafe {
            (m as *mut M as *mut u8)
                .add(f.offset())
                .cast::<f64>()
                .write(mark)
        };
        for (w, b) in vars.iter().zip(&before) {
            let now = (w.get)(m);
            if w.vr == v.vr {
                assert_eq!(now, mark, "{}: get does not read its field", v.name);
            } else {
                assert_eq!(
                    now.to_bits(),
                    *b,
                    "writing {}'s field changed {}",
                    v.name,
                    w.name
                );
            }
        }
        // SAFETY: as above.
        unsafe {
            (m as *mut M as *mut u8)
                .add(f.offset())
                .cast::<f64>()
                .write(f64::from_bits(
                    before[vars.iter().position(|w| w.vr == v.vr).unwrap()],
                ))
        };
        if let Some(set) = v.set {
            let x = 0.5 + v.vr as f64 / 128.0;
            set(m, x);
            assert_eq!(at(m, f), x, "{}: set does not store to its field", v.name);
        }
    }
}

/// Every Real input of `M` has a field (the per-sample fmi2SetReal path).
fn every_real_input_has_a_field<M: Model>() {
    for v in M::vars() {
        if v.causality == Causality::Input && v.ty == crate::model::VarType::Real {
            assert!(v.field.is_some(), "{} has no field", v.name);
        }
    }
}

#[test]
fn controller_fields_are_the_variables() {
    fields_agree(&mut Controller::default());
    every_real_input_has_a_field::<Controller>();
    // the outputs a master reads every sample
    for name in [
        "u_a",
        "u_b",
        "u_c",
        "duty_a",
        "theta_est",
        "speed_est",
        "i_q",
    ] {
        let v = Controller::vars().iter().find(|v| v.name == name).unwrap();
        assert!(v.field.is_some(), "{name} has no field");
    }
}

#[test]
fn plant_fields_are_the_variables() {
    fields_agree(&mut PlantModel::default());
    every_real_input_has_a_field::<PlantModel>();
}
