//! The integration methods of the reference motor ([`super::motor`], whose module text gives
//! their equations): the exponential sub-step at a frozen speed with its corrections, the
//! coupled method, their step-length constants and the e^{jθ} memo they share.

use super::motor::{PlantParams, PlantState};
use crate::numeric::math::frames::{AlphaBeta, CosSin};

/// A complex number (re + j·im) for the exponential method; α-β vectors map to α + jβ.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Cx {
    pub(super) re: f64,
    pub(super) im: f64,
}

impl Cx {
    #[inline]
    pub(super) const fn new(re: f64, im: f64) -> Self {
        Self { re, im }
    }
    #[inline]
    pub(super) fn of(v: AlphaBeta) -> Self {
        Self::new(v.alpha, v.beta)
    }
    #[inline]
    pub(super) fn ab(self) -> AlphaBeta {
        AlphaBeta::new(self.re, self.im)
    }
    #[inline]
    pub(super) fn mul(self, o: Self) -> Self {
        Self::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    /// self · conj(o)
    #[inline]
    pub(super) fn mul_conj(self, o: Self) -> Self {
        Self::new(
            self.re * o.re + self.im * o.im,
            self.im * o.re - self.re * o.im,
        )
    }
    #[inline]
    pub(super) fn scale(self, k: f64) -> Self {
        Self::new(self.re * k, self.im * k)
    }
    #[inline]
    pub(super) fn add(self, o: Self) -> Self {
        Self::new(self.re + o.re, self.im + o.im)
    }
    #[inline]
    pub(super) fn sub(self, o: Self) -> Self {
        Self::new(self.re - o.re, self.im - o.im)
    }
}

/// Step-length-dependent constants of the exponential method, recomputed when the sub-step
/// length or the parameters change (derived data, not state).
#[derive(Clone, Copy, Debug)]
pub(super) struct ExpCoef {
    /// The sub-step dt (s) they are for; NaN = not computed.
    pub(super) dt: f64,
    /// e^{−dt R_s/L_s} (1).
    pub(super) decay: f64,
    /// (1 − e^{−dt R_s/L_s})/R_s, or dt/L_s at R_s = 0 (A/V).
    pub(super) gain: f64,
    /// (R_s/L_s)² dt² (1), for the cancellation test of the torque integral.
    pub(super) a2dt2: f64,
    /// (1 − b/2)/(1 + b/2) with b = B dt/J: trapezoidal friction (1).
    pub(super) fric: f64,
    /// dt/(J (1 + b/2)) (rad/s per N·m).
    pub(super) dt_j: f64,
    /// 1/dt (1/s), 1/L_s (1/H), 1/J (1/(kg·m²)), R_s/L_s (1/s), ψ_f/L_s (A).
    pub(super) inv_dt: f64,
    pub(super) inv_l: f64,
    pub(super) inv_j: f64,
    pub(super) a: f64,
    pub(super) psi_l: f64,
    /// Torque constant 1.5 p ψ_f (N·m/A).
    pub(super) kt: f64,
    /// ψ_f (R_s/L_s) dt³/(12 L_s) (A per rad/s²), of the end-current correction.
    pub(super) corr_i: f64,
    /// Of the coupled method, with P = 1.5 p² ψ_f/J, the electrical acceleration per ampere of
    /// i_q (rad/s² per A): the factors of c₂ = p dt²/2 · dω_m/dt(0) (s²·p), of c₃ = P dt² μ −
    /// P dt²/3 δ − p B dt³/(6J) dω_m/dt(0) and of c₄ = P dt²/4 δ − P dt²/2 μ (module docs);
    /// K_d dt²/(ψ_f/L_s + ī_d) = P dt² (rad per A), K_a dt³ = P (R_s/L_s)(ψ_f/L_s) dt³ (1);
    /// (R_s/L_s) dt (1); (R_s/L_s)(ψ_f/L_s) dt (A per rad).
    pub(super) k2: f64,
    pub(super) k3_mu: f64,
    pub(super) k3_d: f64,
    pub(super) k3_b: f64,
    pub(super) k4_d: f64,
    pub(super) k4_mu: f64,
    pub(super) kd: f64,
    pub(super) ka: f64,
    pub(super) adt: f64,
    pub(super) g_d: f64,
}

impl ExpCoef {
    pub(super) const NONE: Self = Self {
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

    pub(super) fn new(p: &PlantParams, dt: f64) -> Self {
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

/// Memo of (cos θ, sin θ) as a complex e^{jθ} for the angle `theta` (bit-exact key).
#[derive(Clone, Copy, Debug)]
pub(super) struct UnitMemo {
    pub(super) theta: f64,
    pub(super) cs: Cx,
    /// Sub-steps since e^{jθ} was last computed with `sin_cos`: in between it is carried by
    /// rotating through each sub-step's angle increment (a short series), see [`Plant::memo`].
    pub(super) rotations: u32,
}

impl UnitMemo {
    /// e^{jθ1} at the end of a sub-step that starts at θ0 with e^{jθ0} = `c0`: `c0` rotated by
    /// the increment θ1 − θ0 (exact: the two are close), or `sin_cos` every `RESYNC` sub-steps and
    /// for increments beyond the series' range.
    #[inline]
    pub(super) fn advance(&mut self, c0: Cx, theta0: f64, theta1: f64) -> Cx {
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
    pub(super) fn advance_by(&mut self, c0: Cx, theta1: f64, r: Cx) -> Cx {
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
    pub(super) fn get(&mut self, theta: f64) -> Cx {
        if theta.to_bits() != self.theta.to_bits() {
            let (sin, cos) = theta.sin_cos();
            self.cs = Cx::new(cos, sin);
            self.theta = theta;
        }
        self.cs
    }
}

/// e^{jθ} is recomputed with `sin_cos` after this many rotated sub-steps (the rotations'
/// rounding drift stays below RESYNC·2.2·10⁻¹⁶).
const RESYNC: u32 = 64;

/// The exponential solution of a sub-step of the length `k.dt` (s) from the state `s0` at the
/// frozen speed (equations in the module documentation), before any correction for the speed
/// change: sets the e^{jθ} memo to the frozen end angle and returns what the corrections need.
#[inline(always)]
pub(super) fn frozen<const FOR_COUPLED: bool>(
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
pub(super) fn exponential(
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
pub(super) fn coupled(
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
pub(super) struct Frozen {
    /// dω_m/dt at the start (rad/s²), the frozen ω_e (rad/s).
    pub(super) dw0: f64,
    pub(super) w: f64,
    /// The frozen end angle θ_e0 + w dt (rad).
    pub(super) theta1: f64,
    /// e^{jθ_e} at the start and at the frozen end.
    pub(super) c0: Cx,
    pub(super) c1: Cx,
    /// The start current in the rotor frame, the end current (stator frame) and in the frozen
    /// end frame (A).
    pub(super) x0: Cx,
    pub(super) i1: Cx,
    pub(super) x1: Cx,
    /// The mean i_q along the frozen solution (A).
    pub(super) iq: f64,
}
