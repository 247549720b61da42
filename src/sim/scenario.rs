//! Scenarios of docs/design.md §7 as data: a timeline of speed-reference and load steps.

use crate::numeric::control::params::{DriveParams, ObserverKind};
use crate::numeric::plant::PlantParams;

/// A step in the timeline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// New speed reference n* (r/min).
    Speed(f64),
    /// New load torque T_L (N·m).
    Load(f64),
}

/// One closed-loop experiment.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Short name, e.g. `S1`.
    pub name: String,
    /// What it shows.
    pub title: String,
    /// Simulated time (s).
    pub duration: f64,
    /// (time (s), event), sorted by time. Speed 0 and load 0 before the first event.
    pub events: Vec<(f64, Event)>,
    pub drive: DriveParams,
    pub plant: PlantParams,
    /// DC-link voltage (V).
    pub u_dc: f64,
}

/// The scenario names [`Scenario::named`] knows.
pub const NAMES: &[&str] = &[
    "S1", "S2", "S3", "S4", "S5", "S5r", "S6a", "S6b", "S6c", "S6d", "S7a", "S7b", "S8", "S9",
    "S9s", "S10",
];

/// Initial rotor angles (electrical, degrees) of the S8 family: 8 around the circle, offset
/// from the align axes so that none sits exactly on an equilibrium (those are listed too).
pub const S8_ANGLES_DEG: &[f64] = &[
    0.0, 22.5, 67.5, 90.0, 112.5, 157.5, 180.0, 202.5, 247.5, 270.0, 292.5, 337.5,
];

/// Torque limit of the digital-10k profile (N·m): 1.5·p·ψ_f·i_max.
pub fn torque_limit(d: &DriveParams) -> f64 {
    1.5 * d.motor.pole_pairs as f64 * d.motor.psi_f * d.speed.i_max
}

impl Scenario {
    /// Speed reference (r/min) and load (N·m) at time `t`.
    pub fn references_at(&self, t: f64) -> (f64, f64) {
        let (mut n, mut l) = (0.0, 0.0);
        for &(te, ev) in &self.events {
            if te > t {
                break;
            }
            match ev {
                Event::Speed(v) => n = v,
                Event::Load(v) => l = v,
            }
        }
        (n, l)
    }

    /// Times at which something changes, and the end.
    pub fn boundaries(&self) -> Vec<f64> {
        let mut b: Vec<f64> = self.events.iter().map(|e| e.0).collect();
        b.push(self.duration);
        b.dedup();
        b
    }

    fn base(name: &str, title: &str, duration: f64, events: Vec<(f64, Event)>) -> Self {
        Self {
            name: name.into(),
            title: title.into(),
            duration,
            events,
            drive: DriveParams::default(),
            plant: PlantParams::default(),
            u_dc: 300.0,
        }
    }

    /// A scenario of docs/design.md §7 with the `paper` profile and the given observer.
    /// `scale` shortens the simulated time (1.0 = full length) for quick runs.
    pub fn named(name: &str, kind: ObserverKind) -> Option<Self> {
        use Event::*;
        let mut s = match name {
            "S1" => Self::base(
                "S1",
                "0 -> 1000 r/min step",
                0.06,
                vec![(0.0, Speed(1000.0))],
            ),
            "S2" => Self::base("S2", "0 -> 100 r/min step", 0.06, vec![(0.0, Speed(100.0))]),
            "S3" => Self::base(
                "S3",
                "1000 r/min, 2 N*m load step at 0.05 s",
                0.15,
                vec![(0.0, Speed(1000.0)), (0.05, Load(2.0))],
            ),
            "S4" => Self::base(
                "S4",
                "speed profile 0 -> 300 -> 1000 -> 500 -> 100 r/min",
                0.4,
                vec![
                    (0.0, Speed(300.0)),
                    (0.1, Speed(1000.0)),
                    (0.2, Speed(500.0)),
                    (0.3, Speed(100.0)),
                ],
            ),
            "S5" => Self::base(
                "S5",
                "reversal +500 -> -500 r/min",
                0.25,
                vec![(0.0, Speed(500.0)), (0.1, Speed(-500.0))],
            ),
            "S5r" => Self::base(
                "S5r",
                "reverse start and reversal -500 -> +500 r/min",
                0.25,
                vec![(0.0, Speed(-500.0)), (0.1, Speed(500.0))],
            ),
            "S6a" | "S6b" | "S6c" | "S6d" => {
                // Controller's R_s, L_s ±30 %, ψ_f ±10 % (plant unchanged), at the S3 operating point.
                let (r, l, psi) = match name {
                    "S6a" => (1.3, 1.3, 1.1),
                    "S6b" => (0.7, 0.7, 0.9),
                    "S6c" => (1.3, 0.7, 1.1),
                    _ => (0.7, 1.3, 0.9),
                };
                let mut s = Self::base(
                    name,
                    &format!(
                        "mismatch R_s x{r}, L_s x{l}, psi_f x{psi}: 1000 r/min, 2 N*m at 0.05 s"
                    ),
                    0.15,
                    vec![(0.0, Speed(1000.0)), (0.05, Load(2.0))],
                );
                s.drive.motor.r_s *= r;
                s.drive.motor.l_s *= l;
                s.drive.motor.psi_f *= psi;
                s
            }
            "S7a" | "S7b" => {
                let n = if name == "S7a" { 1000.0 } else { 100.0 };
                let mut s = Self::base(
                    name,
                    &format!("digital-10k profile (T_s = 100 us, if_ramp): 0 -> {n} r/min"),
                    0.5,
                    vec![(0.0, Speed(n))],
                );
                s.drive = DriveParams::digital_10k();
                s
            }
            "S8" => Self::s8(135.0, 1000.0),
            "S9" | "S9s" => {
                // stall: 1000 r/min, then a load 20 % above the torque limit
                let mut s = Self::base(
                    name,
                    "digital-10k, if_ramp: 1000 r/min, load 1.2 x torque limit at 0.4 s (stall)",
                    0.6,
                    vec![(0.0, Speed(1000.0))],
                );
                s.drive = DriveParams::digital_10k();
                if name == "S9s" {
                    s.title = s
                        .title
                        .replace("(stall)", "(stall, on_loss_of_lock = stop)");
                    s.drive.startup.on_loss_of_lock =
                        crate::numeric::control::params::LossOfLockAction::Stop;
                }
                let tl = 1.2 * torque_limit(&s.drive);
                s.events.push((0.4, Load(tl)));
                s
            }
            "S10" => {
                let mut s = Self::base(
                    "S10",
                    "digital-10k, if_ramp, rotor at 135 deg: +500 -> -500 -> +100 r/min (reversals through zero)",
                    0.9,
                    vec![(0.0, Speed(500.0)), (0.4, Speed(-500.0)), (0.65, Speed(100.0))],
                );
                s.drive = DriveParams::digital_10k();
                s.plant.theta0 = 135f64.to_radians();
                s
            }
            _ => return None,
        };
        s.drive.observer.kind = kind;
        Some(s)
    }

    /// S8: digital-10k with if_ramp, rotor at rest at `theta0_deg` (electrical degrees), start
    /// to `n_ref` r/min.
    pub fn s8(theta0_deg: f64, n_ref: f64) -> Self {
        let mut s = Self::base(
            &format!(
                "S8{}{:03.0}",
                if n_ref < 0.0 { "-" } else { "+" },
                theta0_deg
            ),
            &format!("digital-10k, if_ramp: rotor at {theta0_deg} deg, 0 -> {n_ref} r/min"),
            0.6,
            vec![(0.0, Event::Speed(n_ref))],
        );
        s.drive = DriveParams::digital_10k();
        s.plant.theta0 = theta0_deg.to_radians();
        s
    }
}
