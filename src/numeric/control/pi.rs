//! Speed and current PI controllers (the paper's Fig. 3).

use super::params::{SpeedCtrlParams, SpeedErrorUnit};
use crate::numeric::math::fastmath::clamp;
use crate::numeric::math::frames::Dq;

/// State of the speed PI: the integral part of i_q* (A).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedPiState {
    pub integral: f64,
}

/// Speed PI, eq. (32): i_q* = K₁x₁ + K₂∫x₁, with x₁ the speed error in the unit of `error_unit`.
///
/// Anti-windup: soft conditional integration. With b = `int_band` the integrator integrates
/// x₁ while |x₁| ≤ b and only sgn(x₁)·b·(b/|x₁|)² beyond (continuous at b, vanishing for large
/// errors); it stops while the output is saturated in the direction of the error and is itself
/// clamped to ±i_max. A large step is therefore handled by the P part (no wind-up during a
/// start: at 1000 r/min the integrand is 0.2 % of the error), while a load droop larger than the
/// band is still removed, slowly at first (a hard band would leave it uncorrected for ever).
///
/// `x1` is the speed error in the unit of `c.error_unit` ([`speed_error`]), `kp` = K₁ and
/// `ki_ts` = K₂·T_s in use (`c.kp` and `c.ki`·T_s, or both scaled for the estimate's noise).
/// Returns i_q* (A).
#[inline]
pub fn speed_pi(c: &SpeedCtrlParams, st: &mut SpeedPiState, x1: f64, kp: f64, ki_ts: f64) -> f64 {
    let unsat = kp * x1 + st.integral;
    let out = clamp(unsat, -c.i_max, c.i_max);
    // saturated with the error pushing further in the same direction
    let pushing_further = unsat.abs() > c.i_max && unsat * x1 > 0.0;
    if !pushing_further {
        let b = c.int_band;
        let a = x1.abs();
        let x_int = if a <= b {
            x1
        } else {
            let r = b / a;
            (b * r * r).copysign(x1)
        };
        st.integral = clamp(st.integral + ki_ts * x_int, -c.i_max, c.i_max);
    }
    out
}

/// The speed PI's error x₁: ω_m* − ω̂_e/p (mechanical, rad/s) or p·ω_m* − ω̂_e (electrical), for
/// the mechanical speed reference ω_m* `speed_ref`, the estimated electrical speed ω̂_e
/// `omega_e_hat` (rad/s), the pole pairs p and `inv_p` = 1/p.
#[inline]
pub fn speed_error(
    c: &SpeedCtrlParams,
    speed_ref: f64,
    omega_e_hat: f64,
    p: f64,
    inv_p: f64,
) -> f64 {
    match c.error_unit {
        SpeedErrorUnit::Mechanical => speed_ref - omega_e_hat * inv_p,
        SpeedErrorUnit::Electrical => p * speed_ref - omega_e_hat,
    }
}

/// State of the two current PIs: integral parts of u_d and u_q (V).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurrentPiState {
    pub integral: Dq,
}

/// Current PIs in the estimated d-q frame with voltage limit and conditional-integration
/// anti-windup. `kp` holds the proportional gains of the d and q axes (V/A: `current.kp` on
/// both for a round rotor, `current.kp`·L_q/L_d on q for a salient one). `feedforward` is
/// added to the PI output before limiting (V).
/// `u_max` is the largest allowed |u_dq| (V), `f64::INFINITY` for no limit.
/// `ki_ts` = ki·T_s. Returns the limited voltage command u_dq* (V).
#[inline]
pub fn current_pi(
    kp: Dq,
    st: &mut CurrentPiState,
    i_ref: Dq,
    i: Dq,
    feedforward: Dq,
    u_max: f64,
    ki_ts: f64,
) -> Dq {
    let e = Dq::new(i_ref.d - i.d, i_ref.q - i.q);
    let u = Dq::new(
        kp.d * e.d + st.integral.d + feedforward.d,
        kp.q * e.q + st.integral.q + feedforward.q,
    );
    let mag2 = u.d * u.d + u.q * u.q;
    if mag2 <= u_max * u_max {
        st.integral.d += ki_ts * e.d;
        st.integral.q += ki_ts * e.q;
        u
    } else {
        // Saturated: integrate only components that reduce the magnitude.
        if e.d * u.d < 0.0 {
            st.integral.d += ki_ts * e.d;
        }
        if e.q * u.q < 0.0 {
            st.integral.q += ki_ts * e.q;
        }
        // not `modulation::limit_to_circle`: this test on the squares, the root and the scaling
        // by one ratio are other floating-point operations (docs/architecture.md, "Three
        // voltage limits")
        let mag = mag2.sqrt();
        let k = if mag > 0.0 { u_max / mag } else { 0.0 };
        Dq::new(u.d * k, u.q * k)
    }
}

// ---- Saved state (FMU state serialisation): the integral parts. ----

impl crate::numeric::persist::Persist for SpeedPiState {
    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        f(&mut self.integral);
    }
}

impl crate::numeric::persist::Persist for CurrentPiState {
    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        f(&mut self.integral.d);
        f(&mut self.integral.q);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_pi_does_not_wind_up_on_a_large_step() {
        let c = SpeedCtrlParams::default();
        let mut st = SpeedPiState::default();
        // 1000 r/min step, speed stays 0 for 50 ms: the error is far outside the band.
        for _ in 0..50_000 {
            speed_pi(&c, &mut st, 104.72, c.kp, c.ki * 1e-6);
        }
        // soft band: the integrand is b³/x₁² (≈ 0.01 rad/s for b = 5) instead of 104.72
        let x_int = c.int_band.powi(3) / 104.72f64.powi(2);
        assert!(
            (st.integral - c.ki * 0.05 * x_int).abs() < 1e-6,
            "{}",
            st.integral
        );
        assert!(st.integral < 0.01 * c.kp * 104.72);
        // Near the set-point the integral removes a constant error.
        let mut st = SpeedPiState::default();
        for _ in 0..100_000 {
            speed_pi(&c, &mut st, 1.0, c.kp, c.ki * 1e-6);
        }
        assert!((st.integral - c.ki * 0.1 * 1.0).abs() < 1e-9);
    }

    #[test]
    fn speed_pi_output_is_limited_and_integral_clamped() {
        let c = SpeedCtrlParams {
            kp: 10.0,
            ki: 1e6,
            i_max: 5.0,
            int_band: 1e9,
            ..Default::default()
        };
        let mut st = SpeedPiState::default();
        for _ in 0..1000 {
            let out = speed_pi(&c, &mut st, 100.0, c.kp, c.ki * 1e-6);
            assert!(out.abs() <= 5.0);
        }
        // saturated from the P part alone: the integral stops growing
        assert!(st.integral <= 5.0);
        let i_before = st.integral;
        speed_pi(&c, &mut st, 100.0, c.kp, c.ki * 1e-6);
        assert_eq!(st.integral, i_before);
    }

    #[test]
    fn current_pi_limits_the_vector_and_freezes_the_integral() {
        let c = super::super::params::CurrentCtrlParams::default();
        let mut st = CurrentPiState::default();
        let u_max = 10.0;
        for _ in 0..100_000 {
            let u = current_pi(
                Dq::new(c.kp, c.kp),
                &mut st,
                Dq::new(0.0, 100.0),
                Dq::new(0.0, 0.0),
                Dq::new(0.0, 0.0),
                u_max,
                c.ki * 1e-6,
            );
            assert!(u.norm() <= u_max * (1.0 + 1e-12));
        }
        // The integral is not allowed to run beyond what the limit needs.
        assert!(st.integral.q <= u_max, "integral {}", st.integral.q);
    }
}
