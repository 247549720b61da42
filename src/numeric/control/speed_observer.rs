//! Speed observer: the PLL's loop filter replaced by the rotor's equation of motion
//! (docs/speed-observer.md).
//!
//! The type-2 PLL (pll.rs) estimates the speed by integrating the angle error alone, so under an
//! electrical acceleration α its speed estimate lags by 2α/λ. The rotor's acceleration is known
//! to the drive, though: it is the torque the measured current produces, minus the load. This
//! observer integrates that torque and corrects the angle, the speed and a load-torque state
//! with the PLL's angle error Δθ (all angles and speeds electrical, torques in N·m):
//!
//! ```text
//! θ̂'   = ω̂ + l₁·Δθ
//! ω̂'   = (p/J)·(T̂_e − T̂_L) + l₂·Δθ
//! T̂_L' = −(J/p)·l₃·Δθ
//! T̂_e  = 1.5·p·(ψ_f·i_q + (L_d − L_q)·i_d·i_q)
//! ```
//!
//! With Δθ ≈ θ − θ̂ and an exact model, the error (θ − θ̂, ω − ω̂, T_L − T̂_L) has the
//! characteristic polynomial s³ + l₁s² + l₂s + l₃; the gains place its three poles at −λ_o:
//! l₁ = 3λ_o, l₂ = 3λ_o², l₃ = λ_o³. λ_o is `speed_obs.bandwidth_ratio` times the PLL's scheduled
//! bandwidth λ(|ω̂|) (eqs. 29–31 corrected, docs/paper.md §8), so below ω_Δ, where the EMF says
//! little, the observer runs on the torque model and leans on the EMF only weakly; there the load
//! state is held (see [`SpeedObserverCoeffs::gains`]).
//!
//! A constant load, and a constant error of the torque model (an inertia off by some per cent
//! times a constant acceleration), end up in T̂_L and leave no steady error of speed or angle
//! (a type-3 loop). The kernel is independent of the EMF observer: it needs Δθ, the current in
//! the estimated frame and the motor data, so it serves any angle detector (a high-frequency
//! injection at standstill as well as the back-EMF).
//!
//! Forward Euler at T_s, like the PLL it replaces; no allocation, no I/O.

use super::params::MotorParams;
use super::params::PllParams;
use super::pll::{scheduled_lambda, shape, PllCoeffs, PllMode, PllState};
use crate::numeric::check::{positive, ParamError};
use crate::numeric::math::frames::{wrap_2pi, CosSin, Dq};

/// Configuration (part of `DriveParams`; the FMU's `speed_obs.*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedObserverParams {
    /// Replace the PLL's loop filter by this observer (needs `motor.J` > 0); false: the PLL alone.
    pub enable: bool,
    /// Observer bandwidth λ_o as a multiple of the PLL's scheduled bandwidth λ (1): the triple
    /// pole sits at −ratio·λ(|ω̂|).
    pub bandwidth_ratio: f64,
    /// Feed the current T̂_L/K_t of the estimated load torque forward into i_q*. T̂_L holds
    /// whatever the torque model misses, (J − Ĵ)·α as well as the load, so the speed loop sees
    /// a rotor of the assumed inertia Ĵ with no load (a disturbance observer).
    pub load_feedforward: bool,
}

impl Default for SpeedObserverParams {
    /// Off: the drive behaves exactly as without it.
    fn default() -> Self {
        Self {
            enable: false,
            bandwidth_ratio: 1.0,
            load_feedforward: false,
        }
    }
}

impl SpeedObserverParams {
    /// `bandwidth_ratio` finite and > 0; when enabled, `motor.J` must be known.
    pub fn validate(&self, motor: &MotorParams) -> Result<(), ParamError> {
        positive("speed_obs.bandwidth_ratio", self.bandwidth_ratio)?;
        if self.enable && motor.j <= 0.0 {
            return Err(ParamError::new(
                "motor.J",
                motor.j,
                "> 0 when speed_obs.enable = true (the observer integrates the torque over J)",
            ));
        }
        Ok(())
    }
}

/// Observer state beside the PLL's (θ̂ and ω̂ stay in `PllState`, which this observer advances).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedObserverState {
    /// Estimated load torque T̂_L (N·m), positive against positive speed; it also holds any
    /// steady error of the torque model.
    pub t_load: f64,
    /// |ω̂| through a first-order lag at λ0 (rad/s electrical): the speed the gains are
    /// scheduled on.
    pub omega_sched: f64,
}

/// Per-sample coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedObserverCoeffs {
    /// The PLL's schedule λ(|ω̂|) (only λ0, ω_Δ, λ_min are used).
    pub pll: PllParams,
    /// `speed_obs.bandwidth_ratio`.
    pub ratio: f64,
    /// T_s·p/J (rad/s electrical per N·m per sample).
    pub ts_p_over_j: f64,
    /// J/p (kg·m² per pole pair): turns an electrical acceleration into a torque.
    pub j_over_p: f64,
    /// Magnet torque per A of i_q, K_t = 1.5·p·ψ_f (N·m/A).
    pub k_t: f64,
    /// `load_feedforward`.
    pub load_ff: bool,
    /// Reluctance torque per A² of i_d·i_q, 1.5·p·(L_d − L_q) (N·m/A²); 0 for a surface-mounted
    /// motor (L_d = L_q).
    pub k_rel: f64,
    /// Sample period T_s (s).
    pub t_s: f64,
}

impl SpeedObserverCoeffs {
    /// The coefficients for the motor data `motor` (J > 0), the PLL's schedule `pll` and `t_s` (s).
    pub fn new(p: &SpeedObserverParams, motor: &MotorParams, pll: &PllParams, t_s: f64) -> Self {
        let pp = motor.p();
        let j = if motor.j > 0.0 {
            motor.j
        } else {
            f64::INFINITY
        };
        Self {
            pll: *pll,
            ratio: p.bandwidth_ratio,
            ts_p_over_j: t_s * pp / j,
            j_over_p: j / pp,
            k_t: motor.torque_constant(),
            k_rel: 0.0,
            load_ff: p.load_feedforward,
            t_s,
        }
    }

    /// Estimated electromagnetic torque T̂_e (N·m) of the current `i` (A) in the estimated frame.
    #[inline]
    pub fn torque(&self, i: Dq) -> f64 {
        (self.k_t + self.k_rel * i.d) * i.q
    }

    /// The q current (A) that feeds the estimated load torque forward (0 unless
    /// `load_feedforward`); at i_d = 0 the torque is K_t·i_q, also with a reluctance term.
    #[inline]
    pub fn load_current(&self, st: &SpeedObserverState) -> f64 {
        if self.load_ff {
            st.t_load / self.k_t
        } else {
            0.0
        }
    }

    /// The gains per sample (T_s·l₁, T_s·l₂, T_s·(J/p)·l₃) at the electrical speed |ω̂| `omega_abs`.
    ///
    /// Below ω_Δ the normalised detector's gain is |ω|/ω_Δ < 1, not 1: with a gain g the loop
    /// s³ + g·(l₁s² + l₂s + l₃) is stable only for g > 1/9 (Routh: g·l₁·l₂ > l₃), and an EMF
    /// bias at standstill would wind T̂_L up. So the gains blend with b = clamp(|ω̂|/ω_Δ − 1, 0, 1)
    /// from the PLL's own (2λ, λ², 0) below ω_Δ to the triple pole (3λ, 3λ², λ³) from 2ω_Δ:
    /// l₁ = (2 + b)·λ, l₂ = (1 + 2b)·λ², l₃ = b·λ³ (Routh holds for every b at g = 1). Below ω_Δ
    /// the observer is the PLL with the torque fed forward, stable for any g > 0, T̂_L held.
    #[inline]
    pub fn gains(&self, omega_abs: f64) -> (f64, f64, f64) {
        let l = self.ratio * scheduled_lambda(&self.pll, omega_abs);
        let tl = self.t_s * l;
        let b = (omega_abs / self.pll.omega_crit - 1.0).clamp(0.0, 1.0);
        (
            (2.0 + b) * tl,
            (1.0 + 2.0 * b) * tl * l,
            b * tl * l * l * self.j_over_p,
        )
    }

    /// Advance θ̂ and ω̂ of `pll` (`theta`, `omega`: their values at t_k, before the PLL's own
    /// update) and T̂_L of `st` from t_k to t_k+1 with the angle error `dtheta` (rad) and the
    /// current `i` (A) measured at t_k in the estimated frame. Returns (θ̂, ω̂) at t_k+1; θ̂ is
    /// wrapped to [0, 2π).
    #[inline]
    pub fn step(
        &self,
        st: &mut SpeedObserverState,
        theta: f64,
        omega: f64,
        dtheta: f64,
        i: Dq,
    ) -> (f64, f64) {
        // The schedule follows |ω̂| smoothed at λ0: at low speed the sampled EMF estimate makes Δθ
        // alternate from sample to sample, ω̂ alternates with it through l₂, and gains that
        // follow that alternation would rectify it into a speed error (they are larger on the
        // faster sample).
        st.omega_sched += (omega.abs() - st.omega_sched) * (self.pll.lambda0 * self.t_s).min(1.0);
        let (g1, g2, g3) = self.gains(st.omega_sched);
        let accel = self.ts_p_over_j * (self.torque(i) - st.t_load);
        st.t_load -= g3 * dtheta;
        let theta_next = wrap_2pi(theta + self.t_s * omega + g1 * dtheta);
        (theta_next, omega + accel + g2 * dtheta)
    }

    /// [`step`](Self::step) applied to the PLL's state (replacing the update the PLL has just
    /// made from the same t_k values), with cos/sin of the new θ̂ recomputed.
    #[inline]
    pub fn apply(
        &self,
        pll: &mut PllState,
        st: &mut SpeedObserverState,
        theta_k: f64,
        omega_k: f64,
        dtheta: f64,
        i: Dq,
    ) {
        let (th, w) = self.step(st, theta_k, omega_k, dtheta, i);
        pll.theta = th;
        pll.omega = w;
        pll.cs = CosSin::of(th);
        pll.cs_of = th;
    }
}

/// The angle error Δθ (rad) the PLL's last step used, from its normalised error ε: the shaping
/// of the normalised detector, ε itself for the others (linear near lock).
#[inline]
pub fn angle_error(pll: &PllCoeffs, st: &PllState) -> f64 {
    match pll.mode {
        PllMode::Normalised => shape(pll.params.shaping, st.eps),
        _ => st.eps,
    }
}

// ---- Saved state (FMU state serialisation): the load torque and the scheduling speed. ----

impl crate::numeric::persist::Persist for SpeedObserverState {
    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        f(&mut self.t_load);
        f(&mut self.omega_sched);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::math::frames::wrap_pi;

    fn coeffs(j: f64) -> SpeedObserverCoeffs {
        let motor = MotorParams {
            j,
            ..Default::default()
        };
        SpeedObserverCoeffs::new(
            &SpeedObserverParams {
                enable: true,
                ..Default::default()
            },
            &motor,
            &PllParams::default(),
            1e-6,
        )
    }

    /// A rotor driven by a constant current against an unknown constant load: from a 0.2 rad
    /// angle error the observer converges to the true angle, speed and load (type-3 loop), and
    /// the speed estimate follows the acceleration without the type-2 PLL's 2α/λ lag.
    #[test]
    fn converges_to_angle_speed_and_load() {
        let c = coeffs(0.0015);
        let (k_t, j, p) = (c.k_t, 0.0015, 4.0);
        let i = Dq::new(0.0, 10.0);
        let t_l = 5.0;
        let (mut th, mut w) = (0.0f64, 100.0f64);
        let mut st = SpeedObserverState::default();
        let (mut th_hat, mut w_hat) = (0.2f64, 100.0f64);
        for _ in 0..20_000 {
            let dtheta = wrap_pi(th - th_hat).sin();
            (th_hat, w_hat) = c.step(&mut st, th_hat, w_hat, dtheta, i);
            // (forward Euler like the observer: the angle advances with the speed at t_k)
            th = wrap_2pi(th + 1e-6 * w);
            w += 1e-6 * p / j * (k_t * i.q - t_l);
        }
        assert!(
            wrap_pi(th - th_hat).abs() < 1e-6,
            "angle {}",
            wrap_pi(th - th_hat)
        );
        assert!((w - w_hat).abs() < 1e-3, "speed {} vs {}", w_hat, w);
        assert!((st.t_load - t_l).abs() < 1e-3, "load {}", st.t_load);
    }

    #[test]
    fn gains_place_a_triple_pole() {
        let c = coeffs(0.0015);
        let l = c.pll.lambda0;
        let (g1, g2, g3) = c.gains(1e4);
        assert!((g1 / c.t_s - 3.0 * l).abs() < 1e-9 * l);
        assert!((g2 / c.t_s - 3.0 * l * l).abs() < 1e-9 * l * l);
        assert!((g3 / c.t_s / c.j_over_p - l * l * l).abs() < 1e-6 * l * l * l);
        // below ω_Δ: the PLL's own gains, no load learning
        let lo = c.pll.lambda_min;
        let (g1, g2, g3) = c.gains(0.0);
        assert!((g1 / c.t_s - 2.0 * lo).abs() < 1e-9 * lo);
        assert!((g2 / c.t_s - lo * lo).abs() < 1e-9 * lo * lo);
        assert_eq!(g3, 0.0);
    }

    #[test]
    fn needs_the_inertia() {
        let p = SpeedObserverParams {
            enable: true,
            ..Default::default()
        };
        let e = p.validate(&MotorParams::default()).unwrap_err();
        assert_eq!(e.name, "motor.J");
        assert!(SpeedObserverParams::default()
            .validate(&MotorParams::default())
            .is_ok());
    }
}
