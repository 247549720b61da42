//! Speed and current controllers, voltage limit and space-vector modulation (the paper's Fig. 3).

use super::fastmath::{clamp, max, min};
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
/// `x1` is the speed error in the unit of `c.error_unit` ([`speed_error`]), `ki_ts` = K₂·T_s.
/// Returns i_q* (A).
#[inline]
pub fn speed_pi(c: &SpeedCtrlParams, st: &mut SpeedPiState, x1: f64, ki_ts: f64) -> f64 {
    let unsat = c.kp * x1 + st.integral;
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
/// anti-windup. `feedforward` is added to the PI output before limiting (V).
/// `u_max` is the largest allowed |u_dq| (V), `f64::INFINITY` for no limit.
/// `ki_ts` = ki·T_s. Returns the limited voltage command u_dq* (V).
#[inline]
pub fn current_pi(
    c: &CurrentCtrlParams,
    st: &mut CurrentPiState,
    i_ref: Dq,
    i: Dq,
    feedforward: Dq,
    u_max: f64,
    ki_ts: f64,
) -> Dq {
    let e = Dq::new(i_ref.d - i.d, i_ref.q - i.q);
    let u = Dq::new(
        c.kp * e.d + st.integral.d + feedforward.d,
        c.kp * e.q + st.integral.q + feedforward.q,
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
        let mag = mag2.sqrt();
        let k = if mag > 0.0 { u_max / mag } else { 0.0 };
        Dq::new(u.d * k, u.q * k)
    }
}

/// Largest |u_αβ| of linear SVPWM for a DC link of `u_dc` (V): u_dc/√3.
#[inline]
pub fn svpwm_limit(u_dc: f64) -> f64 {
    max(u_dc, 0.0) * FRAC_1_SQRT_3
}

/// Phase voltages (star-point referenced) and centred SVPWM duty cycles for the command u_αβ.
///
/// Min-max zero-sequence injection: d_x = ½ + (u_x + u₀)/u_dc with u₀ = −(max + min)/2, clamped
/// to [0, 1]. With u_dc below 1 µV (no DC link; also keeps 1/u_dc finite) the duty cycles are ½
/// (zero average voltage).
#[inline]
pub fn svpwm(u: AlphaBeta, u_dc: f64) -> ([f64; 3], [f64; 3]) {
    let u_abc = inv_clarke(u);
    // below 1 µV or NaN, in one comparison
    if matches!(
        u_dc.partial_cmp(&1e-6),
        None | Some(core::cmp::Ordering::Less)
    ) {
        return (u_abc, [0.5; 3]);
    }
    let hi = max(max(u_abc[0], u_abc[1]), u_abc[2]);
    let lo = min(min(u_abc[0], u_abc[1]), u_abc[2]);
    let u0 = -0.5 * (hi + lo);
    let inv = 1.0 / u_dc;
    let d = u_abc.map(|x| clamp(0.5 + (x + u0) * inv, 0.0, 1.0));
    (u_abc, d)
}

/// The blanking error of each leg as a fraction s_x ∈ [−1, 1] of u_dc·t_d/T (the leg loses
/// s_x·u_dc·t_d/T on average), for the duty cycles `duty` of a centre-aligned period T and the
/// phase currents `i` at its boundary (A).
///
/// The error of an edge follows the sign of the current at that edge: a rising edge loses t_d
/// for i > 0, a falling edge gains t_d for i < 0, so the period's error is
/// ½·[sgn(i(τ_r)) + sgn(i(τ_f))]. The current at the edges is the boundary sample plus the PWM
/// ripple, which is antisymmetric about the period's centre: i(τ_r,f) = i ∓ r_x, with (leg
/// voltages to the negative rail integrated over [0, τ_r = T(1 − d_x)/2], star point isolated)
///
/// ```text
/// r_x = (u_dc·T/(2·L_s))·[⅓·Σ_y max(0, d_y − d_x) + (d_x − d̄)·(1 − d_x)]
/// ```
///
/// `ripple_gain` = u_dc·T/(2·L_s). Where |i| < |r_x| the two edges cancel; with r_x = 0 this is
/// the textbook sgn(i). Each sign is softened linearly over ±`band`.
///
/// A model of the inverter, measured against the switched plant (tests/realistic_10k.rs,
/// `blanking_error_against_current`), not the drive's compensation: fed from the current
/// reference it matched the inverter better but made the closed loop worse (docs/observers.md).
#[inline]
pub fn blanking_fraction(duty: [f64; 3], i: [f64; 3], band: f64, ripple_gain: f64) -> [f64; 3] {
    let mean = (duty[0] + duty[1] + duty[2]) / 3.0;
    core::array::from_fn(|x| {
        let d = duty[x];
        let ahead = duty.iter().map(|&y| (y - d).max(0.0)).sum::<f64>();
        let r = ripple_gain * (ahead / 3.0 + (d - mean) * (1.0 - d));
        let s = |v: f64| (v / band).clamp(-1.0, 1.0);
        0.5 * (s(i[x] + r) + s(i[x] - r))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::frames::clarke;

    /// The ripple at each leg's rising edge against a numerical integral of its star voltage's
    /// deviation from the period mean (centre-aligned legs, isolated star point), and the
    /// fraction's limits: the textbook sgn(i) without ripple, zero inside the ripple.
    #[test]
    fn blanking_fraction_follows_the_ripple_at_the_edges() {
        let (u_dc, t, l) = (300.0, 1e-4, 1e-4);
        let gain = u_dc * t / (2.0 * l);
        for duty in [
            [0.5, 0.5, 0.5],
            [0.9, 0.3, 0.4],
            [0.55, 0.47, 0.48],
            [1.0, 0.0, 0.5],
        ] {
            let mean = duty.iter().sum::<f64>() / 3.0;
            let n = 200_000;
            for x in 0..3 {
                let tau_r = t * (1.0 - duty[x]) / 2.0;
                let mut r = 0.0;
                for j in 0..n {
                    let tau = (j as f64 + 0.5) * tau_r / n as f64;
                    let high = |y: usize| {
                        (tau >= t * (1.0 - duty[y]) / 2.0 && tau <= t * (1.0 + duty[y]) / 2.0) as u8
                            as f64
                    };
                    let u_xn = u_dc * (high(x) - (high(0) + high(1) + high(2)) / 3.0);
                    r += (u_xn - u_dc * (duty[x] - mean)) * tau_r / n as f64 / l;
                }
                // the fraction is zero exactly inside |i| < |r| (tiny band), full outside
                let f_in = blanking_fraction(duty, [0.0; 3], 1e-9, gain)[x];
                assert_eq!(f_in, 0.0);
                for sign in [-1.0, 1.0] {
                    let outside = [sign * (r.abs() * 1.001 + 1e-6); 3];
                    if r.abs() < 1e-6 {
                        continue; // no ripple at this leg's edge (duty 0 or 1)
                    }
                    let inside = [sign * r.abs() * 0.999; 3];
                    assert_eq!(
                        blanking_fraction(duty, outside, 1e-9, gain)[x],
                        sign,
                        "{duty:?} {x} r = {r}"
                    );
                    assert_eq!(
                        blanking_fraction(duty, inside, 1e-9, gain)[x],
                        0.0,
                        "{duty:?} {x} r = {r}"
                    );
                }
            }
            // no ripple: the textbook sign, softened over the band
            let f = blanking_fraction(duty, [2.0, -0.5, 0.0], 1.0, 0.0);
            assert_eq!(f, [1.0, -0.5, 0.0]);
        }
    }

    #[test]
    fn speed_pi_does_not_wind_up_on_a_large_step() {
        let c = SpeedCtrlParams::default();
        let mut st = SpeedPiState::default();
        // 1000 r/min step, speed stays 0 for 50 ms: the error is far outside the band.
        for _ in 0..50_000 {
            speed_pi(&c, &mut st, 104.72, c.ki * 1e-6);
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
            speed_pi(&c, &mut st, 1.0, c.ki * 1e-6);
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
            let out = speed_pi(&c, &mut st, 100.0, c.ki * 1e-6);
            assert!(out.abs() <= 5.0);
        }
        // saturated from the P part alone: the integral stops growing
        assert!(st.integral <= 5.0);
        let i_before = st.integral;
        speed_pi(&c, &mut st, 100.0, c.ki * 1e-6);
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
                c.ki * 1e-6,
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
