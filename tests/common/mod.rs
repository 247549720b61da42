//! Helpers shared by the integration tests that call the FMI glue directly.
// each test crate that includes this module uses a part of it
#![allow(dead_code)]

use ifsmo_fmu::fmi2::glue;
use ifsmo_fmu::fmi2::types::*;
use ifsmo_fmu::model::Model;
use std::ffi::{c_char, CString};

/// A logger with the one string argument our FMUs pass (`"%s", message`). Rust cannot define a
/// variadic function; on x86-64 System V a call through the variadic pointer type is the same.
pub unsafe extern "C" fn quiet(
    _: fmi2ComponentEnvironment,
    _: fmi2String,
    _: fmi2Status,
    _: fmi2String,
    _: fmi2String,
    _: *const c_char,
) {
}

pub fn callbacks() -> fmi2CallbackFunctions {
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

/// The value reference of a variable by name.
pub fn vr<M: Model>(name: &str) -> u32 {
    M::vars()
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr
}

/// The value references of variables by name.
pub fn vrs<M: Model>(names: &[&str]) -> Vec<u32> {
    names.iter().map(|n| vr::<M>(n)).collect()
}

/// Instantiate and initialize an instance of `M` with the given Real start values.
pub fn new_instance<M: Model>(name: &str, reals: &[(&str, f64)]) -> fmi2Component {
    let cb = callbacks();
    let name = CString::new(name).unwrap();
    let guid = CString::new(M::guid()).unwrap();
    let ok = Status::Ok as std::ffi::c_int;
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
        assert_eq!(glue::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), ok);
        assert_eq!(glue::enter_initialization_mode::<M>(c), ok);
        for &(n, v) in reals {
            assert_eq!(glue::set_real::<M>(c, &vr::<M>(n), 1, &v), ok, "{n}");
        }
        assert_eq!(glue::exit_initialization_mode::<M>(c), ok);
        c
    }
}
