//! IfsmoController: the variable table (docs/design.md §3) and the model behind it (timing of
//! docs/design.md §5).

use super::var::{EnumType, Var, VarType};
use super::{Model, ModelEvent, ModelInfo, StepError};
use crate::numeric::control::flying::FlyingCoeffs;
use crate::numeric::control::ident::IdEvent;
use crate::numeric::control::ident::IdStage;
use crate::numeric::control::params::MotorParams;
use crate::numeric::control::tuning;
use crate::numeric::Code;
use crate::numeric::OffsetCal;
use crate::numeric::{
    Drive, DriveInputs, DriveOutputs, DriveParams, DriveState, FaultAction, FlyingStart,
    FsmoSwitch, IfsmoSurface, IfsmoSwitch, LossOfLockAction, ObserverKind, PllSelect, PllShaping,
    SafeState, SpeedErrorUnit, StartupMode, StartupPhase, TuningMode,
};

pub static TUNING_MODE: EnumType = EnumType {
    name: "TuningMode",
    description: "where the gains come from",
    items: &[
        (
            "manual",
            TuningMode::Manual as i32,
            "the gains as set in observer.*, pll.*, current_ctrl.*, speed_ctrl.* and startup.*",
        ),
        (
            "auto",
            TuningMode::Auto as i32,
            "every gain derived from the motor data (motor.*), control.Ts and the tuning.* bandwidths; the values in use are the tuned.* outputs",
        ),
    ],
};

pub static OBSERVER_KIND: EnumType = EnumType {
    name: "ObserverKind",
    description: "back-EMF observer",
    items: &[
        (
            "IFSMO",
            ObserverKind::Ifsmo as i32,
            "improved full-order sliding-mode observer (the paper's)",
        ),
        (
            "FSMO",
            ObserverKind::Fsmo as i32,
            "conventional full-order SMO with fixed-gain PLL (the paper's baseline)",
        ),
        (
            "SMO_LPF",
            ObserverKind::SmoLpf as i32,
            "SMO + speed-tracking low-pass filter + atan2 (Kim 2011 / AN1078)",
        ),
    ],
};

pub static STARTUP_MODE: EnumType = EnumType {
    name: "StartupMode",
    description: "start-up sequence",
    items: &[
        (
            "direct",
            StartupMode::Direct as i32,
            "closed loop from standstill with estimated angle 0 (the paper's)",
        ),
        (
            "if_ramp",
            StartupMode::IfRamp as i32,
            "align, I/f ramp, convergence check, blended handover (unknown initial angle)",
        ),
        (
            "identify",
            StartupMode::Identify as i32,
            "measure R_s, L_s, psi_f (and J when motor.J = 0) with the motor connected, auto-tune from them, then start as if_ramp; needs only motor.pole_pairs, motor.i_rated, motor.n_rated",
        ),
    ],
};

pub static PLL_SHAPING: EnumType = EnumType {
    name: "PllShaping",
    description: "PLL phase-error shaping",
    items: &[
        (
            "paper",
            PllShaping::Paper as i32,
            "eps + eps^3/3 (eq. 27 as printed)",
        ),
        (
            "asin",
            PllShaping::Asin as i32,
            "asin(eps): exact inverse of the normalised phase detector",
        ),
        ("linear", PllShaping::Linear as i32, "eps"),
    ],
};

pub static FSMO_SWITCH: EnumType = EnumType {
    name: "FsmoSwitch",
    description: "FSMO switching function",
    items: &[
        (
            "saturation",
            FsmoSwitch::Saturation as i32,
            "sat(i_err/Delta)",
        ),
        ("sign", FsmoSwitch::Sign as i32, "sgn(i_err)"),
    ],
};

pub static SPEED_ERROR_UNIT: EnumType = EnumType {
    name: "SpeedErrorUnit",
    description: "which speed the speed PI's error is measured in",
    items: &[
        (
            "mechanical",
            SpeedErrorUnit::Mechanical as i32,
            "rad/s mechanical",
        ),
        (
            "electrical",
            SpeedErrorUnit::Electrical as i32,
            "rad/s electrical (eq. 32 as printed)",
        ),
    ],
};

pub static STARTUP_PHASE: EnumType = EnumType {
    name: "StartupPhase",
    description: "phase of the start-up sequence",
    items: &[
        ("stopped", StartupPhase::Stopped as i32, "disabled, waiting for a speed reference or measuring the current sensors' offsets: gates off"),
        ("align", StartupPhase::Align as i32, "d-axis alignment"),
        ("open_loop", StartupPhase::OpenLoop as i32, "open-loop I/f ramp"),
        ("handover", StartupPhase::Handover as i32, "blend to closed loop"),
        ("closed_loop", StartupPhase::ClosedLoop as i32, "sensorless closed loop"),
        (
            "fault",
            StartupPhase::Fault as i32,
            "stopped after loss of lock, stall, pull-out, failed start or failed identification: the safe state (startup.safe_state) until enable = false",
        ),
        (
            "identify",
            StartupPhase::Identify as i32,
            "self-commissioning at standstill and in its own I/f spin (startup.mode = identify)",
        ),
        (
            "catch",
            StartupPhase::Catch as i32,
            "flying start: gates off and short zero-vector pulses find the speed, direction and angle of a rotor that may still turn; then closed loop at that speed, the low-speed I/f, or the start from rest",
        ),
        (
            "coast",
            StartupPhase::Coast as i32,
            "the rotor turns faster than the DC link can hold (current flows through the diodes with the gates off): the safe state until it has slowed down, then the catch again",
        ),
    ],
};

pub static ID_STAGE: EnumType = EnumType {
    name: "IdStage",
    description: "stage of the self-commissioning (startup.mode = identify)",
    items: &[
        (
            "off",
            IdStage::Off as i32,
            "not identifying, or waiting for a non-zero speed_ref",
        ),
        (
            "pulse",
            IdStage::Pulse as i32,
            "one-sample voltage pulses: does current flow, apparent inductance",
        ),
        (
            "level1",
            IdStage::Level1 as i32,
            "DC current 0.2*i_rated at standstill",
        ),
        (
            "level2",
            IdStage::Level2 as i32,
            "DC current 0.4*i_rated at standstill: R_s from the two levels",
        ),
        (
            "inject_d",
            IdStage::InjectD as i32,
            "square-wave voltage on the d axis: L_d",
        ),
        (
            "inject_q",
            IdStage::InjectQ as i32,
            "square-wave voltage on the q axis: L_q",
        ),
        (
            "align",
            IdStage::Align as i32,
            "rotor aligned by a damped current vector",
        ),
        (
            "spin",
            IdStage::Spin as i32,
            "I/f spin to 0.2*n_rated: first flux estimate from the EMF",
        ),
        (
            "handover",
            IdStage::Handover as i32,
            "start-up sequencer's convergence check and handover, tuned from the values so far",
        ),
        (
            "psi",
            IdStage::Psi as i32,
            "sensorless closed loop at 0.2*n_rated: flux from the observer's EMF",
        ),
        (
            "inertia_up",
            IdStage::InertiaUp as i32,
            "acceleration with a constant q current",
        ),
        (
            "inertia_down",
            IdStage::InertiaDown as i32,
            "deceleration with the opposite q current: J",
        ),
        (
            "done",
            IdStage::Done as i32,
            "identified values applied, auto tuning re-run, running to speed_ref",
        ),
        (
            "failed",
            IdStage::Failed as i32,
            "a measurement was not possible (the log says why): zero voltage until enable = false",
        ),
    ],
};

pub static LOSS_OF_LOCK: EnumType = EnumType {
    name: "LossOfLockAction",
    description: "reaction to loss of lock, stall, pull-out or a failed start",
    items: &[
        (
            "ignore",
            LossOfLockAction::Ignore as i32,
            "no supervision: keep running closed loop (the paper's behaviour)",
        ),
        (
            "restart",
            LossOfLockAction::Restart as i32,
            "log a warning and re-enter the start-up sequence; stop after startup.max_restarts",
        ),
        (
            "stop",
            LossOfLockAction::Stop as i32,
            "log a warning, zero voltage, and end the simulation (fmi2Discard, Terminated = true)",
        ),
    ],
};

pub static FLYING_START: EnumType = EnumType {
    name: "FlyingStart",
    description: "when a start first catches a rotor that may still turn",
    items: &[
        (
            "off",
            FlyingStart::Off as i32,
            "never: every start aligns (a turning rotor is braked first)",
        ),
        (
            "auto",
            FlyingStart::Auto as i32,
            "once the drive has run: on every later enable and every restart",
        ),
        (
            "always",
            FlyingStart::Always as i32,
            "on every start, the first one too (a simulation that begins with the rotor turning)",
        ),
    ],
};

pub static SAFE_STATE: EnumType = EnumType {
    name: "SafeState",
    description: "the inverter's state in fault and above the bus speed",
    items: &[
        (
            "gates_off",
            SafeState::GatesOff as i32,
            "all six switches off (pwm_enable false): the motor coasts; above the bus speed its back-EMF rectifies into the DC link",
        ),
        (
            "short_circuit",
            SafeState::ShortCircuit as i32,
            "the three lower switches on (pwm_enable true, duty 0): an active short circuit, about psi_f/L_s of current at speed, no charge into the DC link",
        ),
    ],
};

pub static OFFSET_CAL: EnumType = EnumType {
    name: "OffsetCalibration",
    description: "when the current sensors' offsets are measured at standstill",
    items: &[
        (
            "auto",
            1,
            "with tuning.mode = auto (a drive built from a nameplate), not with manual tuning",
        ),
        ("on", 2, "always"),
        (
            "off",
            3,
            "never: the measured currents are used as they come",
        ),
    ],
};

/// The model behind the IfsmoController FMU.
#[derive(Clone, Debug)]
pub struct Controller {
    /// Parameters as set through the interface; copied into `drive` when validated.
    pub params: DriveParams,
    /// Inputs as set through the interface, read by every sample of the next step.
    pub inputs: DriveInputs,
    pub drive: Drive,
    /// Communication point of the first step (t_start).
    pub t_start: f64,
    /// Log messages raised by the last step (drained by the FMI glue).
    pub events: Vec<ModelEvent>,
    /// The first communication step's size has been compared with control.Ts.
    pub step_size_checked: bool,
}

impl Default for Controller {
    /// The FMU's defaults: the paper's motor with auto tuning (`tuning.mode = auto`); the
    /// `paper` profile is the same with `tuning.mode = manual` (Table 2's gains).
    fn default() -> Self {
        let mut params = DriveParams::default();
        params.tuning.mode = TuningMode::Auto;
        Self {
            params,
            inputs: DriveInputs::default(),
            drive: Drive::new(params).expect("defaults are valid"),
            t_start: 0.0,
            events: Vec::new(),
            step_size_checked: false,
        }
    }
}

fn b(x: bool) -> f64 {
    x as u8 as f64
}

/// The variant of an Enumeration parameter's value (`fallback` for a value that is no code:
/// the table's range check refuses those before a value reaches the model).
fn decode<E: Code>(v: f64, fallback: E) -> E {
    E::from_code(v as i32).unwrap_or(fallback)
}

const RPM: Option<&str> = Some("rpm");
const DEG: Option<&str> = Some("deg");

macro_rules! param {
    ($vr:expr, $name:expr, $ty:expr, $var:ident, $unit:expr, $disp:expr, $min:expr, $max:expr,
     $desc:expr, |$p:ident| $get:expr, |$q:ident, $v:ident| $set:expr) => {
        crate::var!(
            Controller,
            Parameter,
            $vr,
            $name,
            $ty,
            $var,
            $unit,
            $disp,
            $min,
            $max,
            $desc,
            |m| {
                let $p = &m.params;
                $get
            },
            |m, $v| {
                let $q = &mut m.params;
                $set
            }
        )
    };
}

macro_rules! input {
    // a Real input that is a plain f64 of the inputs: its field, for the per-sample fmi2SetReal
    ($vr:expr, $name:expr, REAL, $var:ident, $unit:expr, $disp:expr, $min:expr, $max:expr,
     $desc:expr, |$p:ident| $p2:ident . $($f:ident).+ $([$i:literal])?,
     |$q:ident, $v:ident| $q2:ident . $($g:ident).+ $([$j:literal])? = $v2:ident) => {
        input!(@row $vr, $name, REAL, $var, $unit, $disp, $min, $max, $desc,
            |$p| $p2.$($f).+ $([$i])?, |$q, $v| $q2.$($g).+ $([$j])? = $v2;
            Some(crate::f64_field!(Controller, inputs.$($f).+ $([$i])?)))
    };
    ($vr:expr, $name:expr, $ty:expr, $var:ident, $unit:expr, $disp:expr, $min:expr, $max:expr,
     $desc:expr, |$p:ident| $get:expr, |$q:ident, $v:ident| $set:expr) => {
        input!(@row $vr, $name, $ty, $var, $unit, $disp, $min, $max, $desc, |$p| $get,
            |$q, $v| $set; None)
    };
    (@row $vr:expr, $name:expr, $ty:expr, $var:ident, $unit:expr, $disp:expr, $min:expr,
     $max:expr, $desc:expr, |$p:ident| $get:expr, |$q:ident, $v:ident| $set:expr;
     $field:expr) => {
        crate::var!(
            Controller,
            Input,
            $vr,
            $name,
            $ty,
            $var,
            $unit,
            $disp,
            $min,
            $max,
            $desc,
            |m| {
                let $p = &m.inputs;
                $get
            },
            |m, $v| {
                let $q = &mut m.inputs;
                $set
            };
            $field
        )
    };
}

macro_rules! output {
    // a Real output that is a plain f64 of the drive's outputs: its field, for the per-sample
    // fmi2GetReal
    ($vr:expr, $name:expr, REAL, $var:ident, $unit:expr, $disp:expr, $desc:expr,
     |$o:ident| $o2:ident . $($f:ident).+ $([$i:literal])?) => {
        output!(@row $vr, $name, REAL, $var, $unit, $disp, $desc, |$o| $o2.$($f).+ $([$i])?;
            Some(
                crate::f64_field!(DriveOutputs, $($f).+ $([$i])?)
                    .within(core::mem::offset_of!(Controller, drive) + Drive::OUTPUTS_AT),
            ))
    };
    ($vr:expr, $name:expr, $ty:expr, $var:ident, $unit:expr, $disp:expr, $desc:expr,
     |$o:ident| $get:expr) => {
        output!(@row $vr, $name, $ty, $var, $unit, $disp, $desc, |$o| $get; None)
    };
    (@row $vr:expr, $name:expr, $ty:expr, $var:ident, $unit:expr, $disp:expr, $desc:expr,
     |$o:ident| $get:expr; $field:expr) => {
        crate::var!(
            Controller,
            Output,
            $vr,
            $name,
            $ty,
            $var,
            $unit,
            $disp,
            None,
            None,
            $desc,
            |m| {
                let $o = m.drive.outputs();
                $get
            };
            $field
        )
    };
}

/// A gain in use (`tuned.*`): derived in auto mode, as set in manual mode.
macro_rules! tuned {
    ($vr:expr, $name:expr, $unit:expr, $desc:expr, |$p:ident| $get:expr) => {
        crate::var!(
            Controller,
            Output,
            $vr,
            $name,
            VarType::Real,
            Discrete,
            $unit,
            None,
            None,
            None,
            $desc,
            |m| {
                let $p = m.drive.params();
                $get
            }
        )
    };
}

/// An identified value (`id.*`).
macro_rules! identified {
    ($vr:expr, $name:expr, $ty:expr, $unit:expr, $desc:expr, |$r:ident| $get:expr) => {
        crate::var!(
            Controller,
            Output,
            $vr,
            $name,
            $ty,
            Discrete,
            $unit,
            None,
            None,
            None,
            $desc,
            |m| {
                let $r = m.drive.identified();
                $get
            }
        )
    };
}

use VarType::{Boolean as BOOL, Integer as INT, Real as REAL};

/// The variables of IfsmoController, in value-reference order.
// The ablation of the IFSMO (switching function, surface) and the PLL chosen apart from the
// observer kind.
pub static IFSMO_SWITCH: EnumType = EnumType {
    name: "IfsmoSwitch",
    description: "IFSMO switching function",
    items: &[
        (
            "boundary_layer",
            IfsmoSwitch::BoundaryLayer as i32,
            "sgn(s) outside the layer, tanh(pi s/Delta) inside, eq. (6)",
        ),
        (
            "sign",
            IfsmoSwitch::Sign as i32,
            "sgn(s) everywhere (the surface without its boundary layer)",
        ),
    ],
};
pub static IFSMO_SURFACE: EnumType = EnumType {
    name: "IfsmoSurface",
    description: "IFSMO sliding surface",
    items: &[
        (
            "power",
            IfsmoSurface::Power as i32,
            "s = i_err + chi |i_err|^gamma sgn(i_err), eq. (7)",
        ),
        (
            "linear",
            IfsmoSurface::Linear as i32,
            "s = i_err (chi = 0: the boundary layer alone)",
        ),
    ],
};
pub static PLL_SELECT: EnumType = EnumType {
    name: "PllSelect",
    description: "PLL phase detector",
    items: &[
        (
            "by_observer",
            PllSelect::ByObserver as i32,
            "normalised for IFSMO, fixed-gain for FSMO, atan2 tracker for SMO_LPF",
        ),
        (
            "normalised",
            PllSelect::Normalised as i32,
            "normalised, speed-scheduled PLL with either full-order observer",
        ),
        (
            "fixed",
            PllSelect::Fixed as i32,
            "fixed-gain PLL designed at pll.omega_design with either full-order observer",
        ),
    ],
};

pub static VARS: &[Var<Controller>] = &[
    // ---- inputs ----
    input!(1, "i_a", REAL, Continuous, Some("A"), None, Some(-1e5), Some(1e5),
        "measured phase current a", |i| i.i_abc[0], |i, v| i.i_abc[0] = v),
    input!(2, "i_b", REAL, Continuous, Some("A"), None, Some(-1e5), Some(1e5),
        "measured phase current b", |i| i.i_abc[1], |i, v| i.i_abc[1] = v),
    input!(3, "i_c", REAL, Continuous, Some("A"), None, Some(-1e5), Some(1e5),
        "measured phase current c", |i| i.i_abc[2], |i, v| i.i_abc[2] = v),
    input!(4, "u_dc", REAL, Continuous, Some("V"), None, Some(0.0), Some(1e5),
        "DC-link voltage: sets the voltage limit u_dc/sqrt(3) and the duty cycles",
        |i| i.u_dc, |i, v| i.u_dc = v),
    input!(5, "speed_ref", REAL, Continuous, Some("rad/s"), RPM, Some(-1e5), Some(1e5),
        "mechanical speed reference", |i| i.speed_ref, |i, v| i.speed_ref = v),
    input!(6, "enable", BOOL, Discrete, None, None, None, None,
        "false: zero voltage, controller and observer held in reset",
        |i| b(i.enable), |i, v| i.enable = v != 0.0),
    // ---- outputs ----
    output!(20, "u_a", REAL, Continuous, Some("V"), None,
        "phase voltage command a (phase to star point, average over the next sample)", |o| o.u_abc[0]),
    output!(21, "u_b", REAL, Continuous, Some("V"), None,
        "phase voltage command b (phase to star point)", |o| o.u_abc[1]),
    output!(22, "u_c", REAL, Continuous, Some("V"), None,
        "phase voltage command c (phase to star point)", |o| o.u_abc[2]),
    output!(23, "u_alpha", REAL, Continuous, Some("V"), None,
        "voltage command, alpha axis", |o| o.u_ab.alpha),
    output!(24, "u_beta", REAL, Continuous, Some("V"), None,
        "voltage command, beta axis", |o| o.u_ab.beta),
    output!(25, "duty_a", REAL, Continuous, Some("1"), None,
        "PWM duty cycle of phase a in [0, 1] (centred SVPWM)", |o| o.duty[0]),
    output!(26, "duty_b", REAL, Continuous, Some("1"), None,
        "PWM duty cycle of phase b in [0, 1] (centred SVPWM)", |o| o.duty[1]),
    output!(27, "duty_c", REAL, Continuous, Some("1"), None,
        "PWM duty cycle of phase c in [0, 1] (centred SVPWM)", |o| o.duty[2]),
    output!(28, "theta_est", REAL, Continuous, Some("rad"), DEG,
        "estimated electrical rotor angle (d axis from alpha), wrapped to [0, 2pi)", |o| o.theta_est),
    output!(29, "omega_est", REAL, Continuous, Some("rad/s"), None,
        "estimated electrical speed", |o| o.omega_est),
    output!(30, "speed_est", REAL, Continuous, Some("rad/s"), RPM,
        "estimated mechanical speed", |o| o.speed_est),
    output!(31, "e_alpha_est", REAL, Continuous, Some("V"), None,
        "estimated back-EMF, alpha axis", |o| o.e_ab_est.alpha),
    output!(32, "e_beta_est", REAL, Continuous, Some("V"), None,
        "estimated back-EMF, beta axis", |o| o.e_ab_est.beta),
    output!(33, "i_d", REAL, Continuous, Some("A"), None,
        "measured current, d axis of the estimated frame", |o| o.i_dq.d),
    output!(34, "i_q", REAL, Continuous, Some("A"), None,
        "measured current, q axis of the estimated frame", |o| o.i_dq.q),
    output!(35, "i_d_ref", REAL, Continuous, Some("A"), None,
        "d-current reference (0)", |o| o.i_dq_ref.d),
    output!(36, "i_q_ref", REAL, Continuous, Some("A"), None,
        "q-current reference from the speed controller", |o| o.i_dq_ref.q),
    output!(37, "observer_locked", BOOL, Discrete, None, None,
        "true while the estimate is trusted: speed above startup.lock_omega_min, the EMF on the estimated q axis with the sign of the speed and a magnitude consistent with psi_f*speed, PLL error small, all for startup.lock_time",
        |o| b(o.observer_locked)),
    output!(38, "startup_phase", VarType::Enumeration(&STARTUP_PHASE), Discrete, None, None,
        "phase of the start-up sequence", |o| o.startup_phase as i32 as f64),
    output!(39, "pwm_enable", BOOL, Discrete, None, None,
        "true while the inverter must switch over the interval the voltage outputs are for; false: all six switches off (the plant's input of the same name opens them; the voltage outputs are then 0 and the duties 0.5, which a plant without that input takes as a short circuit)",
        |o| b(o.pwm_enable)),
    // ---- the gains in use (auto tuning's result; freeze them into a profile with tuning.mode = manual) ----
    tuned!(40, "tuned.observer.k", Some("V"), "observer.k in use", |p| p.observer.k),
    tuned!(41, "tuned.observer.m", Some("V"), "observer.m in use", |p| p.observer.m),
    tuned!(42, "tuned.observer.chi", Some("1"), "observer.chi in use", |p| p.observer.chi),
    tuned!(43, "tuned.observer.gamma", Some("1"), "observer.gamma in use", |p| p.observer.gamma),
    tuned!(44, "tuned.observer.Delta", Some("A"), "observer.Delta in use", |p| p.observer.delta),
    tuned!(45, "tuned.observer.lpf_min", Some("rad/s"), "observer.lpf_min in use", |p| p.observer.lpf_min),
    tuned!(46, "tuned.pll.lambda0", Some("rad/s"), "pll.lambda0 in use", |p| p.pll.lambda0),
    tuned!(47, "tuned.pll.omega_crit", Some("rad/s"), "pll.omega_crit in use", |p| p.pll.omega_crit),
    tuned!(48, "tuned.pll.lambda_min", Some("rad/s"), "pll.lambda_min in use", |p| p.pll.lambda_min),
    tuned!(49, "tuned.pll.omega_design", Some("rad/s"), "pll.omega_design in use", |p| p.pll.omega_design),
    tuned!(50, "tuned.pll.lambda_atan", Some("rad/s"), "pll.lambda_atan in use", |p| p.pll.lambda_atan),
    tuned!(51, "tuned.pll.midpoint", Some("1"), "pll.midpoint in use (1 = true)", |p| b(p.pll.midpoint)),
    tuned!(52, "tuned.current_ctrl.kp", Some("V/A"), "current_ctrl.kp in use", |p| p.current.kp),
    tuned!(53, "tuned.current_ctrl.ki", Some("V/(A.s)"), "current_ctrl.ki in use", |p| p.current.ki),
    tuned!(54, "tuned.speed_ctrl.kp", Some("A.s/rad"), "speed_ctrl.kp in use", |p| p.speed.kp),
    tuned!(55, "tuned.speed_ctrl.ki", Some("A/rad"), "speed_ctrl.ki in use", |p| p.speed.ki),
    tuned!(56, "tuned.speed_ctrl.i_max", Some("A"), "speed_ctrl.i_max in use", |p| p.speed.i_max),
    tuned!(57, "tuned.speed_ctrl.int_band", Some("rad/s"), "speed_ctrl.int_band in use", |p| p.speed.int_band),
    tuned!(58, "tuned.speed_ctrl.ramp_rate", Some("rad/s2"), "speed_ctrl.ramp_rate in use", |p| p.speed.ramp_rate),
    tuned!(59, "tuned.startup.virtual_resistance", Some("Ohm"), "startup.virtual_resistance in use", |p| p.startup.virtual_resistance),
    tuned!(60, "tuned.control.delay_comp", Some("1"), "control.delay_comp in use (1 = true)", |p| b(p.control.delay_comp)),
    tuned!(61, "tuned.startup.lock_omega_min", Some("rad/s"), "startup.lock_omega_min in use", |p| p.startup.lock_omega_min),
    tuned!(62, "tuned.startup.lock_time", Some("s"), "startup.lock_time in use", |p| p.startup.lock_time),
    tuned!(63, "tuned.startup.align_current", Some("A"), "startup.align_current in use", |p| p.startup.align_current),
    tuned!(64, "tuned.startup.align_time", Some("s"), "startup.align_time in use", |p| p.startup.align_time),
    tuned!(65, "tuned.startup.ramp_current", Some("A"), "startup.ramp_current in use", |p| p.startup.ramp_current),
    tuned!(66, "tuned.startup.ramp_time", Some("s"), "startup.ramp_time in use", |p| p.startup.ramp_time),
    tuned!(67, "tuned.startup.handover_speed", Some("rad/s"), "startup.handover_speed in use", |p| p.startup.handover_speed),
    tuned!(68, "tuned.startup.check_time", Some("s"), "startup.check_time in use", |p| p.startup.check_time),
    tuned!(69, "tuned.startup.check_timeout", Some("s"), "startup.check_timeout in use", |p| p.startup.check_timeout),
    tuned!(70, "tuned.startup.handover_time", Some("s"), "startup.handover_time in use", |p| p.startup.handover_time),
    tuned!(71, "tuned.startup.fault_time", Some("s"), "startup.fault_time in use", |p| p.startup.fault_time),
    tuned!(72, "tuned.speed_ctrl.accel_ff", Some("A.s2/rad"), "speed_ctrl.accel_ff in use", |p| p.speed.accel_ff),
    tuned!(77, "tuned.speed_ctrl.noise_limit", Some("A"), "speed_ctrl.noise_limit in use", |p| p.speed.noise_limit),
    tuned!(76, "tuned.current_ctrl.i_min", Some("A"), "current_ctrl.i_min in use", |p| p.current.i_min),
    tuned!(75, "tuned.control.offset_cal", Some("1"), "current-sensor offset calibration in use (1 = true)", |p| b(p.control.offset_cal.active(p.tuning.mode))),
    tuned!(74, "tuned.startup.if_integral", Some("V/(A.s)"), "startup.if_integral in use", |p| p.startup.if_integral),
    tuned!(73, "tuned.control.dead_time_band", Some("A"), "control.dead_time_band in use", |p| p.control.dead_time_band),
    // ---- self-commissioning results (startup.mode = identify; 0 until measured) ----
    identified!(80, "id.R_s", REAL, Some("Ohm"), "identified stator resistance per phase (0 until measured)", |r| r.r_s),
    identified!(81, "id.L_s", REAL, Some("H"), "identified stator inductance per phase, mean of the d and q axes (0 until measured)", |r| r.l_s()),
    identified!(82, "id.psi_f", REAL, Some("Wb"), "identified magnet flux linkage (0 until measured; the I/f estimate first, the closed-loop one when done)", |r| r.psi_f),
    identified!(83, "id.J", REAL, Some("kg.m2"), "identified inertia, or motor.J when given (0 until known)", |r| r.j),
    identified!(84, "id.done", BOOL, None, "identification finished and the identified values are applied", |r| b(r.level >= 2)),
    identified!(85, "id.L_d", REAL, Some("H"), "identified d-axis inductance (0 until measured)", |r| r.l_d),
    identified!(86, "id.L_q", REAL, Some("H"), "identified q-axis inductance (0 until measured)", |r| r.l_q),
    identified!(210, "id.dead_time", REAL, Some("s"), "identified blanking time of the inverter, from its error voltage at standstill (0 until measured, when control.dead_time is given, without control.dead_time_comp, or below 0.05 % of control.Ts)", |r| r.dead_time),
    crate::var!(Controller, Output, 87, "id_stage", VarType::Enumeration(&ID_STAGE), Discrete, None, None, None, None,
        "stage of the self-commissioning", |m| m.drive.state().ident.stage.code() as f64),
    // ---- parameters: motor data the controller assumes ----
    param!(100, "motor.R_s", REAL, Tunable, Some("Ohm"), None, Some(0.0), Some(1e3),
        "stator resistance assumed by the controller", |p| p.motor.r_s, |p, v| p.motor.r_s = v),
    param!(101, "motor.L_s", REAL, Tunable, Some("H"), None, Some(1e-9), Some(10.0),
        "stator inductance assumed by the controller (must be > 0)", |p| p.motor.l_s, |p, v| p.motor.l_s = v),
    param!(102, "motor.psi_f", REAL, Tunable, Some("Wb"), None, Some(1e-6), Some(100.0),
        "permanent-magnet flux linkage assumed by the controller", |p| p.motor.psi_f, |p, v| p.motor.psi_f = v),
    param!(103, "motor.pole_pairs", INT, Tunable, None, None, Some(1.0), Some(100.0),
        "pole pairs p (omega_e = p*omega_m)", |p| p.motor.pole_pairs as f64, |p, v| p.motor.pole_pairs = v as u32),
    param!(104, "motor.J", REAL, Tunable, Some("kg.m2"), None, Some(0.0), Some(1e6),
        "rotor + load inertia; 0 = unknown (auto tuning then uses a speed controller designed for a wide inertia range)",
        |p| p.motor.j, |p, v| p.motor.j = v),
    param!(105, "motor.i_rated", REAL, Tunable, Some("A"), None, Some(1e-6), Some(1e5),
        "rated phase current, amplitude (peak = sqrt(2) x rms): sets the current limit (1.35 x) and the start-up currents in auto tuning",
        |p| p.motor.i_rated, |p, v| p.motor.i_rated = v),
    param!(106, "motor.n_rated", REAL, Tunable, Some("rad/s"), RPM, Some(1e-6), Some(1e5),
        "rated mechanical speed: the speed range auto tuning designs the observer and the PLL for",
        |p| p.motor.n_rated, |p, v| p.motor.n_rated = v),
    param!(107, "motor.L_d", REAL, Tunable, Some("H"), None, Some(0.0), Some(10.0),
        "d-axis inductance of a salient (interior-PM) rotor; 0 = motor.L_s. Give both motor.L_d and motor.L_q, or neither; when given they win over motor.L_s",
        |p| p.motor.l_d, |p, v| p.motor.l_d = v),
    param!(108, "motor.L_q", REAL, Tunable, Some("H"), None, Some(0.0), Some(10.0),
        "q-axis inductance of a salient (interior-PM) rotor; 0 = motor.L_s (see motor.L_d)",
        |p| p.motor.l_q, |p, v| p.motor.l_q = v),
    // ---- tuning ----
    param!(156, "tuning.mode", VarType::Enumeration(&TUNING_MODE), Fixed, None, None, None, None,
        "auto: every gain derived from the motor data and control.Ts (values in use: the tuned.* outputs); manual: the gains as set",
        |p| p.tuning.mode.code() as f64, |p, v| p.tuning.mode = decode(v, TuningMode::Auto)),
    param!(157, "tuning.current_bandwidth", REAL, Tunable, Some("rad/s"), None, Some(0.0), Some(1e8),
        "auto tuning: current-loop bandwidth, at most 0.25/control.Ts; 0 = 5 x the top electrical speed (1.25 x rated), at least 2pi x 50 Hz, at most 0.25/control.Ts",
        |p| p.tuning.current_bandwidth, |p, v| p.tuning.current_bandwidth = v),
    param!(158, "tuning.speed_bandwidth", REAL, Tunable, Some("rad/s"), None, Some(0.0), Some(1e8),
        "auto tuning: speed-loop bandwidth; 0 = a fifth of the smaller of the current-loop and PLL bandwidths",
        |p| p.tuning.speed_bandwidth, |p, v| p.tuning.speed_bandwidth = v),
    param!(159, "tuning.observer_bandwidth", REAL, Tunable, Some("rad/s"), None, Some(0.0), Some(1e8),
        "auto tuning: EMF-tracking bandwidth of the observer (the PLL gets half of it); 0 = 24 x the top electrical speed (1.25 x rated); at most 0.25/control.Ts",
        |p| p.tuning.observer_bandwidth, |p, v| p.tuning.observer_bandwidth = v),
    // ---- observer ----
    param!(110, "observer.kind", VarType::Enumeration(&OBSERVER_KIND), Fixed, None, None, None, None,
        "back-EMF observer: IFSMO, FSMO or SMO_LPF",
        |p| p.observer.kind.code() as f64, |p, v| p.observer.kind = decode(v, ObserverKind::Ifsmo)),
    param!(111, "observer.k", REAL, Tunable, Some("V"), None, Some(1e-6), Some(1e5),
        "current-observer switching gain k (Table 2); must exceed the back-EMF amplitude",
        |p| p.observer.k, |p, v| p.observer.k = v),
    param!(112, "observer.m", REAL, Tunable, Some("V"), None, Some(1e-6), Some(1e5),
        "EMF-observer gain m (Table 2); tracking bandwidth M = m/(k*L_s)",
        |p| p.observer.m, |p, v| p.observer.m = v),
    param!(113, "observer.chi", REAL, Tunable, Some("1"), None, Some(0.0), Some(1e3),
        "IFSMO sliding surface s = i_err + chi*|i_err|^gamma*sgn(i_err): weight chi (unit A^(1-gamma)); 0 gives s = i_err", |p| p.observer.chi, |p, v| p.observer.chi = v),
    param!(114, "observer.gamma", REAL, Tunable, Some("1"), None, Some(1e-3), Some(1.0),
        "IFSMO sliding surface s = i_err + chi*|i_err|^gamma*sgn(i_err): exponent gamma, 0 < gamma <= 1", |p| p.observer.gamma, |p, v| p.observer.gamma = v),
    param!(115, "observer.Delta", REAL, Tunable, Some("A"), None, Some(1e-6), Some(1e6),
        "boundary-layer thickness Delta: below this current error the injection is smooth (tanh) instead of switching; the sampled observer needs Delta > pi*k*T_s/(2*L_s); not given in the paper",
        |p| p.observer.delta, |p, v| p.observer.delta = v),
    param!(116, "observer.fsmo_switch", VarType::Enumeration(&FSMO_SWITCH), Tunable, None, None, None, None,
        "FSMO switching function: saturation sat(i_err/Delta) or sign",
        |p| p.observer.fsmo_switch.code() as f64, |p, v| p.observer.fsmo_switch = decode(v, FsmoSwitch::Saturation)),
    param!(117, "observer.lpf_ratio", REAL, Tunable, Some("1"), None, Some(1e-3), Some(1e3),
        "SMO_LPF: low-pass cut-off as a multiple of the estimated electrical speed",
        |p| p.observer.lpf_ratio, |p, v| p.observer.lpf_ratio = v),
    param!(118, "observer.lpf_min", REAL, Tunable, Some("rad/s"), None, Some(1e-3), Some(1e6),
        "SMO_LPF: lowest low-pass cut-off", |p| p.observer.lpf_min, |p, v| p.observer.lpf_min = v),
    // ---- PLL ----
    param!(120, "pll.lambda0", REAL, Tunable, Some("rad/s"), None, Some(1e-3), Some(1e7),
        "PLL bandwidth lambda0 above the critical speed (poles s^2 + 2 lambda s + lambda^2)",
        |p| p.pll.lambda0, |p, v| p.pll.lambda0 = v),
    param!(121, "pll.omega_crit", REAL, Tunable, Some("rad/s"), None, Some(1e-3), Some(1e5),
        "critical electrical speed omega_Delta below which lambda is scheduled down (Table 2: 10)",
        |p| p.pll.omega_crit, |p, v| p.pll.omega_crit = v),
    param!(122, "pll.lambda_min", REAL, Tunable, Some("rad/s"), None, Some(1e-3), Some(1e7),
        "floor of the scheduled PLL bandwidth (<= pll.lambda0)", |p| p.pll.lambda_min, |p, v| p.pll.lambda_min = v),
    param!(123, "pll.shaping", VarType::Enumeration(&PLL_SHAPING), Tunable, None, None, None, None,
        "phase-error shaping: paper (eps + eps^3/3), asin or linear",
        |p| p.pll.shaping.code() as f64, |p, v| p.pll.shaping = decode(v, PllShaping::Asin)),
    param!(124, "pll.omega_design", REAL, Tunable, Some("rad/s"), None, Some(1e-3), Some(1e6),
        "FSMO fixed-gain PLL: electrical speed its gains are designed at",
        |p| p.pll.omega_design, |p, v| p.pll.omega_design = v),
    param!(126, "pll.lambda_atan", REAL, Tunable, Some("rad/s"), None, Some(1e-3), Some(1e7),
        "SMO_LPF: bandwidth of the angle tracker on atan2 of the filtered EMF",
        |p| p.pll.lambda_atan, |p, v| p.pll.lambda_atan = v),
    param!(125, "pll.midpoint", BOOL, Tunable, None, None, None, None,
        "phase detector at the middle of the sample interval (theta_est + omega_est*T_s/2): removes the omega*T_s/2 angle offset of the forward-Euler observer",
        |p| b(p.pll.midpoint), |p, v| p.pll.midpoint = v != 0.0),
    // ---- current control ----
    param!(130, "current_ctrl.kp", REAL, Tunable, Some("V/A"), None, Some(0.0), Some(1e4),
        "current PI proportional gain k_pc (Table 2)", |p| p.current.kp, |p, v| p.current.kp = v),
    param!(131, "current_ctrl.ki", REAL, Tunable, Some("V/(A.s)"), None, Some(0.0), Some(1e9),
        "current PI integral gain k_ic (Table 2)", |p| p.current.ki, |p, v| p.current.ki = v),
    param!(208, "current_ctrl.i_min", REAL, Tunable, Some("A"), None, Some(0.0), Some(1e5),
        "smallest current vector magnitude in closed loop: the d axis supplies the rest, negative (no torque on a surface-mounted rotor); keeps the phase currents' signs clear for the blanking compensation; 0 = off (not set by auto tuning; 4 * the tuned control.dead_time_band is the value the documentation derives)",
        |p| p.current.i_min, |p, v| p.current.i_min = v),
    param!(132, "current_ctrl.emf_feedforward", BOOL, Tunable, None, None, None, None,
        "add the estimated back-EMF and the omega*L_s cross-coupling as voltage feed-forward",
        |p| b(p.current.emf_feedforward), |p, v| p.current.emf_feedforward = v != 0.0),
    // ---- speed control ----
    param!(140, "speed_ctrl.kp", REAL, Tunable, Some("A.s/rad"), None, Some(0.0), Some(1e4),
        "speed PI proportional gain K1 (A per rad/s of speed error)", |p| p.speed.kp, |p, v| p.speed.kp = v),
    param!(141, "speed_ctrl.ki", REAL, Tunable, Some("A/rad"), None, Some(0.0), Some(1e9),
        "speed PI integral gain K2 (A per rad of integrated speed error)", |p| p.speed.ki, |p, v| p.speed.ki = v),
    param!(142, "speed_ctrl.i_max", REAL, Tunable, Some("A"), None, Some(1e-6), Some(1e5),
        "limit of the q-current reference", |p| p.speed.i_max, |p, v| p.speed.i_max = v),
    param!(143, "speed_ctrl.error_unit", VarType::Enumeration(&SPEED_ERROR_UNIT), Tunable, None, None, None, None,
        "unit of the speed error the speed PI acts on: mechanical rad/s, or electrical rad/s as printed in the paper (speed_ctrl.kp and ki then act pole_pairs times stronger)",
        |p| p.speed.error_unit.code() as f64, |p, v| p.speed.error_unit = decode(v, SpeedErrorUnit::Mechanical)),
    param!(144, "speed_ctrl.int_band", REAL, Tunable, Some("rad/s"), None, Some(1e-9), Some(1e6),
        "speed-PI integration band b: the integrand is the error within the band, sgn(x)*b*(b/|x|)^2 beyond it (no wind-up during a start)",
        |p| p.speed.int_band, |p, v| p.speed.int_band = v),
    param!(145, "speed_ctrl.ramp_rate", REAL, Tunable, Some("rad/s2"), None, Some(0.0), Some(1e9),
        "slew-rate limit of the speed reference in closed loop (mechanical); 0 = none",
        |p| p.speed.ramp_rate, |p, v| p.speed.ramp_rate = v),
    param!(209, "speed_ctrl.noise_limit", REAL, Tunable, Some("A"), None, Some(0.0), Some(1e5),
        "largest 3-sigma of q current the speed PI's proportional part may take from the speed estimate's noise: the drive measures that noise while it runs and scales the speed PI's bandwidth down until it holds (auto tuning: speed_ctrl.i_max - motor.i_rated, at least 0.1 * speed_ctrl.i_max); 0 = off",
        |p| p.speed.noise_limit, |p, v| p.speed.noise_limit = v),
    param!(146, "speed_ctrl.accel_ff", REAL, Tunable, Some("A.s2/rad"), None, Some(0.0), Some(1e6),
        "acceleration feed-forward J/K_t: the q-current reference gets this times the acceleration of the ramped speed reference; 0 = none",
        |p| p.speed.accel_ff, |p, v| p.speed.accel_ff = v),
    // ---- sampling and modulation ----
    param!(150, "control.Ts", REAL, Fixed, Some("s"), Some("us"), Some(1e-9), Some(1e-2),
        "sample period T_s of observer, PLL and controllers", |p| p.control.t_s, |p, v| p.control.t_s = v),
    param!(151, "control.voltage_limit", BOOL, Tunable, None, None, None, None,
        "limit |u_alpha_beta| to u_dc/sqrt(3) (linear SVPWM)",
        |p| b(p.control.voltage_limit), |p, v| p.control.voltage_limit = v != 0.0),
    param!(152, "control.delay_comp", BOOL, Tunable, None, None, None, None,
        "rotate the inverse-Park angle by omega_est*(0.5 + n_delay)*T_s",
        |p| b(p.control.delay_comp), |p, v| p.control.delay_comp = v != 0.0),
    param!(153, "control.n_delay", REAL, Tunable, Some("1"), None, Some(0.0), Some(10.0),
        "computation delay in samples for the delay compensation (1 for this FMU)",
        |p| p.control.n_delay, |p, v| p.control.n_delay = v),
    param!(154, "control.dead_time", REAL, Tunable, Some("s"), Some("us"), Some(0.0), Some(1e-3),
        "blanking (dead) time of the inverter, at most a quarter of control.Ts; 0 = none, or, with control.dead_time_comp in startup.mode = identify, identified at standstill (id.dead_time) and compensated from then on",
        |p| p.control.dead_time, |p, v| p.control.dead_time = v),
    param!(155, "control.dead_time_comp", BOOL, Tunable, None, None, None, None,
        "compensate the blanking time in the duty cycles (false: the observer is fed the voltage the blanking leaves, the duties are not changed)",
        |p| b(p.control.dead_time_comp), |p, v| p.control.dead_time_comp = v != 0.0),
    param!(207, "control.offset_cal", VarType::Enumeration(&OFFSET_CAL), Tunable, None, None, None, None,
        "measure the current sensors' per-phase offsets at standstill (64 to 256 samples at zero voltage with the switches open, as many as the noise needs, before the first pulse and again while enable is false) and subtract them; an offset beyond 10 % of speed_ctrl.i_max is a fault",
        |p| p.control.offset_cal.code() as f64, |p, v| p.control.offset_cal = decode(v, OffsetCal::Auto)),
    param!(147, "control.dead_time_band", REAL, Tunable, Some("A"), None, Some(1e-9), Some(1e5),
        "phase current over which the sign used for the blanking error goes from -1 to +1 (auto tuning: 5 % of motor.i_rated)",
        |p| p.control.dead_time_band, |p, v| p.control.dead_time_band = v),
    // ---- start-up and supervision ----
    param!(160, "startup.mode", VarType::Enumeration(&STARTUP_MODE), Fixed, None, None, None, None,
        "start-up sequence: direct (the paper's), if_ramp (unknown rotor angle) or identify (measure the motor first)",
        |p| p.startup.mode.code() as f64, |p, v| p.startup.mode = decode(v, StartupMode::Direct)),
    param!(161, "startup.lock_omega_min", REAL, Tunable, Some("rad/s"), None, Some(0.0), Some(1e5),
        "lock check: minimum |omega_est| (electrical)", |p| p.startup.lock_omega_min, |p, v| p.startup.lock_omega_min = v),
    param!(162, "startup.lock_emf_tol", REAL, Tunable, Some("1"), None, Some(1e-6), Some(10.0),
        "lock check: allowed relative mismatch of |e_est| and psi_f*|omega_est|",
        |p| p.startup.lock_emf_tol, |p, v| p.startup.lock_emf_tol = v),
    param!(163, "startup.lock_angle_tol", REAL, Tunable, Some("rad"), DEG, Some(1e-6), Some(1.6),
        "lock check: allowed PLL phase error", |p| p.startup.lock_angle_tol, |p, v| p.startup.lock_angle_tol = v),
    param!(176, "startup.lock_time", REAL, Tunable, Some("s"), None, Some(0.0), Some(10.0),
        "lock check: time it must pass before observer_locked is set (also the time after which an estimate 180 deg off is corrected)",
        |p| p.startup.lock_time, |p, v| p.startup.lock_time = v),
    param!(164, "startup.align_current", REAL, Tunable, Some("A"), None, Some(0.0), Some(1e5),
        "if_ramp align: current magnitude along the align axis (voltage mode, damped by current_ctrl.kp as a virtual resistance; <= speed_ctrl.i_max)",
        |p| p.startup.align_current, |p, v| p.startup.align_current = v),
    param!(177, "startup.virtual_resistance", REAL, Tunable, Some("Ohm"), None, Some(0.0), Some(1e4),
        "align and I/f: virtual resistance of the voltage-mode current control (damps the rotor's swing); 0 = current_ctrl.kp",
        |p| p.startup.virtual_resistance, |p, v| p.startup.virtual_resistance = v),
    param!(206, "startup.if_integral", REAL, Tunable, Some("V/(A.s)"), None, Some(0.0), Some(1e9),
        "I/f: integral gain of the voltage-mode current control in the forced frame (holds the current a load angle's back-EMF would take away; slow beside the rotor's swing); 0 = none",
        |p| p.startup.if_integral, |p, v| p.startup.if_integral = v),
    param!(165, "startup.align_time", REAL, Tunable, Some("s"), None, Some(0.0), Some(10.0),
        "if_ramp align: total time (first third 90 deg behind the final axis)",
        |p| p.startup.align_time, |p, v| p.startup.align_time = v),
    param!(166, "startup.ramp_current", REAL, Tunable, Some("A"), None, Some(1e-6), Some(1e5),
        "if_ramp I/f: magnitude of the forced current vector (<= speed_ctrl.i_max)",
        |p| p.startup.ramp_current, |p, v| p.startup.ramp_current = v),
    param!(167, "startup.ramp_time", REAL, Tunable, Some("s"), None, Some(0.0), Some(100.0),
        "if_ramp I/f: time of the raised-cosine speed ramp from 0 to the handover speed",
        |p| p.startup.ramp_time, |p, v| p.startup.ramp_time = v),
    param!(168, "startup.handover_speed", REAL, Tunable, Some("rad/s"), RPM, Some(1e-6), Some(1e5),
        "if_ramp: mechanical forced speed at which the convergence check runs (capped by |speed_ref|)",
        |p| p.startup.handover_speed, |p, v| p.startup.handover_speed = v),
    param!(169, "startup.check_band", REAL, Tunable, Some("1"), None, Some(1e-6), Some(0.5),
        "convergence check: |omega_est - omega_forced| <= band*|omega_forced| (MCSDK: 1/16)",
        |p| p.startup.check_band, |p, v| p.startup.check_band = v),
    param!(170, "startup.check_time", REAL, Tunable, Some("s"), None, Some(0.0), Some(10.0),
        "convergence check: time of consecutive passes before the handover (N = check_time/Ts)",
        |p| p.startup.check_time, |p, v| p.startup.check_time = v),
    param!(171, "startup.check_timeout", REAL, Tunable, Some("s"), None, Some(0.0), Some(100.0),
        "convergence check: a start fails if it has not passed this long after the ramp",
        |p| p.startup.check_timeout, |p, v| p.startup.check_timeout = v),
    param!(172, "startup.handover_time", REAL, Tunable, Some("s"), None, Some(0.0), Some(10.0),
        "handover: time over which the open-loop d-current is blended out (speed PI preset to the open-loop torque current)",
        |p| p.startup.handover_time, |p, v| p.startup.handover_time = v),
    param!(173, "startup.on_loss_of_lock", VarType::Enumeration(&LOSS_OF_LOCK), Tunable, None, None, None, None,
        "reaction to loss of lock, stall, pull-out (in the low-speed I/f) or failed start: ignore, restart or stop",
        |p| p.startup.on_loss_of_lock.code() as f64, |p, v| p.startup.on_loss_of_lock = decode(v, LossOfLockAction::Ignore)),
    param!(174, "startup.fault_time", REAL, Tunable, Some("s"), None, Some(0.0), Some(10.0),
        "loss of lock (observer_locked false while |speed_ref| is observable) or stall (speed PI saturated, error not decreasing) must last this long",
        |p| p.startup.fault_time, |p, v| p.startup.fault_time = v),
    param!(175, "startup.max_restarts", INT, Tunable, None, None, Some(0.0), Some(1000.0),
        "on_loss_of_lock = restart: stop after this many restarts (counted from enable)",
        |p| p.startup.max_restarts as f64, |p, v| p.startup.max_restarts = v as u32),
    param!(178, "startup.flying_start", VarType::Enumeration(&FLYING_START), Tunable, None, None, None, None,
        "when a start (if_ramp) first catches a rotor that may still turn: off, auto (after the drive has run: later enables and restarts) or always",
        |p| p.startup.flying_start.code() as f64, |p, v| p.startup.flying_start = decode(v, FlyingStart::Auto)),
    param!(179, "startup.safe_state", VarType::Enumeration(&SAFE_STATE), Tunable, None, None, None, None,
        "the inverter's state in fault and while the rotor turns faster than the DC link can hold: gates_off or short_circuit",
        |p| p.startup.safe_state.code() as f64, |p, v| p.startup.safe_state = decode(v, SafeState::GatesOff)),
    // ablation of the IFSMO's mechanisms and the PLL apart from the observer (docs/observers.md)
    param!(190, "observer.ifsmo_switch", VarType::Enumeration(&IFSMO_SWITCH), Tunable, None, None, None, None,
        "IFSMO switching function: boundary_layer (eq. 6) or sign (the surface alone, which is then the FSMO's sign function)",
        |p| p.observer.ifsmo_switch.code() as f64, |p, v| p.observer.ifsmo_switch = decode(v, IfsmoSwitch::BoundaryLayer)),
    param!(191, "observer.ifsmo_surface", VarType::Enumeration(&IFSMO_SURFACE), Tunable, None, None, None, None,
        "IFSMO sliding surface: power (eq. 7) or linear (s = i_err, the boundary layer alone, as chi = 0 also in auto tuning)",
        |p| p.observer.ifsmo_surface.code() as f64, |p, v| p.observer.ifsmo_surface = decode(v, IfsmoSurface::Power)),
    param!(192, "pll.select", VarType::Enumeration(&PLL_SELECT), Tunable, None, None, None, None,
        "PLL phase detector: by_observer, or normalised / fixed with either full-order observer (SMO_LPF keeps its atan2 tracker)",
        |p| p.pll.select.code() as f64, |p, v| p.pll.select = decode(v, PllSelect::ByObserver)),
    // speed observer and start reference (docs/speed-observer.md; off by default)
    param!(200, "speed_obs.enable", BOOL, Tunable, None, None, None, None,
        "speed observer: the PLL's loop filter replaced by the equation of motion, driven by the torque 1.5*p*psi_f*i_q and the PLL's angle error, with a load-torque state (needs motor.J > 0)",
        |p| b(p.speed_obs.enable), |p, v| p.speed_obs.enable = v != 0.0),
    param!(201, "speed_obs.bandwidth_ratio", REAL, Tunable, Some("1"), None, Some(1e-3), Some(1e3),
        "speed observer: its triple pole as a multiple of the PLL's scheduled bandwidth",
        |p| p.speed_obs.bandwidth_ratio, |p, v| p.speed_obs.bandwidth_ratio = v),
    param!(205, "speed_obs.load_feedforward", BOOL, Tunable, None, None, None, None,
        "speed observer: feed the estimated load torque forward into the q-current reference (it also holds the torque of an inertia error, so the speed loop sees the rotor it was designed for)",
        |p| b(p.speed_obs.load_feedforward), |p, v| p.speed_obs.load_feedforward = v != 0.0),
    param!(202, "start_ref.enable", BOOL, Tunable, None, None, None, None,
        "closed-loop speed reference limited to the acceleration start_ref.current_ratio*speed_ctrl.i_max gives motor.J, jerk-limited, its torque current fed forward (needs motor.J > 0; replaces speed_ctrl.ramp_rate)",
        |p| b(p.start_ref.enable), |p, v| p.start_ref.enable = v != 0.0),
    param!(203, "start_ref.current_ratio", REAL, Tunable, Some("1"), None, Some(1e-6), Some(1.0),
        "start reference: share of speed_ctrl.i_max its acceleration may use (the rest is left to the speed PI)",
        |p| p.start_ref.current_ratio, |p, v| p.start_ref.current_ratio = v),
    param!(204, "start_ref.jerk_time", REAL, Tunable, Some("s"), None, Some(0.0), Some(10.0),
        "start reference: time from zero to full acceleration; 0 = 2*motor.L_s/current_ctrl.kp (two current-loop time constants)",
        |p| p.start_ref.jerk_time, |p, v| p.start_ref.jerk_time = v),
];

impl Controller {
    fn t_s(&self) -> f64 {
        self.drive.params().control.t_s
    }

    /// The nameplate against the DC link at initialization (auto tuning; the u_dc input as set
    /// then, skipped while it is 0, i.e. not known yet). In `startup.mode = identify` R_s and ψ_f
    /// are not known before the identification, which runs the same check when it ends
    /// ([`Controller::identification_done`]).
    fn check_supply(&self) -> Result<Option<String>, String> {
        if self.params.tuning.mode != TuningMode::Auto
            || self.params.startup.mode == StartupMode::Identify
        {
            return Ok(None);
        }
        supply_check(&self.params.motor, self.inputs.u_dc)
    }

    /// Auto tuning's sampling bound: a T_s that leaves too few samples per electrical period at
    /// the design top speed is a warning naming the largest T_s that would do
    /// (docs/tuning.md, "Samples per electrical period").
    fn check_sampling(&self) -> Option<String> {
        if self.params.tuning.mode != TuningMode::Auto {
            return None;
        }
        let p = &self.params;
        let n = tuning::samples_per_period(p);
        if n >= tuning::MIN_SAMPLES_PER_PERIOD {
            return None;
        }
        let rpm = 60.0 / core::f64::consts::TAU;
        Some(format!(
            "control.Ts = {:e} s gives {n:.1} samples per electrical period at {} x motor.n_rated = {:.0} r/min; auto tuning needs at least {:.1} (2*pi/0.25: its current-loop and observer bandwidths, at most 0.25/control.Ts, must reach the top electrical speed): set control.Ts <= {:.3e} s",
            p.control.t_s,
            tuning::OVERSPEED,
            tuning::OVERSPEED * p.motor.n_rated * rpm,
            tuning::MIN_SAMPLES_PER_PERIOD,
            tuning::max_sample_period(p),
        ))
    }

    /// The flying start's bound (docs/flying-start.md, "Limits"): its first zero-vector pulse
    /// lasts one sample, and where that drives more than i_max below the rated speed a catch
    /// of a rotor faster than that exceeds the current limit: a warning naming the speed.
    fn check_flying(&self) -> Option<String> {
        let a = self.drive.params();
        if a.startup.mode == StartupMode::Direct || a.startup.flying_start == FlyingStart::Off {
            return None;
        }
        let w = FlyingCoeffs::new(a).first_pulse_limit();
        let w_rated = a.motor.omega_e_rated();
        if w >= w_rated {
            return None;
        }
        let rpm = 60.0 / core::f64::consts::TAU / a.motor.p();
        Some(format!(
            "flying start: one sample (control.Ts = {:e} s) of short circuit drives more than speed_ctrl.i_max = {:.3} A above {:.0} r/min (motor.n_rated = {:.0} r/min): a rotor caught faster than that draws more than the limit; a shorter control.Ts lowers it in proportion, or set startup.flying_start = off",
            a.control.t_s,
            a.speed.i_max,
            w * rpm,
            w_rated * rpm,
        ))
    }

    /// The supply check of the identified motor, with the u_dc present when the identification
    /// ends: a warning when the rated speed is out of reach, otherwise the reachable speed.
    fn identification_done(&self, t_k: f64) -> ModelEvent {
        let r = self.drive.identified();
        let mut m = self.params.motor;
        m.r_s = r.r_s;
        m.psi_f = r.psi_f;
        let u_dc = self.inputs.u_dc;
        let (warning, text) = match supply_check(&m, u_dc) {
            Err(e) | Ok(Some(e)) => (true, e),
            Ok(None) => (
                false,
                format!(
                    "the identified motor at u_dc = {u_dc} V reaches motor.n_rated = {:.1} r/min (about {:.0} r/min at rated current, no field weakening)",
                    m.n_rated * 60.0 / core::f64::consts::TAU,
                    reachable_speed(&m, u_dc) * 60.0 / core::f64::consts::TAU
                ),
            ),
        };
        ModelEvent {
            warning,
            category: "logController",
            text: format!("sample time {t_k:.6} s: identification done: {text}"),
        }
    }

    /// The first communication step's size against control.Ts: a warning when they differ
    /// (docs/design.md §5), raised once per instance.
    fn check_step_size(&mut self, h: f64) {
        self.step_size_checked = true;
        let t_s = self.t_s();
        let ratio = h / t_s;
        let n = ratio.round();
        if n == 1.0 && (ratio - n).abs() <= 1e-6 {
            return;
        }
        let held = if n >= 1.0 && (ratio - n).abs() <= 1e-6 * ratio {
            format!("each step processes {n:.0} samples with the inputs held over all of them")
        } else if ratio > 1.0 {
            format!(
                "h is not a multiple of control.Ts: a step processes {:.0} or {:.0} samples (ceil(h/Ts)) with the inputs held over them",
                ratio.floor(),
                ratio.ceil()
            )
        } else {
            format!(
                "h is shorter than control.Ts: only about one step in {:.1} processes a sample",
                1.0 / ratio
            )
        };
        self.events.push(ModelEvent {
            warning: true,
            category: "logController",
            text: format!(
                "communicationStepSize = {h:e} s differs from control.Ts = {t_s:e} s: {held}; use a communication step of {t_s:e} s, or set control.Ts = {h:e} s (a digital controller sampled at the master's rate)"
            ),
        });
    }
}

/// Highest mechanical speed (rad/s) at rated current within u_dc/√3 (no field weakening): where
/// back-EMF plus the resistive drop of the rated current use up the voltage.
fn reachable_speed(m: &MotorParams, u_dc: f64) -> f64 {
    let u_max = u_dc / 3f64.sqrt();
    (u_max - m.r_s * m.i_rated).max(0.0) / (m.psi_f * m.p())
}

/// The nameplate against the DC link (skipped while u_dc is not known, i.e. 0 or NaN): a rated
/// current that u_dc cannot drive through R_s is an error; a rated speed whose back-EMF exceeds
/// what u_dc can produce is a warning (returned) naming the reachable speed.
fn supply_check(m: &MotorParams, u_dc: f64) -> Result<Option<String>, String> {
    if u_dc.is_nan() || u_dc <= 0.0 {
        return Ok(None);
    }
    let u_max = u_dc / 3f64.sqrt();
    let i_max = u_max / m.r_s;
    if m.r_s > 0.0 && m.i_rated > i_max {
        return Err(format!(
            "parameter motor.i_rated = {} is invalid: it must be <= u_dc/sqrt(3)/motor.R_s = {i_max} A (u_dc = {u_dc} V cannot drive more current through motor.R_s = {} Ohm)",
            m.i_rated, m.r_s
        ));
    }
    let emf = m.psi_f * m.omega_e_rated();
    if emf > u_max {
        let rpm = 60.0 / core::f64::consts::TAU;
        let reach = reachable_speed(m, u_dc) * rpm;
        return Ok(Some(format!(
            "motor.n_rated = {:.1} r/min needs a back-EMF of {emf:.2} V, more than u_dc/sqrt(3) = {u_max:.2} V at u_dc = {u_dc} V: the drive can reach about {reach:.0} r/min at rated current (no field weakening)",
            m.n_rated * rpm
        )));
    }
    Ok(None)
}

impl Model for Controller {
    fn info() -> &'static ModelInfo {
        static INFO: ModelInfo = ModelInfo {
            model_identifier: "IfsmoController",
            model_name: "IfsmoController",
            description: "Sensorless SPMSM drive controller: improved full-order sliding-mode observer (Xu et al., IEEE Access 9, 2021), normalised gain-scheduled PLL, PI current and speed control, SVPWM",
            default_step: 1e-6,
            default_stop: 0.1,
            log_categories: crate::log_categories![(
                "logController",
                "controller supervision: lock, start-up, parameter changes"
            )],
        };
        &INFO
    }

    fn vars() -> &'static [Var<Self>] {
        VARS
    }

    fn validate(&self) -> Result<(), String> {
        self.params.validate().map_err(|e| e.to_string())?;
        self.check_supply().map(|_| ())
    }

    fn start(&mut self, t_start: f64) -> Result<(), String> {
        let warning = self.check_supply()?;
        let (drive, design) = Drive::with_design(self.params).map_err(|e| e.to_string())?;
        self.drive = drive;
        self.t_start = t_start;
        if let Some(d) = design {
            let a = self.drive.params();
            let rpm = 60.0 / core::f64::consts::TAU;
            let j = if d.j_known {
                format!("motor.J = {:e} kg.m2", d.j_design)
            } else {
                format!(
                    "motor.J unknown: speed PI designed for J >= {:e} kg.m2 (slower above it), start-up for {:e} kg.m2",
                    d.j_design, d.j_start
                )
            };
            self.events.push(ModelEvent {
                warning: false,
                category: "logController",
                text: format!(
                    "auto tuning for {:.0} r/min rated (designed up to {:.0} r/min): current loop {:.0} rad/s (kp {:.4} V/A, ki {:.4} V/(A.s)), observer k {:.2} V, EMF tracking {:.0} rad/s, Delta {:.4} A, PLL {:.0} rad/s, speed loop {:.1} rad/s (kp {:.4e} A.s/rad, ki {:.4e} A/rad), current limit {:.3} A; {j}; values in the tuned.* outputs",
                    self.params.motor.n_rated * rpm,
                    d.omega_max / self.params.motor.p() * rpm,
                    d.alpha_c,
                    a.current.kp,
                    a.current.ki,
                    a.observer.k,
                    d.m_bw,
                    a.observer.delta,
                    a.pll.lambda0,
                    d.alpha_s,
                    a.speed.kp,
                    a.speed.ki,
                    a.speed.i_max,
                ),
            });
        }
        let flying = self.check_flying();
        for text in [warning, self.check_sampling(), flying]
            .into_iter()
            .flatten()
        {
            self.events.push(ModelEvent {
                warning: true,
                category: "logController",
                text,
            });
        }
        Ok(())
    }

    fn apply_params(&mut self) -> Result<(), String> {
        self.drive
            .set_params(self.params)
            .map_err(|e| e.to_string())
    }

    fn time_resolution(&self) -> f64 {
        self.t_s()
    }

    /// Process every sample instant t_k = t_start + k·T_s in [t, t+h) (docs/design.md §5).
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        let t_s = self.t_s();
        // Sample k (at t_start + k·T_s) is processed when it lies strictly before t+h, i.e.
        // k < y; a relative 1e-6 of T_s absorbs rounding of t+h. (k is compared as a float:
        // counts stay far below 2^53, and an i64 converts in one instruction.)
        let y = (t + h - self.t_start) / t_s - 1e-6;
        if !self.step_size_checked {
            self.check_step_size(h);
        }
        // Inputs are held over the communication step: checked once, before any sample.
        let inputs = self
            .inputs
            .checked()
            .map_err(|e| StepError::Error(e.to_string()))?;
        while (self.drive.samples() as i64 as f64) < y {
            let before = self.drive.outputs().startup_phase;
            self.drive.step_checked(&inputs);
            let out = self.drive.outputs();
            let quiet = out.event.is_none() && out.startup_phase == before;
            if quiet && self.drive.id_event().is_none() {
                continue;
            }
            let (event, phase) = (out.event, out.startup_phase);
            let id_event = self.drive.id_event().copied();
            // the sample just processed ends at t_start + (its index + 1)·T_s
            let t_k = self.t_start + self.drive.samples() as f64 * t_s;
            if let Some(ev) = id_event {
                // one line per identification stage (value, uncertainty, time), and the reason
                // when it fails (followed by the fault event below)
                self.events.push(ModelEvent {
                    warning: matches!(ev, IdEvent::Failed(_) | IdEvent::Saliency { .. }),
                    category: "logController",
                    text: format!("sample time {t_k:.6} s: {ev}"),
                });
                if matches!(ev, IdEvent::Done { .. }) {
                    let done = self.identification_done(t_k);
                    self.events.push(done);
                }
            }
            if let Some(ev) = event {
                let text = format!("sample time {t_k:.6} s: {ev}");
                self.events.push(ModelEvent {
                    warning: true,
                    category: "logController",
                    text: text.clone(),
                });
                if ev.action == FaultAction::Stop {
                    return Err(StepError::Terminate(text));
                }
            } else if phase != before && self.events.len() < 64 {
                let name = |p: StartupPhase| {
                    STARTUP_PHASE
                        .items
                        .iter()
                        .find(|i| i.1 == p as i32)
                        .map_or("?", |i| i.0)
                };
                self.events.push(ModelEvent {
                    warning: false,
                    category: "logController",
                    text: format!(
                        "sample time {t_k:.6} s: start-up phase {} -> {}",
                        name(before),
                        name(phase)
                    ),
                });
            }
        }
        Ok(())
    }

    fn has_events(&self) -> bool {
        !self.events.is_empty()
    }

    fn drain_events(&mut self, sink: &mut dyn FnMut(ModelEvent)) {
        // taken, not drained: events are rare, and an emptied buffer would keep its heap
        for e in std::mem::take(&mut self.events) {
            sink(e);
        }
    }

    fn save_state(&self, w: &mut Vec<u8>) {
        self.drive.state().save(w);
        w.extend_from_slice(&self.t_start.to_le_bytes());
    }

    fn load_state(&mut self, r: &mut super::state_io::Reader) -> Result<(), String> {
        let s = DriveState::load(r)?;
        let t_start = r.f64()?;
        self.drive = Drive::new(self.params).map_err(|e| e.to_string())?;
        self.drive.set_state(s);
        self.t_start = t_start;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each Enumeration type of the table lists exactly the codes of its enum, in order.
    #[test]
    fn enumeration_items_are_the_codes() {
        fn same<E: Code>(t: &EnumType) {
            let items: Vec<i32> = t.items.iter().map(|i| i.1).collect();
            let codes: Vec<i32> = E::ALL.iter().map(|e| e.code()).collect();
            assert_eq!(items, codes, "{}", t.name);
        }
        same::<TuningMode>(&TUNING_MODE);
        same::<ObserverKind>(&OBSERVER_KIND);
        same::<StartupMode>(&STARTUP_MODE);
        same::<PllShaping>(&PLL_SHAPING);
        same::<FsmoSwitch>(&FSMO_SWITCH);
        same::<SpeedErrorUnit>(&SPEED_ERROR_UNIT);
        same::<IdStage>(&ID_STAGE);
        same::<LossOfLockAction>(&LOSS_OF_LOCK);
        same::<StartupPhase>(&STARTUP_PHASE);
        same::<FlyingStart>(&FLYING_START);
        same::<SafeState>(&SAFE_STATE);
        same::<IfsmoSwitch>(&IFSMO_SWITCH);
        same::<IfsmoSurface>(&IFSMO_SURFACE);
        same::<PllSelect>(&PLL_SELECT);
    }
}
