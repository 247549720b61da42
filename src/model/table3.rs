//! The `table3` profile: the paper's motor and scenarios (ideal inverter, T_s = 1 µs, direct
//! start) with the design that aims at Table 3's start figures (docs/speed-observer.md).
//!
//! Nothing in it is specific to this motor: auto tuning derives every gain from the nameplate
//! (with J given), the speed observer's triple pole is the PLL's bandwidth (ratio 1), and the
//! start reference accelerates with 80 % of the auto-tuned current limit 1.35·i_rated within two
//! current-loop time constants. The same three switches apply to any motor whose J is known.

use crate::numeric::control::params::TuningMode;
use crate::numeric::DriveParams;

/// Table 1's inertia (kg·m²), the plant's: the design needs J.
pub const PAPER_J: f64 = 0.0015;

/// The controller configuration of `table3`.
pub fn table3() -> DriveParams {
    let mut p = DriveParams::default();
    with_table3_design(&mut p);
    p.motor.j = PAPER_J;
    p
}

/// The design of `table3` applied to any configuration (its motor data kept; motor.J must be
/// set): auto tuning, speed observer, start reference.
pub fn with_table3_design(p: &mut DriveParams) {
    p.tuning.mode = TuningMode::Auto;
    p.speed_obs.enable = true;
    p.speed_obs.load_feedforward = true;
    p.start_ref.enable = true;
}
