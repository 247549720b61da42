//! Auto tuning (`tuning.mode = auto`): every gain of the drive from the motor's nameplate
//! (R_s, L_s, ψ_f, p, J, i_rated, n_rated), the sample period T_s and three bandwidths.
//!
//! The derivations, with the reasons for each constant, are in `docs/tuning.md` ("Auto tuning");
//! the function names below follow its sections. All speeds are rad/s; "electrical" where noted.
//!
//! | quantity | formula |
//! |---|---|
//! | design top speed | ω_max = 1.25·p·n_rated (electrical), E_max = ψ_f·ω_max |
//! | current PI | α_c = min(max(5·ω_max, 2π·50), 0.25/T_s); k_p = α_c·L_s, k_i = α_c·R_s |
//! | observer | M = min(24·ω_max, 0.25/T_s); k = 1.5·E_max; m = M·k·L_s; Δ = π·k/(2·M·L_s) |
//! | IFSMO surface | γ = 0.6, χ = knee^(1−γ), knee = i_rated/5 or lower (sampled limit cycle) |
//! | PLL | λ0 = M/2, λ_min = λ0/25, ω_Δ = 0.025·p·n_rated |
//! | speed PI | α_s = min(α_c, λ0)/5; k_p = 2·α_s·J/K_t, k_i = α_s²·J/K_t; reference ramp, J/K_t fed forward |
//! | J = 0 (unknown) | J = J_lo, the rotor that reaches n_rated in 1 ms at i_rated: any heavier one is stable, damped √(J_lo/J) |
//! | limits | i_max = 1.35·i_rated, integration band i_max/k_p |
//! | start-up | align/I-f current 0.5·i_rated, times from the rotor's pendulum frequency and J |
//! | lock | ω_lock = 0.05·p·n_rated, lock time max(1 ms, 5/M), supervision time from a zero crossing |

use super::params::{
    DriveParams, FsmoSwitch, MotorParams, ObserverKind, PllShaping, StartupParams, TuningMode,
};
use crate::numeric::check::ParamError;
use core::f64::consts::{PI, TAU};

/// Design top speed as a multiple of the rated speed (field weakening is not used, so this is
/// the overspeed margin the observer and PLL are designed for).
pub const OVERSPEED: f64 = 1.25;
/// Largest α_c·T_s: with the one-sample computation delay and the half-sample hold, the current
/// loop keeps ≥ 68° of phase margin (90° − 1.5·α_c·T_s rad).
pub const CURRENT_BW_TS_MAX: f64 = 0.25;
/// Largest M·T_s: the sampled observer's current-error gain a = 2·M·T_s stays ≤ 0.5.
pub const OBSERVER_BW_TS_MAX: f64 = 0.25;
/// Fewest samples per electrical period at the design top speed ω_max for which the sampling
/// bounds still leave the current loop and the observer a bandwidth of at least ω_max:
/// α_c, M ≤ 0.25/T_s and α_c, M ≥ ω_max ⇔ 2π/(ω_max·T_s) ≥ 2π/0.25 ≈ 25.1 (docs/tuning.md,
/// "Samples per electrical period"). Fewer, and both follow the rotation with a lag that grows
/// with the speed; auto tuning still designs, and the FMU warns.
pub const MIN_SAMPLES_PER_PERIOD: f64 = TAU / CURRENT_BW_TS_MAX;
/// Switching gain k over the largest back-EMF.
pub const K_MARGIN: f64 = 1.5;
/// Rated acceleration time (0 → n_rated at i_rated) assumed for the lightest rotor when J is
/// unknown (s), and for the heaviest, which sets the start-up times.
pub const TAU_M_LIGHT: f64 = 1e-3;
pub const TAU_M_HEAVY: f64 = 0.1;

/// The intermediate figures of one design (for the docs, the tests and the FMU's log).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Design {
    /// Design top electrical speed (rad/s) and back-EMF there (V).
    pub omega_max: f64,
    pub e_max: f64,
    /// Current, speed and observer (EMF-tracking) bandwidths (rad/s).
    pub alpha_c: f64,
    pub alpha_s: f64,
    pub m_bw: f64,
    /// Inertia the speed PI is designed for (kg·m²) and whether it was given.
    pub j_design: f64,
    pub j_known: bool,
    /// Inertia the start-up times are designed for (kg·m²).
    pub j_start: f64,
}

/// Check what auto tuning needs beyond [`MotorParams::validate`]: a resistance (the current PI's
/// zero cancels the R/L pole) and user bandwidths within the sampling bounds.
fn check(p: &DriveParams) -> Result<(), ParamError> {
    let m = &p.motor;
    if m.r_s.is_nan() || m.r_s <= 0.0 {
        return Err(ParamError::new(
            "motor.R_s",
            m.r_s,
            "> 0 when tuning.mode = auto (the current PI is designed from R_s/L_s)",
        ));
    }
    let t_s = p.control.t_s;
    let bounds = [
        (
            "tuning.current_bandwidth",
            p.tuning.current_bandwidth,
            CURRENT_BW_TS_MAX / t_s,
            "0.25/control.Ts",
        ),
        (
            "tuning.observer_bandwidth",
            p.tuning.observer_bandwidth,
            OBSERVER_BW_TS_MAX / t_s,
            "0.25/control.Ts",
        ),
    ];
    for (name, v, max, what) in bounds {
        if v > max {
            return Err(ParamError::new(name, v, format!("<= {what} = {max}")));
        }
    }
    Ok(())
}

/// The design and the configuration in use: in manual mode `p` itself; in auto mode `p` with
/// every gain replaced by the derived one (the structural choices — observer kind, shaping,
/// start-up mode, reaction to loss of lock, T_s — stay as set).
pub fn active(p: &DriveParams) -> Result<(DriveParams, Option<Design>), ParamError> {
    if p.tuning.mode == TuningMode::Manual {
        return Ok((*p, None));
    }
    check(p)?;
    let (q, d) = derive(p);
    Ok((q, Some(d)))
}

/// Samples per electrical period at the design top speed, 2π/(ω_max·T_s).
pub fn samples_per_period(p: &DriveParams) -> f64 {
    TAU / (OVERSPEED * p.motor.omega_e_rated() * p.control.t_s)
}

/// The largest T_s with [`MIN_SAMPLES_PER_PERIOD`] samples per electrical period at the design
/// top speed (s).
pub fn max_sample_period(p: &DriveParams) -> f64 {
    TAU / (MIN_SAMPLES_PER_PERIOD * OVERSPEED * p.motor.omega_e_rated())
}

/// Auto tuning proper (the inputs are assumed valid): the bandwidths, then the current PI, the
/// observer, the PLL, the speed PI, the start-up and the supervision from them, in that order.
pub fn derive(p: &DriveParams) -> (DriveParams, Design) {
    let m = &p.motor;
    let t_s = p.control.t_s;
    let omega_max = OVERSPEED * m.omega_e_rated();
    let e_max = m.psi_f * omega_max;
    let (alpha_c, m_bw, lambda0, alpha_s) = bandwidths(p, omega_max);
    let k_t = m.torque_constant();
    // rated acceleration time τ = J·n_rated/(K_t·i_rated) ⇔ J = τ·K_t·i_rated/n_rated
    let j_of_tau = |tau: f64| tau * k_t * m.i_rated / m.n_rated;
    let j_known = m.j > 0.0;
    let j_design = if j_known { m.j } else { j_of_tau(TAU_M_LIGHT) };
    let j_start = if j_known { m.j } else { j_of_tau(TAU_M_HEAVY) };

    let mut q = *p;
    // current PI: pole-zero cancellation, closed loop α_c/(s + α_c)
    q.current.kp = alpha_c * m.ld();
    q.current.ki = alpha_c * m.r_s;
    q.current.emf_feedforward = true;
    observer_gains(&mut q, p, e_max, m_bw);
    pll_gains(&mut q, m, m_bw, lambda0);
    speed_gains(&mut q, m, alpha_s, j_design, lambda0);

    q.startup = startup(&p.startup, m, j_start, alpha_s, m_bw, lambda0, t_s);
    q.startup.virtual_resistance = virtual_resistance(m, j_start, q.startup.ramp_current, alpha_c);
    q.startup.if_integral = if_integral(
        m,
        j_start,
        q.startup.ramp_current,
        q.startup.virtual_resistance,
    );
    // supervision: a commanded reversal crosses zero at the ramp rate a (electrical a_e = p·a);
    // the lock check fails below lock_omega_min and wherever the PLL's speed lag 2·a_e/λ0 exceeds
    // the EMF tolerance, |ω| < 2·a_e/(λ0·tol): crossing both bands and re-locking takes
    // 2·ω_lock/a_e + 4/(λ0·tol) + lock time; loss of lock is declared only after 1.5× that
    let s = &mut q.startup;
    let a_e = m.p() * q.speed.ramp_rate;
    let crossing = 2.0 * s.lock_omega_min / a_e + 4.0 / (lambda0 * s.lock_emf_tol) + s.lock_time;
    s.fault_time = (1.5 * crossing).max(10.0 / lambda0).max(0.01);
    let d = Design {
        omega_max,
        e_max,
        alpha_c,
        alpha_s,
        m_bw,
        j_design,
        j_known,
        j_start,
    };
    (q, d)
}

/// The loop bandwidths (rad/s): current α_c, observer M, PLL λ0 = M/2, speed α_s; the user's
/// where given (> 0), else from the top speed `omega_max` within the sampling bounds.
fn bandwidths(p: &DriveParams, omega_max: f64) -> (f64, f64, f64, f64) {
    let t_s = p.control.t_s;
    let alpha_c = if p.tuning.current_bandwidth > 0.0 {
        p.tuning.current_bandwidth
    } else {
        // the sampling bound wins over the floor (a coarse T_s cannot have 50 Hz)
        (5.0 * omega_max)
            .max(TAU * 50.0)
            .min(CURRENT_BW_TS_MAX / t_s)
    };
    let m_bw = if p.tuning.observer_bandwidth > 0.0 {
        p.tuning.observer_bandwidth
    } else {
        (24.0 * omega_max).min(OBSERVER_BW_TS_MAX / t_s)
    };
    let lambda0 = 0.5 * m_bw;
    let alpha_s = if p.tuning.speed_bandwidth > 0.0 {
        p.tuning.speed_bandwidth
    } else {
        0.2 * alpha_c.min(lambda0)
    };
    (alpha_c, m_bw, lambda0, alpha_s)
}

/// The observer's gains for the bandwidth `m_bw` and the largest EMF `e_max`.
fn observer_gains(q: &mut DriveParams, p: &DriveParams, e_max: f64, m_bw: f64) {
    let m = &p.motor;
    let t_s = p.control.t_s;
    // observer: current-error loop a' = π·k/(Δ·L_s) = 2·M, so that the pair (current error,
    // EMF error) has the poles s² + 2M·s + 2M² (ζ = 0.707); sampled, a = a'·T_s ≤ 0.5
    let k = K_MARGIN * e_max;
    q.observer.k = k;
    q.observer.m = m_bw * k * m.ld();
    q.observer.delta = PI * k / (2.0 * m_bw * m.ld());
    // sat(ĩ/Δ) (saturated FSMO, SMO+LPF) has the slope 1/Δ where tanh(π·s/Δ) has π/Δ: the same
    // current-error gain a' = 2M needs a layer π times thinner
    if p.observer.kind == ObserverKind::SmoLpf
        || (p.observer.kind == ObserverKind::Fsmo
            && p.observer.fsmo_switch == FsmoSwitch::Saturation)
    {
        q.observer.delta /= PI;
    }
    q.observer.gamma = 0.6;
    q.observer.chi = surface_chi(
        q.observer.gamma,
        m.i_rated,
        q.observer.delta,
        2.0 * m_bw * t_s,
    );
    q.observer.lpf_min = m_bw / 3.0;
    q.observer.lpf_ratio = 2.0;
}

/// The PLL's gains for λ0, and the sampling options auto tuning sets (delay compensation, the
/// blanking compensation's band).
fn pll_gains(q: &mut DriveParams, m: &MotorParams, m_bw: f64, lambda0: f64) {
    // PLL: λ0 = M/2 damps the coupled observer–PLL loop (ζ ≈ 0.7)
    q.pll.lambda0 = lambda0;
    q.pll.lambda_min = lambda0 / 25.0;
    q.pll.omega_crit = 0.025 * m.omega_e_rated();
    q.pll.omega_design = m.omega_e_rated();
    q.pll.lambda_atan = m_bw / 3.0;
    q.pll.midpoint = true;
    if q.pll.shaping == PllShaping::Paper {
        // the printed shaping is kept only in manual mode (docs/tuning.md)
        q.pll.shaping = PllShaping::Asin;
    }
    q.control.delay_comp = true;
    q.control.n_delay = 1.0;
    // the blanking error's current sign is softened over 5 % of the rated current
    q.control.dead_time_band = 0.05 * m.i_rated;
    // current_ctrl.i_min is left as set: 4·dead_time_band helps on an inverter whose blanking
    // error follows the mean current's sign, and harms two zoo motors (docs/tuning.md)
}

/// The speed PI for the bandwidth `alpha_s` and the design inertia, its limits and the
/// reference's slew rate.
fn speed_gains(q: &mut DriveParams, m: &MotorParams, alpha_s: f64, j_design: f64, lambda0: f64) {
    let k_t = m.torque_constant();
    // speed PI: J s² + K_t k_p s + K_t k_i = J (s + α_s)² for J = j_design. With J unknown the
    // design inertia is the lightest plausible rotor; a heavier one J gives the poles
    // s² + 2α_s·(J_lo/J)·s + α_s²·(J_lo/J): ω_n = α_s·√(J_lo/J), ζ = √(J_lo/J), stable for any J.
    q.speed.kp = 2.0 * alpha_s * j_design / k_t;
    q.speed.ki = alpha_s * alpha_s * j_design / k_t;
    q.speed.error_unit = super::params::SpeedErrorUnit::Mechanical;
    q.speed.i_max = 1.35 * m.i_rated;
    // the speed estimate's noise may take the headroom above the rated current (3σ of the P
    // part's noise current), at least a tenth of i_max: rated torque plus the noise does not
    // saturate (docs/tuning.md §5)
    q.speed.noise_limit = (q.speed.i_max - m.i_rated).max(0.1 * q.speed.i_max);
    // integrate fully wherever the P part alone is not saturated (beyond that the anti-windup
    // stops it anyway): a load that needs up to i_max is then removed at the loop's bandwidth
    q.speed.int_band = q.speed.i_max / q.speed.kp;
    // reference slew rate: 80 % of the acceleration i_max gives the speed PI's design inertia
    // (the rest is left to the PI and a load), and no more than the PLL follows within 0.02 rad
    // (a type-2 loop lags by a_e/λ0² under an electrical acceleration a_e)
    let a_drive = 0.8 * k_t * q.speed.i_max / j_design;
    // the ramp's torque J·a is fed forward, so the PI only corrects the error around it
    q.speed.accel_ff = j_design / k_t;
    let a_pll = 0.02 * lambda0 * lambda0 / m.p();
    q.speed.ramp_rate = a_drive.min(a_pll);
}

/// IFSMO surface weight χ = knee^(1−γ): the power term χ·|ĩ|^γ equals ĩ at the knee.
///
/// Continuous time: the knee at i_rated/5 (the paper's χ = 2 with γ = 0.6 puts it at 5.7 A for
/// a 30 A motor). Sampled: the surface's slope 1 + γ·(|ĩ|/knee)^(γ−1) is unbounded at ĩ = 0, so
/// the sampled current-error loop (gain a per sample in the layer) always ends in a small limit
/// cycle where a·slope = 2, at |ĩ*| = x·knee with x = (γ/(2/a − 1))^(1/(1−γ)); there the switching
/// term is k·Γ* ≈ k·π·knee·(x + x^γ)/Δ. The knee is lowered until that costs at most 0.5 % of the
/// top-speed EMF (k = 1.5·E_max): knee ≤ 0.005·Δ/(1.5·π·(x + x^γ)).
fn surface_chi(gamma: f64, i_rated: f64, delta: f64, a: f64) -> f64 {
    let x = (gamma / (2.0 / a - 1.0)).powf(1.0 / (1.0 - gamma));
    let knee_sampled = 0.005 * delta / (K_MARGIN * PI * (x + x.powf(gamma)));
    let knee = (i_rated / 5.0).min(knee_sampled);
    knee.powf(1.0 - gamma)
}

/// Virtual resistance r_v of the voltage-mode align and I/f: the rotor swinging against the
/// current vector (i at electrical angle δ) induces ΔE = ψ_f·δ' and a current ΔE/(R_s + r_v)
/// whose torque damps the swing: δ'' + 1.5·p²·ψ_f²/(J·(R_s + r_v))·δ' + ω_p²·δ = 0,
/// ω_p² = p·K_t·i/J. r_v gives ζ = 0.7, within (0, α_c·L_s] (the current loop's own stiffness).
/// That damping current flows through the stator's inductance too: ΔE/(R + jω_p·L_d), whose
/// part in phase with ΔE (the damping one) is R/(R² + ω_p²·L_d²) per volt, largest at
/// R = ω_p·L_d. Where ζ = 0.7 would ask for less (a low-resistance traction machine), the
/// current would lag the swing by more than 45°, stiffen it rather than damp it, and follow
/// neither the EMF nor the blanking residual: R_s + r_v is then ω_p·L_d, the most damping an
/// R-L stator gives.
fn virtual_resistance(m: &MotorParams, j: f64, i: f64, alpha_c: f64) -> f64 {
    let omega_p = (m.p() * m.torque_constant() * i / j).sqrt();
    let r_total = 1.5 * m.p() * m.p() * m.psi_f * m.psi_f / (2.0 * 0.7 * j * omega_p);
    let r_max = alpha_c * m.ld();
    (r_total.max(omega_p * m.ld()) - m.r_s).clamp(1e-3 * r_max, r_max)
}

/// Integral gain k_i of the I/f current control: without it the voltage mode holds the current
/// only through R_s + r_v, and a rotor at the load angle δ induces ψ_f·ω·sin δ along the current
/// vector, which takes (ψ_f·ω·sin δ)/(R_s + r_v) of the current away just when the load needs it
/// (the rotor pulls out). The integral's corner k_i/(R_s + r_v) sits at a quarter of the swing
/// frequency ω_p, where it turns the damping current's phase by atan(1/4) = 14°, and at most a
/// tenth of the voltage mode's own current bandwidth (R_s + r_v)/L_s, so that the integral never
/// competes with the proportional path (with the lightest plausible rotor, J unknown, ω_p/4 can
/// exceed it: the 2.2 kW machine's identification then lost lock after its I/f).
fn if_integral(m: &MotorParams, j: f64, i: f64, r_v: f64) -> f64 {
    let omega_p = (m.p() * m.torque_constant() * i / j).sqrt();
    let r = m.r_s + r_v;
    r * (omega_p / 4.0).min(0.1 * r / m.ld())
}

/// Shaft torque a start from rest is designed for, as a fraction of the rated torque.
const START_LOAD: f64 = 0.5;
/// Largest load angle of the I/f current vector against that torque (rad, electrical): 60°
/// leaves the rotor's swing 30° before the pull-out at 90°.
const START_ANGLE: f64 = PI / 3.0;

/// Start-up currents and times and the lock thresholds.
fn startup(
    s: &StartupParams,
    m: &MotorParams,
    j: f64,
    alpha_s: f64,
    m_bw: f64,
    lambda0: f64,
    t_s: f64,
) -> StartupParams {
    let k_t = m.torque_constant();
    // The I/f current carries a start against START_LOAD·T_rated (a hoist, a slope) at a load
    // angle of at most START_ANGLE, with 25 % of its torque left for the ramp's acceleration:
    // K_t·i·sin δ_max ≥ START_LOAD·K_t·i_rated + 0.25·K_t·i (within the current limit).
    // A salient rotor (ΔL = L_q − L_d > 0): a current i on the d axis leaves the extended EMF
    // ω·(ψ_f − ΔL·i) and the restoring torque 1.5·p·i·(ψ_f − ΔL·i)·δ; at i = ψ_f/ΔL both vanish
    // (the rotor no longer aligns with the current, the observer sees no EMF). The I/f current
    // is kept at most ψ_f/(2·ΔL): half the magnet's EMF and stiffness remain.
    let mut i_if = (START_LOAD * m.i_rated / (START_ANGLE.sin() - 0.25)).min(1.35 * m.i_rated);
    let dl = m.saliency();
    if dl > 0.0 {
        i_if = i_if.min(0.5 * m.psi_f / dl);
    }
    // the torque per ampere against a small load angle: K_t·(1 − ΔL·i/ψ_f) (K_t when round)
    let psi_if = m.psi_f - dl * i_if;
    let k_t = k_t * (psi_if / m.psi_f);
    // the hand-over where the EMF the observer sees in I/f, ω·(ψ_f − ΔL·i), is a round rotor's
    // at 15 % of rated speed
    let handover = 0.15 * m.n_rated * (m.psi_f / psi_if);
    // the rotor at the align/forced vector is a pendulum: J δ'' = −p·K_t·i·sin δ (δ electrical)
    let omega_p = (m.p() * k_t * i_if / j).sqrt();
    let period = TAU / omega_p;
    // raised-cosine ramp: peak acceleration (π/2)·ω_h/T_r needs ≤ 25 % of the I/f torque
    let t_accel = 0.5 * PI * j * handover / (0.25 * k_t * i_if);
    let check_time = (10.0 / lambda0).max(20.0 * t_s);
    StartupParams {
        lock_omega_min: 0.05 * m.omega_e_rated(),
        lock_time: (5.0 / m_bw).max(1e-3),
        align_current: i_if,
        align_time: (6.0 * period).max(50.0 * t_s),
        ramp_current: i_if,
        ramp_time: t_accel.max(3.0 * period).max(50.0 * t_s),
        handover_speed: handover,
        check_time,
        check_timeout: (10.0 * check_time).max(0.1),
        handover_time: (4.0 / alpha_s).max(20.0 * t_s),
        ..*s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::control::params::TuningParams;

    fn auto(motor: MotorParams, t_s: f64) -> (DriveParams, Design) {
        let mut p = DriveParams {
            motor,
            tuning: TuningParams {
                mode: TuningMode::Auto,
                ..Default::default()
            },
            ..Default::default()
        };
        p.control.t_s = t_s;
        let (q, d) = active(&p).unwrap();
        q.validate().unwrap();
        (q, d.unwrap())
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    /// The paper's motor at 1 µs, worked by hand (docs/tuning.md, "worked examples").
    #[test]
    fn paper_motor_by_hand() {
        let motor = MotorParams {
            j: 0.0015,
            ..Default::default()
        };
        let (q, d) = auto(motor, 1e-6);
        // ω_max = 1.25·4·104.72 = 523.6 rad/s, E_max = 130.9 V, k = 1.5·E_max
        assert!(close(d.omega_max, 523.599, 1e-5), "{}", d.omega_max);
        assert!(close(q.observer.k, 196.350, 1e-5), "{}", q.observer.k);
        // α_c = 5·523.6 = 2618 rad/s → k_p = 0.2618 V/A, k_i = 536.69 V/(A·s)
        assert!(close(q.current.kp, 0.261799, 1e-5));
        assert!(close(q.current.ki, 536.688, 1e-5));
        // M = 24·523.6 = 12566 rad/s → m = 12566·196.35·1e-4 = 246.74 V;
        // Δ = π·196.35/(2·12566·1e-4) = 245.44 A
        assert!(close(q.observer.m, 246.740, 1e-4), "{}", q.observer.m);
        assert!(
            close(q.observer.delta, 245.437, 1e-4),
            "{}",
            q.observer.delta
        );
        // the saturated FSMO and SMO+LPF: the same slope 2M/k·L_s with sat(ĩ/Δ), Δ/π = 78.13 A;
        // the sign FSMO keeps the IFSMO's (unused) Δ
        for (kind, switch, delta) in [
            (ObserverKind::Fsmo, FsmoSwitch::Saturation, 245.437 / PI),
            (ObserverKind::SmoLpf, FsmoSwitch::Saturation, 245.437 / PI),
            (ObserverKind::Fsmo, FsmoSwitch::Sign, 245.437),
        ] {
            let mut p = DriveParams {
                motor,
                ..Default::default()
            };
            p.control.t_s = 1e-6;
            p.observer.kind = kind;
            p.observer.fsmo_switch = switch;
            let (qk, _) = derive(&p);
            assert!(
                close(qk.observer.delta, delta, 1e-4),
                "{kind:?}: {}",
                qk.observer.delta
            );
        }
        // a = 2·M·T_s = 0.025: the sampled limit cycle is negligible, the knee is i_rated/5 = 6 A
        assert!(close(q.observer.chi, 6f64.powf(0.4), 1e-12));
        // λ0 = 6283.2, α_s = min(2618, 6283.2)/5 = 523.6; K_t = 1.5
        assert!(close(q.pll.lambda0, 6283.19, 1e-5));
        assert!(close(d.alpha_s, 523.599, 1e-5));
        assert!(close(q.speed.kp, 2.0 * 523.599 * 0.0015 / 1.5, 1e-5));
        assert!(close(q.speed.ki, 523.599f64.powi(2) * 0.0015 / 1.5, 1e-5));
        assert!(close(q.speed.i_max, 40.5, 1e-12));
        assert!(close(q.speed.int_band, 40.5 / q.speed.kp, 1e-12));
        // ramp: min(0.8·1.5·40.5/0.0015, 0.02·6283.2²/4) = min(32400, 197392); J/K_t fed forward
        assert!(
            close(q.speed.ramp_rate, 32400.0, 1e-9),
            "{}",
            q.speed.ramp_rate
        );
        assert!(close(q.speed.accel_ff, 0.0015 / 1.5, 1e-12));
    }

    /// A 2.2 kW industrial motor at 100 µs: the sampling bounds decide the bandwidths.
    #[test]
    fn industrial_motor_by_hand() {
        let motor = MotorParams {
            r_s: 3.6,
            l_s: 36e-3,
            psi_f: 0.545,
            pole_pairs: 3,
            j: 0.015,
            i_rated: 6.6,
            n_rated: 1500.0 * TAU / 60.0,
            ..Default::default()
        };
        let (q, d) = auto(motor, 100e-6);
        // ω_max = 1.25·3·157.08 = 589.05; 5·ω_max = 2945 > 0.25/T_s = 2500 → α_c = 2500
        assert!(close(d.alpha_c, 2500.0, 1e-12));
        assert!(close(q.current.kp, 90.0, 1e-12));
        assert!(close(q.current.ki, 9000.0, 1e-12));
        // M = min(14137, 2500) = 2500 → λ0 = 1250, α_s = 1250/5 = 250
        assert!(close(d.m_bw, 2500.0, 1e-12));
        assert!(close(q.pll.lambda0, 1250.0, 1e-12));
        assert!(close(d.alpha_s, 250.0, 1e-12));
        // k = 1.5·0.545·589.05 = 481.55 V; Δ = π·481.55/(2·2500·0.036) = 8.4046 A
        assert!(close(q.observer.k, 481.547, 1e-5), "{}", q.observer.k);
        assert!(
            close(q.observer.delta, 8.40457, 1e-4),
            "{}",
            q.observer.delta
        );
        // a = 0.5: x = (0.6/3)^2.5 = 0.017889, knee = 0.005·8.4046/(1.5π·(x + x^0.6)) < 6.6/5
        let x = 0.2f64.powf(2.5);
        let knee = 0.005 * 8.40457 / (1.5 * PI * (x + x.powf(0.6)));
        assert!(knee < 0.1, "{knee}");
        assert!(
            close(q.observer.chi, knee.powf(0.4), 1e-4),
            "{}",
            q.observer.chi
        );
        // K_t = 1.5·3·0.545 = 2.4525; k_p = 2·250·0.015/2.4525 = 3.0581
        assert!(close(q.speed.kp, 3.05810, 1e-5), "{}", q.speed.kp);
    }

    /// Inside the boundary layer the observer's (current error, EMF error) pair has the
    /// continuous poles s² + a'·s + a'·M with a' = π·k/(Δ·L_s) = 2M (damping 0.707); sampled,
    /// a = a'·T_s ≤ 0.5 and the pair's poles z² − (2 − a)z + (1 − a + a·M·T_s) lie inside the
    /// unit circle, for every motor and sample period.
    #[test]
    fn sampled_observer_pair_is_damped_and_stable() {
        for (t_s, motor) in [
            (1e-6, MotorParams::default()),
            (100e-6, MotorParams::default()),
            (
                100e-6,
                MotorParams {
                    r_s: 0.4,
                    l_s: 0.6e-3,
                    psi_f: 0.0105,
                    pole_pairs: 4,
                    j: 4.8e-6,
                    i_rated: 4.0,
                    n_rated: 4000.0 * TAU / 60.0,
                    ..Default::default()
                },
            ),
        ] {
            let (q, d) = auto(motor, t_s);
            let a_c = PI * q.observer.k / (q.observer.delta * motor.l_s);
            let m_bw = q.observer.m / (q.observer.k * motor.l_s);
            assert!(close(m_bw, d.m_bw, 1e-9));
            let zeta = a_c / (2.0 * (a_c * m_bw).sqrt());
            assert!(
                close(zeta, core::f64::consts::FRAC_1_SQRT_2, 1e-9),
                "{zeta}"
            );
            let a = a_c * t_s;
            assert!(a <= 0.5 + 1e-12, "a = {a}");
            // complex or real roots of z² + b z + c: |z| < 1 ⇔ |c| < 1 and |b| < 1 + c
            let (b, c) = (-(2.0 - a), 1.0 - a + a * m_bw * t_s);
            assert!(c.abs() < 1.0 && b.abs() < 1.0 + c, "b = {b}, c = {c}");
        }
    }

    proptest::proptest! {
        /// Any nameplate within the interface's ranges and any sample period: auto tuning gives
        /// finite gains or a named error, never a panic, and the drive builds or refuses cleanly.
        #[test]
        fn any_nameplate_gives_finite_gains_or_a_named_error(
            r_s in 1e-3f64..50.0, l_s in 1e-7f64..1.0, psi_f in 1e-5f64..5.0,
            pole_pairs in 1u32..60, j in proptest::prop_oneof![proptest::strategy::Just(0.0), 1e-8f64..100.0],
            i_rated in 1e-2f64..2000.0, n_rated in 0.1f64..5000.0, t_s in 1e-7f64..1e-2,
        ) {
            let motor = MotorParams { r_s, l_s, psi_f, pole_pairs, j, i_rated, n_rated, ..Default::default() };
            let mut p = DriveParams { motor, ..Default::default() };
            p.tuning.mode = TuningMode::Auto;
            p.control.t_s = t_s;
            let (q, _) = active(&p).unwrap();
            for g in [q.observer.k, q.observer.m, q.observer.delta, q.observer.chi, q.pll.lambda0,
                      q.current.kp, q.current.ki, q.speed.kp, q.speed.ki, q.speed.ramp_rate,
                      q.speed.int_band, q.startup.align_time, q.startup.ramp_time,
                      q.startup.fault_time, q.startup.virtual_resistance] {
                proptest::prop_assert!(g.is_finite() && g > 0.0, "{g} in {q:?}");
            }
            match crate::numeric::Drive::new(p) {
                Ok(_) => {}
                Err(e) => proptest::prop_assert!(e.to_string().contains("derived by auto tuning")),
            }
        }
    }

    #[test]
    fn unknown_inertia_design_and_refusals() {
        let (q, d) = auto(MotorParams::default(), 1e-6);
        assert!(!d.j_known);
        // J_lo = 1 ms·K_t·i_rated/n_rated = 1e-3·1.5·30/104.72
        assert!(close(
            d.j_design,
            1e-3 * 1.5 * 30.0 / (1000.0 * TAU / 60.0),
            1e-9
        ));
        assert!(close(q.speed.ki, 0.5 * q.speed.kp * d.alpha_s, 1e-12));
        let mut p = DriveParams {
            tuning: TuningParams {
                mode: TuningMode::Auto,
                observer_bandwidth: 3e5,
                ..Default::default()
            },
            ..Default::default()
        };
        let e = active(&p).unwrap_err();
        assert_eq!(e.name, "tuning.observer_bandwidth");
        assert!(e.to_string().contains("250000"), "{e}");
        p.tuning.observer_bandwidth = 0.0;
        p.motor.r_s = 0.0;
        assert_eq!(active(&p).unwrap_err().name, "motor.R_s");
    }
}
