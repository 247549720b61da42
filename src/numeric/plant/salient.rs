//! The salient rotor (L_d ≠ L_q): the sub-steps [`super::Plant`] takes instead of the
//! surface-mounted ones when the two inductances differ (docs/plant.md, section "Salient
//! rotor"). In the rotor frame (θ_e the electrical angle of the d axis, motor convention)
//!
//! ```text
//! L_d di_d/dt = u_d − R_s i_d + ω_e L_q i_q
//! L_q di_q/dt = u_q − R_s i_q − ω_e L_d i_d − ω_e ψ_f
//! T_e = 1.5 p (ψ_f i_q + (L_d − L_q) i_d i_q)
//! ```
//!
//! The exponential sub-step: at the frozen speed w (the surface-mounted method's prediction of
//! the mean speed, with the salient torque's derivative) the rotor-frame voltage of a constant
//! α-β voltage rotates, u_dq(t) = R(−w t) u_dq(0), so z = (i_d, i_q, u_d, u_q, 1) obeys the
//! constant linear system dz/dt = M z. Its exact solution z(t) = e^{M t} z(0) is computed by
//! scaling and squaring of a Taylor series of e^{M dt/2} (truncation < 10⁻¹⁹ relative), then
//! e^{M dt} = (e^{M dt/2})². This is exact at any R_s (also R_s = 0, where the voltage is in
//! resonance with the rotor-frame oscillation) and any dt. The mean torque over the sub-step
//! is Simpson's rule on the start, the middle and the end of that solution (error
//! dt⁴ d⁴T/dt⁴/2880 relative). The speed change within the sub-step is corrected to first
//! order in the mean electrical acceleration α_e as in the surface-mounted method: the true
//! angle deviates from the frozen one by δθ = α_e t (t − dt)/2 (mean −α_e dt²/12), which at an
//! equal stator flux moves the rotor-frame currents by (∂i_d/∂θ, ∂i_q/∂θ) δθ with
//! ∂i_d/∂θ = L_q i_q/L_d and ∂i_q/∂θ = −(L_d i_d + ψ_f)/L_q (the mean torque), and the flux by
//! −R_s ∫ ∂i_αβ/∂θ δθ dt, with ∂i_αβ/∂θ in rotor coordinates
//! g = ((L_q − L_d) i_q/L_d, ((L_q − L_d) i_d − ψ_f)/L_q) (the end current gains
//! R_s α_e dt³/12 (g_d/L_d, g_q/L_q)). With L_d = L_q these are the surface-mounted method's
//! corrections; the method is third order over a run, like the surface-mounted one.

use super::integrators::{Cx, UnitMemo};
use super::motor::{PlantParams, PlantState};

/// A 5 × 5 matrix.
type M5 = [[f64; 5]; 5];

fn mul(a: &M5, b: &M5) -> M5 {
    let mut c = [[0.0; 5]; 5];
    for i in 0..5 {
        for k in 0..5 {
            let aik = a[i][k];
            if aik != 0.0 {
                for j in 0..5 {
                    c[i][j] += aik * b[k][j];
                }
            }
        }
    }
    c
}

fn apply(a: &M5, z: &[f64; 5]) -> [f64; 5] {
    let mut r = [0.0; 5];
    for i in 0..5 {
        r[i] = (0..5).map(|j| a[i][j] * z[j]).sum();
    }
    r
}

/// e^{A}: A scaled by 2^{−s} to a 1-norm ≤ ½, the Taylor series to the 17th power by Horner's
/// scheme (remainder < 0.5¹⁸/18! < 10⁻¹⁹ relative), squared s times.
pub(super) fn expm(a: &M5) -> M5 {
    let norm = (0..5)
        .map(|j| (0..5).map(|i| a[i][j].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut s = 0u32;
    let mut scale = 1.0;
    while norm * scale > 0.5 && s < 1000 {
        scale *= 0.5;
        s += 1;
    }
    let mut x = *a;
    for row in x.iter_mut() {
        for v in row.iter_mut() {
            *v *= scale;
        }
    }
    let mut e = [[0.0; 5]; 5];
    for (i, row) in e.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for k in (1..=17).rev() {
        // e = I + x e / k
        let xe = mul(&x, &e);
        for i in 0..5 {
            for j in 0..5 {
                e[i][j] = xe[i][j] / k as f64 + if i == j { 1.0 } else { 0.0 };
            }
        }
    }
    for _ in 0..s {
        e = mul(&e, &e);
    }
    e
}

/// T_e (N·m) of rotor-frame currents `x` = i_d + j i_q (A).
#[inline]
pub(super) fn torque(p: &PlantParams, x: Cx) -> f64 {
    1.5 * p.pole_pairs as f64 * (p.psi_f + (p.l_d - p.l_q) * x.re) * x.im
}

/// di_dq/dt (A/s) at rotor-frame currents `x`, rotor-frame voltage `u` and electrical speed `w`.
#[inline]
pub(super) fn didt(p: &PlantParams, x: Cx, u: Cx, w: f64) -> Cx {
    Cx::new(
        (u.re - p.r_s * x.re + w * p.l_q * x.im) / p.l_d,
        (u.im - p.r_s * x.im - w * p.l_d * x.re - w * p.psi_f) / p.l_q,
    )
}

/// One exponential sub-step of the length `dt` (s) for the salient rotor (module
/// documentation), with the α-β voltage `u` (V) and the load torque `t_load` (N·m).
pub(super) fn exponential(
    p: &PlantParams,
    dt: f64,
    st: &mut PlantState,
    m: &mut UnitMemo,
    u: Cx,
    t_load: f64,
) {
    let pp = p.pole_pairs as f64;
    let (ld, lq, r) = (p.l_d, p.l_q, p.r_s);
    let c0 = m.get(st.theta_e);
    let x0 = Cx::of(st.i_ab).mul_conj(c0);
    let u0 = u.mul_conj(c0);
    let omega0 = st.omega_m;
    let we0 = pp * omega0;

    // Predicted mean speed: ω_m + dt dω_m/dt/2 + dt² d²ω_m/dt²/6 at the start.
    let dw0 = (torque(p, x0) - t_load - p.b * omega0) / p.j;
    let di0 = didt(p, x0, u0, we0);
    let dt0 = 1.5 * pp * ((p.psi_f + (ld - lq) * x0.re) * di0.im + (ld - lq) * di0.re * x0.im);
    let ddw0 = (dt0 - p.b * dw0) / p.j;
    let w = pp * (omega0 + dt * (0.5 * dw0 + dt * ddw0 * (1.0 / 6.0)));
    let theta1 = st.theta_e + w * dt;

    // dz/dt = M z, z = (i_d, i_q, u_d, u_q, 1); e^{M dt/2} and its square.
    let h = 0.5 * dt;
    let mm: M5 = [
        [-r / ld * h, w * lq / ld * h, h / ld, 0.0, 0.0],
        [
            -w * ld / lq * h,
            -r / lq * h,
            0.0,
            h / lq,
            -w * p.psi_f / lq * h,
        ],
        [0.0, 0.0, 0.0, w * h, 0.0],
        [0.0, 0.0, -w * h, 0.0, 0.0],
        [0.0; 5],
    ];
    let eh = expm(&mm);
    let e1 = mul(&eh, &eh);
    let z0 = [x0.re, x0.im, u0.re, u0.im, 1.0];
    let zh = apply(&eh, &z0);
    let z1 = apply(&e1, &z0);
    let (xh, x1) = (Cx::new(zh[0], zh[1]), Cx::new(z1[0], z1[1]));
    let t_mean = (torque(p, x0) + 4.0 * torque(p, xh) + torque(p, x1)) * (1.0 / 6.0);

    // First order in the mean electrical acceleration (module documentation).
    let ae = pp * (t_mean - t_load - p.b * omega0) / p.j;
    let did = lq * xh.im / ld;
    let diq = -(ld * xh.re + p.psi_f) / lq;
    let dtdth = 1.5 * pp * ((p.psi_f + (ld - lq) * xh.re) * diq + (ld - lq) * xh.im * did);
    let t_mean = t_mean - dtdth * ae * dt * dt * (1.0 / 12.0);
    let k = r * ae * dt * dt * dt * (1.0 / 12.0);
    let g = Cx::new(
        (lq - ld) * xh.im / ld / ld,
        ((lq - ld) * xh.re - p.psi_f) / lq / lq,
    );
    let x1 = x1.add(g.scale(k));

    // Mechanics: mean torque, trapezoidal friction.
    let b = p.b * dt / p.j;
    let omega1 = (omega0 * (1.0 - 0.5 * b) + dt / p.j * (t_mean - t_load)) / (1.0 + 0.5 * b);
    let c1 = m.advance(c0, st.theta_e, theta1);
    *st = PlantState {
        i_ab: x1.mul(c1).ab(),
        theta_e: theta1,
        omega_m: omega1,
    };
}

/// The extrapolated sub-step for the salient rotor: the salient exponential step over `dt`
/// (A) and two over its halves (B), combined as B + (B − A)/7 (its global error is third
/// order, as the surface-mounted one's).
pub(super) fn extrapolated(
    p: &PlantParams,
    dt: f64,
    st: &mut PlantState,
    m: &mut UnitMemo,
    u: Cx,
    t_load: f64,
) {
    let (s0, m0) = (*st, *m);
    exponential(p, dt, st, m, u, t_load);
    let a = *st;
    *st = s0;
    *m = m0;
    exponential(p, 0.5 * dt, st, m, u, t_load);
    exponential(p, 0.5 * dt, st, m, u, t_load);
    let b = *st;
    let x = |b: f64, a: f64| b + (b - a) * (1.0 / 7.0);
    let theta_e = x(b.theta_e, a.theta_e);
    m.advance(m.cs, b.theta_e, theta_e);
    *st = PlantState {
        i_ab: crate::numeric::math::frames::AlphaBeta::new(
            x(b.i_ab.alpha, a.i_ab.alpha),
            x(b.i_ab.beta, a.i_ab.beta),
        ),
        theta_e,
        omega_m: x(b.omega_m, a.omega_m),
    };
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::motor::tests::vf_command;
    use super::super::motor::{IntegrationMethod, Plant};
    use super::*;
    use crate::numeric::math::frames::AlphaBeta;

    /// The paper motor with L_q = 2 L_d (L_d = L_s = 0.1 mH).
    fn salient() -> PlantParams {
        PlantParams {
            l_d: 0.1e-3,
            l_q: 0.2e-3,
            ..Default::default()
        }
    }

    /// The independent reference: classical RK4 in the rotor frame on (i_d, i_q, θ_e, ω_m),
    /// written from the machine equations (u_dq = e^{−jθ} u_αβ, T_e = 1.5 p (ψ_f i_q +
    /// (L_d − L_q) i_d i_q)), `n` steps of h/n.
    pub(crate) fn reference_step(
        p: &PlantParams,
        s: &mut [f64; 4],
        u: AlphaBeta,
        t_load: f64,
        h: f64,
        n: u32,
    ) {
        let pp = p.pole_pairs as f64;
        let f = |x: &[f64; 4]| -> [f64; 4] {
            let (sin, cos) = x[2].sin_cos();
            let ud = cos * u.alpha + sin * u.beta;
            let uq = -sin * u.alpha + cos * u.beta;
            let we = pp * x[3];
            let te = 1.5 * pp * (p.psi_f * x[1] + (p.l_d - p.l_q) * x[0] * x[1]);
            [
                (ud - p.r_s * x[0] + we * p.l_q * x[1]) / p.l_d,
                (uq - p.r_s * x[1] - we * p.l_d * x[0] - we * p.psi_f) / p.l_q,
                we,
                (te - t_load - p.b * x[3]) / p.j,
            ]
        };
        let dt = h / n as f64;
        for _ in 0..n {
            let add = |a: &[f64; 4], k: &[f64; 4], c: f64| [0, 1, 2, 3].map(|i| a[i] + c * k[i]);
            let k1 = f(s);
            let k2 = f(&add(s, &k1, 0.5 * dt));
            let k3 = f(&add(s, &k2, 0.5 * dt));
            let k4 = f(&add(s, &k3, dt));
            *s =
                [0, 1, 2, 3].map(|i| s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }
    }

    /// α-β current of a rotor-frame state.
    pub(crate) fn i_ab(s: &[f64; 4]) -> AlphaBeta {
        let (sin, cos) = s[2].sin_cos();
        AlphaBeta::new(cos * s[0] - sin * s[1], sin * s[0] + cos * s[1])
    }

    /// The V/f start of the surface-mounted tests (80 ms, 100 µs ZOH steps) on the salient
    /// motor: the reference at 0.05 µs, as (i_αβ, θ_e, ω_m) after each step.
    fn reference_run(p: &PlantParams) -> Vec<(AlphaBeta, f64, f64)> {
        let mut s = [0.0, 0.0, p.theta0, p.omega0];
        (0..800)
            .map(|k| {
                let (u, t_load) = vf_command(k as f64 * 100e-6, p.psi_f);
                reference_step(p, &mut s, u, t_load, 100e-6, 2000);
                (i_ab(&s), s[2], s[3])
            })
            .collect()
    }

    /// Largest errors of the plant with `method` at sub-step `h_int` against `reference`.
    fn errors(
        p: &PlantParams,
        method: IntegrationMethod,
        h_int: f64,
        reference: &[(AlphaBeta, f64, f64)],
    ) -> (f64, f64, f64) {
        let mut plant = Plant::new(PlantParams {
            method,
            h_int,
            ..*p
        })
        .unwrap();
        let mut e = (0.0f64, 0.0f64, 0.0f64);
        for (k, r) in reference.iter().enumerate() {
            let (u, t_load) = vf_command(k as f64 * 100e-6, p.psi_f);
            plant.step_ab(u, t_load, 100e-6);
            let s = plant.state();
            e.0 = e.0.max((s.i_ab - r.0).norm());
            e.1 = e.1.max((s.theta_e - r.1).abs());
            e.2 = e.2.max((s.omega_m - r.2).abs());
        }
        e
    }

    const METHODS: [IntegrationMethod; 4] = [
        IntegrationMethod::Rk4,
        IntegrationMethod::Exponential,
        IntegrationMethod::Extrapolated,
        IntegrationMethod::Coupled,
    ];

    /// Every integration method with L_q = 2 L_d against the rotor-frame RK4 at 0.05 µs, on
    /// the V/f start (130 A class currents, the rotor pulled to speed): at 1 µs sub-steps
    /// within 10⁻⁷ A, 10⁻¹⁰ rad, 10⁻⁷ rad/s; the exponential method third order and the
    /// extrapolated one fourth order (speed, from 100 to 25 µs); at 100 µs the extrapolated
    /// and coupled methods within 10⁻³ A, 10⁻⁶ rad, 10⁻³ rad/s.
    #[test]
    fn salient_plant_matches_the_rotor_frame_reference() {
        let p = salient();
        let reference = reference_run(&p);
        assert!(
            reference.last().unwrap().2 > 50.0,
            "the V/f run must turn the rotor"
        );
        for m in METHODS {
            let (di, dth, dw) = errors(&p, m, 1e-6, &reference);
            eprintln!("salient {m:?} at 1 us: |di| {di:.2e} A, |dtheta| {dth:.2e} rad, |domega| {dw:.2e} rad/s");
            assert!(
                di < 1e-7 && dth < 1e-10 && dw < 1e-7,
                "{m:?}: {di:e} {dth:e} {dw:e}"
            );
        }
        for m in [IntegrationMethod::Extrapolated, IntegrationMethod::Coupled] {
            let (di, dth, dw) = errors(&p, m, 100e-6, &reference);
            eprintln!("salient {m:?} at 100 us: |di| {di:.2e} A, |dtheta| {dth:.2e} rad, |domega| {dw:.2e} rad/s");
            assert!(
                di < 1e-3 && dth < 1e-6 && dw < 1e-3,
                "{m:?}: {di:e} {dth:e} {dw:e}"
            );
        }
        for (m, order) in [
            (IntegrationMethod::Exponential, 2.5),
            (IntegrationMethod::Extrapolated, 3.5),
        ] {
            let e: Vec<_> = [100e-6, 50e-6, 25e-6]
                .iter()
                .map(|&h| errors(&p, m, h, &reference))
                .collect();
            for w in e.windows(2) {
                let o = (w[0].2 / w[1].2).log2();
                eprintln!(
                    "salient {m:?}: speed error {:.2e} -> {:.2e}, order {o:.2}",
                    w[0].2, w[1].2
                );
                assert!(o > order, "{m:?}: order {o}, expected > {order}");
            }
        }
    }

    /// Locked rotor (J = 10¹² kg·m²), a 10 V step at 60° from α on θ_e = 0.3: the exponential
    /// method's electrical solution is exact at any sub-step (≤ 10⁻⁹ A against the
    /// reference, 1 µs to 100 µs), also without resistance (R_s = 0: the rotor-frame voltage in
    /// resonance).
    #[test]
    fn salient_exponential_is_exact_on_the_locked_rotor() {
        for r_s in [0.205, 0.0] {
            let p = PlantParams {
                j: 1e12,
                theta0: 0.3,
                r_s,
                omega0: 0.0,
                ..salient()
            };
            let u = AlphaBeta::new(0.5, 0.75f64.sqrt()) * 10.0;
            let mut s = [0.0, 0.0, 0.3, 0.0];
            let reference: Vec<_> = (0..50)
                .map(|_| {
                    reference_step(&p, &mut s, u, 0.0, 100e-6, 2000);
                    i_ab(&s)
                })
                .collect();
            for h_int in [1e-6, 1e-5, 1e-4] {
                let mut plant = Plant::new(PlantParams {
                    h_int,
                    method: IntegrationMethod::Exponential,
                    ..p
                })
                .unwrap();
                let mut e = 0.0f64;
                for r in &reference {
                    plant.step_ab(u, 0.0, 100e-6);
                    e = e.max((plant.state().i_ab - *r).norm());
                }
                eprintln!("locked, R_s {r_s}, {h_int:e} s: |di| {e:.2e} A");
                assert!(e < 1e-9, "R_s {r_s} h_int {h_int}: {e:e} A");
            }
        }
    }

    /// T_e = 1.5 p (ψ_f i_q + (L_d − L_q) i_d i_q) from the α-β current (Park transform
    /// written here): with i_d = −20 A, i_q = 30 A at θ_e = 0.4 the reluctance part is
    /// 1.5·4·(−0.1 mH)(−20)(30) = 0.36 N·m on top of 45 N·m; the same plant with L_q = L_d
    /// gives the magnet torque alone. Within 10⁻¹² relative.
    #[test]
    fn torque_has_the_reluctance_term() {
        let (id, iq, th) = (-20.0, 30.0, 0.4f64);
        let (sin, cos) = th.sin_cos();
        let i = AlphaBeta::new(cos * id - sin * iq, sin * id + cos * iq);
        for (p, want) in [
            (
                salient(),
                1.5 * 4.0 * (0.25 * iq + (0.1e-3 - 0.2e-3) * id * iq),
            ),
            (PlantParams::default(), 1.5 * 4.0 * 0.25 * iq),
        ] {
            let mut plant = Plant::new(PlantParams { theta0: th, ..p }).unwrap();
            let s = *plant.state();
            plant.set_state(super::PlantState { i_ab: i, ..s });
            let t = plant.torque();
            assert!((t - want).abs() < 1e-12 * want.abs(), "{t} vs {want}");
        }
        assert!((1.5 * 4.0 * (0.1e-3 - 0.2e-3) * id * iq - 0.36f64).abs() < 1e-12);
    }

    /// Energy balance over the V/f start with L_q = 2 L_d and friction, 1 µs steps (each
    /// method at 1 µs sub-steps): the electrical energy in, ∫ 1.5 u·i dt, equals the copper
    /// loss ∫ 1.5 R_s |i|² dt, the mechanical work ∫ T_e ω_m dt and the change of the
    /// magnetic energy 1.5 · ½ (L_d i_d² + L_q i_q²) (amplitude-invariant vectors: the power
    /// is 1.5 u·i), the integrals by the trapezoidal rule; and the mechanical work equals the
    /// change of the kinetic energy ½ J ω_m² plus ∫ (T_L + B ω_m) ω_m dt. Both within
    /// 10⁻⁶ of the energy in.
    #[test]
    fn energy_balance_with_a_salient_rotor() {
        let p = PlantParams {
            b: 1e-3,
            ..salient()
        };
        for method in METHODS {
            let mut plant = Plant::new(PlantParams { method, ..p }).unwrap();
            let h = 1e-6;
            let w_mag = |pl: &Plant| {
                let s = pl.state();
                let (sin, cos) = s.theta_e.sin_cos();
                let id = cos * s.i_ab.alpha + sin * s.i_ab.beta;
                let iq = -sin * s.i_ab.alpha + cos * s.i_ab.beta;
                0.75 * (p.l_d * id * id + p.l_q * iq * iq)
            };
            let (mut e_in, mut e_cu, mut e_mech, mut e_load) = (0.0, 0.0, 0.0, 0.0);
            let (wm0, wk0) = (w_mag(&plant), 0.5 * p.j * p.omega0 * p.omega0);
            for k in 0..40_000 {
                let (u, t_load) = vf_command(k as f64 * h, p.psi_f);
                let before = (*plant.state(), plant.torque());
                plant.step_ab(u, t_load, h);
                let after = (*plant.state(), plant.torque());
                let trap = |f: &dyn Fn(&super::PlantState, f64) -> f64| {
                    0.5 * h * (f(&before.0, before.1) + f(&after.0, after.1))
                };
                e_in += trap(&|s, _| 1.5 * (u.alpha * s.i_ab.alpha + u.beta * s.i_ab.beta));
                e_cu += trap(&|s, _| 1.5 * p.r_s * s.i_ab.norm().powi(2));
                e_mech += trap(&|s, t| t * s.omega_m);
                e_load += trap(&|s, _| (t_load + p.b * s.omega_m) * s.omega_m);
            }
            let s = plant.state();
            let d_mag = w_mag(&plant) - wm0;
            let d_kin = 0.5 * p.j * s.omega_m * s.omega_m - wk0;
            let r_el = (e_in - e_cu - e_mech - d_mag) / e_in;
            let r_mech = (e_mech - d_kin - e_load) / e_in;
            eprintln!(
                "{method:?}: in {e_in:.4} J, copper {e_cu:.4} J, mechanical {e_mech:.4} J, magnetic {d_mag:.4} J; residuals {r_el:.2e}, {r_mech:.2e}"
            );
            assert!(
                e_mech > 0.02 * e_in && d_mag.abs() > 1e-3 * e_in,
                "a weak test"
            );
            assert!(
                r_el.abs() < 1e-6 && r_mech.abs() < 1e-6,
                "{method:?}: {r_el:e} {r_mech:e}"
            );
        }
    }

    /// The matrix exponential against the closed form of a rotation (e^{[[0, x], [−x, 0]]})
    /// and of a diagonal: within 10⁻¹⁵.
    #[test]
    fn expm_is_exact_on_closed_forms() {
        let x = 2.7;
        let mut a = [[0.0; 5]; 5];
        a[2][3] = x;
        a[3][2] = -x;
        a[0][0] = -1.5;
        a[4][4] = 0.25;
        let e = expm(&a);
        let want = [
            (0, 0, (-1.5f64).exp()),
            (2, 2, x.cos()),
            (2, 3, x.sin()),
            (3, 2, -x.sin()),
            (3, 3, x.cos()),
            (4, 4, 0.25f64.exp()),
            (1, 1, 1.0),
            (0, 1, 0.0),
        ];
        for (i, j, w) in want {
            assert!(
                (e[i][j] - w).abs() < 1e-15,
                "e[{i}][{j}] = {} vs {w}",
                e[i][j]
            );
        }
    }
}
