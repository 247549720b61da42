//! The generic FMI 2.0 Co-Simulation implementation for any [`Model`]: argument checks, the
//! state machine, logging, variable access through the table, time keeping, FMU states.
//!
//! Every entry point runs inside `catch_unwind`; a panic becomes fmi2Fatal with a logged
//! message and the instance enters the Fatal state. Every refused call returns fmi2Error with a
//! message through the importer's logger and leaves the instance as it was.
//!
//! One file per concern: `args.rs` (pointer and array arguments), `vr_table.rs` (the variable
//! table resolved by value reference), `instance.rs` (what an instance holds, its header and its
//! logging), `call.rs` (the guard around every entry point), `lifecycle.rs` (instantiation to
//! reset), `get_set.rs` (variable access), `cosim.rs` (stepping and status), `fmu_state.rs` (FMU
//! states and their serialised form).

mod args;
mod call;
mod cosim;
mod fmu_state;
mod get_set;
mod instance;
mod lifecycle;
#[cfg(test)]
mod tests;
mod vr_table;

use super::state::{allowed, Func, State};
use super::types::*;
use crate::model::state_io::Reader;
use crate::model::{AccessType, Causality, Model, ModelInfo, StepError, Var, Variability};
use core::ffi::{c_char, c_int, CStr};
use std::any::Any;
use std::ffi::CString;
use std::panic::{catch_unwind, AssertUnwindSafe};

use args::*;
use call::*;
pub use cosim::*;
pub use fmu_state::*;
pub use get_set::*;
pub use instance::*;
pub use lifecycle::*;
use vr_table::*;

/// Why a call failed.
pub enum Fail {
    /// fmi2Error: the call was refused, nothing changed.
    Error(String),
    /// fmi2Discard.
    Discard(String),
}

pub(super) type R = Result<Status, Fail>;

pub(super) fn err<T>(msg: impl Into<String>) -> Result<T, Fail> {
    Err(Fail::Error(msg.into()))
}
