//! Space-vector modulation and its voltage limit: the command u_αβ to phase voltages and duty
//! cycles; the voltage-mode law of the forced-frame starts, limited to that circle.

use crate::numeric::math::fastmath::{clamp, max, min};
use crate::numeric::math::frames::{inv_clarke, AlphaBeta, Dq, FRAC_1_SQRT_3};

/// Largest |u_αβ| of linear SVPWM for a DC link of `u_dc` (V): u_dc/√3.
#[inline]
pub fn svpwm_limit(u_dc: f64) -> f64 {
    max(u_dc, 0.0) * FRAC_1_SQRT_3
}

/// `u` scaled onto the circle |u| = `u_max` when it lies outside (its direction kept), else `u`.
/// The current PIs and the standstill PI of the identification limit with their own operations
/// (docs/architecture.md, "Three voltage limits").
#[inline]
pub fn limit_to_circle(u: Dq, u_max: f64) -> Dq {
    let m = u.norm();
    if m > u_max {
        Dq::new(u.d * u_max / m, u.q * u_max / m)
    } else {
        u
    }
}

/// Voltage-mode current control in a frame forced at speed `omega` (rad/s electrical), no
/// integrator: u = R·i* + r_v·(i* − i) + the cross terms (−ω·L_q·i_q on d, ω·L_d·i_d on q) +
/// the EMF ψ·ω on the q axis, limited to |u| ≤ `u_max`. The virtual resistance r_v acts as a resistance, so a rotor that swings against
/// the forced vector induces a current that damps it (a current PI would reject that current and
/// leave the swing undamped). Used by the identification's align and spin and by the drive's
/// align and I/f start (which adds its I/f integral before the limit).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn voltage_mode(
    r: f64,
    r_v: f64,
    (l_d, l_q): (f64, f64),
    psi: f64,
    omega: f64,
    i_ref: Dq,
    i: Dq,
    u_max: f64,
) -> Dq {
    let (w_ld, w_lq) = (omega * l_d, omega * l_q);
    let u = Dq::new(
        r * i_ref.d + r_v * (i_ref.d - i.d) - w_lq * i.q,
        r * i_ref.q + r_v * (i_ref.q - i.q) + w_ld * i.d + psi * omega,
    );
    limit_to_circle(u, u_max)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::math::frames::clarke;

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
