//! Reference surface-mounted PMSM with mechanics (SPEC §4), in the conventions of SPEC §1.
//!
//! ```text
//! L_s di_αβ/dt = −R_s i_αβ + u_αβ − e,   e = ψ_f ω_e [−sin θ_e, cos θ_e]ᵀ
//! dθ_e/dt = p ω_m
//! J dω_m/dt = 1.5 p ψ_f i_q − T_L − B ω_m,   i_q = −sin θ_e i_α + cos θ_e i_β
//! ```
//!
//! Inputs are held constant over a call of [`Plant::step`] (zero-order hold); the interval is
//! divided into the smallest number of equal sub-steps no longer than `h_int` and integrated with
//! the classical fourth-order Runge–Kutta method.

use super::frames::{clarke, inv_clarke, wrap_2pi, AlphaBeta};
use super::params::ParamError;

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
    /// Longest internal integration step (s).
    pub h_int: f64,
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

/// The plant model.
#[derive(Clone, Debug)]
pub struct Plant {
    params: PlantParams,
    state: PlantState,
}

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
        })
    }

    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Replace the parameters; the state is kept.
    pub fn set_params(&mut self, params: PlantParams) -> Result<(), ParamError> {
        params.validate()?;
        self.params = params;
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
        self.torque_at(&self.state)
    }

    fn torque_at(&self, s: &PlantState) -> f64 {
        let (sin, cos) = s.theta_e.sin_cos();
        let i_q = -sin * s.i_ab.alpha + cos * s.i_ab.beta;
        1.5 * self.params.pole_pairs as f64 * self.params.psi_f * i_q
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
        let n = (h / self.params.h_int).ceil().max(1.0);
        let dt = h / n;
        for _ in 0..n as u64 {
            let s = self.state;
            let k1 = self.deriv(&s, u, t_load);
            let k2 = self.deriv(&Self::add(&s, &k1, 0.5 * dt), u, t_load);
            let k3 = self.deriv(&Self::add(&s, &k2, 0.5 * dt), u, t_load);
            let k4 = self.deriv(&Self::add(&s, &k3, dt), u, t_load);
            let w = dt / 6.0;
            self.state = PlantState {
                i_ab: s.i_ab + (k1.di + k2.di * 2.0 + k3.di * 2.0 + k4.di) * w,
                theta_e: s.theta_e
                    + (k1.dtheta + 2.0 * k2.dtheta + 2.0 * k3.dtheta + k4.dtheta) * w,
                omega_m: s.omega_m
                    + (k1.domega + 2.0 * k2.domega + 2.0 * k3.domega + k4.domega) * w,
            };
        }
        // Keep the angle bounded over long runs without changing sin/cos.
        if self.state.theta_e.abs() > 1e6 {
            self.state.theta_e = wrap_2pi(self.state.theta_e);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Locked rotor (huge inertia), DC voltage along the d axis: i → u/R with time constant L/R.
    #[test]
    fn locked_rotor_current_is_u_over_r() {
        let p = PlantParams {
            j: 1e12,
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
        assert!((i1 - expect).abs() < 1e-6 * expect, "{i1} vs {expect}");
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

    /// Energy balance under an accelerating rotating voltage, friction and load:
    /// ∫p_in dt = ∫(p_Cu + p_fric + p_load) dt + ΔE_kin + ΔE_mag. The test's own trapezoidal
    /// power quadrature is second order, so the residual must be small and shrink ≈4× when the
    /// step is halved (it is the quadrature's error, not an energy leak of the model).
    #[test]
    fn energy_balance() {
        let p = PlantParams {
            b: 1e-3,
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
        assert!(r1.abs() < 1e-5, "relative residual {r1}");
        assert!(
            r2.abs() < r1.abs() / 3.0,
            "residual does not converge: {r1} -> {r2}"
        );
    }

    /// Halving the internal step changes the 20 ms response by less than 1e-9 relative.
    #[test]
    fn converged_in_the_internal_step() {
        let run = |h_int: f64| {
            let mut pl = Plant::new(PlantParams {
                h_int,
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
        assert!((a.omega_m - b.omega_m).abs() < 1e-9 * a.omega_m.abs().max(1.0));
        assert!((a.i_ab - b.i_ab).norm() < 1e-7);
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
}
