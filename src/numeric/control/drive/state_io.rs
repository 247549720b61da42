//! The drive state's place in the FMU state: every field by name, in a fixed order, through a
//! writer and a reader of little-endian integers and finite floats (the model's byte format
//! implements them, [`crate::model::state_io`]).

use super::DriveState;
use crate::numeric::code::Code;
use crate::numeric::control::ident::IdStage;
use crate::numeric::control::startup::{FaultEvent, StartupPhase};

/// Where a state is written: little-endian integers and floats, appended.
pub trait StateWriter {
    fn u32(&mut self, x: u32);
    fn u64(&mut self, x: u64);
    fn f64(&mut self, x: f64);
}

/// Where a state is read from; every read checks the length, every float is finite.
pub trait StateReader {
    fn u32(&mut self) -> Result<u32, String>;
    fn u64(&mut self) -> Result<u64, String>;
    fn f64(&mut self) -> Result<f64, String>;
}

/// Visit every f64 field of a drive state in a fixed order.
fn f64_fields(s: &mut DriveState, f: &mut dyn FnMut(&mut f64)) {
    let o = &mut s.observer;
    for x in [
        &mut o.i_hat.alpha,
        &mut o.i_hat.beta,
        &mut o.e_hat.alpha,
        &mut o.e_hat.beta,
    ] {
        f(x);
    }
    let p = &mut s.pll;
    for x in [
        &mut p.theta,
        &mut p.omega,
        &mut p.sigma,
        &mut p.eps,
        &mut p.cs.cos,
        &mut p.cs.sin,
        &mut p.cs_of,
    ] {
        f(x);
    }
    f(&mut s.speed_pi.integral);
    f(&mut s.current_pi.integral.d);
    f(&mut s.current_pi.integral.q);
    f(&mut s.u_applied.alpha);
    f(&mut s.u_applied.beta);
    f(&mut s.speed_cmd);
    let sr = &mut s.start_ref;
    for x in [
        &mut s.speed_obs.t_load,
        &mut s.speed_obs.omega_sched,
        &mut sr.w_r,
        &mut sr.a_r,
        &mut sr.w_m,
    ] {
        f(x);
    }
    let su = &mut s.startup;
    for x in [
        &mut su.dir,
        &mut su.theta_f,
        &mut su.omega_f,
        &mut su.omega_ramp,
        &mut su.i_ol,
        &mut su.i_d0,
        &mut su.speed_hold,
        &mut su.stall_err0,
        &mut su.dw_mean,
        &mut su.de_mean,
        &mut su.if_int_d,
        &mut su.if_int_q,
    ] {
        f(x);
    }
    s.ident.visit_f64(f);
    let cal = &mut s.sensor_cal;
    for x in cal
        .sum
        .iter_mut()
        .chain(cal.first.iter_mut())
        .chain(cal.offset.iter_mut())
    {
        f(x);
    }
    let out = &mut s.out;
    for x in out.u_abc.iter_mut().chain(out.duty.iter_mut()) {
        f(x);
    }
    for x in [
        &mut out.u_ab.alpha,
        &mut out.u_ab.beta,
        &mut out.theta_est,
        &mut out.omega_est,
        &mut out.speed_est,
        &mut out.e_ab_est.alpha,
        &mut out.e_ab_est.beta,
        &mut out.i_dq.d,
        &mut out.i_dq.q,
        &mut out.i_dq_ref.d,
        &mut out.i_dq_ref.q,
    ] {
        f(x);
    }
}

impl DriveState {
    /// Write the state: the integers, then every f64 in a fixed order.
    pub fn save(&self, w: &mut dyn StateWriter) {
        put_drive_state(w, self)
    }

    /// Read what [`DriveState::save`] wrote; every code and every number is checked.
    pub fn load(r: &mut dyn StateReader) -> Result<DriveState, String> {
        get_drive_state(r)
    }
}

fn put_drive_state(w: &mut dyn StateWriter, s: &DriveState) {
    let mut s = *s;
    w.u64(s.k);
    w.u32(s.lock_count);
    w.u32(s.out.observer_locked as u32);
    w.u32(s.out.startup_phase as u32);
    w.u32(FaultEvent::code(&s.out.event));
    let su = &s.startup;
    w.u32(su.phase as u32);
    w.u64(su.n);
    for x in [
        su.pass,
        su.bad_lock,
        su.bad_stall,
        su.restarts,
        s.mirror_count,
        s.sensor_cal.n,
        s.sensor_cal.valid as u32,
        s.sensor_cal.measured as u32,
        su.resumed as u32,
        su.low as u32,
    ] {
        w.u32(x);
    }
    s.ident.visit_int(&mut |x| w.u64(*x));
    f64_fields(&mut s, &mut |x| w.f64(*x));
}

fn get_drive_state(r: &mut dyn StateReader) -> Result<DriveState, String> {
    let mut s = DriveState {
        k: r.u64()?,
        lock_count: r.u32()?,
        ..Default::default()
    };
    s.out.observer_locked = match r.u32()? {
        0 => false,
        1 => true,
        x => {
            return Err(format!(
                "serialized state: observer_locked = {x} is not a Boolean"
            ))
        }
    };
    let phase = |x: u32| {
        StartupPhase::from_code(x)
            .ok_or_else(|| format!("serialized state: startup_phase = {x} is unknown"))
    };
    s.out.startup_phase = phase(r.u32()?)?;
    // the event's figures are for the log only; kind and action are kept
    s.out.event = FaultEvent::from_code(r.u32()?)?;
    s.startup.phase = phase(r.u32()?)?;
    s.startup.n = r.u64()?;
    s.startup.pass = r.u32()?;
    s.startup.bad_lock = r.u32()?;
    s.startup.bad_stall = r.u32()?;
    s.startup.restarts = r.u32()?;
    s.mirror_count = r.u32()?;
    s.sensor_cal.n = r.u32()?;
    let flag = |x: u32| match x {
        0 => Ok(false),
        1 => Ok(true),
        x => Err(format!(
            "serialized state: an offset calibration flag = {x} is not a Boolean"
        )),
    };
    s.sensor_cal.valid = flag(r.u32()?)?;
    s.sensor_cal.measured = flag(r.u32()?)?;
    s.startup.resumed = flag(r.u32()?)?;
    s.startup.low = flag(r.u32()?)?;
    let mut err = None;
    let mut stage = 0;
    s.ident.visit_int(&mut |x| match r.u64() {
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
    f64_fields(&mut s, &mut |x| match r.f64() {
        Ok(v) => *x = v,
        Err(e) => {
            err.get_or_insert(e);
        }
    });
    match err {
        Some(e) => Err(e),
        None => Ok(s),
    }
}
