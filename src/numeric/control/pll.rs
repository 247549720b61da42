//! Angle and speed from the back-EMF estimate (docs/paper.md §7–§9: eqs. 25–31 corrected).
//!
//! Phase detector (eq. 25, with the sign convention of docs/paper.md §2):
//! Δe = −ê_α cos θ̂ − ê_β sin θ̂ = Ê sin(θ_e − θ̂_e), Ê = ψ_f ω_e.
//!
//! Normalised PLL (IFSMO): ε = Δe / Ê_n, Ê_n = ψ_f·σ·max(|ω̂|, ω_Δ); Δθ = shaping(ε);
//! dω̂/dt = λ²·Δθ, dθ̂/dt = ω̂ + 2λ·Δθ (the "differential link" is an integrator, docs/paper.md §7),
//! so the linearised loop has the poles s² + 2λs + λ² (docs/paper.md §7) at every speed above ω_Δ.
//! λ = λ0 for |ω̂| ≥ ω_Δ, max(λ0·|ω̂|/ω_Δ, λ_min) below (eqs. 29–31, docs/paper.md §8).
//!
//! σ is the direction of rotation the phase detector assumes. It is taken from the EMF estimate
//! itself, σ = sgn(ê_q) with ê_q = −ê_α sin θ̂ + ê_β cos θ̂ (with hysteresis), not from sgn(ω̂):
//! under acceleration α the speed estimate of a type-2 PLL lags by 2α/λ, so in a fast reversal
//! sgn(ω̂) still has the old sign for a while after the rotor has crossed zero; the normalised
//! loop then has positive feedback and runs away (θ̂ ends up 180° off, ω̂ at the limit). ê_q has
//! the sign of the EMF the PLL is fed, so the loop gain stays positive through zero speed. At
//! standstill (|ê| < ψ_f·ω_Δ and |ω̂| < ω_Δ) σ follows the commanded direction (sign of the speed
//! reference) and keeps its last value when that is zero. In steady state
//! σ = sgn(ω̂) (docs/paper.md §9).
//!
//! Mid-interval phase detector (`pll.midpoint`): the forward-Euler observer's ê_k is, in
//! steady state, the EMF averaged over [t_k, t_k+1], i.e. the EMF at t_k + T_s/2. Compared with
//! θ̂_k it makes θ̂ lead the rotor by ω_e·T_s/2 (0.0209 rad at 1000 r/min and 10 kHz, measured).
//! With `midpoint` the detector uses θ̂_k + ω̂_k·T_s/2, the estimated angle at the same instant as
//! ê_k, which removes that offset from θ̂ itself (so Park, inverse Park and the output agree).
//!
//! Fixed-gain PLL (the FSMO baseline): the same loop without normalisation, gains designed at
//! ω_design: ε = σ·Δe/(ψ_f·ω_design), linear shaping, λ = λ0 at every speed. Its bandwidth and
//! damping therefore fall with speed (ω_n = λ0·√(|ω|/ω_design)).
//!
//! Angle tracker (SMO+LPF): a type-2 loop with the same dynamics on the angle error
//! wrap(θ_atan − θ̂), where θ_atan = atan2(−ê_α, ê_β) + σ·atan(|ω̂|/ω_c) compensates the low-pass lag.

use super::params::{PllParams, PllShaping};
use crate::numeric::math::fastmath::max;
use crate::numeric::math::frames::{park, wrap_2pi, wrap_pi, AlphaBeta, CosSin, Dq};

/// PLL state: the estimates themselves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PllState {
    /// Estimated electrical angle θ̂_e (rad), wrapped to [0, 2π).
    pub theta: f64,
    /// Estimated electrical speed ω̂_e (rad/s).
    pub omega: f64,
    /// Direction of rotation σ ∈ {−1, +1}.
    pub sigma: f64,
    /// Last normalised phase error ε (1), for supervision.
    pub eps: f64,
    /// cos/sin of θ̂ carried from the last step by rotating the previous pair by the increment
    /// of θ̂ (valid while `cs_of == theta`; see [`PllState::cos_sin`]).
    pub cs: CosSin,
    /// The θ̂ that `cs` belongs to.
    pub cs_of: f64,
}

impl PllState {
    /// cos/sin of θ̂: the incrementally rotated pair when it belongs to the current θ̂ and
    /// `exact` is false, otherwise computed with `sin_cos` (after θ̂ was set from outside, and
    /// whenever the caller resynchronises to bound the rounding drift of repeated rotations).
    #[inline]
    pub fn cos_sin(&self, exact: bool) -> CosSin {
        if !exact && self.cs_of == self.theta {
            self.cs
        } else {
            CosSin::of(self.theta)
        }
    }
}

impl Default for PllState {
    fn default() -> Self {
        Self {
            theta: 0.0,
            omega: 0.0,
            sigma: 1.0,
            eps: 0.0,
            cs: CosSin { cos: 1.0, sin: 0.0 },
            cs_of: 0.0,
        }
    }
}

/// How the angle error is obtained from ê.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PllMode {
    /// Normalised phase detector with speed-scheduled λ (the paper's PLL, IFSMO).
    Normalised,
    /// Fixed-gain phase detector designed at ω_design (the FSMO baseline).
    Fixed,
    /// Angle tracker on atan2 of a low-passed EMF with lag compensation (SMO+LPF).
    Atan2,
}

/// Raw phase-detector output Δe = −ê_α cos θ̂ − ê_β sin θ̂ (V) = Ê·sin(θ − θ̂).
#[inline]
pub fn phase_detector(e_hat: AlphaBeta, cos_t: f64, sin_t: f64) -> f64 {
    -e_hat.alpha * cos_t - e_hat.beta * sin_t
}

/// Error shaping Δθ = f(ε) (docs/paper.md §7). ε is clamped to [−1, 1] first.
#[inline]
pub fn shape(shaping: PllShaping, eps: f64) -> f64 {
    let e = || eps.clamp(-1.0, 1.0);
    match shaping {
        PllShaping::Paper => e() + e() * e() * e() / 3.0,
        // (clamped inside, beyond the series)
        PllShaping::Asin => asin_near_lock(eps),
        PllShaping::Linear => e(),
    }
}

/// asin(ε): near lock (|ε| ≤ 0.05, where the PLL spends its time) by its series to ε¹¹ (the
/// first omitted term, 231ε¹³/13312, is below 3·10⁻¹⁹), beyond with `asin` of ε clamped to
/// [−1, 1].
#[inline]
fn asin_near_lock(e: f64) -> f64 {
    if e.abs() <= 0.05 {
        let e2 = e * e;
        e * (1.0
            + e2 * (1.0 / 6.0
                + e2 * (3.0 / 40.0
                    + e2 * (5.0 / 112.0 + e2 * (35.0 / 1152.0 + e2 * (63.0 / 2816.0))))))
    } else {
        e.clamp(-1.0, 1.0).asin()
    }
}

/// Scheduled PLL bandwidth λ(|ω̂|) (rad/s), eqs. 29–31 corrected.
#[inline]
pub fn scheduled_lambda(p: &PllParams, omega_abs: f64) -> f64 {
    if omega_abs >= p.omega_crit {
        p.lambda0
    } else {
        max(p.lambda0 * omega_abs / p.omega_crit, p.lambda_min)
    }
}

/// Per-sample PLL coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PllCoeffs {
    pub params: PllParams,
    pub mode: PllMode,
    pub psi_f: f64,
    pub t_s: f64,
    /// SMO+LPF: corner k/(Δ·L_s) (rad/s) of the saturated current observer, which filters the
    /// EMF like a first-order low-pass before the LPF does; its lag is compensated too.
    pub smo_corner: f64,
    /// Reference kernels (`asin`) instead of the series near lock (`Kernels::Libm`).
    pub libm: bool,
    /// The loop gains per sample at λ = λ0: (T_s·λ0², 2·T_s·λ0).
    gains0: (f64, f64),
}

impl PllCoeffs {
    /// The coefficients of `params` with the detector `mode` for the flux ψ_f `psi_f` (V·s),
    /// the sample period `t_s` (s), the SMO+LPF corner `smo_corner` (rad/s) and the kernels.
    pub fn new(
        params: PllParams,
        mode: PllMode,
        psi_f: f64,
        t_s: f64,
        smo_corner: f64,
        libm: bool,
    ) -> Self {
        Self {
            params,
            mode,
            psi_f,
            t_s,
            smo_corner,
            libm,
            gains0: Self::gains_of(t_s, params.lambda0),
        }
    }

    /// (T_s·λ², 2·T_s·λ): the speed and angle gains per sample of the bandwidth λ.
    #[inline(always)]
    fn gains_of(t_s: f64, lambda: f64) -> (f64, f64) {
        (t_s * lambda * lambda, t_s * 2.0 * lambda)
    }

    /// The gains per sample of λ(|ω̂|) (eqs. 29–31), the precomputed ones at and above ω_Δ.
    #[inline(always)]
    fn scheduled_gains(&self, p: &PllParams, omega_abs: f64) -> (f64, f64) {
        if omega_abs >= p.omega_crit && p.lambda0 == self.params.lambda0 {
            self.gains0
        } else {
            Self::gains_of(self.t_s, scheduled_lambda(p, omega_abs))
        }
    }

    /// Update σ, the direction of rotation the phase detector assumes (docs/paper.md §9, robust
    /// at zero speed): the sign of ê_q = −ê_α sin θ̂ + ê_β cos θ̂, the EMF estimate projected on the
    /// estimated q axis. While the angle error is below 90° this is the sign of the EMF the PLL
    /// is actually fed, so the loop gain can never become negative — unlike sgn(ω̂), which lags the
    /// true speed by 2α/λ under acceleration α and still has the old sign when the rotor crosses
    /// zero during a fast reversal (the loop then has positive feedback and runs away).
    /// σ changes only once σ·ê_q < −ψ_f·ω_Δ/10 (hysteresis against noise at standstill). While
    /// |ê| is below ψ_f·ω_Δ and |ω̂| < ω_Δ (standstill, nothing to observe) σ follows the
    /// commanded direction (sign of the speed reference), and keeps its value when that is zero.
    /// `e_q` is ê_q in the detector's frame, `speed_ref` the speed reference (its sign is the
    /// commanded direction, 0 none).
    #[inline]
    fn update_sigma(&self, st: &mut PllState, e_hat: AlphaBeta, e_q: f64, speed_ref: f64) {
        let e_floor = self.psi_f * self.params.omega_crit;
        if st.sigma * e_q < -0.1 * e_floor {
            st.sigma = -st.sigma;
        } else if st.omega.abs() < self.params.omega_crit
            && speed_ref != 0.0
            && e_hat.alpha * e_hat.alpha + e_hat.beta * e_hat.beta < e_floor * e_floor
        {
            st.sigma = 1.0f64.copysign(speed_ref);
        }
    }

    /// The normalised detector (Δe = −ê_d) and its shaping: Δθ and the scheduled gains.
    #[inline(always)]
    fn normalised(
        &self,
        st: &mut PllState,
        e_d: f64,
        shaping: PllShaping,
        libm: bool,
    ) -> (f64, (f64, f64)) {
        let p = &self.params;
        let e_n = self.psi_f * st.sigma * max(st.omega.abs(), p.omega_crit);
        let eps = -e_d / e_n;
        st.eps = eps;
        let dtheta = match shaping {
            PllShaping::Asin if libm => eps.clamp(-1.0, 1.0).asin(),
            shaping => shape(shaping, eps),
        };
        (dtheta, self.scheduled_gains(p, st.omega.abs()))
    }

    /// The rotation by ½·ω̂_k·T_s of the state's speed estimate.
    #[inline]
    pub fn half_sample(&self, st: &PllState) -> CosSin {
        CosSin::small(0.5 * st.omega * self.t_s)
    }

    /// The paper's PLL: normalised, `asin` shaping with the fast kernel, no mid-interval
    /// detector — what [`step`](Self::step) with `PAPER = true` assumes.
    pub fn is_paper(&self) -> bool {
        self.mode == PllMode::Normalised && self.params.shaping == PllShaping::Asin && !self.libm
    }

    /// Advance from t_k to t_k+1 with the EMF estimate ê_k; `lpf_cutoff` is ω_c for `Atan2`.
    ///
    /// `cs_theta` is cos/sin of `st.theta` and `e_dq` = park(ê_k, cs_theta) (the caller has both
    /// for its Park transforms); `rot` the rotations by ½·ω̂·T_s ([`PllCoeffs::half_sample`], used
    /// with `midpoint`) and ω̂·T_s; `speed_ref` the speed reference (its sign is the commanded
    /// direction at standstill, 0 none). `PAPER = true` only where [`is_paper`](Self::is_paper)
    /// holds: the other detectors' branches are compiled out, and with `MID = false` the
    /// mid-interval detector too (then `midpoint` must be off).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn step<const PAPER: bool, const MID: bool>(
        &self,
        st: &mut PllState,
        cs_theta: CosSin,
        rot: Rotations,
        e_hat: AlphaBeta,
        e_dq: Dq,
        speed_ref: f64,
        lpf_cutoff: f64,
    ) {
        debug_assert!(!PAPER || self.is_paper());
        debug_assert!(!PAPER || MID || !self.params.midpoint);
        let p = &self.params;
        let midpoint = (!PAPER || MID) && p.midpoint;
        // ê_k is the EMF over [t_k, t_k+1] (forward-Euler observer): compare it with the angle at
        // the middle of the interval when `midpoint` is on, so that θ̂ itself has no T_s/2 offset.
        // ê in the detector's frame: Δe = −ê_d = Ê·sin(θ − θ̂) (eq. 25), and ê_q
        let e_pd = if midpoint {
            park(e_hat, cs_theta.plus(rot.half))
        } else {
            e_dq
        };
        let theta_pd = if midpoint {
            st.theta + 0.5 * st.omega * self.t_s
        } else {
            st.theta
        };
        self.update_sigma(st, e_hat, e_pd.q, speed_ref);
        let (dtheta, (gain_w, gain_t)) = match self.mode {
            _ if PAPER => self.normalised(st, e_pd.d, PllShaping::Asin, false),
            PllMode::Normalised => self.normalised(st, e_pd.d, p.shaping, self.libm),
            PllMode::Fixed => {
                let eps = st.sigma * -e_pd.d / (self.psi_f * p.omega_design);
                st.eps = eps;
                (eps, self.gains0)
            }
            PllMode::Atan2 => {
                let w_abs = st.omega.abs();
                let lag = (w_abs / lpf_cutoff).atan() + (w_abs / self.smo_corner).atan();
                // The EMF points along +q turning forward and along −q turning backward.
                let theta_m =
                    f64::atan2(-st.sigma * e_hat.alpha, st.sigma * e_hat.beta) + st.sigma * lag;
                // Weight by the EMF magnitude so that noise at standstill does not steer the loop.
                let w = (e_hat.norm() / (self.psi_f * p.omega_crit)).min(1.0);
                let err = wrap_pi(theta_m - theta_pd) * w;
                st.eps = err.sin();
                let sched = PllParams {
                    lambda0: p.lambda_atan,
                    lambda_min: p.lambda_min.min(p.lambda_atan),
                    ..*p
                };
                (err, self.scheduled_gains(&sched, st.omega.abs()))
            }
        };
        let omega_k = st.omega;
        st.omega += gain_w * dtheta;
        let correction = gain_t * dtheta;
        st.theta = wrap_2pi(st.theta + (self.t_s * omega_k + correction));
        // cos/sin of the new θ̂ by rotating those of the old one by ω̂_k·T_s (the rotation the
        // caller has) and the correction (near zero while locked: two terms of the series)
        st.cs = cs_theta.plus(rot.full.plus(CosSin::near_zero(correction)));
        st.cs_of = st.theta;
    }
}

/// The rotations by ½·ω̂_k·T_s and ω̂_k·T_s of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotations {
    pub half: CosSin,
    pub full: CosSin,
}

impl Rotations {
    /// Both rotations for the electrical speed `omega` (rad/s) and the sample period `t_s` (s),
    /// from the series (tests and callers without their own).
    pub fn of(omega: f64, t_s: f64) -> Self {
        let half = CosSin::small(0.5 * omega * t_s);
        Self {
            half,
            full: half.double(),
        }
    }
}

// ---- Saved state (FMU state serialisation): the estimates and the carried cos/sin, in this
// order. ----

impl crate::numeric::persist::Persist for PllState {
    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in [
            &mut self.theta,
            &mut self.omega,
            &mut self.sigma,
            &mut self.eps,
            &mut self.cs.cos,
            &mut self.cs.sin,
            &mut self.cs_of,
        ] {
            f(x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::TAU;

    /// docs/paper.md §2: the phase detector must have the sign of θ − θ̂ for both speed signs once
    /// normalised by the signed speed, otherwise the PLL has positive feedback.
    #[test]
    fn phase_detector_sign_for_both_speed_signs() {
        let psi = 0.25;
        for &omega in &[400.0, -400.0] {
            for k in 0..12 {
                let theta = k as f64 * TAU / 12.0;
                let e = AlphaBeta::new(-theta.sin(), theta.cos()) * (psi * omega);
                for &d in &[0.3, -0.3] {
                    let th_hat = theta - d; // θ − θ̂ = d
                    let de = phase_detector(e, th_hat.cos(), th_hat.sin());
                    let eps = de / (psi * omega);
                    assert!((eps - d.sin()).abs() < 1e-12, "ε = sin(θ − θ̂)");
                }
            }
        }
    }

    #[test]
    fn asin_series_matches_asin_to_rounding() {
        for k in -10_000..=10_000 {
            let e = k as f64 * (0.06 / 10_000.0);
            let d = (asin_near_lock(e) - e.asin()).abs();
            assert!(d <= 1.5e-17_f64.max(e.abs() * 2.3e-16), "ε = {e}: {d:e}");
        }
    }

    #[test]
    fn shaping_options() {
        assert!((shape(PllShaping::Asin, 0.5) - 0.5f64.asin()).abs() < 1e-15);
        assert!((shape(PllShaping::Paper, 0.5) - (0.5 + 0.125 / 3.0)).abs() < 1e-15);
        assert_eq!(shape(PllShaping::Linear, 0.5), 0.5);
        assert_eq!(shape(PllShaping::Asin, 7.0), core::f64::consts::FRAC_PI_2);
    }

    #[test]
    fn schedule_has_a_floor_and_reaches_lambda0() {
        let p = PllParams::default();
        assert_eq!(scheduled_lambda(&p, 0.0), p.lambda_min);
        assert_eq!(scheduled_lambda(&p, p.omega_crit), p.lambda0);
        assert_eq!(scheduled_lambda(&p, 1e4), p.lambda0);
    }

    /// With an ideal EMF rotating at constant speed the normalised PLL locks in both directions,
    /// from any initial angle error below 90°, with zero steady-state error.
    #[test]
    fn normalised_pll_locks_forward_and_reverse() {
        let t_s = 1e-6;
        let psi = 0.25;
        for &omega in &[418.9, -418.9, 41.89, -41.89] {
            for &shaping in &[PllShaping::Paper, PllShaping::Asin, PllShaping::Linear] {
                let c = PllCoeffs::new(
                    PllParams {
                        shaping,
                        ..Default::default()
                    },
                    PllMode::Normalised,
                    psi,
                    t_s,
                    f64::INFINITY,
                    false,
                );
                let mut st = PllState {
                    theta: 1.0,
                    ..Default::default()
                };
                let n = 100_000;
                let mut theta: f64 = 0.0;
                for _ in 0..n {
                    let e = AlphaBeta::new(-theta.sin(), theta.cos()) * (psi * omega);
                    let cs = CosSin::of(st.theta);
                    let rot = Rotations::of(st.omega, t_s);
                    // (both instances: the paper's configuration has its own)
                    if c.is_paper() {
                        c.step::<true, true>(&mut st, cs, rot, e, park(e, cs), omega.signum(), 0.0);
                    } else {
                        c.step::<false, false>(
                            &mut st,
                            cs,
                            rot,
                            e,
                            park(e, cs),
                            omega.signum(),
                            0.0,
                        );
                    }
                    theta += omega * t_s;
                }
                let err = wrap_pi(st.theta - theta);
                assert!(err.abs() < 1e-4, "ω={omega} {shaping:?}: angle error {err}");
                assert!(
                    (st.omega - omega).abs() < 1e-2 * omega.abs(),
                    "ω={omega} {shaping:?}: speed {}",
                    st.omega
                );
            }
        }
    }

    /// A fast reversal with an ideal EMF (α = 1.2·10⁵ rad/s², as in S5): the speed estimate lags
    /// by 2α/λ, so sgn(ω̂) is wrong just after the zero crossing. σ from ê_q keeps the loop gain
    /// positive: the PLL stays locked through zero speed, in both directions.
    #[test]
    fn normalised_pll_survives_a_fast_reversal_both_ways() {
        let t_s = 1e-6;
        let psi = 0.25;
        for &w0 in &[209.4f64, -209.4] {
            let c = PllCoeffs::new(
                PllParams {
                    lambda0: 2000.0,
                    ..Default::default()
                },
                PllMode::Normalised,
                psi,
                t_s,
                f64::INFINITY,
                false,
            );
            let alpha = -w0.signum() * 1.2e5;
            let mut st = PllState {
                omega: w0,
                sigma: w0.signum(),
                ..Default::default()
            };
            let (mut theta, mut omega) = (0.0f64, w0);
            let mut worst = 0.0f64;
            for k in 0..20_000 {
                let t = k as f64 * t_s;
                let e = AlphaBeta::new(-theta.sin(), theta.cos()) * (psi * omega);
                let cs = CosSin::of(st.theta);
                let rot = Rotations::of(st.omega, t_s);
                c.step::<false, false>(&mut st, cs, rot, e, park(e, cs), -w0.signum(), 0.0);
                if t < 2.0 * w0.abs() / 1.2e5 {
                    omega += alpha * t_s;
                }
                theta += omega * t_s;
                worst = worst.max(wrap_pi(st.theta - theta).abs());
            }
            // ramp error α/λ² = 0.03 rad, more near zero speed where the normalised gain drops
            assert!(worst < 0.25, "w0={w0}: worst angle error {worst}");
            assert!(
                (st.omega + w0).abs() < 0.01 * w0.abs(),
                "w0={w0}: {}",
                st.omega
            );
        }
    }
}
