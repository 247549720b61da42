//! The drive state's place in the FMU state: its parts in a fixed order, every part's integers
//! first and then every part's floats. Each part writes and reads itself beside its definition
//! ([`Persist`]: observer, PLL, PIs, speed observer, start reference, start-up sequencer,
//! identification, offset calibration); this file only sequences them and holds the drive's own
//! fields and its outputs'.

use super::{DriveOutputs, DriveState};
use crate::numeric::control::startup::{FaultEvent, PHASE};
pub use crate::numeric::persist::{Persist, StateReader, StateWriter};

impl DriveState {
    /// Write the state: the integers, then every f64 in a fixed order.
    pub fn save(&self, w: &mut dyn StateWriter) {
        // the integers
        w.u64(self.k);
        w.u32(self.lock_count);
        w.put_ints(&self.out);
        w.put_ints(&self.startup);
        w.u32(self.mirror_count);
        w.put_ints(&self.sensor_cal);
        self.startup.put_flags(w);
        w.put_ints(&self.ident);
        w.put_ints(&self.flying);
        // the floats
        w.put_f64s(&self.observer);
        w.put_f64s(&self.pll);
        w.put_f64s(&self.speed_pi);
        w.put_f64s(&self.current_pi);
        w.f64(self.u_applied.alpha);
        w.f64(self.u_applied.beta);
        w.f64(self.speed_cmd);
        w.put_f64s(&self.speed_obs);
        w.put_f64s(&self.start_ref);
        w.put_f64s(&self.startup);
        w.put_f64s(&self.ident);
        w.put_f64s(&self.sensor_cal);
        w.put_f64s(&self.out);
        w.put_f64s(&self.flying);
        w.put_f64s(&self.salient);
        w.put_f64s(&self.speed_noise);
    }

    /// Read what [`DriveState::save`] wrote; every code and every number is checked.
    pub fn load(r: &mut dyn StateReader) -> Result<DriveState, String> {
        let mut s = DriveState {
            k: r.u64()?,
            lock_count: r.u32()?,
            ..Default::default()
        };
        r.get_ints(&mut s.out)?;
        r.get_ints(&mut s.startup)?;
        s.mirror_count = r.u32()?;
        r.get_ints(&mut s.sensor_cal)?;
        s.startup.get_flags(r)?;
        r.get_ints(&mut s.ident)?;
        r.get_ints(&mut s.flying)?;
        r.get_f64s(&mut s.observer)?;
        r.get_f64s(&mut s.pll)?;
        r.get_f64s(&mut s.speed_pi)?;
        r.get_f64s(&mut s.current_pi)?;
        s.u_applied.alpha = r.f64()?;
        s.u_applied.beta = r.f64()?;
        s.speed_cmd = r.f64()?;
        r.get_f64s(&mut s.speed_obs)?;
        r.get_f64s(&mut s.start_ref)?;
        r.get_f64s(&mut s.startup)?;
        r.get_f64s(&mut s.ident)?;
        r.get_f64s(&mut s.sensor_cal)?;
        r.get_f64s(&mut s.out)?;
        r.get_f64s(&mut s.flying)?;
        r.get_f64s(&mut s.salient)?;
        r.get_f64s(&mut s.speed_noise)?;
        Ok(s)
    }
}

/// The outputs of the last sample: the lock flag, the phase and the event's code (its figures
/// are for the log only; kind and action are kept), then the numbers.
impl Persist for DriveOutputs {
    fn put_ints(&self, w: &mut dyn StateWriter) {
        w.put_bool(self.observer_locked);
        w.u32(self.startup_phase as u32);
        w.put_bool(self.pwm_enable);
        w.u32(FaultEvent::code(&self.event));
    }

    fn get_ints(&mut self, r: &mut dyn StateReader) -> Result<(), String> {
        self.observer_locked = r.get_bool("observer_locked")?;
        self.startup_phase = r.get_code(PHASE)?;
        self.pwm_enable = r.get_bool("pwm_enable")?;
        self.event = FaultEvent::from_code(r.u32()?)?;
        Ok(())
    }

    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in self.u_abc.iter_mut().chain(self.duty.iter_mut()) {
            f(x);
        }
        for x in [
            &mut self.u_ab.alpha,
            &mut self.u_ab.beta,
            &mut self.theta_est,
            &mut self.omega_est,
            &mut self.speed_est,
            &mut self.e_ab_est.alpha,
            &mut self.e_ab_est.beta,
            &mut self.i_dq.d,
            &mut self.i_dq.q,
            &mut self.i_dq_ref.d,
            &mut self.i_dq_ref.q,
        ] {
            f(x);
        }
    }
}
