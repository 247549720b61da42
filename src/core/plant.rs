//! Reference surface-mounted PMSM with mechanics (docs/design.md §4), in the conventions of
//! docs/design.md §1.
//!
//! ```text
//! L_s di_αβ/dt = −R_s i_αβ + u_αβ − e,   e = ψ_f ω_e [−sin θ_e, cos θ_e]ᵀ
//! dθ_e/dt = ω_e = p ω_m
//! J dω_m/dt = 1.5 p ψ_f i_q − T_L − B ω_m,   i_q = −sin θ_e i_α + cos θ_e i_β
//! ```
//!
//! Inputs are held constant over a call of [`Plant::step`] (zero-order hold); the interval is
//! divided into the smallest number of equal sub-steps no longer than `h_int`, each integrated
//! with one of four methods ([`IntegrationMethod`]):
//!
//! * **rk4**: the classical fourth-order Runge–Kutta method on all four states (four `sin_cos`
//!   per sub-step).
//! * **exponential** (the default): over a sub-step of length dt the electrical speed is frozen
//!   at ω_e = p (ω_m0 + ½ dt dω_m/dt(0) + ⅙ dt² d²ω_m/dt²(0)), a prediction of its mean over the
//!   sub-step (d²ω_m/dt² through di_q/dt from the stator equation), so that θ_e(t) = θ_e0 + ω_e t
//!   and the stator equation is linear with a rotating forcing. In complex form
//!   (i = i_α + j i_β, u likewise, e = j ψ_f ω_e e^{jθ_e}) its exact solution is
//!
//!   ```text
//!   i(t) = e^{−t/τ} (i_0 − C e^{jθ_e0}) + C e^{jθ_e(t)} + g(t) u,   τ = L_s/R_s
//!   C    = −j ψ_f ω_e / (R_s + j ω_e L_s)   (A; 0 when R_s = ω_e = 0: no forcing)
//!   g(t) = (1 − e^{−t/τ}) / R_s            (A/V; → t/L_s as R_s → 0, computed with expm1)
//!   ```
//!
//!   The torque is integrated exactly along that solution: in the frame of θ_e(t),
//!   x = i e^{−jθ_e} obeys L_s dx/dt = −(R_s + jω_e L_s) x + u e^{−jθ_e} − jψ_f ω_e, hence
//!
//!   ```text
//!   ∫₀^dt x dt = [u e^{−jθ_e0} ∫₀^dt e^{−jω_e t} dt − jψ_f ω_e dt − L_s (x_1 − x_0)] / (R_s + jω_e L_s)
//!   ```
//!
//!   (below |R_s/L_s + jω_e|·dt = 10⁻³, where that quotient cancels, by the end-point-corrected
//!   trapezoidal rule instead, error < 10⁻¹² relative). The speed change within the sub-step is
//!   then accounted for to first order in the mean electrical acceleration α_e: the mean i_q
//!   gains α_e dt² (ψ_f/L_s + i_d)/12 and the end current −j ψ_f α_e (R_s/L_s) dt³/(12 L_s)
//!   e^{jθ_e,mid}. The mean i_q drives the mechanics, friction by the trapezoidal rule:
//!   ω_m1 = ω_m0 + dt/J (1.5 p ψ_f ī_q − T_L − B (ω_m0 + ω_m1)/2); θ_e1 = θ_e0 + ω_e dt.
//!
//!   So the electrical part is exact for a constant speed at any dt, and the error is that of
//!   the coupling through the speed: local O(dt⁴), third order over a run. No `sin_cos` in
//!   most sub-steps: e^{jθ_e0} is the previous sub-step's (memoised across calls), and e^{jθ_e1}
//!   is e^{jθ_e0} rotated through θ_e1 − θ_e0 by a full-precision series, recomputed with
//!   `sin_cos` every 64 sub-steps (the memo is saved with an FMU state).
//!   Against rk4 at h_int = 0.1 µs (`cargo test --release --lib core::plant -- --nocapture`,
//!   test `exponential_matches_rk4_reference`: an open-loop V/f start to 300 rad/s electrical
//!   with load steps, 130 A peak, in 100 µs ZOH steps), the largest errors over the run are
//!
//!   | sub-step | current | angle | speed |
//!   |---|---|---|---|
//!   | 1 µs | 2.2·10⁻⁹ A | 1.8·10⁻¹² rad | 3.0·10⁻⁹ rad/s |
//!   | 10 µs | 2.3·10⁻⁶ A | 1.9·10⁻⁹ rad | 3.1·10⁻⁶ rad/s |
//!   | 100 µs | 2.1·10⁻³ A | 1.9·10⁻⁶ rad | 3.1·10⁻³ rad/s |
//!
//!   (rk4 at 1 µs: 1.5·10⁻¹⁰ A, 8·10⁻¹² rad/s). With a locked rotor the error is rounding
//!   (≤ 10⁻¹² A) at any sub-step. In the closed loop the accelerations are larger (the
//!   current limit gives 10⁵ rad/s²): one exponential 100 µs sub-step per 100 µs controller
//!   sample is 0.8 r/min and 7·10⁻⁴ rad off a 1 µs reference over S10 (docs/performance.md).
//! * **extrapolated**: the exponential step over the sub-step (A) and two over its halves (B),
//!   both from the same start, combined as B + (B − A)/7 (Richardson extrapolation: the
//!   exponential method's global error is third order in dt, and the combination cancels that
//!   term). Fourth order, at three exponential sub-steps' cost. In the V/f run at 100 µs:
//!   1.5·10⁻⁵ A, 8.8·10⁻⁹ rad, 9.5·10⁻⁶ rad/s (test `extrapolated_is_fourth_order`); in the
//!   closed loop one 100 µs sub-step per sample stays within 3.8·10⁻³ r/min and 3.5·10⁻⁶ rad of
//!   the exponential method at 1 µs over S10 (test in `model::plant`).
//! * **coupled** (the digital-10k profile's plant): one exponential step at the speed
//!   w = p (ω_m0 + ½ dt dω_m/dt(0)) (first order suffices: the deviation below corrects it), the
//!   *frozen* solution (subscript f: θ_f(t) = θ_e0 + w t, i_f, x_f = i_f e^{−jθ_f}), and
//!   then the true angle θ_e = θ_f + φ, with φ to second order in the coupling of speed and
//!   current, so that no Richardson step is needed. With the stator flux Ψ = L_s i + ψ_f e^{jθ_e}
//!   the stator equation is dΨ/dt = u − a (Ψ − ψ_f e^{jθ_e}) (a = R_s/L_s) and
//!   i_q = Im(Ψ e^{−jθ_e})/L_s: the speed enters only through the angle. To first order in φ the
//!   flux deviation in the frozen frame, D = (Ψ − Ψ_f) e^{−jθ_f}, obeys
//!   dD/dt = −(a + jw) D + j a ψ_f φ, D(0) = 0, and
//!
//!   ```text
//!   i_q  = i_q,f − φ (ψ_f/L_s + i_d,f) + Im D/L_s
//!   i_1  = i_1,f + e^{jθ_f(dt)} (D(dt) − ψ_f (e^{jφ(dt)} − 1))/L_s,   θ_e1 = θ_f(dt) + φ(dt)
//!   ```
//!
//!   The deviation obeys d²φ/dt² = p dω_m/dt, φ(0) = 0, dφ/dt(0) = ω_e0 − w. In τ = t/dt:
//!   * along the frozen solution i_q,f ≈ q₀ + q₁τ + q₂τ², the quadratic through its start, its
//!     (exact) mean and its end, so p dω_m/dt ≈ a₀ + a₁τ + a₂τ² (friction at the speed ramp
//!     ω_m0 + t dω_m/dt(0)); integrated twice, φ₀ = c₁τ + c₂τ² + c₃τ³ + c₄τ⁴ with
//!     c₁ = (ω_e0 − w) dt = −c₂, c₂ = a₀dt²/2, c₃ = a₁dt²/6, c₄ = a₂dt²/12;
//!   * the coupling: φ moves i_q by −φ (ψ_f/L_s + ī_d) + a (ψ_f/L_s) ∫φ dt (the line above,
//!     i_d at its mean over the sub-step, D to first order in (a + jw)t), so the acceleration by
//!     −K_d φ + K_a ∫φ dt with K_d = P (ψ_f/L_s + ī_d), K_a = P a ψ_f/L_s, P = 1.5 p² ψ_f/J.
//!     One Picard step, ∫₀^τ (τ − s) s^k ds = τ^{k+2}/((k+1)(k+2)), adds
//!     −K_d dt² c_k/((k+1)(k+2)) to c_{k+2} and K_a dt³ c_k/((k+1)(k+2)(k+3)) to c_{k+3}:
//!     φ = c₁τ + … + c₇τ⁷.
//!
//!   With ρ = (a + jw) dt and the moments Φ_m = ∫₀¹ φ (1 − τ)^m/m! dτ = Σ_k c_k k!/(k+m+1)!,
//!   expanding e^{−ρ(1−τ)} in D(t) = j a ψ_f ∫₀^t e^{−(a+jw)(t−s)} φ(s) ds gives
//!
//!   ```text
//!   D(dt)       = j a ψ_f dt Σ_{m=0..3} (−ρ)^m Φ_m
//!   mean Im D/L_s = a (ψ_f/L_s) dt Re Σ_{m=0..2} (−ρ)^m Φ_{m+1}
//!   mean i_q    = mean i_q,f − (ψ_f/L_s + ī_d) Φ₀ + mean Im D/L_s,   mean φ = Φ₀
//!   ```
//!
//!   and the mechanics are those of the exponential method with that mean i_q. Left out:
//!   second order in φ (|φ| ≲ 10⁻³ rad at the current limit: ψ_f φ²/L_s and φ·D terms), the
//!   second Picard step (relative (K_d dt²)²/144 ≈ 10⁻⁴ at 100 µs), the quadratic fit's error
//!   (third derivative of i_q), |ρ|⁴/24 of the series (7·10⁻⁵ at 100 µs) and friction beyond the
//!   speed ramp (B dt/J). Fourth order (local error O(dt⁵)). The e^{jθ} memo is rotated twice:
//!   through w dt by the series of ∫e^{−jω_e t} dt that the torque integral needs anyway (for
//!   |w dt| ≤ 0.05, one term longer), then through φ(dt). In the V/f run at 100 µs:
//!   1.2·10⁻⁵ A, 1.4·10⁻⁸ rad, 1.3·10⁻⁵ rad/s (test `coupled_is_fourth_order`); over S10 one
//!   100 µs sub-step per sample stays within 1.0·10⁻³ r/min and 1.0·10⁻⁶ rad of the exponential
//!   method at 1 µs (test in `model::plant`), at 567 instructions per step against 1392 for the
//!   extrapolated method (`packaging/perf-count`); docs/plant.md has the same derivation.
//!   Beyond 100 µs |ρ| is no longer small (2 at 1 ms), yet the method stays as accurate as the
//!   extrapolated one (test `coupled_stays_accurate_at_long_sub_steps`).

use super::frames::{clarke, inv_clarke, wrap_2pi, AlphaBeta, CosSin};
use super::params::ParamError;

/// How [`Plant`] integrates a sub-step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IntegrationMethod {
    /// Classical fourth-order Runge–Kutta on (i_α, i_β, θ_e, ω_m).
    Rk4 = 1,
    /// Exact electrical solution at a frozen (predicted mean) speed, third-order coupling
    /// through the speed (see the module documentation).
    #[default]
    Exponential = 2,
    /// An exponential step of the whole sub-step and two of its halves, combined by Richardson
    /// extrapolation: fourth order (see the module documentation). Three times the cost of one
    /// exponential sub-step, and accurate over one controller sample of 100 µs.
    Extrapolated = 3,
    /// The exponential sub-step with the speed change within it coupled to second order
    /// (mechanical and electrical): fourth order at about one exponential sub-step's cost, and
    /// accurate over one controller sample of 100 µs (see the module documentation).
    Coupled = 4,
}

impl IntegrationMethod {
    /// From the enumeration value of the FMU interface (1 = rk4, 2 = exponential); anything
    /// else is the default.
    pub fn from_value(v: f64) -> Self {
        match v as i32 {
            1 => Self::Rk4,
            3 => Self::Extrapolated,
            4 => Self::Coupled,
            _ => Self::Exponential,
        }
    }
}

/// Plant data (the "true" motor, independent of what the controller assumes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantParams {
    /// Stator resistance (Ω).
    pub r_s: f64,
    /// Stator inductance (H).
    pub l_s: f64,
    /// Magnet flux linkage (Wb).
    pub psi_f: f64,
    /// Pole pairs.
    pub pole_pairs: u32,
    /// Rotor inertia (kg·m²).
    pub j: f64,
    /// Viscous friction (N·m·s/rad).
    pub b: f64,
    /// Initial electrical angle (rad).
    pub theta0: f64,
    /// Initial mechanical speed (rad/s).
    pub omega0: f64,
    /// Longest internal integration sub-step (s).
    pub h_int: f64,
    /// Integration method of a sub-step.
    pub method: IntegrationMethod,
}

impl Default for PlantParams {
    /// Table 1 of the paper, no friction (the paper gives none), at rest at θ = 0.
    fn default() -> Self {
        Self {
            r_s: 0.205,
            l_s: 0.1e-3,
            psi_f: 0.25,
            pole_pairs: 4,
            j: 0.0015,
            b: 0.0,
            theta0: 0.0,
            omega0: 0.0,
            h_int: 1e-6,
            method: IntegrationMethod::default(),
        }
    }
}

impl PlantParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        let chk = |name: &'static str, v: f64, ok: bool, req: &str| {
            if v.is_finite() && ok {
                Ok(())
            } else {
                Err(ParamError {
                    name,
                    value: v,
                    requirement: req.into(),
                })
            }
        };
        chk("R_s", self.r_s, self.r_s >= 0.0, "finite and >= 0")?;
        chk("L_s", self.l_s, self.l_s > 0.0, "finite and > 0")?;
        chk("psi_f", self.psi_f, self.psi_f >= 0.0, "finite and >= 0")?;
        let pp = self.pole_pairs as f64;
        chk(
            "pole_pairs",
            pp,
            (1..=100).contains(&self.pole_pairs),
            "an integer in [1, 100]",
        )?;
        chk("J", self.j, self.j > 0.0, "finite and > 0")?;
        chk("B", self.b, self.b >= 0.0, "finite and >= 0")?;
        chk("theta0", self.theta0, true, "finite")?;
        chk("omega0", self.omega0, true, "finite")?;
        chk(
            "h_int",
            self.h_int,
            self.h_int >= 1e-9 && self.h_int <= 1e-3,
            "in [1e-9, 1e-3]",
        )?;
        Ok(())
    }
}

/// Plant state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantState {
    /// Stator current (A).
    pub i_ab: AlphaBeta,
    /// Electrical angle, unwrapped (rad).
    pub theta_e: f64,
    /// Mechanical speed (rad/s).
    pub omega_m: f64,
}

#[derive(Clone, Copy)]
struct Deriv {
    di: AlphaBeta,
    dtheta: f64,
    domega: f64,
}

/// A complex number (re + j·im) for the exponential method; α-β vectors map to α + jβ.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Cx {
    re: f64,
    im: f64,
}

impl Cx {
    #[inline]
    const fn new(re: f64, im: f64) -> Self {
        Self { re, im }
    }
    #[inline]
    fn of(v: AlphaBeta) -> Self {
        Self::new(v.alpha, v.beta)
    }
    #[inline]
    fn ab(self) -> AlphaBeta {
        AlphaBeta::new(self.re, self.im)
    }
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    /// self · conj(o)
    #[inline]
    fn mul_conj(self, o: Self) -> Self {
        Self::new(
            self.re * o.re + self.im * o.im,
            self.im * o.re - self.re * o.im,
        )
    }
    #[inline]
    fn scale(self, k: f64) -> Self {
        Self::new(self.re * k, self.im * k)
    }
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::new(self.re + o.re, self.im + o.im)
    }
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::new(self.re - o.re, self.im - o.im)
    }
}

/// Step-length-dependent constants of the exponential method, recomputed when the sub-step
/// length or the parameters change (derived data, not state).
#[derive(Clone, Copy, Debug)]
struct ExpCoef {
    /// The sub-step dt (s) they are for; NaN = not computed.
    dt: f64,
    /// e^{−dt R_s/L_s} (1).
    decay: f64,
    /// (1 − e^{−dt R_s/L_s})/R_s, or dt/L_s at R_s = 0 (A/V).
    gain: f64,
    /// (R_s/L_s)² dt² (1), for the cancellation test of the torque integral.
    a2dt2: f64,
    /// (1 − b/2)/(1 + b/2) with b = B dt/J: trapezoidal friction (1).
    fric: f64,
    /// dt/(J (1 + b/2)) (rad/s per N·m).
    dt_j: f64,
    /// 1/dt (1/s), 1/L_s (1/H), 1/J (1/(kg·m²)), R_s/L_s (1/s), ψ_f/L_s (A).
    inv_dt: f64,
    inv_l: f64,
    inv_j: f64,
    a: f64,
    psi_l: f64,
    /// Torque constant 1.5 p ψ_f (N·m/A).
    kt: f64,
    /// ψ_f (R_s/L_s) dt³/(12 L_s) (A per rad/s²), of the end-current correction.
    corr_i: f64,
    /// Of the coupled method, with P = 1.5 p² ψ_f/J, the electrical acceleration per ampere of
    /// i_q (rad/s² per A): the factors of c₂ = p dt²/2 · dω_m/dt(0) (s²·p), of c₃ = P dt² μ −
    /// P dt²/3 δ − p B dt³/(6J) dω_m/dt(0) and of c₄ = P dt²/4 δ − P dt²/2 μ (module docs);
    /// K_d dt²/(ψ_f/L_s + ī_d) = P dt² (rad per A), K_a dt³ = P (R_s/L_s)(ψ_f/L_s) dt³ (1);
    /// (R_s/L_s) dt (1); (R_s/L_s)(ψ_f/L_s) dt (A per rad).
    k2: f64,
    k3_mu: f64,
    k3_d: f64,
    k3_b: f64,
    k4_d: f64,
    k4_mu: f64,
    kd: f64,
    ka: f64,
    adt: f64,
    g_d: f64,
}

impl ExpCoef {
    const NONE: Self = Self {
        dt: f64::NAN,
        decay: 0.0,
        gain: 0.0,
        a2dt2: 0.0,
        fric: 0.0,
        dt_j: 0.0,
        inv_dt: 0.0,
        inv_l: 0.0,
        inv_j: 0.0,
        a: 0.0,
        psi_l: 0.0,
        kt: 0.0,
        corr_i: 0.0,
        k2: 0.0,
        k3_mu: 0.0,
        k3_d: 0.0,
        k3_b: 0.0,
        k4_d: 0.0,
        k4_mu: 0.0,
        kd: 0.0,
        ka: 0.0,
        adt: 0.0,
        g_d: 0.0,
    };

    fn new(p: &PlantParams, dt: f64) -> Self {
        let a = p.r_s / p.l_s;
        let em1 = (-a * dt).exp_m1(); // e^{−a dt} − 1, accurate for small a dt
        let gain = if p.r_s > 0.0 {
            -em1 / p.r_s
        } else {
            dt / p.l_s
        };
        let b = p.b * dt / p.j;
        let pp = p.pole_pairs as f64;
        let acc = pp * 1.5 * pp * p.psi_f / p.j;
        let psi_l = p.psi_f / p.l_s;
        Self {
            dt,
            decay: 1.0 + em1,
            gain,
            a2dt2: a * a * dt * dt,
            fric: (1.0 - 0.5 * b) / (1.0 + 0.5 * b),
            dt_j: dt / (p.j * (1.0 + 0.5 * b)),
            inv_dt: 1.0 / dt,
            inv_l: 1.0 / p.l_s,
            inv_j: 1.0 / p.j,
            a,
            psi_l: p.psi_f / p.l_s,
            kt: 1.5 * p.pole_pairs as f64 * p.psi_f,
            corr_i: p.psi_f * a * dt * dt * dt / (12.0 * p.l_s),
            k2: pp * dt * dt * 0.5,
            k3_mu: acc * dt * dt,
            k3_d: acc * dt * dt / 3.0,
            k3_b: pp * b * dt * dt / 6.0,
            k4_d: acc * dt * dt / 4.0,
            k4_mu: acc * dt * dt / 2.0,
            kd: acc * dt * dt,
            ka: acc * dt * dt * a * psi_l * dt,
            adt: a * dt,
            g_d: a * psi_l * dt,
        }
    }
}

/// The plant model.
#[derive(Clone, Debug)]
pub struct Plant {
    params: PlantParams,
    state: PlantState,
    /// Constants of the exponential method for the last sub-step length (for the extrapolated
    /// method: its half).
    coef: ExpCoef,
    /// The extrapolated method's constants for the whole sub-step.
    coef_whole: ExpCoef,
    /// Memo of e^{jθ}, so that a sub-step reuses the previous one's end angle and `torque()`
    /// costs no `sin_cos`.
    unit: UnitMemo,
}

/// Memo of (cos θ, sin θ) as a complex e^{jθ} for the angle `theta` (bit-exact key).
#[derive(Clone, Copy, Debug)]
struct UnitMemo {
    theta: f64,
    cs: Cx,
    /// Sub-steps since e^{jθ} was last computed with `sin_cos`: in between it is carried by
    /// rotating through each sub-step's angle increment (a short series), see [`Plant::memo`].
    rotations: u32,
}

impl UnitMemo {
    /// e^{jθ1} at the end of a sub-step that starts at θ0 with e^{jθ0} = `c0`: `c0` rotated by
    /// the increment θ1 − θ0 (exact: the two are close), or `sin_cos` every `RESYNC` sub-steps and
    /// for increments beyond the series' range.
    #[inline]
    fn advance(&mut self, c0: Cx, theta0: f64, theta1: f64) -> Cx {
        let d = theta1 - theta0;
        self.rotations += 1;
        if self.rotations >= RESYNC || d.abs() > 0.25 || d.is_nan() {
            self.rotations = 0;
            let (sin, cos) = theta1.sin_cos();
            self.cs = Cx::new(cos, sin);
            self.theta = theta1;
            return self.cs;
        }
        let r = CosSin::small(d);
        self.cs = c0.mul(Cx::new(r.cos, r.sin));
        self.theta = theta1;
        self.cs
    }

    /// As [`UnitMemo::advance`] with the rotation e^{j(θ1 − θ0)} = `r` given (|θ1 − θ0| ≤ 0.05).
    #[inline]
    fn advance_by(&mut self, c0: Cx, theta1: f64, r: Cx) -> Cx {
        self.rotations += 1;
        if self.rotations >= RESYNC {
            self.rotations = 0;
            let (sin, cos) = theta1.sin_cos();
            self.cs = Cx::new(cos, sin);
        } else {
            self.cs = c0.mul(r);
        }
        self.theta = theta1;
        self.cs
    }

    /// e^{jθ} through the memo.
    #[inline]
    fn get(&mut self, theta: f64) -> Cx {
        if theta.to_bits() != self.theta.to_bits() {
            let (sin, cos) = theta.sin_cos();
            self.cs = Cx::new(cos, sin);
            self.theta = theta;
        }
        self.cs
    }
}

/// The exponential method's e^{jθ} memo, part of an FMU state so that a restored run repeats
/// the original bit for bit: the angle it belongs to, cos, sin, and the rotations since it was
/// last computed with `sin_cos`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantMemo {
    pub theta: f64,
    pub cos: f64,
    pub sin: f64,
    pub rotations: u32,
}

/// e^{jθ} is recomputed with `sin_cos` after this many rotated sub-steps (the rotations'
/// rounding drift stays below RESYNC·2.2·10⁻¹⁶).
const RESYNC: u32 = 64;

impl Plant {
    pub fn new(params: PlantParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            state: PlantState {
                i_ab: AlphaBeta::ZERO,
                theta_e: params.theta0,
                omega_m: params.omega0,
            },
            params,
            coef: ExpCoef::NONE,
            coef_whole: ExpCoef::NONE,
            // the memo starts valid (finite, so that it serialises like any other number)
            unit: UnitMemo {
                theta: params.theta0,
                cs: {
                    let (sin, cos) = params.theta0.sin_cos();
                    Cx::new(cos, sin)
                },
                rotations: 0,
            },
        })
    }

    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Replace the parameters; the state is kept.
    pub fn set_params(&mut self, params: PlantParams) -> Result<(), ParamError> {
        params.validate()?;
        self.params = params;
        self.coef = ExpCoef::NONE;
        self.coef_whole = ExpCoef::NONE;
        Ok(())
    }

    pub fn state(&self) -> &PlantState {
        &self.state
    }

    pub fn set_state(&mut self, s: PlantState) {
        self.state = s;
    }

    /// Phase currents (A).
    pub fn i_abc(&self) -> [f64; 3] {
        inv_clarke(self.state.i_ab)
    }

    /// Electrical angle wrapped to [0, 2π) (rad).
    pub fn theta_e(&self) -> f64 {
        wrap_2pi(self.state.theta_e)
    }

    /// Electromagnetic torque T_e = 1.5 p ψ_f i_q (N·m).
    pub fn torque(&self) -> f64 {
        let th = self.state.theta_e;
        let cs = if th.to_bits() == self.unit.theta.to_bits() {
            self.unit.cs
        } else {
            let (sin, cos) = th.sin_cos();
            Cx::new(cos, sin)
        };
        let i_q = Cx::of(self.state.i_ab).mul_conj(cs).im;
        1.5 * self.params.pole_pairs as f64 * self.params.psi_f * i_q
    }

    /// The e^{jθ} memo (for FMU states).
    pub fn memo(&self) -> PlantMemo {
        PlantMemo {
            theta: self.unit.theta,
            cos: self.unit.cs.re,
            sin: self.unit.cs.im,
            rotations: self.unit.rotations,
        }
    }

    /// Restore the memo saved with a state (after [`Plant::set_state`]).
    pub fn set_memo(&mut self, m: PlantMemo) {
        self.unit = UnitMemo {
            theta: m.theta,
            cs: Cx::new(m.cos, m.sin),
            rotations: m.rotations,
        };
    }

    fn deriv(&self, s: &PlantState, u: AlphaBeta, t_load: f64) -> Deriv {
        let p = &self.params;
        let pp = p.pole_pairs as f64;
        let omega_e = pp * s.omega_m;
        let (sin, cos) = s.theta_e.sin_cos();
        let e = AlphaBeta::new(-sin, cos) * (p.psi_f * omega_e);
        let di = (u - e - s.i_ab * p.r_s) * (1.0 / p.l_s);
        let i_q = -sin * s.i_ab.alpha + cos * s.i_ab.beta;
        let t_e = 1.5 * pp * p.psi_f * i_q;
        Deriv {
            di,
            dtheta: omega_e,
            domega: (t_e - t_load - p.b * s.omega_m) / p.j,
        }
    }

    fn add(s: &PlantState, d: &Deriv, h: f64) -> PlantState {
        PlantState {
            i_ab: s.i_ab + d.di * h,
            theta_e: s.theta_e + d.dtheta * h,
            omega_m: s.omega_m + d.domega * h,
        }
    }

    /// Integrate over `h` seconds with the phase voltages `u_abc` (V) and load torque `t_load`
    /// (N·m) held constant.
    pub fn step(&mut self, u_abc: [f64; 3], t_load: f64, h: f64) {
        self.step_ab(clarke(u_abc), t_load, h)
    }

    /// As [`Plant::step`] with the voltage given in α-β.
    pub fn step_ab(&mut self, u: AlphaBeta, t_load: f64, h: f64) {
        if h <= 0.0 {
            return;
        }
        // One sub-step when h fits (then ceil(h/h_int) = 1 and h/1 = h: the same numbers,
        // without the division and the call of ceil).
        let (n, dt) = if h <= self.params.h_int {
            (1.0, h)
        } else {
            let n = (h / self.params.h_int).ceil().max(1.0);
            (n, h / n)
        };
        match self.params.method {
            IntegrationMethod::Rk4 => {
                for _ in 0..n as u64 {
                    self.rk4(u, t_load, dt);
                }
            }
            IntegrationMethod::Exponential => {
                if dt.to_bits() != self.coef.dt.to_bits() {
                    self.coef = ExpCoef::new(&self.params, dt);
                }
                let (p, k) = (&self.params, &self.coef);
                if n == 1.0 {
                    self.exponential_once(Cx::of(u), t_load);
                } else {
                    // inlined into the loop: its constants are loaded once for all sub-steps
                    for _ in 0..n as u64 {
                        exponential(p, k, &mut self.state, &mut self.unit, Cx::of(u), t_load);
                    }
                }
            }
            IntegrationMethod::Coupled => {
                if dt.to_bits() != self.coef.dt.to_bits() {
                    self.coef = ExpCoef::new(&self.params, dt);
                }
                for _ in 0..n as u64 {
                    let (p, k) = (&self.params, &self.coef);
                    coupled(p, k, &mut self.state, &mut self.unit, Cx::of(u), t_load);
                }
            }
            IntegrationMethod::Extrapolated => {
                if dt.to_bits() != self.coef_whole.dt.to_bits() {
                    self.coef_whole = ExpCoef::new(&self.params, dt);
                    self.coef = ExpCoef::new(&self.params, 0.5 * dt);
                }
                for _ in 0..n as u64 {
                    self.extrapolated(Cx::of(u), t_load);
                }
            }
        }
        // Keep the angle bounded over long runs without changing sin/cos.
        if self.state.theta_e.abs() > 1e6 {
            self.state.theta_e = wrap_2pi(self.state.theta_e);
        }
    }

    /// One exponential sub-step out of line (a step of one sub-step: the paper profile's).
    #[inline(never)]
    fn exponential_once(&mut self, u: Cx, t_load: f64) {
        exponential(
            &self.params,
            &self.coef,
            &mut self.state,
            &mut self.unit,
            u,
            t_load,
        );
    }

    /// One classical RK4 sub-step of length `dt` (s).
    fn rk4(&mut self, u: AlphaBeta, t_load: f64, dt: f64) {
        let s = self.state;
        let k1 = self.deriv(&s, u, t_load);
        let k2 = self.deriv(&Self::add(&s, &k1, 0.5 * dt), u, t_load);
        let k3 = self.deriv(&Self::add(&s, &k2, 0.5 * dt), u, t_load);
        let k4 = self.deriv(&Self::add(&s, &k3, dt), u, t_load);
        let w = dt / 6.0;
        self.state = PlantState {
            i_ab: s.i_ab + (k1.di + k2.di * 2.0 + k3.di * 2.0 + k4.di) * w,
            theta_e: s.theta_e + (k1.dtheta + 2.0 * k2.dtheta + 2.0 * k3.dtheta + k4.dtheta) * w,
            omega_m: s.omega_m + (k1.domega + 2.0 * k2.domega + 2.0 * k3.domega + k4.domega) * w,
        };
    }

    /// One extrapolated sub-step of the length `self.coef_whole.dt`: the exponential step over
    /// it (A) and two over its halves (B) from the same start, the memo of e^{jθ} put back in
    /// between; the exponential method's global error is third order, so B + (B − A)/7 cancels
    /// its leading term. e^{jθ} of the extrapolated angle is B's rotated through the (small)
    /// difference.
    fn extrapolated(&mut self, u: Cx, t_load: f64) {
        let (s0, m0) = (self.state, self.unit);
        let (p, whole, half) = (&self.params, &self.coef_whole, &self.coef);
        exponential(p, whole, &mut self.state, &mut self.unit, u, t_load);
        let a = self.state;
        self.state = s0;
        self.unit = m0;
        exponential(p, half, &mut self.state, &mut self.unit, u, t_load);
        exponential(p, half, &mut self.state, &mut self.unit, u, t_load);
        let b = self.state;
        let x = |b: f64, a: f64| b + (b - a) * (1.0 / 7.0);
        let theta_e = x(b.theta_e, a.theta_e);
        self.unit.advance(self.unit.cs, b.theta_e, theta_e);
        self.state = PlantState {
            i_ab: AlphaBeta::new(x(b.i_ab.alpha, a.i_ab.alpha), x(b.i_ab.beta, a.i_ab.beta)),
            theta_e,
            omega_m: x(b.omega_m, a.omega_m),
        };
    }
}

/// The exponential solution of a sub-step of the length `k.dt` (s) from the state `s0` at the
/// frozen speed (equations in the module documentation), before any correction for the speed
/// change: sets the e^{jθ} memo to the frozen end angle and returns what the corrections need.
#[inline(always)]
fn frozen<const FOR_COUPLED: bool>(
    p: &PlantParams,
    k: &ExpCoef,
    s0: &PlantState,
    m: &mut UnitMemo,
    u: Cx,
    t_load: f64,
) -> Frozen {
    let dt = k.dt;
    let pp = p.pole_pairs as f64;
    let (a, kt) = (k.a, k.kt); // 1/τ (1/s), torque constant (N·m/A)
    let i0 = Cx::of(s0.i_ab);
    let c0 = m.get(s0.theta_e); // e^{jθ_e0}
    let x0 = i0.mul_conj(c0); // i_d + j i_q at the start (A)
    let u0 = u.mul_conj(c0); // u e^{−jθ_e0} (V)

    // Predictor: the mean electrical speed over the sub-step from ω_m, dω_m/dt and
    // d²ω_m/dt² at its start (the last through di_q/dt of the stator equation); without the
    // last for the coupled method (FOR_COUPLED: it corrects the angle anyway).
    let we0 = pp * s0.omega_m;
    let dw0 = (kt * x0.im - t_load - p.b * s0.omega_m) * k.inv_j; // rad/s²
    let w = if !FOR_COUPLED {
        let diq0 = -a * x0.im - we0 * x0.re + u0.im * k.inv_l - k.psi_l * we0; // A/s
        let ddw0 = (kt * diq0 - p.b * dw0) * k.inv_j; // rad/s³
        pp * (s0.omega_m + dt * (0.5 * dw0 + dt * ddw0 * (1.0 / 6.0)))
    } else {
        pp * (s0.omega_m + dt * 0.5 * dw0)
    };
    let theta1 = s0.theta_e + w * dt;
    // e^{jθ_e1}, by rotation. The coupled method takes the rotation e^{jx}, x = ω_e dt, from
    // the series of ∫₀^dt e^{−jω_e t} dt below (one term longer, so exact to rounding for
    // |x| ≤ 0.05: the first omitted terms are below 3·10⁻²⁰ relative), not from CosSin::small.
    // (x is the increment of the rounded angles, so that e^{jθ_e1} stays that of θ_e1.)
    let x = if FOR_COUPLED {
        theta1 - s0.theta_e
    } else {
        w * dt
    };
    let (c1, phi_series) = if FOR_COUPLED && x.abs() <= 0.05 {
        let x2 = x * x;
        // sin x/x and (1 − cos x)/x
        let s1 = 1.0
            - x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0 - x2 * (1.0 / 5040.0 - x2 * (1.0 / 362880.0))));
        let s2 = x
            * (0.5
                - x2 * (1.0 / 24.0
                    - x2 * (1.0 / 720.0 - x2 * (1.0 / 40320.0 - x2 * (1.0 / 3628800.0)))));
        let c1 = m.advance_by(c0, theta1, Cx::new(1.0 - x * s2, x * s1));
        (c1, Some(Cx::new(s1, -s2).scale(dt)))
    } else {
        (m.advance(c0, s0.theta_e, theta1), None)
    };

    // Electrical: exact at the frozen speed w.
    let wl = w * p.l_s; // ω_e L_s (Ω)
    let den = p.r_s * p.r_s + wl * wl; // |R_s + jω_e L_s|² (Ω²)
    let inv_den = if den > 0.0 { 1.0 / den } else { 0.0 };
    // C = −jψ_f ω_e (R_s − jω_e L_s)/den (A); 0 (no forcing) when R_s = ω_e = 0.
    let cc = Cx::new(-p.psi_f * w * wl, -p.psi_f * w * p.r_s).scale(inv_den);
    let i1 = i0
        .sub(cc.mul(c0))
        .scale(k.decay)
        .add(cc.mul(c1))
        .add(u.scale(k.gain));
    let x1 = i1.mul_conj(c1);

    // Mean i_q over the sub-step along that solution (A).
    let sigma2 = k.a2dt2 + w * w * dt * dt; // |R_s/L_s + jω_e|² dt²
    let iq = if sigma2 > 1e-6 {
        // ∫₀^dt e^{−jω_e t} dt = (sin x − j(1 − cos x))/ω_e, x = ω_e dt; a series when small.
        let phi = if let Some(phi) = phi_series {
            phi
        } else if x.abs() <= 0.05 {
            let x2 = x * x;
            Cx::new(
                1.0 - x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0 - x2 * (1.0 / 5040.0))),
                -x * (0.5 - x2 * (1.0 / 24.0 - x2 * (1.0 / 720.0 - x2 * (1.0 / 40320.0)))),
            )
            .scale(dt)
        } else {
            let d = c1.mul_conj(c0); // e^{jx}
            Cx::new(d.im, d.re - 1.0).scale(1.0 / w)
        };
        let num = u0
            .mul(phi)
            .sub(x1.sub(x0).scale(p.l_s))
            .sub(Cx::new(0.0, p.psi_f * w * dt));
        // Im(num/(R_s + jω_e L_s))/dt
        (num.im * p.r_s - num.re * wl) * inv_den * k.inv_dt
    } else {
        // x' = −(a + jω_e) x + (u e^{−jθ_e} − jψ_f ω_e)/L_s; mean = (x0 + x1)/2 − dt (x1' − x0')/12.
        let s = Cx::new(a, w);
        let emf = Cx::new(0.0, p.psi_f * w);
        let d0 = u0.sub(emf).scale(k.inv_l).sub(s.mul(x0));
        let d1 = u.mul_conj(c1).sub(emf).scale(k.inv_l).sub(s.mul(x1));
        0.5 * (x0.im + x1.im) - dt / 12.0 * (d1.im - d0.im)
    };
    Frozen {
        dw0,
        w,
        theta1,
        c0,
        c1,
        x0,
        i1,
        x1,
        iq,
    }
}

/// One exponential sub-step of the length `k.dt` (s) with the α-β voltage `u` (V,
/// as α + jβ) and the load torque `t_load` (N·m); equations in the module documentation.
/// Returns the mean i_q over the sub-step (A).
#[inline(always)]
fn exponential(
    p: &PlantParams,
    k: &ExpCoef,
    st: &mut PlantState,
    m: &mut UnitMemo,
    u: Cx,
    t_load: f64,
) -> f64 {
    let dt = k.dt;
    let pp = p.pole_pairs as f64;
    let omega0 = st.omega_m;
    let f = frozen::<false>(p, k, st, m, u, t_load);

    // Corrections for the speed change within the sub-step (first order in the electrical
    // acceleration α_e, from the mean torque): the EMF ψ_f ω_e(t) and the angle of the true
    // trajectory differ from the frozen ones by ψ_f α_e (t − dt/2) and α_e t(t − dt)/2, which
    // raises the mean i_q by α_e dt² (ψ_f/L_s + i_d)/12 and moves the end current by
    // −j ψ_f α_e (R_s/L_s) dt³/(12 L_s) along e^{jθ_e,mid}.
    let ae = pp * (k.kt * f.iq - t_load - p.b * omega0) * k.inv_j; // rad/s²
    let iq_mean = f.iq + ae * dt * dt * (1.0 / 12.0) * (k.psi_l + 0.5 * (f.x0.re + f.x1.re));
    let cm = f.c0.add(f.c1).scale(0.5); // ≈ e^{jθ_e,mid}
    let i1 = f.i1.add(Cx::new(0.0, -k.corr_i * ae).mul(cm));

    // Mechanics: mean torque, trapezoidal friction.
    let omega1 = k.fric * omega0 + k.dt_j * (k.kt * iq_mean - t_load);
    *st = PlantState {
        i_ab: i1.ab(),
        theta_e: f.theta1,
        omega_m: omega1,
    };
    iq_mean
}

/// One coupled sub-step of the length `k.dt` (s): the frozen exponential solution, then the
/// speed change within the sub-step to second order, derived in the module documentation
/// (section **coupled**): the angle's deviation φ(τ) from the frozen one is a polynomial
/// in τ = t/dt with the coefficients c₁…c₇, and its moments Φ_m = Σ c_k k!/(k+m+1)! give
/// the mean i_q, the end angle and the end current.
#[inline(never)]
fn coupled(
    p: &PlantParams,
    k: &ExpCoef,
    st: &mut PlantState,
    m: &mut UnitMemo,
    u: Cx,
    t_load: f64,
) {
    let dt = k.dt;
    let omega0 = st.omega_m;
    let f = frozen::<true>(p, k, st, m, u, t_load);
    let (x0, x1) = (f.x0, f.x1);

    // The frozen i_q as the quadratic q₀ + q₁τ + q₂τ² through its start, mean and end:
    // q₁ = 6μ − 2δ, q₂ = 3δ − 6μ with δ = i_q,f(1) − i_q0 and μ = mean − i_q0.
    let d = x1.im - x0.im;
    let mu = f.iq - x0.im;
    // φ₀ = c₁τ + c₂τ² + c₃τ³ + c₄τ⁴ from the acceleration a₀ + a₁τ + a₂τ² along it (a₀ = p dω_m/dt(0),
    // a₁ = P q₁ − (B dt/J) a₀, a₂ = P q₂); with the first-order predictor c₁ = (ω_e0 − w) dt = −c₂.
    let c2 = f.dw0 * k.k2;
    let c3 = mu * k.k3_mu - d * k.k3_d - f.dw0 * k.k3_b;
    let c4 = d * k.k4_d - mu * k.k4_mu;
    // The coupling: φ moves i_q by −φ(ψ_f/L_s + ī_d) + (R_s/L_s)(ψ_f/L_s)∫φ, and that
    // acceleration, integrated twice, moves φ (one Picard step).
    let kl = k.psi_l + 0.5 * (x0.re + x1.re); // ψ_f/L_s + ī_d (A)
    let kd = k.kd * kl;
    let ka = k.ka;
    let c5 = -kd * c3 * (1.0 / 20.0) + ka * c2 * (1.0 / 60.0);
    let c6 = -kd * c4 * (1.0 / 30.0) + ka * c3 * (1.0 / 120.0);
    let c7 = ka * c4 * (1.0 / 210.0);
    let c3 = c3 + kd * c2 * (1.0 / 6.0); // −K_d dt² c₁/6
    let c4 = c4 - (kd * (1.0 / 12.0) + ka * (1.0 / 24.0)) * c2; // −K_d dt² c₂/12 + K_a dt³ c₁/24
                                                                // Moments Φ_m = ∫₀¹ φ(τ) (1 − τ)^m/m! dτ = Σ c_k k!/(k+m+1)! and the end value φ(1)
                                                                // (c₁ = −c₂ folded into the c₂ weights).
    let phi0 = c2 * (-1.0 / 6.0)
        + c3 * (1.0 / 4.0)
        + c4 * (1.0 / 5.0)
        + c5 * (1.0 / 6.0)
        + c6 * (1.0 / 7.0)
        + c7 * (1.0 / 8.0);
    let phi1 = c2 * (-1.0 / 12.0)
        + c3 * (1.0 / 20.0)
        + c4 * (1.0 / 30.0)
        + c5 * (1.0 / 42.0)
        + c6 * (1.0 / 56.0)
        + c7 * (1.0 / 72.0);
    let phi2 = c2 * (-1.0 / 40.0) + c3 * (1.0 / 120.0) + c4 * (1.0 / 210.0) + c5 * (1.0 / 336.0);
    let phi3 = c2 * (-1.0 / 180.0) + c3 * (1.0 / 840.0);
    let phi_end = c3 + c4 + c5 + c6 + c7;

    // ρ = (R_s/L_s + jw) dt; the flux deviation in the frozen frame D = jaψ_f ∫e^{−ρ(1−τ)}φ.
    let rho = Cx::new(k.adt, f.w * dt);
    // By Horner: s_mean = Σ_{m=0..2} (−ρ)^m Φ_{m+1}, whose real part is the mean of Im D/L_s
    // over the sub-step (over g_d), and s_end = Φ₀ − ρ s_mean = Σ_{m=0..3} (−ρ)^m Φ_m.
    let s2 = Cx::new(phi2 - rho.re * phi3, -rho.im * phi3);
    let s_mean = Cx::new(phi1, 0.0).sub(rho.mul(s2));
    let s_end = Cx::new(phi0, 0.0).sub(rho.mul(s_mean));
    let s_mean = s_mean.re;

    let iq_mean = f.iq - kl * phi0 + k.g_d * s_mean;

    // End angle and current: i₁ = i₁,f + e^{jθ_f(dt)} D(dt)/L_s − (ψ_f/L_s)(e^{jθ₁} − e^{jθ_f(dt)}).
    let theta1 = f.theta1 + phi_end;
    let c1f = f.c1;
    let c1 = m.advance(c1f, f.theta1, theta1);
    let d_end = Cx::new(-k.g_d * s_end.im, k.g_d * s_end.re); // D(dt)/L_s (A)
    let i1 = f.i1.add(c1f.mul(d_end)).sub(c1.sub(c1f).scale(k.psi_l));

    // Mechanics: mean torque, trapezoidal friction.
    let omega1 = k.fric * omega0 + k.dt_j * (k.kt * iq_mean - t_load);
    *st = PlantState {
        i_ab: i1.ab(),
        theta_e: theta1,
        omega_m: omega1,
    };
}

/// What the frozen exponential solution of a sub-step hands to its corrections.
#[derive(Clone, Copy)]
struct Frozen {
    /// dω_m/dt at the start (rad/s²), the frozen ω_e (rad/s).
    dw0: f64,
    w: f64,
    /// The frozen end angle θ_e0 + w dt (rad).
    theta1: f64,
    /// e^{jθ_e} at the start and at the frozen end.
    c0: Cx,
    c1: Cx,
    /// The start current in the rotor frame, the end current (stator frame) and in the frozen
    /// end frame (A).
    x0: Cx,
    i1: Cx,
    x1: Cx,
    /// The mean i_q along the frozen solution (A).
    iq: f64,
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    const METHODS: [IntegrationMethod; 3] = [
        IntegrationMethod::Rk4,
        IntegrationMethod::Exponential,
        IntegrationMethod::Coupled,
    ];

    /// The rotated e^{jθ} memo stays within rounding of sin_cos(θ) over a long spinning run,
    /// at 1 µs and 10 µs exponential sub-steps (200 and 2000 revolutions' worth of rotations)
    /// and at 100 µs coupled ones (20 000 revolutions; two rotations per sub-step, the first
    /// from the mean-torque series).
    #[test]
    fn rotated_memo_of_the_angle_stays_exact() {
        for (method, h_int) in [
            (IntegrationMethod::Exponential, 1e-6),
            (IntegrationMethod::Exponential, 1e-5),
            (IntegrationMethod::Coupled, 1e-4),
        ] {
            let mut plant = Plant::new(PlantParams {
                h_int,
                method,
                omega0: 104.72,
                ..Default::default()
            })
            .unwrap();
            let mut worst: f64 = 0.0;
            for k in 0..200_000 {
                let th = 418.88 * k as f64 * h_int;
                let u = AlphaBeta::new(-th.sin(), th.cos()) * 105.0;
                plant.step_ab(u, 0.0, h_int);
                let m = plant.memo();
                if m.theta == plant.state().theta_e {
                    let (s, c) = m.theta.sin_cos();
                    worst = worst.max((m.cos - c).abs()).max((m.sin - s).abs());
                }
            }
            assert!(plant.state().omega_m > 50.0, "spinning");
            assert!(
                worst < 1e-13,
                "{method:?}, h_int = {h_int}: memo off by {worst:e}"
            );
        }
    }

    /// Locked rotor (huge inertia), DC voltage along the d axis: i → u/R with time constant L/R.
    #[test]
    fn locked_rotor_current_is_u_over_r() {
        for method in METHODS {
            let p = PlantParams {
                j: 1e12,
                method,
                ..Default::default()
            };
            let mut plant = Plant::new(p).unwrap();
            let u = AlphaBeta::new(1.0, 0.0);
            let tau = p.l_s / p.r_s;
            let mut t = 0.0;
            while t < tau {
                plant.step_ab(u, 0.0, 1e-6);
                t += 1e-6;
            }
            let i1 = plant.state().i_ab.alpha;
            let expect = (1.0 / p.r_s) * (1.0 - (-t / tau).exp());
            assert!(
                (i1 - expect).abs() < 1e-6 * expect,
                "{method:?}: {i1} vs {expect}"
            );
            for _ in 0..(20.0 * tau / 1e-6) as usize {
                plant.step_ab(u, 0.0, 1e-6);
            }
            assert!((plant.state().i_ab.alpha - 1.0 / p.r_s).abs() < 1e-6);
            assert!(plant.state().i_ab.beta.abs() < 1e-9);
            assert!(
                plant.torque().abs() < 1e-9,
                "d-axis current makes no torque"
            );
        }
    }

    /// Energy balance under an accelerating rotating voltage, friction and load:
    /// ∫p_in dt = ∫(p_Cu + p_fric + p_load) dt + ΔE_kin + ΔE_mag. The test's own trapezoidal
    /// power quadrature is second order, so the residual must be small and shrink ≈4× when the
    /// step is halved (it is the quadrature's error, not an energy leak of the model).
    #[test]
    fn energy_balance() {
        for method in METHODS {
            let p = PlantParams {
                b: 1e-3,
                method,
                ..Default::default()
            };
            let residual = |h: f64| {
                let mut plant = Plant::new(PlantParams { h_int: h, ..p }).unwrap();
                let (mut e_in, mut e_loss) = (0.0, 0.0);
                let energy = |pl: &Plant| {
                    let s = pl.state();
                    0.5 * p.j * s.omega_m * s.omega_m + 0.75 * p.l_s * s.i_ab.norm().powi(2)
                };
                let e0 = energy(&plant);
                let t_load = 0.3;
                let powers = |s: &PlantState, u: AlphaBeta| {
                    let p_in = 1.5 * (u.alpha * s.i_ab.alpha + u.beta * s.i_ab.beta);
                    let p_loss = 1.5 * p.r_s * s.i_ab.norm().powi(2)
                        + p.b * s.omega_m.powi(2)
                        + t_load * s.omega_m;
                    (p_in, p_loss)
                };
                let n = (0.05 / h).round() as usize;
                for k in 0..n {
                    let t = k as f64 * h;
                    let th: f64 = 1e5 * t * t;
                    let u = AlphaBeta::new(-th.sin(), th.cos()) * 20.0;
                    let (a0, l0) = powers(plant.state(), u);
                    plant.step_ab(u, t_load, h);
                    let (a1, l1) = powers(plant.state(), u);
                    e_in += 0.5 * h * (a0 + a1);
                    e_loss += 0.5 * h * (l0 + l1);
                }
                assert!(e_in > 1.0, "the test must move energy: {e_in}");
                (e_in - e_loss - (energy(&plant) - e0)) / e_in
            };
            let r1 = residual(1e-6);
            let r2 = residual(0.5e-6);
            assert!(r1.abs() < 1e-5, "{method:?}: relative residual {r1}");
            assert!(
                r2.abs() < r1.abs() / 3.0,
                "{method:?}: residual does not converge: {r1} -> {r2}"
            );
        }
    }

    /// Halving the internal step changes the 20 ms response by less than 1e-9 relative (rk4)
    /// or 1e-8 relative (exponential, third order in the mechanical coupling, measured 3·10⁻⁹).
    #[test]
    fn converged_in_the_internal_step() {
        for (method, tol_w, tol_i) in [
            (IntegrationMethod::Rk4, 1e-9, 1e-7),
            (IntegrationMethod::Exponential, 1e-8, 1e-7),
        ] {
            let run = |h_int: f64| {
                let mut pl = Plant::new(PlantParams {
                    h_int,
                    method,
                    ..Default::default()
                })
                .unwrap();
                for k in 0..200 {
                    let th = k as f64 * 0.01;
                    pl.step_ab(AlphaBeta::new(-th.sin(), th.cos()) * 10.0, 0.1, 100e-6);
                }
                *pl.state()
            };
            let a = run(1e-6);
            let b = run(0.5e-6);
            let dw = (a.omega_m - b.omega_m).abs() / a.omega_m.abs().max(1.0);
            let di = (a.i_ab - b.i_ab).norm();
            assert!(dw < tol_w && di < tol_i, "{method:?}: {dw:e} {di:e}");
        }
    }

    #[test]
    fn invalid_parameters_are_named() {
        let e = Plant::new(PlantParams {
            j: 0.0,
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.name, "J");
    }

    fn rk4_reference(p: PlantParams) -> PlantParams {
        PlantParams {
            method: IntegrationMethod::Rk4,
            h_int: 0.1e-6,
            ..p
        }
    }

    fn exp_at(p: PlantParams, h_int: f64) -> PlantParams {
        PlantParams {
            method: IntegrationMethod::Exponential,
            h_int,
            ..p
        }
    }

    /// The V/f command of [`vf_run`] at time t (voltage vector, load torque); the inverter's
    /// tests drive the same start.
    pub(crate) fn vf_command(t: f64, psi_f: f64) -> (AlphaBeta, f64) {
        let (w, th) = if t < 0.04 {
            (300.0 * t / 0.04, 0.5 * 300.0 * t * t / 0.04)
        } else {
            (300.0, 6.0 + 300.0 * (t - 0.04))
        };
        let amp = psi_f * w + 2.0;
        let t_load = if t >= 0.06 {
            0.0
        } else if t >= 0.045 {
            1.5
        } else if t >= 0.02 {
            0.5
        } else {
            0.0
        };
        (AlphaBeta::new(th.cos(), th.sin()) * amp, t_load)
    }

    /// Open-loop V/f drive from standstill, 80 ms in communication steps of 100 µs (ZOH): the
    /// voltage vector turns at ω_u ramping 0 → 300 rad/s (electrical) over 40 ms, amplitude
    /// ψ_f ω_u + 2 V; load torque 0.5 N·m from 20 ms, 1.5 N·m from 45 ms, 0 from 60 ms. The
    /// rotor pulls into step (130 A peak, 75 rad/s at the end). Returns the state after every
    /// communication step.
    fn vf_run(p: PlantParams) -> Vec<PlantState> {
        let mut plant = Plant::new(p).unwrap();
        let h = 100e-6;
        let mut out = Vec::new();
        for k in 0..800 {
            let (u, t_load) = vf_command(k as f64 * h, p.psi_f);
            plant.step_ab(u, t_load, h);
            out.push(*plant.state());
        }
        out
    }

    /// Locked rotor (J = 10¹² kg·m²) at θ_e = 0.3 rad, a 10 V step at 60° from α, 5 ms in
    /// communication steps of 100 µs.
    fn locked_step_run(p: PlantParams) -> Vec<PlantState> {
        let mut plant = Plant::new(PlantParams {
            j: 1e12,
            theta0: 0.3,
            ..p
        })
        .unwrap();
        let u = AlphaBeta::new(0.5, 0.75f64.sqrt()) * 10.0;
        (0..50)
            .map(|_| {
                plant.step_ab(u, 0.0, 100e-6);
                *plant.state()
            })
            .collect()
    }

    /// Largest differences of two trajectories: (|Δi| A, |Δθ_e| rad, |Δω_m| rad/s).
    fn max_err(a: &[PlantState], b: &[PlantState]) -> (f64, f64, f64) {
        a.iter().zip(b).fold((0.0, 0.0, 0.0), |m, (x, y)| {
            (
                f64::max(m.0, (x.i_ab - y.i_ab).norm()),
                f64::max(m.1, (x.theta_e - y.theta_e).abs()),
                f64::max(m.2, (x.omega_m - y.omega_m).abs()),
            )
        })
    }

    /// Exponential against rk4 at h_int = 0.1 µs (the reference; rk4 at 1 µs is within
    /// 2·10⁻¹⁰ A of it here). The electrical part is exact, so the error is the mechanical
    /// coupling's: the method is third order in dt there (local error O(dt⁴) after the
    /// first-order acceleration corrections), so the bounds scale as (dt/1 µs)³:
    /// |Δi| ≤ 10⁻⁸ A, |Δθ_e| ≤ 10⁻¹¹ rad, |Δω_m| ≤ 10⁻⁸ rad/s at 1 µs, times (dt/1 µs)³.
    /// Measured (V/f run): 1 µs 2.2e-9 A, 1.8e-12 rad, 3.0e-9 rad/s; 10 µs 2.3e-6 A,
    /// 1.9e-9 rad, 3.1e-6 rad/s; 100 µs 2.1e-3 A, 1.9e-6 rad, 3.1e-3 rad/s. On the locked
    /// rotor the electrical solution is exact: ≤ 10⁻⁹ A at any dt (measured ≈10⁻¹³).
    #[test]
    fn exponential_matches_rk4_reference() {
        let p = PlantParams::default();
        let reference = vf_run(rk4_reference(p));
        let locked_ref = locked_step_run(rk4_reference(p));
        assert!(
            reference.last().unwrap().omega_m > 70.0,
            "the V/f run must accelerate the rotor"
        );
        for dt in [1e-6, 10e-6, 100e-6] {
            let (di, dth, dw) = max_err(&vf_run(exp_at(p, dt)), &reference);
            let k = (dt / 1e-6f64).powi(3);
            eprintln!("V/f, exponential at {dt:e} s: |di| {di:.2e} A, |dtheta| {dth:.2e} rad, |domega| {dw:.2e} rad/s");
            assert!(di < 1e-8 * k, "V/f {dt:e}: current error {di:e} A");
            assert!(dth < 1e-11 * k, "V/f {dt:e}: angle error {dth:e} rad");
            assert!(dw < 1e-8 * k, "V/f {dt:e}: speed error {dw:e} rad/s");
            let (di, dth, dw) = max_err(&locked_step_run(exp_at(p, dt)), &locked_ref);
            eprintln!("locked rotor, exponential at {dt:e} s: |di| {di:.2e} A, |dtheta| {dth:.2e}, |domega| {dw:.2e}");
            assert!(
                di < 1e-9 && dth < 1e-12 && dw < 1e-12,
                "locked {dt:e}: {di:e} {dth:e} {dw:e}"
            );
        }
        // Order of convergence in the mechanical coupling: errors at 100, 50, 25 µs.
        let e: Vec<_> = [100e-6, 50e-6, 25e-6]
            .iter()
            .map(|&dt| max_err(&vf_run(exp_at(p, dt)), &reference))
            .collect();
        for w in e.windows(2) {
            let order_w = (w[0].2 / w[1].2).log2();
            let order_i = (w[0].0 / w[1].0).log2();
            eprintln!("order: speed {order_w:.2}, current {order_i:.2}");
            assert!(
                order_w > 2.5 && order_i > 2.5,
                "expected third order, got speed {order_w}, current {order_i}"
            );
        }
    }

    /// The V/f run's errors against rk4 at 0.1 µs of `method` and of the exponential method, both
    /// at 100 µs (|Δi| A, |Δθ| rad, |Δω| rad/s), measured also at 50 and 25 µs; asserts that `method` is
    /// fourth order (speed and current) from 100 to 25 µs, at 100 µs at least 30× more accurate
    /// than the exponential method in current and speed (and in angle with `angle`), and exact
    /// on the locked rotor (current and speed, and angle with `angle`).
    fn fourth_order(
        method: IntegrationMethod,
        name: &str,
        angle: bool,
    ) -> ((f64, f64, f64), (f64, f64, f64)) {
        let p = PlantParams::default();
        let reference = vf_run(rk4_reference(p));
        let at = |method, dt| {
            max_err(
                &vf_run(PlantParams {
                    method,
                    ..exp_at(p, dt)
                }),
                &reference,
            )
        };
        let e: Vec<_> = [100e-6, 50e-6, 25e-6]
            .iter()
            .map(|&dt| at(method, dt))
            .collect();
        let exp = at(IntegrationMethod::Exponential, 100e-6);
        assert!(
            e[0].0 * 30.0 < exp.0 && (!angle || e[0].1 * 30.0 < exp.1) && e[0].2 * 30.0 < exp.2,
            "{name}: {:?} vs {exp:?}",
            e[0]
        );
        for w in e.windows(2) {
            let order_w = (w[0].2 / w[1].2).log2();
            let order_i = (w[0].0 / w[1].0).log2();
            eprintln!("{name} order: speed {order_w:.2}, current {order_i:.2}");
            assert!(
                order_w > 3.5 && order_i > 3.5,
                "{name}: speed {order_w}, current {order_i}"
            );
        }
        let locked = locked_step_run(PlantParams {
            method,
            ..exp_at(p, 100e-6)
        });
        let (di, dth, dw) = max_err(&locked, &locked_step_run(rk4_reference(p)));
        assert!(
            di < 1e-9 && (!angle || dth < 1e-12) && dw < 1e-12,
            "{name} locked: {di:e} A, {dth:e} rad, {dw:e} rad/s"
        );
        (e[0], exp)
    }

    /// The extrapolated method against the same reference: at 100 µs it removes the exponential
    /// method's leading error term (measured in the V/f run: see the output), so it is at least
    /// 30× more accurate there, fourth order from 100 to 25 µs, and exact on the locked rotor.
    #[test]
    fn extrapolated_is_fourth_order() {
        let (e, exp) = fourth_order(IntegrationMethod::Extrapolated, "extrapolated", false);
        eprintln!("V/f at 100 us: extrapolated {e:?}, exponential {exp:?}");
    }

    /// The coupled method against the same reference: fourth order from 100 to 25 µs, at
    /// 100 µs at least 30× more accurate than the exponential method (like the extrapolated
    /// one, whose test prints its figure), also in angle, and exact on the locked rotor.
    #[test]
    fn coupled_is_fourth_order() {
        let (e, exp) = fourth_order(IntegrationMethod::Coupled, "coupled", true);
        eprintln!(
            "V/f at 100 us (|di| A, |dtheta| rad, |domega| rad/s): coupled {e:?}, \
             exponential {exp:?}"
        );
    }

    /// Beyond 100 µs the series in ρ = (R_s/L_s + jw) dt is no longer short (|ρ| = 2 at 1 ms), but
    /// the coupled method stays as accurate as the extrapolated one: the V/f start in
    /// communication steps of one sub-step of 0.5 and 1 ms against rk4 at 0.1 µs. Measured
    /// 2.6·10⁻² A, 8·10⁻³ rad/s at 0.5 ms; 1.1 A, 1.0 rad/s at 1 ms (extrapolated 2.4·10⁻² A,
    /// 3·10⁻² rad/s; 1.3 A, 1.4 rad/s; the exponential method 0.32 A, 0.77 rad/s at 0.5 ms and
    /// unstable at 1 ms); bounds about 3× those.
    #[test]
    fn coupled_stays_accurate_at_long_sub_steps() {
        let run = |method, h: f64, h_int| {
            let mut pl = Plant::new(PlantParams {
                method,
                h_int,
                ..Default::default()
            })
            .unwrap();
            let steps = (0.08 / h).round() as usize;
            (0..steps)
                .map(|k| {
                    let (u, t_load) = vf_command(k as f64 * h, pl.params.psi_f);
                    pl.step_ab(u, t_load, h);
                    *pl.state()
                })
                .collect::<Vec<_>>()
        };
        for (h, tol_i, tol_w) in [(0.5e-3, 0.1, 0.03), (1e-3, 3.0, 3.0)] {
            let reference = run(IntegrationMethod::Rk4, h, 0.1e-6);
            let (di, _, dw) = max_err(&run(IntegrationMethod::Coupled, h, h), &reference);
            eprintln!("coupled, one sub-step of {h:e} s: {di:.2e} A, {dw:.2e} rad/s");
            assert!(di < tol_i && dw < tol_w, "{h:e}: {di} A, {dw} rad/s");
        }
    }

    /// At constant speed (J = 10¹² kg·m²) the exponential solution is the analytic one for any
    /// sub-step, and so is the coupled one (at 100 µs): (a) a DC voltage from the periodic steady state i(t) = u/R + C e^{jθ_e(t)},
    /// with the mean i_q over a step; (b) a voltage vector turning with the rotor, held over
    /// each 100 µs step (ZOH), from the discrete periodic steady state
    /// i_k = I e^{jω_e t_k}, I = C e^{jθ_e0} + g_h U/(e^{jω_e h} − e^{−h/τ}).
    #[test]
    fn constant_speed_is_the_analytic_steady_state() {
        let p0 = PlantParams {
            j: 1e12,
            omega0: 100.0,
            theta0: 0.2,
            ..Default::default()
        };
        let we = p0.pole_pairs as f64 * p0.omega0;
        let (r, l, psi) = (p0.r_s, p0.l_s, p0.psi_f);
        // C = −jψω/(R + jωL)
        let den = r * r + (we * l).powi(2);
        let c = Cx::new(-psi * we * we * l / den, -psi * we * r / den);
        let e_at = |th: f64| Cx::new(th.cos(), th.sin());
        let h = 100e-6;
        let cases = [1e-6, 10e-6, 100e-6].map(|dt| (IntegrationMethod::Exponential, dt));
        for (method, dt) in cases
            .into_iter()
            .chain([(IntegrationMethod::Coupled, 100e-6)])
        {
            // (a)
            let u = Cx::new(3.0, -7.0);
            let mut pl = Plant::new(PlantParams {
                method,
                ..exp_at(p0, dt)
            })
            .unwrap();
            let i_ss = |th: f64| u.scale(1.0 / r).add(c.mul(e_at(th)));
            pl.set_state(PlantState {
                i_ab: i_ss(p0.theta0).ab(),
                ..*pl.state()
            });
            let scale = i_ss(0.0).re.hypot(i_ss(0.0).im);
            for k in 1..=200 {
                pl.step_ab(u.ab(), 0.0, h);
                let th = p0.theta0 + we * k as f64 * h;
                let s = pl.state();
                let err = (s.i_ab - i_ss(th).ab()).norm() / scale;
                assert!(
                    err < 1e-12,
                    "(a) dt {dt:e}, step {k}: relative error {err:e}"
                );
                assert!(
                    (s.theta_e - th).abs() < 1e-12 * th,
                    "(a) angle {}",
                    s.theta_e
                );
            }
            // mean i_q over one sub-step: x(t) = u e^{−jθ(t)}/R + C
            pl.coef = ExpCoef::new(&pl.params, dt);
            let th0 = pl.state().theta_e;
            let iq = exponential(&pl.params, &pl.coef, &mut pl.state, &mut pl.unit, u, 0.0);
            let mean_rot = e_at(-th0)
                .sub(e_at(-th0 - we * dt))
                .mul(Cx::new(0.0, -1.0 / (we * dt)));
            let want = c.im + u.scale(1.0 / r).mul(mean_rot).im;
            assert!(
                (iq - want).abs() < 1e-11 * scale,
                "(a) dt {dt:e}: mean i_q {iq} vs {want}"
            );
            // (b)
            let u0 = Cx::new(20.0, 45.0); // U: the vector at t = 0
            let decay = (-h * r / l).exp();
            let g = (1.0 - decay) / r;
            let rot = e_at(we * h);
            let q = rot.sub(Cx::new(decay, 0.0));
            let qinv = Cx::new(q.re, -q.im).scale(1.0 / (q.re * q.re + q.im * q.im));
            let big_i = c.mul(e_at(p0.theta0)).add(u0.scale(g).mul(qinv));
            let mut pl = Plant::new(PlantParams {
                method,
                ..exp_at(p0, dt)
            })
            .unwrap();
            pl.set_state(PlantState {
                i_ab: big_i.ab(),
                ..*pl.state()
            });
            let scale = big_i.re.hypot(big_i.im);
            for k in 0..200 {
                let t = k as f64 * h;
                pl.step_ab(u0.mul(e_at(we * t)).ab(), 0.0, h);
                let want = big_i.mul(e_at(we * (t + h)));
                let err = (pl.state().i_ab - want.ab()).norm() / scale;
                assert!(
                    err < 1e-12,
                    "(b) dt {dt:e}, step {k}: relative error {err:e}"
                );
            }
        }
    }

    /// R_s = 0: no decay (g = dt/L_s). Locked rotor: i = u t/L_s to rounding (also the R_s = ω_e = 0
    /// corner: no forcing); V/f run against rk4 (bounds below).
    #[test]
    fn zero_resistance() {
        let p = PlantParams {
            r_s: 0.0,
            ..Default::default()
        };
        for method in METHODS {
            for dt in [1e-6, 100e-6] {
                let mut pl = Plant::new(PlantParams {
                    j: 1e12,
                    method,
                    h_int: dt,
                    ..p
                })
                .unwrap();
                let u = AlphaBeta::new(1.0, -2.0);
                for _ in 0..10 {
                    pl.step_ab(u, 0.0, 100e-6);
                }
                let want = u * (1e-3 / p.l_s);
                let err = (pl.state().i_ab - want).norm() / want.norm();
                // rounding only: at R_s = 0 and ω_e ≠ 0, |C| = ψ_f/L_s = 2500 A multiplies
                // the rounding of e^{jθ_e1} − e^{jθ_e0} (2500 A·10⁻¹⁶ per sub-step)
                assert!(err < 1e-10, "{method:?} {dt:e}: {err:e}");
            }
        }
        // Without resistance the V/f run does not pull in: the current swings to 3900 A and
        // the rotor runs backwards (accelerations ≈ 4·10⁶ rad/s², 300× the R_s > 0 run), so
        // the bounds are relative to the peak current; measured at 1 µs 1.4e-8 of the peak,
        // 1.8e-5 rad/s, and third order between 20 and 10 µs.
        let reference = vf_run(rk4_reference(p));
        assert!(reference.iter().all(|s| s.i_ab.is_finite()));
        let peak = reference.iter().map(|s| s.i_ab.norm()).fold(0.0, f64::max);
        let (di, dth, dw) = max_err(&vf_run(exp_at(p, 1e-6)), &reference);
        eprintln!("R_s = 0, V/f, exponential at 1 us: {di:.2e} A (peak {peak:.0} A), {dth:.2e} rad, {dw:.2e} rad/s");
        assert!(
            di < 1e-7 * peak && dth < 1e-7 && dw < 1e-4,
            "{di:e} {dth:e} {dw:e}"
        );
        let e10 = max_err(&vf_run(exp_at(p, 10e-6)), &reference);
        let e20 = max_err(&vf_run(exp_at(p, 20e-6)), &reference);
        let order = (e20.2 / e10.2).log2();
        assert!(order > 2.5, "R_s = 0: speed error order {order}");
    }
}
