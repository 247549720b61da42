//! The sensorless drive: observer + PLL + speed and current control, sampled at T_s.
//!
//! One call of [`Drive::step`] is one controller sample k:
//!
//! 1. the measured phase currents i(t_k) are transformed to α-β and, with θ̂(t_k), to d-q;
//! 2. the speed PI and the current PIs compute the voltage command for the interval
//!    [t_k+1, t_k+2] (a one-sample computation delay, as in a real drive, docs/design.md §5);
//!    the inverse Park angle is θ̂(t_k) + ω̂·(0.5 + n_delay)·T_s when delay compensation is on;
//! 3. the observer and the PLL advance from t_k to t_k+1 with the voltage applied over
//!    [t_k, t_k+1], which is the command of the previous sample;
//! 4. the outputs describe t_k+1: θ̂, ω̂, ê at t_k+1 and the voltage for the next interval.
//!
//! Parameters ([`DriveParams`]) and state ([`DriveState`]) are separate: [`Drive::set_params`]
//! validates a new configuration and replaces the coefficients, never the state.

use super::flying::{FlyStep, FlyingCoeffs, FlyingState};
use super::ident::{IdEvent, IdResult, IdStage, IdentCoeffs, IdentState};
use super::lock::LockCheck;
use super::modulation::{limit_to_circle, svpwm, svpwm_limit, voltage_mode};
use super::observer::{ObserverCoeffs, ObserverState};
use super::params::{DriveParams, Kernels, ObserverKind, PllSelect, StartupMode};
use super::pi::{current_pi, speed_error, speed_pi, CurrentPiState, SpeedPiState};
use super::pll::{PllCoeffs, PllMode, PllState, Rotations};
use super::sensor_cal::{CalStep, SensorCalCoeffs, SensorCalState};
use super::speed_noise::{SpeedNoiseCoeffs, SpeedNoiseState};
use super::speed_observer::{SpeedObserverCoeffs, SpeedObserverState};
use super::start_ref::{StartRefCoeffs, StartRefState};
pub use super::startup::StartupPhase;
use super::startup::{Command, FaultEvent, Observation, StartupCoeffs, StartupState};
use super::tuning::{self, Design};
use crate::numeric::check::ParamError;
use crate::numeric::math::fastmath::{clamp, sign};
use crate::numeric::math::frames::{
    clarke, inv_clarke, inv_park, park, wrap_pi, AlphaBeta, CosSin, Dq,
};
use core::fmt;
use core::ops::ControlFlow;

pub mod state_io;

/// cos/sin of θ̂ are recomputed with `sin_cos` every this many samples (rotated in between).
const RESYNC: u64 = 64;

/// Inputs of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveInputs {
    /// Measured phase currents i_a, i_b, i_c (A).
    pub i_abc: [f64; 3],
    /// DC-link voltage u_dc (V).
    pub u_dc: f64,
    /// Mechanical speed reference ω_m* (rad/s).
    pub speed_ref: f64,
    /// false: zero voltage, controller and observer held in reset.
    pub enable: bool,
}

impl Default for DriveInputs {
    fn default() -> Self {
        Self {
            i_abc: [0.0; 3],
            u_dc: 300.0,
            speed_ref: 0.0,
            enable: true,
        }
    }
}

/// A rejected input value (NaN or ±Inf): names the input; the state is left untouched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputError {
    pub name: &'static str,
    pub value: f64,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "input {} = {} is not a finite number; the sample was not processed",
            self.name, self.value
        )
    }
}

impl std::error::Error for InputError {}

/// Inputs that passed [`DriveInputs::checked`]: all finite. A master that holds its inputs over
/// many samples checks them once and steps with [`Drive::step_checked`]. (A borrow: the check
/// copies nothing.)
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckedInputs<'a>(&'a DriveInputs);

impl CheckedInputs<'_> {
    pub fn get(&self) -> &DriveInputs {
        self.0
    }
}

impl DriveInputs {
    /// The inputs, once checked to be finite.
    #[inline]
    pub fn checked(&self) -> Result<CheckedInputs<'_>, InputError> {
        self.check()?;
        Ok(CheckedInputs(self))
    }

    /// Reject non-finite inputs before anything is computed.
    #[inline]
    pub fn check(&self) -> Result<(), InputError> {
        let [a, b, c] = self.i_abc;
        // one branch for the common case (the sum is finite iff every term is: s·0 = 0 then,
        // NaN otherwise); the slow path names the input
        let sum = a + b + c + self.u_dc + self.speed_ref;
        if sum * 0.0 == 0.0 {
            return Ok(());
        }
        self.check_named()
    }

    #[cold]
    fn check_named(&self) -> Result<(), InputError> {
        let named = [
            ("i_a", self.i_abc[0]),
            ("i_b", self.i_abc[1]),
            ("i_c", self.i_abc[2]),
            ("u_dc", self.u_dc),
            ("speed_ref", self.speed_ref),
        ];
        for (name, value) in named {
            if !value.is_finite() {
                return Err(InputError { name, value });
            }
        }
        Ok(())
    }
}

/// Everything the drive reports after a sample (the outputs of docs/design.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveOutputs {
    /// Phase voltage commands, star-point referenced (V).
    pub u_abc: [f64; 3],
    /// Voltage command in α-β (V).
    pub u_ab: AlphaBeta,
    /// Centred SVPWM duty cycles in [0, 1].
    pub duty: [f64; 3],
    /// Estimated electrical angle θ̂_e (rad) in [0, 2π).
    pub theta_est: f64,
    /// Estimated electrical speed ω̂_e (rad/s).
    pub omega_est: f64,
    /// Estimated mechanical speed ω̂_m = ω̂_e/p (rad/s).
    pub speed_est: f64,
    /// Estimated back-EMF ê (V).
    pub e_ab_est: AlphaBeta,
    /// Measured current in the estimated frame (A).
    pub i_dq: Dq,
    /// Current references (A).
    pub i_dq_ref: Dq,
    /// The estimate passed the lock check.
    pub observer_locked: bool,
    pub startup_phase: StartupPhase,
    /// The inverter must switch over the interval the voltage outputs are for; false: all six
    /// switches off (the voltage outputs are then 0 and the duties 0.5, which a plant that
    /// cannot open its switches takes as a short circuit).
    pub pwm_enable: bool,
    /// A supervision fault detected in this sample (loss of lock, stall, failed start,
    /// identification).
    pub event: Option<FaultEvent>,
}

impl Default for DriveOutputs {
    fn default() -> Self {
        Self {
            u_abc: [0.0; 3],
            u_ab: AlphaBeta::ZERO,
            duty: [0.5; 3],
            theta_est: 0.0,
            omega_est: 0.0,
            speed_est: 0.0,
            e_ab_est: AlphaBeta::ZERO,
            i_dq: Dq::default(),
            i_dq_ref: Dq::default(),
            observer_locked: false,
            startup_phase: StartupPhase::Stopped,
            pwm_enable: false,
            event: None,
        }
    }
}

/// All state of the drive (plain data: clone it to save, assign it to restore).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveState {
    /// Samples processed since the start (time = t_start + k·T_s).
    pub k: u64,
    pub observer: ObserverState,
    pub pll: PllState,
    pub speed_pi: SpeedPiState,
    pub current_pi: CurrentPiState,
    /// Voltage applied over the current sample interval (the previous command) (V).
    pub u_applied: AlphaBeta,
    /// Consecutive samples for which the lock check passed.
    pub lock_count: u32,
    /// Consecutive samples in the PLL's θ̂ = θ + π equilibrium (corrected at the lock time).
    pub mirror_count: u32,
    /// Speed reference after the slew-rate limit (rad/s mechanical).
    pub speed_cmd: f64,
    /// Start-up sequencer (if_ramp) and supervision.
    pub startup: StartupState,
    /// Self-commissioning (identify).
    pub ident: IdentState,
    /// What the identification measured or found in the last sample (kept apart from the
    /// outputs, which every sample writes; not part of a saved FMU state).
    pub id_event: Option<IdEvent>,
    /// Outputs of the last sample.
    pub out: DriveOutputs,
    /// Speed observer and start reference (`speed_obs.enable`, `start_ref.enable`).
    pub speed_obs: SpeedObserverState,
    pub start_ref: StartRefState,
    /// The current sensors' offset calibration (`control.offset_cal`).
    pub sensor_cal: SensorCalState,
    /// The flying start (phase `Catch`).
    pub flying: FlyingState,
    /// A salient rotor: what the observer's last step took for its inputs.
    pub salient: SalientPrev,
    /// The speed estimate's noise and the speed PI's bandwidth scale (`speed_ctrl.noise_limit`).
    pub speed_noise: SpeedNoiseState,
}

/// A salient rotor's observer: the last sample's values its corrections over the interval
/// that has just ended need (all 0 where the estimator was reset).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SalientPrev {
    /// The measured current (A) and its q component in the frame estimated then (A).
    pub i_ab: AlphaBeta,
    pub i_q: f64,
    /// The electrical speed the step's cross term used (rad/s).
    pub omega: f64,
}

impl crate::numeric::persist::Persist for SalientPrev {
    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in [
            &mut self.i_ab.alpha,
            &mut self.i_ab.beta,
            &mut self.i_q,
            &mut self.omega,
        ] {
            f(x);
        }
    }
}

impl DriveState {
    /// Everything back to the initial state except the sample counter and the current sensors' offsets.
    fn hold_in_reset(&mut self) {
        *self = Self {
            k: self.k,
            // the current sensors' offsets are the sensors', not the drive's
            sensor_cal: self.sensor_cal,
            // and the rotor may still turn when the drive is enabled again
            startup: StartupState {
                spun: self.startup.spun,
                ..StartupState::default()
            },
            ..Self::default()
        };
    }

    /// Observer, PLL, controllers and lock back to their initial state; the sample counter and
    /// the start-up sequencer are kept.
    fn reset_estimator(&mut self) {
        *self = Self {
            k: self.k,
            startup: self.startup,
            ident: self.ident,
            // the current sensors' offsets are the sensors', not the estimator's
            sensor_cal: self.sensor_cal,
            flying: self.flying,
            ..Self::default()
        };
    }
}

/// Derived per-sample coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Coeffs {
    observer: ObserverCoeffs,
    pll: PllCoeffs,
    p: f64,
    /// 1/p.
    inv_p: f64,
    /// Speed PI K₂·T_s (A per unit of speed error), current PIs ki·T_s (V/A).
    speed_ki_ts: f64,
    current_ki_ts: f64,
    /// The current PIs' proportional gains (V/A): `current.kp` on d, on q scaled by L_q/L_d
    /// (the same bandwidth on both axes of a salient rotor).
    current_kp: Dq,
    /// The lock check and its θ + π correction.
    lock: LockCheck,
    /// The rotation by ½ω̂T_s is used (PLL midpoint or delay compensation).
    need_half: bool,
    /// Which compiled variant of the sample serves this configuration (see [`SampleVariant`]).
    variant: SampleVariant,
    startup: StartupCoeffs,
    flying: FlyingCoeffs,
    /// L_q − L_d of the motor (H): 0 for a surface-mounted rotor.
    saliency: f64,
    /// (L_q − L_d)/L_d, and T_s times that (s).
    saliency_over_ld: f64,
    saliency_ts_over_ld: f64,
    /// With L_d < L_q: the largest |i_q| (A) on the MTPA curve within |i| ≤ i_max.
    i_q_mtpa_max: f64,
    ident: IdentCoeffs,
    /// `Kernels::Libm`: sin_cos every sample, no series.
    libm: bool,
    /// The speed observer and the start reference, when enabled (general instance only).
    speed_obs: Option<SpeedObserverCoeffs>,
    sensor_cal: Option<SensorCalCoeffs>,
    start_ref: Option<StartRefCoeffs>,
    /// The speed PI's noise limit, when on (general instance only).
    speed_noise: Option<SpeedNoiseCoeffs>,
}

/// The compiled variants of the sample. The plain ones are for configurations with none of the
/// optional stages but the I/f sequencer (no identification, libm kernels, blanking time, atan2
/// tracker; the IFSMO with the boundary layer and the normalised PLL with `asin` shaping), where
/// every other branch folds away.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SampleVariant {
    /// Plain, direct start, no half-sample rotation: the paper's configuration.
    Paper,
    /// Plain, direct start, with the half-sample rotation (the mid-interval detector or the
    /// delay compensation): auto tuning's, the FMU's defaults.
    Sampled,
    /// As `Sampled` with the I/f sequencer: the digital-10k profile.
    SampledIf,
    /// Everything else.
    General,
}

impl Coeffs {
    fn new(p: &DriveParams) -> Self {
        let t_s = p.control.t_s;
        let libm = p.control.kernels == Kernels::Libm;
        let need_half = p.pll.midpoint || p.control.delay_comp;
        let mode = match (p.observer.kind, p.pll.select) {
            (ObserverKind::SmoLpf, _) => PllMode::Atan2,
            (_, PllSelect::Normalised) => PllMode::Normalised,
            (_, PllSelect::Fixed) => PllMode::Fixed,
            (ObserverKind::Ifsmo, PllSelect::ByObserver) => PllMode::Normalised,
            (ObserverKind::Fsmo, PllSelect::ByObserver) => PllMode::Fixed,
        };
        let observer = ObserverCoeffs::new(&p.observer, &p.motor, t_s).with_libm(libm);
        let pll = PllCoeffs::new(
            p.pll,
            mode,
            p.motor.psi_f,
            t_s,
            p.observer.k / (p.observer.delta * p.motor.ld()),
            libm,
        );
        Self {
            observer,
            pll,
            libm,
            p: p.motor.pole_pairs as f64,
            inv_p: 1.0 / p.motor.pole_pairs as f64,
            speed_ki_ts: p.speed.ki * t_s,
            current_ki_ts: p.current.ki * t_s,
            current_kp: Dq::new(
                p.current.kp,
                if p.motor.saliency() != 0.0 {
                    p.current.kp * p.motor.lq() / p.motor.ld()
                } else {
                    p.current.kp
                },
            ),
            lock: LockCheck::new(&p.startup, p.motor.psi_f, t_s),
            need_half,
            variant: {
                let plain = !libm
                    && p.control.dead_time <= 0.0
                    && p.current.i_min <= 0.0
                    && mode != PllMode::Atan2
                    && observer.is_ifsmo_layer()
                    && pll.is_paper()
                    && !p.speed_obs.enable
                    && !p.start_ref.enable
                    && p.motor.saliency() == 0.0
                    && p.speed.noise_limit <= 0.0;
                match (plain, need_half, p.startup.mode) {
                    (true, false, StartupMode::Direct) => SampleVariant::Paper,
                    (true, true, StartupMode::Direct) => SampleVariant::Sampled,
                    (true, true, StartupMode::IfRamp) => SampleVariant::SampledIf,
                    _ => SampleVariant::General,
                }
            },
            startup: StartupCoeffs::new(&p.startup, p.motor.pole_pairs as f64, p.motor.psi_f, t_s)
                .with_low_speed(
                    if p.control.dead_time_comp {
                        p.control.dead_time
                    } else {
                        0.0
                    },
                    t_s,
                    p.speed.i_max,
                ),
            flying: FlyingCoeffs::new(p),
            saliency: p.motor.saliency(),
            saliency_over_ld: p.motor.saliency() / p.motor.ld(),
            saliency_ts_over_ld: t_s * p.motor.saliency() / p.motor.ld(),
            i_q_mtpa_max: mtpa_i_q_max(p.motor.psi_f, p.motor.saliency(), p.speed.i_max),
            ident: IdentCoeffs::new(
                t_s,
                p.motor.pole_pairs as f64,
                p.motor.i_rated,
                p.motor.n_rated,
                super::ident::Given::of(p),
            ),
            speed_obs: p
                .speed_obs
                .enable
                .then(|| SpeedObserverCoeffs::new(&p.speed_obs, &p.motor, &p.pll, t_s)),
            start_ref: p.start_ref.enable.then(|| StartRefCoeffs::new(p)),
            sensor_cal: p
                .control
                .offset_cal
                .active(p.tuning.mode)
                .then(|| SensorCalCoeffs::new(p.speed.i_max)),
            speed_noise: SpeedNoiseCoeffs::new(&p.speed, p.motor.pole_pairs as f64, t_s),
        }
    }
}

/// The sensorless drive controller.
#[derive(Clone, Debug)]
pub struct Drive {
    /// The configuration in use: as set in manual mode, with every gain derived from the motor
    /// data in auto mode (`tuning::active`).
    active: DriveParams,
    coeffs: Coeffs,
    state: DriveState,
}

impl Drive {
    /// Byte offset of the outputs of the last sample ([`Drive::outputs`]) inside a `Drive`: the
    /// FMI layer reads the per-sample outputs there without a call.
    pub const OUTPUTS_AT: usize = core::mem::offset_of!(Drive, state.out);
}

// `OUTPUTS_AT` is the place of a `DriveOutputs`, the value `outputs()` returns.
const _: fn(&Drive) -> &DriveOutputs = |d| &d.state.out;

/// Validate `params` and derive the configuration in use, with the auto-tuning design figures
/// (None in manual mode): what [`Drive::new`] builds on.
pub fn configure(params: &DriveParams) -> Result<(DriveParams, Option<Design>), ParamError> {
    params.validate()?;
    let (active, design) = tuning::active(params)?;
    active.validate().map_err(|e| match design {
        // a derived value out of its range: say where it came from
        Some(_) => ParamError {
            requirement: format!(
                "{} (derived by auto tuning from motor.*, control.Ts and tuning.*; check those, or set tuning.mode = manual)",
                e.requirement
            ),
            ..e
        },
        None => e,
    })?;
    Ok((active, design))
}

impl Drive {
    /// A drive in its initial state, or the first invalid parameter.
    pub fn new(params: DriveParams) -> Result<Self, ParamError> {
        Self::with_design(params).map(|(d, _)| d)
    }

    /// [`Drive::new`], also returning the auto-tuning design figures (None in manual mode).
    pub fn with_design(params: DriveParams) -> Result<(Self, Option<Design>), ParamError> {
        let (active, design) = configure(&params)?;
        let drive = Self {
            coeffs: Coeffs::new(&active),
            active,
            state: DriveState::default(),
        };
        Ok((drive, design))
    }

    /// The configuration in use (in auto mode, with every gain derived from the motor data; the
    /// configuration as set stays with the caller).
    pub fn params(&self) -> &DriveParams {
        &self.active
    }

    /// Replace the configuration (validated first); the state is kept as it is.
    pub fn set_params(&mut self, params: DriveParams) -> Result<(), ParamError> {
        let (mut active, _) = configure(&params)?;
        // the identified values in use so far stay in use
        let r = self.state.ident.in_use;
        let given = super::ident::Given::of(&params);
        if r.level > 0 && params.startup.mode == StartupMode::Identify {
            active = configure(&identified(&active, &r, &given))?.0;
        }
        // the identification tests J unless the user gave it
        self.install(active, given);
        Ok(())
    }

    /// Use `active` from now on; `given` is what the user gave (the identification tests J
    /// unless it is given, whatever J the configuration in use was designed for).
    fn install(&mut self, active: DriveParams, given: super::ident::Given) {
        self.coeffs = Coeffs::new(&active);
        self.coeffs.ident.given = given;
        self.active = active;
    }

    /// Apply the identified values at their level (after a stage finished, or a restored
    /// state). A derived value out of range ends identification with its message.
    fn apply_identified(&mut self) -> Option<IdEvent> {
        let st = &mut self.state;
        let r = st.ident.result;
        st.ident.in_use = r;
        let given = self.coeffs.ident.given;
        match configure(&identified(&self.active, &r, &given)) {
            Ok((active, _)) => {
                self.install(active, given);
                None
            }
            Err(e) => {
                st.ident.stage = IdStage::Failed;
                Some(IdEvent::Failed(super::ident::IdFail::Implausible {
                    name: e.name,
                    value: e.value,
                    limit: f64::NAN,
                }))
            }
        }
    }

    pub fn state(&self) -> &DriveState {
        &self.state
    }

    /// Restore a saved state (e.g. an FMU state) into a drive built from the same parameters:
    /// the identified values that were in use when it was saved are in use again (values
    /// identified but not yet applied are applied by the next sample, as they would have been).
    pub fn set_state(&mut self, state: DriveState) {
        self.state = state;
        let r = self.state.ident.in_use;
        if self.active.startup.mode == StartupMode::Identify && r.level > 0 {
            let given = self.coeffs.ident.given;
            if let Ok((active, _)) = configure(&identified(&self.active, &r, &given)) {
                self.install(active, given);
            }
        }
    }

    /// Back to the initial state, sample counter included.
    pub fn reset(&mut self) {
        self.state = DriveState::default();
    }

    /// Outputs of the last processed sample.
    pub fn outputs(&self) -> &DriveOutputs {
        &self.state.out
    }

    /// Samples processed so far.
    pub fn samples(&self) -> u64 {
        self.state.k
    }

    /// Process one sample. Non-finite inputs are rejected and leave the state untouched.
    #[inline]
    pub fn step(&mut self, inp: &DriveInputs) -> Result<&DriveOutputs, InputError> {
        inp.check()?;
        Ok(self.step_finite(inp))
    }

    /// Process one sample with inputs checked beforehand (no per-sample validation).
    #[inline]
    pub fn step_checked(&mut self, inp: &CheckedInputs<'_>) -> &DriveOutputs {
        self.step_finite(inp.get())
    }

    /// One sample with finite inputs.
    #[inline]
    fn step_finite(&mut self, inp: &DriveInputs) -> &DriveOutputs {
        if let Some(cal) = self.coeffs.sensor_cal {
            return self.step_calibrated(cal, inp);
        }
        self.step_variant(inp)
    }

    /// One sample behind the current sensors' offset calibration: the drive runs on the
    /// corrected currents, disabled while a window is being measured before the first pulse; an
    /// implausible offset stops it (zero voltage until `enable` goes false, as any fault).
    fn step_calibrated(&mut self, cal: SensorCalCoeffs, inp: &DriveInputs) -> &DriveOutputs {
        // running (enabled, calibrated): the offsets subtracted, nothing measured
        let c = &mut self.state.sensor_cal;
        if inp.enable && c.valid {
            c.n = 0;
            let corrected = DriveInputs {
                i_abc: cal.correct(c, inp.i_abc),
                ..*inp
            };
            return self.step_variant(&corrected);
        }
        // a latched fault waits for enable = false with the offsets it has
        let latched = self.state.startup.phase == StartupPhase::Fault && inp.enable;
        let step = if latched {
            CalStep::Run(cal.correct(&self.state.sensor_cal, inp.i_abc))
        } else {
            cal.step(&mut self.state.sensor_cal, inp.i_abc, inp.enable)
        };
        let (i_abc, enable, bad) = match step {
            CalStep::Run(i) => (i, inp.enable, None),
            CalStep::Hold(i) => (i, false, None),
            CalStep::Implausible(x, v) => (inp.i_abc, false, Some((x as u8, v, cal.limit))),
        };
        let corrected = DriveInputs {
            i_abc,
            enable,
            ..*inp
        };
        self.step_variant(&corrected);
        if let Some(offset) = bad {
            let st = &mut self.state;
            st.startup.phase = StartupPhase::Fault;
            st.out.startup_phase = StartupPhase::Fault;
            st.out.event = Some(FaultEvent {
                kind: super::startup::FaultKind::SensorOffset,
                action: super::startup::FaultAction::Stop,
                restarts: st.startup.restarts,
                speed_est: st.out.speed_est,
                speed_ref: inp.speed_ref,
                offset: Some(offset),
            });
        }
        &self.state.out
    }

    #[inline]
    fn step_variant(&mut self, inp: &DriveInputs) -> &DriveOutputs {
        match self.coeffs.variant {
            SampleVariant::Paper => self.step_in::<true, false, false>(inp),
            SampleVariant::Sampled => self.step_in::<true, true, false>(inp),
            SampleVariant::SampledIf => self.step_in::<true, true, true>(inp),
            SampleVariant::General => self.step_in::<false, false, false>(inp),
        }
    }

    /// One sample; `PLAIN`: one of the plain [`SampleVariant`]s, the optional stages' branches
    /// compiled out; with `PLAIN`, `HALF` is `coeffs.need_half` and `SEQ` the I/f sequencer
    /// (`startup.mode = if_ramp`, only with `HALF`); in the general variant both are unused.
    /// Its phases, in order: 0. identification and the start-up sequencer, 1. measurement,
    /// 2. control and modulation, 3. observer and PLL, 4. supervision, then the outputs.
    fn step_in<const PLAIN: bool, const HALF: bool, const SEQ: bool>(
        &mut self,
        inp: &DriveInputs,
    ) -> &DriveOutputs {
        let mut applied_event = None;
        if !PLAIN
            && self.state.ident.result.level != self.state.ident.in_use.level
            && self.active.startup.mode == StartupMode::Identify
        {
            applied_event = self.apply_identified();
            applied_event = applied_event.or(self.after_identified_applied());
        }
        let st = &mut self.state;
        let c = &self.coeffs;
        let prm = &self.active;
        // the settings `PLAIN` excludes
        let libm = !PLAIN && c.libm;

        if !inp.enable {
            st.hold_in_reset();
            st.k += 1;
            return &st.out;
        }

        // 0. identification (startup.mode = identify): at standstill and in its own I/f spin
        //    it commands the voltage; later it holds the speeds of its tests in closed loop
        let identify = !PLAIN && prm.startup.mode == StartupMode::Identify;
        let mut speed_ref_in = inp.speed_ref;
        if identify {
            match Self::identify_sample(prm, c, st, inp, applied_event) {
                ControlFlow::Break(()) => return &st.out,
                ControlFlow::Continue(Some(w)) => speed_ref_in = w,
                ControlFlow::Continue(None) => {}
            }
        }
        // 0. start-up sequencer: what the current control does in this sample
        let if_ramp = if PLAIN {
            SEQ
        } else {
            prm.startup.mode == StartupMode::IfRamp || identify
        };
        if !PLAIN && if_ramp {
            st.startup.omega_low = c.startup.omega_low(inp.u_dc);
        }
        let mut cmd = if if_ramp {
            c.startup.pre(&mut st.startup, speed_ref_in)
        } else {
            Command::Closed
        };
        if let Command::Catch { .. } | Command::Coast = cmd {
            cmd = match Self::catch_sample(c, st, inp, cmd, speed_ref_in) {
                ControlFlow::Break(gates) => return Self::gates_only(st, gates),
                ControlFlow::Continue(cmd) => cmd,
            };
        }
        match cmd {
            Command::Off => return Self::gates_only(st, false),
            Command::Short => return Self::gates_only(st, true),
            _ => {}
        }

        // 1. measurement at t_k
        let m = Measured::at(prm, st, inp, libm);

        // 2. control in the frame of the command → u_dq*, then inverse Park at the angle of the
        //    interval the command is applied in
        let ctl = match cmd {
            Command::Align { theta, i } => forced_control(prm, &m, theta, i, 0.0, Dq::default()),
            Command::OpenLoop { theta, omega, i } => {
                let su = &mut st.startup;
                let ctl =
                    forced_control(prm, &m, theta, i, omega, Dq::new(su.if_int_d, su.if_int_q));
                let ki = if su.resumed {
                    0.0
                } else {
                    prm.startup.if_integral
                };
                if ki > 0.0 && ctl.u_dq.norm() < m.u_max {
                    // integrate while the voltage is not limited (anti-windup)
                    su.if_int_d += ki * prm.control.t_s * (ctl.i_ref.d - ctl.i_dq.d);
                    su.if_int_q += ki * prm.control.t_s * (ctl.i_ref.q - ctl.i_dq.q);
                }
                ctl
            }
            Command::Handover { .. } | Command::Closed => {
                Self::closed_control::<PLAIN>(prm, c, st, cmd, &m, speed_ref_in)
            }
            Command::Off | Command::Short | Command::Catch { .. } | Command::Coast => {
                unreachable!("handled above")
            }
        };
        let rot = Self::rotations::<PLAIN, HALF>(prm, c, st, m.omega_k, libm);
        let u_obs = Self::command_voltage::<PLAIN, HALF>(prm, st, inp, &ctl, m.omega_k, rot, libm);

        // 3. observer and PLL from t_k to t_k+1
        Self::estimate::<PLAIN, HALF>(c, st, &m, rot, cmd, speed_ref_in, ctl.i_dq);

        // 4. supervision: the lock check and the θ + π correction (see super::lock).
        let sup = Self::supervise::<PLAIN>(
            prm,
            c,
            st,
            libm,
            if_ramp,
            identify,
            speed_ref_in,
            &ctl,
            m.i_ab,
        );

        st.k += 1;
        let out = &mut st.out;
        out.theta_est = st.pll.theta;
        out.omega_est = st.pll.omega;
        out.speed_est = st.pll.omega * c.inv_p;
        out.e_ab_est = st.observer.e_hat;
        out.observer_locked = sup.locked;
        out.startup_phase = sup.phase;
        out.pwm_enable = true;
        out.event = sup.event;
        if identify {
            st.id_event = sup.id_event.or(applied_event);
            if let Some(IdEvent::Failed(_)) = st.id_event {
                st.out.event = Some(identification_fault(st));
            }
        }
        st.u_applied = u_obs;
        &st.out
    }

    /// A sample without current control, the estimator held in reset: all gates off, or (`short`)
    /// the three lower switches on (zero voltage, duty 0).
    fn gates_only(st: &mut DriveState, short: bool) -> &DriveOutputs {
        st.reset_estimator();
        st.k += 1;
        st.out = DriveOutputs {
            startup_phase: st.startup.phase,
            pwm_enable: short,
            duty: if short { [0.0; 3] } else { [0.5; 3] },
            ..DriveOutputs::default()
        };
        &st.out
    }

    /// Phase 0, the flying start (phases `Catch` and `Coast`, [`super::flying`]): `Break(short)`
    /// when the sample is the catch's (gates off, or the lower switches on for a pulse or the
    /// shorted safe state); else the command of the phase the catch's result has entered, the
    /// observer and the PLL preset to a caught rotor.
    #[inline(never)]
    fn catch_sample(
        c: &Coeffs,
        st: &mut DriveState,
        inp: &DriveInputs,
        cmd: Command,
        speed_ref_in: f64,
    ) -> ControlFlow<bool, Command> {
        let i_ab = clarke(inp.i_abc);
        let su = &c.startup;
        let cal = &st.sensor_cal;
        let noise = cal.measured.then_some(cal.noise);
        let step = match cmd {
            Command::Coast => {
                if su.safe_shorted() {
                    // shorted: every fault_time the gates open for the catch's wait
                    if !su.coast_over(&mut st.startup) {
                        return ControlFlow::Break(true);
                    }
                    su.recatch(&mut st.startup);
                    c.flying.begin(&mut st.flying, inp.u_dc, noise);
                    c.flying.step(&mut st.flying, i_ab)
                } else {
                    // gates off: the catch's wait every sample, in coast until the current stops
                    match c.flying.step(&mut st.flying, i_ab) {
                        FlyStep::Overspeed => {
                            c.flying.begin(&mut st.flying, inp.u_dc, noise);
                            return ControlFlow::Break(false);
                        }
                        FlyStep::Short => {
                            su.recatch(&mut st.startup);
                            FlyStep::Short
                        }
                        other => other,
                    }
                }
            }
            Command::Catch { begin } => {
                if begin {
                    c.flying.begin(&mut st.flying, inp.u_dc, noise);
                }
                c.flying.step(&mut st.flying, i_ab)
            }
            _ => return ControlFlow::Continue(cmd),
        };
        match step {
            FlyStep::Off => ControlFlow::Break(false),
            FlyStep::Short => ControlFlow::Break(true),
            FlyStep::Overspeed => {
                su.caught_overspeed(&mut st.startup);
                ControlFlow::Break(su.safe_shorted())
            }
            FlyStep::AtRest => {
                su.caught_at_rest(&mut st.startup);
                ControlFlow::Continue(su.pre(&mut st.startup, speed_ref_in))
            }
            FlyStep::Caught { theta, omega } => {
                // the estimator at the caught rotor: θ̂, ω̂, the EMF they give, the measured
                // current; over the interval now beginning the gates are off and no current
                // flows, so the terminal voltage the observer sees is that EMF
                let psi = su.psi_f;
                let (s, co) = theta.sin_cos();
                let e = AlphaBeta::new(-omega * psi * s, omega * psi * co);
                st.pll.theta = theta;
                st.pll.omega = omega;
                st.pll.sigma = sign(omega);
                st.observer.i_hat = i_ab;
                st.observer.e_hat = e;
                st.u_applied = e;
                st.speed_cmd = omega * c.inv_p;
                st.lock_count = 0;
                let next = su.caught(&mut st.startup, theta, omega);
                ControlFlow::Continue(next.unwrap_or_else(|| su.pre(&mut st.startup, speed_ref_in)))
            }
        }
    }

    /// Phase 0, identification (general variant, `startup.mode = identify`): `Break` when the
    /// sample is done (the outputs written), else the speed its closed-loop test holds, if any.
    #[inline(always)]
    fn identify_sample(
        prm: &DriveParams,
        c: &Coeffs,
        st: &mut DriveState,
        inp: &DriveInputs,
        applied_event: Option<IdEvent>,
    ) -> ControlFlow<(), Option<f64>> {
        let id = &mut st.ident;
        let running = !matches!(id.stage, IdStage::Done | IdStage::Failed);
        if inp.speed_ref == 0.0 && running {
            // no speed reference: identification waits (and starts over) at zero voltage
            st.hold_in_reset();
            st.k += 1;
            return ControlFlow::Break(());
        }
        if id.stage == IdStage::Off {
            c.ident.begin(id, inp.speed_ref.signum());
        }
        if id.stage == IdStage::Failed {
            st.reset_estimator();
            st.k += 1;
            st.out = DriveOutputs {
                startup_phase: StartupPhase::Fault,
                event: applied_event.map(|_| identification_fault(st)),
                ..DriveOutputs::default()
            };
            st.id_event = applied_event;
            return ControlFlow::Break(());
        }
        if id.stage.owns_voltage() {
            Self::identify_standstill(prm, c, st, inp);
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(c.ident.hold_speed(id, c.startup.omega_low(inp.u_dc)))
    }

    /// Phase 2 in the estimated frame (hand-over and closed loop): the speed PI (its reference
    /// ramped, or the hand-over's) and the current PIs with their feedforward.
    #[inline(always)]
    fn closed_control<const PLAIN: bool>(
        prm: &DriveParams,
        c: &Coeffs,
        st: &mut DriveState,
        cmd: Command,
        m: &Measured,
        speed_ref_in: f64,
    ) -> Controlled {
        let omega_k = m.omega_k;
        let i_dq = park(m.i_ab, m.cs_k);
        // with the speed observer, the EMF of its speed estimate (ê lags an acceleration)
        let e_ff = match (PLAIN, c.speed_obs) {
            (false, Some(_)) => Dq::new(0.0, prm.motor.psi_f * omega_k),
            _ => m.e_dq_k,
        };
        let ff = if prm.current.emf_feedforward {
            // u_d = R·i_d + L_d·di_d/dt − ω·L_q·i_q; on q the extended EMF of the observer
            // carries ω·(L_d − L_q)·i_d, so its cross term is ω·L_q·i_d (with the speed
            // observer's ψ_f·ω it is ω·L_d·i_d); both L_s for a round rotor
            let w_lq = omega_k * prm.motor.lq();
            let w_l_q_axis = match (PLAIN, c.speed_obs) {
                (false, Some(_)) => omega_k * prm.motor.ld(),
                _ => w_lq,
            };
            Dq::new(e_ff.d - w_lq * i_dq.q, e_ff.q + w_l_q_axis * i_dq.d)
        } else {
            Dq::default()
        };
        // the current for the acceleration of the ramped speed reference (A)
        let (speed_ref, i_d_ref, i_accel) = match cmd {
            Command::Handover {
                blend,
                speed_ref,
                first,
            } => {
                if first {
                    Self::bumpless_handover(prm, c, st, m, i_dq, ff, speed_ref);
                }
                st.speed_cmd = speed_ref;
                st.start_ref = StartRefState::at(speed_ref);
                (speed_ref, st.startup.i_d0 * blend, 0.0)
            }
            _ => Self::speed_reference::<PLAIN>(prm, c, st, speed_ref_in),
        };
        // PI on the speed error plus the ramp's acceleration current
        let i_max = prm.speed.i_max;
        let x1 = speed_error(&prm.speed, speed_ref, omega_k, c.p, c.inv_p);
        let (kp, ki_ts) = Self::speed_gains::<PLAIN>(prm, c, st);
        let i_q_ref = clamp(
            speed_pi(&prm.speed, &mut st.speed_pi, x1, kp, ki_ts) + i_accel,
            -i_max,
            i_max,
        );
        // a salient rotor (L_d < L_q): the d current of the least current per torque (MTPA),
        // i_q within the limit |i| ≤ i_max on that curve
        let (i_d_ref, i_q_ref) = if !PLAIN && c.saliency > 0.0 {
            let i_q = clamp(i_q_ref, -c.i_q_mtpa_max, c.i_q_mtpa_max);
            (i_d_ref + mtpa_i_d(prm.motor.psi_f, c.saliency, i_q), i_q)
        } else {
            (i_d_ref, i_q_ref)
        };
        // the smallest current vector (`current_ctrl.i_min`): the d axis supplies the rest,
        // negative; the handover blends i_d from the open loop's to it (no step at its end)
        let i_min = prm.current.i_min;
        let i_d_ref = if !PLAIN && i_min > 0.0 {
            let need = i_min * i_min - i_q_ref * i_q_ref;
            let i_d_min = if need > 0.0 { -need.sqrt() } else { 0.0 };
            match cmd {
                Command::Handover { blend, .. } => i_d_ref + (1.0 - blend) * i_d_min,
                _ => i_d_ref.min(i_d_min),
            }
        } else {
            i_d_ref
        };
        let i_ref = Dq::new(i_d_ref, i_q_ref);
        let u = current_pi(
            c.current_kp,
            &mut st.current_pi,
            i_ref,
            i_dq,
            ff,
            m.u_max,
            c.current_ki_ts,
        );
        Controlled {
            cs_c: m.cs_k,
            omega_c: omega_k,
            i_dq,
            i_ref,
            u_dq: u,
            speed_loop: Some((i_q_ref, x1)),
        }
    }

    /// The first hand-over sample, bumpless: the open-loop current reference and voltage of
    /// this sample, expressed in the estimated frame, become the initial references and the
    /// controllers' integrators.
    #[inline(always)]
    fn bumpless_handover(
        prm: &DriveParams,
        c: &Coeffs,
        st: &mut DriveState,
        m: &Measured,
        i_dq: Dq,
        ff: Dq,
        speed_ref: f64,
    ) {
        let su = &mut st.startup;
        let cs_f = CosSin::of(su.theta_f);
        let i_f = park(m.i_ab, cs_f);
        let u_f = open_loop_voltage(
            prm,
            Dq::new(su.i_ol, 0.0),
            i_f,
            su.omega_f,
            Dq::new(su.if_int_d, su.if_int_q),
            m.u_max,
        );
        let delta = CosSin::of(su.theta_f - m.theta_k);
        let rot = |v: Dq| {
            let r = inv_park(v, delta);
            Dq::new(r.alpha, r.beta)
        };
        let i0 = rot(Dq::new(su.i_ol, 0.0));
        let u0 = rot(u_f);
        su.i_d0 = i0.d;
        let kp = c.current_kp;
        st.current_pi.integral = Dq::new(
            u0.d - kp.d * (i0.d - i_dq.d) - ff.d,
            u0.q - kp.q * (i0.q - i_dq.q) - ff.q,
        );
        let x1 = speed_error(&prm.speed, speed_ref, m.omega_k, c.p, c.inv_p);
        st.speed_pi.integral = i0.q - Self::speed_gains::<false>(prm, c, st).0 * x1;
    }

    /// The speed PI's k_p and k_i·T_s in use: the design's, or both scaled for the speed
    /// estimate's measured noise (k_p by s, k_i by s²: the bandwidth by s).
    #[inline(always)]
    fn speed_gains<const PLAIN: bool>(
        prm: &DriveParams,
        c: &Coeffs,
        st: &DriveState,
    ) -> (f64, f64) {
        match (PLAIN, &c.speed_noise) {
            (false, Some(_)) => {
                let s = st.speed_noise.scale;
                (prm.speed.kp * s, c.speed_ki_ts * s * s)
            }
            _ => (prm.speed.kp, c.speed_ki_ts),
        }
    }

    /// The closed loop's speed reference: slew-rate limited (with the current its acceleration
    /// needs) or the start reference's, plus the speed observer's load current. Returns the
    /// reference, i_d* = 0 and the acceleration current (A).
    #[inline(always)]
    fn speed_reference<const PLAIN: bool>(
        prm: &DriveParams,
        c: &Coeffs,
        st: &mut DriveState,
        speed_ref_in: f64,
    ) -> (f64, f64, f64) {
        let t_s = prm.control.t_s;
        let mut i_accel = 0.0;
        let mut r = prm.speed.ramp_rate;
        if !PLAIN
            && matches!(st.ident.stage, IdStage::InertiaUp | IdStage::InertiaDown)
            && prm.startup.mode == StartupMode::Identify
        {
            r = r.min(c.ident.inertia_ramp(st.startup.omega_low));
        }
        if r > 0.0 {
            let dv = r * t_s;
            let step = clamp(speed_ref_in - st.speed_cmd, -dv, dv);
            st.speed_cmd += step;
            // the current the ramp's acceleration needs, while the estimate is trusted
            // (through zero speed it is not, and the PI alone acts)
            if st.out.observer_locked {
                i_accel = prm.speed.accel_ff * (step / t_s);
            }
        } else {
            st.speed_cmd = speed_ref_in;
        }
        if let (false, Some(sr)) = (PLAIN, &c.start_ref) {
            (st.speed_cmd, i_accel) = sr.step(&mut st.start_ref, speed_ref_in);
        }
        if let (false, Some(so)) = (PLAIN, &c.speed_obs) {
            i_accel += so.load_current(&st.speed_obs);
        }
        (st.speed_cmd, 0.0, i_accel)
    }

    /// Rotations by ½ω̂T_s and ω̂T_s, shared by the PLL's mid-interval detector, the observer's
    /// EMF model and (closed loop, one sample of delay) the delay compensation.
    #[inline(always)]
    fn rotations<const PLAIN: bool, const HALF: bool>(
        prm: &DriveParams,
        c: &Coeffs,
        st: &DriveState,
        omega_k: f64,
        libm: bool,
    ) -> Rotations {
        let t_s = prm.control.t_s;
        let need_half = if PLAIN { HALF } else { c.need_half };
        let (half, full) = if libm {
            let x = omega_k * t_s;
            (CosSin::of(0.5 * x), CosSin::of(x))
        } else if need_half {
            let half = c.pll.half_sample(&st.pll);
            (half, half.double())
        } else {
            // (the half-sample rotation is not used)
            (CosSin::IDENTITY, CosSin::small(omega_k * t_s))
        };
        Rotations { half, full }
    }

    /// The end of phase 2: the voltage command in α-β at the angle of the interval it is
    /// applied in (delay compensation), its modulation and the outputs known so far. Returns
    /// the voltage the observer is fed in the next sample.
    #[inline(always)]
    fn command_voltage<const PLAIN: bool, const HALF: bool>(
        prm: &DriveParams,
        st: &mut DriveState,
        inp: &DriveInputs,
        ctl: &Controlled,
        omega_k: f64,
        rot: Rotations,
        libm: bool,
    ) -> AlphaBeta {
        let t_s = prm.control.t_s;
        let delay_comp = (!PLAIN || HALF) && prm.control.delay_comp;
        let (half, full) = (rot.half, rot.full);
        let omega_c = ctl.omega_c;
        let cs_inv = if delay_comp {
            let x = omega_c * (0.5 + prm.control.n_delay) * t_s;
            let rot = if libm {
                CosSin::of(x)
            } else if omega_c == omega_k && prm.control.n_delay == 1.0 {
                full.plus(half)
            } else {
                CosSin::small(x)
            };
            ctl.cs_c.plus(rot)
        } else {
            ctl.cs_c
        };
        let i_ref = ctl.i_ref;
        let u_cmd = inv_park(ctl.u_dq, cs_inv);
        let (u_abc, duty, u_obs) =
            modulate(prm, !PLAIN, u_cmd, || inv_park(i_ref, cs_inv), inp.u_dc);
        // the outputs known so far (the rest below)
        st.out.u_abc = u_abc;
        st.out.u_ab = u_cmd;
        st.out.duty = duty;
        st.out.i_dq = ctl.i_dq;
        st.out.i_dq_ref = i_ref;
        u_obs
    }

    /// Phase 3: the observer and the PLL from t_k to t_k+1, and the speed observer in closed
    /// loop (in align and I/f the PLL alone, as without it).
    #[inline(always)]
    fn estimate<const PLAIN: bool, const HALF: bool>(
        c: &Coeffs,
        st: &mut DriveState,
        m: &Measured,
        rot: Rotations,
        cmd: Command,
        speed_ref_in: f64,
        i_dq: Dq,
    ) {
        let omega_k = m.omega_k;
        // a salient rotor's stator model in α-β (docs/salient.md):
        // u = R·i + L_d·di/dt + ω·(L_q − L_d)·J·i + E_ex·q̂, J·i = (−i_β, i_α), with the extended
        // EMF E_ex = ω·ψ_a + (L_q − L_d)·di_q/dt. The observer (on L_d) is fed
        // u − ω·(L_q − L_d)·J·i; in hand-over and closed loop its prediction î_k is corrected
        // for the interval that has just ended before it meets i_k: the current change
        // (L_q − L_d)·Δi_q·q̂/L_d (its EMF is then ω·ψ_a alone: a current transient neither
        // shrinks it nor turns it over), and the cross term at the interval's mean current
        // where the step took the current at its start.
        let u_obs = if !PLAIN && c.saliency != 0.0 {
            let cs = m.cs_k;
            let i_q = -m.i_ab.alpha * cs.sin + m.i_ab.beta * cs.cos;
            let prev = &mut st.salient;
            if let Command::Handover { .. } | Command::Closed = cmd {
                let di = (i_q - prev.i_q) * c.saliency_over_ld;
                let d_ab = (m.i_ab - prev.i_ab) * (0.5 * prev.omega * c.saliency_ts_over_ld);
                let ih = &mut st.observer.i_hat;
                *ih = AlphaBeta::new(
                    ih.alpha + di * cs.sin - d_ab.beta,
                    ih.beta - di * cs.cos + d_ab.alpha,
                );
            }
            // the cross term's speed: in align and I/f the forced frame's (the rotor follows
            // it; the PLL's estimate is still converging, and with a large d current its error
            // times (L_q − L_d)·i would outweigh the EMF), else the estimate's
            let omega = match cmd {
                Command::Align { .. } => 0.0,
                Command::OpenLoop { omega, .. } => omega,
                _ => omega_k,
            };
            *prev = SalientPrev {
                i_ab: m.i_ab,
                i_q,
                omega,
            };
            let w = omega * c.saliency;
            AlphaBeta::new(
                st.u_applied.alpha + w * m.i_ab.beta,
                st.u_applied.beta - w * m.i_ab.alpha,
            )
        } else {
            st.u_applied
        };
        c.observer
            .step_rot::<PLAIN>(&mut st.observer, m.i_ab, u_obs, omega_k, rot.full);
        let w_c = if !PLAIN && c.pll.mode == PllMode::Atan2 {
            c.observer.lpf_cutoff(omega_k)
        } else {
            0.0 // not used
        };
        c.pll.step::<PLAIN, HALF>(
            &mut st.pll,
            m.cs_k,
            rot,
            m.e_hat_k,
            m.e_dq_k,
            speed_ref_in,
            w_c,
        );
        if let (false, Some(so), Command::Closed | Command::Handover { .. }) =
            (PLAIN, &c.speed_obs, cmd)
        {
            let dtheta = super::speed_observer::angle_error(&c.pll, &st.pll);
            so.apply(
                &mut st.pll,
                &mut st.speed_obs,
                m.theta_k,
                omega_k,
                dtheta,
                i_dq,
            );
        }
        // the speed estimate's noise while the PLL runs (I/f, hand-over, closed loop)
        if let (false, Some(sn)) = (PLAIN, &c.speed_noise) {
            // (in I/f the speed PI does not run: no reference to judge the error against)
            let speed_ref = match cmd {
                Command::OpenLoop { .. } => None,
                Command::Handover { .. } | Command::Closed => Some(st.speed_cmd),
                _ => return sn.reset(&mut st.speed_noise, st.pll.omega),
            };
            sn.update(
                &mut st.speed_noise,
                st.pll.omega,
                speed_ref,
                st.lock_count > 0,
            );
        }
    }

    /// Phase 4: the lock check and the θ + π correction, the start-up sequencer's supervision
    /// (with the I/f sequencer) and the identification's closed-loop tests.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn supervise<const PLAIN: bool>(
        prm: &DriveParams,
        c: &Coeffs,
        st: &mut DriveState,
        libm: bool,
        if_ramp: bool,
        identify: bool,
        speed_ref_in: f64,
        ctl: &Controlled,
        i_ab: AlphaBeta,
    ) -> Supervised {
        let s = &prm.startup;
        let w_abs = st.pll.omega.abs();
        let mut e_new = st.observer.e_hat;
        // (the PLL step has just rotated cs to the new θ̂; libm: recomputed)
        let cs_new = if PLAIN {
            st.pll.cs
        } else {
            st.pll.cos_sin(libm)
        };
        if !PLAIN && c.saliency != 0.0 {
            // a salient rotor's extended EMF is ω·(ψ_f − (L_q − L_d)·i_d) (at a steady i_q):
            // the checks judge it against ψ_f after scaling by ψ_f/ψ_eff, i_d in the new frame
            let psi = prm.motor.psi_f;
            let i_d = i_ab.alpha * cs_new.cos + i_ab.beta * cs_new.sin;
            let psi_eff = (psi - c.saliency * i_d).max(0.1 * psi);
            e_new = e_new * (psi / psi_eff);
        }
        let e_q = (-e_new.alpha * cs_new.sin + e_new.beta * cs_new.cos) * sign(st.pll.omega);
        // |ê|², where it is needed
        let e2 = || e_new.alpha * e_new.alpha + e_new.beta * e_new.beta;
        c.lock.check(
            s.lock_omega_min,
            w_abs,
            e_q,
            e2,
            &mut st.pll,
            &mut st.current_pi.integral,
            &mut st.lock_count,
            &mut st.mirror_count,
        );
        let mut locked = c.lock.locked(st.lock_count);
        let mut id_event = None;
        let speed_loop = ctl.speed_loop;
        let (phase, event) = if if_ramp {
            let su = &st.startup;
            // θ_f has advanced to t_k+1 like θ̂
            let vs_forced = wrap_pi(st.pll.theta - su.theta_f);
            if c.startup.reseed_pll(su, st.pll.sigma, vs_forced) {
                st.pll.theta = su.theta_f;
                st.pll.omega = su.omega_f;
                st.pll.sigma = su.dir;
                st.lock_count = 0;
                locked = false;
            }
            let o = Observation {
                sigma: st.pll.sigma,
                angle_vs_forced: wrap_pi(st.pll.theta - st.startup.theta_f),
                locked,
                omega_hat: st.pll.omega,
                e_mag: e2().sqrt(),
                angle_err: st.pll.eps.abs().min(1.0).asin(),
                speed_ref: speed_ref_in,
                saturated: speed_loop
                    .is_some_and(|(i_q, x1)| i_q.abs() >= prm.speed.i_max && i_q * x1 > 0.0),
                // against the user's reference, not the ramped one: a rotor that decelerates
                // at the limit toward it (after a catch) is no stall while the ramp runs ahead
                speed_err: speed_loop.map_or(0.0, |_| (speed_ref_in * c.p - st.pll.omega).abs()),
            };
            let phase = st.startup.phase;
            let event = c.startup.post(&mut st.startup, &o);
            if event.is_some() {
                // restart or stop: the estimate is not trusted any more (the outputs written
                // so far stay)
                let out = st.out;
                st.reset_estimator();
                st.out = out;
                locked = false;
            }
            if !PLAIN
                && !identify
                && event.is_none()
                && c.startup
                    .wants_low_speed(&st.startup, speed_ref_in, st.pll.omega)
            {
                // below the speed where the back-EMF is trusted: the low-speed I/f takes over
                // the torque from the next sample (the lock flag false meanwhile)
                c.startup
                    .enter_low_speed(&mut st.startup, st.pll.theta, st.pll.omega, ctl.i_dq.q);
                st.lock_count = 0;
            }
            // in the low-speed I/f the estimate is below the speed where it is trusted: the
            // flag says so, whatever the lock check finds
            if st.startup.low && st.startup.phase == StartupPhase::OpenLoop {
                locked = false;
            }
            if identify && event.is_none() {
                let closed = st.startup.phase == StartupPhase::ClosedLoop;
                let x = super::ident::Spinning {
                    closed,
                    omega_low: st.startup.omega_low,
                    locked,
                    omega: st.pll.omega,
                    e_q,
                    i_q: ctl.i_dq.q,
                };
                id_event = c.ident.closed(&mut st.ident, &x);
            }
            (phase, event)
        } else {
            (StartupPhase::ClosedLoop, None)
        };
        Supervised {
            locked,
            phase,
            event,
            id_event,
        }
    }

    /// A standstill or I/f sample of the identification: its own voltage command, the
    /// estimator held in reset. On its last sample the identified R_s, L_s and the I/f flux are
    /// applied (next sample) and the start-up sequencer continues the spin.
    fn identify_standstill<'a>(
        prm: &DriveParams,
        c: &Coeffs,
        st: &'a mut DriveState,
        inp: &DriveInputs,
    ) -> &'a DriveOutputs {
        let i_ab = clarke(inp.i_abc);
        let (cmd, ev) = c.ident.step(&mut st.ident, i_ab, inp.u_dc);
        // an identified blanking time is compensated from the align on (the injection keeps
        // the resistance test's voltage, which holds the blanking error in it)
        let dead_time = if c.ident.given.identifies_dead_time()
            && st.ident.stage as u32 >= IdStage::Align as u32
        {
            st.ident.result.dead_time
        } else {
            prm.control.dead_time
        };
        let (u_abc, duty, _) = modulate_with(prm, dead_time, cmd.u, || cmd.i_ref, inp.u_dc);
        st.reset_estimator();
        st.k += 1;
        let failed = st.ident.stage == IdStage::Failed;
        st.out = DriveOutputs {
            u_abc,
            u_ab: cmd.u,
            duty,
            startup_phase: if failed {
                StartupPhase::Fault
            } else {
                StartupPhase::Identify
            },
            event: failed.then(|| identification_fault(st)),
            pwm_enable: !failed,
            ..DriveOutputs::default()
        };
        st.id_event = ev;
        st.u_applied = cmd.u;
        &st.out
    }

    /// After identified values were applied: at level 1 the start-up sequencer takes the
    /// identification's I/f spin over; at level 2 (done) the speed loop continues from the
    /// present speed without a bump.
    fn after_identified_applied(&mut self) -> Option<IdEvent> {
        let st = &mut self.state;
        if st.ident.stage == IdStage::Failed {
            return None;
        }
        if st.ident.in_use.level == 1 && st.ident.stage == IdStage::Handover {
            let id = &st.ident;
            self.coeffs.startup.resume_open_loop(
                &mut st.startup,
                id.dir,
                id.theta_f,
                id.omega_f,
                self.coeffs.ident.spin_current(),
            );
        } else if st.ident.in_use.level == 2 {
            st.speed_cmd = st.pll.omega / self.coeffs.p;
            return Some(IdEvent::Done {
                time: st.ident.n_total as f64 * self.active.control.t_s,
            });
        }
        None
    }

    /// What the identification measured or found in the last sample.
    pub fn id_event(&self) -> Option<&IdEvent> {
        self.state.id_event.as_ref()
    }

    /// The identified values (0 until known), for the `id.*` outputs.
    pub fn identified(&self) -> &IdResult {
        &self.state.ident.result
    }
}

/// Phase 1 of a sample: the measurement at t_k and the estimate the sample starts from.
#[derive(Clone, Copy)]
struct Measured {
    i_ab: AlphaBeta,
    theta_k: f64,
    omega_k: f64,
    /// cos/sin of θ̂_k, shared by Park, inverse Park and the PLL's phase detector.
    cs_k: CosSin,
    e_hat_k: AlphaBeta,
    /// ê_k in the estimated frame: the feedforward and the PLL's phase detector.
    e_dq_k: Dq,
    /// The voltage limit (V; infinite without `control.voltage_limit`).
    u_max: f64,
}

impl Measured {
    #[inline(always)]
    fn at(prm: &DriveParams, st: &DriveState, inp: &DriveInputs, libm: bool) -> Self {
        let i_ab = clarke(inp.i_abc);
        let theta_k = st.pll.theta;
        let omega_k = st.pll.omega;
        // cos/sin of θ̂_k: carried over from the PLL's last step by rotation, recomputed
        // exactly every RESYNC samples (the rotations' rounding drift stays below
        // RESYNC·2.2·10⁻¹⁶)
        let cs_k = st.pll.cos_sin(libm || st.k % RESYNC == 0);
        let e_hat_k = st.observer.e_hat;
        let e_dq_k = park(e_hat_k, cs_k);
        let u_max = if prm.control.voltage_limit {
            svpwm_limit(inp.u_dc)
        } else {
            f64::INFINITY
        };
        Self {
            i_ab,
            theta_k,
            omega_k,
            cs_k,
            e_hat_k,
            e_dq_k,
            u_max,
        }
    }
}

/// Phase 2's result: the frame of the command (its cos/sin and speed), the measured and the
/// reference current in it, the voltage command and, in closed loop, the speed loop's i_q* and
/// speed error x₁ (for the start-up supervision).
#[derive(Clone, Copy)]
struct Controlled {
    cs_c: CosSin,
    omega_c: f64,
    i_dq: Dq,
    i_ref: Dq,
    u_dq: Dq,
    speed_loop: Option<(f64, f64)>,
}

/// Phase 4's result.
#[derive(Clone, Copy)]
struct Supervised {
    locked: bool,
    phase: StartupPhase,
    event: Option<FaultEvent>,
    id_event: Option<IdEvent>,
}

/// Phase 2 in the forced frame (align and I/f): the open-loop voltage law along the angle
/// `theta` rotating at `omega`, current magnitude `i_mag`.
#[inline(always)]
fn forced_control(
    prm: &DriveParams,
    m: &Measured,
    theta: f64,
    i_mag: f64,
    omega: f64,
    integral: Dq,
) -> Controlled {
    let cs = CosSin::of(theta);
    let i_dq = park(m.i_ab, cs);
    let i_ref = Dq::new(i_mag, 0.0);
    let u = open_loop_voltage(prm, i_ref, i_dq, omega, integral, m.u_max);
    Controlled {
        cs_c: cs,
        omega_c: omega,
        i_dq,
        i_ref,
        u_dq: u,
        speed_loop: None,
    }
}

/// The d current (A) of maximum torque per ampere at the q current `i_q` (A) of a rotor with the
/// flux `psi` (Wb) and L_q − L_d = `dl` > 0 (H): the torque 1.5·p·i_q·(ψ_f − ΔL·i_d) at a given
/// |i| is largest where ΔL·i_d² − ψ_f·i_d − ΔL·i_q² = 0, i.e. i_d = (ψ_f − √(ψ_f² + 4ΔL²·i_q²))/(2ΔL),
/// written without the cancellation at small ΔL: −2ΔL·i_q²/(ψ_f + √(ψ_f² + 4ΔL²·i_q²)) ≤ 0.
#[inline]
pub fn mtpa_i_d(psi: f64, dl: f64, i_q: f64) -> f64 {
    let r = (psi * psi + 4.0 * dl * dl * i_q * i_q).sqrt();
    -2.0 * dl * i_q * i_q / (psi + r)
}

/// The largest |i_q| (A) on the MTPA curve with |i| ≤ `i_max` (A): at |i| = i_max the MTPA d
/// current is (ψ_f − √(ψ_f² + 8ΔL²·i_max²))/(4ΔL) (the same condition in terms of |i|).
pub fn mtpa_i_q_max(psi: f64, dl: f64, i_max: f64) -> f64 {
    if dl <= 0.0 {
        return i_max;
    }
    let r = (psi * psi + 8.0 * dl * dl * i_max * i_max).sqrt();
    let i_d = -2.0 * dl * i_max * i_max / (psi + r);
    (i_max * i_max - i_d * i_d).max(0.0).sqrt()
}

/// `p` with the motor data identified so far: R_s, L_s, ψ_f and (when asked for) the blanking
/// time from level 1 on, J at level 2 (when it was measured), auto tuning on; `given` what the
/// user gave.
fn identified(p: &DriveParams, r: &IdResult, given: &super::ident::Given) -> DriveParams {
    let mut q = *p;
    q.tuning.mode = super::params::TuningMode::Auto;
    if r.level >= 1 {
        q.motor.r_s = r.r_s;
        q.motor.l_s = r.l_s();
        // the two axes where they differ by more than 10 % of their mean (a salient rotor),
        // else the mean for both
        (q.motor.l_d, q.motor.l_q) = if r.salient() {
            (r.l_d, r.l_q)
        } else {
            (0.0, 0.0)
        };
        q.motor.psi_f = r.psi_f;
    }
    if r.level >= 2 && r.j > 0.0 {
        q.motor.j = r.j;
    } else if r.level == 1 && p.motor.j <= 0.0 {
        // the closed-loop tests run before J is known: the speed loop is designed for a rotor
        // lighter than auto tuning's lightest (half its rated acceleration time), so that it is
        // damped for the lightest rotors the test meets and stable for every heavier one
        q.motor.j =
            super::ident::TAU_LIGHT * q.motor.torque_constant() * q.motor.i_rated / q.motor.n_rated;
    }
    if r.level >= 1 && given.identifies_dead_time() {
        q.control.dead_time = r.dead_time;
    }
    // the flux and inertia tests spin without load, where the current would sit inside the
    // blanking compensation's sign band: they keep the current vector at four bands; done,
    // the drive runs with the user's
    q.current.i_min = if r.level == 1
        && q.control.dead_time_comp
        && q.control.dead_time > 0.0
        && given.i_min <= 0.0
    {
        4.0 * p.control.dead_time_band
    } else {
        given.i_min
    };
    q
}

fn identification_fault(st: &DriveState) -> FaultEvent {
    FaultEvent {
        kind: super::startup::FaultKind::Identification,
        action: super::startup::FaultAction::Stop,
        restarts: st.startup.restarts,
        speed_est: 0.0,
        speed_ref: 0.0,
        offset: None,
    }
}

/// SVPWM of the command and the blanking time. While both switches of a leg are off, the
/// current's sign sets the leg voltage, so on average the leg loses sgn(i)·u_dc·t_d/T_s
/// (carrier period = T_s). The sign is that of the current reference in the interval the
/// command is applied in (`i_next`: noise-free, and already one sample ahead), softened over
/// ±dead_time_band (only when `blanking`: false where the configuration has none). Returns the
/// phase voltages, the duties and the voltage the observer is fed.
#[inline]
fn modulate(
    prm: &DriveParams,
    blanking: bool,
    u_cmd: AlphaBeta,
    i_next: impl FnOnce() -> AlphaBeta,
    u_dc: f64,
) -> ([f64; 3], [f64; 3], AlphaBeta) {
    let dead_time = if blanking { prm.control.dead_time } else { 0.0 };
    modulate_with(prm, dead_time, u_cmd, i_next, u_dc)
}

/// [`modulate`] for the blanking time `dead_time` (s) instead of the configuration's.
#[inline]
fn modulate_with(
    prm: &DriveParams,
    dead_time: f64,
    u_cmd: AlphaBeta,
    i_next: impl FnOnce() -> AlphaBeta,
    u_dc: f64,
) -> ([f64; 3], [f64; 3], AlphaBeta) {
    let (u_abc, mut duty) = svpwm(u_cmd, u_dc);
    let mut u_obs = u_cmd;
    if dead_time > 0.0 {
        let d = dead_time / prm.control.t_s;
        let band = prm.control.dead_time_band;
        let sign = inv_clarke(i_next()).map(|i| (i / band).clamp(-1.0, 1.0));
        if prm.control.dead_time_comp {
            for (x, s) in duty.iter_mut().zip(sign) {
                *x = (*x + s * d).clamp(0.0, 1.0);
            }
        } else {
            // uncompensated: the observer is fed the voltage the inverter will really give
            let err = clarke(sign.map(|s| -s * d * u_dc));
            u_obs = u_cmd + err;
        }
    }
    (u_abc, duty, u_obs)
}

/// Open-loop (align and I/f) voltage in the forced frame: u = R̂_s·i* + r_v·(i* − i) + the
/// expected back-EMF ψ̂_f·ω_f on the forced q axis + the ω_f·L̂_s cross-coupling, with r_v =
/// `startup.virtual_resistance` (or k_pc when that is 0). No integrator: r_v acts as a resistance, so a rotor that swings against the forced vector induces a
/// current that damps it (a current-controlled I/f leaves the load-angle swing undamped).
fn open_loop_voltage(
    prm: &DriveParams,
    i_ref: Dq,
    i: Dq,
    omega: f64,
    integral: Dq,
    u_max: f64,
) -> Dq {
    let r_v = if prm.startup.virtual_resistance > 0.0 {
        prm.startup.virtual_resistance
    } else {
        prm.current.kp
    };
    let m = &prm.motor;
    // with the I/f integral, the limit applies to the sum
    let plain = integral == Dq::default();
    let u = voltage_mode(
        m.r_s,
        r_v,
        (m.ld(), m.lq()),
        m.psi_f,
        omega,
        i_ref,
        i,
        if plain { u_max } else { f64::INFINITY },
    );
    if plain {
        return u;
    }
    limit_to_circle(Dq::new(u.d + integral.d, u.q + integral.q), u_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// MTPA against a brute-force search over the current angle: at |i| = 1, 5, 9 A on
    /// motulator's 2.2 kW IPMSM (ψ_f = 0.545 Wb, L_d = 36 mH, L_q = 51 mH) the d current of the
    /// largest torque is mtpa_i_d's within 1 mA, and mtpa_i_q_max puts the MTPA point on |i| = i_max.
    #[test]
    fn mtpa_is_the_largest_torque_per_ampere() {
        let (psi, dl) = (0.545, 0.051 - 0.036);
        for i_s in [1.0f64, 5.0, 9.0] {
            let torque = |b: f64| {
                let (i_d, i_q) = (-i_s * b.sin(), i_s * b.cos());
                i_q * (psi - dl * i_d)
            };
            let best = (0..200_000)
                .map(|k| k as f64 * 1e-5 * core::f64::consts::FRAC_PI_2)
                .max_by(|a, b| torque(*a).total_cmp(&torque(*b)))
                .unwrap();
            let (i_d, i_q) = (-i_s * best.sin(), i_s * best.cos());
            assert!((mtpa_i_d(psi, dl, i_q) - i_d).abs() < 1e-3, "{i_s}");
            let q_max = mtpa_i_q_max(psi, dl, i_s);
            let d_max = mtpa_i_d(psi, dl, q_max);
            assert!((d_max.hypot(q_max) - i_s).abs() < 1e-9, "{i_s}");
        }
        assert_eq!(mtpa_i_d(psi, 0.0, 3.0), 0.0);
    }

    /// The cos/sin of θ̂ carried by rotation between resynchronisations stays within rounding
    /// of `sin_cos(θ̂)` through a closed-loop start to 1000 r/min, at both sample periods (the
    /// 100 µs profile rotates by up to 0.04 rad per sample, the long series).
    #[test]
    fn rotated_cos_sin_of_theta_stays_exact() {
        use crate::numeric::{Plant, PlantParams};
        for (p, n) in [
            (DriveParams::default(), 40_000),
            (DriveParams::digital_10k(), 4_000),
        ] {
            let t_s = p.control.t_s;
            let mut d = Drive::new(p).unwrap();
            let mut plant = Plant::new(PlantParams::default()).unwrap();
            let mut u = AlphaBeta::ZERO;
            let mut worst: f64 = 0.0;
            for _ in 0..n {
                let inp = DriveInputs {
                    i_abc: plant.i_abc(),
                    speed_ref: 104.72,
                    ..Default::default()
                };
                let u_next = d.step(&inp).unwrap().u_ab;
                plant.step_ab(u, 0.0, t_s);
                u = u_next;
                let pll = &d.state().pll;
                if pll.cs_of == pll.theta {
                    let exact = CosSin::of(pll.theta);
                    worst = worst
                        .max((pll.cs.cos - exact.cos).abs())
                        .max((pll.cs.sin - exact.sin).abs());
                }
            }
            assert!(
                (d.outputs().speed_est - 104.72).abs() < 2.0,
                "T_s = {t_s}: the loop ran"
            );
            assert!(
                worst < 1e-13,
                "T_s = {t_s}: rotated cos/sin off by {worst:e}"
            );
        }
    }

    /// The variants of the sample compiled for a plain configuration (the paper's; auto
    /// tuning's gains with the half-sample rotation, the speed PI's noise limit off; digital-10k's
    /// with it and the I/f sequencer) give the same states and outputs, bit for bit, as the
    /// general one through a closed-loop start to 1000 r/min and a reversal.
    #[test]
    fn plain_variants_match_the_general_one() {
        let paper = DriveParams::default();
        plain_matches_general(paper, SampleVariant::Paper);
        let mut auto = paper;
        auto.tuning.mode = crate::numeric::TuningMode::Auto;
        // auto tuning measures the speed estimate's noise (the general variant): its gains in
        // manual mode without that
        let (mut sampled, _) = super::super::tuning::active(&auto).unwrap();
        sampled.tuning.mode = crate::numeric::TuningMode::Manual;
        sampled.speed.noise_limit = 0.0;
        plain_matches_general(sampled, SampleVariant::Sampled);
        plain_matches_general(DriveParams::digital_10k(), SampleVariant::SampledIf);
    }

    fn plain_matches_general(p: DriveParams, variant: SampleVariant) {
        use crate::numeric::{Plant, PlantParams};
        let t_s = p.control.t_s;
        let mut plain = Drive::new(p).unwrap();
        assert_eq!(plain.coeffs.variant, variant);
        let mut general = plain.clone();
        general.coeffs.variant = SampleVariant::General;
        let mut plant = Plant::new(PlantParams::default()).unwrap();
        let mut u = AlphaBeta::ZERO;
        for k in 0..60_000 {
            let inp = DriveInputs {
                i_abc: plant.i_abc(),
                speed_ref: if k < 40_000 { 104.72 } else { -52.36 },
                ..Default::default()
            };
            let out = *plain.step(&inp).unwrap();
            assert_eq!(general.step(&inp).unwrap(), &out, "sample {k}");
            plant.step_ab(u, 0.0, t_s);
            u = out.u_ab;
        }
        assert_eq!(plain.state(), general.state());
        assert!(plain.outputs().observer_locked, "the loop ran");
    }

    #[test]
    fn nan_input_is_rejected_without_touching_state() {
        let mut d = Drive::new(DriveParams::default()).unwrap();
        let inp = DriveInputs {
            speed_ref: 50.0,
            ..Default::default()
        };
        for _ in 0..100 {
            d.step(&inp).unwrap();
        }
        let before = *d.state();
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut b = inp;
            b.i_abc[1] = bad;
            let e = d.step(&b).unwrap_err();
            assert_eq!(e.name, "i_b");
            let mut b = inp;
            b.u_dc = bad;
            assert_eq!(d.step(&b).unwrap_err().name, "u_dc");
        }
        assert_eq!(*d.state(), before);
    }

    #[test]
    fn retuning_keeps_state_and_bad_params_keep_old_config() {
        let mut d = Drive::new(DriveParams::default()).unwrap();
        let inp = DriveInputs {
            speed_ref: 50.0,
            i_abc: [1.0, -0.5, -0.5],
            ..Default::default()
        };
        for _ in 0..100 {
            d.step(&inp).unwrap();
        }
        let before = *d.state();
        let mut p = *d.params();
        p.speed.kp = 1.0;
        d.set_params(p).unwrap();
        assert_eq!(*d.state(), before);
        let mut bad = p;
        bad.motor.l_s = -1.0;
        assert_eq!(d.set_params(bad).unwrap_err().name, "motor.L_s");
        assert_eq!(d.params().speed.kp, 1.0);
        assert_eq!(d.params().motor.l_s, p.motor.l_s);
    }

    #[test]
    fn disable_holds_everything_in_reset_and_counts_time() {
        let mut d = Drive::new(DriveParams::default()).unwrap();
        let mut inp = DriveInputs {
            speed_ref: 50.0,
            i_abc: [1.0, -0.5, -0.5],
            ..Default::default()
        };
        for _ in 0..10 {
            d.step(&inp).unwrap();
        }
        inp.enable = false;
        let out = *d.step(&inp).unwrap();
        assert_eq!(out.u_ab, AlphaBeta::ZERO);
        assert_eq!(out.duty, [0.5; 3]);
        assert_eq!(out.startup_phase, StartupPhase::Stopped);
        assert_eq!(d.samples(), 11);
        assert_eq!(d.state().observer, ObserverState::default());
    }
}
