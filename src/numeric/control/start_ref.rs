//! Speed reference with the current the drive has: current-limited, jerk-limited, with its
//! torque fed forward (docs/speed-observer.md, "The start reference").
//!
//! A speed step is turned into the fastest reference the current limit allows: the reference
//! acceleration a_r (mechanical, rad/s²) is at most a_max = r·K_t·i_max/J and changes at most at
//! the jerk j_max = a_max/τ_j. Towards the target ω* it follows
//!
//! ```text
//! a_des = sgn(ω* − ω_r)·min(a_max, √(2·j_max·|ω* − ω_r|))
//! ```
//!
//! (the acceleration from which ramping down at j_max lands on ω* exactly), with a_r slewed
//! towards a_des at j_max. The current J·a_r/K_t is fed forward into i_q*; the speed PI
//! compares the estimate not with ω_r but with the speed the rotor is expected to have, ω_m:
//! ω_r through the current loop's lag 1/α_c (α_c = current_ctrl.kp/motor.L_s, the bandwidth
//! of a pole-zero-cancelling current PI). With the right J the PI's error is then
//! zero during the whole start and the PI only corrects what the model misses (a load, an
//! inertia error): nothing switches when the estimate locks, so there is no bump.
//!
//! r = `start_ref.current_ratio` leaves (1 − r)·i_max to the PI; τ_j = `start_ref.jerk_time`
//! (0 = two current-loop time constants 2/α_c, so the fed-forward current rises no faster than
//! the current loop follows).

use super::params::DriveParams;
use crate::numeric::check::{check, non_negative, ParamError};

/// Configuration (part of `DriveParams`; the FMU's `start_ref.*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartRefParams {
    /// Use this reference in closed loop (needs `motor.J` > 0); false: the speed reference as
    /// given (or slew-limited by `speed_ctrl.ramp_rate`).
    pub enable: bool,
    /// Share r of `speed_ctrl.i_max` the reference's acceleration may use (1).
    pub current_ratio: f64,
    /// Time τ_j in which the reference acceleration may go from 0 to its maximum (s);
    /// 0 = 2·motor.L_s/current_ctrl.kp.
    pub jerk_time: f64,
}

impl Default for StartRefParams {
    /// Off; when on, 80 % of the current limit (an inertia up to 25 % heavier than assumed still
    /// gets its acceleration within i_max) and τ_j from the current loop.
    fn default() -> Self {
        Self {
            enable: false,
            current_ratio: 0.8,
            jerk_time: 0.0,
        }
    }
}

impl StartRefParams {
    pub fn validate(&self, p: &DriveParams) -> Result<(), ParamError> {
        let r = self.current_ratio;
        check(
            "start_ref.current_ratio",
            r,
            r > 0.0 && r <= 1.0,
            "finite and in (0, 1]",
        )?;
        let t = self.jerk_time;
        non_negative("start_ref.jerk_time", t)?;
        if self.enable && p.motor.j <= 0.0 {
            return Err(ParamError::new(
                "motor.J",
                p.motor.j,
                "> 0 when start_ref.enable = true (the reference's acceleration is K_t*i_max/J)",
            ));
        }
        if self.enable && t == 0.0 && p.current.kp <= 0.0 {
            return Err(ParamError::new(
                "start_ref.jerk_time",
                t,
                "> 0 when current_ctrl.kp = 0 (0 derives it from the current loop's bandwidth kp/L_s)",
            ));
        }
        Ok(())
    }
}

/// State (mechanical speeds, rad/s; accelerations, rad/s²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StartRefState {
    /// Reference speed ω_r and acceleration a_r.
    pub w_r: f64,
    pub a_r: f64,
    /// Expected rotor speed ω_m: ω_r through the current loop's lag.
    pub w_m: f64,
}

impl StartRefState {
    /// At rest at the speed `w` (bumpless takeover of a running rotor).
    pub fn at(w: f64) -> Self {
        Self {
            w_r: w,
            w_m: w,
            ..Self::default()
        }
    }
}

/// Per-sample coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartRefCoeffs {
    /// a_max (rad/s²) and j_max·T_s (rad/s² per sample).
    pub a_max: f64,
    pub jerk_ts: f64,
    /// 2·j_max (rad/s³), for a_des.
    pub two_jerk: f64,
    /// J/K_t (A per rad/s²).
    pub accel_ff: f64,
    /// min(α_c·T_s, 1): the current loop's lag per sample.
    pub lag: f64,
    pub t_s: f64,
}

impl StartRefCoeffs {
    /// The coefficients for the (valid) configuration `p`.
    pub fn new(p: &DriveParams) -> Self {
        let s = &p.start_ref;
        let t_s = p.control.t_s;
        let k_t = p.motor.torque_constant();
        let j = p.motor.j.max(f64::MIN_POSITIVE);
        let alpha_c = p.current.kp / p.motor.ld();
        let a_max = s.current_ratio * k_t * p.speed.i_max / j;
        let tau_j = if s.jerk_time > 0.0 {
            s.jerk_time
        } else {
            2.0 / alpha_c
        };
        let jerk = a_max / tau_j;
        Self {
            a_max,
            jerk_ts: jerk * t_s,
            two_jerk: 2.0 * jerk,
            accel_ff: j / k_t,
            lag: (alpha_c * t_s).min(1.0),
            t_s,
        }
    }

    /// One sample towards the target `target` (rad/s mechanical): returns the expected speed
    /// ω_m the speed PI is to follow (rad/s) and the fed-forward current J·a_r/K_t (A).
    #[inline]
    pub fn step(&self, st: &mut StartRefState, target: f64) -> (f64, f64) {
        let e = target - st.w_r;
        // a_des of the error after this sample's speed change, less the one jerk step by which
        // the slewed a_r lags it (sampled, the plain curve overshoots)
        let e_next = e - st.a_r * self.t_s;
        let a_des = ((self.two_jerk * e_next.abs()).sqrt() - self.jerk_ts)
            .max(0.0)
            .min(self.a_max)
            .copysign(e_next);
        st.a_r += (a_des - st.a_r).clamp(-self.jerk_ts, self.jerk_ts);
        let dw = st.a_r * self.t_s;
        if ((e - dw) * e <= 0.0 || (e - dw).abs() <= self.jerk_ts * self.t_s)
            && st.a_r.abs() <= 2.0 * self.jerk_ts
        {
            // arrived (within the last sample's step)
            st.w_r = target;
            st.a_r = 0.0;
        } else {
            st.w_r += dw;
        }
        // the acceleration the current loop delivers lags a_r by 1/α_c, so the speed lags ω_r
        // through the same first-order lag
        st.w_m += self.lag * (st.w_r - st.w_m);
        (st.w_m, self.accel_ff * st.a_r)
    }
}

// ---- Saved state (FMU state serialisation): ω_r, a_r, ω_m in this order. ----

impl crate::numeric::persist::Persist for StartRefState {
    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        f(&mut self.w_r);
        f(&mut self.a_r);
        f(&mut self.w_m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coeffs() -> StartRefCoeffs {
        let mut p = DriveParams::default();
        p.motor.j = 0.0015;
        p.start_ref.enable = true;
        StartRefCoeffs::new(&p)
    }

    /// A step to 1000 r/min: acceleration and jerk within their limits, the target reached
    /// without overshoot in the time the limits allow, and the fed-forward current within
    /// r·i_max.
    #[test]
    fn respects_acceleration_and_jerk_and_lands_on_target() {
        let c = coeffs();
        let target = 104.72;
        let mut st = StartRefState::default();
        let (mut a_prev, mut w_max, mut i_max) = (0.0f64, 0.0f64, 0.0f64);
        let mut t_arrive = None;
        for k in 0..20_000 {
            let (_, i_ff) = c.step(&mut st, target);
            assert!(st.a_r.abs() <= c.a_max * (1.0 + 1e-12));
            assert!((st.a_r - a_prev).abs() <= c.jerk_ts * (1.0 + 1e-9) + 1e-9);
            a_prev = st.a_r;
            w_max = w_max.max(st.w_r);
            i_max = i_max.max(i_ff.abs());
            if st.w_r == target && t_arrive.is_none() {
                t_arrive = Some(k as f64 * c.t_s);
            }
        }
        let t = t_arrive.expect("arrived");
        // continuous time: target/a_max + τ_j; sampled, a_r follows a_des one jerk step late,
        // so the last approach creeps a little (measured: 2.3 % later at 1 µs)
        let t_ideal = target / c.a_max + c.a_max / (c.jerk_ts / c.t_s);
        assert!(t >= t_ideal && t < 1.05 * t_ideal, "{t} vs {t_ideal}");
        assert!(w_max <= target + 1e-9, "overshoot {}", w_max - target);
        assert!(i_max <= 0.8 * 100.0 * (1.0 + 1e-9), "{i_max}");
        assert!((st.w_m - target).abs() < 1e-6, "expected speed {}", st.w_m);
    }
}
