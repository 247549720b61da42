//! Explicit little-endian byte format for the dynamic state of the models (FMU state
//! serialisation). Never a memory copy of Rust structs: every field is written by name, each
//! state type beside its definition ([`crate::numeric::persist::Persist`], sequenced for the
//! drive in [`crate::numeric::control::drive::state_io`]) through the [`StateWriter`] and
//! [`StateReader`] that this byte writer and [`Reader`] implement.

use crate::numeric::persist::{StateReader, StateWriter};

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

impl StateReader for Reader<'_> {
    fn u32(&mut self) -> Result<u32, String> {
        Reader::u32(self)
    }
    fn u64(&mut self) -> Result<u64, String> {
        Reader::u64(self)
    }
    fn f64(&mut self) -> Result<f64, String> {
        Reader::f64(self)
    }
}

/// The byte writer: little-endian, appended.
impl StateWriter for Vec<u8> {
    fn u32(&mut self, x: u32) {
        self.extend_from_slice(&x.to_le_bytes());
    }
    fn u64(&mut self, x: u64) {
        self.extend_from_slice(&x.to_le_bytes());
    }
    fn f64(&mut self, x: f64) {
        self.extend_from_slice(&x.to_le_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::{Drive, DriveInputs, DriveParams, DriveState, StartupPhase};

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
        d.state().save(&mut w);
        let back = DriveState::load(&mut Reader::new(&w)).unwrap();
        assert_eq!(back, *d.state());
        for cut in [0, 1, 8, w.len() - 1] {
            assert!(DriveState::load(&mut Reader::new(&w[..cut])).is_err());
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
        d.state().save(&mut w);
        let back = DriveState::load(&mut Reader::new(&w)).unwrap();
        assert_eq!(back, *d.state());
    }
}
