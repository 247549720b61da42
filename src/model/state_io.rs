//! Explicit little-endian byte format for the dynamic state of the models (FMU state
//! serialisation). Never a memory copy of Rust structs: every field is written by name.

use crate::core::{DriveState, FaultEvent, StartupPhase};

/// Cursor over a byte buffer; every read checks the length.
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    pub fn bytes(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
        match end {
            Some(e) => {
                let s = &self.buf[self.pos..e];
                self.pos = e;
                Ok(s)
            }
            None => Err(format!(
                "serialized state is truncated: needed {n} more bytes at offset {}, buffer has {}",
                self.pos,
                self.buf.len()
            )),
        }
    }

    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.bytes(8)?.try_into().expect("8 bytes"),
        ))
    }

    pub fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.bytes(4)?.try_into().expect("4 bytes"),
        ))
    }

    /// A finite f64 (a corrupted buffer is refused rather than loaded as NaN).
    pub fn f64(&mut self) -> Result<f64, String> {
        let v = f64::from_le_bytes(self.bytes(8)?.try_into().expect("8 bytes"));
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!(
                "serialized state holds a non-finite number at offset {}",
                self.pos - 8
            ))
        }
    }

    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }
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
    ] {
        f(x);
    }
    s.ident.visit_f64(f);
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

pub fn put_drive_state(w: &mut Vec<u8>, s: &DriveState) {
    let mut s = *s;
    w.extend_from_slice(&s.k.to_le_bytes());
    w.extend_from_slice(&s.lock_count.to_le_bytes());
    w.extend_from_slice(&(s.out.observer_locked as u32).to_le_bytes());
    w.extend_from_slice(&(s.out.startup_phase as u32).to_le_bytes());
    w.extend_from_slice(&FaultEvent::code(&s.out.event).to_le_bytes());
    let su = &s.startup;
    w.extend_from_slice(&(su.phase as u32).to_le_bytes());
    w.extend_from_slice(&su.n.to_le_bytes());
    for x in [
        su.pass,
        su.bad_lock,
        su.bad_stall,
        su.restarts,
        s.mirror_count,
    ] {
        w.extend_from_slice(&x.to_le_bytes());
    }
    s.ident
        .visit_int(&mut |x| w.extend_from_slice(&x.to_le_bytes()));
    f64_fields(&mut s, &mut |x| w.extend_from_slice(&x.to_le_bytes()));
}

pub fn get_drive_state(r: &mut Reader) -> Result<DriveState, String> {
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
    let mut err = None;
    let mut stage = 0;
    s.ident.visit_int(&mut |x| match r.u64() {
        Ok(v) => {
            if stage == 0 && crate::core::ident::IdStage::from_code(v as u32).is_none() {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::{Drive, DriveInputs, DriveParams};

    #[test]
    fn drive_state_round_trip_and_truncation() {
        let mut d = Drive::new(DriveParams::default()).unwrap();
        let inp = DriveInputs {
            speed_ref: 30.0,
            i_abc: [1.0, -0.3, -0.7],
            ..Default::default()
        };
        for _ in 0..1000 {
            d.step(&inp).unwrap();
        }
        let mut w = Vec::new();
        put_drive_state(&mut w, d.state());
        let back = get_drive_state(&mut Reader::new(&w)).unwrap();
        assert_eq!(back, *d.state());
        for cut in [0, 1, 8, w.len() - 1] {
            assert!(get_drive_state(&mut Reader::new(&w[..cut])).is_err());
        }
    }

    /// The start-up sequencer's state is part of the FMU state (mid-I/f ramp, digital-10k).
    #[test]
    fn startup_state_round_trip() {
        let mut d = Drive::new(DriveParams::digital_10k()).unwrap();
        let inp = DriveInputs {
            speed_ref: 100.0,
            i_abc: [1.0, -0.3, -0.7],
            ..Default::default()
        };
        for _ in 0..1200 {
            d.step(&inp).unwrap();
        }
        assert_eq!(d.state().startup.phase, StartupPhase::OpenLoop);
        let mut w = Vec::new();
        put_drive_state(&mut w, d.state());
        let back = get_drive_state(&mut Reader::new(&w)).unwrap();
        assert_eq!(back, *d.state());
    }
}
