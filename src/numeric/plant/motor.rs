//! Reference PMSM with mechanics (docs/design.md §4), in the conventions of docs/design.md §1:
//! surface-mounted (below) unless the parameters give L_d ≠ L_q, then salient (the rotor-frame
//! model and its sub-steps in [`super::salient`]; docs/plant.md, "Salient rotor"). The
//! surface-mounted model:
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
//!   Against rk4 at h_int = 0.1 µs (`cargo test --release --lib numeric::plant::motor -- --nocapture`,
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

use super::integrators::{coupled, exponential, Cx, ExpCoef, UnitMemo};
use super::salient;
use crate::numeric::check::{check, ParamError};
use crate::numeric::code::coded_enum;
use crate::numeric::math::frames::{clarke, inv_clarke, wrap_2pi, AlphaBeta};

coded_enum! {
    /// How [`Plant`] integrates a sub-step.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum IntegrationMethod {
        /// Classical fourth-order Runge–Kutta on (i_α, i_β, θ_e, ω_m).
        Rk4 = 1,
        /// Exact electrical solution at a frozen (predicted mean) speed, third-order coupling
        /// through the speed (see the module documentation).
        #[default]
        Exponential = 2,
        /// An exponential step of the whole sub-step and two of its halves, combined by
        /// Richardson extrapolation: fourth order (see the module documentation). Three times
        /// the cost of one exponential sub-step, and accurate over one controller sample of
        /// 100 µs.
        Extrapolated = 3,
        /// The exponential sub-step with the speed change within it coupled to second order
        /// (mechanical and electrical): fourth order at about one exponential sub-step's cost,
        /// and accurate over one controller sample of 100 µs (see the module documentation).
        Coupled = 4,
    }
}

/// Plant data (the "true" motor, independent of what the controller assumes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantParams {
    /// Stator resistance (Ω).
    pub r_s: f64,
    /// Stator inductance (H): the surface-mounted shorthand for L_d = L_q = L_s.
    pub l_s: f64,
    /// d-axis inductance (H); 0: L_s. Given (> 0), it wins over L_s.
    pub l_d: f64,
    /// q-axis inductance (H); 0: L_s. Given (> 0), it wins over L_s.
    pub l_q: f64,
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
            l_d: 0.0,
            l_q: 0.0,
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
        check("R_s", self.r_s, self.r_s >= 0.0, "finite and >= 0")?;
        check("L_s", self.l_s, self.l_s > 0.0, "finite and > 0")?;
        check("L_d", self.l_d, self.l_d >= 0.0, "finite and >= 0 (0: L_s)")?;
        check("L_q", self.l_q, self.l_q >= 0.0, "finite and >= 0 (0: L_s)")?;
        check("psi_f", self.psi_f, self.psi_f >= 0.0, "finite and >= 0")?;
        let pp = self.pole_pairs as f64;
        check(
            "pole_pairs",
            pp,
            (1..=100).contains(&self.pole_pairs),
            "an integer in [1, 100]",
        )?;
        check("J", self.j, self.j > 0.0, "finite and > 0")?;
        check("B", self.b, self.b >= 0.0, "finite and >= 0")?;
        check("theta0", self.theta0, true, "finite")?;
        check("omega0", self.omega0, true, "finite")?;
        check(
            "h_int",
            self.h_int,
            self.h_int >= 1e-9 && self.h_int <= 1e-3,
            "in [1e-9, 1e-3]",
        )?;
        Ok(())
    }

    /// The d- and q-axis inductances in effect (H): `l_d`/`l_q` where given (> 0), else `l_s`.
    pub fn inductances(&self) -> (f64, f64) {
        let pick = |l: f64| if l > 0.0 { l } else { self.l_s };
        (pick(self.l_d), pick(self.l_q))
    }

    /// The parameters with the inductances resolved ([`PlantParams::inductances`]): `l_d` and
    /// `l_q` the ones in effect, and `l_s` = L_d when the two are equal (the surface-mounted
    /// model then runs with that one inductance; with `l_d` = `l_q` = 0 nothing changes).
    pub fn resolved(&self) -> Self {
        let (l_d, l_q) = self.inductances();
        let l_s = if l_d == l_q { l_d } else { self.l_s };
        Self {
            l_s,
            l_d,
            l_q,
            ..*self
        }
    }

    /// L_d ≠ L_q (after [`PlantParams::resolved`]: the salient model runs).
    pub fn is_salient(&self) -> bool {
        let (l_d, l_q) = self.inductances();
        l_d != l_q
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
    /// L_d ≠ L_q: the salient model ([`super::salient`]) instead of the surface-mounted one.
    salient: bool,
    /// What a sub-step runs: the method, or the salient sub-steps (one `match` per step).
    path: Path,
}

/// The sub-steps [`Plant::step_ab`] runs: the surface-mounted method, or the salient rotor's
/// (whatever the method: [`Plant::step_salient`] dispatches on it), so that saliency costs the
/// surface-mounted path no branch of its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Path {
    Rk4,
    Exponential,
    Extrapolated,
    Coupled,
    Salient,
}

impl Path {
    fn of(p: &PlantParams) -> Self {
        if p.is_salient() {
            return Path::Salient;
        }
        match p.method {
            IntegrationMethod::Rk4 => Path::Rk4,
            IntegrationMethod::Exponential => Path::Exponential,
            IntegrationMethod::Extrapolated => Path::Extrapolated,
            IntegrationMethod::Coupled => Path::Coupled,
        }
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

impl Plant {
    pub fn new(params: PlantParams) -> Result<Self, ParamError> {
        params.validate()?;
        let params = params.resolved();
        Ok(Self {
            salient: params.is_salient(),
            path: Path::of(&params),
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

    /// The parameters, with the inductances resolved ([`PlantParams::resolved`]).
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Replace the parameters; the state is kept.
    pub fn set_params(&mut self, params: PlantParams) -> Result<(), ParamError> {
        params.validate()?;
        self.params = params.resolved();
        self.salient = self.params.is_salient();
        self.path = Path::of(&self.params);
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

    /// Electromagnetic torque T_e = 1.5 p (ψ_f i_q + (L_d − L_q) i_d i_q) (N·m).
    pub fn torque(&self) -> f64 {
        let th = self.state.theta_e;
        let cs = if th.to_bits() == self.unit.theta.to_bits() {
            self.unit.cs
        } else {
            let (sin, cos) = th.sin_cos();
            Cx::new(cos, sin)
        };
        let x = Cx::of(self.state.i_ab).mul_conj(cs);
        if self.salient {
            return salient::torque(&self.params, x);
        }
        1.5 * self.params.pole_pairs as f64 * self.params.psi_f * x.im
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

    /// The stator current's derivative di_αβ/dt (A/s) at the present state with the α-β
    /// voltage `u` (V) applied: the motor's own stator equation, affine in `u` at a given state
    /// (the inverter's diode bridge derives the voltage of a blocked phase from it, without
    /// assuming one scalar inductance).
    pub fn current_derivative(&self, u: AlphaBeta) -> AlphaBeta {
        if self.salient {
            return self.deriv_salient(&self.state, u, 0.0).di;
        }
        self.deriv(&self.state, u, 0.0).di
    }

    /// Integrate over `h` seconds with the stator open (all three phases blocked, the currents
    /// zero and held there): no electromagnetic torque, so the rotor coasts,
    /// J dω_m/dt = −B ω_m − T_L, solved exactly. With x = −B h/J, φ₁(x) = (eˣ − 1)/x and
    /// φ₂(x) = (eˣ − 1 − x)/x² (φ₁(0) = 1, φ₂(0) = ½: B = 0 is the same formula):
    ///
    /// ```text
    /// ω_m(h) = ω_m0 eˣ − (T_L h/J) φ₁(x)
    /// θ_e(h) = θ_e0 + p [ω_m0 h φ₁(x) − (T_L h²/J) φ₂(x)]
    /// ```
    ///
    /// (free of the cancellation of ω_∞ = −T_L/B for small B). The e^{jθ} memo is recomputed
    /// at the end angle.
    pub fn step_open_circuit(&mut self, t_load: f64, h: f64) {
        if h <= 0.0 {
            return;
        }
        let p = &self.params;
        let pp = p.pole_pairs as f64;
        let w0 = self.state.omega_m;
        let x = -p.b / p.j * h;
        let em1 = x.exp_m1(); // eˣ − 1
        let phi1 = if x == 0.0 { 1.0 } else { em1 / x };
        let phi2 = if x.abs() < 0.1 {
            // Σ_k x^k/(k + 2)!, to x¹¹/13! (< 10⁻²¹ left at |x| = 0.1)
            let mut term = 0.5;
            let mut sum = 0.0;
            for k in 0..12 {
                sum += term;
                term *= x / (k as f64 + 3.0);
            }
            sum
        } else {
            (em1 - x) / (x * x)
        };
        let th = t_load * h / p.j;
        let omega = w0 * (1.0 + em1) - th * phi1;
        let angle = w0 * h * phi1 - th * h * phi2;
        let mut theta = self.state.theta_e + pp * angle;
        if theta.abs() > 1e6 {
            theta = wrap_2pi(theta);
        }
        self.state = PlantState {
            i_ab: AlphaBeta::ZERO,
            theta_e: theta,
            omega_m: omega,
        };
        let (sin, cos) = theta.sin_cos();
        self.unit = UnitMemo {
            theta,
            cs: Cx::new(cos, sin),
            rotations: 0,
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

    /// As [`Plant::deriv`] for the salient rotor: the stator equation in the rotor frame,
    /// di_αβ/dt = e^{jθ_e} (di_dq/dt + j ω_e i_dq).
    fn deriv_salient(&self, s: &PlantState, u: AlphaBeta, t_load: f64) -> Deriv {
        let p = &self.params;
        let omega_e = p.pole_pairs as f64 * s.omega_m;
        let (sin, cos) = s.theta_e.sin_cos();
        let c = Cx::new(cos, sin);
        let x = Cx::of(s.i_ab).mul_conj(c);
        let d = salient::didt(p, x, Cx::of(u).mul_conj(c), omega_e);
        let di = d.add(Cx::new(-omega_e * x.im, omega_e * x.re)).mul(c);
        Deriv {
            di: di.ab(),
            dtheta: omega_e,
            domega: (salient::torque(p, x) - t_load - p.b * s.omega_m) / p.j,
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
        self.step_path(u, t_load, n, dt);
        // Keep the angle bounded over long runs without changing sin/cos.
        if self.state.theta_e.abs() > 1e6 {
            self.state.theta_e = wrap_2pi(self.state.theta_e);
        }
    }

    /// `n` salient sub-steps of the length `dt` (s) (docs/plant.md, "Salient rotor"): rk4 on the
    /// rotor-frame derivative; exponential the exact constant-speed solution of
    /// [`super::salient`]; extrapolated and coupled its Richardson extrapolation (the coupled
    /// method's second-order coupling is derived for L_d = L_q).
    #[cold]
    #[inline(never)]
    fn step_salient(&mut self, u: Cx, t_load: f64, n: u64, dt: f64) {
        for _ in 0..n {
            match self.params.method {
                IntegrationMethod::Rk4 => self.rk4::<true>(u.ab(), t_load, dt),
                IntegrationMethod::Exponential => salient::exponential(
                    &self.params,
                    dt,
                    &mut self.state,
                    &mut self.unit,
                    u,
                    t_load,
                ),
                IntegrationMethod::Extrapolated | IntegrationMethod::Coupled => {
                    salient::extrapolated(
                        &self.params,
                        dt,
                        &mut self.state,
                        &mut self.unit,
                        u,
                        t_load,
                    )
                }
            }
        }
    }

    /// `n` sub-steps of `dt` (s) on the plant's path: the surface-mounted method's, or the
    /// salient ones.
    #[inline(always)]
    fn step_path(&mut self, u: AlphaBeta, t_load: f64, n: f64, dt: f64) {
        match self.path {
            Path::Salient => self.step_salient(Cx::of(u), t_load, n as u64, dt),
            Path::Rk4 => {
                for _ in 0..n as u64 {
                    self.rk4::<false>(u, t_load, dt);
                }
            }
            Path::Exponential => {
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
            Path::Coupled => {
                if dt.to_bits() != self.coef.dt.to_bits() {
                    self.coef = ExpCoef::new(&self.params, dt);
                }
                for _ in 0..n as u64 {
                    let (p, k) = (&self.params, &self.coef);
                    coupled(p, k, &mut self.state, &mut self.unit, Cx::of(u), t_load);
                }
            }
            Path::Extrapolated => {
                if dt.to_bits() != self.coef_whole.dt.to_bits() {
                    self.coef_whole = ExpCoef::new(&self.params, dt);
                    self.coef = ExpCoef::new(&self.params, 0.5 * dt);
                }
                for _ in 0..n as u64 {
                    self.extrapolated(Cx::of(u), t_load);
                }
            }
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
    /// `SALIENT`: the salient rotor's derivative (a constant: the branch is outside the loop).
    fn rk4<const SALIENT: bool>(&mut self, u: AlphaBeta, t_load: f64, dt: f64) {
        let s = self.state;
        let f = |pl: &Self, s: &PlantState| {
            if SALIENT {
                pl.deriv_salient(s, u, t_load)
            } else {
                pl.deriv(s, u, t_load)
            }
        };
        let k1 = f(self, &s);
        let k2 = f(self, &Self::add(&s, &k1, 0.5 * dt));
        let k3 = f(self, &Self::add(&s, &k2, 0.5 * dt));
        let k4 = f(self, &Self::add(&s, &k3, dt));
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    const METHODS: [IntegrationMethod; 3] = [
        IntegrationMethod::Rk4,
        IntegrationMethod::Exponential,
        IntegrationMethod::Coupled,
    ];

    /// The open-circuit coast against its closed form, computed here in long form: speed and
    /// angle within 10⁻¹² relative for B from 0 through 10⁻¹² (where ω_∞ = −T_L/B = −10¹² rad/s
    /// would cancel in the textbook form) to B h/J = 3 (the direct branch of φ₂); 1000 steps
    /// of h/1000 give the same as one step of h to 10⁻¹²; the currents are exactly zero and the
    /// memo belongs to the end angle.
    #[test]
    fn open_circuit_coast_is_the_closed_form() {
        let (j, t_l, w0, h) = (0.01, 1.0, 200.0, 0.03);
        for b in [0.0, 1e-12, 1e-6, 0.01, 1.0] {
            let p = PlantParams {
                j,
                b,
                omega0: w0,
                ..Default::default()
            };
            let mut one = Plant::new(p).unwrap();
            one.set_state(PlantState {
                i_ab: AlphaBeta::new(3.0, -2.0),
                ..*one.state()
            });
            one.step_open_circuit(t_l, h);
            // closed form by the series in k = B/J (exact to rounding for k h ≤ 3 with 60 terms)
            let k = b / j;
            let (mut w, mut ang, mut term) = (0.0, 0.0, 1.0);
            // e^{−kh} = Σ (−kh)^n/n!; ω = ω0 e^{−kh} − (T_L/J) h Σ (−kh)^n/(n+1)!;
            // θ/p = ω0 h Σ (−kh)^n/(n+1)! − (T_L/J) h² Σ (−kh)^n/(n+2)!
            let (mut s1, mut s2) = (0.0, 0.0);
            for n in 0..60 {
                w += term;
                s1 += term / (n as f64 + 1.0);
                s2 += term / ((n as f64 + 1.0) * (n as f64 + 2.0));
                term *= -k * h / (n as f64 + 1.0);
            }
            let omega = w0 * w - t_l / j * h * s1;
            ang += w0 * h * s1 - t_l / j * h * h * s2;
            let theta = p.pole_pairs as f64 * ang;
            let s = *one.state();
            assert_eq!(s.i_ab, AlphaBeta::ZERO);
            assert!(
                (s.omega_m - omega).abs() <= 1e-12 * w0,
                "B {b}: {} vs {omega}",
                s.omega_m
            );
            assert!(
                (s.theta_e - theta).abs() <= 1e-12 * theta.abs(),
                "B {b}: {} vs {theta}",
                s.theta_e
            );
            let m = one.memo();
            assert_eq!(m.theta, s.theta_e);
            assert_eq!((m.sin, m.cos), s.theta_e.sin_cos());
            let mut many = Plant::new(p).unwrap();
            for _ in 0..1000 {
                many.step_open_circuit(t_l, h / 1000.0);
            }
            let d = many.state();
            assert!((d.omega_m - s.omega_m).abs() <= 1e-12 * w0, "B {b}");
            assert!(
                (d.theta_e - s.theta_e).abs() <= 1e-12 * theta.abs(),
                "B {b}"
            );
        }
    }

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
