//! Back-EMF observers (docs/paper.md §3–§5), discretised at the sample period T_s.
//!
//! Full-order observer (IFSMO and FSMO), element-wise on α and β, ĩ = î − i:
//!
//! ```text
//! dî/dt = (−R_s î + u − ê)/L_s − (k/L_s)·Γ(s)        eq. (5), corrected (docs/paper.md §3)
//! dê/dt = ω̂_e J₂ ê + (m/L_s)·Γ(s)
//! ```
//!
//! * IFSMO: s = ĩ + χ·|ĩ|^γ·sgn(ĩ) (eq. 7); Γ(s) = sgn(s) for |s| ≥ Δ, tanh(π·s/Δ) inside (eq. 6).
//! * FSMO:  s = ĩ; Γ = sat(ĩ/Δ) or sgn(ĩ).
//! * Ablation of the IFSMO (`observer.ifsmo_surface`, `observer.ifsmo_switch`): the linear
//!   surface s = ĩ keeps the boundary layer alone (χ = 0); the sign switch keeps the surface
//!   alone, Γ = sgn(s) = sgn(ĩ) — the FSMO's sign function, so with the normalised PLL
//!   (`pll.select`) it differs from the sign FSMO only in the PLL.
//!
//! Because s is monotone in ĩ, sgn(s) = sgn(ĩ): outside the boundary layer the IFSMO equals the
//! FSMO; inside, the surface steepens the layer, with infinite slope at ĩ = 0 (docs/paper.md §4).
//! On the sliding manifold the equivalent control is Γ_eq = −ẽ/k, so
//! dê/dt = ω̂ J₂ ê − M (ê − e), M = m/(k·L_s): a first-order tracking filter of bandwidth M
//! centred at ω̂, with no phase lag when ω̂ = ω (not a "second-order LPF", docs/paper.md §5).
//!
//! Discretisation: forward Euler for the current model and the switching injection; the ω̂J₂ê
//! rotation is applied exactly (rotation by ω̂·T_s), so the EMF amplitude is not inflated by Euler
//! at coarse sampling.
//!
//! The IFSMO's Γ(ĩ) = Γ(s(ĩ)) is one odd function of the current error for a parameter set: it
//! is prepared once per parameter change ([`BoundaryLayer`], within 2.5·10⁻¹⁴ relative of the
//! libm formula) and evaluated for both axes at once; `Kernels::Libm` evaluates the formula with
//! `powf` and `tanh`.
//!
//! SMO+LPF (Kim 2011, Microchip AN1078): the current model is driven by z = k·sat(ĩ/Δ) in place of
//! ê + kΓ, and ê is a first-order low-pass of z with cut-off ω_c = max(r·|ω̂|, ω_c,min); its phase
//! lag atan(|ω̂|/ω_c) is added back when the angle is taken with atan2.

use super::params::{
    FsmoSwitch, IfsmoSurface, IfsmoSwitch, MotorParams, ObserverKind, ObserverParams,
};
use super::switching::BoundaryLayer;
use crate::numeric::math::fastmath::{self, PowGamma};
use crate::numeric::math::frames::{AlphaBeta, CosSin};

pub(crate) use crate::numeric::math::fastmath::sgn;

/// IFSMO sliding variable s = ĩ + χ·|ĩ|^γ·sgn(ĩ), eq. (7); `pow` is |x|^γ for the fixed γ
/// (table-driven, within 1e-15 relative of `powf`, see [`crate::numeric::math::fastmath`]).
#[inline]
pub fn ifsmo_surface(i_err: f64, chi: f64, pow: &PowGamma) -> f64 {
    // χ|ĩ|^γ·sgn(ĩ) without a branch on the sign (ĩ changes sign at random on the manifold);
    // at ĩ = 0 the term is ±0, and s = 0 as with sgn(0) = 0
    i_err + (chi * pow.pow(i_err.abs())).copysign(i_err)
}

/// Variable boundary layer switching function, eq. (6): sgn(s) for |s| ≥ Δ, tanh(π·s/Δ) inside
/// (`pi_over_delta` = π/Δ). The paper writes tanh as 1 − 2/(e^{2δs} + 1), δ = π/Δ.
#[inline]
pub fn boundary_layer(s: f64, delta: f64, pi_over_delta: f64) -> f64 {
    if s.abs() >= delta {
        sgn(s)
    } else {
        fastmath::tanh(pi_over_delta * s)
    }
}

/// sat(x) = clamp(x, −1, 1).
#[inline]
pub fn sat(x: f64) -> f64 {
    x.clamp(-1.0, 1.0)
}

/// State of the full-order observers and of the SMO+LPF current model.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObserverState {
    /// Estimated stator current î (A).
    pub i_hat: AlphaBeta,
    /// Estimated back-EMF ê (V).
    pub e_hat: AlphaBeta,
}

/// Which switching function Γ an observer applies (resolved once from the configuration).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Switch {
    /// IFSMO: the prepared boundary layer on the power-law surface ([`BoundaryLayer`]).
    Layer,
    /// IFSMO with the libm reference kernels (`powf`, `tanh`).
    LayerLibm,
    /// sgn(ĩ): the FSMO's sign function, and the IFSMO's sign switch (sgn(s) = sgn(ĩ)).
    Sign,
    /// sat(ĩ/Δ): the saturated FSMO and the SMO+LPF.
    Sat,
}

/// Precomputed per-sample coefficients of an observer (derived from parameters, never state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverCoeffs {
    kind: ObserverKind,
    switch: Switch,
    /// T_s/L_s (A/(V)).
    ts_over_l: f64,
    /// 1 − R_s·T_s/L_s.
    decay: f64,
    k: f64,
    /// m·T_s/L_s (V per unit of Γ per sample).
    m_ts_over_l: f64,
    /// Γ of the IFSMO: surface χ, γ and layer Δ prepared once.
    layer: BoundaryLayer,
    inv_delta: f64,
    lpf_ratio: f64,
    lpf_min: f64,
    t_s: f64,
}

impl ObserverCoeffs {
    pub fn new(p: &ObserverParams, motor: &MotorParams, t_s: f64) -> Self {
        // the stator model in α-β with L_d (the extended-EMF form of a salient rotor; L_s for a
        // round one): the drive takes the saliency's cross term off the voltage it feeds in
        let ts_over_l = t_s / motor.ld();
        let chi = match p.ifsmo_surface {
            IfsmoSurface::Power => p.chi,
            IfsmoSurface::Linear => 0.0,
        };
        let switch = match (p.kind, p.fsmo_switch) {
            // sgn(s) = sgn(ĩ): the surface changes nothing without the layer
            (ObserverKind::Ifsmo, _) if p.ifsmo_switch == IfsmoSwitch::Sign => Switch::Sign,
            (ObserverKind::Ifsmo, _) => Switch::Layer,
            (ObserverKind::Fsmo, FsmoSwitch::Sign) => Switch::Sign,
            (ObserverKind::Fsmo, FsmoSwitch::Saturation) | (ObserverKind::SmoLpf, _) => Switch::Sat,
        };
        Self {
            kind: p.kind,
            switch,
            ts_over_l,
            decay: 1.0 - motor.r_s * ts_over_l,
            k: p.k,
            m_ts_over_l: p.m * ts_over_l,
            layer: BoundaryLayer::new(chi, p.gamma, p.delta),
            inv_delta: 1.0 / p.delta,
            lpf_ratio: p.lpf_ratio,
            lpf_min: p.lpf_min,
            t_s,
        }
    }

    /// The same coefficients with the libm reference kernels (`Kernels::Libm`).
    pub fn with_libm(self, libm: bool) -> Self {
        let switch = match self.switch {
            Switch::Layer | Switch::LayerLibm if libm => Switch::LayerLibm,
            Switch::LayerLibm => Switch::Layer,
            s => s,
        };
        Self { switch, ..self }
    }

    pub fn kind(&self) -> ObserverKind {
        self.kind
    }

    /// Switching function Γ of one axis for the current error ĩ.
    #[inline(always)]
    fn gamma_fn(&self, i_err: f64) -> f64 {
        match self.switch {
            Switch::Layer => self.layer.eval(i_err),
            Switch::LayerLibm => self.layer.reference(i_err),
            Switch::Sign => sgn(i_err),
            Switch::Sat => sat(i_err * self.inv_delta),
        }
    }

    /// Low-pass cut-off (rad/s) of the SMO+LPF at the estimated electrical speed.
    #[inline]
    pub fn lpf_cutoff(&self, omega_e_hat: f64) -> f64 {
        (self.lpf_ratio * omega_e_hat.abs()).max(self.lpf_min)
    }

    /// Advance the observer by one sample from t_k to t_k+1.
    ///
    /// `i` is the measured current at t_k, `u` the voltage applied over [t_k, t_k+1],
    /// `omega_e_hat` the estimated electrical speed (rad/s) used by the ω̂J₂ê coupling (full order)
    /// or the low-pass cut-off (SMO+LPF).
    #[inline]
    pub fn step(&self, st: &mut ObserverState, i: AlphaBeta, u: AlphaBeta, omega_e_hat: f64) {
        let rot = CosSin::small(omega_e_hat * self.t_s);
        self.step_rot::<false>(st, i, u, omega_e_hat, rot);
    }

    /// The IFSMO with the prepared boundary layer: what [`step_rot`](Self::step_rot) with
    /// `IFSMO = true` assumes.
    pub fn is_ifsmo_layer(&self) -> bool {
        self.kind == ObserverKind::Ifsmo && self.switch == Switch::Layer
    }

    /// [`step`](Self::step) with the rotation by ω̂·T_s of the EMF model supplied by the caller
    /// (the drive derives it from the half-sample rotation it needs anyway). `IFSMO = true`
    /// only where [`is_ifsmo_layer`](Self::is_ifsmo_layer) holds: the other observers' branches
    /// are compiled out.
    #[inline(always)]
    pub fn step_rot<const IFSMO: bool>(
        &self,
        st: &mut ObserverState,
        i: AlphaBeta,
        u: AlphaBeta,
        omega_e_hat: f64,
        rot: CosSin,
    ) {
        debug_assert!(!IFSMO || self.is_ifsmo_layer());
        let i_err = st.i_hat - i;
        let g = if IFSMO || self.switch == Switch::Layer {
            let [a, b] = self.layer.eval2([i_err.alpha, i_err.beta]);
            AlphaBeta::new(a, b)
        } else {
            AlphaBeta::new(self.gamma_fn(i_err.alpha), self.gamma_fn(i_err.beta))
        };
        match self.kind {
            _ if IFSMO => self.full_order(st, u, g, rot),
            ObserverKind::Ifsmo | ObserverKind::Fsmo => self.full_order(st, u, g, rot),
            ObserverKind::SmoLpf => {
                let z = g * self.k;
                st.i_hat = st.i_hat * self.decay + (u - z) * self.ts_over_l;
                let w_c = self.lpf_cutoff(omega_e_hat);
                let a = 1.0 - (-w_c * self.t_s).exp();
                st.e_hat = st.e_hat + (z - st.e_hat) * a;
            }
        }
    }

    /// The full-order observers' update with the switching function's values `g`.
    #[inline(always)]
    fn full_order(&self, st: &mut ObserverState, u: AlphaBeta, g: AlphaBeta, rot: CosSin) {
        // î_{k+1} = î_k + T_s/L·(−R î_k + u − ê_k − kΓ)
        let drive = u - st.e_hat - g * self.k;
        st.i_hat = st.i_hat * self.decay + drive * self.ts_over_l;
        // ê_{k+1} = R(ω̂ T_s)·ê_k + (m T_s/L)·Γ
        st.e_hat = st.e_hat.rotate(rot) + g * self.m_ts_over_l;
    }
}

// ---- Saved state (FMU state serialisation): the estimates, in this order. ----

impl crate::numeric::persist::Persist for ObserverState {
    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in [
            &mut self.i_hat.alpha,
            &mut self.i_hat.beta,
            &mut self.e_hat.alpha,
            &mut self.e_hat.beta,
        ] {
            f(x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::math::frames::wrap_pi;
    use core::f64::consts::PI;

    #[test]
    fn surface_is_odd_monotone_and_steeper_than_identity() {
        let (chi, gamma) = (2.0, 0.6);
        let pow = PowGamma::new(gamma);
        let mut prev = f64::NEG_INFINITY;
        for k in -200..=200 {
            let x = k as f64 * 0.05;
            let s = ifsmo_surface(x, chi, &pow);
            assert!(s > prev || x == -10.0, "monotone");
            assert!((s + ifsmo_surface(-x, chi, &pow)).abs() < 1e-12, "odd");
            let reference = x + chi * x.abs().powf(gamma) * x.signum();
            assert!(
                (s - reference).abs() <= 1e-15 * reference.abs(),
                "|ĩ|^γ as powf"
            );
            assert_eq!(sgn(s), sgn(x), "sgn(s) = sgn(ĩ)");
            assert!(s.abs() >= x.abs());
            prev = s;
        }
        assert!((boundary_layer(5.0, 2.0, PI / 2.0) - 1.0).abs() < 1e-15);
        assert!((boundary_layer(1.0, 2.0, PI / 2.0) - (PI / 2.0).tanh()).abs() < 1e-15);
    }

    /// Feed the observer the currents and voltages of a motor spinning at constant speed with a
    /// constant current: on the sliding manifold ê converges to e with the rate M = m/(k·L_s).
    #[test]
    fn emf_estimate_tracks_with_bandwidth_m() {
        let motor = MotorParams::default();
        let t_s = 1e-6;
        for &kind in &[ObserverKind::Ifsmo, ObserverKind::Fsmo] {
            let p = ObserverParams {
                kind,
                ..Default::default()
            };
            let c = ObserverCoeffs::new(&p, &motor, t_s);
            let big_m = p.m / (p.k * motor.l_s);
            let omega_e = 418.879; // 1000 r/min, 4 pole pairs
            let e_amp = motor.psi_f * omega_e;
            let mut st = ObserverState::default();
            // Constant current vector along d, θ(t) = ω t: u = R i + L di/dt + e.
            let n = (4.0 / big_m / t_s) as usize; // 4 time constants
            let mut err_at_1tau = 0.0;
            let mut err_at_4tau = 0.0;
            for k in 0..n {
                let th = omega_e * k as f64 * t_s;
                let i_amp = 2.0;
                let i = AlphaBeta::new(i_amp * th.cos(), i_amp * th.sin());
                let di = AlphaBeta::new(-i_amp * th.sin(), i_amp * th.cos()) * omega_e;
                // e over the interval: evaluate at its midpoint for second-order accuracy.
                let thm = th + 0.5 * omega_e * t_s;
                let e_mid = AlphaBeta::new(-thm.sin(), thm.cos()) * e_amp;
                let im = AlphaBeta::new(i_amp * thm.cos(), i_amp * thm.sin());
                let u = im * motor.r_s + di * motor.l_s + e_mid;
                c.step(&mut st, i, u, omega_e);
                let th1 = omega_e * (k + 1) as f64 * t_s;
                let e1 = AlphaBeta::new(-th1.sin(), th1.cos()) * e_amp;
                let rel = (st.e_hat - e1).norm() / e_amp;
                if k + 1 == (1.0 / big_m / t_s) as usize {
                    err_at_1tau = rel;
                }
                err_at_4tau = rel;
            }
            // First-order convergence from ê(0) = 0: |ẽ|/E = e^{−t·M}.
            assert!(
                (err_at_1tau - (-1.0f64).exp()).abs() < 0.08,
                "{kind:?}: error after 1/M = {err_at_1tau}"
            );
            assert!(
                err_at_4tau < 0.03,
                "{kind:?}: error after 4/M = {err_at_4tau}"
            );
            // and the angle of ê is the angle of e (no lag at ω̂ = ω)
            let th = omega_e * n as f64 * t_s;
            let ang = wrap_pi(f64::atan2(-st.e_hat.alpha, st.e_hat.beta) - th);
            assert!(ang.abs() < 0.01, "{kind:?}: angle error {ang}");
        }
    }
}
