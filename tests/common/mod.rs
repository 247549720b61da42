//! Helpers shared by the integration tests that call the FMI glue directly.

use ifsmo_fmu::fmi2::types::*;
use std::ffi::c_char;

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
