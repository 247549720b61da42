//! SpmsmPlant: the reference plant (docs/design.md §4) as a model with one table of variables.

use super::var::{EnumType, Var, VarType};
use super::{Model, ModelInfo, StepError};
use crate::numeric::math::frames::AlphaBeta;
use crate::numeric::{
    Code, DiodeBridge, IntegrationMethod, InverterModel, InverterParams, InverterPlant, PlantMemo,
    PlantParams, PlantState, PwmState, Rng, SensorParams,
};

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
        (
            "extrapolated",
            3,
            "an exponential step of the sub-step and two of its halves, Richardson-extrapolated: fourth order",
        ),
        (
            "coupled",
            4,
            "the exponential step with the speed change within it coupled to second order: fourth order at one step's cost, one sub-step per 100 us controller sample",
        ),
    ],
};

pub static INVERTER_MODEL: EnumType = EnumType {
    name: "InverterModel",
    description: "how the inverter is modelled",
    items: &[
        (
            "averaged",
            1,
            "the phase voltages u_a, u_b, u_c are applied as given (the PWM-period average)",
        ),
        (
            "switched",
            2,
            "the duty cycles duty_a..c on a centre-aligned carrier at inverter.f_pwm switch the legs between the DC rails; blanking time and device drop; exact integration between switching instants",
        ),
        (
            "textbook",
            3,
            "the textbook average with blanking: each leg applies duty*u_dc - sgn(i)*u_dc*inverter.dead_time*inverter.f_pwm over the step, the sign that of the phase current at the step's start (no ripple, no device drop)",
        ),
    ],
};

/// The model behind the SpmsmPlant FMU.
#[derive(Clone, Debug)]
pub struct PlantModel {
    pub params: PlantParams,
    pub inverter: InverterParams,
    pub sensor: SensorParams,
    /// Phase voltages u_a, u_b, u_c (V), held over a step (averaged inverter).
    pub u_abc: [f64; 3],
    /// Duty cycles (1), latched at each carrier period start (switched inverter).
    pub duty: [f64; 3],
    /// Load torque (N·m), held over a step.
    pub load_torque: f64,
    /// Gates enabled (false: all six switches open, the currents only through the diodes).
    pub pwm_enable: bool,
    /// Plant, inverter and sensors, built from the parameters by [`Model::start`]. Change it
    /// only through the model's methods: they refresh `out`.
    pub sys: InverterPlant,
    /// The outputs a master reads every step, as of the current `sys` (see [`PlantOutputs`]).
    pub out: PlantOutputs,
}

/// The per-step outputs kept as plain values, so that fmi2GetReal reads them without a call:
/// refreshed wherever the plant's state changes (a step, the start, a restored FMU state).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantOutputs {
    /// The measured phase currents (A).
    pub i_meas: [f64; 3],
    /// θ_e wrapped to [0, 2π) (rad).
    pub theta_e: f64,
    /// ω_m (rad/s).
    pub omega_m: f64,
}

impl PlantOutputs {
    fn of(sys: &InverterPlant) -> Self {
        Self {
            i_meas: sys.i_meas(),
            theta_e: sys.plant.theta_e(),
            omega_m: sys.plant.state().omega_m,
        }
    }
}

impl Default for PlantModel {
    fn default() -> Self {
        let (params, inverter, sensor) = Default::default();
        let sys = InverterPlant::new(params, inverter, sensor).expect("defaults are valid");
        Self {
            params,
            inverter,
            sensor,
            u_abc: [0.0; 3],
            duty: [0.5; 3],
            load_torque: 0.0,
            pwm_enable: true,
            out: PlantOutputs::of(&sys),
            sys,
        }
    }
}

/// The variant of an Enumeration parameter's value (`fallback` for a value that is no code:
/// the table's range check refuses those before a value reaches the model, from fmi2Set* and
/// from a serialised state alike).
fn decode<E: Code>(v: f64, fallback: E) -> E {
    E::from_code(v as i32).unwrap_or(fallback)
}

macro_rules! param {
    ($vr:expr, $name:expr, $ty:expr, $var:ident, $unit:expr, $disp:expr, $min:expr, $max:expr,
     $desc:expr, $group:ident . $($field:ident)+) => {
        crate::var!(PlantModel, Parameter, $vr, $name, $ty, $var, $unit, $disp, $min, $max, $desc,
            |m| param!(@get m.$group, $($field)+), |m, v| param!(@set m.$group, v, $($field)+))
    };
    (@get $p:expr, pole_pairs) => { $p.pole_pairs as f64 };
    (@get $p:expr, method) => { $p.method.code() as f64 };
    (@get $p:expr, model) => { $p.model.code() as f64 };
    (@get $p:expr, seed) => { $p.seed as f64 };
    (@get $p:expr, offset_a) => { $p.offset_abc[0] };
    (@get $p:expr, offset_b) => { $p.offset_abc[1] };
    (@get $p:expr, offset_c) => { $p.offset_abc[2] };
    (@get $p:expr, gain_a) => { $p.gain_abc[0] };
    (@get $p:expr, gain_b) => { $p.gain_abc[1] };
    (@get $p:expr, gain_c) => { $p.gain_abc[2] };
    (@get $p:expr, $f:ident) => { $p.$f };
    (@set $p:expr, $v:ident, pole_pairs) => { $p.pole_pairs = $v as u32 };
    (@set $p:expr, $v:ident, method) => { $p.method = decode($v, IntegrationMethod::Exponential) };
    (@set $p:expr, $v:ident, model) => { $p.model = decode($v, InverterModel::Averaged) };
    (@set $p:expr, $v:ident, seed) => { $p.seed = $v as i32 };
    (@set $p:expr, $v:ident, offset_a) => { $p.offset_abc[0] = $v };
    (@set $p:expr, $v:ident, offset_b) => { $p.offset_abc[1] = $v };
    (@set $p:expr, $v:ident, offset_c) => { $p.offset_abc[2] = $v };
    (@set $p:expr, $v:ident, gain_a) => { $p.gain_abc[0] = $v };
    (@set $p:expr, $v:ident, gain_b) => { $p.gain_abc[1] = $v };
    (@set $p:expr, $v:ident, gain_c) => { $p.gain_abc[2] = $v };
    (@set $p:expr, $v:ident, $f:ident) => { $p.$f = $v };
}

macro_rules! output {
    // an output kept in the per-step record: its field, for the per-sample fmi2GetReal
    ($vr:expr, $name:expr, $unit:expr, $disp:expr, $desc:expr,
     |$m:ident| $m2:ident . out . $f:ident $([$i:literal])?) => {
        output!(@row $vr, $name, $unit, $disp, $desc, |$m| $m2.out.$f $([$i])?;
            Some(crate::f64_field!(PlantModel, out.$f $([$i])?)))
    };
    ($vr:expr, $name:expr, $unit:expr, $disp:expr, $desc:expr, |$m:ident| $get:expr) => {
        output!(@row $vr, $name, $unit, $disp, $desc, |$m| $get; None)
    };
    (@row $vr:expr, $name:expr, $unit:expr, $disp:expr, $desc:expr, |$m:ident| $get:expr;
     $field:expr) => {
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
            |$m| $get;
            $field
        )
    };
}

// Inputs: physical bounds far beyond any drive, small enough that the integration stays finite
// (duty cycles: [0, 1]).
macro_rules! input {
    // each input is a plain f64 of the model: its field, for the per-sample fmi2SetReal
    ($vr:expr, $name:expr, $unit:expr, $desc:expr,
     |$m:ident| $m2:ident . $f:ident $([$i:literal])?, |$n:ident, $v:ident| $n2:ident . $g:ident $([$j:literal])? = $v2:ident) => {
        input!($vr, $name, $unit, -1e6, 1e6, $desc,
            |$m| $m2.$f $([$i])?, |$n, $v| $n2.$g $([$j])? = $v2)
    };
    ($vr:expr, $name:expr, $unit:expr, $min:expr, $max:expr, $desc:expr,
     |$m:ident| $m2:ident . $f:ident $([$i:literal])?, |$n:ident, $v:ident| $n2:ident . $g:ident $([$j:literal])? = $v2:ident) => {
        crate::var!(
            PlantModel,
            Input,
            $vr,
            $name,
            VarType::Real,
            Continuous,
            $unit,
            None,
            Some($min),
            Some($max),
            $desc,
            |$m| $m2.$f $([$i])?,
            |$n, $v| $n2.$g $([$j])? = $v2;
            Some(crate::f64_field!(PlantModel, $f $([$i])?))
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
    input!(
        5,
        "duty_a",
        Some("1"),
        0.0,
        1.0,
        "gate duty cycle of leg a (switched inverter; latched at each carrier period start)",
        |m| m.duty[0],
        |m, v| m.duty[0] = v
    ),
    input!(
        6,
        "duty_b",
        Some("1"),
        0.0,
        1.0,
        "gate duty cycle of leg b (switched inverter; latched at each carrier period start)",
        |m| m.duty[1],
        |m, v| m.duty[1] = v
    ),
    input!(
        7,
        "duty_c",
        Some("1"),
        0.0,
        1.0,
        "gate duty cycle of leg c (switched inverter; latched at each carrier period start)",
        |m| m.duty[2],
        |m, v| m.duty[2] = v
    ),
    crate::var!(
        PlantModel,
        Input,
        8,
        "pwm_enable",
        VarType::Boolean,
        Discrete,
        None,
        None,
        None,
        None,
        "gates enabled (every inverter model); false opens all six switches: the commands are ignored and the phase currents flow only through the free-wheeling diodes into the DC link (none while the line-to-line back-EMF stays below inverter.u_dc + 2*inverter.v_drop, six-pulse rectification with its braking torque above it); the rotor coasts otherwise",
        |m| m.pwm_enable as u8 as f64,
        |m, v| m.pwm_enable = v != 0.0
    ),
    output!(
        20,
        "i_a",
        Some("A"),
        None,
        "measured phase current a: (1 + sensor.gain_a) * true + sensor.offset + sensor.offset_a + noise, quantised to sensor.lsb; sampled at the carrier peak (switched) or the step end (averaged)",
        |m| m.out.i_meas[0]
    ),
    output!(
        21,
        "i_b",
        Some("A"),
        None,
        "measured phase current b (as i_a)",
        |m| m.out.i_meas[1]
    ),
    output!(
        22,
        "i_c",
        Some("A"),
        None,
        "measured phase current c (as i_a)",
        |m| m.out.i_meas[2]
    ),
    output!(
        23,
        "theta_e",
        Some("rad"),
        Some("deg"),
        "electrical rotor angle (d axis from alpha), wrapped to [0, 2pi)",
        |m| m.out.theta_e
    ),
    output!(
        24,
        "omega_m",
        Some("rad/s"),
        Some("rpm"),
        "mechanical rotor speed",
        |m| m.out.omega_m
    ),
    output!(
        25,
        "torque",
        Some("N.m"),
        None,
        "electromagnetic torque 1.5*p*(psi_f*i_q + (L_d - L_q)*i_d*i_q)",
        |m| m.sys.plant.torque()
    ),
    output!(
        26,
        "i_a_true",
        Some("A"),
        None,
        "true phase current a at the end of the step (unmeasured, for metrics)",
        |m| m.sys.i_true()[0]
    ),
    output!(
        27,
        "i_b_true",
        Some("A"),
        None,
        "true phase current b at the end of the step",
        |m| m.sys.i_true()[1]
    ),
    output!(
        28,
        "i_c_true",
        Some("A"),
        None,
        "true phase current c at the end of the step",
        |m| m.sys.i_true()[2]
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
        params.r_s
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
        "stator inductance: sets L_d = L_q (surface magnets) where L_d or L_q is 0",
        params.l_s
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
        params.psi_f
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
        params.pole_pairs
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
        params.j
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
        params.b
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
        params.theta0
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
        params.omega0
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
        params.h_int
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
        "integration method of a sub-step: rk4, exponential (exact stator solution with the speed frozen at its predicted mean over the sub-step), extrapolated (exponential over the sub-step and over its two halves, Richardson-extrapolated) or coupled (exponential with the speed change within the sub-step to second order)",
        params.method
    ),
    param!(
        110,
        "inverter.model",
        VarType::Enumeration(&INVERTER_MODEL),
        Fixed,
        None,
        None,
        None,
        None,
        "averaged: u_a, u_b, u_c applied as given; switched: duty_a..c on a centre-aligned carrier, switch states integrated exactly between switching instants",
        inverter.model
    ),
    param!(
        111,
        "inverter.u_dc",
        REAL,
        Tunable,
        Some("V"),
        None,
        Some(0.0),
        Some(1e5),
        "DC-link voltage of the switched inverter",
        inverter.u_dc
    ),
    param!(
        112,
        "inverter.f_pwm",
        REAL,
        Fixed,
        Some("Hz"),
        Some("kHz"),
        Some(1.0),
        Some(1e7),
        "carrier frequency of the switched inverter; its period should equal the controller's sample time and the communication step",
        inverter.f_pwm
    ),
    param!(
        113,
        "inverter.dead_time",
        REAL,
        Tunable,
        Some("s"),
        Some("us"),
        Some(0.0),
        Some(0.5),
        "blanking time after every gate edge (both switches off, the leg voltage set by the sign of the phase current); must be shorter than half the carrier period",
        inverter.dead_time
    ),
    param!(
        114,
        "inverter.v_drop",
        REAL,
        Tunable,
        Some("V"),
        None,
        Some(0.0),
        Some(1e3),
        "forward drop of a conducting switch or diode: the leg voltage loses v_drop*sgn(i)",
        inverter.v_drop
    ),
    param!(
        115,
        "sensor.noise_rms",
        REAL,
        Tunable,
        Some("A"),
        None,
        Some(0.0),
        Some(1e6),
        "RMS of the Gaussian noise added to each measured phase current (independent per phase and sample)",
        sensor.noise_rms
    ),
    param!(
        116,
        "sensor.lsb",
        REAL,
        Tunable,
        Some("A"),
        None,
        Some(0.0),
        Some(1e6),
        "quantisation step of the measured currents (round to the nearest multiple); 0 = none",
        sensor.lsb
    ),
    param!(
        117,
        "sensor.offset",
        REAL,
        Tunable,
        Some("A"),
        None,
        Some(-1e6),
        Some(1e6),
        "offset added to each measured phase current, the same on all three (a common-mode error the controller's Clarke transform cancels; sensor.offset_a..c are per phase)",
        sensor.offset
    ),
    param!(
        118,
        "sensor.seed",
        VarType::Integer,
        Fixed,
        None,
        None,
        None,
        None,
        "seed of the sensor-noise generator (xoshiro256++ seeded by splitmix64): the same seed gives the same run bit for bit",
        sensor.seed
    ),
    param!(
        119,
        "sensor.offset_a",
        REAL,
        Tunable,
        Some("A"),
        None,
        Some(-1e6),
        Some(1e6),
        "offset of phase a's current sensor, added to sensor.offset (a shunt amplifier's input offset: different on each phase)",
        sensor.offset_a
    ),
    param!(
        120,
        "sensor.offset_b",
        REAL,
        Tunable,
        Some("A"),
        None,
        Some(-1e6),
        Some(1e6),
        "offset of phase b's current sensor, added to sensor.offset (a shunt amplifier's input offset: different on each phase)",
        sensor.offset_b
    ),
    param!(
        121,
        "sensor.offset_c",
        REAL,
        Tunable,
        Some("A"),
        None,
        Some(-1e6),
        Some(1e6),
        "offset of phase c's current sensor, added to sensor.offset (a shunt amplifier's input offset: different on each phase)",
        sensor.offset_c
    ),
    param!(
        122,
        "sensor.gain_a",
        REAL,
        Tunable,
        Some("1"),
        None,
        Some(-0.5),
        Some(0.5),
        "relative gain error of phase a's current sensor: it reads (1 + sensor.gain_a) times the current (0.01 = 1 % high)",
        sensor.gain_a
    ),
    param!(
        123,
        "sensor.gain_b",
        REAL,
        Tunable,
        Some("1"),
        None,
        Some(-0.5),
        Some(0.5),
        "relative gain error of phase b's current sensor: it reads (1 + sensor.gain_b) times the current (0.01 = 1 % high)",
        sensor.gain_b
    ),
    param!(
        124,
        "sensor.gain_c",
        REAL,
        Tunable,
        Some("1"),
        None,
        Some(-0.5),
        Some(0.5),
        "relative gain error of phase c's current sensor: it reads (1 + sensor.gain_c) times the current (0.01 = 1 % high)",
        sensor.gain_c
    ),
    param!(
        125,
        "L_d",
        REAL,
        Tunable,
        Some("H"),
        None,
        Some(0.0),
        Some(10.0),
        "d-axis inductance (interior magnets); 0: L_s. Given (> 0), it wins over L_s",
        params.l_d
    ),
    param!(
        126,
        "L_q",
        REAL,
        Tunable,
        Some("H"),
        None,
        Some(0.0),
        Some(10.0),
        "q-axis inductance (interior magnets); 0: L_s. Given (> 0), it wins over L_s",
        params.l_q
    ),
];

impl PlantModel {
    /// NaN/Inf inputs are refused before the state is touched.
    fn check_inputs(&self) -> Result<(), String> {
        // one branch for the common case (a sum is finite only if every term is)
        let [a, b, c] = self.u_abc;
        let [x, y, z] = self.duty;
        if (a + b + c + self.load_torque + x + y + z).is_finite() {
            return Ok(());
        }
        self.name_bad_input()
    }

    /// The input that is not finite, named (out of line).
    #[cold]
    #[inline(never)]
    fn name_bad_input(&self) -> Result<(), String> {
        let names = [
            "u_a",
            "u_b",
            "u_c",
            "load_torque",
            "duty_a",
            "duty_b",
            "duty_c",
        ];
        let vals = [
            self.u_abc[0],
            self.u_abc[1],
            self.u_abc[2],
            self.load_torque,
            self.duty[0],
            self.duty[1],
            self.duty[2],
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

    /// The plant, inverter and sensors for the current parameters, at the initial state.
    fn build(&self) -> Result<InverterPlant, String> {
        InverterPlant::new(self.params, self.inverter, self.sensor).map_err(|e| e.to_string())
    }
}

impl Model for PlantModel {
    fn info() -> &'static ModelInfo {
        static INFO: ModelInfo = ModelInfo {
            model_identifier: "SpmsmPlant",
            model_name: "SpmsmPlant",
            description: "Surface-mounted PMSM with mechanics in the alpha-beta frame (amplitude-invariant Clarke), zero-order-hold voltages or a switched PWM inverter with blanking time, current sensors with offset, noise and quantisation; exponential (exact-electrical) or RK4 integration",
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
            "i_a" | "i_b" | "i_c" => &[
                "sensor.noise_rms",
                "sensor.lsb",
                "sensor.offset",
                "sensor.seed",
                "sensor.offset_a",
                "sensor.offset_b",
                "sensor.offset_c",
                "sensor.gain_a",
                "sensor.gain_b",
                "sensor.gain_c",
            ],
            _ => &[],
        }
    }

    fn validate(&self) -> Result<(), String> {
        self.params.validate().map_err(|e| e.to_string())?;
        self.inverter.validate().map_err(|e| e.to_string())?;
        self.sensor.validate().map_err(|e| e.to_string())
    }

    fn start(&mut self, _t_start: f64) -> Result<(), String> {
        self.sys = self.build()?;
        self.sys.set_pwm_enable(self.pwm_enable);
        self.out = PlantOutputs::of(&self.sys);
        Ok(())
    }

    fn apply_params(&mut self) -> Result<(), String> {
        self.validate()?;
        let e = |e: crate::numeric::ParamError| e.to_string();
        self.sys.plant.set_params(self.params).map_err(e)?;
        self.sys.inverter.set_params(self.inverter).map_err(e)?;
        self.sys.sensor.set_params(self.sensor).map_err(e)
    }

    fn time_resolution(&self) -> f64 {
        self.params.h_int
    }

    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), StepError> {
        self.check_inputs().map_err(StepError::Error)?;
        let sys = &mut self.sys;
        sys.set_pwm_enable(self.pwm_enable);
        let before = (
            *sys.plant.state(),
            sys.plant.memo(),
            *sys.inverter.state(),
            *sys.sensor.rng(),
            sys.i_meas(),
            sys.bridge,
        );
        sys.step(self.u_abc, self.duty, self.load_torque, h);
        let s = sys.plant.state();
        if !(s.i_ab.is_finite()
            && s.theta_e.is_finite()
            && s.omega_m.is_finite()
            && sys.i_meas().iter().all(|x| x.is_finite()))
        {
            // back to the state before the step, the integrator's e^{jθ} memo included (it may
            // hold NaN now, and an FMU state with NaN would not deserialize)
            sys.plant.set_state(before.0);
            sys.plant.set_memo(before.1);
            sys.inverter.set_state(before.2);
            sys.sensor.set_rng(before.3);
            sys.set_i_meas(before.4);
            sys.bridge = before.5;
            self.out = PlantOutputs::of(sys);
            return Err(StepError::Terminate(
                "the plant state became non-finite (integration step too long for the inputs?)"
                    .into(),
            ));
        }
        self.out = PlantOutputs::of(sys);
        Ok(())
    }

    /// Layout (format version 6): i_α, i_β, θ_e, ω_m (f64); the integrator memo: rotations
    /// (u32), θ, cos, sin (f64); the carrier: whole periods (u64); the noise generator (4 × u64);
    /// the gate levels at the end of the previous period (u32, bit x = leg x); the leg states of
    /// the gates-off diode bridge (u32, `DiodeBridge::code`: 0 unresolved, else 1 + Σ_x c_x 3^x
    /// with c = 0 blocked, 1 lower, 2 upper diode); the time into the period, the latched duty
    /// cycles (3), the carried blanking (3) and the last current sample (3) (f64).
    fn save_state(&self, w: &mut Vec<u8>) {
        let sys = &self.sys;
        let s = sys.plant.state();
        let m = sys.plant.memo();
        for x in [s.i_ab.alpha, s.i_ab.beta, s.theta_e, s.omega_m] {
            w.extend_from_slice(&x.to_le_bytes());
        }
        w.extend_from_slice(&m.rotations.to_le_bytes());
        for x in [m.theta, m.cos, m.sin] {
            w.extend_from_slice(&x.to_le_bytes());
        }
        let pwm = sys.inverter.state();
        w.extend_from_slice(&pwm.periods.to_le_bytes());
        for x in sys.sensor.rng().s {
            w.extend_from_slice(&x.to_le_bytes());
        }
        let gates = (0..3).fold(0u32, |b, x| b | (pwm.gate_prev[x] as u32) << x);
        w.extend_from_slice(&gates.to_le_bytes());
        w.extend_from_slice(&sys.bridge.code().to_le_bytes());
        w.extend_from_slice(&pwm.tau.to_le_bytes());
        for x in pwm.duty.iter().chain(&pwm.spill).chain(&sys.i_meas()) {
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
        let periods = r.u64()?;
        let rng = Rng {
            s: [r.u64()?, r.u64()?, r.u64()?, r.u64()?],
        };
        if !rng.is_valid() {
            return Err("serialized state: the sensor-noise generator state is all zero".into());
        }
        let gates = r.u32()?;
        if gates > 7 {
            return Err(format!(
                "serialized state: gate levels {gates} are not three bits"
            ));
        }
        let code = r.u32()?;
        let bridge = DiodeBridge::from_code(code).ok_or_else(|| {
            format!("serialized state: diode states {code} are not three legs' (0..=27)")
        })?;
        let tau = r.f64()?;
        let mut f3 = || -> Result<[f64; 3], String> { Ok([r.f64()?, r.f64()?, r.f64()?]) };
        let (duty, spill, i_meas) = (f3()?, f3()?, f3()?);
        let period = self.inverter.period();
        if !(0.0..period).contains(&tau)
            || duty.iter().any(|d| !(0.0..=1.0).contains(d))
            || spill.iter().any(|x| !(0.0..period).contains(x))
        {
            return Err(format!(
                "serialized state: the carrier state (time into the period {tau} s, duty cycles {duty:?}, blanking {spill:?} s) does not fit the carrier period {period} s"
            ));
        }
        let mut sys = self.build()?;
        sys.set_pwm_enable(self.pwm_enable);
        sys.bridge = bridge;
        sys.plant.set_state(s);
        sys.plant.set_memo(memo);
        sys.inverter.set_state(PwmState {
            periods,
            tau,
            duty,
            spill,
            gate_prev: [gates & 1 != 0, gates & 2 != 0, gates & 4 != 0],
        });
        sys.sensor.set_rng(rng);
        sys.set_i_meas(i_meas);
        self.out = PlantOutputs::of(&sys);
        self.sys = sys;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::state_io::Reader;
    use crate::model::Causality;

    /// Each Enumeration type of the table lists exactly the codes of its enum, in order, and
    /// the table's decoder maps every item to its variant (an unknown code to the default: the
    /// range check refuses it before it gets there).
    #[test]
    fn enumeration_items_are_the_codes() {
        fn same<E: Code + core::fmt::Debug + PartialEq>(t: &EnumType, fallback: E) {
            let items: Vec<i32> = t.items.iter().map(|i| i.1).collect();
            let codes: Vec<i32> = E::ALL.iter().map(|e| e.code()).collect();
            assert_eq!(items, codes, "{}", t.name);
            for &e in E::ALL {
                assert_eq!(decode(e.code() as f64, fallback), e);
            }
            assert_eq!(decode(0.0, fallback), fallback);
            assert_eq!(decode(99.0, fallback), fallback);
        }
        same(&INTEGRATION_METHOD, IntegrationMethod::Exponential);
        same(&INVERTER_MODEL, InverterModel::Averaged);
        for name in ["integration_method", "inverter.model"] {
            let v = VARS.iter().find(|v| v.name == name).unwrap();
            assert!(v.check_value(0.0).is_err() && v.check_value(5.0).is_err());
        }
    }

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
        let memo = m.sys.plant.memo();
        assert!(memo.theta.is_finite() && memo.cos.is_finite() && memo.sin.is_finite());
        let mut w = Vec::new();
        m.save_state(&mut w);
        let mut back = PlantModel {
            params: m.params,
            ..Default::default()
        };
        back.load_state(&mut Reader::new(&w)).unwrap();
        assert_eq!(back.sys.plant.state(), m.sys.plant.state());
        assert_eq!(back.sys.plant.memo(), memo);
        // the per-step outputs follow the state back, and the restored state
        assert_eq!(m.out, PlantOutputs::of(&m.sys));
        assert_eq!(back.out, PlantOutputs::of(&back.sys));
    }

    /// The per-step output record is the plant's state at every point a master can read it: at
    /// the start, after each step (switched inverter with noise, the angle past several turns),
    /// after a restored FMU state and after a parameter change.
    #[test]
    fn output_record_follows_the_state() {
        let mut m = switched_noisy();
        assert_eq!(m.out, PlantOutputs::of(&m.sys));
        m.params.theta0 = 25.0; // several turns: the wrapped output differs from the state
        m.start(0.0).unwrap();
        assert_eq!(m.out, PlantOutputs::of(&m.sys));
        m.duty = [0.9, 0.1, 0.5];
        let mut saved = Vec::new();
        for k in 0..2000 {
            m.do_step(k as f64 * 1e-4, 1e-4).unwrap();
            assert_eq!(m.out, PlantOutputs::of(&m.sys), "step {k}");
            if k == 1000 {
                m.save_state(&mut saved);
            }
        }
        let theta = m.sys.plant.state().theta_e;
        assert!(theta > 20.0, "the rotor should have turned: {theta}");
        assert!((0.0..std::f64::consts::TAU).contains(&m.out.theta_e));
        let before = m.out;
        m.load_state(&mut Reader::new(&saved)).unwrap();
        assert_eq!(m.out, PlantOutputs::of(&m.sys));
        assert_ne!(m.out, before);
        m.params.r_s *= 1.5;
        m.apply_params().unwrap();
        assert_eq!(m.out, PlantOutputs::of(&m.sys));
    }

    fn switched_noisy() -> PlantModel {
        let mut m = PlantModel::default();
        crate::model::set_by_name(
            &mut m,
            &[
                ("inverter.model", 2.0),
                ("inverter.dead_time", 1e-6),
                ("inverter.v_drop", 0.8),
                ("sensor.noise_rms", 0.1),
                ("sensor.lsb", 0.1),
                ("sensor.offset", 0.05),
                ("sensor.seed", 42.0),
                ("integration_step", 10e-6),
            ],
        )
        .unwrap();
        m.start(0.0).unwrap();
        m
    }

    /// Real outputs after each of `n` steps of 100 µs with turning duty cycles, as bits.
    fn run(m: &mut PlantModel, k0: usize, n: usize) -> Vec<u64> {
        let mut out = Vec::new();
        for k in k0..k0 + n {
            let th = 0.02 * k as f64;
            m.duty = [0.0, 1.0, 2.0]
                .map(|x: f64| 0.5 + 0.1 * (th - x * 2.0 * std::f64::consts::PI / 3.0).cos());
            m.load_torque = 0.1;
            m.do_step(k as f64 * 1e-4, 1e-4).unwrap();
            for v in VARS.iter().filter(|v| v.causality == Causality::Output) {
                out.push((v.get)(m).to_bits());
            }
        }
        out
    }

    /// The §4b interface: names, kinds, types and defaults of the switched inverter and the
    /// sensors.
    #[test]
    fn switched_inverter_and_sensor_interface() {
        let m = PlantModel::default();
        let var = |n: &str| crate::model::var_by_name::<PlantModel>(n).unwrap();
        for n in ["duty_a", "duty_b", "duty_c"] {
            assert_eq!(var(n).causality, Causality::Input);
            assert_eq!((var(n).get)(&m), 0.5);
        }
        let e = var("inverter.model");
        assert_eq!(e.ty, VarType::Enumeration(&INVERTER_MODEL));
        assert_eq!(INVERTER_MODEL.value_of("averaged"), Some(1));
        assert_eq!(INVERTER_MODEL.value_of("switched"), Some(2));
        assert_eq!((e.get)(&m), 1.0);
        for (n, v) in [
            ("inverter.u_dc", 300.0),
            ("inverter.f_pwm", 10e3),
            ("inverter.dead_time", 0.0),
            ("inverter.v_drop", 0.0),
            ("sensor.noise_rms", 0.0),
            ("sensor.lsb", 0.0),
            ("sensor.offset", 0.0),
            ("sensor.seed", 0.0),
        ] {
            assert_eq!(var(n).causality, Causality::Parameter, "{n}");
            assert_eq!((var(n).get)(&m), v, "{n}");
        }
        for n in ["i_a_true", "i_b_true", "i_c_true"] {
            assert_eq!(var(n).causality, Causality::Output);
        }
    }

    /// The averaged default: i_a..c are the true currents, bit for bit.
    #[test]
    fn averaged_default_measures_the_true_currents() {
        let mut m = PlantModel::default();
        m.start(0.0).unwrap();
        m.u_abc = [3.0, -1.0, -2.0];
        for k in 0..100 {
            m.do_step(k as f64 * 1e-6, 1e-6).unwrap();
            assert_eq!(m.sys.i_meas(), m.sys.plant.i_abc());
        }
    }

    /// An FMU state saved in the middle of a switched, noisy run and loaded into a fresh model
    /// continues the run bit for bit (carrier, blanking carried over, generator, last sample).
    #[test]
    fn switched_noisy_state_round_trips_bit_for_bit() {
        let mut m = switched_noisy();
        run(&mut m, 0, 37);
        let mut w = Vec::new();
        m.save_state(&mut w);
        let tail = run(&mut m, 37, 60);
        let mut back = switched_noisy();
        back.load_state(&mut Reader::new(&w)).unwrap();
        assert_eq!(run(&mut back, 37, 60), tail);
        // and a whole run is reproducible from the seed
        let mut a = switched_noisy();
        let mut b = switched_noisy();
        assert_eq!(run(&mut a, 0, 50), run(&mut b, 0, 50));
    }

    /// With the gates off in mid-rectification (√3 ψ_f ω_e = 520 V above the 300 V bus) the
    /// state, diode states included, round-trips bit for bit, in the switched and the averaged
    /// model; the input pwm_enable travels with the settable variables (table), the diode states
    /// in the model's state (a state saved there and loaded into a model whose input is true
    /// runs with the gates on).
    #[test]
    fn gates_off_state_round_trips_bit_for_bit() {
        for model in [2.0, 1.0] {
            let make = || {
                let mut m = PlantModel::default();
                crate::model::set_by_name(
                    &mut m,
                    &[
                        ("inverter.model", model),
                        ("inverter.v_drop", 0.8),
                        ("omega0", 300.0),
                        ("J", 0.01),
                    ],
                )
                .unwrap();
                m.start(0.0).unwrap();
                m
            };
            let mut m = make();
            run(&mut m, 0, 10);
            m.pwm_enable = false;
            run(&mut m, 10, 3);
            assert!(m.sys.bridge.diodes().is_some());
            assert!(m.sys.i_true().iter().any(|&i| i != 0.0), "rectifying");
            let mut w = Vec::new();
            m.save_state(&mut w);
            let tail = run(&mut m, 13, 20);
            let mut back = make();
            back.pwm_enable = false;
            back.load_state(&mut Reader::new(&w)).unwrap();
            assert_eq!(back.sys.bridge, {
                let mut again = make();
                again.pwm_enable = false;
                again.load_state(&mut Reader::new(&w)).unwrap();
                again.sys.bridge
            });
            assert_eq!(run(&mut back, 13, 20), tail);
            // the same state with the input true: the gates are on again
            let mut on = make();
            on.load_state(&mut Reader::new(&w)).unwrap();
            assert!(on.sys.pwm_enable());
            assert_ne!(run(&mut on, 13, 20), tail);
        }
    }

    /// Corrupt carrier or generator fields are refused.
    #[test]
    fn corrupt_carrier_state_is_refused() {
        let mut m = switched_noisy();
        run(&mut m, 0, 3);
        let mut w = Vec::new();
        m.save_state(&mut w);
        assert_eq!(w.len(), 188);
        let load = |w: &[u8]| switched_noisy().load_state(&mut Reader::new(w));
        assert!(load(&w).is_ok());
        let mut bad = w.clone();
        bad[108..116].copy_from_slice(&1e-3f64.to_le_bytes()); // τ beyond the 100 µs period
        assert!(load(&bad).unwrap_err().contains("carrier"));
        let mut bad = w.clone();
        bad[116..124].copy_from_slice(&1.5f64.to_le_bytes()); // duty 1.5
        assert!(load(&bad).unwrap_err().contains("carrier"));
        for code in [28u32, u32::MAX] {
            let mut bad = w.clone();
            bad[104..108].copy_from_slice(&code.to_le_bytes()); // no three legs' states
            assert!(load(&bad).unwrap_err().contains("diode states"));
        }
        let mut bad = w.clone();
        bad[68..100].fill(0);
        assert!(load(&bad).unwrap_err().contains("generator"));
        let mut bad = w.clone();
        bad[100..104].copy_from_slice(&9u32.to_le_bytes());
        assert!(load(&bad).unwrap_err().contains("gate"));
    }

    /// Bad values of the new parameters are refused naming the variable, its value and the
    /// limit (per variable when set, the dead time against the carrier period as a set).
    #[test]
    fn bad_inverter_and_sensor_parameters_are_refused() {
        type Case<'a> = (&'a [(&'a str, f64)], &'a [&'a str]);
        let cases: &[Case] = &[
            (
                &[("inverter.dead_time", -1e-6)],
                &["inverter.dead_time", "-0.000001", "minimum 0"],
            ),
            (
                &[("inverter.dead_time", 50e-6)],
                &[
                    "inverter.dead_time",
                    "0.00005",
                    "half the carrier period",
                    "5e-5 s",
                ],
            ),
            (
                &[("inverter.f_pwm", 20e3), ("inverter.dead_time", 25e-6)],
                &["inverter.dead_time", "2.5e-5 s"],
            ),
            (
                &[("inverter.f_pwm", 0.0)],
                &["inverter.f_pwm", "0", "minimum 1"],
            ),
            (
                &[("inverter.f_pwm", -1e4)],
                &["inverter.f_pwm", "-10000", "minimum"],
            ),
            (
                &[("inverter.f_pwm", f64::NAN)],
                &["inverter.f_pwm", "NaN", "not a finite number"],
            ),
            (
                &[("sensor.lsb", -0.1)],
                &["sensor.lsb", "-0.1", "minimum 0"],
            ),
            (
                &[("sensor.noise_rms", f64::NAN)],
                &["sensor.noise_rms", "not a finite number"],
            ),
            (
                &[("inverter.dead_time", f64::NAN)],
                &["inverter.dead_time", "not a finite number"],
            ),
            (
                &[("inverter.model", 4.0)],
                &[
                    "inverter.model",
                    "not an item of",
                    "averaged=1",
                    "switched=2",
                    "textbook=3",
                ],
            ),
        ];
        for (set, words) in cases {
            let mut m = PlantModel::default();
            let e = crate::model::set_by_name(&mut m, set).unwrap_err();
            for w in *words {
                assert!(e.contains(w), "{set:?}: {e:?} lacks {w:?}");
            }
            assert_eq!(m.inverter, InverterParams::default(), "nothing changed");
        }
    }

    /// `L_d`/`L_q`: start value 0 ("use L_s"); L_d = L_q = x runs bit for bit as L_s = x
    /// (every output of 50 averaged steps with a turning voltage), L_q ≠ L_d does not; a
    /// negative value is refused when set (name, value, minimum) and by the set's validation
    /// (name, value, limit).
    #[test]
    fn inductance_variables_l_d_and_l_q() {
        let m = PlantModel::default();
        let get =
            |m: &PlantModel, n: &str| (crate::model::var_by_name::<PlantModel>(n).unwrap().get)(m);
        assert_eq!((get(&m, "L_d"), get(&m, "L_q")), (0.0, 0.0));
        let outputs = |set: &[(&str, f64)]| {
            let mut m = PlantModel::default();
            crate::model::set_by_name(&mut m, set).unwrap();
            m.start(0.0).unwrap();
            let mut out = Vec::new();
            for k in 0..50 {
                let th = 0.05 * k as f64;
                m.u_abc = [0.0, 1.0, 2.0]
                    .map(|x: f64| 20.0 * (th - x * 2.0 * std::f64::consts::PI / 3.0).cos());
                m.do_step(k as f64 * 1e-4, 1e-4).unwrap();
                for v in VARS.iter().filter(|v| v.causality == Causality::Output) {
                    out.push((v.get)(&m).to_bits());
                }
            }
            out
        };
        let surface = outputs(&[("L_s", 2e-4)]);
        assert_eq!(outputs(&[("L_d", 2e-4), ("L_q", 2e-4)]), surface);
        assert_eq!(
            outputs(&[("L_s", 2e-4), ("L_d", 0.0), ("L_q", 0.0)]),
            surface
        );
        assert_ne!(outputs(&[("L_d", 1e-4), ("L_q", 2e-4)]), surface);
        for name in ["L_d", "L_q"] {
            let mut m = PlantModel::default();
            let e = crate::model::set_by_name(&mut m, &[(name, -1e-3)]).unwrap_err();
            for w in [name, "-0.001", "minimum 0"] {
                assert!(e.contains(w), "{e:?} lacks {w:?}");
            }
            let mut m = PlantModel::default();
            if name == "L_d" {
                m.params.l_d = -1.0;
            } else {
                m.params.l_q = -1.0;
            }
            let e = m.validate().unwrap_err();
            for w in [name, "-1", ">= 0 (0: L_s)"] {
                assert!(e.contains(w), "{e:?} lacks {w:?}");
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod step_accuracy {
    use crate::numeric::math::frames::wrap_pi;
    use crate::numeric::{IntegrationMethod, ObserverKind, PlantParams};
    use crate::sim::{run, scenario::Scenario, Trace};

    /// Largest differences (r/min, rad) of S10's speed and angle traces (digital-10k,
    /// T_s = 100 µs, reversals through zero at the current limit) between the plant integrated
    /// with `method` at sub-steps of `h_int` and the exponential method at 1 µs (the reference:
    /// its own error there is below 10⁻⁸ A, docs/performance.md).
    fn s10_error(method: IntegrationMethod, h_int: f64) -> (f64, f64) {
        let mut sc = Scenario::named("S10", ObserverKind::Ifsmo).unwrap();
        sc.plant = PlantParams {
            h_int,
            method,
            ..sc.plant
        };
        let ours = run(&sc).unwrap();
        sc.plant.method = IntegrationMethod::Exponential;
        sc.plant.h_int = 1e-6;
        trace_difference(&ours, &run(&sc).unwrap())
    }

    /// The largest differences of two runs' speed (r/min) and angle (rad) traces.
    pub(crate) fn trace_difference(ours: &Trace, reference: &Trace) -> (f64, f64) {
        let dn = ours
            .n
            .iter()
            .zip(&reference.n)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let da = ours
            .theta
            .iter()
            .zip(&reference.theta)
            .map(|(a, b)| wrap_pi(a - b).abs())
            .fold(0.0, f64::max);
        (dn, da)
    }

    /// The coupled method (digital-10k's) and the extrapolated one with one sub-step per 100 µs
    /// controller sample stay within 0.01 r/min and 10⁻⁵ rad of the 1 µs reference over S10;
    /// the plain exponential method at that sub-step does not (it needs 20 µs), so the check
    /// can fail.
    #[test]
    fn one_100us_substep_per_sample_matches_the_1us_reference_over_s10() {
        let (dn, da) = s10_error(IntegrationMethod::Extrapolated, 100e-6);
        let (dn_c, da_c) = s10_error(IntegrationMethod::Coupled, 100e-6);
        let (dn_exp, da_exp) = s10_error(IntegrationMethod::Exponential, 100e-6);
        eprintln!(
            "S10, one 100 us sub-step: coupled {dn_c:.2e} r/min, {da_c:.2e} rad; \
             extrapolated {dn:.2e} r/min, {da:.2e} rad; \
             exponential {dn_exp:.2e} r/min, {da_exp:.2e} rad"
        );
        assert!(
            dn_c < 0.01 && da_c < 1e-5,
            "coupled: {dn_c} r/min, {da_c} rad"
        );
        assert!(dn < 0.01 && da < 1e-5, "extrapolated: {dn} r/min, {da} rad");
        assert!(
            dn_exp > 0.01,
            "the plain exponential step is not this accurate"
        );
    }
}
