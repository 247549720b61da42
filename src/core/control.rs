//! Speed and current controllers, voltage limit and space-vector modulation (the paper's Fig. 3).

use super::frames::{inv_clarke, AlphaBeta, Dq, FRAC_1_SQRT_3};
use super::params::{CurrentCtrlParams, SpeedCtrlParams, SpeedErrorUnit};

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
/// `speed_ref` is the mechanical speed reference ω_m* (rad/s), `omega_e_hat` the estimated
/// electrical speed ω̂_e (rad/s), `p` the pole pairs. Returns i_q* (A).
#[inline]
pub fn speed_pi(
    c: &SpeedCtrlParams,
    st: &mut SpeedPiState,
    speed_ref: f64,
    omega_e_hat: f64,
    p: f64,
    t_s: f64,
) -> f64 {
    let x1 = match c.error_unit {
        SpeedErrorUnit::Mechanical => speed_ref - omega_e_hat / p,
        SpeedErrorUnit::Electrical => p * speed_ref - omega_e_hat,
    };
    let unsat = c.kp * x1 + st.integral;
    let out = unsat.clamp(-c.i_max, c.i_max);
    let pushing_further = (unsat > c.i_max && x1 > 0.0) || (unsat < -c.i_max && x1 < 0.0);
    if !pushing_further {
        let b = c.int_band;
        let a = x1.abs();
        let x_int = if a <= b {
            x1
        } else {
            let r = b / a;
            b * r * r * x1.signum()
        };
        st.integral = (st.integral + c.ki * t_s * x_int).clamp(-c.i_max, c.i_max);
    }
    out
}

/// State of the two current PIs: integral parts of u_d and u_q (V).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CurrentPiState {
    pub integral: Dq,
}

/// Current PIs in the estimated d-q frame with voltage limit and conditional-integration
/// anti-windup. `feedforward` is added to the PI output before limiting (V).
/// `u_max` is the largest allowed |u_dq| (V), `f64::INFINITY` for no limit.
/// Returns the limited voltage command u_dq* (V).
#[inline]
pub fn current_pi(
    c: &CurrentCtrlParams,
    st: &mut CurrentPiState,
    i_ref: Dq,
    i: Dq,
    feedforward: Dq,
    u_max: f64,
    t_s: f64,
) -> Dq {
    let e = Dq::new(i_ref.d - i.d, i_ref.q - i.q);
    let u = Dq::new(
        c.kp * e.d + st.integral.d + feedforward.d,
        c.kp * e.q + st.integral.q + feedforward.q,
    );
    let mag2 = u.d * u.d + u.q * u.q;
    if mag2 <= u_max * u_max {
        st.integral.d += c.ki * t_s * e.d;
        st.integral.q += c.ki * t_s * e.q;
        u
    } else {
        // Saturated: integrate only components that reduce the magnitude.
        if e.d * u.d < 0.0 {
            st.integral.d += c.ki * t_s * e.d;
        }
        if e.q * u.q < 0.0 {
            st.integral.q += c.ki * t_s * e.q;
        }
        let mag = mag2.sqrt();
        let k = if mag > 0.0 { u_max / mag } else { 0.0 };
        Dq::new(u.d * k, u.q * k)
    }
}

/// Largest |u_αβ| of linear SVPWM for a DC link of `u_dc` (V): u_dc/√3.
#[inline]
pub fn svpwm_limit(u_dc: f64) -> f64 {
    u_dc.max(0.0) * FRAC_1_SQRT_3
}

/// Phase voltages (star-point referenced) and centred SVPWM duty cycles for the command u_αβ.
///
/// Min-max zero-sequence injection: d_x = ½ + (u_x + u₀)/u_dc with u₀ = −(max + min)/2, clamped
/// to [0, 1]. With u_dc below 1 µV (no DC link; also keeps 1/u_dc finite) the duty cycles are ½
/// (zero average voltage).
#[inline]
pub fn svpwm(u: AlphaBeta, u_dc: f64) -> ([f64; 3], [f64; 3]) {
    let u_abc = inv_clarke(u);
    if u_dc.is_nan() || u_dc < 1e-6 {
        return (u_abc, [0.5; 3]);
    }
    let max = u_abc[0].max(u_abc[1]).max(u_abc[2]);
    let min = u_abc[0].min(u_abc[1]).min(u_abc[2]);
    let u0 = -0.5 * (max + min);
    let inv = 1.0 / u_dc;
    let d = u_abc.map(|x| (0.5 + (x + u0) * inv).clamp(0.0, 1.0));
    (u_abc, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::frames::clarke;

    #[test]
    fn speed_pi_does_not_wind_up_on_a_large_step() {
        let c = SpeedCtrlParams::default();
        let mut st = SpeedPiState::default();
        // 1000 r/min step, speed stays 0 for 50 ms: the error is far outside the band.
        for _ in 0..50_000 {
            speed_pi(&c, &mut st, 104.72, 0.0, 4.0, 1e-6);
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
            speed_pi(&c, &mut st, 104.72, 4.0 * 104.72 - 4.0, 4.0, 1e-6);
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
            let out = speed_pi(&c, &mut st, 100.0, 0.0, 4.0, 1e-6);
            assert!(out.abs() <= 5.0);
        }
        // saturated from the P part alone: the integral stops growing
        assert!(st.integral <= 5.0);
        let i_before = st.integral;
        speed_pi(&c, &mut st, 100.0, 0.0, 4.0, 1e-6);
        assert_eq!(st.integral, i_before);
    }

    #[test]
    fn current_pi_limits_the_vector_and_freezes_the_integral() {
        let c = CurrentCtrlParams::default();
        let mut st = CurrentPiState::default();
        let u_max = 10.0;
        for _ in 0..100_000 {
            let u = current_pi(
                &c,
                &mut st,
                Dq::new(0.0, 100.0),
                Dq::new(0.0, 0.0),
                Dq::new(0.0, 0.0),
                u_max,
                1e-6,
            );
            assert!(u.norm() <= u_max * (1.0 + 1e-12));
        }
        // The integral is not allowed to run beyond what the limit needs.
        assert!(st.integral.q <= u_max, "integral {}", st.integral.q);
    }

    #[test]
    fn svpwm_reproduces_the_command_and_stays_in_range() {
        let u_dc = 300.0;
        for k in 0..72 {
            let th = k as f64 * 5f64.to_radians();
            let u = AlphaBeta::new(th.cos(), th.sin()) * svpwm_limit(u_dc);
            let (u_abc, d) = svpwm(u, u_dc);
            assert!(d.iter().all(|x| (0.0..=1.0).contains(x)));
            // The line-to-line voltages of the duty cycles equal those of the command.
            let v: [f64; 3] = d.map(|x| x * u_dc);
            let back = clarke(v);
            assert!((back - u).norm() < 1e-9, "{back:?} vs {u:?}");
            assert!((clarke(u_abc) - u).norm() < 1e-9);
        }
    }
}
