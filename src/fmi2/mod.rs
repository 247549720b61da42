//! The FMI 2.0 Co-Simulation C boundary: the only module with `unsafe`.
//!
//! * [`types`]: the C types of the standard's headers, as `#[repr(C)]` Rust definitions.
//! * [`state`]: the state machine as a table.
//! * [`glue`]: the generic implementation of all 34 functions for any [`crate::model::Model`].
//! * [`export_fmi2!`](crate::export_fmi2): expands to the `#[no_mangle] extern "C"` symbols in
//!   an FMU's cdylib crate, one line per model.
#![allow(unsafe_code)]

pub mod glue;
pub mod state;
pub mod types;

#[doc(hidden)]
pub mod export;
