//! The inverter in front of the reference motor ([`super::motor`]), and the model of the
//! current sensors ([`super::sensor`]).
//!
//! Three inverter models ([`InverterModel`]; the third, **textbook**, is the averaged model with
//! the textbook blanking error, see its variant), each with its gates enabled; with the gates
//! off (`InverterPlant::set_pwm_enable(false)`) every model's six switches are open and the
//! diode bridge of [`super::bridge`] carries the currents ([`Inverter::step_gates_off`] for the
//! switched model, whose carrier runs on):
//!
//! * **averaged** (the default): the phase voltages u_a..u_c are given and held over a step, as
//!   if the inverter produced their PWM-period average exactly. [`Plant::step`] unchanged.
//! * **switched**: the duty cycles d_a..d_c are compared with a centre-aligned (triangular)
//!   carrier of period T = 1/f_pwm. In period k, τ = t − t_0 − kT ∈ [0, T) (the plant's own time,
//!   counted in whole periods plus the time into the current one), the gate command of leg x is
//!   high (upper switch) for τ ∈ [T(1 − d_x)/2, T(1 + d_x)/2]: pulses centred on the carrier's
//!   valley at T/2, all legs low around the period boundary (the carrier's peak, where a drive
//!   samples the currents and loads new compare values). The leg voltage to the negative DC rail
//!   is then
//!
//!   ```text
//!   upper device conducting:  u_x0 = u_dc − v_drop·sgn(i_x)
//!   lower device conducting:  u_x0 =      − v_drop·sgn(i_x)
//!   ```
//!
//!   With a blanking (dead) time t_d every turn-on is delayed by t_d: after each edge of the gate
//!   command both switches are off for t_d and the current flows through a free-wheeling diode,
//!   the lower one for i_x > 0 (u_x0 = −v_drop), the upper one for i_x < 0
//!   (u_x0 = u_dc + v_drop); at i_x = 0 the leg takes the commanded level. Per period this
//!   removes t_d of "high" for i_x > 0 and adds it for i_x < 0: the mean leg voltage is off by
//!   −sgn(i_x)·u_dc·t_d/T (the textbook dead-time error). A blanking interval that starts near
//!   the end of a period runs on into the next; a change of the gate level at a period boundary
//!   (duty 1 after a duty < 1, or back) is an edge too.
//!
//!   The star point is isolated, so u_xN = u_x0 − (u_a0 + u_b0 + u_c0)/3; the amplitude-invariant
//!   Clarke transform removes that common mode by itself, so u_αβ = Clarke(u_a0, u_b0, u_c0).
//!   Between two switching instants (the gate edges and the ends of the blanking intervals of
//!   all three legs) the voltage is constant and the plant is integrated over exactly that
//!   sub-interval by its own method (the exponential method is exact for the currents at a
//!   constant speed): no averaging within a period. Where the leg voltage depends on the sign of
//!   a current (blanking, or any interval when v_drop > 0), the sub-interval is split into the
//!   plant's sub-steps (no longer than its `h_int`) and the sign is taken at the start of each;
//!   a zero crossing inside a sub-step is not located.
//!
//!   The duty cycles are latched at the start of every period (a drive's shadow registers),
//!   clamped to [0, 1]. With communication steps of exactly one period (the intended use:
//!   carrier period = controller sample time = step) each step is one period with the duties
//!   set before it. A step of several periods holds the duties over all of them; a step shorter
//!   than a period, or not aligned with the period grid, integrates the part of the carrier it
//!   covers, and duties set in the middle of a period take effect at the next period start. A
//!   step end within 10⁻⁹·T of a period boundary is taken to be on it (the carrier stays on its
//!   integer grid when the master adds up float step sizes).
//!
//! The sensors ([`Sensor`](super::sensor::Sensor)): i_x,meas = Q(i_x + offset + σ·n_x), n_x independent standard
//! normal deviates, Q(x) = lsb·round(x/lsb) (no quantisation for lsb = 0, no clipping range),
//! σ = noise_rms. The switched model samples at every period boundary (the carrier's peak,
//! the middle of the zero vector, where the current ripple crosses its mean); the outputs hold
//! the last sample. The averaged model samples at the end of every step. The deviates come from
//! [`Rng`](super::sensor::Rng) (xoshiro256++ seeded by splitmix64, normal pairs by Marsaglia's polar form of the
//! Box–Muller transform with the project's own logarithm), so a run is bit-reproducible from the
//! seed on any IEEE-754 machine; the generator state is part of the plant state.

use super::bridge::DiodeBridge;
use super::motor::Plant;
use crate::numeric::check::{check, ParamError};
use crate::numeric::code::coded_enum;
use crate::numeric::math::fastmath;
use crate::numeric::math::frames::clarke;

coded_enum! {
    /// Which inverter model drives the plant.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum InverterModel {
        /// Phase voltages u_a..u_c given, held over a step (the PWM-period average).
        #[default]
        Averaged = 1,
        /// Duty cycles on a centre-aligned carrier, switch states integrated exactly.
        Switched = 2,
        /// The textbook average of a leg with blanking: the duty's mean voltage d·u_dc less
        /// sgn(i)·u_dc·t_d·f_pwm over the whole step, the sign that of the phase current at the
        /// step's start (for a step of one carrier period the period's mean current, to first
        /// order). No ripple, no edge: a second, independent model of the blanking error.
        Textbook = 3,
    }
}

/// Inverter data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InverterParams {
    pub model: InverterModel,
    /// DC-link voltage (V).
    pub u_dc: f64,
    /// Carrier frequency (Hz).
    pub f_pwm: f64,
    /// Blanking time after every gate edge (s).
    pub dead_time: f64,
    /// Forward drop of a conducting device (V).
    pub v_drop: f64,
}

impl Default for InverterParams {
    fn default() -> Self {
        Self {
            model: InverterModel::Averaged,
            u_dc: 300.0,
            f_pwm: 10e3,
            dead_time: 0.0,
            v_drop: 0.0,
        }
    }
}

impl InverterParams {
    /// Carrier period T = 1/f_pwm (s).
    pub fn period(&self) -> f64 {
        1.0 / self.f_pwm
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        check(
            "inverter.u_dc",
            self.u_dc,
            self.u_dc >= 0.0,
            "finite and >= 0 V",
        )?;
        check(
            "inverter.f_pwm",
            self.f_pwm,
            self.f_pwm >= 1.0 && self.f_pwm <= 1e7,
            "in [1, 1e7] Hz",
        )?;
        let half = 0.5 / self.f_pwm;
        check(
            "inverter.dead_time",
            self.dead_time,
            self.dead_time >= 0.0 && self.dead_time < half,
            format!(
                "finite, >= 0 and shorter than half the carrier period 1/(2 inverter.f_pwm) = {half:e} s"
            ),
        )?;
        check(
            "inverter.v_drop",
            self.v_drop,
            self.v_drop >= 0.0,
            "finite and >= 0 V",
        )?;
        Ok(())
    }
}

/// State of the switched inverter: where the carrier is and what the current period carries
/// over from the previous one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PwmState {
    /// Whole carrier periods completed since the start.
    pub periods: u64,
    /// Time into the current period (s), in [0, T).
    pub tau: f64,
    /// Duty cycles latched at the start of the current period, in [0, 1].
    pub duty: [f64; 3],
    /// Blanking carried into the current period from an edge near the end of the previous one:
    /// it lasts until τ = spill (s; 0 = none).
    pub spill: [f64; 3],
    /// Gate command of each leg at the end of the previous period (true = upper switch).
    pub gate_prev: [bool; 3],
}

impl Default for PwmState {
    fn default() -> Self {
        Self {
            periods: 0,
            tau: 0.0,
            duty: [0.5; 3],
            spill: [0.0; 3],
            gate_prev: [false; 3],
        }
    }
}

/// What a leg does during a sub-interval.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Leg {
    Low,
    High,
    /// Both switches off; the gate command is high (true) or low.
    Blank(bool),
}

/// Switch-level inverter model (used when the model is [`InverterModel::Switched`]).
#[derive(Clone, Debug)]
pub struct Inverter {
    params: InverterParams,
    state: PwmState,
    /// ∫ u_x0 dt over the last step (V·s), a diagnostic (not state).
    volt_seconds: [f64; 3],
}

/// Most breakpoints of one period: per leg the end of a carried blanking, the end of the
/// boundary edge's blanking, the two gate edges and the ends of their blanking (6), plus the
/// two ends of the integrated interval.
const MAX_BREAKS: usize = 20;

impl Inverter {
    pub fn new(params: InverterParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            params,
            state: PwmState::default(),
            volt_seconds: [0.0; 3],
        })
    }

    pub fn params(&self) -> &InverterParams {
        &self.params
    }

    /// Replace the parameters; the carrier position is kept. A change of f_pwm that leaves the
    /// carrier beyond the new period restarts the period.
    pub fn set_params(&mut self, params: InverterParams) -> Result<(), ParamError> {
        params.validate()?;
        self.params = params;
        if self.state.tau >= params.period() {
            self.state.tau = 0.0;
        }
        Ok(())
    }

    pub fn state(&self) -> &PwmState {
        &self.state
    }

    pub fn set_state(&mut self, s: PwmState) {
        self.state = s;
    }

    /// ∫ u_x0 dt (V·s) of the three leg voltages (to the negative rail) over the last step.
    pub fn volt_seconds(&self) -> [f64; 3] {
        self.volt_seconds
    }

    /// Integrate `plant` over `h` seconds with the duty cycles `duty` (latched at each period
    /// start) and the load torque `t_load` (N·m). Returns the true phase currents at the last
    /// period boundary passed (the sampling instant), if the step reached one.
    pub fn step(
        &mut self,
        plant: &mut Plant,
        duty: [f64; 3],
        t_load: f64,
        h: f64,
    ) -> Option<[f64; 3]> {
        self.run_carrier(plant, duty, h, |inv, plant, from, to| {
            inv.integrate(plant, t_load, from, to)
        })
    }

    /// As [`Inverter::step`] with the gates off: the carrier runs on (duty cycles latched,
    /// blanking and gate levels carried as with the gates on, samples at the period boundaries)
    /// while the diode bridge `bridge` carries the currents; the duty cycles switch nothing and
    /// the volt-seconds stay zero (the terminals of blocked legs float).
    pub fn step_gates_off(
        &mut self,
        plant: &mut Plant,
        bridge: &mut DiodeBridge,
        duty: [f64; 3],
        t_load: f64,
        h: f64,
    ) -> Option<[f64; 3]> {
        let (u_dc, v_drop) = (self.params.u_dc, self.params.v_drop);
        self.run_carrier(plant, duty, h, |_, plant, from, to| {
            bridge.step(plant, u_dc, v_drop, t_load, to - from)
        })
    }

    /// The carrier's bookkeeping over `h` seconds: `integrate(self, plant, from, to)` over each
    /// part [from, to] of a period the step covers.
    #[inline(always)]
    fn run_carrier(
        &mut self,
        plant: &mut Plant,
        duty: [f64; 3],
        h: f64,
        mut integrate: impl FnMut(&mut Self, &mut Plant, f64, f64),
    ) -> Option<[f64; 3]> {
        self.volt_seconds = [0.0; 3];
        if h.is_nan() || h <= 0.0 {
            return None;
        }
        let period = self.params.period();
        let tol = 1e-9 * period;
        let mut left = h;
        let mut sample = None;
        loop {
            if self.state.tau == 0.0 {
                self.state.duty = duty.map(|d| d.clamp(0.0, 1.0));
            }
            let to_end = period - self.state.tau;
            if left >= to_end - tol {
                integrate(self, plant, self.state.tau, period);
                left -= to_end;
                self.end_period();
                sample = Some(plant.i_abc());
                if left <= tol {
                    break;
                }
            } else {
                let tau = self.state.tau;
                integrate(self, plant, tau, tau + left);
                self.state.tau = tau + left;
                break;
            }
        }
        sample
    }

    /// Close the current period: the carried blanking and gate levels for the next one.
    fn end_period(&mut self) {
        let period = self.params.period();
        let td = self.params.dead_time;
        let s = &mut self.state;
        for x in 0..3 {
            let d = s.duty[x];
            s.spill[x] = if d > 0.0 && d < 1.0 && td > 0.0 {
                (0.5 * period * (1.0 + d) + td - period).max(0.0)
            } else {
                0.0
            };
            s.gate_prev[x] = d >= 1.0;
        }
        s.periods += 1;
        s.tau = 0.0;
    }

    /// Gate edges of leg `x` in the current period: (on, off) for 0 < d < 1.
    #[inline]
    fn edges(&self, x: usize) -> Option<(f64, f64)> {
        let d = self.state.duty[x];
        if d > 0.0 && d < 1.0 {
            let t = self.params.period();
            Some((0.5 * t * (1.0 - d), 0.5 * t * (1.0 + d)))
        } else {
            None
        }
    }

    /// Does the gate level change at the start of the current period?
    #[inline]
    fn edge_at_start(&self, x: usize) -> bool {
        self.state.gate_prev[x] != (self.state.duty[x] >= 1.0)
    }

    /// The state of leg `x` at τ (inside a sub-interval, never on a breakpoint).
    fn leg(&self, x: usize, tau: f64) -> Leg {
        let td = self.params.dead_time;
        let (gate, mut blank) = match self.edges(x) {
            Some((on, off)) => (
                tau >= on && tau < off,
                td > 0.0 && ((tau >= on && tau < on + td) || (tau >= off && tau < off + td)),
            ),
            None => (self.state.duty[x] >= 1.0, false),
        };
        blank |= tau < self.state.spill[x];
        blank |= td > 0.0 && tau < td && self.edge_at_start(x);
        match (blank, gate) {
            (true, g) => Leg::Blank(g),
            (false, true) => Leg::High,
            (false, false) => Leg::Low,
        }
    }

    /// Integrate over τ ∈ [from, to] of the current period, sub-interval by sub-interval.
    fn integrate(&mut self, plant: &mut Plant, t_load: f64, from: f64, to: f64) {
        let td = self.params.dead_time;
        let mut br = [0.0f64; MAX_BREAKS];
        let mut n = 0;
        let mut push = |b: f64| {
            if b > from && b < to {
                br[n] = b;
                n += 1;
            }
        };
        for x in 0..3 {
            if let Some((on, off)) = self.edges(x) {
                push(on);
                push(off);
                if td > 0.0 {
                    push(on + td);
                    push(off + td);
                }
            }
            push(self.state.spill[x]);
            if td > 0.0 && self.edge_at_start(x) {
                push(td);
            }
        }
        let inner = &mut br[..n];
        // insertion sort: at most 18 values
        for i in 1..inner.len() {
            let mut j = i;
            while j > 0 && inner[j - 1] > inner[j] {
                inner.swap(j - 1, j);
                j -= 1;
            }
        }
        let mut a = from;
        for b in br[..n].iter().copied().chain([to]) {
            if b > a {
                self.segment(plant, t_load, a, b);
                a = b;
            }
        }
    }

    /// One sub-interval [a, b] with fixed switch states.
    fn segment(&mut self, plant: &mut Plant, t_load: f64, a: f64, b: f64) {
        let mid = 0.5 * (a + b);
        let legs = [self.leg(0, mid), self.leg(1, mid), self.leg(2, mid)];
        let len = b - a;
        let p = self.params;
        let depends_on_current = p.v_drop > 0.0 || legs.iter().any(|l| matches!(l, Leg::Blank(_)));
        if !depends_on_current {
            let u = legs.map(|l| if l == Leg::High { p.u_dc } else { 0.0 });
            self.apply(plant, u, t_load, len);
            return;
        }
        let n = (len / plant.params().h_int).ceil().max(1.0);
        let dt = len / n;
        for _ in 0..n as u64 {
            let i = plant.i_abc();
            let mut u = [0.0; 3];
            for x in 0..3 {
                let sg = fastmath::sgn(i[x]);
                let level = match legs[x] {
                    Leg::High => true,
                    Leg::Low => false,
                    Leg::Blank(g) => {
                        if sg == 0.0 {
                            g
                        } else {
                            sg < 0.0
                        }
                    }
                };
                u[x] = if level { p.u_dc } else { 0.0 } - p.v_drop * sg;
            }
            self.apply(plant, u, t_load, dt);
        }
    }

    #[inline]
    fn apply(&mut self, plant: &mut Plant, u_x0: [f64; 3], t_load: f64, dt: f64) {
        for (vs, u) in self.volt_seconds.iter_mut().zip(u_x0) {
            *vs += u * dt;
        }
        // Clarke removes the common mode: the star-point voltages of an isolated star point.
        plant.step_ab(clarke(u_x0), t_load, dt);
    }
}

/// The blanking error of each leg as a fraction s_x ∈ [−1, 1] of u_dc·t_d/T (the leg loses
/// s_x·u_dc·t_d/T on average), for the duty cycles `duty` of a centre-aligned period T and the
/// phase currents `i` at its boundary (A).
///
/// The error of an edge follows the sign of the current at that edge: a rising edge loses t_d
/// for i > 0, a falling edge gains t_d for i < 0, so the period's error is
/// ½·[sgn(i(τ_r)) + sgn(i(τ_f))]. The current at the edges is the boundary sample plus the PWM
/// ripple, which is antisymmetric about the period's centre: i(τ_r,f) = i ∓ r_x, with (leg
/// voltages to the negative rail integrated over [0, τ_r = T(1 − d_x)/2], star point isolated)
///
/// ```text
/// r_x = (u_dc·T/(2·L_s))·[⅓·Σ_y max(0, d_y − d_x) + (d_x − d̄)·(1 − d_x)]
/// ```
///
/// `ripple_gain` = u_dc·T/(2·L_s). Where |i| < |r_x| the two edges cancel; with r_x = 0 this is
/// the textbook sgn(i). Each sign is softened linearly over ±`band`.
///
/// A model of the inverter, measured against the switched plant (tests/realistic_10k.rs,
/// `blanking_error_against_current`), not the drive's compensation: fed from the current
/// reference it matched the inverter better but made the closed loop worse (docs/observers.md).
#[inline]
pub fn blanking_fraction(duty: [f64; 3], i: [f64; 3], band: f64, ripple_gain: f64) -> [f64; 3] {
    let mean = (duty[0] + duty[1] + duty[2]) / 3.0;
    core::array::from_fn(|x| {
        let d = duty[x];
        let ahead = duty.iter().map(|&y| (y - d).max(0.0)).sum::<f64>();
        let r = ripple_gain * (ahead / 3.0 + (d - mean) * (1.0 - d));
        let s = |v: f64| (v / band).clamp(-1.0, 1.0);
        0.5 * (s(i[x] + r) + s(i[x] - r))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::control::observer::sgn;
    use crate::numeric::math::frames::{inv_clarke, AlphaBeta};
    use crate::numeric::plant::motor::tests::vf_command;
    use crate::numeric::plant::motor::PlantParams;
    use crate::numeric::plant::sensor::{Rng, Sensor, SensorParams};
    use crate::numeric::plant::InverterPlant;

    const T: f64 = 100e-6;

    fn switched(dead_time: f64, v_drop: f64) -> InverterParams {
        InverterParams {
            model: InverterModel::Switched,
            dead_time,
            v_drop,
            ..Default::default()
        }
    }

    /// Centred SVPWM of a star-voltage command, the controller's own: the duty cycles and the
    /// star voltages the averaged model gets.
    fn svpwm(u: AlphaBeta, u_dc: f64) -> ([f64; 3], [f64; 3]) {
        let (abc, duty) = crate::numeric::control::modulation::svpwm(u, u_dc);
        (duty, abc)
    }

    /// The ripple at each leg's rising edge against a numerical integral of its star voltage's
    /// deviation from the period mean (centre-aligned legs, isolated star point), and the
    /// fraction's limits: the textbook sgn(i) without ripple, zero inside the ripple.
    #[test]
    fn blanking_fraction_follows_the_ripple_at_the_edges() {
        let (u_dc, t, l) = (300.0, 1e-4, 1e-4);
        let gain = u_dc * t / (2.0 * l);
        for duty in [
            [0.5, 0.5, 0.5],
            [0.9, 0.3, 0.4],
            [0.55, 0.47, 0.48],
            [1.0, 0.0, 0.5],
        ] {
            let mean = duty.iter().sum::<f64>() / 3.0;
            let n = 200_000;
            for x in 0..3 {
                let tau_r = t * (1.0 - duty[x]) / 2.0;
                let mut r = 0.0;
                for j in 0..n {
                    let tau = (j as f64 + 0.5) * tau_r / n as f64;
                    let high = |y: usize| {
                        (tau >= t * (1.0 - duty[y]) / 2.0 && tau <= t * (1.0 + duty[y]) / 2.0) as u8
                            as f64
                    };
                    let u_xn = u_dc * (high(x) - (high(0) + high(1) + high(2)) / 3.0);
                    r += (u_xn - u_dc * (duty[x] - mean)) * tau_r / n as f64 / l;
                }
                // the fraction is zero exactly inside |i| < |r| (tiny band), full outside
                let f_in = blanking_fraction(duty, [0.0; 3], 1e-9, gain)[x];
                assert_eq!(f_in, 0.0);
                for sign in [-1.0, 1.0] {
                    let outside = [sign * (r.abs() * 1.001 + 1e-6); 3];
                    if r.abs() < 1e-6 {
                        continue; // no ripple at this leg's edge (duty 0 or 1)
                    }
                    let inside = [sign * r.abs() * 0.999; 3];
                    assert_eq!(
                        blanking_fraction(duty, outside, 1e-9, gain)[x],
                        sign,
                        "{duty:?} {x} r = {r}"
                    );
                    assert_eq!(
                        blanking_fraction(duty, inside, 1e-9, gain)[x],
                        0.0,
                        "{duty:?} {x} r = {r}"
                    );
                }
            }
            // no ripple: the textbook sign, softened over the band
            let f = blanking_fraction(duty, [2.0, -0.5, 0.0], 1.0, 0.0);
            assert_eq!(f, [1.0, -0.5, 0.0]);
        }
    }

    /// Defaults: the averaged inverter with ideal sensors is the bare plant, bit for bit.
    #[test]
    fn averaged_default_is_the_bare_plant_bit_for_bit() {
        let p = PlantParams::default();
        let mut bare = Plant::new(p).unwrap();
        let mut sys = InverterPlant::new(p, Default::default(), Default::default()).unwrap();
        for k in 0..2000 {
            let (u, tl) = vf_command((k / 100) as f64 * T, p.psi_f);
            let u_abc = inv_clarke(u);
            bare.step(u_abc, tl, 1e-6);
            sys.step(u_abc, [0.9, 0.1, 0.3], tl, 1e-6);
            assert_eq!(sys.plant.state(), bare.state());
            assert_eq!(sys.plant.memo(), bare.memo());
            let (a, b) = (sys.i_meas(), bare.i_abc());
            assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }

    /// (max |Δi| A, max |Δω_m| rad/s, ripple p-p A, peak speed rad/s) of the switched against the
    /// averaged inverter on the V/f run at carrier frequency `f` (steps of one period).
    fn agreement(f: f64) -> (f64, f64, f64, f64) {
        let p = PlantParams::default();
        let inv = InverterParams {
            f_pwm: f,
            ..switched(0.0, 0.0)
        };
        let t = inv.period();
        let mut avg = InverterPlant::new(p, Default::default(), Default::default()).unwrap();
        let mut sw = InverterPlant::new(p, inv, Default::default()).unwrap();
        let (mut di, mut dw, mut wmax) = (0.0f64, 0.0f64, 0.0f64);
        let n = (0.08 / t).round() as usize;
        for k in 0..n {
            let (u, tl) = vf_command(k as f64 * t, p.psi_f);
            let (duty, u_abc) = svpwm(u, inv.u_dc);
            avg.step(u_abc, duty, tl, t);
            sw.step(u_abc, duty, tl, t);
            let (a, b) = (avg.i_meas(), sw.i_meas());
            for x in 0..3 {
                di = di.max((a[x] - b[x]).abs());
            }
            let (wa, ws) = (avg.plant.state().omega_m, sw.plant.state().omega_m);
            dw = dw.max((wa - ws).abs());
            wmax = wmax.max(wa.abs());
        }
        // the ripple over one period at the end, from steps of T/200
        let (u, tl) = vf_command(n as f64 * t, p.psi_f);
        let (duty, u_abc) = svpwm(u, inv.u_dc);
        let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
        for _ in 0..200 {
            sw.step(u_abc, duty, tl, t / 200.0);
            let i = sw.i_true();
            for x in 0..3 {
                lo[x] = lo[x].min(i[x]);
                hi[x] = hi[x].max(i[x]);
            }
        }
        let ripple = (0..3).map(|x| hi[x] - lo[x]).fold(0.0, f64::max);
        (di, dw, ripple, wmax)
    }

    /// The switched inverter against the averaged one with the same commands (centred SVPWM
    /// duty cycles for the switched, their star voltages for the averaged model): the V/f start
    /// with load steps (130 A peak), 80 ms in steps of one carrier period, 1 µs sub-steps. The
    /// switched currents sampled at the period boundaries (the middle of the zero vector) and
    /// the speed follow the averaged model; what is left is the ripple's own effect (the
    /// current's mean over a period is not exactly the boundary sample once R_s and the turning
    /// back-EMF act on the ripple, and the torque ripple's mean moves the open-loop V/f rotor).
    /// Asserted at 10 kHz: currents within 2 % of the ripple's peak-to-peak amplitude, speed
    /// within 0.3 % of the peak speed; and at 20 kHz (half the ripple) both differences at
    /// least 3.5× smaller: they vanish as the square of the period, so they are the ripple's
    /// physics, not an averaging error of the switched model. Measured (`cargo test --release
    /// --lib inverter -- --nocapture`): 10 kHz 0.19 A (0.84 % of the 22.8 A ripple), 0.090 rad/s
    /// (0.12 % of 75 rad/s); 20 kHz 0.048 A, 0.022 rad/s: ratio 4.00 for both.
    #[test]
    fn switched_agrees_with_averaged_in_the_period_average() {
        let (di, dw, ripple, wmax) = agreement(10e3);
        let (di2, dw2, ripple2, _) = agreement(20e3);
        eprintln!(
            "switched vs averaged, V/f 80 ms, 10 kHz: max |di| {di:.3e} A (ripple p-p {ripple:.2} A, ratio {:.2e}), max |domega| {dw:.3e} rad/s (peak {wmax:.1} rad/s, ratio {:.2e})",
            di / ripple,
            dw / wmax
        );
        eprintln!(
            "20 kHz: max |di| {di2:.3e} A (ripple p-p {ripple2:.2} A), max |domega| {dw2:.3e} rad/s; ratios 10k/20k: current {:.2}, speed {:.2}",
            di / di2,
            dw / dw2
        );
        assert!(wmax > 70.0, "the run must accelerate the rotor");
        assert!(ripple > 1.0, "the switched run must ripple: {ripple}");
        assert!(
            di < 0.02 * ripple,
            "currents: {di:e} A vs ripple {ripple} A"
        );
        assert!(dw < 3e-3 * wmax, "speed: {dw:e} rad/s");
        assert!(di2 < di / 3.5 && dw2 < dw / 3.5, "{di2:e} {dw2:e}");
    }

    /// The default motor with a locked rotor (no back-EMF): DC phase currents of fixed sign.
    fn locked() -> PlantParams {
        PlantParams {
            j: 1e12,
            ..Default::default()
        }
    }

    /// Run `periods` carrier periods with constant duty cycles (steps of one period).
    fn run_dc(inv: InverterParams, duty: [f64; 3], periods: usize) -> InverterPlant {
        let mut sys = InverterPlant::new(locked(), inv, Default::default()).unwrap();
        for _ in 0..periods {
            sys.step([0.0; 3], duty, 0.0, inv.period());
        }
        sys
    }

    /// The blanking time's error: per period the mean leg voltage is the commanded d·u_dc
    /// minus sgn(i)·u_dc·t_d·f_pwm (1 µs at 10 kHz on 300 V: 3 V), exactly, for both current
    /// signs; the device drop subtracts v_drop·sgn(i) on top. Locked rotor in the DC steady
    /// state (20 ms ≫ L_s/R_s = 0.49 ms), currents ≈ ±70 A, far from zero through the ripple.
    /// Also the effect on the currents: the steady sampled currents move by the star-point
    /// voltage error over R_s (the textbook figure −(4/3)·3 V/0.205 Ω = −19.5 A on phase a),
    /// within 1 %.
    #[test]
    fn dead_time_error_has_the_sign_of_the_current_and_the_textbook_size() {
        let td = 1e-6;
        for duty in [
            [0.55, 0.475, 0.475],
            [0.45, 0.525, 0.525],
            [0.47, 0.58, 0.45],
        ] {
            for v_drop in [0.0, 2.0] {
                let inv = switched(td, v_drop);
                let mut sys = run_dc(inv, duty, 200);
                let i = sys.i_true();
                assert!(i.iter().all(|x| x.abs() > 20.0), "{i:?}");
                sys.step([0.0; 3], duty, 0.0, T);
                let vs = sys.inverter.volt_seconds();
                let i = sys.i_true();
                let textbook = inv.u_dc * td / T; // 3 V
                for x in 0..3 {
                    let err = vs[x] / T - duty[x] * inv.u_dc;
                    let want = -sgn(i[x]) * (textbook + v_drop);
                    assert!(
                        (err - want).abs() < 1e-9 * inv.u_dc,
                        "duty {duty:?}, leg {x}: mean error {err} V, want {want} V (i = {})",
                        i[x]
                    );
                }
                // the current shift against the same run without blanking and drop
                let ideal = run_dc(switched(0.0, 0.0), duty, 201);
                let e0: [f64; 3] = std::array::from_fn(|x| -sgn(i[x]) * (textbook + v_drop));
                let mean = (e0[0] + e0[1] + e0[2]) / 3.0;
                for (x, e) in e0.iter().enumerate() {
                    let want = (e - mean) / locked().r_s;
                    let got = sys.i_meas()[x] - ideal.i_meas()[x];
                    assert!(
                        (got - want).abs() < 0.01 * want.abs(),
                        "duty {duty:?}, v_drop {v_drop}, phase {x}: current shift {got} A, want {want} A"
                    );
                }
            }
        }
    }

    /// Duty cycles near and at the rails: a blanking interval after the falling edge of a
    /// 99.5 % pulse runs on into the next period (still one t_d per edge: the mean error stays
    /// −sgn(i)·u_dc·t_d·f_pwm); a leg at duty 1 (or 0) has no edge and no error.
    #[test]
    fn blanking_near_the_rails_and_at_them() {
        let td = 1e-6;
        let inv = switched(td, 0.0);
        let textbook = inv.u_dc * td / T;
        for (duty, err_a) in [
            ([0.995, 0.95, 0.95], Some(-textbook)),
            ([1.0, 0.95, 0.95], None),
            ([0.005, 0.05, 0.05], Some(textbook)),
            ([0.0, 0.05, 0.05], None),
        ] {
            let mut sys = run_dc(inv, duty, 200);
            if err_a.is_some() {
                assert!(sys.inverter.state().spill[0] > 0.0 || duty[0] < 0.5);
            }
            sys.step([0.0; 3], duty, 0.0, T);
            let vs = sys.inverter.volt_seconds();
            let i = sys.i_true();
            let got = vs[0] / T - duty[0] * inv.u_dc;
            let want = err_a.unwrap_or(0.0);
            assert!(
                (got - want).abs() < 1e-9 * inv.u_dc,
                "{duty:?}: {got} vs {want}"
            );
            for x in 1..3 {
                let got = vs[x] / T - duty[x] * inv.u_dc;
                let want = -sgn(i[x]) * textbook;
                assert!(
                    (got - want).abs() < 1e-9 * inv.u_dc,
                    "{duty:?} leg {x}: {got} vs {want}"
                );
            }
        }
    }

    /// Steps that are not one period: two periods per step, and a period in seven steps, give
    /// the same boundary states (to rounding: the step ends split sub-intervals, which the
    /// exact integration does not notice at a locked rotor), and
    /// a step that does not reach a boundary keeps the last sample. Duty cycles set in the
    /// middle of a period act from the next period start.
    #[test]
    fn steps_other_than_one_period() {
        let inv = switched(1e-6, 1.0);
        let duty = [0.55, 0.475, 0.475];
        let by_period = run_dc(inv, duty, 20);
        let mut by_two = InverterPlant::new(locked(), inv, Default::default()).unwrap();
        for _ in 0..10 {
            by_two.step([0.0; 3], duty, 0.0, 2.0 * T);
        }
        let mut by_seventh = InverterPlant::new(locked(), inv, Default::default()).unwrap();
        for k in 0..140 {
            let held = by_seventh.i_meas();
            by_seventh.step([0.0; 3], duty, 0.0, T / 7.0);
            if k % 7 != 6 {
                assert_eq!(by_seventh.i_meas(), held, "no boundary: the sample is held");
            }
        }
        for other in [&by_two, &by_seventh] {
            assert_eq!(other.inverter.state().periods, 20);
            assert_eq!(other.inverter.state().tau, 0.0);
            let d = (other.plant.state().i_ab - by_period.plant.state().i_ab).norm();
            assert!(d < 1e-9, "{d:e} A");
        }
        // a duty change half-way through a period acts from the next period
        let mut late = run_dc(inv, duty, 10);
        let mut on_time = late.clone();
        late.step([0.0; 3], duty, 0.0, 0.5 * T);
        late.step([0.0; 3], [0.6, 0.4, 0.5], 0.0, 0.5 * T);
        on_time.step([0.0; 3], duty, 0.0, T);
        let d = (late.plant.state().i_ab - on_time.plant.state().i_ab).norm();
        assert!(d < 1e-9, "{d:e}");
        late.step([0.0; 3], [0.6, 0.4, 0.5], 0.0, T);
        on_time.step([0.0; 3], [0.6, 0.4, 0.5], 0.0, T);
        let d = (late.plant.state().i_ab - on_time.plant.state().i_ab).norm();
        assert!(d < 1e-9, "{d:e}");
        // a master that adds up float step sizes stays on the period grid
        let mut sys = InverterPlant::new(locked(), inv, Default::default()).unwrap();
        for _ in 0..1000 {
            sys.step([0.0; 3], duty, 0.0, T * (1.0 + 1e-12));
        }
        assert_eq!(sys.inverter.state().periods, 1000);
        assert_eq!(sys.inverter.state().tau, 0.0);
    }

    /// Noise, offset and quantisation of the sensors, statistically: 40 000 samples of three
    /// phases. Mean error = offset (within 5 standard errors), rms about it = noise_rms
    /// (within 3 %, the estimate's spread is 0.35 %), phases uncorrelated (|ρ| < 0.03), 68.3 %
    /// within one σ (± 1 %); quantised samples are multiples of lsb within lsb/2 of
    /// true + offset without noise, and with noise the rms error is √(σ² + lsb²/12).
    #[test]
    fn sensor_noise_offset_and_quantisation() {
        let n = 40_000;
        let i_true = [12.3, -4.56, -7.74];
        let stats = |p: SensorParams| {
            let mut s = Sensor::new(p).unwrap();
            let (mut sum, mut sq, mut inside, mut cross) = ([0.0; 3], [0.0; 3], 0usize, 0.0);
            for _ in 0..n {
                let m = s.measure(i_true);
                let e: [f64; 3] = std::array::from_fn(|x| m[x] - i_true[x] - p.offset);
                for x in 0..3 {
                    sum[x] += e[x];
                    sq[x] += e[x] * e[x];
                    if p.noise_rms > 0.0 && e[x].abs() < p.noise_rms {
                        inside += 1;
                    }
                    if p.lsb > 0.0 {
                        let k = m[x] / p.lsb;
                        assert!(
                            (k - k.round()).abs() < 1e-9,
                            "{} is no multiple of {}",
                            m[x],
                            p.lsb
                        );
                    }
                }
                cross += e[0] * e[1];
            }
            let nf = n as f64;
            let mean = sum.map(|v| v / nf);
            let rms = sq.map(|v| (v / nf).sqrt());
            let rho = cross / nf / (rms[0] * rms[1]);
            (mean, rms, rho, inside as f64 / (3.0 * nf))
        };
        let sigma = 0.1;
        let (mean, rms, rho, inside) = stats(SensorParams {
            noise_rms: sigma,
            offset: 0.25,
            seed: 7,
            ..Default::default()
        });
        eprintln!("noise 0.1 A, offset 0.25 A: mean error {mean:?}, rms {rms:?}, rho {rho:.4}, within 1 sigma {inside:.4}");
        for x in 0..3 {
            assert!(
                mean[x].abs() < 5.0 * sigma / (n as f64).sqrt(),
                "mean {mean:?}"
            );
            assert!((rms[x] / sigma - 1.0).abs() < 0.03, "rms {rms:?}");
        }
        assert!(rho.abs() < 0.03, "correlation {rho}");
        assert!((inside - 0.6827).abs() < 0.01, "{inside}");
        // quantisation alone: deterministic rounding
        let lsb = 0.1;
        let mut s = Sensor::new(SensorParams {
            lsb,
            offset: 0.01,
            ..Default::default()
        })
        .unwrap();
        let m = s.measure(i_true);
        for x in 0..3 {
            assert!(
                (m[x] - (i_true[x] + 0.01)).abs() <= 0.5 * lsb + 1e-12,
                "{m:?}"
            );
        }
        assert_eq!(m, s.measure(i_true), "no noise: the same sample");
        // noise and quantisation: rms √(σ² + lsb²/12)
        let (_, rms, _, _) = stats(SensorParams {
            noise_rms: sigma,
            lsb,
            seed: 8,
            ..Default::default()
        });
        let want = (sigma * sigma + lsb * lsb / 12.0).sqrt();
        for r in rms {
            assert!((r / want - 1.0).abs() < 0.03, "{rms:?} vs {want}");
        }
        // an lsb too small to divide by quantises nothing (and stays finite)
        let mut s = Sensor::new(SensorParams {
            lsb: 5e-324,
            ..Default::default()
        })
        .unwrap();
        assert_eq!(s.measure(i_true), i_true);
    }

    /// The same seed gives the same run bit for bit (switched inverter, blanking, noise and
    /// quantisation), another seed another run; the generator is the published xoshiro256++
    /// (first outputs for the splitmix64-expanded seed 0 checked against the reference
    /// algorithm written out here independently).
    #[test]
    fn seeded_runs_are_bit_reproducible() {
        let sensor = |seed| SensorParams {
            noise_rms: 0.1,
            lsb: 0.05,
            offset: 0.02,
            seed,
            ..Default::default()
        };
        let run = |seed| {
            let p = PlantParams::default();
            let inv = switched(1e-6, 0.7);
            let mut sys = InverterPlant::new(p, inv, sensor(seed)).unwrap();
            let mut out = Vec::new();
            for k in 0..300 {
                let (u, tl) = vf_command(k as f64 * T, p.psi_f);
                let (duty, _) = svpwm(u, inv.u_dc);
                sys.step([0.0; 3], duty, tl, T);
                out.extend(sys.i_meas().map(f64::to_bits));
                out.push(sys.plant.state().omega_m.to_bits());
            }
            out
        };
        let a = run(1);
        assert_eq!(a, run(1));
        assert_ne!(a, run(2));
        // xoshiro256++ reference: state from splitmix64(0)
        let mut x: u64 = 0;
        let mut sm = || {
            x = x.wrapping_add(0x9e3779b97f4a7c15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
            z ^ (z >> 31)
        };
        let s0 = [sm(), sm(), sm(), sm()];
        // splitmix64 from 0: the published first output
        assert_eq!(s0[0], 0xe220a8397b1dcdaf);
        let mut r = Rng::seeded(0);
        assert_eq!(r.s, s0);
        let mut s = s0;
        for _ in 0..10 {
            let want = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
            let t = s[1] << 17;
            s[2] ^= s[0];
            s[3] ^= s[1];
            s[1] ^= s[2];
            s[0] ^= s[3];
            s[2] ^= t;
            s[3] = s[3].rotate_left(45);
            assert_eq!(r.next_u64(), want);
        }
    }

    /// Bad parameters are refused naming the variable, its value and the limit.
    #[test]
    fn bad_parameters_are_refused_with_the_limit() {
        let bad_inv = [
            (
                InverterParams {
                    dead_time: -1e-9,
                    ..Default::default()
                },
                "inverter.dead_time",
            ),
            (
                InverterParams {
                    dead_time: 50e-6,
                    ..Default::default()
                },
                "inverter.dead_time",
            ),
            (
                InverterParams {
                    dead_time: f64::NAN,
                    ..Default::default()
                },
                "inverter.dead_time",
            ),
            (
                InverterParams {
                    f_pwm: 0.0,
                    ..Default::default()
                },
                "inverter.f_pwm",
            ),
            (
                InverterParams {
                    f_pwm: -1e4,
                    ..Default::default()
                },
                "inverter.f_pwm",
            ),
            (
                InverterParams {
                    f_pwm: f64::NAN,
                    ..Default::default()
                },
                "inverter.f_pwm",
            ),
            (
                InverterParams {
                    u_dc: -1.0,
                    ..Default::default()
                },
                "inverter.u_dc",
            ),
            (
                InverterParams {
                    v_drop: f64::INFINITY,
                    ..Default::default()
                },
                "inverter.v_drop",
            ),
        ];
        for (p, name) in bad_inv {
            let e = Inverter::new(p).unwrap_err();
            assert_eq!(e.name, name);
            eprintln!("{e}");
        }
        let e = InverterParams {
            dead_time: 50e-6,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("inverter.dead_time = 0.00005") && msg.contains("5e-5 s"),
            "{msg}"
        );
        assert!(InverterParams {
            dead_time: 49.9e-6,
            ..Default::default()
        }
        .validate()
        .is_ok());
        for (p, name) in [
            (
                SensorParams {
                    lsb: -0.1,
                    ..Default::default()
                },
                "sensor.lsb",
            ),
            (
                SensorParams {
                    lsb: f64::NAN,
                    ..Default::default()
                },
                "sensor.lsb",
            ),
            (
                SensorParams {
                    noise_rms: -1.0,
                    ..Default::default()
                },
                "sensor.noise_rms",
            ),
            (
                SensorParams {
                    offset: f64::NAN,
                    ..Default::default()
                },
                "sensor.offset",
            ),
        ] {
            let e = Sensor::new(p).unwrap_err();
            assert_eq!(e.name, name);
            eprintln!("{e}");
        }
    }

    /// Cost of a 100 µs step (one carrier period) at 1000 r/min, the digital-10k plant (10 µs
    /// sub-steps): averaged, switched, switched with 1 µs blanking, 1 V drop and sensor noise.
    /// `cargo test --release --lib inverter_cost -- --ignored --nocapture` (timings, not asserted).
    #[test]
    #[ignore]
    fn inverter_cost() {
        let p = PlantParams {
            h_int: 10e-6,
            omega0: 104.72,
            j: 1e12,
            ..Default::default()
        };
        let noisy = SensorParams {
            noise_rms: 0.1,
            lsb: 0.1,
            seed: 1,
            ..Default::default()
        };
        for (name, inv, sensor) in [
            (
                "averaged",
                InverterParams::default(),
                SensorParams::default(),
            ),
            ("switched", switched(0.0, 0.0), SensorParams::default()),
            (
                "switched, 1 us blanking, 1 V drop, noise",
                switched(1e-6, 1.0),
                noisy,
            ),
        ] {
            let mut sys = InverterPlant::new(p, inv, sensor).unwrap();
            let we = 4.0 * p.omega0;
            let n = 200_000;
            let cmds: Vec<_> = (0..1000)
                .map(|k| {
                    let th = we * k as f64 * T + 1.6;
                    let u = AlphaBeta::new(th.cos(), th.sin()) * (p.psi_f * we);
                    svpwm(u, 300.0)
                })
                .collect();
            let t0 = std::time::Instant::now();
            for k in 0..n {
                let (duty, u_abc) = cmds[k % 1000];
                sys.step(u_abc, duty, 0.0, T);
            }
            let dt = t0.elapsed().as_secs_f64() / n as f64;
            eprintln!("{name}: {:.0} ns per 100 us step", dt * 1e9);
            assert!(sys.plant.state().i_ab.is_finite());
        }
    }

    /// The switched inverter (no blanking, no drop) with L_q = 2 L_d, a free rotor spun up
    /// from 50 rad/s by a rotating duty pattern: the currents at every period boundary against
    /// the rotor-frame RK4 reference of the salient tests, fed the exact leg voltages of the
    /// centre-aligned carrier (each leg high for τ ∈ [T(1 − d)/2, T(1 + d)/2], the intervals
    /// between edges integrated with 200 steps each): within 10⁻⁶ A and 10⁻⁶ rad/s over 200
    /// periods, at the default 1 µs sub-step.
    #[test]
    fn switched_with_a_salient_rotor_matches_the_reference() {
        use crate::numeric::plant::salient::tests::{i_ab, reference_step};
        let p = PlantParams {
            l_d: 0.1e-3,
            l_q: 0.2e-3,
            omega0: 50.0,
            ..Default::default()
        };
        let inv = InverterParams {
            model: InverterModel::Switched,
            ..Default::default()
        };
        let mut sys = InverterPlant::new(p, inv, Default::default()).unwrap();
        let t_p = inv.period();
        let mut r = [0.0, 0.0, p.theta0, p.omega0];
        let (mut di, mut dw, mut imax) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..200 {
            let th = 0.3 + 200.0 * k as f64 * t_p + 1.6;
            let duty = [0.0, 1.0, 2.0]
                .map(|x| 0.5 + 0.3 * (th - x * 2.0 * std::f64::consts::FRAC_PI_3).cos());
            sys.step([0.0; 3], duty, 0.0, t_p);
            let mut edges: Vec<f64> = duty
                .iter()
                .flat_map(|d| [t_p * (1.0 - d) / 2.0, t_p * (1.0 + d) / 2.0])
                .chain([0.0, t_p])
                .collect();
            edges.sort_by(f64::total_cmp);
            for w in edges.windows(2) {
                if w[1] <= w[0] {
                    continue;
                }
                let mid = 0.5 * (w[0] + w[1]);
                let legs = duty.map(|d| {
                    if (t_p * (1.0 - d) / 2.0..=t_p * (1.0 + d) / 2.0).contains(&mid) {
                        inv.u_dc
                    } else {
                        0.0
                    }
                });
                reference_step(&p, &mut r, clarke(legs), 0.0, w[1] - w[0], 200);
            }
            let s = sys.plant.state();
            di = di.max((s.i_ab - i_ab(&r)).norm());
            dw = dw.max((s.omega_m - r[3]).abs());
            imax = imax.max(s.i_ab.norm());
        }
        eprintln!("salient switched: |di| {di:.2e} A (peak {imax:.1} A), |domega| {dw:.2e} rad/s");
        assert!(imax > 5.0, "a weak test: {imax} A");
        assert!(di < 1e-6 && dw < 1e-6, "{di:e} A, {dw:e} rad/s");
    }
}
