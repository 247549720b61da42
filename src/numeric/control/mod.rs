//! The controller: everything the IfsmoController FMU computes from the measured currents.
//!
//! * [`params`]: its configuration; [`tuning`]: the gains derived from the motor data.
//! * [`observer`] with its [`switching`] function, [`pll`]: the angle and speed estimate;
//!   [`speed_observer`]: the speed and load-torque estimate from the angle error and the torque.
//! * [`start_ref`]: the current- and jerk-limited start reference.
//! * [`sensor_cal`]: the current sensors' offsets, measured at standstill.
//! * [`pi`]: the speed and current controllers; [`speed_noise`]: the speed estimate's noise and
//!   the speed PI's bandwidth it allows; [`modulation`]: SVPWM and its voltage limit.
//! * [`lock`]: the lock check and its θ + π correction; [`startup`]: the start-up sequencer and
//!   supervision; [`ident`]: self-commissioning.
//! * [`drive`]: the sample that ties them together.
//!
//! Nothing here knows the plant: it stands on [`crate::numeric::check`] and
//! [`crate::numeric::math`] alone.

pub mod drive;
pub mod flying;
pub mod ident;
pub mod lock;
pub mod modulation;
pub mod observer;
pub mod params;
pub mod pi;
pub mod pll;
pub mod sensor_cal;
pub mod speed_noise;
pub mod speed_observer;
pub mod start_ref;
pub mod startup;
pub mod switching;
pub mod tuning;
