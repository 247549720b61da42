//! The numeric core: plain safe Rust, no FFI, no I/O, no allocation in the per-sample step.
//!
//! * [`check`]: the one parameter error and its checks.
//! * [`code`]: the integer codes of the interface enumerations.
//! * [`math`]: reference frames and the fast kernels (ln, exp, |x|^γ, tanh).
//! * [`persist`]: how a state type writes itself into a saved state and reads itself back.
//! * [`control`]: the controller, everything the IfsmoController FMU computes.
//! * [`plant`]: the reference plant, everything the SpmsmPlant FMU integrates.
//!
//! The controller and the plant stand on `check` and `math` and know nothing of each other.

pub mod check;
pub mod code;
pub mod control;
pub mod math;
pub mod persist;
pub mod plant;

pub use check::ParamError;
pub use code::Code;
pub use control::drive::{CheckedInputs, Drive, DriveInputs, DriveOutputs, DriveState, InputError};
pub use control::params::*;
pub use control::startup::{FaultAction, FaultEvent, FaultKind, StartupPhase};
pub use plant::{
    Diode, DiodeBridge, IntegrationMethod, Inverter, InverterModel, InverterParams, InverterPlant,
    Plant, PlantMemo, PlantParams, PlantState, PwmState, Rng, Sensor, SensorParams,
};
