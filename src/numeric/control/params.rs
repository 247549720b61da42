//! Configuration of the drive: plain data, validated as a whole, separate from all state.
//!
//! Every field is documented with its unit. Defaults are the `paper` profile (docs/design.md §6),
//! with the values the paper does not give chosen by the tuning study in `docs/tuning.md`.

use crate::numeric::check::{in_range, non_negative, positive, ParamError};
use crate::numeric::code::coded_enum;

/// Machine data the controller assumes (may differ from the plant: mismatch studies).
///
/// Per-phase values of the star equivalent (a datasheet's line-to-line R and L are twice these),
/// ψ_f as the peak flux linkage of one phase (the phase back-EMF amplitude is ψ_f·ω_e), currents
/// as phase amplitudes (peak, √2 × rms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorParams {
    /// Stator resistance R_s (Ω).
    pub r_s: f64,
    /// Stator inductance L_s (H), surface-mounted: L_d = L_q = L_s (the shorthand that sets
    /// both, unless `l_d` and `l_q` are given).
    pub l_s: f64,
    /// d- and q-axis inductances of a salient (interior-PM) rotor (H); 0 = L_s. When both are
    /// given they win over L_s ([`MotorParams::ld`], [`MotorParams::lq`]).
    pub l_d: f64,
    pub l_q: f64,
    /// Permanent-magnet flux linkage ψ_f (Wb); the paper's λ_f.
    pub psi_f: f64,
    /// Pole pairs p (ω_e = p·ω_m).
    pub pole_pairs: u32,
    /// Rotor + load inertia J (kg·m²); 0 = unknown (auto tuning then uses a design that does not
    /// need it, docs/tuning.md).
    pub j: f64,
    /// Rated phase-current amplitude (A, peak): current limit, start-up currents, surface scale.
    pub i_rated: f64,
    /// Rated mechanical speed (rad/s): the speed range observer and PLL are designed for.
    pub n_rated: f64,
}

impl Default for MotorParams {
    /// Table 1 of the paper; the paper gives neither a rated current nor a rated speed, so the
    /// project's choices are 30 A (45 N·m, 4.7 kW at 1000 r/min) and 1000 r/min (the highest
    /// speed of the paper's tests). J is 0 = unknown, the interface default (Table 1's
    /// 0.0015 kg·m² is the plant's).
    fn default() -> Self {
        Self {
            r_s: 0.205,
            l_s: 0.1e-3,
            l_d: 0.0,
            l_q: 0.0,
            psi_f: 0.25,
            pole_pairs: 4,
            j: 0.0,
            i_rated: 30.0,
            n_rated: 1000.0 * core::f64::consts::TAU / 60.0,
        }
    }
}

impl MotorParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        non_negative("motor.R_s", self.r_s)?;
        positive("motor.L_s", self.l_s)?;
        non_negative("motor.L_d", self.l_d)?;
        non_negative("motor.L_q", self.l_q)?;
        if (self.l_d > 0.0) != (self.l_q > 0.0) {
            let (name, v) = if self.l_d > 0.0 {
                ("motor.L_q", self.l_q)
            } else {
                ("motor.L_d", self.l_d)
            };
            return Err(ParamError::new(
                name,
                v,
                "> 0 when the other of motor.L_d and motor.L_q is given (both, or neither: then motor.L_s is used for both)",
            ));
        }
        positive("motor.psi_f", self.psi_f)?;
        if !(1..=100).contains(&self.pole_pairs) {
            return Err(ParamError::new(
                "motor.pole_pairs",
                self.pole_pairs as f64,
                "an integer in [1, 100]",
            ));
        }
        non_negative("motor.J", self.j)?;
        positive("motor.i_rated", self.i_rated)?;
        positive("motor.n_rated", self.n_rated)?;
        Ok(())
    }

    /// The d-axis inductance in use (H): `l_d` when given, else L_s.
    #[inline]
    pub fn ld(&self) -> f64 {
        if self.l_d > 0.0 {
            self.l_d
        } else {
            self.l_s
        }
    }

    /// The q-axis inductance in use (H): `l_q` when given, else L_s.
    #[inline]
    pub fn lq(&self) -> f64 {
        if self.l_q > 0.0 {
            self.l_q
        } else {
            self.l_s
        }
    }

    /// L_q − L_d (H): 0 for a surface-mounted rotor.
    #[inline]
    pub fn saliency(&self) -> f64 {
        self.lq() - self.ld()
    }

    /// Pole pairs as a float.
    pub fn p(&self) -> f64 {
        self.pole_pairs as f64
    }

    /// Torque constant K_t = 1.5·p·ψ_f (N·m per A of i_q).
    pub fn torque_constant(&self) -> f64 {
        1.5 * self.p() * self.psi_f
    }

    /// Rated electrical speed p·n_rated (rad/s).
    pub fn omega_e_rated(&self) -> f64 {
        self.p() * self.n_rated
    }
}

coded_enum! {
    /// Where the gains come from.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum TuningMode {
        /// The gains as set (observer.*, pll.*, current_ctrl.*, speed_ctrl.*, startup.*).
        Manual = 1,
        /// Every gain derived from the motor data, T_s and the three bandwidths (docs/tuning.md).
        Auto = 2,
    }
}

/// The design knobs of auto tuning (0 = chosen from T_s and the motor, docs/tuning.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TuningParams {
    pub mode: TuningMode,
    /// Current-loop bandwidth α_c (rad/s).
    pub current_bandwidth: f64,
    /// Speed-loop bandwidth α_s (rad/s).
    pub speed_bandwidth: f64,
    /// EMF-tracking bandwidth M of the observer (rad/s).
    pub observer_bandwidth: f64,
}

impl Default for TuningParams {
    /// Manual: the core's default configuration is the paper's (Table 2); the FMU's default is
    /// auto (`model::controller`).
    fn default() -> Self {
        Self {
            mode: TuningMode::Manual,
            current_bandwidth: 0.0,
            speed_bandwidth: 0.0,
            observer_bandwidth: 0.0,
        }
    }
}

impl TuningParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        non_negative("tuning.current_bandwidth", self.current_bandwidth)?;
        non_negative("tuning.speed_bandwidth", self.speed_bandwidth)?;
        non_negative("tuning.observer_bandwidth", self.observer_bandwidth)?;
        Ok(())
    }
}

coded_enum! {
    /// Which back-EMF observer runs.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum ObserverKind {
        /// The paper's improved full-order SMO, eqs. (5)–(7).
        Ifsmo = 1,
        /// The paper's baseline full-order SMO (s = ĩ) with a fixed-gain PLL.
        Fsmo = 2,
        /// Reduced SMO + speed-tracking low-pass filter + atan2 (Kim 2011 / AN1078 style).
        SmoLpf = 3,
    }
}

coded_enum! {
    /// Switching function of the FSMO baseline.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum FsmoSwitch {
        /// sat(ĩ/Δ): the same boundary layer width as IFSMO (a fair comparison).
        Saturation = 1,
        /// sgn(ĩ): the textbook discontinuous form (chatters at any sampling rate).
        Sign = 2,
    }
}

coded_enum! {
    /// Switching function of the IFSMO (the ablation of its two mechanisms).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum IfsmoSwitch {
        /// sgn(s) outside the layer, tanh(π·s/Δ) inside, eq. (6).
        BoundaryLayer = 1,
        /// sgn(s), which is sgn(ĩ) since s is monotone in ĩ: the surface without its layer.
        Sign = 2,
    }
}

coded_enum! {
    /// Sliding surface of the IFSMO.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum IfsmoSurface {
        /// s = ĩ + χ·|ĩ|^γ·sgn(ĩ), eq. (7).
        Power = 1,
        /// s = ĩ (χ = 0 whatever observer.chi or the tuning says): the boundary layer alone.
        Linear = 2,
    }
}

coded_enum! {
    /// Which phase detector the PLL uses.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum PllSelect {
        /// By observer: normalised for the IFSMO, fixed-gain for the FSMO, atan2 tracker for SMO+LPF.
        ByObserver = 1,
        /// The normalised, speed-scheduled PLL with any full-order observer.
        Normalised = 2,
        /// The fixed-gain PLL designed at pll.omega_design with any full-order observer.
        Fixed = 3,
    }
}

/// Observer gains (the paper's Table 2 and the boundary layer it omits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverParams {
    pub kind: ObserverKind,
    /// Current-observer switching gain k (V). Must exceed the back-EMF amplitude
    /// (docs/paper.md §6).
    pub k: f64,
    /// EMF-observer gain m (V); with k it sets the tracking bandwidth M = m/(k·L_s) (1/s).
    pub m: f64,
    /// IFSMO sliding-surface weight χ (A^(1−γ)), eq. (7).
    pub chi: f64,
    /// IFSMO sliding-surface exponent γ (1), eq. (7), 0 < γ ≤ 1.
    pub gamma: f64,
    /// Boundary layer thickness Δ (A), eq. (6). Not in the paper; chosen by the tuning study.
    pub delta: f64,
    /// FSMO switching function.
    pub fsmo_switch: FsmoSwitch,
    /// IFSMO switching function and surface (ablation; defaults: the paper's).
    pub ifsmo_switch: IfsmoSwitch,
    pub ifsmo_surface: IfsmoSurface,
    /// SMO+LPF: low-pass cut-off as a multiple of |ω̂_e| (1).
    pub lpf_ratio: f64,
    /// SMO+LPF: lowest low-pass cut-off (rad/s).
    pub lpf_min: f64,
}

impl Default for ObserverParams {
    fn default() -> Self {
        Self {
            kind: ObserverKind::Ifsmo,
            k: 200.0,
            m: 125.0,
            chi: 2.0,
            gamma: 0.6,
            delta: 50.0,
            fsmo_switch: FsmoSwitch::Saturation,
            ifsmo_switch: IfsmoSwitch::BoundaryLayer,
            ifsmo_surface: IfsmoSurface::Power,
            lpf_ratio: 2.0,
            lpf_min: 2000.0,
        }
    }
}

impl ObserverParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("observer.k", self.k)?;
        positive("observer.m", self.m)?;
        non_negative("observer.chi", self.chi)?;
        if !(self.gamma.is_finite() && self.gamma > 0.0 && self.gamma <= 1.0) {
            return Err(ParamError::new("observer.gamma", self.gamma, "in (0, 1]"));
        }
        positive("observer.Delta", self.delta)?;
        positive("observer.lpf_ratio", self.lpf_ratio)?;
        positive("observer.lpf_min", self.lpf_min)?;
        Ok(())
    }
}

coded_enum! {
    /// Phase-error shaping of the PLL (docs/paper.md §7).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum PllShaping {
        /// ε + ε³/3, eq. (27) as printed (the paper's "signal suppressor").
        Paper = 1,
        /// asin(ε): the exact inverse of the normalised phase detector.
        Asin = 2,
        /// ε.
        Linear = 3,
    }
}

/// PLL that turns the EMF estimate into angle and speed (eqs. 25–31, corrected).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PllParams {
    /// Bandwidth λ0 (rad/s) above the critical speed: poles s² + 2λs + λ².
    pub lambda0: f64,
    /// Critical electrical speed ω_Δ (rad/s) below which λ is scheduled down (Table 2: 10).
    pub omega_crit: f64,
    /// Floor of the scheduled bandwidth λ_min (rad/s), so the PLL can leave zero speed.
    pub lambda_min: f64,
    pub shaping: PllShaping,
    /// Design electrical speed (rad/s) of the FSMO baseline's fixed-gain PLL.
    pub omega_design: f64,
    /// Bandwidth (rad/s) of the SMO+LPF baseline's angle tracker (its own: the atan2 angle is
    /// noisier than the normalised phase detector, so it does not share λ0).
    pub lambda_atan: f64,
    /// Phase detector at the middle of the sample interval, θ̂ + ω̂·T_s/2 (removes the ω_e·T_s/2
    /// angle offset of the forward-Euler observer; see `pll.rs`).
    pub midpoint: bool,
    /// Phase detector: by observer kind, or normalised / fixed for any full-order observer.
    pub select: PllSelect,
}

impl Default for PllParams {
    fn default() -> Self {
        Self {
            lambda0: 6000.0,
            omega_crit: 10.0,
            lambda_min: 200.0,
            shaping: PllShaping::Asin,
            // 1000 r/min, 4 pole pairs.
            omega_design: 1000.0 * core::f64::consts::TAU / 60.0 * 4.0,
            lambda_atan: 2000.0,
            midpoint: false,
            select: PllSelect::ByObserver,
        }
    }
}

impl PllParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("pll.lambda0", self.lambda0)?;
        positive("pll.omega_crit", self.omega_crit)?;
        positive("pll.lambda_min", self.lambda_min)?;
        if self.lambda_min > self.lambda0 {
            return Err(ParamError::new(
                "pll.lambda_min",
                self.lambda_min,
                format!("<= pll.lambda0 = {}", self.lambda0),
            ));
        }
        positive("pll.omega_design", self.omega_design)?;
        positive("pll.lambda_atan", self.lambda_atan)?;
        Ok(())
    }
}

/// PI current controllers in the estimated d-q frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurrentCtrlParams {
    /// Proportional gain k_pc (V/A).
    pub kp: f64,
    /// Integral gain k_ic (V/(A·s)).
    pub ki: f64,
    /// Add the estimated back-EMF and the ω̂·L_s cross-coupling as feed-forward
    /// (docs/paper.md §11).
    pub emf_feedforward: bool,
    /// Smallest current vector magnitude (A) in closed loop: below it the d axis supplies the
    /// rest, negative (field-weakening direction: no torque on a surface-mounted rotor, and it
    /// lowers the voltage needed). Keeps the phase currents' signs, which the blanking
    /// compensation needs, clear of the band where they are unknown; 0 = off.
    pub i_min: f64,
}

impl Default for CurrentCtrlParams {
    fn default() -> Self {
        Self {
            kp: 0.3,
            ki: 400.0,
            emf_feedforward: true,
            i_min: 0.0,
        }
    }
}

impl CurrentCtrlParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        non_negative("current_ctrl.kp", self.kp)?;
        non_negative("current_ctrl.ki", self.ki)?;
        non_negative("current_ctrl.i_min", self.i_min)?;
        Ok(())
    }
}

coded_enum! {
    /// Which speed the speed PI's error is measured in (docs/paper.md §12).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum SpeedErrorUnit {
        /// x₁ = ω_m* − ω̂_m (rad/s mechanical).
        Mechanical = 1,
        /// x₁ = ω_e* − ω̂_e (rad/s electrical), eq. (32) as printed.
        Electrical = 2,
    }
}

/// Speed PI, eq. (32), output i_q*.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedCtrlParams {
    /// Proportional gain K₁ (A per rad/s of speed error).
    pub kp: f64,
    /// Integral gain K₂ (A per rad of integrated speed error, i.e. A/(rad/s·s)).
    pub ki: f64,
    /// Limit of |i_q*| (A).
    pub i_max: f64,
    pub error_unit: SpeedErrorUnit,
    /// The integrator acts only while |x₁| ≤ this band (rad/s, in the unit of `error_unit`), so it
    /// does not wind up during a start or a large step (soft conditional integration: beyond the
    /// band the integrand is sgn(x₁)·b·(b/|x₁|)², see `control::speed_pi`).
    pub int_band: f64,
    /// Slew-rate limit of the speed reference in closed loop (rad/s² mechanical); 0 = none (the
    /// reference steps).
    pub ramp_rate: f64,
    /// Acceleration feed-forward J/K_t (A per rad/s² mechanical): i_q* gets this times the ramped
    /// reference's acceleration; 0 = none.
    pub accel_ff: f64,
    /// The largest 3σ of q current (A) the speed PI's proportional part may take from the speed
    /// estimate's noise: the drive measures that noise while it runs and scales the PI's
    /// bandwidth down until it holds (`control::speed_noise`); 0 = off (the gains as given).
    pub noise_limit: f64,
}

impl Default for SpeedCtrlParams {
    fn default() -> Self {
        Self {
            kp: 0.5,
            ki: 62.5,
            i_max: 100.0,
            error_unit: SpeedErrorUnit::Mechanical,
            int_band: 5.0,
            ramp_rate: 0.0,
            accel_ff: 0.0,
            noise_limit: 0.0,
        }
    }
}

impl SpeedCtrlParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        non_negative("speed_ctrl.kp", self.kp)?;
        non_negative("speed_ctrl.ki", self.ki)?;
        positive("speed_ctrl.i_max", self.i_max)?;
        positive("speed_ctrl.int_band", self.int_band)?;
        non_negative("speed_ctrl.noise_limit", self.noise_limit)?;
        non_negative("speed_ctrl.ramp_rate", self.ramp_rate)?;
        non_negative("speed_ctrl.accel_ff", self.accel_ff)?;
        Ok(())
    }
}

/// Which implementations of the transcendental kernels the drive uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Kernels {
    /// The fast ones (issue 7): table-driven |ĩ|^γ, series tanh/asin near the manifold and
    /// lock, cos/sin of θ̂ carried by rotation and resynchronised every 64 samples.
    #[default]
    Fast,
    /// libm (`powf`, `tanh`, `asin`, `sin_cos` every sample): the reference the fast kernels
    /// are verified against (tests/closed_loop.rs). Not an FMU parameter.
    Libm,
}

coded_enum! {
    /// Whether the current sensors' offsets are calibrated at standstill (`control.offset_cal`).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum OffsetCal {
        /// With auto tuning (a drive built from a nameplate, for a real inverter), not in manual
        /// tuning (the paper's gains on an ideal inverter, bit for bit as before).
        Auto = 1,
        On = 2,
        Off = 3,
    }
}

impl OffsetCal {
    /// In use with the tuning mode `mode`.
    pub fn active(self, mode: TuningMode) -> bool {
        match self {
            Self::Auto => mode == TuningMode::Auto,
            Self::On => true,
            Self::Off => false,
        }
    }
}

/// Sampling and modulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlParams {
    /// Sample period T_s (s) of observer, PLL and controllers.
    pub t_s: f64,
    /// Limit |u_αβ| ≤ u_dc/√3 (linear SVPWM range).
    pub voltage_limit: bool,
    /// Rotate the inverse-Park angle by ω̂·(0.5 + n_delay)·T_s.
    pub delay_comp: bool,
    /// Computation delay in samples between measurement and applied voltage (1 for this FMU).
    pub n_delay: f64,
    /// Kernel implementations (verification switch, not an FMU parameter).
    pub kernels: Kernels,
    /// Blanking (dead) time of the inverter (s); 0 = none.
    pub dead_time: f64,
    /// Compensate the blanking time in the duty cycles (else the observer is fed the voltage
    /// the blanking leaves).
    pub dead_time_comp: bool,
    /// Phase current (A) over which the current-sign used for the blanking error goes from −1
    /// to +1.
    pub dead_time_band: f64,
    /// Measure the current sensors' per-phase offsets at standstill before the first pulse and
    /// while disabled, and subtract them.
    pub offset_cal: OffsetCal,
}

impl Default for ControlParams {
    fn default() -> Self {
        Self {
            t_s: 1e-6,
            voltage_limit: true,
            delay_comp: false,
            n_delay: 1.0,
            kernels: Kernels::Fast,
            dead_time: 0.0,
            dead_time_comp: false,
            dead_time_band: 0.5,
            offset_cal: OffsetCal::Auto,
        }
    }
}

impl ControlParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        in_range("control.Ts", self.t_s, 1e-9, 1e-2)?;
        in_range("control.n_delay", self.n_delay, 0.0, 10.0)?;
        in_range("control.dead_time", self.dead_time, 0.0, 0.25 * self.t_s)?;
        positive("control.dead_time_band", self.dead_time_band)?;
        Ok(())
    }
}

coded_enum! {
    /// How the drive starts (docs/paper.md §14).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum StartupMode {
        /// The paper's: closed loop from standstill with θ̂(0) = 0.
        Direct = 1,
        /// Align, open-loop I/f ramp, convergence check, blended handover.
        IfRamp = 2,
        /// Self-commissioning: measure R_s, L_s, ψ_f (and J when `motor.J` = 0), auto-tune from
        /// them, then continue as `IfRamp` (`numeric::control::ident`).
        Identify = 3,
    }
}

coded_enum! {
    /// What the drive does when it loses lock in closed loop, stalls, or a start fails
    /// (docs/conventions.md, supervision).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum LossOfLockAction {
        /// No supervision: the drive keeps running closed loop (the paper's behaviour).
        Ignore = 1,
        /// Re-enter the start-up sequence (align, I/f ramp, …), up to `max_restarts` times, then stop.
        Restart = 2,
        /// Zero voltage, latched until `enable` goes false; the FMU terminates (fmi2Discard).
        Stop = 3,
    }
}

coded_enum! {
    /// When the start-up sequence first catches a rotor that may still turn (docs/flying-start.md).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum FlyingStart {
        /// Never: every start aligns (a turning rotor is braked by the align first).
        Off = 1,
        /// Once the drive has run: on every later enable and on every restart (the first start
        /// after instantiation or reset takes the rotor to be at rest).
        Auto = 2,
        /// On every start, the first one too (a simulation that begins with the rotor turning).
        Always = 3,
    }
}

coded_enum! {
    /// The inverter's state while the drive is stopped by a fault, or while the rotor turns
    /// faster than the DC link can hold (docs/flying-start.md).
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum SafeState {
        /// All six switches off (`pwm_enable` false): the motor coasts; above the bus speed its
        /// back-EMF rectifies into the DC link through the diodes.
        GatesOff = 1,
        /// The three lower switches on (`pwm_enable` true, duty 0): an active short circuit,
        /// whose current ≈ ψ_f/L_s at speed brakes gently and never charges the DC link.
        ShortCircuit = 2,
    }
}

/// Start-up sequence (mode `if_ramp`) and lock supervision.
///
/// Speeds are mechanical (rad/s) like `speed_ref`; the lock thresholds are electrical.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartupParams {
    pub mode: StartupMode,
    /// Lock check: |ω̂_e| must exceed this (rad/s electrical) for the estimate to be trusted.
    pub lock_omega_min: f64,
    /// Lock check: allowed relative mismatch between |ê| and ψ_f·|ω̂_e| (1).
    pub lock_emf_tol: f64,
    /// Lock check: allowed |PLL phase error| (rad).
    pub lock_angle_tol: f64,
    /// Lock check: time (s) the check must pass before `observer_locked` is set.
    pub lock_time: f64,
    /// Align: current magnitude (A) along the align axis (voltage-mode, damped by the virtual
    /// resistance).
    pub align_current: f64,
    /// Align and I/f: virtual resistance (Ω) of the voltage-mode current control,
    /// u = R̂_s·i* + r_v·(i* − i) + feed-forward; 0 = current_ctrl.kp.
    pub virtual_resistance: f64,
    /// I/f: integral gain (V/(A·s)) of the voltage-mode current control in the forced frame,
    /// slow beside the rotor's swing, so that a load angle's back-EMF does not take the current
    /// away (the current the load needs is held); 0 = none (a pure virtual resistance).
    pub if_integral: f64,
    /// Align: total time (s); the first third at −90° (in the start direction) from the final axis.
    pub align_time: f64,
    /// I/f: current magnitude (A) of the forced current vector.
    pub ramp_current: f64,
    /// I/f: time (s) of the raised-cosine speed ramp from 0 to the handover speed.
    pub ramp_time: f64,
    /// I/f: forced speed (rad/s mechanical) at which the convergence check runs (capped by
    /// |speed_ref|).
    pub handover_speed: f64,
    /// Convergence check: |ω̂ − ω_f| ≤ band·|ω_f| (1).
    pub check_band: f64,
    /// Convergence check: time (s) of consecutive passes, N = check_time/T_s samples.
    pub check_time: f64,
    /// Convergence check: a start fails if it has not passed this long (s) after the ramp ended.
    pub check_timeout: f64,
    /// Handover: time (s) over which the open-loop d-current is blended out.
    pub handover_time: f64,
    /// Reaction to loss of lock, stall or a failed start.
    pub on_loss_of_lock: LossOfLockAction,
    /// Loss of lock / stall must persist this long (s) before the reaction.
    pub fault_time: f64,
    /// `restart` gives up and stops after this many restarts (reset by `enable` = false).
    pub max_restarts: u32,
    /// When a start first catches a rotor that may still turn.
    pub flying_start: FlyingStart,
    /// The inverter's state in `fault`, and above the bus speed.
    pub safe_state: SafeState,
}

impl Default for StartupParams {
    fn default() -> Self {
        Self {
            mode: StartupMode::Direct,
            lock_omega_min: 20.0,
            lock_emf_tol: 0.25,
            lock_angle_tol: 0.2,
            lock_time: 1e-3,
            align_current: 30.0,
            virtual_resistance: 0.0,
            if_integral: 0.0,
            align_time: 0.1,
            ramp_current: 30.0,
            ramp_time: 0.06,
            // 150 r/min
            handover_speed: 150.0 * core::f64::consts::TAU / 60.0,
            check_band: 0.0625,
            check_time: 0.01,
            check_timeout: 0.1,
            handover_time: 0.01,
            on_loss_of_lock: LossOfLockAction::Ignore,
            fault_time: 0.01,
            max_restarts: 3,
            flying_start: FlyingStart::Auto,
            safe_state: SafeState::GatesOff,
        }
    }
}

impl StartupParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        non_negative("startup.lock_omega_min", self.lock_omega_min)?;
        positive("startup.lock_emf_tol", self.lock_emf_tol)?;
        positive("startup.lock_angle_tol", self.lock_angle_tol)?;
        in_range("startup.lock_time", self.lock_time, 0.0, 10.0)?;
        non_negative("startup.align_current", self.align_current)?;
        non_negative("startup.virtual_resistance", self.virtual_resistance)?;
        non_negative("startup.if_integral", self.if_integral)?;
        in_range("startup.align_time", self.align_time, 0.0, 10.0)?;
        positive("startup.ramp_current", self.ramp_current)?;
        in_range("startup.ramp_time", self.ramp_time, 0.0, 100.0)?;
        positive("startup.handover_speed", self.handover_speed)?;
        in_range("startup.check_band", self.check_band, 1e-6, 0.5)?;
        in_range("startup.check_time", self.check_time, 0.0, 10.0)?;
        in_range("startup.check_timeout", self.check_timeout, 0.0, 100.0)?;
        in_range("startup.handover_time", self.handover_time, 0.0, 10.0)?;
        in_range("startup.fault_time", self.fault_time, 0.0, 10.0)?;
        if self.max_restarts > 1000 {
            return Err(ParamError::new(
                "startup.max_restarts",
                self.max_restarts as f64,
                "an integer in [0, 1000]",
            ));
        }
        Ok(())
    }
}

/// The whole configuration of the drive.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveParams {
    pub motor: MotorParams,
    pub tuning: TuningParams,
    pub observer: ObserverParams,
    pub pll: PllParams,
    pub current: CurrentCtrlParams,
    pub speed: SpeedCtrlParams,
    pub control: ControlParams,
    pub startup: StartupParams,
    /// Speed observer (docs/speed-observer.md); off by default.
    pub speed_obs: super::speed_observer::SpeedObserverParams,
    /// Current- and jerk-limited speed reference with torque feed-forward; off by default.
    pub start_ref: super::start_ref::StartRefParams,
}

impl DriveParams {
    /// Check every parameter and their coherence; the first violation is returned.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.motor.validate()?;
        self.tuning.validate()?;
        self.observer.validate()?;
        self.pll.validate()?;
        self.current.validate()?;
        self.speed.validate()?;
        self.control.validate()?;
        self.startup.validate()?;
        self.speed_obs.validate(&self.motor)?;
        self.start_ref.validate(self)?;
        // The start-up currents must respect the drive's current limit.
        for (name, v) in [
            ("startup.align_current", self.startup.align_current),
            ("startup.ramp_current", self.startup.ramp_current),
        ] {
            if v > self.speed.i_max {
                return Err(ParamError::new(
                    name,
                    v,
                    format!("<= speed_ctrl.i_max = {}", self.speed.i_max),
                ));
            }
        }
        Ok(())
    }

    /// The `digital-10k` profile (docs/design.md §6): T_s = 100 µs, Δ above the sampled stability
    /// limit π·k·T_s/(2·L_s), PLL re-tuned with the mid-interval phase detector, delay
    /// compensation on, start-up `if_ramp` with `restart` on loss of lock (docs/tuning.md).
    pub fn digital_10k() -> Self {
        let mut p = Self::default();
        p.control.t_s = 100e-6;
        p.control.delay_comp = true;
        // Tuning study (docs/tuning.md): π·k·T_s/(Δ·L_s) = 0.31, λ0 five times the speed-loop
        // bandwidth; λ0 ≤ 800 loses lock in S7a, Δ ≤ 1000 is noisy at 100 r/min.
        p.observer.delta = 2000.0;
        p.pll.lambda0 = 2500.0;
        p.pll.lambda_min = 100.0;
        p.pll.midpoint = true;
        // Industrial start for an unknown rotor angle (docs/tuning.md, S8).
        p.startup.mode = StartupMode::IfRamp;
        p.startup.on_loss_of_lock = LossOfLockAction::Restart;
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        DriveParams::default().validate().unwrap();
    }

    #[test]
    fn errors_name_the_parameter_the_value_and_the_limit() {
        let mut p = DriveParams::default();
        p.motor.l_s = -1e-3;
        let e = p.validate().unwrap_err();
        assert_eq!(e.name, "motor.L_s");
        let msg = e.to_string();
        assert!(msg.contains("motor.L_s") && msg.contains("-0.001") && msg.contains("> 0"));

        type Case = (fn(&mut DriveParams), &'static str);
        let cases: Vec<Case> = vec![
            (|p| p.control.t_s = 0.0, "control.Ts"),
            (|p| p.control.t_s = f64::NAN, "control.Ts"),
            (|p| p.observer.k = -1.0, "observer.k"),
            (|p| p.observer.delta = 0.0, "observer.Delta"),
            (|p| p.observer.gamma = 1.5, "observer.gamma"),
            (|p| p.motor.pole_pairs = 0, "motor.pole_pairs"),
            (|p| p.motor.psi_f = f64::INFINITY, "motor.psi_f"),
            (|p| p.speed.kp = -0.5, "speed_ctrl.kp"),
            (|p| p.pll.lambda_min = 1e6, "pll.lambda_min"),
            (|p| p.startup.ramp_current = 150.0, "startup.ramp_current"),
            (|p| p.startup.check_band = 0.0, "startup.check_band"),
            (|p| p.startup.ramp_time = -1.0, "startup.ramp_time"),
        ];
        for (mutate, name) in cases {
            let mut p = DriveParams::default();
            mutate(&mut p);
            assert_eq!(p.validate().unwrap_err().name, name);
        }
    }
}
