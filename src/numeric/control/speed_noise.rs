//! The speed estimate's noise, measured while the drive runs, and the speed PI's bandwidth it
//! allows (`speed_ctrl.noise_limit`; docs/tuning.md §5, "The speed estimate's noise").
//!
//! The speed PI's proportional part passes the estimate's noise to the q current at once:
//! a noise of σ_ω (rad/s mechanical, per sample) becomes k_p·σ_ω of current. Behind a real
//! inverter (ADC noise, the blanking's distortion, the PWM ripple's aliasing) σ_ω is not known at
//! design time and differs between drives, so the drive measures it: the part of the PLL's speed
//! ω̂ above the speed loop's design bandwidth α_d, its mean square over 10/α_d. The part above
//! α_d is ω̂ less a type-2 tracking filter of it (poles (s + α_d)², the high-pass s²/(s + α_d)²):
//! a constant acceleration leaves no residual, so a start at the current limit is not taken for
//! noise. The measure runs while the lock check passes (the noise of a converged estimate; a
//! lost estimate is the supervision's matter, not the speed loop's). While the reference moves
//! (a ramp, the start reference) or the speed error is beyond the PI's integration band (a step
//! the proportional part meets at the current limit) the estimate's deviation from a smooth
//! curve is the transient's, not noise, and the measure holds.
//!
//! When 3·k_p·σ_ω exceeds the limit L the PI's bandwidth is scaled down by s = L/(3·k_p·σ_ω) < 1
//! — k_p by s, k_i by s², the same damping for every inertia — so that the noise current's 3σ
//! stays within L. The true speed's own motion above α_d counts as noise too: the measure errs
//! towards the slower loop.

use crate::numeric::control::params::{SpeedCtrlParams, SpeedErrorUnit};

/// Coefficients of the noise measure and of the bandwidth scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedNoiseCoeffs {
    /// The tracking filter's step gains 2·α_d·T_s and α_d²·T_s (α_d·T_s ≤ 0.5).
    g1: f64,
    g2: f64,
    t_s: f64,
    /// The mean square's step gain 0.1·α_d·T_s, ≤ 1.
    ms: f64,
    /// 1/p: the PLL's electrical speed to mechanical.
    inv_p: f64,
    /// L/(3·k_p) (rad/s mechanical): the σ_ω at which the scale begins.
    sigma_max: f64,
    /// The speed PI's integration band in electrical rad/s: beyond it the measure holds.
    band_e: f64,
    p: f64,
}

/// The measure's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedNoiseState {
    /// The tracking filter's speed (rad/s electrical) and acceleration (rad/s² electrical).
    pub omega_f: f64,
    pub accel_f: f64,
    /// Mean square of the residual ((rad/s)² electrical).
    pub ms: f64,
    /// The speed PI's reference of the last sample (rad/s mechanical).
    pub ref_prev: f64,
    /// The bandwidth scale s in use (1 = the design's).
    pub scale: f64,
}

impl Default for SpeedNoiseState {
    /// Nothing measured: the design's bandwidth.
    fn default() -> Self {
        Self {
            omega_f: 0.0,
            accel_f: 0.0,
            ms: 0.0,
            ref_prev: 0.0,
            scale: 1.0,
        }
    }
}

impl SpeedNoiseCoeffs {
    /// For the speed PI `speed` (its k_p, k_i give α_d = 2·k_i/k_p, the design bandwidth of
    /// J s² + K_t k_p s + K_t k_i = J (s + α_d)²), p pole pairs and the sample period `t_s` (s);
    /// `None` when the limit is off (0) or the PI has no integral part.
    pub fn new(speed: &SpeedCtrlParams, pole_pairs: f64, t_s: f64) -> Option<Self> {
        if speed.noise_limit <= 0.0 || speed.kp <= 0.0 || speed.ki <= 0.0 {
            return None;
        }
        let alpha_d = (2.0 * speed.ki / speed.kp).min(0.5 / t_s);
        Some(Self {
            g1: 2.0 * alpha_d * t_s,
            g2: alpha_d * alpha_d * t_s,
            t_s,
            ms: (0.1 * alpha_d * t_s).min(1.0),
            inv_p: 1.0 / pole_pairs,
            sigma_max: speed.noise_limit / (3.0 * speed.kp),
            band_e: match speed.error_unit {
                SpeedErrorUnit::Mechanical => speed.int_band * pole_pairs,
                SpeedErrorUnit::Electrical => speed.int_band,
            },
            p: pole_pairs,
        })
    }

    /// Start measuring from the speed estimate `omega_e` (rad/s electrical): nothing measured,
    /// the design's bandwidth.
    pub fn reset(&self, st: &mut SpeedNoiseState, omega_e: f64) {
        *st = SpeedNoiseState {
            omega_f: omega_e,
            ..SpeedNoiseState::default()
        };
    }

    /// One sample of the speed estimate `omega_e` (rad/s electrical) against the speed PI's
    /// reference `speed_ref` (rad/s mechanical; `None` in I/f, where the PI does not run), with
    /// the lock check passing (`converged`) or not: the measure and the scale.
    #[inline]
    pub fn update(
        &self,
        st: &mut SpeedNoiseState,
        omega_e: f64,
        speed_ref: Option<f64>,
        converged: bool,
    ) {
        let r = omega_e - st.omega_f;
        st.omega_f += self.t_s * st.accel_f + self.g1 * r;
        st.accel_f += self.g2 * r;
        if !converged {
            return;
        }
        if let Some(w) = speed_ref {
            let moving = w != st.ref_prev;
            st.ref_prev = w;
            if moving || (self.p * w - omega_e).abs() > self.band_e {
                return;
            }
        }
        st.ms += self.ms * (r * r - st.ms);
        let sigma = st.ms.sqrt() * self.inv_p;
        st.scale = if sigma <= self.sigma_max {
            1.0
        } else {
            self.sigma_max / sigma
        };
    }
}

impl crate::numeric::persist::Persist for SpeedNoiseState {
    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in [
            &mut self.omega_f,
            &mut self.accel_f,
            &mut self.ms,
            &mut self.ref_prev,
            &mut self.scale,
        ] {
            f(x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(kp: f64, ki: f64, limit: f64) -> SpeedCtrlParams {
        SpeedCtrlParams {
            kp,
            ki,
            noise_limit: limit,
            ..Default::default()
        }
    }

    /// A clean estimate keeps the design; white noise of σ (electrical, p pole pairs) scales the
    /// bandwidth to L/(3·k_p·σ/p) within the measure's spread, and that makes 3·k_p·s·σ/p = L.
    #[test]
    fn the_scale_keeps_the_noise_current_within_the_limit() {
        let (kp, ki, t_s, p) = (2.0, 200.0, 1e-4, 4.0);
        let c = SpeedNoiseCoeffs::new(&params(kp, ki, 1.0), p, t_s).unwrap();
        let mut st = SpeedNoiseState::default();
        c.reset(&mut st, 100.0);
        for _ in 0..100_000 {
            c.update(&mut st, 100.0, None, true);
        }
        assert_eq!(st.scale, 1.0, "no noise, no change");
        // a constant acceleration (10⁵ rad/s² electrical, a start at the current limit) is
        // tracked: after the filter's transient, no residual
        for k in 0..20_000 {
            c.update(&mut st, 100.0 + 1e5 * t_s * k as f64, None, true);
        }
        assert!(st.ms.sqrt() < 1e-6, "ramp residual {}", st.ms.sqrt());
        // uniform noise of rms σ: 3·kp·σ/p = 3·2·2/4 = 3 A against L = 1 A
        let sigma = 2.0;
        let mut x: u64 = 12345;
        let mut s_sum = 0.0;
        let n = 400_000;
        for k in 0..n {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            c.update(&mut st, 100.0 + sigma * 12f64.sqrt() * u, None, true);
            if k >= n / 2 {
                s_sum += st.scale;
            }
        }
        let s = s_sum / (n / 2) as f64;
        // the high-pass keeps all but α_d·T_s/2 of white noise's power
        let want = 1.0 / (3.0 * kp * sigma / p);
        assert!((s / want - 1.0).abs() < 0.03, "scale {s} against {want}");
    }

    #[test]
    fn off_without_a_limit_or_an_integral() {
        assert!(SpeedNoiseCoeffs::new(&params(2.0, 200.0, 0.0), 4.0, 1e-4).is_none());
        assert!(SpeedNoiseCoeffs::new(&params(2.0, 0.0, 1.0), 4.0, 1e-4).is_none());
    }
}
