//! The current sensors in front of the reference plant: offset, Gaussian noise from a seeded
//! generator, quantisation (the model is described in [`super::inverter`]'s module text).

use crate::numeric::check::{check, ParamError};
use crate::numeric::math::fastmath;

/// Sensor data.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorParams {
    /// RMS of the Gaussian noise added to each phase current (A).
    pub noise_rms: f64,
    /// Quantisation step (A); 0 = none.
    pub lsb: f64,
    /// Offset added to each measured phase current (A), the same on all three: a common-mode
    /// error that the controller's Clarke transform cancels.
    pub offset: f64,
    /// Per-phase offsets added on top of `offset` (A): what a shunt amplifier's input offset
    /// gives, different on every phase.
    pub offset_abc: [f64; 3],
    /// Per-phase gain errors (relative: 0.01 = the phase reads 1 % high).
    pub gain_abc: [f64; 3],
    /// Seed of the noise generator.
    pub seed: i32,
}

impl SensorParams {
    pub fn validate(&self) -> Result<(), ParamError> {
        check(
            "sensor.noise_rms",
            self.noise_rms,
            self.noise_rms >= 0.0,
            "finite and >= 0 A",
        )?;
        check(
            "sensor.lsb",
            self.lsb,
            self.lsb >= 0.0,
            "finite and >= 0 A (0 = no quantisation)",
        )?;
        check("sensor.offset", self.offset, true, "finite")?;
        for x in 0..3 {
            check(OFFSET_NAMES[x], self.offset_abc[x], true, "finite")?;
            check(
                GAIN_NAMES[x],
                self.gain_abc[x],
                (-0.5..=0.5).contains(&self.gain_abc[x]),
                "finite, within [-0.5, 0.5] (a relative gain error)",
            )?;
        }
        Ok(())
    }

    /// No noise, no offset, no quantisation: the measurement is the true current, bit for bit.
    pub fn is_ideal(&self) -> bool {
        self.noise_rms == 0.0
            && self.lsb == 0.0
            && self.offset == 0.0
            && self.offset_abc == [0.0; 3]
            && self.gain_abc == [0.0; 3]
    }
}

const OFFSET_NAMES: [&str; 3] = ["sensor.offset_a", "sensor.offset_b", "sensor.offset_c"];
const GAIN_NAMES: [&str; 3] = ["sensor.gain_a", "sensor.gain_b", "sensor.gain_c"];

/// xoshiro256++ (Blackman and Vigna), seeded through splitmix64.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rng {
    pub s: [u64; 4],
}

impl Rng {
    pub fn seeded(seed: u64) -> Self {
        let mut x = seed;
        let mut next = || {
            x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        Self {
            s: [next(), next(), next(), next()],
        }
    }

    /// A state the generator can run from (xoshiro must not be all zero).
    pub fn is_valid(&self) -> bool {
        self.s != [0; 4]
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform on [−1, 1) with 53 random bits.
    #[inline]
    fn uniform_pm1(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (2.0 / 9_007_199_254_740_992.0) - 1.0
    }

    /// Two independent standard normal deviates (Marsaglia's polar method: a point uniform in
    /// the unit disc, s = v₁² + v₂², factor √(−2 ln s / s)).
    pub fn normal_pair(&mut self) -> (f64, f64) {
        loop {
            let v1 = self.uniform_pm1();
            let v2 = self.uniform_pm1();
            let s = v1 * v1 + v2 * v2;
            if s < 1.0 && s > 0.0 {
                let f = (-2.0 * fastmath::ln(s) / s).sqrt();
                return (v1 * f, v2 * f);
            }
        }
    }
}

/// The current sensors: parameters and the noise generator.
#[derive(Clone, Debug)]
pub struct Sensor {
    params: SensorParams,
    rng: Rng,
}

impl Sensor {
    pub fn new(params: SensorParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            params,
            rng: Rng::seeded(params.seed as i64 as u64),
        })
    }

    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// Replace the parameters; the generator runs on (the seed acts at the start).
    pub fn set_params(&mut self, params: SensorParams) -> Result<(), ParamError> {
        params.validate()?;
        self.params = params;
        Ok(())
    }

    pub fn rng(&self) -> &Rng {
        &self.rng
    }

    pub fn set_rng(&mut self, r: Rng) {
        self.rng = r;
    }

    /// One sample of the three phase currents: Q((1 + g_x)·i_x + offset + offset_x + σ n), where
    /// a zero gain error and a zero per-phase offset leave the value's bits as they are. Draws
    /// deviates only when
    /// σ > 0 (two polar pairs per sample, the fourth deviate unused).
    pub fn measure(&mut self, i_true: [f64; 3]) -> [f64; 3] {
        let p = self.params;
        if p.is_ideal() {
            return i_true;
        }
        let n = if p.noise_rms > 0.0 {
            let (a, b) = self.rng.normal_pair();
            let (c, _) = self.rng.normal_pair();
            [a, b, c]
        } else {
            [0.0; 3]
        };
        let mut out = [0.0; 3];
        for x in 0..3 {
            let i = if p.gain_abc[x] == 0.0 {
                i_true[x]
            } else {
                (1.0 + p.gain_abc[x]) * i_true[x]
            };
            let i = if p.offset_abc[x] == 0.0 {
                i
            } else {
                i + p.offset_abc[x]
            };
            let v = i + p.offset + p.noise_rms * n[x];
            out[x] = if p.lsb > 0.0 {
                let q = (v / p.lsb).round() * p.lsb;
                // an lsb so small that v/lsb overflows quantises nothing
                if q.is_finite() {
                    q
                } else {
                    v
                }
            } else {
                v
            };
        }
        out
    }
}
