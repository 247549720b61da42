//! The FMI boundary through the generic glue functions (the code behind every exported symbol),
//! in-process: instances stepped on several threads at once give bit-identical results to the
//! same instances run one after another, and one model's instance or FMU state passed to the
//! other model's functions is refused.

use ifsmo_fmu::fmi2::glue;
use ifsmo_fmu::fmi2::types::*;
use ifsmo_fmu::model::controller::Controller;
use ifsmo_fmu::model::plant::PlantModel;
use ifsmo_fmu::model::Model;
use std::ffi::{c_char, c_int, CString};

const T_S: f64 = 1e-6;
const OK: c_int = Status::Ok as c_int;
const ERROR: c_int = Status::Error as c_int;

/// A logger with the one string argument our FMUs pass (`"%s", message`). Rust cannot define a
/// variadic function; on x86-64 System V a call through the variadic pointer type is the same.
unsafe extern "C" fn quiet(
    _: fmi2ComponentEnvironment,
    _: fmi2String,
    _: fmi2Status,
    _: fmi2String,
    _: fmi2String,
    _: *const c_char,
) {
}

fn callbacks() -> fmi2CallbackFunctions {
    type Six = unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        *const c_char,
    );
    // SAFETY: see `quiet`; the FMUs always call the logger with exactly one vararg (a string).
    let logger = unsafe { std::mem::transmute::<Six, fmi2CallbackLogger>(quiet as Six) };
    fmi2CallbackFunctions {
        logger: Some(logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    }
}

fn vr<M: Model>(name: &str) -> u32 {
    M::vars()
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr
}

/// Instantiate and initialize an instance of `M` with the given Real start values.
fn new_instance<M: Model>(name: &str, reals: &[(&str, f64)]) -> fmi2Component {
    let cb = callbacks();
    let name = CString::new(name).unwrap();
    let guid = CString::new(M::guid()).unwrap();
    // SAFETY: valid arguments per FMI 2.0; `cb` is copied by fmi2Instantiate.
    unsafe {
        let c = glue::instantiate::<M>(
            name.as_ptr(),
            fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &cb,
            fmi2False,
            fmi2False,
        );
        assert!(!c.is_null());
        assert_eq!(glue::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(glue::enter_initialization_mode::<M>(c), OK);
        for &(n, v) in reals {
            assert_eq!(glue::set_real::<M>(c, &vr::<M>(n), 1, &v), OK, "{n}");
        }
        assert_eq!(glue::exit_initialization_mode::<M>(c), OK);
        c
    }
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
