//! Start-up sequencer (`startup.mode = if_ramp`, docs/paper.md §14) and closed-loop supervision.
//!
//! Phases (the `startup_phase` output):
//!
//! * **Stopped**: zero voltage until the speed reference is non-zero (its sign is the direction
//!   of the start).
//! * **Align** (`align_time`): a current vector of `align_current` is imposed at a fixed angle in
//!   *voltage mode with a virtual resistance*: u = R̂_s·i* + k_pc·(i* − i), no integrator. A
//!   current-controlled align would leave the rotor an undamped pendulum (the current loop
//!   rejects the back-EMF that would otherwise damp it); here the EMF drives a current through
//!   R_s + k_pc, which damps the swing (≈ 1.5·p²·ψ_f²/(R_s + k_pc) N·m·s/rad). The first third of
//!   the time the vector sits at −90° from the final axis θ_a = 0 (in the start direction) with
//!   its magnitude rising linearly over the first half of that stage; then it turns to θ_a over
//!   half of the remaining time. Two axes 90° apart leave no initial rotor angle at the unstable
//!   equilibrium of both.
//! * **OpenLoop** (I/f): the current vector of `ramp_current` (PI current control in the forced
//!   frame, i_q* = 0 there) rotates at the forced speed ω_f, which follows a raised-cosine ramp
//!   from 0 to the target ω_t = dir·min(handover_speed, |speed_ref|)·p in `ramp_time` (zero
//!   acceleration at both ends, so the rotor's load-angle swing is barely excited), then follows
//!   changes of the target at the ramp's peak acceleration. Once the ramp has ended the
//!   convergence check runs every sample: |mean(ω̂ − ω_f)| ≤ check_band·|ω_f|,
//!   |mean(|ê| − ψ_f|ω̂|)| ≤ lock_emf_tol·ψ_f|ω̄|, |asin ε| ≤ lock_angle_tol, σ = dir and
//!   |wrap(θ̂ − θ_f)| < 90°, the means exponential with the time constant check_time/2 over the
//!   I/f (the estimates carry the current sensors' noise, which a per-sample band would have to
//!   be as wide as, and one noisy sample would restart the count). (The
//!   normalised PLL has a second stable equilibrium θ̂ = θ + π with σ = −sgn ω̂, which the align
//!   swing can leave it in; while the estimate contradicts the forced vector by more than 90° or
//!   σ ≠ dir the PLL is re-seeded from θ_f, ω_f.) N = check_time/T_s consecutive passes hand
//!   over; no pass within `check_timeout` is a failed start. The check runs only when
//!   |ω_t| ≥ 2·lock_omega_min; below that the drive stays in I/f (nothing to observe).
//! * **Handover** (`handover_time`): from its first sample the control frame is the estimated
//!   one. The open-loop current vector I·(cos δ, sin δ), δ = θ_f − θ̂, is expressed in that frame,
//!   the current-PI integrators are rotated by δ (and the feed-forward subtracted), and the speed
//!   PI integrator is preset so that i_q* = I·sin δ: the physical current and voltage vectors are
//!   continuous (no torque step). i_d* = I·cos δ is then blended linearly to 0 while the speed
//!   PI holds the forced speed: the angle difference between the forced and the estimated frame
//!   is removed gradually.
//! * **ClosedLoop**: the sensorless drive; the speed PI follows `speed_ref`.
//! * **Low-speed I/f** (phase OpenLoop, with a known and compensated blanking time t_d): below
//!   ω_low = 5·u_dc·t_d/(T_s·ψ_f), where the blanking voltage is 20 % of the back-EMF, the
//!   estimate is not trusted. Closed loop enters it when the reference falls below 0.8·ω_low: the
//!   forced vector takes over the q current at a load angle of at most 60° ahead of θ̂, the
//!   forced speed starts at ω̂ and follows the reference at the ramp's peak acceleration, through
//!   zero as well; the current follows the load angle the estimate shows (up at once, down over
//!   check_time/2, within i_max); `observer_locked` is false. The convergence check hands back
//!   above ω_low; a start to a reference below ω_low stays there.
//! * **Fault**: zero voltage, latched until `enable` goes false.
//!
//! Supervision in closed loop (and handover), unless `on_loss_of_lock = ignore`:
//! * loss of lock: `observer_locked` false for `fault_time` while |ω*_e| ≥ 2·lock_omega_min;
//! * stall: the speed PI saturated at ±i_max for `fault_time` with a speed error that has not
//!   decreased since saturation began (a load above the torque limit, a blocked rotor).
//!
//! Either fault, and a failed start, raises a [`FaultEvent`] and is handled as configured:
//! restart (back to Align, estimator reset; after `max_restarts` restarts: stop) or stop.

use super::params::{FlyingStart, LossOfLockAction, SafeState, StartupParams};
use crate::numeric::code::{coded_enum, Code};
use crate::numeric::math::frames::wrap_2pi;
use core::f64::consts::{FRAC_PI_2, PI};

coded_enum! {
    /// Phase of the start-up sequence (the `startup_phase` output).
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum StartupPhase {
        /// Zero voltage: disabled, measuring the current sensors' offsets, or waiting for a
        /// speed reference (if_ramp).
        #[default]
        Stopped = 0,
        Align = 1,
        /// I/f: the start's ramp, or the low-speed mode.
        OpenLoop = 2,
        Handover = 3,
        ClosedLoop = 4,
        /// Stopped after a fault (zero voltage) until `enable` goes false.
        Fault = 5,
        /// Self-commissioning at standstill and in its own I/f spin (`startup.mode = identify`).
        Identify = 6,
        /// Flying start: gates off and short zero-vector pulses find the speed, direction and
        /// angle of a rotor that may still turn ([`super::flying`]).
        Catch = 7,
        /// The rotor turns faster than the DC link can hold (a current flows through the
        /// diodes with the gates off): gates off, or shorted (`startup.safe_state`), until it
        /// has slowed down; then the catch again.
        Coast = 8,
    }
}

coded_enum! {
    /// What went wrong.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum FaultKind {
        /// `observer_locked` false for `fault_time` in closed loop.
        LossOfLock = 1,
        /// Speed PI saturated with a speed error that does not decrease (load above the limit).
        Stall = 2,
        /// The convergence check did not pass within `check_timeout`.
        FailedStart = 3,
        /// Self-commissioning could not measure the motor (the log says why).
        Identification = 4,
        /// A current sensor reads more at rest than a sensor's offset can be
        /// ([`FaultEvent::offset`] says which phase and how much).
        SensorOffset = 5,
        /// In the low-speed I/f the rotor no longer follows the forced vector: its estimated
        /// back-EMF is that of a rotor well faster than the forced speed (a load above what
        /// the I/f current carries pulled it out).
        PullOut = 6,
    }
}

coded_enum! {
    /// What the drive did about it.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum FaultAction {
        Restart = 1,
        Stop = 2,
    }
}

/// A supervision event of one sample (reported through the FMU log).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultEvent {
    pub kind: FaultKind,
    pub action: FaultAction,
    /// Restarts done so far, this one included.
    pub restarts: u32,
    /// Estimated mechanical speed (rad/s) and reference (rad/s) when it was detected.
    pub speed_est: f64,
    pub speed_ref: f64,
    /// For [`FaultKind::SensorOffset`]: the phase (0 = a), its reading at rest and the limit (A).
    pub offset: Option<(u8, f64, f64)>,
}

impl FaultEvent {
    /// Compact code for the state serialisation: 0 = none.
    pub fn code(e: &Option<Self>) -> u32 {
        e.map_or(0, |e| (e.kind.code() * 16 + e.action.code()) as u32)
    }

    pub fn from_code(x: u32) -> Result<Option<Self>, String> {
        if x == 0 {
            return Ok(None);
        }
        let unknown = || format!("serialized state: fault event {x} is unknown");
        let kind = FaultKind::from_code(x / 16).ok_or_else(unknown)?;
        let action = FaultAction::from_code(x % 16).ok_or_else(unknown)?;
        Ok(Some(Self {
            kind,
            action,
            restarts: 0,
            speed_est: 0.0,
            speed_ref: 0.0,
            offset: None,
        }))
    }
}

impl core::fmt::Display for FaultEvent {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let rpm = 60.0 / core::f64::consts::TAU;
        let what = match self.kind {
            FaultKind::LossOfLock => "loss of lock: the speed/angle estimate is no longer trustworthy (EMF inconsistent with the speed or PLL error large)",
            FaultKind::Stall => "stall: speed controller saturated at speed_ctrl.i_max and the speed error is not decreasing (load above the torque limit?)",
            FaultKind::FailedStart => "failed start: the observer did not pass the convergence check within startup.check_timeout",
            FaultKind::PullOut => "pull-out: in the low-speed I/f the estimated back-EMF is that of a rotor turning at least twice as fast as the forced vector and faster than the speed where the estimate is trusted (a load above what the I/f current carries)",
            FaultKind::Identification => "identification failed (the preceding message says which measurement and why)",
            FaultKind::SensorOffset => {
                let (x, v, lim) = self.offset.unwrap_or((0, f64::NAN, f64::NAN));
                return write!(
                    f,
                    "current sensor offset: phase {} reads {v:.4} A at rest with zero voltage, beyond the {lim:.4} A a sensor offset can plausibly be (10 % of speed_ctrl.i_max; a broken sensor, a wrong scaling, or a current flowing); stopping: zero voltage until enable = false",
                    ["a", "b", "c"][x.min(2) as usize]
                );
            }
        };
        write!(
            f,
            "{what}; speed_est = {:.1} r/min, speed_ref = {:.1} r/min; ",
            self.speed_est * rpm,
            self.speed_ref * rpm
        )?;
        match self.action {
            FaultAction::Restart => write!(
                f,
                "re-entering the start-up sequence (restart {})",
                self.restarts
            ),
            FaultAction::Stop => write!(f, "stopping: zero voltage until enable = false"),
        }
    }
}

/// State of the sequencer (plain data).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StartupState {
    pub phase: StartupPhase,
    /// Samples since the phase was entered.
    pub n: u64,
    /// Direction of the start, ±1.
    pub dir: f64,
    /// Forced angle θ_f (rad, electrical) and forced speed ω_f (rad/s, electrical).
    pub theta_f: f64,
    pub omega_f: f64,
    /// Forced speed at the end of the raised-cosine ramp (rad/s electrical, signed).
    pub omega_ramp: f64,
    /// Magnitude of the open-loop current vector of the last open-loop sample (A).
    pub i_ol: f64,
    /// d-current at the start of the handover, in the estimated frame (A).
    pub i_d0: f64,
    /// Speed reference held during the handover (rad/s mechanical).
    pub speed_hold: f64,
    /// Consecutive passes of the convergence check.
    pub pass: u32,
    /// The convergence check's means over the I/f (exponential, time constant check_time/2):
    /// ω̂ − ω_f (rad/s electrical) and |ê| − ψ_f·|ω̂| (V).
    pub dw_mean: f64,
    pub de_mean: f64,
    /// In the low-speed I/f, the mean |ê| (V, exponential, time constant check_time/2): the
    /// pull-out check.
    pub e_low: f64,
    /// Integral of the I/f current control in the forced frame (V), `startup.if_integral`.
    pub if_int_d: f64,
    pub if_int_q: f64,
    /// The I/f continues the identification's spin (no integral there: that spin is unloaded
    /// by design and its measurements were made with the plain voltage mode).
    pub resumed: bool,
    /// In the low-speed I/f, entered from closed loop below the speed where the back-EMF is
    /// trusted (the current `i_ol` held, the forced speed following the reference, also
    /// through zero).
    pub low: bool,
    /// That speed, this sample (rad/s electrical; 0 = no low-speed mode), from the DC link.
    pub omega_low: f64,
    /// Consecutive samples unlocked / saturated-and-not-recovering in closed loop.
    pub bad_lock: u32,
    pub bad_stall: u32,
    /// |speed error| when the speed PI saturated.
    pub stall_err0: f64,
    /// Restarts since enable.
    pub restarts: u32,
    /// The drive has driven the rotor since instantiation or reset (kept while disabled): a
    /// later start may find it turning.
    pub spun: bool,
}

/// What the current control does in this sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// All gates off, estimator held in reset.
    Off,
    /// The three lower switches on (zero voltage, an active short circuit), estimator held in
    /// reset.
    Short,
    /// A sample of the flying start (`begin` on its first).
    Catch { begin: bool },
    /// Above the bus speed: the safe state, waiting for the rotor to slow down.
    Coast,
    /// Voltage-mode align: current `i` (A) along the angle `theta` (rad).
    Align { theta: f64, i: f64 },
    /// I/f: PI current control of (i, 0) in the frame at `theta`, rotating at `omega` (rad/s).
    OpenLoop { theta: f64, omega: f64, i: f64 },
    /// Blend: i_d* = i_d0·`blend`, speed PI on `speed_ref` (rad/s mechanical); `first` on the
    /// first handover sample (the drive presets the controllers then).
    Handover {
        blend: f64,
        speed_ref: f64,
        first: bool,
    },
    /// Sensorless closed loop on the user's speed reference.
    Closed,
}

/// What supervision needs from one sample (after observer and PLL have advanced).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// `observer_locked` of this sample.
    pub locked: bool,
    /// Estimated electrical speed (rad/s).
    pub omega_hat: f64,
    /// |ê| (V).
    pub e_mag: f64,
    /// PLL phase error |asin ε| (rad).
    pub angle_err: f64,
    /// Speed reference (rad/s mechanical).
    pub speed_ref: f64,
    /// PLL direction σ (±1) and wrap(θ̂ − θ_f) (rad), for the open-loop check.
    pub sigma: f64,
    pub angle_vs_forced: f64,
    /// Speed PI saturated at ±i_max in the direction of its error.
    pub saturated: bool,
    /// |p·ω_ref − ω̂| (rad/s electrical) against the user's speed reference (in closed loop).
    pub speed_err: f64,
}

/// Per-sample constants of the sequencer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartupCoeffs {
    pub params: StartupParams,
    /// Pole pairs.
    pub p: f64,
    pub psi_f: f64,
    pub t_s: f64,
    n_align: u64,
    n_align1: u64,
    n_ramp: u64,
    n_check: u32,
    n_timeout: u64,
    n_handover: u64,
    n_fault: u32,
    /// Weight of a new sample in the convergence check's means: 1 − exp(−T_s/τ), τ = check_time/2.
    a_check: f64,
    /// The low-speed mode's speed per volt of u_dc (rad/s electrical per V): LOW_RATIO·t_d/(T_s·ψ_f)
    /// with a compensated blanking time t_d, else 0.
    low_per_volt: f64,
    /// The current limit (A) of the low-speed I/f.
    i_max: f64,
    /// Samples of the safe state between two looks at a rotor above the bus speed with the
    /// gates shorted (`fault_time`).
    n_coast: u64,
}

/// Below the electrical speed at which the blanking voltage u_dc·t_d/T_s is 20 % of the back-EMF
/// ψ_f·ω (ω_low = 5·u_dc·t_d/(T_s·ψ_f)) the estimate is not trusted: closed loop hands over to
/// the low-speed I/f (at 0.8·ω_low) and back (at ω_low). The ratio sits between what was
/// measured: behind 1 % of compensated blanking, closed loop lost lock on every zoo motor where
/// that voltage was 40 % of the EMF or more, and held where it was 8 % (docs/holdmap.md).
const LOW_RATIO: f64 = 5.0;
/// Largest load angle of the low-speed I/f's current vector against the torque it takes over.
const LOW_ANGLE: f64 = PI / 3.0;
/// The pull-out check of the low-speed I/f ([`StartupCoeffs::pull_out_speed`]): an EMF of a
/// rotor at more than these multiples of the forced speed and of ω_low.
const PULL_OUT_FORCED: f64 = 2.0;
const PULL_OUT_LOW: f64 = 1.5;

fn samples(t: f64, t_s: f64) -> u64 {
    (t / t_s).round() as u64
}

impl StartupCoeffs {
    pub fn new(params: &StartupParams, p: f64, psi_f: f64, t_s: f64) -> Self {
        let n_align = samples(params.align_time, t_s);
        Self {
            params: *params,
            p,
            psi_f,
            t_s,
            n_align,
            n_align1: n_align / 3,
            n_ramp: samples(params.ramp_time, t_s),
            n_check: samples(params.check_time, t_s).clamp(1, u32::MAX as u64) as u32,
            n_timeout: samples(params.check_timeout, t_s),
            n_handover: samples(params.handover_time, t_s),
            n_fault: samples(params.fault_time, t_s).clamp(1, u32::MAX as u64) as u32,
            a_check: if params.check_time > 0.0 {
                1.0 - (-2.0 * t_s / params.check_time).exp()
            } else {
                1.0
            },
            low_per_volt: 0.0,
            i_max: f64::INFINITY,
            n_coast: samples(params.fault_time, t_s).max(1),
        }
    }

    /// With the low-speed mode: a compensated blanking time `dead_time` (s) at the sample (and
    /// carrier) period `t_s`, the current limit `i_max` (A).
    pub fn with_low_speed(mut self, dead_time: f64, t_s: f64, i_max: f64) -> Self {
        if dead_time > 0.0 && self.psi_f > 0.0 {
            self.low_per_volt = LOW_RATIO * dead_time / (t_s * self.psi_f);
            self.i_max = i_max;
        }
        self
    }

    /// The low-speed mode's speed (rad/s electrical) at the DC-link voltage `u_dc` (V).
    #[inline]
    pub fn omega_low(&self, u_dc: f64) -> f64 {
        self.low_per_volt * u_dc.max(0.0)
    }

    fn enter(st: &mut StartupState, phase: StartupPhase) {
        st.phase = phase;
        st.n = 0;
        st.pass = 0;
        st.bad_lock = 0;
        st.bad_stall = 0;
    }

    /// Into I/f (the start's, the low-speed mode's or the identification's continuation): the
    /// convergence check's means and the I/f integral start from zero.
    fn enter_open_loop(st: &mut StartupState) {
        Self::enter(st, StartupPhase::OpenLoop);
        st.dw_mean = 0.0;
        st.de_mean = 0.0;
        st.e_low = 0.0;
        st.if_int_d = 0.0;
        st.if_int_q = 0.0;
    }

    /// The forced speed one sample on toward `target` (rad/s electrical), at most at the
    /// raised-cosine ramp's peak acceleration (π/2)·|ω_ramp|/ramp_time.
    fn toward(&self, st: &StartupState, target: f64) -> f64 {
        let a = if self.params.ramp_time > 0.0 {
            FRAC_PI_2 * st.omega_ramp.abs() / self.params.ramp_time
        } else {
            f64::INFINITY
        };
        st.omega_f + (target - st.omega_f).clamp(-a * self.t_s, a * self.t_s)
    }

    /// Target forced speed (rad/s electrical, signed) for the speed reference (rad/s mech).
    /// (Above the low-speed mode's speed `omega_low`, rad/s electrical, by 10 %, so that the
    /// convergence check can hand over.)
    fn target(&self, dir: f64, speed_ref: f64, omega_low: f64) -> f64 {
        let hand = self.params.handover_speed.max(1.1 * omega_low / self.p);
        dir * hand.min(speed_ref.abs()) * self.p
    }

    /// Whether the estimate can be checked at the forced speed `omega_f` (rad/s electrical).
    fn observable(&self, omega: f64) -> bool {
        omega.abs() >= 2.0 * self.params.lock_omega_min
    }

    /// The electrical speed (rad/s) above which a rotor's EMF in the low-speed I/f says it has
    /// pulled out: twice the forced speed, and half again the speed where the estimate is
    /// trusted (below ω_low the EMF estimate is off by about the residual of the blanking
    /// voltage, at most a fifth of ψ_f·ω_low, so a rotor that follows stays below 1.2·ψ_f·ω_low).
    fn pull_out_speed(&self, st: &StartupState) -> f64 {
        (PULL_OUT_FORCED * st.omega_f.abs()).max(PULL_OUT_LOW * st.omega_low)
    }

    /// Whether the convergence check may hand over at the forced speed `omega` (rad/s
    /// electrical): observable, and not below the low-speed mode's speed.
    fn trusted(&self, st: &StartupState, omega: f64) -> bool {
        self.observable(omega) && omega.abs() >= st.omega_low
    }

    /// Closed loop to the low-speed I/f, bumpless: the forced vector takes over the q current
    /// (the torque) at a load angle of at most 60° ahead of the estimated rotor axis θ̂, with
    /// at least the I/f current (within the current limit); the forced speed starts at ω̂.
    pub fn enter_low_speed(&self, st: &mut StartupState, theta_hat: f64, omega_hat: f64, i_q: f64) {
        let i = (i_q.abs() / LOW_ANGLE.sin())
            .max(self.params.ramp_current)
            .min(self.i_max.max(self.params.ramp_current));
        let delta = (i_q / i).clamp(-1.0, 1.0).asin();
        Self::enter_open_loop(st);
        st.low = true;
        st.resumed = false;
        st.theta_f = wrap_2pi(theta_hat + delta);
        st.omega_f = omega_hat;
        st.omega_ramp = self.params.handover_speed * self.p;
        st.i_ol = i;
        st.n = self.n_ramp + 1;
        if omega_hat != 0.0 {
            st.dir = omega_hat.signum();
        }
    }

    /// The safe state (`startup.safe_state`) is the active short circuit (else all gates off).
    #[inline]
    pub fn safe_shorted(&self) -> bool {
        self.params.safe_state == SafeState::ShortCircuit
    }

    /// The command of the safe state.
    fn safe(&self) -> Command {
        if self.safe_shorted() {
            Command::Short
        } else {
            Command::Off
        }
    }

    /// Whether a start from `Stopped` (or a restart) catches first.
    fn catches(&self, st: &StartupState) -> bool {
        match self.params.flying_start {
            FlyingStart::Off => false,
            FlyingStart::Auto => st.spun,
            FlyingStart::Always => true,
        }
    }

    /// The catch found the rotor at rest (or not worth catching): the start from rest.
    pub fn caught_at_rest(&self, st: &mut StartupState) {
        Self::enter(st, StartupPhase::Align);
    }

    /// The catch saw a current with the gates off: the rotor is above the bus speed.
    pub fn caught_overspeed(&self, st: &mut StartupState) {
        Self::enter(st, StartupPhase::Coast);
    }

    /// In `Coast` with the safe state shorted, whether to look again with the gates off (every
    /// `fault_time`).
    pub fn coast_over(&self, st: &mut StartupState) -> bool {
        st.n = st.n.saturating_add(1);
        st.n >= self.n_coast
    }

    /// Back into the catch (from `Coast`), begun in this sample.
    pub fn recatch(&self, st: &mut StartupState) {
        Self::enter(st, StartupPhase::Catch);
        st.n = 1;
    }

    /// The catch found the rotor turning at the electrical angle `theta` and speed `omega`
    /// (rad, rad/s): where the estimate is trusted, the hand-over to closed loop at that
    /// speed, with a zero open-loop current at the caught angle (the drive presets the observer
    /// and the PLL); slower, the low-speed I/f from there. Returns the command of this sample
    /// (None: the drive asks [`Self::pre`] for it).
    pub fn caught(&self, st: &mut StartupState, theta: f64, omega: f64) -> Option<Command> {
        st.dir = omega.signum();
        if self.trusted(st, omega) {
            Self::enter_open_loop(st);
            st.low = false;
            st.resumed = false;
            st.theta_f = wrap_2pi(theta);
            st.omega_f = omega;
            st.omega_ramp = omega;
            st.i_ol = 0.0;
            return Some(self.enter_handover(st));
        }
        self.enter_low_speed(st, theta, omega, 0.0);
        None
    }

    /// In closed loop, whether the low-speed I/f takes over: the reference (rad/s mechanical)
    /// below 0.8·ω_low and the estimated speed `omega_hat` (rad/s electrical) below ω_low. A
    /// faster rotor (one caught after a pull-out, a reversal's deceleration) is brought down by
    /// the closed loop's own torque first, to where the estimate stops being trusted: a forced
    /// vector does not brake a loaded rotor.
    pub fn wants_low_speed(&self, st: &StartupState, speed_ref: f64, omega_hat: f64) -> bool {
        st.phase == StartupPhase::ClosedLoop
            && st.omega_low > 0.0
            && (speed_ref * self.p).abs() < 0.8 * st.omega_low
            && omega_hat.abs() < st.omega_low
    }

    /// Decide the command of this sample (and make the time-driven transitions).
    /// `speed_ref` is the user's mechanical speed reference (rad/s). Each phase's sample is a
    /// method: `None` when it has entered another phase, whose sample follows at once.
    #[inline(always)]
    pub fn pre(&self, st: &mut StartupState, speed_ref: f64) -> Command {
        loop {
            let cmd = match st.phase {
                StartupPhase::Fault => Some(self.safe()),
                // the identification's phases are not the sequencer's (treated as stopped)
                StartupPhase::Identify => Some(Command::Off),
                StartupPhase::Stopped => self.stopped(st, speed_ref),
                StartupPhase::Catch => {
                    let begin = st.n == 0;
                    st.n = st.n.saturating_add(1);
                    Some(Command::Catch { begin })
                }
                StartupPhase::Coast => Some(Command::Coast),
                StartupPhase::Align => self.align(st, speed_ref),
                StartupPhase::OpenLoop if st.low => Some(self.low_speed(st, speed_ref)),
                StartupPhase::OpenLoop => self.open_loop(st, speed_ref),
                StartupPhase::Handover => self.handover(st),
                StartupPhase::ClosedLoop => Some(Command::Closed),
            };
            if let Some(cmd) = cmd {
                return cmd;
            }
        }
    }

    /// `Stopped`: off until the speed reference is non-zero (its sign the direction), then the
    /// catch (a rotor that may still turn) or the align.
    #[inline(always)]
    fn stopped(&self, st: &mut StartupState, speed_ref: f64) -> Option<Command> {
        if speed_ref == 0.0 {
            return Some(Command::Off);
        }
        st.dir = speed_ref.signum();
        let catch = self.catches(st);
        st.spun = true;
        Self::enter(
            st,
            if catch {
                StartupPhase::Catch
            } else {
                StartupPhase::Align
            },
        );
        None
    }

    /// `Align`: the vector at −90° in the start direction, its current rising over the first
    /// half of the first third, then turning to the final axis; then the I/f.
    #[inline(always)]
    fn align(&self, st: &mut StartupState, speed_ref: f64) -> Option<Command> {
        let s = &self.params;
        let n = st.n;
        if n >= self.n_align {
            Self::enter_open_loop(st);
            st.theta_f = 0.0;
            st.omega_f = 0.0;
            st.resumed = false;
            st.omega_ramp = self.target(st.dir, speed_ref, st.omega_low);
            return None;
        }
        let off = -st.dir * FRAC_PI_2;
        let (theta, i) = if n < self.n_align1 {
            let rise = (n as f64 / (0.5 * self.n_align1 as f64)).min(1.0);
            (off, s.align_current * rise)
        } else {
            let m = (n - self.n_align1) as f64;
            let half = 0.5 * (self.n_align - self.n_align1) as f64;
            let turn = (m / half).min(1.0);
            (off * (1.0 - turn), s.align_current)
        };
        Some(Command::Align {
            theta: wrap_2pi(theta),
            i,
        })
    }

    /// The hand-over's first sample from the I/f at the forced speed.
    fn enter_handover(&self, st: &mut StartupState) -> Command {
        Self::enter(st, StartupPhase::Handover);
        st.speed_hold = st.omega_f / self.p;
        Command::Handover {
            blend: 1.0,
            speed_ref: st.speed_hold,
            first: true,
        }
    }

    /// The low-speed I/f: the held current, the forced speed following the reference at the
    /// ramp's peak acceleration, through zero; back to closed loop through the convergence
    /// check once the reference is trusted again.
    #[inline(always)]
    fn low_speed(&self, st: &mut StartupState, speed_ref: f64) -> Command {
        if st.pass >= self.n_check {
            st.low = false;
            return self.enter_handover(st);
        }
        let target = self.target(speed_ref.signum(), speed_ref, st.omega_low);
        let omega = self.toward(st, target);
        if omega != 0.0 {
            st.dir = omega.signum();
        }
        st.omega_f = omega;
        let theta = st.theta_f;
        st.theta_f = wrap_2pi(theta + omega * self.t_s);
        Command::OpenLoop {
            theta,
            omega,
            i: st.i_ol,
        }
    }

    /// The start's I/f: the raised-cosine ramp, then the target at the ramp's peak
    /// acceleration until the convergence check hands over (or the low-speed I/f takes it).
    #[inline(always)]
    fn open_loop(&self, st: &mut StartupState, speed_ref: f64) -> Option<Command> {
        let s = &self.params;
        if speed_ref == 0.0 {
            Self::enter(st, StartupPhase::Stopped);
            return Some(Command::Off);
        }
        if speed_ref.signum() != st.dir {
            // reversal requested before closed loop: start again the other way
            st.dir = speed_ref.signum();
            Self::enter(st, StartupPhase::Align);
            return None;
        }
        if st.pass >= self.n_check {
            return Some(self.enter_handover(st));
        }
        let n = st.n;
        let (omega, frac) = if n < self.n_ramp {
            let x = 0.5 * (1.0 - (PI * n as f64 / self.n_ramp as f64).cos());
            (st.omega_ramp * x, x)
        } else {
            if !st.resumed && st.omega_low > 0.0 && !self.trusted(st, st.omega_f) {
                // the reference is below the speed where the estimate is trusted:
                // the low-speed I/f holds it (its current follows the load)
                st.low = true;
            }
            // follow a changed target at the ramp's peak acceleration; a resumed spin (the
            // identification's) is held at the speed its owner asks for: the rotor it spins
            // may be heavier than the start-up's design, which must not decelerate it
            let target = if st.resumed {
                st.dir * speed_ref.abs() * self.p
            } else {
                self.target(st.dir, speed_ref, st.omega_low)
            };
            (self.toward(st, target), 1.0)
        };
        // the identification's spin continues with its own current
        let i = if st.resumed {
            st.i_ol
        } else {
            s.align_current + (s.ramp_current - s.align_current) * frac
        };
        st.omega_f = omega;
        st.i_ol = i;
        let theta = st.theta_f;
        st.theta_f = wrap_2pi(theta + omega * self.t_s);
        Some(Command::OpenLoop { theta, omega, i })
    }

    /// `Handover`: the open loop's d current blended out over `handover_time`, then closed loop.
    #[inline(always)]
    fn handover(&self, st: &mut StartupState) -> Option<Command> {
        if st.n >= self.n_handover {
            Self::enter(st, StartupPhase::ClosedLoop);
            return None;
        }
        let blend = 1.0 - st.n as f64 / self.n_handover as f64;
        Some(Command::Handover {
            blend,
            speed_ref: st.speed_hold,
            first: false,
        })
    }

    /// Continue an I/f spin begun elsewhere (the identification's) after the ramp: forced angle
    /// `theta` and speed `omega` (rad, rad/s electrical), direction `dir`, the spin's current
    /// `i` (A, kept, without the I/f integral); the convergence check runs from the next
    /// sample and the forced speed moves to the speed reference its owner gives (not the
    /// start-up's own hand-over speed) at the ramp's peak acceleration.
    pub fn resume_open_loop(
        &self,
        st: &mut StartupState,
        dir: f64,
        theta: f64,
        omega: f64,
        i: f64,
    ) {
        Self::enter_open_loop(st);
        st.dir = dir;
        st.theta_f = theta;
        st.omega_f = omega;
        st.omega_ramp = omega;
        st.i_ol = i;
        st.n = self.n_ramp + 1;
        st.resumed = true;
        st.spun = true;
    }

    /// In I/f, whether the PLL should be re-seeded from the forced angle and speed: its estimate
    /// contradicts the forced vector by more than 90° or its direction is wrong (the drive then
    /// sets θ̂ = θ_f, ω̂ = ω_f, σ = dir, as VESC presets its observer from the open-loop angle).
    pub fn reseed_pll(&self, st: &StartupState, sigma: f64, angle_vs_forced: f64) -> bool {
        st.phase == StartupPhase::OpenLoop
            && self.observable(st.omega_f)
            && (sigma != st.dir || angle_vs_forced.abs() >= FRAC_PI_2)
    }

    /// Supervision after the sample: convergence check, loss of lock, stall. Returns the fault
    /// of this sample, if any, after applying the reaction to the phase (the drive resets the
    /// estimator on a restart).
    #[inline(always)]
    pub fn post(&self, st: &mut StartupState, o: &Observation) -> Option<FaultEvent> {
        let s = &self.params;
        st.n = st.n.saturating_add(1);
        if st.phase == StartupPhase::OpenLoop && st.low {
            // the low-speed I/f's current follows the load: the rotor lags the forced vector by
            // the load angle δ (from the estimate, which is good enough for this at low speed),
            // and i·sin δ is the torque-producing part; the current that carries it at δ = 45°,
            // within [ramp_current, i_max]: at once when the load rises (a rotor pulls out
            // within a swing period), over check_time/2 when it falls
            let tq = st.i_ol * o.angle_vs_forced.sin().abs();
            let want = (tq / core::f64::consts::FRAC_1_SQRT_2)
                .clamp(s.ramp_current, self.i_max.max(s.ramp_current));
            st.i_ol = if want > st.i_ol {
                want
            } else {
                st.i_ol + self.a_check * (want - st.i_ol)
            };
            st.e_low += self.a_check * (o.e_mag - st.e_low);
        }
        let fault = match st.phase {
            StartupPhase::OpenLoop
                if st.low
                    && s.on_loss_of_lock != LossOfLockAction::Ignore
                    && st.e_low > self.psi_f * self.pull_out_speed(st) =>
            {
                Some(FaultKind::PullOut)
            }
            StartupPhase::OpenLoop if self.trusted(st, st.omega_f) => {
                // The speed and EMF errors are judged on their means over about check_time/2:
                // the PLL's speed and the EMF estimate carry the current sensors' noise, which a
                // per-sample band would have to be wide enough for (a single noisy sample would
                // restart the count), while a mean error is what tells a converged estimate.
                let a = self.a_check;
                st.dw_mean += a * ((o.omega_hat - st.omega_f) - st.dw_mean);
                st.de_mean += a * ((o.e_mag - self.psi_f * o.omega_hat.abs()) - st.de_mean);
                let checked = st.n > self.n_ramp;
                let e_exp = self.psi_f * (st.omega_f + st.dw_mean).abs();
                // The rotor lags the forced vector by the load angle, |δ| < 90° in stable I/f;
                // an estimate 180° off (a PLL equilibrium with σ = −sgn ω̂) must never pass.
                let conv = checked
                    && st.dw_mean.abs() <= s.check_band * st.omega_f.abs()
                    && st.de_mean.abs() <= s.lock_emf_tol * e_exp
                    && o.angle_err <= s.lock_angle_tol
                    && o.sigma == st.dir
                    && o.angle_vs_forced.abs() < FRAC_PI_2;
                st.pass = if conv { st.pass.saturating_add(1) } else { 0 };
                let waited = st.n.saturating_sub(self.n_ramp);
                (s.on_loss_of_lock != LossOfLockAction::Ignore
                    && st.pass < self.n_check
                    && waited > self.n_timeout)
                    .then_some(FaultKind::FailedStart)
            }
            StartupPhase::Handover | StartupPhase::ClosedLoop
                if s.on_loss_of_lock != LossOfLockAction::Ignore =>
            {
                let demanded = self.observable(o.speed_ref * self.p);
                st.bad_lock = if !o.locked && demanded {
                    st.bad_lock.saturating_add(1)
                } else {
                    0
                };
                if o.saturated {
                    if st.bad_stall == 0 {
                        st.stall_err0 = o.speed_err;
                    }
                    st.bad_stall = if o.speed_err >= st.stall_err0 {
                        st.bad_stall.saturating_add(1)
                    } else {
                        0
                    };
                } else {
                    st.bad_stall = 0;
                }
                if st.bad_stall >= self.n_fault {
                    Some(FaultKind::Stall)
                } else if st.bad_lock >= self.n_fault {
                    Some(FaultKind::LossOfLock)
                } else {
                    None
                }
            }
            _ => None,
        };
        let kind = fault?;
        let restart =
            s.on_loss_of_lock == LossOfLockAction::Restart && st.restarts < s.max_restarts;
        let action = if restart {
            st.restarts += 1;
            st.dir = if o.speed_ref != 0.0 {
                o.speed_ref.signum()
            } else {
                st.dir
            };
            // the rotor may still turn: catch it first (which aligns it if it is at rest)
            let next = if self.catches(st) {
                StartupPhase::Catch
            } else {
                StartupPhase::Align
            };
            Self::enter(st, next);
            FaultAction::Restart
        } else {
            Self::enter(st, StartupPhase::Fault);
            FaultAction::Stop
        };
        Some(FaultEvent {
            kind,
            action,
            restarts: st.restarts,
            speed_est: o.omega_hat / self.p,
            speed_ref: o.speed_ref,
            offset: None,
        })
    }
}

// ---- Saved state (FMU state serialisation): the phase and the counters, then the floats; the
// two flags `resumed` and `low` have their own place further on in the format (put_flags). ----

impl crate::numeric::persist::Persist for StartupState {
    fn put_ints(&self, w: &mut dyn crate::numeric::persist::StateWriter) {
        w.u32(self.phase as u32);
        w.u64(self.n);
        for x in [self.pass, self.bad_lock, self.bad_stall, self.restarts] {
            w.u32(x);
        }
    }

    fn get_ints(&mut self, r: &mut dyn crate::numeric::persist::StateReader) -> Result<(), String> {
        self.phase = r.get_code(PHASE)?;
        self.n = r.u64()?;
        self.pass = r.u32()?;
        self.bad_lock = r.u32()?;
        self.bad_stall = r.u32()?;
        self.restarts = r.u32()?;
        Ok(())
    }

    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in [
            &mut self.dir,
            &mut self.theta_f,
            &mut self.omega_f,
            &mut self.omega_ramp,
            &mut self.i_ol,
            &mut self.i_d0,
            &mut self.speed_hold,
            &mut self.stall_err0,
            &mut self.dw_mean,
            &mut self.de_mean,
            &mut self.e_low,
            &mut self.if_int_d,
            &mut self.if_int_q,
        ] {
            f(x);
        }
    }
}

impl StartupState {
    /// The flags `resumed`, `low` and `spun` (after the offset calibration's integers in the format).
    pub fn put_flags(&self, w: &mut dyn crate::numeric::persist::StateWriter) {
        w.put_bool(self.resumed);
        w.put_bool(self.low);
        w.put_bool(self.spun);
    }

    /// Read what [`StartupState::put_flags`] wrote.
    pub fn get_flags(
        &mut self,
        r: &mut dyn crate::numeric::persist::StateReader,
    ) -> Result<(), String> {
        use crate::numeric::control::sensor_cal::CAL_FLAG;
        self.resumed = r.get_bool(CAL_FLAG)?;
        self.low = r.get_bool(CAL_FLAG)?;
        self.spun = r.get_bool("startup spun")?;
        Ok(())
    }
}

/// How the phase is named in an error of the saved state (the sequencer's and the output's).
pub(crate) const PHASE: &str = "startup_phase";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::control::params::StartupMode;

    fn coeffs() -> StartupCoeffs {
        let p = StartupParams {
            mode: StartupMode::IfRamp,
            on_loss_of_lock: LossOfLockAction::Restart,
            ..Default::default()
        };
        StartupCoeffs::new(&p, 4.0, 0.25, 100e-6)
    }

    fn obs(speed_ref: f64) -> Observation {
        Observation {
            locked: false,
            omega_hat: 0.0,
            e_mag: 0.0,
            angle_err: 0.0,
            speed_ref,
            sigma: 1.0,
            angle_vs_forced: 0.0,
            saturated: false,
            speed_err: 0.0,
        }
    }

    /// Phases follow in order with the configured durations; the forced speed ramp is smooth and
    /// ends at the capped target; no handover without passing the check.
    #[test]
    fn sequence_times_and_ramp() {
        let c = coeffs();
        let mut st = StartupState::default();
        assert_eq!(c.pre(&mut st, 0.0), Command::Off);
        assert_eq!(st.phase, StartupPhase::Stopped);
        let w_ref = 104.72; // 1000 r/min
        let mut phases = Vec::new();
        let mut last_omega = 0.0f64;
        let mut max_dw = 0.0f64;
        for _ in 0..2000 {
            let cmd = c.pre(&mut st, -w_ref);
            if let Command::OpenLoop { omega, i, .. } = cmd {
                assert!(omega <= 0.0, "reverse start forces a negative speed");
                assert!((i - 30.0).abs() < 1e-12);
                max_dw = max_dw.max((omega - last_omega).abs());
                last_omega = omega;
            }
            if phases.last() != Some(&st.phase) {
                phases.push(st.phase);
            }
            c.post(&mut st, &obs(-w_ref));
        }
        assert_eq!(phases, vec![StartupPhase::Align, StartupPhase::OpenLoop]);
        let target = -c.params.handover_speed * 4.0;
        assert!((st.omega_f - target).abs() < 1e-9);
        // peak acceleration of the raised cosine: π/2·ω_t/T_r
        let a = FRAC_PI_2 * target.abs() / c.params.ramp_time;
        assert!(max_dw <= a * c.t_s * 1.001, "{max_dw}");
    }

    /// A converged estimate hands over after N passes; a stall in closed loop restarts (through
    /// the flying start) up to max_restarts times and then stops.
    #[test]
    fn handover_then_stall_restarts_then_stops() {
        let c = coeffs();
        let mut st = StartupState::default();
        let w_ref = 104.72;
        let mut saw_handover_first = false;
        let mut k = 0;
        while st.phase != StartupPhase::ClosedLoop && k < 10_000 {
            if let Command::Handover { first: true, .. } = c.pre(&mut st, w_ref) {
                saw_handover_first = true;
            }
            let mut o = obs(w_ref);
            o.omega_hat = st.omega_f;
            o.e_mag = 0.25 * st.omega_f.abs();
            o.locked = true;
            assert!(c.post(&mut st, &o).is_none());
            k += 1;
        }
        assert!(saw_handover_first);
        assert_eq!(st.phase, StartupPhase::ClosedLoop);
        // align 1000 + ramp 600 + check 100 + handover 100 samples
        assert!((1795..=1810).contains(&k), "{k}");
        for r in 1..=4 {
            st.phase = StartupPhase::ClosedLoop;
            let mut ev = None;
            for _ in 0..200 {
                c.pre(&mut st, w_ref);
                let mut o = obs(w_ref);
                o.locked = true;
                o.saturated = true;
                o.speed_err = 50.0;
                if let Some(e) = c.post(&mut st, &o) {
                    ev = Some(e);
                    break;
                }
            }
            let e = ev.expect("stall detected");
            assert_eq!(e.kind, FaultKind::Stall);
            if r <= 3 {
                assert_eq!(e.action, FaultAction::Restart);
                // the rotor may still turn: the restart catches it first
                assert_eq!(st.phase, StartupPhase::Catch);
            } else {
                assert_eq!(e.action, FaultAction::Stop);
                assert_eq!(st.phase, StartupPhase::Fault);
                assert_eq!(c.pre(&mut st, w_ref), Command::Off);
            }
        }
    }

    /// In the low-speed I/f a rotor that follows the forced vector (its EMF that of the forced
    /// speed, plus the blanking residual) never trips the pull-out check; one whose EMF is that
    /// of three times the trusted speed does, within a few of the check's time constants, and
    /// the reaction is the restart (through the catch).
    #[test]
    fn low_speed_pull_out() {
        let c = coeffs().with_low_speed(1e-6, 100e-6, 40.0);
        let u_dc = 300.0;
        let mut st = StartupState {
            omega_low: c.omega_low(u_dc),
            spun: true,
            ..Default::default()
        };
        let w_low = st.omega_low;
        assert!(w_low > 0.0);
        let w_ref = 0.5 * w_low / c.p; // mechanical, below 0.8·ω_low
        st.phase = StartupPhase::ClosedLoop;
        assert!(
            !c.wants_low_speed(&st, w_ref, 2.0 * w_low),
            "a fast rotor is braked first"
        );
        assert!(c.wants_low_speed(&st, w_ref, 0.9 * w_low));
        c.enter_low_speed(&mut st, 0.0, 0.9 * w_low, 1.0);
        let follow = |st: &StartupState| Observation {
            e_mag: c.psi_f * st.omega_f.abs() + 0.2 * c.psi_f * w_low,
            ..obs(w_ref)
        };
        for _ in 0..20_000 {
            c.pre(&mut st, w_ref);
            let o = follow(&st);
            assert_eq!(
                c.post(&mut st, &o),
                None,
                "a following rotor is no pull-out"
            );
        }
        assert!(st.low && st.phase == StartupPhase::OpenLoop);
        // τ = check_time/2: the mean crosses 1.5·ψ_f·ω_low from below at EMF 3·ψ_f·ω_low
        // after τ·ln 2
        let n_tau = 0.5 * c.params.check_time / c.t_s;
        let mut n = 0;
        let ev = loop {
            c.pre(&mut st, w_ref);
            let o = Observation {
                e_mag: 3.0 * c.psi_f * w_low,
                ..obs(w_ref)
            };
            n += 1;
            if let Some(ev) = c.post(&mut st, &o) {
                break ev;
            }
            assert!(n as f64 <= 3.0 * n_tau, "no pull-out after {n} samples");
        };
        assert_eq!(ev.kind, FaultKind::PullOut);
        assert_eq!(ev.action, FaultAction::Restart);
        assert_eq!(st.phase, StartupPhase::Catch);
        assert!(ev.to_string().starts_with("pull-out"));
    }
}
