//! The numeric core: plain safe Rust, no FFI, no I/O, no allocation in the per-sample step.

pub mod control;
pub mod drive;
pub mod fastmath;
pub mod frames;
pub mod ident;
pub mod inverter;
pub mod observer;
pub mod params;
pub mod plant;
pub mod pll;
pub mod speed_observer;
pub mod start_ref;
pub mod startup;
pub mod tuning;

pub use drive::{CheckedInputs, Drive, DriveInputs, DriveOutputs, DriveState, InputError};
pub use inverter::{
    Inverter, InverterModel, InverterParams, InverterPlant, PwmState, Rng, Sensor, SensorParams,
};
pub use params::*;
pub use plant::{IntegrationMethod, Plant, PlantMemo, PlantParams, PlantState};
pub use startup::{FaultAction, FaultEvent, FaultKind, StartupPhase};
