//! The numeric core: plain safe Rust, no FFI, no I/O, no allocation in the per-sample step.

pub mod control;
pub mod drive;
pub mod frames;
pub mod observer;
pub mod params;
pub mod plant;
pub mod pll;

pub use drive::{Drive, DriveInputs, DriveOutputs, DriveState, InputError, StartupPhase};
pub use params::*;
pub use plant::{Plant, PlantParams, PlantState};
