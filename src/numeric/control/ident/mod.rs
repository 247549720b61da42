//! Self-commissioning (`startup.mode = identify`): measure R_s, L_s, ψ_f and J of an unknown
//! SPMSM with nothing but what a real inverter has — voltage commands, sampled phase currents
//! and the DC-link voltage — then let auto tuning design the drive from the measured values.
//!
//! Only the pole pairs, `motor.i_rated` and `motor.n_rated` are needed (and `motor.J`, if known,
//! skips the inertia test). The stages (the `id_stage` output; equations in
//! `docs/commissioning.md`):
//!
//! | stage | what is applied | what is measured |
//! |---|---|---|
//! | Pulse | ±U for one sample along α, then β; U doubles until the current answers | apparent inductance L_app = U·T_s/Δi (sets the gains of the stages below); no answer = open phase |
//! | Level1, Level2 | DC current 0.2·i_rated, then 0.4·i_rated along α (PI from L_app) | R_s = Δū/Δī between the two levels (the inverter's constant drop cancels); when asked for, the blanking time t_d = 3·u₀·T_s/(4·u_dc) from the error voltage u₀ = ū − R_s·ī |
//! | InjectD, InjectQ | the Level2 voltage frozen, plus a square wave ±U_h along α, then β | L from the ripple amplitude a = (U_h/R_s)·tanh(N·T_s·R_s/(2L)) |
//! | Align, Spin | a current vector 0.5·i_rated: aligned, then an I/f ramp to 0.2·n_rated | ψ_f ≈ mean |e|/|ω_f|, e = u − R_s·i − L_s·di/dt |
//! | Handover | the start-up sequencer's I/f check and handover at the test speed (0.2·n_rated, or 1.25·ω_low behind a compensated inverter), tuned from the values so far | – |
//! | Psi | sensorless closed loop holding the test speed | ψ_f = mean ê_q / mean |ω̂| (i_d ≈ 0: no L_s error in first order) |
//! | InertiaUp, InertiaDown | a speed ramp to 0.5·n_rated and back to the test speed, its rate limited so that the regression takes four windows | J = K_t·Δi_q/Δ(dω/dt) (a constant load cancels) |
//!
//! Each measurement settles first (consecutive windows agree), then averages four windows; the
//! uncertainty reported is the difference between the estimates of the first and the second
//! half. A condition that makes a value meaningless ends identification with an [`IdFail`] and
//! zero voltage — never a value presented as good.

use crate::numeric::code::{coded_enum, Code};
use crate::numeric::math::frames::{park, wrap_2pi, AlphaBeta, CosSin, Dq};
use core::f64::consts::{FRAC_PI_2, PI};
use core::ops::ControlFlow;

/// Largest half-period of the square-wave injection (samples).
pub const N_HALF_MAX: usize = 8;
/// Rated acceleration time (0 → n_rated at i_rated, s) of the rotor the speed loop is designed for
/// during the closed-loop tests, while J is unknown: half auto tuning's lightest rotor.
pub const TAU_LIGHT: f64 = 0.5 * super::tuning::TAU_M_LIGHT;
/// Rated acceleration time assumed for the heaviest rotor (s): sets the I/f ramp while J is unknown.
const TAU_HEAVY: f64 = 0.3;

coded_enum! {
    /// Identification stage (the `id_stage` output).
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum IdStage {
        /// Waiting for a non-zero speed reference (its sign is the direction of the spin).
        #[default]
        Off = 0,
        Pulse = 1,
        Level1 = 2,
        Level2 = 3,
        InjectD = 4,
        InjectQ = 5,
        Align = 6,
        Spin = 7,
        Handover = 8,
        Psi = 9,
        InertiaUp = 10,
        InertiaDown = 11,
        /// Finished: the identified values are applied and the drive runs to `speed_ref`.
        Done = 12,
        /// Stopped by an [`IdFail`] (zero voltage until `enable` goes false).
        Failed = 13,
    }
}

impl IdStage {
    /// The stage of a code (the serialised state's u32).
    pub fn from_code(x: u32) -> Option<Self> {
        <Self as Code>::from_code(x)
    }

    /// Whether the identification sequencer itself commands the voltage in this stage.
    pub fn owns_voltage(self) -> bool {
        (IdStage::Pulse as u32..=IdStage::Spin as u32).contains(&(self as u32))
    }
}

/// Why identification stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IdFail {
    /// The largest test pulse (V) moved the current by less than the threshold (A) on one axis.
    NoCurrent {
        axis: char,
        u: f64,
        di: f64,
        limit: f64,
    },
    /// The first, smallest pulse (V) already drove the current (A) beyond the limit (A).
    OverCurrent { u: f64, i: f64, limit: f64 },
    /// The DC test current (A) needs more than the available voltage (V).
    VoltageLimit { i: f64, u_max: f64 },
    /// A measurement did not settle within its time (s).
    NotSettled { stage: IdStage, time: f64 },
    /// The ripple says L_s cannot be resolved at this T_s: a·R/U_h (1) at or above the limit.
    InductanceUnresolved { ratio: f64, limit: f64 },
    /// The back-EMF (V) at the test speed is below what the measurement resolves (V).
    EmfTooSmall { e: f64, limit: f64 },
    /// The sensorless estimate lost lock during a spinning test.
    LostLock { stage: IdStage },
    /// The acceleration test's two slopes (rad/s²) do not give a positive inertia.
    BadAcceleration { up: f64, down: f64 },
    /// A value out of its plausible range (value, limit).
    Implausible {
        name: &'static str,
        value: f64,
        limit: f64,
    },
}

impl core::fmt::Display for IdFail {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            IdFail::NoCurrent { axis, u, di, limit } => write!(
                f,
                "no current flows on the {axis} axis: a {u:.4} V pulse for one sample moved it by {di:.4} A (< {limit:.4} A): open phase or motor not connected?"
            ),
            IdFail::OverCurrent { u, i, limit } => write!(
                f,
                "current limit reached at the first step: a {u:.4e} V pulse for one sample gave |i| = {i:.4} A > {limit:.4} A (1.35*motor.i_rated): the inductance is too small for this control.Ts and u_dc"
            ),
            IdFail::VoltageLimit { i, u_max } => write!(
                f,
                "the resistance test current {i:.4} A needs more than the available {u_max:.4} V (u_dc/sqrt(3)): R_s too large for this u_dc, or motor.i_rated too high"
            ),
            IdFail::NotSettled { stage, time } => write!(
                f,
                "the {stage:?} measurement did not settle within {time:.3} s"
            ),
            IdFail::InductanceUnresolved { ratio, limit } => write!(
                f,
                "L_s cannot be resolved: the current ripple reaches {ratio:.4} of its resistive limit (>= {limit}), L_s/R_s is too short for control.Ts"
            ),
            IdFail::EmfTooSmall { e, limit } => write!(
                f,
                "EMF too small to measure: |e| = {e:.4e} V at the test speed (< {limit:.4e} V): no magnet flux, or the rotor does not turn"
            ),
            IdFail::LostLock { stage } => write!(
                f,
                "the sensorless estimate lost lock during the {stage:?} test"
            ),
            IdFail::BadAcceleration { up, down } => write!(
                f,
                "the inertia test gave accelerations {up:.4} and {down:.4} rad/s2 that do not bracket zero: load not constant?"
            ),
            IdFail::Implausible { name, value, limit } => {
                write!(f, "identified {name} = {value:.4e} is out of range (limit {limit:.4e})")
            }
        }
    }
}

/// What one sample of identification reports (through the FMU log).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IdEvent {
    /// A stage measured `name` = `value` with the relative uncertainty `unc` (1).
    Measured {
        name: &'static str,
        value: f64,
        unc: f64,
        /// Duration of the stage (s).
        time: f64,
    },
    /// L_d and L_q differ by more than 10 % of their mean: the motor is not surface-mounted
    /// (the drive uses them apart).
    Saliency {
        l_d: f64,
        l_q: f64,
    },
    /// Identification finished and the values were applied.
    Done {
        time: f64,
    },
    Failed(IdFail),
}

impl core::fmt::Display for IdEvent {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            IdEvent::Measured {
                name,
                value,
                unc,
                time,
            } => write!(
                f,
                "identification: {name} = {value:.6e} (uncertainty {:.2} %, stage took {time:.3} s)",
                100.0 * unc
            ),
            IdEvent::Saliency { l_d, l_q } => write!(
                f,
                "identification: L_d = {l_d:.4e} H and L_q = {l_q:.4e} H differ by more than 10 % of their mean: the motor is salient, the drive uses them apart (motor.L_d, motor.L_q)"
            ),
            IdEvent::Done { time } => write!(
                f,
                "identification done after {time:.3} s: values applied (id.* outputs), auto tuning re-run, running to speed_ref"
            ),
            IdEvent::Failed(e) => write!(f, "identification failed: {e}; stopping: zero voltage until enable = false"),
        }
    }
}

/// Identified values (0 until known). `level` says how far they are applied: 0 none, 1 R_s, L_s
/// and the I/f flux (for the handover), 2 all (identification done).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IdResult {
    pub r_s: f64,
    pub l_d: f64,
    pub l_q: f64,
    pub psi_f: f64,
    pub j: f64,
    /// The inverter's blanking time (s) from its error voltage at standstill, when asked for
    /// (`control.dead_time = 0` with `control.dead_time_comp` on); 0 otherwise or below
    /// [`DEAD_TIME_FLOOR`] of T_s.
    pub dead_time: f64,
    pub level: u32,
}

impl IdResult {
    /// L_s in use: the mean of the two axes.
    pub fn l_s(&self) -> f64 {
        0.5 * (self.l_d + self.l_q)
    }

    /// The two axes differ by more than 10 % of their mean: the design uses them apart.
    pub fn salient(&self) -> bool {
        (self.l_q - self.l_d).abs() > 0.1 * self.l_s()
    }
}

/// What the drive saw in one closed-loop sample of the spinning tests.
#[derive(Clone, Copy, Debug)]
pub struct Spinning {
    /// The start-up sequencer is in closed loop.
    pub closed: bool,
    /// The speed below which the drive does not trust its back-EMF estimate (rad/s
    /// electrical; 0 without blanking compensation), see [`IdentCoeffs::w_test`].
    pub omega_low: f64,
    /// The lock flag.
    pub locked: bool,
    /// ω̂ (rad/s electrical).
    pub omega: f64,
    /// The EMF on the estimated q axis with the sign of ω̂ (V).
    pub e_q: f64,
    /// The measured q current (A).
    pub i_q: f64,
}

/// Settle-then-measure of a ratio Σnum/Σden over windows: settled when two consecutive
/// windows agree within the tolerance, then four windows are averaged, two per half.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Settle {
    pub num: f64,
    pub den: f64,
    pub n: u64,
    /// Ratio of the last window (NaN-free: 0 before the first).
    pub prev: f64,
    /// Windows done: 0 … while settling; after settling, 1…4 measuring.
    pub phase: u32,
    pub h_num: [f64; 2],
    pub h_den: [f64; 2],
}

/// Result of a finished [`Settle`]: the ratio, its half-to-half uncertainty (relative) and the
/// sums.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    pub ratio: f64,
    pub unc: f64,
    pub num: f64,
    pub den: f64,
}

impl Settle {
    /// Add one sample; returns the measurement when four settled windows are complete.
    fn add(&mut self, num: f64, den: f64, n_win: u64, tol: f64) -> Option<Measured> {
        self.num += num;
        self.den += den;
        self.n += 1;
        if self.n < n_win {
            return None;
        }
        let r = if self.den != 0.0 {
            self.num / self.den
        } else {
            0.0
        };
        if self.phase == 0 {
            let settled = self.prev != 0.0 && (r - self.prev).abs() <= tol * r.abs();
            self.prev = r;
            if settled {
                self.phase = 1;
            }
        } else {
            let h = ((self.phase - 1) / 2) as usize;
            self.h_num[h] += self.num;
            self.h_den[h] += self.den;
            self.phase += 1;
        }
        self.num = 0.0;
        self.den = 0.0;
        self.n = 0;
        if self.phase < 5 {
            return None;
        }
        let (num, den) = (self.h_num[0] + self.h_num[1], self.h_den[0] + self.h_den[1]);
        let ratio = num / den;
        let half = |k: usize| self.h_num[k] / self.h_den[k];
        Some(Measured {
            ratio,
            unc: ((half(0) - half(1)) / ratio).abs(),
            num,
            den,
        })
    }
}

/// Sums of the pulse test (A).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PulseSums {
    /// The current along the pulse axis at the start of the cycle.
    pub i_start: f64,
    /// Σ of the residual currents after +U, −U of the axis in progress (four pulses).
    pub resid: f64,
    /// The first resistance of the α pulses (Ω).
    pub r0_alpha: f64,
}

/// Window sums of the resistance test.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WindowSums {
    /// Σ of the voltage applied along α (V).
    pub u: f64,
    /// Σ of the α and the β current (A).
    pub i_alpha: f64,
    pub i_beta: f64,
}

/// Sums of the inertia test (A).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InertiaSums {
    /// Σ of i_q over the middle of the span in progress.
    pub i_q: f64,
    /// The mean i_q of the way up.
    pub i_q_up: f64,
}

/// Plain-data state of the identification (saved with the FMU state).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IdentState {
    pub stage: IdStage,
    /// Samples in the stage, and since identification began.
    pub n: u64,
    pub n_total: u64,
    /// Direction of the spin (±1).
    pub dir: f64,
    /// Pulse test: the pulse in progress (0–63 on the α axis, 64–127 on β).
    pub pulse_n: u32,
    /// Resistance test, first level: 0 while a rough R_s comes from PI current control, 1 once
    /// the voltage mode measures.
    pub level_step: u32,
    /// Align: 0 with the vector at −90°·dir until the rotor is at rest, 1 turning it to 0,
    /// 2 at rest again.
    pub align_step: u32,
    /// Flux and inertia tests: consecutive samples without lock.
    pub unlocked: u32,
    /// Pulse or injection amplitude (V).
    pub amp: f64,
    /// Integrators of the first resistance step's current PI (α-β) (V).
    pub integ: AlphaBeta,
    /// Current of the previous sample (A), voltage applied over the previous interval (V).
    pub i_prev: AlphaBeta,
    pub u_prev: AlphaBeta,
    /// The command of two samples ago: the voltage applied over [t_k−1, t_k] (V).
    pub u_prev2: AlphaBeta,
    /// Σ of the pulse responses at the current amplitude, and the pulse width (samples; 0 = 1).
    pub pulse_sum: f64,
    pub pulse_w: u32,
    /// Pulse test: the current at the cycle's start, the residuals of the axis in progress, the
    /// first resistance of the α axis.
    pub pulse: PulseSums,
    /// Resistance test: the window sums of the applied voltage and the current.
    pub window: WindowSums,
    /// Inertia test: the sum of i_q over the span in progress and the mean of the way up.
    pub inertia: InertiaSums,
    /// Apparent inductances of the α and β pulses (H).
    pub l_app: [f64; 2],
    pub settle: Settle,
    /// Level 1: mean voltage and current; the level-2 voltage (V) the injection is biased on.
    pub u1: f64,
    pub i1: f64,
    pub u_bias: f64,
    /// Injection: half period (samples), bins of the periodic current (A·count) of the half in
    /// progress, and the ripple amplitude of the first half (A).
    pub n_half: u32,
    pub bins: [f64; 2 * N_HALF_MAX],
    pub ripple0: f64,
    /// Mean |e| at rest (noise floor) and the largest window mean of the align stage (V).
    pub e_floor: f64,
    pub e_peak: f64,
    /// Forced angle (rad) and speed (rad/s electrical) of align/spin.
    pub theta_f: f64,
    pub omega_f: f64,
    /// Flux the spin feeds forward (Wb), adapted from the measured |e|/|ω_f|.
    pub psi_ff: f64,
    /// Least-squares sums of ω̂_m(t) of the acceleration test: n, Σt, Σω, Σt·ω, Σt².
    pub reg: [f64; 5],
    /// Acceleration of the first half of the test (rad/s² mechanical).
    pub a_up: f64,
    pub result: IdResult,
    /// The values the drive's configuration in use was built from (`result` as it was when last
    /// applied; the drive applies a higher `result.level` at the start of the next sample).
    pub in_use: IdResult,
    /// The blanking time's uncertainty (relative), reported with its value after the
    /// resistance test.
    pub dead_time_unc: f64,
}

impl IdentState {
    fn clear_sums(&mut self) {
        self.pulse = PulseSums::default();
        self.window = WindowSums::default();
        self.inertia = InertiaSums::default();
    }

    fn clear_counters(&mut self) {
        self.pulse_n = 0;
        self.level_step = 0;
        self.align_step = 0;
        self.unlocked = 0;
    }

    fn enter(&mut self, stage: IdStage) {
        self.stage = stage;
        self.n = 0;
        self.clear_counters();
        self.settle = Settle::default();
    }
}

/// What a stage family's sample sets besides the voltage: the current reference and the event.
struct StepOut {
    i_ref: AlphaBeta,
    ev: Option<IdEvent>,
}

/// What the identification commands in a standstill/spin sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdCommand {
    /// Voltage for the next interval (V, α-β).
    pub u: AlphaBeta,
    /// Current reference (A, α-β), for the blanking-time compensation's sign.
    pub i_ref: AlphaBeta,
}

/// Constants of the identification, from the nameplate the user gives (p, i_rated, n_rated,
/// J if known) and T_s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdentCoeffs {
    pub t_s: f64,
    pub p: f64,
    pub i_rated: f64,
    /// Rated electrical speed (rad/s).
    pub w_rated: f64,
    /// What the user gave, whatever the configuration in use holds after identified values
    /// were applied.
    pub given: Given,
    /// Averaging window (samples).
    n_win: u64,
    /// Time limit of one measurement (samples).
    n_timeout: u64,
}

/// The user's own values of what identification may measure or set for its tests.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Given {
    /// `motor.J` (0 = identify it).
    pub j: f64,
    /// `current_ctrl.i_min` (0 = none; the closed-loop tests set their own behind a
    /// compensated inverter).
    pub i_min: f64,
    /// `control.dead_time` (0 with `control.dead_time_comp` on = identify it).
    pub dead_time: f64,
    /// `control.dead_time_comp`.
    pub dead_time_comp: bool,
}

impl Given {
    pub fn of(p: &super::params::DriveParams) -> Self {
        Self {
            j: p.motor.j,
            i_min: p.current.i_min,
            dead_time: p.control.dead_time,
            dead_time_comp: p.control.dead_time_comp,
        }
    }

    /// The blanking time is identified: not given, and its compensation asked for.
    pub fn identifies_dead_time(&self) -> bool {
        self.dead_time <= 0.0 && self.dead_time_comp
    }
}

/// A blanking time below this fraction of T_s is reported as none (the error voltage of the
/// resistance levels at the resolution of their settling; blanking in real inverters is
/// 0.5–3 % of the carrier period).
pub const DEAD_TIME_FLOOR: f64 = 5e-4;

/// Relative agreement of two consecutive windows that counts as settled.
const SETTLE_TOL: f64 = 0.005;

impl IdentCoeffs {
    pub fn new(t_s: f64, p: f64, i_rated: f64, n_rated: f64, given: Given) -> Self {
        Self {
            t_s,
            p,
            i_rated,
            w_rated: p * n_rated,
            given,
            n_win: ((5e-3 / t_s).ceil() as u64).max(50),
            n_timeout: ((0.6 / t_s).ceil() as u64).max(2000),
        }
    }

    fn i_max(&self) -> f64 {
        1.35 * self.i_rated
    }

    /// Forced test speed of the spin (rad/s electrical, unsigned).
    pub fn w_spin(&self) -> f64 {
        0.2 * self.w_rated
    }

    /// Held speed of the closed-loop tests (rad/s electrical, unsigned): the spin's, or a
    /// quarter above `omega_low` (the speed below which the drive does not trust its back-EMF
    /// estimate behind this inverter, rad/s electrical) where that is higher; at most
    /// 0.35·ω_rated, so that the inertia test's span to 0.5·ω_rated stays.
    pub fn w_test(&self, omega_low: f64) -> f64 {
        (1.25 * omega_low).clamp(self.w_spin(), 0.35 * self.w_rated)
    }

    /// The inertia test's largest reference slew rate (rad/s² mechanical): the middle half of
    /// its span, where the speed is regressed, takes at least four settle windows, so that the
    /// regression sees the speed estimate settled on the ramp rather than its lag turning over
    /// (a light rotor follows the drive's own ramp through that half in a few milliseconds).
    pub fn inertia_ramp(&self, omega_low: f64) -> f64 {
        let half_span = 0.5 * (0.5 * self.w_rated - self.w_test(omega_low)) / self.p;
        half_span / (4.0 * self.n_win as f64 * self.t_s)
    }

    fn fail(&self, st: &mut IdentState, e: IdFail) -> Option<IdEvent> {
        st.enter(IdStage::Failed);
        // (nothing reads them again; zero, they serialise as every other stage's)
        st.clear_sums();
        Some(IdEvent::Failed(e))
    }

    /// End identification with `e` in a standstill or spin sample: zero voltage from this
    /// sample on, the failure as the sample's event.
    fn stop<T>(
        &self,
        st: &mut IdentState,
        out: &mut StepOut,
        e: IdFail,
    ) -> ControlFlow<(IdCommand, Option<IdEvent>), T> {
        out.ev = self.fail(st, e);
        ControlFlow::Break((
            IdCommand {
                u: AlphaBeta::ZERO,
                i_ref: out.i_ref,
            },
            out.ev,
        ))
    }

    fn time(&self, n: u64) -> f64 {
        n as f64 * self.t_s
    }

    /// The identification has begun (or restarts) in direction `dir`.
    pub fn begin(&self, st: &mut IdentState, dir: f64) {
        *st = IdentState {
            dir,
            amp: 1e-3,
            ..IdentState::default()
        };
        st.enter(IdStage::Pulse);
    }

    /// PI gains of the standstill current control from the apparent inductance: k_p·T_s/L_app
    /// = 0.2 (stable with the one-sample delay for any R_s, L_s ≤ L_app), integral corner
    /// 0.02/T_s.
    fn standstill_pi(
        &self,
        st: &mut IdentState,
        i_ref: AlphaBeta,
        i: AlphaBeta,
        u_max: f64,
    ) -> AlphaBeta {
        let l_app = 0.5 * (st.l_app[0] + st.l_app[1]);
        let kp = 0.2 * l_app / self.t_s;
        let ki_ts = 0.02 * kp;
        let e = i_ref - i;
        let u = e * kp + st.integ;
        if u.norm() <= u_max {
            st.integ = st.integ + e * ki_ts;
            u
        } else {
            // x·(u_max/|u|), not `limit_to_circle`'s (x·u_max)/|u| (docs/architecture.md,
            // "Three voltage limits")
            u * (u_max / u.norm())
        }
    }

    /// Virtual resistance of the voltage-mode control: R̂_s (the swing of the rotor then sees
    /// about 2·R_s), at most 0.2·L/T_s (the sampled loop with its one-sample delay stays well
    /// damped).
    fn virtual_r(&self, r: f64, l: f64) -> f64 {
        r.min(0.2 * l / self.t_s)
    }

    /// The voltage mode ([`voltage_mode`](super::modulation::voltage_mode)) in the forced frame
    /// with the identified R_s, L_s, r_v = R_s (at most 0.2·L/T_s); the EMF term uses the flux
    /// estimate `psi_ff` the spin adapts from the measured |e|.
    fn forced_vmode(&self, st: &IdentState, i_ref: Dq, i: Dq, u_max: f64) -> Dq {
        let r = &st.result;
        let l = r.l_s();
        let r_v = self.virtual_r(r.r_s, l);
        super::modulation::voltage_mode(r.r_s, r_v, (l, l), st.psi_ff, st.omega_f, i_ref, i, u_max)
    }

    /// EMF over the last interval from the voltage equation (trapezoidal R_s term):
    /// e = u − R_s·(i_k + i_{k+1})/2 − L_s·(i_{k+1} − i_k)/T_s (V).
    fn emf(&self, st: &IdentState, i: AlphaBeta) -> AlphaBeta {
        let r = &st.result;
        st.u_prev2 - (st.i_prev + i) * (0.5 * r.r_s) - (i - st.i_prev) * (r.l_s() / self.t_s)
    }

    /// One standstill/spin sample: `i` the measured current at t_k, `u_dc` the DC link.
    /// Returns the command and, at the end of a stage, its event. The stage may change to
    /// Handover (the drive then applies `result` at level 1 and hands the spin to the start-up
    /// sequencer at θ_f, ω_f) or Failed.
    pub fn step(
        &self,
        st: &mut IdentState,
        i: AlphaBeta,
        u_dc: f64,
    ) -> (IdCommand, Option<IdEvent>) {
        let u_max = super::modulation::svpwm_limit(u_dc);
        let n = st.n;
        st.n += 1;
        st.n_total += 1;
        if i.norm() > 1.5 * self.i_max() && st.stage != IdStage::Pulse {
            let ev = self.fail(
                st,
                IdFail::OverCurrent {
                    u: st.u_prev.norm(),
                    i: i.norm(),
                    limit: 1.5 * self.i_max(),
                },
            );
            return (
                IdCommand {
                    u: AlphaBeta::ZERO,
                    i_ref: AlphaBeta::ZERO,
                },
                ev,
            );
        }
        let mut out = StepOut {
            i_ref: AlphaBeta::ZERO,
            ev: None,
        };
        let flow = match st.stage {
            IdStage::Pulse => self.pulse_sample(st, i, n, u_max, &mut out),
            IdStage::Level1 | IdStage::Level2 => {
                self.level_sample(st, i, n, (u_max, u_dc), &mut out)
            }
            IdStage::InjectD | IdStage::InjectQ => self.inject_sample(st, i, n, &mut out),
            IdStage::Align | IdStage::Spin => self.spin_sample(st, i, n, u_max, &mut out),
            _ => ControlFlow::Continue(AlphaBeta::ZERO),
        };
        let StepOut { i_ref, ev } = out;
        let u = match flow {
            ControlFlow::Continue(u) => u,
            ControlFlow::Break(r) => return r,
        };
        let u = if st.stage == IdStage::Failed {
            AlphaBeta::ZERO
        } else {
            u
        };
        st.i_prev = i;
        st.u_prev2 = st.u_prev;
        st.u_prev = u;
        (IdCommand { u, i_ref }, ev)
    }

    /// The pulse test (apparent inductance of each axis, a first resistance): one sample.
    fn pulse_sample(
        &self,
        st: &mut IdentState,
        i: AlphaBeta,
        n: u64,
        u_max: f64,
        out: &mut StepOut,
    ) -> ControlFlow<(IdCommand, Option<IdEvent>), AlphaBeta> {
        // cycles of 8·w samples: +U for w samples, −U for w, then 0; the +U interval is
        // [t_k+1, t_k+w+1], so the response is i(t_k+w+1) − i(t_k+1), read at the
        // cycle's sample w+1. w = 1 unless even the largest one-sample pulse is too
        // small (a short T_s against L_s): then w doubles.
        let w = st.pulse_w.max(1) as u64;
        let c = n % (8 * w);
        let axis = if st.pulse_n < 64 { 0 } else { 1 };
        let dir = if axis == 0 {
            AlphaBeta::new(1.0, 0.0)
        } else {
            AlphaBeta::new(0.0, 1.0)
        };
        let comp = |x: AlphaBeta| if axis == 0 { x.alpha } else { x.beta };
        if i.norm() > self.i_max() {
            return self.stop(
                st,
                out,
                IdFail::OverCurrent {
                    u: st.amp,
                    i: i.norm(),
                    limit: self.i_max(),
                },
            );
        }
        if c == 1 {
            st.pulse.i_start = comp(i);
        }
        if c == w + 1 {
            st.pulse_sum += comp(i) - st.pulse.i_start;
        }
        if c == 2 * w + 1 {
            // after +U then −U the current is left at −(U/R)(1 − a)², a = e^(−w·T_s·R/L):
            // the residual over the response is −(1 − a), so R ≈ −(residual/Δi)·L_app/
            // (w·T_s) (a first value for the resistance test's voltage mode)
            st.pulse.resid += comp(i) - st.pulse.i_start;
            let k = st.pulse_n % 64;
            st.pulse_n += 1;
            // four pulses per amplitude
            if k % 4 == 3 {
                self.pulse_amplitude(st, i, axis, w, u_max, out)?;
            }
        }
        let u = if c < w {
            st.amp
        } else if c < 2 * w {
            -st.amp
        } else {
            0.0
        };
        ControlFlow::Continue(dir * u)
    }

    /// Four pulses at one amplitude done: the apparent inductance of the axis and a first
    /// resistance when the response is large enough (then the β axis, or the resistance test),
    /// otherwise a longer pulse, a larger amplitude or no current at all.
    fn pulse_amplitude(
        &self,
        st: &mut IdentState,
        i: AlphaBeta,
        axis: usize,
        w: u64,
        u_max: f64,
        out: &mut StepOut,
    ) -> ControlFlow<(IdCommand, Option<IdEvent>)> {
        let mean = st.pulse_sum / 4.0;
        let resid = st.pulse.resid / 4.0;
        st.pulse_sum = 0.0;
        st.pulse.resid = 0.0;
        let target = 0.1 * self.i_rated;
        if mean >= 0.5 * target {
            let t_p = w as f64 * self.t_s;
            st.l_app[axis] = st.amp * t_p / mean;
            let r0_axis = -resid / mean * st.l_app[axis] / t_p;
            if axis == 0 {
                st.pulse.r0_alpha = r0_axis;
                st.pulse_n = 64;
                st.n = 0;
                st.amp = 1e-3;
                st.i_prev = i;
                return ControlFlow::Break((
                    IdCommand {
                        u: AlphaBeta::ZERO,
                        i_ref: out.i_ref,
                    },
                    None,
                ));
            }
            let r0 = 0.5 * (st.pulse.r0_alpha + r0_axis);
            st.enter(IdStage::Level1);
            st.clear_sums();
            // physically 0 < R₀ < L_app/T_s (1 − a < 1); outside, noise or the
            // inverter's blanking at zero current spoilt it: the PI step instead
            let l_app = 0.5 * (st.l_app[0] + st.l_app[1]);
            if r0 > 0.0 && r0 < l_app / (w as f64 * self.t_s) {
                // the pulses' resistance starts the voltage mode directly
                st.result.r_s = r0;
                st.level_step = 1;
            }
            out.ev = Some(IdEvent::Measured {
                name: "L_app (pulse)",
                value: 0.5 * (st.l_app[0] + st.l_app[1]),
                unc: ((st.l_app[0] - st.l_app[1]) / (st.l_app[0] + st.l_app[1])).abs(),
                time: self.time(st.n_total),
            });
        } else if st.amp >= 0.5 * u_max && w < 64 {
            // the largest amplitude for one sample is not enough: twice as long
            st.pulse_w = 2 * w as u32;
            st.n = 0;
        } else if st.amp >= 0.5 * u_max {
            out.ev = self.fail(
                st,
                IdFail::NoCurrent {
                    axis: if axis == 0 { 'a' } else { 'b' },
                    u: st.amp,
                    di: mean,
                    limit: 0.5 * target,
                },
            );
        } else {
            // the next amplitude: aim at the target, at most ×4, at least ×1.5
            let scale = if mean > 0.0 { target / mean } else { 4.0 };
            st.amp = (st.amp * scale.clamp(1.5, 4.0)).min(0.5 * u_max);
        }
        ControlFlow::Continue(())
    }

    /// The two current levels of the resistance test: one sample.
    fn level_sample(
        &self,
        st: &mut IdentState,
        i: AlphaBeta,
        n: u64,
        (u_max, u_dc): (f64, f64),
        out: &mut StepOut,
    ) -> ControlFlow<(IdCommand, Option<IdEvent>), AlphaBeta> {
        let (u, rise) = self.level_voltage(st, i, n, u_max, out);
        if u.norm() >= u_max * 0.999 && n > self.n_win {
            let i = out.i_ref.alpha;
            return self.stop(st, out, IdFail::VoltageLimit { i, u_max });
        }
        if let Some(m) = self.level_window(st, i, rise, out.i_ref) {
            self.level_settled(st, m, (u_max, u_dc), out)?;
        }
        // (the first level twice as long: a rotor that starts near the unstable 180° of
        // the test axis creeps out of it slowly when the voltage mode damps it heavily)
        let limit = if st.stage == IdStage::Level1 { 2 } else { 1 } * self.n_timeout;
        if st.n > limit && st.stage != IdStage::Failed {
            let stage = st.stage;
            out.ev = self.fail(
                st,
                IdFail::NotSettled {
                    stage,
                    time: self.time(n),
                },
            );
        }
        ControlFlow::Continue(u)
    }

    /// The resistance test's voltage: PI current control of a quarter of the first level for a
    /// rough R_s, then the voltage mode. Sets the current reference; returns the voltage and
    /// the first level's rise (0–1).
    fn level_voltage(
        &self,
        st: &mut IdentState,
        i: AlphaBeta,
        n: u64,
        u_max: f64,
        out: &mut StepOut,
    ) -> (AlphaBeta, f64) {
        let level = if st.stage == IdStage::Level1 {
            0.2
        } else {
            0.4
        };
        // the first level rises over 20 windows: a rotor far from the test axis falls
        // into it with the little energy of a small current (damped), not the full one
        let rise = if st.stage == IdStage::Level1 && st.level_step == 0 {
            1.0
        } else if st.stage == IdStage::Level1 {
            (n as f64 / (20 * self.n_win) as f64).min(1.0)
        } else {
            1.0
        };
        out.i_ref = AlphaBeta::new(level * self.i_rated * rise, 0.0);
        let u = if st.stage == IdStage::Level1 && st.level_step == 0 {
            // a rough R_s first: PI current control of a quarter of the level for two
            // windows (the rotor turns towards the vector, undamped by this control, so
            // the torque is kept small)
            let u = self.standstill_pi(st, out.i_ref * 0.25, i, u_max);
            st.settle.num += st.u_prev.alpha;
            st.settle.den += i.alpha;
            if n + 1 == self.n_win {
                st.settle = Settle::default();
            } else if n + 1 >= 2 * self.n_win {
                let r = st.settle.num / st.settle.den;
                st.result.r_s = if r > 0.0 { r } else { 0.0 };
                st.settle = Settle::default();
                st.level_step = 1;
            }
            u
        } else {
            // voltage mode with a virtual resistance equal to the rough R_s and no
            // integrator: u = R̂·i* + R̂·(i* − i). The rotor swinging towards the vector
            // induces a current through about 2·R_s, which damps it; the current
            // settles near i* (the level need not be exact: R_s = Δū/Δī)
            let r = st.result.r_s;
            let r_v = self.virtual_r(r, 0.5 * (st.l_app[0] + st.l_app[1]));
            out.i_ref * (r + r_v) - i * r_v
        };
        (u, rise)
    }

    /// The resistance test's windows while it measures: the settled ratio ū/ī, if this sample
    /// completes it.
    fn level_window(
        &self,
        st: &mut IdentState,
        i: AlphaBeta,
        rise: f64,
        i_ref: AlphaBeta,
    ) -> Option<Measured> {
        let measuring = st.stage == IdStage::Level2 || st.level_step == 1;
        // apparent resistance ū/ī of the applied voltage and the current
        let m = if measuring {
            st.settle
                .add(st.u_prev.alpha, i.alpha, self.n_win, SETTLE_TOL)
        } else {
            None
        };
        // while settling: a window whose mean current misses the level by more than
        // 10 % corrects R̂ to the window's ū/ī (in voltage mode that is R_s itself once
        // the rotor is at rest) and starts settling again
        // ... and a window with a β current above 2 % of the α current (the rotor
        // still swinging: its EMF drives current across the vector) does not count
        let mut m = m;
        if measuring {
            st.window.u += st.u_prev.alpha;
            st.window.i_alpha += i.alpha;
            st.window.i_beta += i.beta;
            if st.settle.n == 0 {
                let WindowSums {
                    u: u_w,
                    i_alpha: i_w,
                    i_beta: i_b,
                } = st.window;
                st.clear_sums();
                let off = (i_w / (self.n_win as f64 * i_ref.alpha) - 1.0).abs() > 0.1;
                // (only at the full level: at a small current the inverter's blanking
                // voltage dominates ū; only with the rotor at rest, whose swing EMF is
                // in ū otherwise; and by at most a factor of 2 per window)
                let r_w = u_w / i_w;
                let moving = i_b.abs() > 0.02 * i_w.abs();
                if off && rise >= 1.0 && !moving && r_w > 0.0 {
                    let r = st.result.r_s;
                    st.result.r_s = if r > 0.0 {
                        r_w.clamp(0.5 * r, 2.0 * r)
                    } else {
                        r_w
                    };
                }
                if off || moving {
                    st.settle = Settle::default();
                    m = None;
                }
            }
        }
        m
    }

    /// A level settled: level 1 starts level 2; level 2 gives R_s = Δū/Δī and sets up the
    /// injection.
    fn level_settled(
        &self,
        st: &mut IdentState,
        m: Measured,
        (u_max, u_dc): (f64, f64),
        out: &mut StepOut,
    ) -> ControlFlow<(IdCommand, Option<IdEvent>)> {
        st.clear_sums();
        let cnt = 4.0 * self.n_win as f64;
        let (u_mean, i_mean) = (m.num / cnt, m.den / cnt);
        if st.stage == IdStage::Level1 {
            st.u1 = u_mean;
            st.i1 = i_mean;
            let r = st.result.r_s;
            st.enter(IdStage::Level2);
            st.result.r_s = r;
        } else {
            let r = (u_mean - st.u1) / (i_mean - st.i1);
            if r.is_nan() || r <= 0.0 {
                return self.stop(
                    st,
                    out,
                    IdFail::Implausible {
                        name: "R_s",
                        value: r,
                        limit: 0.0,
                    },
                );
            }
            st.result.r_s = r;
            // the inverter's error voltage: what the levels' line ū = R_s·ī + u₀ leaves at
            // zero current; with the current along α (phase a positive, b and c negative) each
            // leg loses sgn(i)·u_dc·t_d/T_s, whose α component is (4/3)·u_dc·t_d/T_s
            if self.given.identifies_dead_time() {
                let u0 = u_mean - r * i_mean;
                let t_d = 0.75 * u0 * self.t_s / u_dc;
                if t_d > 0.25 * self.t_s {
                    return self.stop(
                        st,
                        out,
                        IdFail::Implausible {
                            name: "dead_time",
                            value: t_d,
                            limit: 0.25 * self.t_s,
                        },
                    );
                }
                st.result.dead_time = if t_d >= DEAD_TIME_FLOOR * self.t_s {
                    t_d
                } else {
                    0.0
                };
                st.dead_time_unc = (m.unc * u_mean / u0).abs();
            }
            st.u_bias = u_mean;
            st.i1 = i_mean;
            // the spread of the level-2 ratio, scaled to the difference
            let unc = m.unc * u_mean / (u_mean - st.u1);
            out.ev = Some(IdEvent::Measured {
                name: "R_s",
                value: r,
                unc,
                time: self.time(st.n_total),
            });
            // injection half period ≈ a quarter of the apparent time constant
            let l_app = 0.5 * (st.l_app[0] + st.l_app[1]);
            let nh = (0.25 * l_app / (r * self.t_s)).round();
            st.n_half = (nh as u32).clamp(1, N_HALF_MAX as u32);
            let x = st.n_half as f64 * self.t_s * r / l_app;
            // ripple amplitude 0.1·i_rated: a = (U_h/R)·tanh(x/2)
            let amp = 0.1 * self.i_rated * r / (0.5 * x).tanh();
            st.amp = amp.min(0.5 * (u_max - u_mean.abs()).max(0.0));
            st.bins = [0.0; 2 * N_HALF_MAX];
            st.enter(IdStage::InjectD);
        }
        ControlFlow::Continue(())
    }

    /// The square-wave injection on each axis (inductances): one sample.
    fn inject_sample(
        &self,
        st: &mut IdentState,
        i: AlphaBeta,
        n: u64,
        out: &mut StepOut,
    ) -> ControlFlow<(IdCommand, Option<IdEvent>), AlphaBeta> {
        if st.stage == IdStage::InjectD && n == 0 && self.given.identifies_dead_time() {
            // (the resistance test's own event took its last sample)
            out.ev = Some(IdEvent::Measured {
                name: "dead_time",
                value: st.result.dead_time,
                unc: st.dead_time_unc,
                time: self.time(st.n_total),
            });
        }
        // the level-2 voltage frozen (its current stays), a square wave on top. It
        // starts with half a half-period, so the triangle has no DC offset.
        let nh = st.n_half as u64;
        let period = 2 * nh;
        let settle = 8 * period;
        // an even number of periods: two equal halves
        let periods = (4 * self.n_win / period).max(64).div_ceil(2) * 2;
        out.i_ref = AlphaBeta::new(st.i1, 0.0);
        let ph = (n + nh / 2) % period;
        let sq = if ph < nh { st.amp } else { -st.amp };
        let axis = if st.stage == IdStage::InjectD { 0 } else { 1 };
        // ripple amplitude of one half, from its mean periodic waveform
        let amp_of = |b: &[f64]| {
            let b = &b[..period as usize];
            let mx = b.iter().cloned().fold(f64::MIN, f64::max);
            let mn = b.iter().cloned().fold(f64::MAX, f64::min);
            0.5 * (mx - mn) / (periods / 2) as f64
        };
        if n >= settle {
            let (k, pos) = ((n - settle) / period, (n - settle) % period);
            if k == periods / 2 && pos == 0 {
                st.ripple0 = amp_of(&st.bins);
                st.bins = [0.0; 2 * N_HALF_MAX];
            }
            if k < periods {
                let x = if axis == 0 { i.alpha - st.i1 } else { i.beta };
                st.bins[pos as usize] += x;
            } else {
                let r = st.result.r_s;
                let l_of = |a: f64| {
                    let ratio = a * r / st.amp;
                    (ratio, nh as f64 * self.t_s * r / (2.0 * ratio.atanh()))
                };
                let (a0, a1) = (st.ripple0, amp_of(&st.bins));
                let (ratio, l) = l_of(0.5 * (a0 + a1));
                const RATIO_MAX: f64 = 0.98;
                if ratio.is_nan() || ratio >= RATIO_MAX {
                    return self.stop(
                        st,
                        out,
                        IdFail::InductanceUnresolved {
                            ratio,
                            limit: RATIO_MAX,
                        },
                    );
                }
                let unc = ((l_of(a0).1 - l_of(a1).1) / l).abs();
                st.bins = [0.0; 2 * N_HALF_MAX];
                let name = if axis == 0 {
                    st.result.l_d = l;
                    "L_d"
                } else {
                    st.result.l_q = l;
                    "L_q"
                };
                out.ev = Some(IdEvent::Measured {
                    name,
                    value: l,
                    unc,
                    time: self.time(st.n_total),
                });
                if axis == 0 {
                    st.enter(IdStage::InjectQ);
                } else {
                    let (l_d, l_q) = (st.result.l_d, st.result.l_q);
                    if (l_d - l_q).abs() > 0.1 * 0.5 * (l_d + l_q) {
                        out.ev = Some(IdEvent::Saliency { l_d, l_q });
                    }
                    st.enter(IdStage::Align);
                    st.theta_f = wrap_2pi(-st.dir * FRAC_PI_2);
                    st.integ = AlphaBeta::ZERO;
                    // the EMF estimate's noise floor, with the rotor at rest
                    st.e_floor = f64::MAX;
                    st.e_peak = 0.0;
                    st.psi_ff = 0.0;
                }
            }
        }
        let mut u = AlphaBeta::new(st.u_bias, 0.0);
        if axis == 0 {
            u.alpha += sq;
        } else {
            u.beta += sq;
        }
        ControlFlow::Continue(u)
    }

    /// Align and spin (the forced vector, the EMF and the flux): one sample.
    fn spin_sample(
        &self,
        st: &mut IdentState,
        i: AlphaBeta,
        n: u64,
        u_max: f64,
        out: &mut StepOut,
    ) -> ControlFlow<(IdCommand, Option<IdEvent>), AlphaBeta> {
        let i_if = self.spin_current();
        let e = self.emf(st, i).norm();
        let cs = CosSin::of(st.theta_f);
        let i_dq = park(i, cs);
        let u_dq = self.forced_vmode(st, Dq::new(i_if, 0.0), i_dq, u_max);
        let u = crate::numeric::math::frames::inv_park(u_dq, cs);
        out.i_ref = crate::numeric::math::frames::inv_park(Dq::new(i_if, 0.0), cs);
        if st.stage == IdStage::Align {
            self.align_sample(st, n, e, out);
        } else {
            self.spin_ramp_sample(st, n, e, u_max, out);
        }
        ControlFlow::Continue(u)
    }

    /// Align: the rotor brought to rest at the test's start angle.
    fn align_sample(&self, st: &mut IdentState, n: u64, e: f64, out: &mut StepOut) {
        // step 0: the vector at −90°·dir until the rotor is at rest; step 1: turned
        // to 0 over 10 windows; step 2: at rest again. At rest: the window mean of
        // |e| is back within 20 % of its peak (or twice the noise floor of step 0's
        // first window).
        if st.align_step == 1 {
            let turn = (n as f64 / (10 * self.n_win) as f64).min(1.0);
            st.theta_f = wrap_2pi(-st.dir * FRAC_PI_2 * (1.0 - turn));
            if turn >= 1.0 {
                st.align_step = 2;
                st.n = 0;
                st.e_peak = 0.0;
            }
        } else {
            st.settle.num += e;
            st.settle.n += 1;
            if st.settle.n >= self.n_win {
                let mean = st.settle.num / self.n_win as f64;
                st.settle.num = 0.0;
                st.settle.n = 0;
                st.e_floor = st.e_floor.min(mean);
                st.e_peak = st.e_peak.max(mean);
                let windows = st.n / self.n_win;
                let at_rest = mean <= (0.2 * st.e_peak).max(2.0 * st.e_floor);
                if windows >= 4 && at_rest {
                    if st.align_step == 0 {
                        st.align_step = 1;
                        st.n = 0;
                    } else {
                        st.enter(IdStage::Spin);
                        st.omega_f = 0.0;
                    }
                }
            }
            if st.n > self.n_timeout {
                out.ev = self.fail(
                    st,
                    IdFail::NotSettled {
                        stage: IdStage::Align,
                        time: self.time(st.n),
                    },
                );
            }
        }
    }

    /// Spin: the forced vector ramped to the test speed, the fed-forward flux adapted, and
    /// ψ_f from the settled ratio |e|/|ω_f|.
    fn spin_ramp_sample(&self, st: &mut IdentState, n: u64, e: f64, u_max: f64, out: &mut StepOut) {
        // raised-cosine ramp to 0.2·ω_rated: peak acceleration (π/2)·ω/T_r is 25 %
        // of what the I/f torque gives the heaviest plausible rotor (rated
        // acceleration time 0.1 s): T_r = (π/2)·0.2·τ_h/(0.25·0.5)
        let w = self.w_spin();
        let t_r = FRAC_PI_2 * 0.2 * TAU_HEAVY / (0.25 * 0.5);
        let n_r = (t_r / self.t_s).ceil() as u64;
        let x = if n < n_r {
            0.5 * (1.0 - (PI * n as f64 / n_r as f64).cos())
        } else {
            1.0
        };
        st.omega_f = st.dir * w * x;
        // the fed-forward flux follows |e|/|ω_f| with a time constant of a tenth
        // of the ramp (above 10 % of the test speed, where |e| is resolved)
        if st.omega_f.abs() > 0.1 * w {
            let k = (10.0 * self.t_s / t_r).min(1.0);
            st.psi_ff += k * (e / st.omega_f.abs() - st.psi_ff);
        }
        if n >= n_r {
            if let Some(m) = st.settle.add(e, w, self.n_win, 0.01) {
                // 5× the EMF estimate's floor at rest (the smallest window mean of
                // the align; capped at 0.2 % of the voltage range for a rotor that
                // never came to rest there)
                let limit = 5.0 * st.e_floor.clamp(1e-6 * u_max, 2e-3 * u_max);
                let e_mean = m.num / (4.0 * self.n_win as f64);
                if e_mean < limit {
                    out.ev = self.fail(st, IdFail::EmfTooSmall { e: e_mean, limit });
                } else {
                    st.result.psi_f = m.ratio;
                    st.result.level = 1;
                    out.ev = Some(IdEvent::Measured {
                        name: "psi_f (I/f)",
                        value: m.ratio,
                        unc: m.unc,
                        time: self.time(st.n_total),
                    });
                    st.enter(IdStage::Handover);
                }
            } else if n - n_r > self.n_timeout {
                out.ev = self.fail(
                    st,
                    IdFail::NotSettled {
                        stage: IdStage::Spin,
                        time: self.time(n - n_r),
                    },
                );
            }
        }
        st.theta_f = wrap_2pi(st.theta_f + st.omega_f * self.t_s);
    }

    /// The current of the align and I/f spin (A): half the rated current.
    pub fn spin_current(&self) -> f64 {
        0.5 * self.i_rated
    }

    /// The mechanical speed (rad/s) the closed loop holds in this sample while identification
    /// runs there (None: the user's speed reference).
    pub fn hold_speed(&self, st: &IdentState, omega_low: f64) -> Option<f64> {
        let w = match st.stage {
            IdStage::Handover | IdStage::Psi | IdStage::InertiaDown => self.w_test(omega_low),
            IdStage::InertiaUp => 0.5 * self.w_rated,
            _ => return None,
        };
        Some(st.dir * w / self.p)
    }

    /// One closed-loop sample of the spinning tests (stages Handover … InertiaDown), after the
    /// observer and PLL advanced (see [`Spinning`]). Returns the stage's event; the stage
    /// becomes Done when everything is measured (the drive then applies `result` at level 2).
    pub fn closed(&self, st: &mut IdentState, x: &Spinning) -> Option<IdEvent> {
        let n = st.n;
        st.n += 1;
        st.n_total += 1;
        match st.stage {
            IdStage::Handover => self.handover_sample(st, n, x.closed),
            IdStage::Psi => self.flux_sample(st, n, x.locked, x.omega, x.e_q),
            IdStage::InertiaUp | IdStage::InertiaDown => {
                let w_lo = self.w_test(x.omega_low);
                self.inertia_sample(st, n, w_lo, x.locked, x.omega, x.i_q)
            }
            _ => None,
        }
    }

    /// The hand-over to the closed loop: wait until the start-up sequencer closes it.
    fn handover_sample(&self, st: &mut IdentState, n: u64, closed: bool) -> Option<IdEvent> {
        let mut ev = None;
        if closed {
            st.enter(IdStage::Psi);
        } else if n > 4 * self.n_timeout {
            ev = self.fail(
                st,
                IdFail::NotSettled {
                    stage: IdStage::Handover,
                    time: self.time(n),
                },
            );
        }
        ev
    }

    /// The flux test: ψ_f from the settled ratio of ê_q to |ω̂|, while locked.
    fn flux_sample(
        &self,
        st: &mut IdentState,
        n: u64,
        locked: bool,
        omega: f64,
        e_q: f64,
    ) -> Option<IdEvent> {
        let mut ev = None;
        st.unlocked = if locked { 0 } else { st.unlocked + 1 };
        if st.unlocked as u64 > 2 * self.n_win {
            ev = self.fail(
                st,
                IdFail::LostLock {
                    stage: IdStage::Psi,
                },
            );
        } else if let Some(m) = st.settle.add(e_q, omega.abs(), self.n_win, SETTLE_TOL) {
            st.result.psi_f = m.ratio;
            ev = Some(IdEvent::Measured {
                name: "psi_f",
                value: m.ratio,
                unc: m.unc,
                time: self.time(st.n_total),
            });
            if self.given.j > 0.0 {
                st.result.j = self.given.j;
                st.result.level = 2;
                st.enter(IdStage::Done);
            } else {
                st.enter(IdStage::InertiaUp);
                st.reg = [0.0; 5];
            }
        } else if n > self.n_timeout {
            ev = self.fail(
                st,
                IdFail::NotSettled {
                    stage: IdStage::Psi,
                    time: self.time(n),
                },
            );
        }
        ev
    }

    /// The inertia test: the acceleration up and down a speed span against the mean i_q of each.
    fn inertia_sample(
        &self,
        st: &mut IdentState,
        n: u64,
        w_lo: f64,
        locked: bool,
        omega: f64,
        i_q: f64,
    ) -> Option<IdEvent> {
        let mut ev = None;
        let up = st.stage == IdStage::InertiaUp;
        st.unlocked = if locked { 0 } else { st.unlocked + 1 };
        if st.unlocked as u64 > 2 * self.n_win {
            ev = self.fail(st, IdFail::LostLock { stage: st.stage });
            return ev;
        }
        // ω̂_m(t) regressed on a line and i_q averaged while the speed crosses the
        // middle half of the span (the speed PI then follows the ramp steadily)
        let w_hi = 0.5 * self.w_rated;
        let x = (omega.abs() - w_lo) / (w_hi - w_lo);
        if (0.25..=0.75).contains(&x) && omega * st.dir > 0.0 {
            let t = n as f64 * self.t_s;
            let w = omega / self.p;
            let r = &mut st.reg;
            r[0] += 1.0;
            r[1] += t;
            r[2] += w;
            r[3] += t * w;
            r[4] += t * t;
            st.inertia.i_q += i_q;
        }
        let end = if up { x >= 0.9 } else { x <= 0.1 };
        if end {
            let r = st.reg;
            let slope = (r[0] * r[3] - r[1] * r[2]) / (r[0] * r[4] - r[1] * r[1]);
            let i_mean = st.inertia.i_q / r[0];
            let i_up = st.inertia.i_q_up;
            st.reg = [0.0; 5];
            st.clear_sums();
            if r[0] < 10.0 {
                ev = self.fail(
                    st,
                    IdFail::BadAcceleration {
                        up: slope,
                        down: f64::NAN,
                    },
                );
                return ev;
            }
            if up {
                st.a_up = slope;
                st.enter(IdStage::InertiaDown);
                st.inertia.i_q_up = i_mean;
            } else {
                // J·a_up = K_t·ī_up − T_L, J·a_down = K_t·ī_down − T_L
                let (a_up, a_dn) = (st.a_up, slope);
                let k_t = 1.5 * self.p * st.result.psi_f;
                let j = k_t * (i_up - i_mean) / (a_up - a_dn);
                let consistent = j > 0.0 && a_up * st.dir > 0.0 && a_dn * st.dir < 0.0;
                if !consistent {
                    ev = self.fail(
                        st,
                        IdFail::BadAcceleration {
                            up: a_up,
                            down: a_dn,
                        },
                    );
                    return ev;
                }
                // the load's share of the currents
                let unc = ((i_up + i_mean) / (i_up - i_mean)).abs().min(1.0);
                st.result.j = j;
                st.result.level = 2;
                ev = Some(IdEvent::Measured {
                    name: "J",
                    value: j,
                    unc,
                    time: self.time(st.n_total),
                });
                st.enter(IdStage::Done);
                return ev;
            }
        } else if n > 2 * self.n_timeout {
            let stage = st.stage;
            ev = self.fail(
                st,
                IdFail::NotSettled {
                    stage,
                    time: self.time(n),
                },
            );
            return ev;
        }
        ev
    }
}

// ---- Saved state (FMU state serialisation): the integers as u64 (the stage first, checked),
// then the floats; the per-family counters and sums share one place each (the other families'
// are zero there). ----

impl crate::numeric::persist::Persist for IdentState {
    fn put_ints(&self, w: &mut dyn crate::numeric::persist::StateWriter) {
        let mut s = *self;
        s.visit_int(&mut |x| w.u64(*x));
    }

    fn get_ints(&mut self, r: &mut dyn crate::numeric::persist::StateReader) -> Result<(), String> {
        let mut err = None;
        let mut stage = 0;
        self.visit_int(&mut |x| match r.u64() {
            Ok(v) => {
                if stage == 0 && IdStage::from_code(v as u32).is_none() {
                    err.get_or_insert(format!(
                        "serialized state: identification stage {v} is unknown"
                    ));
                }
                stage += 1;
                *x = v
            }
            Err(e) => {
                err.get_or_insert(e);
            }
        });
        err.map_or(Ok(()), Err)
    }

    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in [
            &mut self.dir,
            &mut self.amp,
            &mut self.integ.alpha,
            &mut self.integ.beta,
            &mut self.i_prev.alpha,
            &mut self.i_prev.beta,
            &mut self.u_prev.alpha,
            &mut self.u_prev.beta,
            &mut self.u_prev2.alpha,
            &mut self.u_prev2.beta,
            &mut self.pulse_sum,
            &mut self.settle.num,
            &mut self.settle.den,
            &mut self.settle.prev,
            &mut self.u1,
            &mut self.i1,
            &mut self.u_bias,
            &mut self.e_floor,
            &mut self.e_peak,
            &mut self.theta_f,
            &mut self.omega_f,
            &mut self.psi_ff,
            &mut self.a_up,
            &mut self.result.r_s,
            &mut self.result.l_d,
            &mut self.result.l_q,
            &mut self.result.psi_f,
            &mut self.result.j,
            &mut self.result.dead_time,
            &mut self.in_use.r_s,
            &mut self.in_use.l_d,
            &mut self.in_use.l_q,
            &mut self.in_use.psi_f,
            &mut self.in_use.j,
            &mut self.in_use.dead_time,
            &mut self.dead_time_unc,
        ] {
            f(x);
        }
        // the three sums of the stage family in progress share three places (the other
        // families' are zero there)
        let mut sums = self.sums();
        let st = &mut self.settle;
        for x in self
            .l_app
            .iter_mut()
            .chain(sums.iter_mut())
            .chain(st.h_num.iter_mut())
            .chain(st.h_den.iter_mut())
            .chain(self.bins.iter_mut())
            .chain(core::iter::once(&mut self.ripple0))
            .chain(self.reg.iter_mut())
        {
            f(x);
        }
        self.set_sums(sums);
    }
}

impl IdentState {
    /// The sums of the stage family in progress, in their serialised order.
    fn sums(&self) -> [f64; 3] {
        let (p, w, j) = (&self.pulse, &self.window, &self.inertia);
        match self.stage {
            IdStage::Pulse if self.pulse_n < 64 => [p.resid, p.r0_alpha, p.i_start],
            IdStage::Pulse => [p.r0_alpha, p.resid, p.i_start],
            IdStage::Level1 | IdStage::Level2 => [w.u, w.i_alpha, w.i_beta],
            IdStage::InertiaUp | IdStage::InertiaDown => [j.i_q, j.i_q_up, 0.0],
            _ => [0.0; 3],
        }
    }

    /// Inverse of [`IdentState::sums`] (the stage and the pulse index read before).
    fn set_sums(&mut self, x: [f64; 3]) {
        self.clear_sums();
        match self.stage {
            IdStage::Pulse if self.pulse_n < 64 => {
                [self.pulse.resid, self.pulse.r0_alpha, self.pulse.i_start] = x
            }
            IdStage::Pulse => [self.pulse.r0_alpha, self.pulse.resid, self.pulse.i_start] = x,
            IdStage::Level1 | IdStage::Level2 => {
                [self.window.u, self.window.i_alpha, self.window.i_beta] = x
            }
            IdStage::InertiaUp | IdStage::InertiaDown => {
                [self.inertia.i_q, self.inertia.i_q_up, _] = x
            }
            _ => {}
        }
    }

    /// The counter of the stage family in progress (one serialised place).
    fn counter(&self) -> u32 {
        match self.stage {
            IdStage::Pulse => self.pulse_n,
            IdStage::Level1 | IdStage::Level2 => self.level_step,
            IdStage::Align => self.align_step,
            IdStage::Psi | IdStage::InertiaUp | IdStage::InertiaDown => self.unlocked,
            _ => 0,
        }
    }

    /// Inverse of [`IdentState::counter`] (the stage read before).
    fn set_counter(&mut self, x: u32) {
        self.clear_counters();
        match self.stage {
            IdStage::Pulse => self.pulse_n = x,
            IdStage::Level1 | IdStage::Level2 => self.level_step = x,
            IdStage::Align => self.align_step = x,
            IdStage::Psi | IdStage::InertiaUp | IdStage::InertiaDown => self.unlocked = x,
            _ => {}
        }
    }

    /// Every integer field in a fixed order, as u64 (FMU state serialisation; the stage code
    /// is checked by the reader).
    fn visit_int(&mut self, f: &mut dyn FnMut(&mut u64)) {
        let mut stage = self.stage as u64;
        let mut sub = self.counter() as u64;
        let mut nh = self.n_half as u64;
        let mut phase = self.settle.phase as u64;
        let mut level = self.result.level as u64;
        let mut applied = self.in_use.level as u64;
        let mut pulse_w = self.pulse_w as u64;
        for x in [
            &mut stage,
            &mut self.n,
            &mut self.n_total,
            &mut sub,
            &mut self.settle.n,
            &mut phase,
            &mut nh,
            &mut level,
            &mut applied,
            &mut pulse_w,
        ] {
            f(x);
        }
        self.stage = IdStage::from_code(stage as u32).unwrap_or(IdStage::Failed);
        self.set_counter(sub as u32);
        self.n_half = (nh as u32).min(N_HALF_MAX as u32);
        self.settle.phase = (phase as u32).min(5);
        self.result.level = (level as u32).min(2);
        self.in_use.level = (applied as u32).min(self.result.level);
        self.pulse_w = (pulse_w as u32).min(64);
    }
}
