//! Sensorless control of a surface-mounted PMSM: the improved full-order sliding-mode observer
//! (IFSMO) of Xu et al. (IEEE Access 9, 2021), its FSMO baseline and an SMO+LPF baseline, a
//! normalised gain-scheduled PLL, PI current and speed control, and a reference plant.
//!
//! * [`numeric`]: the numeric core (safe Rust, no FFI, no I/O, no allocation per sample).
//! * [`sim`]: in-process closed loop, scenarios and metrics of docs/design.md §7.
//! * [`model`]: the two FMU models and their tables of variables (safe code).
//! * [`fmi2`]: the FMI 2.0 C boundary, the only module with `unsafe`.
#![deny(unsafe_code)]

pub mod fmi2;
pub mod model;
pub mod numeric;
pub mod sim;
