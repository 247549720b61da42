//! The lock check and the θ + π correction (phase 4 of the sample).
//!
//! In the estimated frame the EMF of a rotor turning at ω̂ is (0, ψ_f·ω̂): its q component must
//! have the sign of ω̂ and the magnitude ψ_f·|ω̂| (1 ± tol), and the PLL error must be small. The
//! signed test is what tells the true estimate from the PLL's second equilibrium θ̂ = θ + π,
//! where |ê| = ψ_f|ω̂| and ε = 0 as well but ê_q = −ψ_f·ω̂ (σ = −sgn ω̂): there the torque the
//! drive commands has the wrong sign, and a speed loop runs away backwards.

use super::params::StartupParams;
use super::pll::PllState;
use crate::numeric::math::frames::{wrap_2pi, Dq};

/// The lock check's coefficients, from `startup.lock_*` and ψ_f.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LockCheck {
    /// The band of ê_q per unit of |ω̂|: (1 − tol)⁺·ψ_f and (1 + tol)·ψ_f (V·s/rad).
    lo: f64,
    hi: f64,
    /// Samples the check must pass before `observer_locked` is set (`startup.lock_time`).
    samples: u32,
    /// sin(startup.lock_angle_tol): the check compares |ε| = |sin(θ − θ̂)| with it; +∞ when the
    /// tolerance is π/2 or more (any angle error passes; |ε| may exceed 1).
    eps_tol: f64,
}

impl LockCheck {
    pub fn new(s: &StartupParams, psi_f: f64, t_s: f64) -> Self {
        Self {
            lo: (1.0 - s.lock_emf_tol).max(0.0) * psi_f,
            hi: (1.0 + s.lock_emf_tol) * psi_f,
            samples: ((s.lock_time / t_s).ceil() as u32).max(1),
            eps_tol: {
                let sin_tol = s.lock_angle_tol.min(core::f64::consts::FRAC_PI_2).sin();
                if sin_tol >= 1.0 {
                    f64::INFINITY
                } else {
                    sin_tol
                }
            },
        }
    }

    /// One sample of the check: `w_abs` = |ω̂|, `e_q` = ê_q·sgn ω̂ in the new estimated frame,
    /// `e2` gives |ê|². Counts the samples that pass (`lock_count`) and those on the θ + π
    /// equilibrium (`mirror_count`), and corrects the latter.
    ///
    /// The θ + π equilibrium: an EMF of the right magnitude on the −q axis for as long as a
    /// lock takes to confirm. (During a reversal ê_q changes sign before ω̂ does, but |ê| is
    /// then far below ψ_f|ω̂|, so this does not fire.) Corrected by turning the estimated frame
    /// by π: θ̂ + π, σ = sgn ω̂; the current PIs' integrators change sign with the frame so that
    /// the voltage command is continuous.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn check(
        &self,
        omega_min: f64,
        w_abs: f64,
        e_q: f64,
        e2: impl Fn() -> f64,
        pll: &mut PllState,
        current_integral: &mut Dq,
        lock_count: &mut u32,
        mirror_count: &mut u32,
    ) {
        let (lo, hi) = (self.lo * w_abs, self.hi * w_abs);
        let fast_enough = w_abs >= omega_min;
        let ok = fast_enough
            && e_q >= lo
            && e_q <= hi
            && pll.sigma * pll.omega > 0.0
            && pll.eps.abs() <= self.eps_tol;
        *lock_count = if ok { lock_count.saturating_add(1) } else { 0 };
        let mirrored = fast_enough && e_q <= -lo && e2() <= hi * hi;
        *mirror_count = if mirrored {
            mirror_count.saturating_add(1)
        } else {
            0
        };
        if *mirror_count >= self.samples {
            pll.theta = wrap_2pi(pll.theta + core::f64::consts::PI);
            pll.sigma = pll.omega.signum();
            *current_integral = Dq::new(-current_integral.d, -current_integral.q);
            *mirror_count = 0;
            *lock_count = 0;
        }
    }

    /// Locked: the check has passed for `startup.lock_time`.
    #[inline(always)]
    pub fn locked(&self, lock_count: u32) -> bool {
        lock_count >= self.samples
    }
}
