//! SpmsmPlant: the reference plant (SPEC §4) as a model with one table of variables.

use super::var::{EnumType, Var, VarType};
use super::{Model, ModelInfo, StepError};
use crate::core::frames::AlphaBeta;
use crate::core::{IntegrationMethod, Plant, PlantMemo, PlantParams, PlantState};

pub static INTEGRATION_METHOD: EnumType = EnumType {
    name: "IntegrationMethod",
    description: "integration method of an internal sub-step",
    items: &[
        (
            "rk4",
            1,
            "classical fourth-order Runge-Kutta on currents, angle and speed",
        ),
        (
            "exponential",
            2,
            "exact electrical solution at a frozen (predicted mean) speed, third-order mechanical coupling",
        ),
    ],
};

/// The model behind the SpmsmPlant FMU.
#[derive(Clone, Debug)]
pub struct PlantModel {
    pub params: PlantParams,
    /// Phase voltages u_a, u_b, u_c (V), held over a step.
    pub u_abc: [f64; 3],
    /// Load torque (N·m), held over a step.
    pub load_torque: f64,
    pub plant: Plant,
}

impl Default for PlantModel {
    fn default() -> Self {
        let params = PlantParams::default();
        Self {
            params,
            u_abc: [0.0; 3],
            load_torque: 0.0,
            plant: Plant::new(params).expect("defaults are valid"),
        }
    }
}

macro_rules! param {
    ($vr:expr, $name:expr, $ty:expr, $var:ident, $unit:expr, $disp:expr, $min:expr, $max:expr,
     $desc:expr, $($field:ident)+) => {
        crate::var!(PlantModel, Parameter, $vr, $name, $ty, $var, $unit, $disp, $min, $max, $desc,
            |m| param!(@get m.params, $($field)+), |m, v| param!(@set m.params, v, $($field)+))
    };
    (@get $p:expr, pole_pairs) => { $p.pole_pairs as f64 };
    (@get $p:expr, method) => { $p.method as i32 as f64 };
    (@get $p:expr, $f:ident) => { $p.$f };
    (@set $p:expr, $v:ident, pole_pairs) => { $p.pole_pairs = $v as u32 };
    (@set $p:expr, $v:ident, method) => { $p.method = IntegrationMethod::from_value($v) };
    (@set $p:expr, $v:ident, $f:ident) => { $p.$f = $v };
}

macro_rules! output {
    ($vr:expr, $name:expr, $unit:expr, $disp:expr, $desc:expr, |$m:ident| $get:expr) => {
        crate::var!(
            PlantModel,
            Output,
            $vr,
            $name,
            VarType::Real,
            Continuous,
            $unit,
            $disp,
            None,
            None,
            $desc,
            |$m| $get
        )
    };
}

// Inputs: physical bounds far beyond any drive, small enough that the integration stays finite.
macro_rules! input {
    ($vr:expr, $name:expr, $unit:expr, $desc:expr, |$m:ident| $get:expr, |$n:ident, $v:ident| $set:expr) => {
        crate::var!(
            PlantModel,
            Input,
            $vr,
            $name,
            VarType::Real,
            Continuous,
            $unit,
            None,
            Some(-1e6),
            Some(1e6),
            $desc,
            |$m| $get,
            |$n, $v| $set
        )
    };
}

const REAL: VarType = VarType::Real;

/// The variables of SpmsmPlant, in value-reference order.
pub static VARS: &[Var<PlantModel>] = &[
    input!(
        1,
        "u_a",
        Some("V"),
        "phase voltage a (to star point), held over the step",
        |m| m.u_abc[0],
        |m, v| m.u_abc[0] = v
    ),
    input!(
        2,
        "u_b",
        Some("V"),
        "phase voltage b (to star point), held over the step",
        |m| m.u_abc[1],
        |m, v| m.u_abc[1] = v
    ),
    input!(
        3,
        "u_c",
        Some("V"),
        "phase voltage c (to star point), held over the step",
        |m| m.u_abc[2],
        |m, v| m.u_abc[2] = v
    ),
    input!(
        4,
        "load_torque",
        Some("N.m"),
        "load torque T_L opposing positive rotation",
        |m| m.load_torque,
        |m, v| m.load_torque = v
    ),
    output!(20, "i_a", Some("A"), None, "phase current a", |m| m
        .plant
        .i_abc()[0]),
    output!(21, "i_b", Some("A"), None, "phase current b", |m| m
        .plant
        .i_abc()[1]),
    output!(22, "i_c", Some("A"), None, "phase current c", |m| m
        .plant
        .i_abc()[2]),
    output!(
        23,
        "theta_e",
        Some("rad"),
        Some("deg"),
        "electrical rotor angle (d axis from alpha), wrapped to [0, 2pi)",
        |m| m.plant.theta_e()
    ),
    output!(
        24,
        "omega_m",
        Some("rad/s"),
        Some("rpm"),
        "mechanical rotor speed",
        |m| m.plant.state().omega_m
    ),
    output!(
        25,
        "torque",
        Some("N.m"),
        None,
        "electromagnetic torque 1.5*p*psi_f*i_q",
        |m| m.plant.torque()
    ),
    param!(
        100,
        "R_s",
        REAL,
        Tunable,
        Some("Ohm"),
        None,
        Some(0.0),
        Some(1e3),
        "stator resistance",
        r_s
    ),
    param!(
        101,
        "L_s",
        REAL,
        Tunable,
        Some("H"),
        None,
        Some(1e-9),
        Some(10.0),
        "stator inductance (surface magnets: L_d = L_q)",
        l_s
    ),
    param!(
        102,
        "psi_f",
        REAL,
        Tunable,
        Some("Wb"),
        None,
        Some(0.0),
        Some(100.0),
        "permanent-magnet flux linkage",
        psi_f
    ),
    param!(
        103,
        "pole_pairs",
        VarType::Integer,
        Fixed,
        None,
        None,
        Some(1.0),
        Some(100.0),
        "pole pairs",
        pole_pairs
    ),
    param!(
        104,
        "J",
        REAL,
        Tunable,
        Some("kg.m2"),
        None,
        Some(1e-12),
        Some(1e6),
        "rotor and load inertia",
        j
    ),
    param!(
        105,
        "B",
        REAL,
        Tunable,
        Some("N.m.s/rad"),
        None,
        Some(0.0),
        Some(1e3),
        "viscous friction coefficient",
        b
    ),
    param!(
        106,
        "theta0",
        REAL,
        Fixed,
        Some("rad"),
        Some("deg"),
        Some(-1e3),
        Some(1e3),
        "initial electrical angle",
        theta0
    ),
    param!(
        107,
        "omega0",
        REAL,
        Fixed,
        Some("rad/s"),
        Some("rpm"),
        Some(-1e5),
        Some(1e5),
        "initial mechanical speed",
        omega0
    ),
    param!(
        108,
        "integration_step",
        REAL,
        Tunable,
        Some("s"),
        Some("us"),
        Some(1e-9),
        Some(1e-3),
        "longest internal sub-step: each communication step is split into the fewest equal sub-steps no longer than this, each integrated by integration_method (rk4: error fourth order in it; exponential: currents exact at constant speed, error third order in it through the speed change)",
        h_int
    ),
    param!(
        109,
        "integration_method",
        VarType::Enumeration(&INTEGRATION_METHOD),
        Tunable,
        None,
        None,
        None,
        None,
        "integration method of a sub-step: rk4 or exponential (exact stator solution with the speed frozen at its predicted mean over the sub-step)",
        method
    ),
];

impl PlantModel {
    /// NaN/Inf inputs are refused before the state is touched.
    fn check_inputs(&self) -> Result<(), String> {
        let names = ["u_a", "u_b", "u_c", "load_torque"];
        let vals = [
            self.u_abc[0],
            self.u_abc[1],
            self.u_abc[2],
            self.load_torque,
        ];
        for (n, v) in names.iter().zip(vals) {
            if !v.is_finite() {
                return Err(format!(
                    "input {n} = {v} is not a finite number; the step was not taken"
                ));
            }
        }
        Ok(())
    }
}

impl Model for PlantModel {
    fn info() -> &'static ModelInfo {
        static INFO: ModelInfo = ModelInfo {
            model_identifier: "SpmsmPlant",
            model_name: "SpmsmPlant",
            description: "Surface-mounted PMSM with mechanics in the alpha-beta frame (amplitude-invariant Clarke), zero-order-hold voltages, exponential (exact-electrical) or RK4 integration",
            default_step: 1e-6,
            default_stop: 0.1,
            log_categories: crate::log_categories![],
        };
        &INFO
    }

    fn vars() -> &'static [Var<Self>] {
        VARS
    }

    fn initial_dependencies(output: &str) -> &'static [&'static str] {
        match output {
            "theta_e" => &["theta0"],
            "omega_m" => &["omega0"],
            _ => &[],
        }
    }

    fn validate(&self) -> Result<(), String> {
        self.params.validate().map_err(|e| e.to_string())
    }

    fn start(&mut self, _t_start: f64) -> Result<(), String> {
        self.plant = Plant::new(self.params).map_err(|e| e.to_string())?;
        Ok(())
    }

    fn apply_params(&mut self) -> Result<(), String> {
        self.plant
            .set_params(self.params)
            .map_err(|e| e.to_string())
    }

    fn time_resolution(&self) -> f64 {
        self.params.h_int
    }

    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), StepError> {
        self.check_inputs().map_err(StepError::Error)?;
        let (before, memo) = (*self.plant.state(), self.plant.memo());
        self.plant.step(self.u_abc, self.load_torque, h);
        let s = self.plant.state();
        if !(s.i_ab.is_finite() && s.theta_e.is_finite() && s.omega_m.is_finite()) {
            // back to the state before the step, the integrator's e^{jθ} memo included (it may
            // hold NaN now, and an FMU state with NaN would not deserialize)
            self.plant.set_state(before);
            self.plant.set_memo(memo);
            return Err(StepError::Terminate(
                "the plant state became non-finite (integration step too long for the inputs?)"
                    .into(),
            ));
        }
        Ok(())
    }

    fn save_state(&self, w: &mut Vec<u8>) {
        let s = self.plant.state();
        let m = self.plant.memo();
        for x in [s.i_ab.alpha, s.i_ab.beta, s.theta_e, s.omega_m] {
            w.extend_from_slice(&x.to_le_bytes());
        }
        w.extend_from_slice(&m.rotations.to_le_bytes());
        for x in [m.theta, m.cos, m.sin] {
            w.extend_from_slice(&x.to_le_bytes());
        }
    }

    fn load_state(&mut self, r: &mut super::state_io::Reader) -> Result<(), String> {
        let s = PlantState {
            i_ab: AlphaBeta::new(r.f64()?, r.f64()?),
            theta_e: r.f64()?,
            omega_m: r.f64()?,
        };
        let rotations = r.u32()?;
        let memo = PlantMemo {
            theta: r.f64()?,
            cos: r.f64()?,
            sin: r.f64()?,
            rotations,
        };
        self.plant = Plant::new(self.params).map_err(|e| e.to_string())?;
        self.plant.set_state(s);
        self.plant.set_memo(memo);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::state_io::Reader;

    /// A step that goes non-finite is refused and the plant is put back as it was, the
    /// integrator's e^{jθ} memo included: the FMU state saved afterwards deserializes (it did
    /// not when a NaN memo was left behind: found in review).
    #[test]
    fn failed_step_leaves_a_state_that_round_trips() {
        let mut m = PlantModel {
            params: PlantParams {
                j: 1e-12,
                l_s: 1e-9,
                b: 1e3,
                r_s: 1.0,
                h_int: 1e-5,
                ..Default::default()
            },
            ..Default::default()
        };
        m.start(0.0).unwrap();
        m.u_abc = [1e5, -1e5, 0.0];
        m.load_torque = 1e5;
        let mut refused = false;
        for k in 0..100 {
            if m.do_step(k as f64 * 1e-4, 1e-4).is_err() {
                refused = true;
                break;
            }
        }
        assert!(refused, "the extreme plant should go non-finite");
        let memo = m.plant.memo();
        assert!(memo.theta.is_finite() && memo.cos.is_finite() && memo.sin.is_finite());
        let mut w = Vec::new();
        m.save_state(&mut w);
        let mut back = PlantModel {
            params: m.params,
            ..Default::default()
        };
        back.load_state(&mut Reader::new(&w)).unwrap();
        assert_eq!(back.plant.state(), m.plant.state());
        assert_eq!(back.plant.memo(), memo);
    }
}
