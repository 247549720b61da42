//! Current-sensor offset calibration at standstill.
//!
//! A shunt amplifier or a Hall sensor reads a few tenths of a percent of its range with no
//! current flowing, and the offset differs from phase to phase. The common part cancels in the
//! Clarke transform; the differential part is a constant current vector in the stator frame,
//! which the rotating controller sees as a disturbance at the electrical frequency (a torque and
//! speed ripple that grows linearly with the offset). A drive measures it before its first pulse.
//!
//! Here: while the drive is disabled (zero voltage) and before the first enabled sample, the
//! three measured phase currents are averaged over windows of `N` samples. A window counts when
//! every phase stayed within 2·`limit` of its first sample (nothing flows: the rotor is at rest);
//! its means are then the offsets, subtracted from every later measurement. A mean beyond `limit`
//! is not an offset a sensor can plausibly have (a broken sensor, a wrong scaling): the drive
//! reports it and stays off. The first enabled sample waits for one window; a window in which a
//! current flows (a rotor turned by its load, as a hoist's) ends at once, and the drive then
//! starts with the offsets it has (none yet, or those of an earlier window) rather than let the
//! load run the rotor away — the next window at rest, while disabled, measures them.
//!
//! Window length: the offset left after averaging N samples of noise σ is σ/√N. A window ends
//! once every phase's mean is known to 10⁻³·i_max (about one LSB of a 12-bit ADC over ±2·i_max)
//! by its own scatter, σ̂/√N ≤ 10⁻³·i_max, after at least 64 samples (the scatter σ̂ it judges
//! by is then itself known to about 1/√(2·64) ≈ 9 %) and at most 256: up to about 4 LSB rms
//! that is the 64, at 10 LSB about 100. The first window delays the first pulse, and while
//! it runs the switches are open: a rotor under an active load (a hoist) is free. 256 samples
//! at 100 µs let the 400 W servo's light rotor reach −87 % of its rated speed under 30 % of its
//! rated torque before the align began (docs/holdmap.md). Limit: 10 % of the current limit
//! i_max, several times what real sensors show (about 1 % of an ADC range of ±2·i_max is
//! 0.04·i_max) and far below a current that flows.

/// Samples per calibration window, at most.
pub const WINDOW: u32 = 256;
/// Samples per calibration window, at least.
pub const MIN_WINDOW: u32 = 64;

/// Calibration coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorCalCoeffs {
    /// Samples per window.
    pub n: u32,
    /// Largest plausible offset and largest deviation from the mean at rest (A).
    pub limit: f64,
    /// A window ends once each phase's mean is known to this (A, its standard error).
    pub precision: f64,
}

/// Calibration state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorCalState {
    /// Samples in the current window.
    pub n: u32,
    /// Sum of each phase and its first sample in the current window (A).
    pub sum: [f64; 3],
    pub first: [f64; 3],
    /// Sum of each phase's squared deviation from its first sample in the current window (A²).
    pub sumsq: [f64; 3],
    /// Offsets in use (A), subtracted from the measured currents.
    pub offset: [f64; 3],
    /// The sensors' noise measured with the offsets (A rms, the largest phase's; 0: not
    /// measured): what a current must exceed to be told from noise (the flying start's
    /// detection threshold).
    pub noise: f64,
    /// The drive may run: a window has been decided since the start (measured, or ended by a
    /// flowing current).
    pub valid: bool,
    /// The offsets in use were measured (false: none yet, they are zero).
    pub measured: bool,
}

/// What a sample of the calibration decides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CalStep {
    /// Run the drive with the corrected currents.
    Run([f64; 3]),
    /// Hold the drive at zero voltage (measuring; `enable` is treated as false).
    Hold([f64; 3]),
    /// A phase's offset is beyond the plausible limit: (phase 0..2, offset A).
    Implausible(usize, f64),
}

impl SensorCalCoeffs {
    pub fn new(i_max: f64) -> Self {
        Self {
            n: WINDOW,
            limit: 0.1 * i_max,
            precision: 1e-3 * i_max,
        }
    }

    /// One sample: `enable` is the drive's input. Windows run while the drive is disabled and
    /// until the first one has passed.
    pub fn step(&self, st: &mut SensorCalState, i_abc: [f64; 3], enable: bool) -> CalStep {
        let measuring = !enable || !st.valid;
        if !measuring {
            st.n = 0;
            return CalStep::Run(self.correct(st, i_abc));
        }
        if st.n == 0 {
            st.sum = [0.0; 3];
            st.sumsq = [0.0; 3];
            st.first = i_abc;
        }
        let flowing = (0..3).any(|x| (i_abc[x] - st.first[x]).abs() > 2.0 * self.limit);
        if flowing {
            // not at rest: this window cannot measure an offset
            st.n = 0;
            st.valid |= enable;
        } else {
            for (x, i) in i_abc.into_iter().enumerate() {
                st.sum[x] += i;
                let d = i - st.first[x];
                st.sumsq[x] += d * d;
            }
            st.n += 1;
            if st.n >= self.n || (st.n >= MIN_WINDOW && self.known(st)) {
                let n = st.n as f64;
                st.n = 0;
                let mean = st.sum.map(|s| s / n);
                if let Some(x) = (0..3).find(|&x| mean[x].abs() > self.limit) {
                    return CalStep::Implausible(x, mean[x]);
                }
                st.noise = (0..3)
                    .map(|x| variance(st, x, n).sqrt())
                    .fold(0.0, f64::max);
                st.offset = mean;
                st.valid = true;
                st.measured = true;
            }
        }
        let i = self.correct(st, i_abc);
        if enable && st.valid {
            CalStep::Run(i)
        } else {
            CalStep::Hold(i)
        }
    }

    /// Every phase's mean in the window so far is known to within [`SensorCalCoeffs::precision`]
    /// (its standard error, from the window's own scatter).
    fn known(&self, st: &SensorCalState) -> bool {
        let n = st.n as f64;
        (0..3).all(|x| variance(st, x, n) <= self.precision * self.precision * n)
    }

    /// The measured currents less the offsets in use.
    #[inline]
    pub fn correct(&self, st: &SensorCalState, i_abc: [f64; 3]) -> [f64; 3] {
        [
            i_abc[0] - st.offset[0],
            i_abc[1] - st.offset[1],
            i_abc[2] - st.offset[2],
        ]
    }
}

/// Phase `x`'s variance about its mean over the `n` samples of the window so far (A²), from the
/// sums about its first sample.
fn variance(st: &SensorCalState, x: usize, n: f64) -> f64 {
    let d = st.sum[x] / n - st.first[x];
    (st.sumsq[x] / n - d * d).max(0.0)
}

// ---- Saved state (FMU state serialisation): the window's count and the two flags, then the
// window's sums, first samples and the offsets. ----

impl crate::numeric::persist::Persist for SensorCalState {
    fn put_ints(&self, w: &mut dyn crate::numeric::persist::StateWriter) {
        w.u32(self.n);
        w.put_bool(self.valid);
        w.put_bool(self.measured);
    }

    fn get_ints(&mut self, r: &mut dyn crate::numeric::persist::StateReader) -> Result<(), String> {
        self.n = r.u32()?;
        self.valid = r.get_bool(CAL_FLAG)?;
        self.measured = r.get_bool(CAL_FLAG)?;
        Ok(())
    }

    fn visit_f64(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in self
            .sum
            .iter_mut()
            .chain(self.first.iter_mut())
            .chain(self.offset.iter_mut())
            .chain(self.sumsq.iter_mut())
            .chain(core::iter::once(&mut self.noise))
        {
            f(x);
        }
    }
}

/// How a bad flag of the saved state is named in the error (the start-up sequencer's two flags,
/// which follow these in the format, are reported under the same name).
pub(crate) const CAL_FLAG: &str = "an offset calibration flag";

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(k: u32, x: usize) -> f64 {
        // a deterministic zero-mean sequence of ±1 mA steps
        let h = (k.wrapping_mul(2_654_435_761) ^ (x as u32 * 40_503)) >> 16;
        (h as f64 / 65_536.0 - 0.5) * 2e-3
    }

    /// Calibrate with the noise `noise(k, x)·scale` on the offsets; returns the samples held
    /// (the drive waiting) and the state.
    fn calibrate(c: &SensorCalCoeffs, off: [f64; 3], scale: f64) -> (u32, SensorCalState) {
        let mut st = SensorCalState::default();
        let mut held = 0;
        for k in 0..c.n {
            let i = [0, 1, 2].map(|x| off[x] + scale * noise(k, x));
            match c.step(&mut st, i, true) {
                CalStep::Hold(_) => held += 1,
                CalStep::Run(_) => break,
                CalStep::Implausible(..) => panic!("implausible"),
            }
        }
        (held, st)
    }

    /// Per-phase offsets at rest are measured to within the precision, the enabled drive waits
    /// for the first window (as short as the noise allows), and the corrected currents then
    /// read the true current.
    #[test]
    fn measures_offsets_before_the_first_pulse() {
        let c = SensorCalCoeffs::new(10.0);
        let off = [0.05, -0.03, 0.0];
        let (held, mut st) = calibrate(&c, off, 1.0);
        // ±1 mA of noise against a precision of 10 mA: the shortest window
        assert_eq!(
            held,
            MIN_WINDOW - 1,
            "the last sample of the window already runs"
        );
        assert!(st.valid);
        for (x, want) in off.iter().enumerate() {
            assert!(
                (st.offset[x] - want).abs() < 0.1 * c.precision,
                "phase {x}: {}",
                st.offset[x]
            );
        }
        let CalStep::Run(i) = c.step(&mut st, [1.0 + off[0], -0.5 + off[1], -0.5], true) else {
            panic!("must run once calibrated")
        };
        assert!((i[0] - 1.0).abs() < 1e-3 && (i[1] + 0.5).abs() < 1e-3);
    }

    /// A noisier sensor makes the window longer, until its mean is known to the precision: ±0.2 A
    /// of noise (0.115 A rms) needs (0.115/0.01)² ≈ 130 samples.
    #[test]
    fn a_noisier_sensor_is_averaged_longer() {
        let c = SensorCalCoeffs::new(10.0);
        let off = [0.05, -0.03, 0.0];
        let (held, st) = calibrate(&c, off, 200.0);
        assert!(st.valid);
        assert!((100..c.n - 1).contains(&held), "held {held}");
        for (x, want) in off.iter().enumerate() {
            assert!(
                (st.offset[x] - want).abs() < 3.0 * c.precision,
                "phase {x}: {}",
                st.offset[x]
            );
        }
    }

    /// A window with current flowing (a rotor turned by its load against the zero vector) is
    /// not an offset: it ends at once and the enabled drive starts without offsets (disabled, it
    /// keeps waiting); an offset beyond the limit at rest is reported with its phase.
    #[test]
    fn rejects_a_flowing_current_and_an_implausible_offset() {
        let c = SensorCalCoeffs::new(10.0);
        let flowing = |k: u32| {
            let a = 3.0 * (k as f64 * 0.05).sin();
            [a, -a, 0.0]
        };
        let mut st = SensorCalState::default();
        for k in 0..3 * c.n {
            let r = c.step(&mut st, flowing(k), false);
            assert!(matches!(r, CalStep::Hold(_)), "disabled, sample {k}: {r:?}");
        }
        assert!(!st.valid && !st.measured);
        let mut first_run = None;
        for k in 0..c.n {
            if let CalStep::Run(_) = c.step(&mut st, flowing(k), true) {
                first_run.get_or_insert(k);
            }
        }
        let k = first_run.expect("enabled with a current flowing, the drive must start");
        assert!(k < 20, "started only at sample {k}");
        assert!(st.valid && !st.measured && st.offset == [0.0; 3]);
        let mut st = SensorCalState::default();
        let mut seen = None;
        for k in 0..c.n {
            if let CalStep::Implausible(x, v) = c.step(&mut st, [0.0, 1.5 + noise(k, 1), 0.0], true)
            {
                seen = Some((x, v));
            }
        }
        let (x, v) = seen.expect("an offset of 1.5 A beyond 1 A must be reported");
        assert_eq!(x, 1);
        assert!((v - 1.5).abs() < 1e-3);
    }

    /// While disabled the windows go on, so the offsets follow a drift; enabled and calibrated,
    /// nothing is measured.
    #[test]
    fn recalibrates_while_disabled() {
        let c = SensorCalCoeffs::new(10.0);
        let mut st = SensorCalState::default();
        for _ in 0..c.n {
            c.step(&mut st, [0.02, 0.0, 0.0], false);
        }
        assert!((st.offset[0] - 0.02).abs() < 1e-12);
        for _ in 0..c.n {
            c.step(&mut st, [0.5, 0.0, 0.0], true);
        }
        assert!(
            (st.offset[0] - 0.02).abs() < 1e-12,
            "enabled: no new window"
        );
        for _ in 0..c.n {
            c.step(&mut st, [0.04, 0.0, 0.0], false);
        }
        assert!((st.offset[0] - 0.04).abs() < 1e-12);
    }
}
