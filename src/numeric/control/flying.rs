//! Flying start: the speed, direction and angle of a rotor that still turns when the drive is
//! enabled again or restarts, found without a current beyond the limit (docs/flying-start.md).
//!
//! With the gates off a turning rotor drives no current while its line-to-line back-EMF stays
//! below the DC link, so there is nothing to observe. The catch therefore applies short
//! **zero-vector pulses** (all three lower switches on: the motor's terminals shorted) and reads
//! the current each one leaves. From zero current, a short circuit of length T at a constant
//! electrical speed ω gives, in the rotor frame (d along the magnet, motor convention),
//!
//! ```text
//! L_d·di_d/dt = −R·i_d + ω·L_q·i_q
//! L_q·di_q/dt = −R·i_q − ω·L_d·i_d − ω·ψ_f          i_dq(0) = 0
//! ```
//!
//! a current i_dq(T; ω) that depends on the speed alone (its magnitude grows with |ω|, and
//! i_q(−ω) = −i_q(ω), i_d(−ω) = i_d(ω)). The measured α-β current's angle φ is the rotor angle
//! plus that of i_dq(T; ω): θ = φ − ∠i_dq(T; ω). Two pulses of the same length Δt apart turn by
//! ω·Δt, which gives the speed *with its sign*; the magnitude of the current gives |ω| and picks
//! the right turn of the angle difference. Nothing here assumes one inductance: the response is
//! integrated with L_d and L_q (equal for a surface-mounted rotor).
//!
//! The sequence, one output per sample (a command applies over the interval after the next
//! sample instant, so a pulse's end current is read two samples after its last command):
//!
//! 1. **wait**, gates off, until the phase currents have been below the detection threshold
//!    `i_detect` for `n_quiet` samples (longer than the gaps between the diode-bridge current
//!    pulses of a rotor above the bus speed). A current that never stops within `n_wait`
//!    samples is that rectified current: [`FlyStep::Overspeed`].
//! 2. **pulse A**, one sample: its current i_A sizes the next pulses, N = ⌊i_target/|i_A|⌋
//!    (the current of a short circuit from zero is a concave function of its length up to half
//!    an electrical period, so N·|i_A| bounds N samples' current), at most a turn of 45° at
//!    the speed i_A shows, at most three time constants L/R and the length whose braking
//!    torque slows the rotor by 5 % (with a known inertia).
//! 3. **pulse B** and, once its current has died away through the diodes and the rotor has
//!    turned by about 90° more at the speed B's current shows, **pulse C**, both N samples: the
//!    speed from the turn of the current between them, the angle from C's.
//! 4. The result: [`FlyStep::Caught`] (θ̂ at the present sample, ω̂), or [`FlyStep::AtRest`]
//!    when even the longest pulse drives no current above `i_detect` or the speed is below
//!    `omega_rest`.

use super::params::DriveParams;
use crate::numeric::code::coded_enum;
use crate::numeric::math::frames::{wrap_2pi, wrap_pi, AlphaBeta};
use core::f64::consts::{PI, TAU};

/// The detection threshold where the sensors' noise was not measured, as a fraction of the
/// current limit: 2 % of i_max is ten standard deviations of a 12-bit sensor's noise of 2 LSB
/// over ±1.35·2·i_max.
const DETECT: f64 = 0.02;
/// With the noise σ measured by the offset calibration: 6σ (the α-β magnitude of the noise
/// exceeds it with a probability of e⁻²⁷ per sample), at least 0.2 % of i_max (a few LSB of a
/// 12-bit sensor, for sensors without noise).
const DETECT_SIGMA: f64 = 6.0;
const DETECT_MIN: f64 = 0.002;
/// The largest relative speed loss one pulse may cause (its braking torque on the inertia).
const BRAKE: f64 = 0.05;
/// The pulse current aimed at, as a fraction of i_max (a misjudged |i_A| at the threshold
/// leaves at most 4/3 of it, well within the limit).
const TARGET: f64 = 0.3;
/// The longest pulse turns the rotor by at most this much at the slowest speed caught (rad).
const MAX_TURN: f64 = PI / 4.0;
/// Pulses B and C are read this turn apart (rad): the speed's error is the angle noise of the two
/// readings over it, and the magnitude still tells the whole turns apart.
const GAP_TURN: f64 = PI / 2.0;
/// Retries of an inconsistent catch before the rotor is taken to be at rest.
const TRIES: u32 = 3;

coded_enum! {
    /// Where the catch is.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum FlyStage {
        /// Gates off until no current flows.
        #[default]
        Wait = 1,
        /// Zero-vector pulse `which` (0 = A, 1 = B, 2 = C) being commanded.
        Pulse = 2,
        /// The sample that reads the pulse's end current.
        Read = 3,
        /// Gates off until the pulse's current has died away.
        Decay = 4,
    }
}

/// What the drive does in this sample of a catch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlyStep {
    /// All gates off.
    Off,
    /// A zero-vector pulse: gates on, the three lower switches conducting (duty 0).
    Short,
    /// The rotor's electrical angle θ̂ now (rad) and electrical speed ω̂ (rad/s).
    Caught { theta: f64, omega: f64 },
    /// No speed worth catching: start as from rest.
    AtRest,
    /// A current flows with the gates off: the line back-EMF exceeds the DC link.
    Overspeed,
}

/// Per-configuration constants of the catch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlyingCoeffs {
    r: f64,
    l_d: f64,
    l_q: f64,
    psi_f: f64,
    t_s: f64,
    i_max: f64,
    i_target: f64,
    /// Slower than this (rad/s electrical) the rotor is treated as at rest.
    pub omega_rest: f64,
    /// The longest pulse the inertia and the time constant allow (samples).
    pub n_cap: u32,
}

/// State of a catch (plain data).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlyingState {
    pub stage: FlyStage,
    /// 0 = pulse A, 1 = B, 2 = C.
    pub which: u8,
    /// Samples since the catch began, and since the stage began.
    pub t: u32,
    pub n: u32,
    /// Consecutive samples without current.
    pub quiet: u32,
    /// Samples of quiet needed, and the longest wait for them (from the DC link at the start).
    pub n_quiet: u32,
    pub n_wait: u32,
    /// A current above this flows (A), and the longest pulse (samples), from the sensors'
    /// noise at the start.
    pub i_detect: f64,
    pub n_max: u32,
    /// Length of pulses B and C (samples), and the least wait between them.
    pub n_pulse: u32,
    pub gap: u32,
    /// Pulse B's end current (A) and the catch sample it was read at.
    pub i_b: AlphaBeta,
    pub t_b: u32,
    /// Pulse C's result: θ at its reading (rad) and ω (rad/s), and that sample.
    pub theta_c: f64,
    pub omega_c: f64,
    pub t_c: u32,
    /// Catches that came out inconsistent, and whether the last one did.
    pub tries: u32,
    pub inconsistent: bool,
}

impl FlyingCoeffs {
    pub fn new(p: &DriveParams) -> Self {
        let m = &p.motor;
        let i_max = p.speed.i_max;
        let t_s = p.control.t_s;
        // the current rises with L_q first (a pulse from zero drives i_q), the braking bound
        // and the time constant take the larger inductance
        let l = m.ld().max(m.lq());
        // Beyond three time constants L/R a short circuit's current grows no more. And a pulse
        // from zero current at ω_e brakes by 1.5·p·ψ_f·|i_q| with |i_q| ≈ ψ_f·ω_e·t/L: over T
        // the mechanical speed falls by 0.75·p²·ψ_f²·T²/(L·J) of itself, at most BRAKE for
        // T ≤ √(4·BRAKE·L·J/3)/(p·ψ_f) (J known; otherwise no bound).
        let n_tau = (3.0 * l / (m.r_s * t_s)).ceil();
        let p_psi = m.pole_pairs as f64 * m.psi_f;
        let n_brake = if m.j > 0.0 && p_psi > 0.0 {
            ((4.0 * BRAKE * l * m.j / 3.0).sqrt() / (p_psi * t_s)).floor()
        } else {
            f64::INFINITY
        };
        Self {
            r: m.r_s,
            l_d: m.ld(),
            l_q: m.lq(),
            psi_f: m.psi_f,
            t_s,
            i_max,
            i_target: TARGET * i_max,
            omega_rest: p.startup.lock_omega_min,
            n_cap: n_tau.min(n_brake).clamp(1.0, (1u32 << 16) as f64) as u32,
        }
    }

    /// The longest pulse (samples): a turn of [`MAX_TURN`] at the slowest speed caught,
    /// `omega_rest`, within `n_cap`.
    fn longest_pulse(&self) -> u32 {
        let w = self.omega_rest.max(1e-9);
        ((MAX_TURN / (w * self.t_s)).floor() as u32).clamp(1, self.n_cap)
    }

    /// The rotor-frame current (A) a short circuit of `t` seconds at the electrical speed
    /// `omega` drives from zero current (classical RK4 on the d-q equations above, steps short
    /// beside L/R and the electrical period). Returned as (d, q) in an [`AlphaBeta`] pair.
    pub fn response(&self, omega: f64, t: f64) -> AlphaBeta {
        let (r, ld, lq, psi) = (self.r, self.l_d, self.l_q, self.psi_f);
        let rate = (r / ld.min(lq)).max(omega.abs());
        let m = ((t * rate / 0.1).ceil() as u32).clamp(8, 4096);
        let h = t / m as f64;
        let f = |d: f64, q: f64| {
            (
                (-r * d + omega * lq * q) / ld,
                (-r * q - omega * ld * d - omega * psi) / lq,
            )
        };
        let (mut d, mut q) = (0.0, 0.0);
        for _ in 0..m {
            let k1 = f(d, q);
            let k2 = f(d + 0.5 * h * k1.0, q + 0.5 * h * k1.1);
            let k3 = f(d + 0.5 * h * k2.0, q + 0.5 * h * k2.1);
            let k4 = f(d + h * k3.0, q + h * k3.1);
            d += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            q += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
        AlphaBeta::new(d, q)
    }

    /// The electrical speed (rad/s) above which the first pulse (one sample) drives more than
    /// i_max: the catch cannot keep its current within the limit for a rotor faster than this.
    pub fn first_pulse_limit(&self) -> f64 {
        self.speed_of(self.i_max, self.t_s)
    }

    /// |ω| (rad/s electrical) whose pulse of `t` seconds drives the current magnitude `i` (A),
    /// on the rising branch ω·t ≤ π.
    fn speed_of(&self, i: f64, t: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, PI / t);
        if self.response(hi, t).norm() <= i {
            return hi;
        }
        for _ in 0..48 {
            let mid = 0.5 * (lo + hi);
            if self.response(mid, t).norm() < i {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Begin a catch at the DC-link voltage `u_dc` (V) with the sensors' noise `noise` (A rms,
    /// when the offset calibration measured it): the quiet time outlasts the gaps between the
    /// diode bridge's current pulses at the bus speed ω_bus = u_dc/(√3·ψ_f) (a sixth of its
    /// electrical period), and the wait the decay of a current of i_max through the diodes
    /// against at least a quarter of the bus, L·i_max/(u_dc/4).
    pub fn begin(&self, st: &mut FlyingState, u_dc: f64, noise: Option<f64>) {
        let u = u_dc.max(1e-9);
        let omega_bus = u / (3f64.sqrt() * self.psi_f.max(1e-12));
        let n_quiet = (TAU / (6.0 * omega_bus * self.t_s)).ceil() as u32 + 1;
        let decay = 4.0 * self.l_d.max(self.l_q) * self.i_max / u;
        let n_decay = (decay / self.t_s).ceil() as u32 + 2;
        let i_detect = match noise {
            Some(s) => (DETECT_SIGMA * s).max(DETECT_MIN * self.i_max),
            None => DETECT * self.i_max,
        };
        *st = FlyingState {
            n_quiet: n_quiet.clamp(2, 1 << 20),
            n_wait: n_quiet.saturating_add(n_decay).clamp(4, 1 << 21),
            i_detect,
            n_max: self.longest_pulse(),
            tries: st.tries,
            ..FlyingState::default()
        };
    }

    /// One sample of the catch with the measured current `i` (A, α-β, at this sample).
    pub fn step(&self, st: &mut FlyingState, i: AlphaBeta) -> FlyStep {
        st.t = st.t.saturating_add(1);
        st.n = st.n.saturating_add(1);
        let flowing = i.norm() >= st.i_detect;
        st.quiet = if flowing {
            0
        } else {
            st.quiet.saturating_add(1)
        };
        match st.stage {
            FlyStage::Wait => {
                if st.quiet >= st.n_quiet {
                    return Self::pulse(st, 0);
                }
                if st.n >= st.n_wait {
                    return FlyStep::Overspeed;
                }
                FlyStep::Off
            }
            FlyStage::Pulse => {
                let len = if st.which == 0 { 1 } else { st.n_pulse };
                if st.n >= len {
                    st.stage = FlyStage::Read;
                    st.n = 0;
                    return FlyStep::Off;
                }
                FlyStep::Short
            }
            FlyStage::Read => {
                let t = st.t;
                match st.which {
                    0 => {
                        // N·|i_A| bounds the current of N samples; and the pulse turns the
                        // rotor by at most MAX_TURN at the speed i_A shows
                        let a = i.norm().max(st.i_detect);
                        let w = self.speed_of(a, self.t_s).max(self.omega_rest);
                        let n = (self.i_target / a).min(MAX_TURN / (w * self.t_s)).floor();
                        st.n_pulse = (n as u32).clamp(1, st.n_max);
                    }
                    1 => {
                        // C is read a turn of GAP_TURN after B at the speed B's current shows,
                        // so that the turn between them stands well above the angle noise
                        st.i_b = i;
                        st.t_b = t;
                        let t_p = st.n_pulse as f64 * self.t_s;
                        let w = self.speed_of(i.norm().max(st.i_detect), t_p);
                        let turn = (GAP_TURN / (w.max(self.omega_rest) * self.t_s))
                            .ceil()
                            .min(u32::MAX as f64);
                        st.gap = (turn as u32).saturating_sub(st.n_pulse + 1);
                    }
                    _ => {
                        if let Some((theta, omega)) = self.estimate(st, i, t) {
                            st.theta_c = theta;
                            st.omega_c = omega;
                            st.t_c = t;
                            st.inconsistent = false;
                        } else {
                            st.inconsistent = true;
                        }
                    }
                }
                st.stage = FlyStage::Decay;
                st.n = 0;
                self.decay(st)
            }
            FlyStage::Decay => self.decay(st),
        }
    }

    /// Gates off until the pulse's current is gone; then the next pulse, or the result.
    fn decay(&self, st: &mut FlyingState) -> FlyStep {
        // two quiet samples: the current below the threshold, then gone (the diodes have
        // commutated), so that the next pulse starts from zero
        if st.quiet < 2 {
            return if st.n >= st.n_wait {
                FlyStep::Overspeed
            } else {
                FlyStep::Off
            };
        }
        if st.which == 1 && st.n < st.gap {
            return FlyStep::Off;
        }
        match st.which {
            0 | 1 => Self::pulse(st, st.which + 1),
            _ => {
                if st.inconsistent {
                    // the two pulses disagree with the motor model: try again, then give up
                    st.tries += 1;
                    if st.tries >= TRIES {
                        return FlyStep::AtRest;
                    }
                    *st = FlyingState {
                        n_quiet: st.n_quiet,
                        n_wait: st.n_wait,
                        i_detect: st.i_detect,
                        n_max: st.n_max,
                        tries: st.tries,
                        ..FlyingState::default()
                    };
                    return FlyStep::Off;
                }
                if st.omega_c.abs() < self.omega_rest {
                    return FlyStep::AtRest;
                }
                let dt = (st.t - st.t_c) as f64 * self.t_s;
                FlyStep::Caught {
                    theta: wrap_2pi(st.theta_c + st.omega_c * dt),
                    omega: st.omega_c,
                }
            }
        }
    }

    fn pulse(st: &mut FlyingState, which: u8) -> FlyStep {
        st.stage = FlyStage::Pulse;
        st.which = which;
        st.n = 0;
        FlyStep::Short
    }

    /// Speed and angle from pulses B and C (C's end current `i_c` read at catch sample `t`):
    /// `None` when no current flowed (at rest, returned as ω = 0) … or when the turn between
    /// the pulses and the current's magnitude disagree by more than a third.
    fn estimate(&self, st: &FlyingState, i_c: AlphaBeta, t: u32) -> Option<(f64, f64)> {
        let t_p = st.n_pulse as f64 * self.t_s;
        let mag = 0.5 * (st.i_b.norm() + i_c.norm());
        if st.i_b.norm() < st.i_detect || i_c.norm() < st.i_detect {
            return Some((0.0, 0.0));
        }
        let w_mag = self.speed_of(mag, t_p);
        let dt = (t - st.t_b) as f64 * self.t_s;
        let phi_b = st.i_b.beta.atan2(st.i_b.alpha);
        let phi_c = i_c.beta.atan2(i_c.alpha);
        let turn = wrap_pi(phi_c - phi_b);
        // of the turns that end at this angle difference, the one the magnitude fits best
        let k = ((w_mag * dt / TAU).ceil() as i32 + 1).min(1 << 20);
        let omega = (-k..=k)
            .map(|j| (turn + j as f64 * TAU) / dt)
            .min_by(|a, b| (a.abs() - w_mag).abs().total_cmp(&(b.abs() - w_mag).abs()))
            .unwrap_or(0.0);
        if (omega.abs() - w_mag).abs() > w_mag / 3.0 {
            return None;
        }
        let x = self.response(omega, t_p);
        let theta = wrap_2pi(phi_c - x.beta.atan2(x.alpha));
        Some((theta, omega))
    }
}

// ---- Saved state (FMU state serialisation): the stage and the counters, then the floats. ----

impl crate::numeric::persist::Persist for FlyingState {
    fn put_ints(&self, w: &mut dyn crate::numeric::persist::StateWriter) {
        w.u32(self.stage as u32);
        w.u32(self.which as u32);
        for x in [
            self.t,
            self.n,
            self.quiet,
            self.n_quiet,
            self.n_wait,
            self.n_pulse,
            self.t_b,
            self.t_c,
            self.tries,
            self.n_max,
            self.gap,
        ] {
            w.u32(x);
        }
        w.put_bool(self.inconsistent);
    }

    fn get_ints(&mut self, r: &mut dyn crate::numeric::persist::StateReader) -> Result<(), String> {
        self.stage = r.get_code("flying start stage")?;
        self.which = match r.u32()? {
            x @ 0..=2 => x as u8,
            x => {
                return Err(format!(
                    "serialized state: flying start pulse {x} is unknown"
                ))
            }
        };
        for x in [
            &mut self.t,
            &mut self.n,
            &mut self.quiet,
            &mut self.n_quiet,
            &mut self.n_wait,
            &mut self.n_pulse,
            &mut self.t_b,
            &mut self.t_c,
            &mut self.tries,
            &mut self.n_max,
            &mut self.gap,
        ] {
            *x = r.u32()?;
        }
        self.inconsistent = r.get_bool("flying start inconsistent")?;
        Ok(())
    }

    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in [
            &mut self.i_b.alpha,
            &mut self.i_b.beta,
            &mut self.theta_c,
            &mut self.omega_c,
            &mut self.i_detect,
        ] {
            f(x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (R_s, L_s, ψ_f, i_max, rated electrical speed, T_s): the paper's motor at 10 µs, a 400 W
    /// servo, a 2.2 kW industrial motor and a hub motor at 100 µs.
    const MOTORS: [(f64, f64, f64, f64, f64, f64); 4] = [
        (0.205, 1e-4, 0.25, 45.0, 418.9, 10e-6),
        (0.85, 8.37e-3, 0.062, 5.1, 1256.6, 100e-6),
        (3.6, 36e-3, 0.545, 9.1, 471.2, 100e-6),
        (0.14, 3.69e-4, 0.0216, 22.5, 706.9, 100e-6),
    ];

    fn coeffs(m: (f64, f64, f64, f64, f64, f64)) -> FlyingCoeffs {
        let mut p = DriveParams::default();
        (p.motor.r_s, p.motor.l_s, p.motor.psi_f) = (m.0, m.1, m.2);
        p.speed.i_max = m.3;
        p.control.t_s = m.5;
        p.startup.lock_omega_min = 0.05 * m.4;
        FlyingCoeffs::new(&p)
    }

    /// The catch against an SPMSM turning at a constant speed, solved in closed form (not with
    /// the catch's own integrator): shorted, i_dq → i_∞ + (i − i_∞)·e^{−(R/L + jω)h} with
    /// i_∞ = −jωψ_f/(R + jωL); gates off below the bus speed, no current (the diodes' decay
    /// taken as instantaneous). Each command applies one sample later, as in the drive.
    /// Returns the result, the sample it came at and the peak current.
    fn catch(
        c: &FlyingCoeffs,
        m: (f64, f64, f64, f64, f64, f64),
        w: f64,
        th0: f64,
    ) -> (FlyStep, u32, f64) {
        let (r, l, psi, _, _, h) = m;
        let mut st = FlyingState::default();
        c.begin(&mut st, 300.0, None);
        let (mut d, mut q) = (0.0f64, 0.0f64);
        let mut pending = FlyStep::Off;
        let mut peak = 0.0f64;
        for k in 0..100_000u32 {
            let th = th0 + w * h * k as f64;
            let (s, co) = th.sin_cos();
            let i = AlphaBeta::new(d * co - q * s, d * s + q * co);
            peak = peak.max(i.norm());
            let out = c.step(&mut st, i);
            match out {
                FlyStep::Off | FlyStep::Short => {}
                _ => {
                    return (out, k, peak);
                }
            }
            // the previous command over [t_k, t_k+1]
            if pending == FlyStep::Short {
                // complex: x = d + jq, a = R/L + jω, x_inf = −jωψ/(R + jωL)
                let (ar, ai) = (r / l, w);
                let den = r * r + w * w * l * l;
                let (xr, xi) = (-w * psi * w * l / den, -w * psi * r / den);
                let (er, ei) = (
                    (-ar * h).exp() * (ai * h).cos(),
                    -(-ar * h).exp() * (ai * h).sin(),
                );
                let (yr, yi) = (d - xr, q - xi);
                d = xr + yr * er - yi * ei;
                q = xi + yr * ei + yi * er;
            } else {
                (d, q) = (0.0, 0.0);
            }
            pending = out;
        }
        panic!("no result");
    }

    /// On four motors at ±10, ±50 and ±100 % of the rated speed and four angles: the speed
    /// within 3 % with its sign, the angle within 5°, the current within the limit.
    #[test]
    fn catches_speed_direction_and_angle() {
        for m in MOTORS {
            let c = coeffs(m);
            for frac in [-1.0, -0.5, -0.1, 0.1, 0.5, 1.0] {
                for th0 in [0.3, 1.9, 3.5, 5.2] {
                    let w = frac * m.4;
                    let (out, k, peak) = catch(&c, m, w, th0);
                    let FlyStep::Caught { theta, omega } = out else {
                        panic!("{m:?} at {frac}: {out:?}");
                    };
                    let th = wrap_2pi(th0 + w * m.5 * k as f64);
                    let de = wrap_pi(theta - th);
                    assert!(
                        (omega / w - 1.0).abs() < 0.03,
                        "{m:?} {frac}: ω̂ {omega} vs {w}"
                    );
                    assert!(de.abs() < 5f64.to_radians(), "{m:?} {frac}: θ̂ off by {de}");
                    assert!(peak <= m.3, "{m:?} {frac}: peak {peak} > {}", m.3);
                }
            }
        }
    }

    /// A rotor at rest, and one at a fifth of the slowest speed caught, starts from rest.
    #[test]
    fn at_rest_is_at_rest() {
        for m in MOTORS {
            let c = coeffs(m);
            assert_eq!(catch(&c, m, 0.0, 1.0).0, FlyStep::AtRest, "{m:?}");
            let slow = catch(&c, m, 0.2 * c.omega_rest, 1.0).0;
            assert_eq!(slow, FlyStep::AtRest, "{m:?}");
        }
    }
}
