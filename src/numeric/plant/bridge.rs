//! The inverter with its gates off: all six switches open, the phase currents flow only through
//! the free-wheeling diodes into the DC link (docs/plant.md, "Gates off: the diode bridge").
//!
//! Each leg x is in one of three states ([`Diode`]):
//!
//! ```text
//! lower diode conducting   i_x > 0   u_x0 = −v_drop
//! upper diode conducting   i_x < 0   u_x0 = u_dc + v_drop
//! blocked                  i_x = 0   −v_drop ≤ u_x0 ≤ u_dc + v_drop, whatever keeps di_x/dt = 0
//! ```
//!
//! (u_x0: leg terminal to the negative rail; i_x positive out of the leg into the motor; the star
//! point is isolated, Σ i_x = 0, so either every leg is blocked or at most one is.) The stator
//! equation is affine in the applied α-β voltage at a given state, di/dt = a(s) + M(s) u_αβ, and
//! the blocked voltages come from the motor model itself ([`Plant::current_derivative`]), not
//! from one scalar inductance:
//!
//! * one leg x blocked, the other two at their diode levels: di_x/dt is affine in u_x0; two
//!   evaluations (u_x0 = 0 and u_x0 = U_s) give its slope and the u_x0 with di_x/dt = 0;
//! * all three blocked (i = 0): three evaluations give a and M, u* = −M⁻¹ a is the α-β voltage
//!   that keeps the current at zero (the back-EMF), and the legs stay blocked while the spread
//!   of its three phase values max − min (the largest line-to-line back-EMF) stays within
//!   u_dc + 2 v_drop.
//!
//! Between events the plant is integrated with its own method (sub-steps no longer than its
//! h_int): with the diode levels held where no leg is blocked; with one leg blocked, its voltage
//! is the trapezoidal mean of the blocking voltage at the start and the end of the sub-step
//! (a first pass gives the end), and the blocked current is put back to zero after the sub-step
//! (the other two phases share the residual equally, Σ i = 0); all blocked, the rotor coasts
//! exactly ([`Plant::step_open_circuit`]), over the whole step at once when the back-EMF's
//! line-to-line amplitude stays inside the band at both ends of it. The events are located inside a sub-step by the
//! Illinois method on the sub-step's own integration, to 10⁻⁹ of the sub-step in time:
//!
//! * a conducting leg's current reaches zero: it is set to zero and the leg blocks (or, if its
//!   blocking voltage lies outside the band, conducts through the other diode at once);
//! * a blocked leg's voltage leaves the band: it conducts through the diode of that side;
//! * all blocked, the line-to-line back-EMF exceeds u_dc + 2 v_drop: the highest phase conducts
//!   through its upper diode, the lowest through its lower one.

use super::motor::Plant;
use crate::numeric::math::frames::{clarke, inv_clarke, AlphaBeta};

/// What a leg conducts with its switches open.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Diode {
    /// No current (i_x = 0); the terminal voltage floats inside the band.
    Blocked,
    /// The lower diode: i_x > 0, u_x0 = −v_drop.
    Lower,
    /// The upper diode: i_x < 0, u_x0 = u_dc + v_drop.
    Upper,
}

/// The DC rails as the legs see them through a conducting diode (V).
#[derive(Clone, Copy, Debug)]
struct Band {
    /// −v_drop.
    lo: f64,
    /// u_dc + v_drop.
    hi: f64,
}

impl Band {
    fn level(&self, d: Diode) -> f64 {
        match d {
            Diode::Lower => self.lo,
            Diode::Upper => self.hi,
            Diode::Blocked => 0.0,
        }
    }

    /// A voltage scale for the trial evaluations (V).
    fn scale(&self) -> f64 {
        (self.hi - self.lo).max(1.0)
    }
}

/// Most events handled inside one sub-step (more only when a current chatters about zero, which
/// the located events do not produce; the rest of such a sub-step is integrated as it is).
const MAX_EVENTS: usize = 12;

/// Relative time tolerance of a located event (of the sub-step's length).
const EVENT_TOL: f64 = 1e-9;

/// The state of the diode bridge: which diode each leg conducts through, or unresolved (the
/// gates are on, or have just gone off and the next step resolves it from the currents).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DiodeBridge {
    diodes: Option<[Diode; 3]>,
}

impl DiodeBridge {
    /// The diodes now (None: not resolved yet).
    pub fn diodes(&self) -> Option<[Diode; 3]> {
        self.diodes
    }

    /// Forget the diodes: the next gates-off step resolves them from the currents.
    pub fn reset(&mut self) {
        self.diodes = None;
    }

    /// The state as a number for serialised states: 0 unresolved, else 1 + Σ_x c_x 3^x with
    /// c = 0 blocked, 1 lower, 2 upper.
    pub fn code(&self) -> u32 {
        match self.diodes {
            None => 0,
            Some(d) => {
                1 + d.iter().rev().fold(0, |acc, x| {
                    3 * acc
                        + match x {
                            Diode::Blocked => 0,
                            Diode::Lower => 1,
                            Diode::Upper => 2,
                        }
                })
            }
        }
    }

    /// The state of [`DiodeBridge::code`] (None for a number that is none).
    pub fn from_code(c: u32) -> Option<Self> {
        if c == 0 {
            return Some(Self { diodes: None });
        }
        if c > 27 {
            return None;
        }
        let mut k = c - 1;
        let d = core::array::from_fn(|_| {
            let x = match k % 3 {
                0 => Diode::Blocked,
                1 => Diode::Lower,
                _ => Diode::Upper,
            };
            k /= 3;
            x
        });
        Some(Self { diodes: Some(d) })
    }

    /// Integrate `plant` over `h` seconds with the gates off, on a DC link of `u_dc` (V) with
    /// the diode drop `v_drop` (V), the load torque `t_load` (N·m): sub-steps of at most the
    /// plant's h_int, the diode commutations located inside them.
    pub fn step(&mut self, plant: &mut Plant, u_dc: f64, v_drop: f64, t_load: f64, h: f64) {
        if h.is_nan() || h <= 0.0 {
            return;
        }
        let band = Band {
            lo: -v_drop,
            hi: u_dc + v_drop,
        };
        if self.diodes.is_none() {
            self.diodes = Some(resolve(plant, band));
        }
        if self.diodes == Some([Diode::Blocked; 3]) && coast_whole_step(plant, band, t_load, h) {
            return;
        }
        let h_int = plant.params().h_int;
        let (n, dt) = if h <= h_int {
            (1, h)
        } else {
            let n = (h / h_int).ceil().max(1.0);
            (n as u64, h / n)
        };
        for _ in 0..n {
            self.substep(plant, band, t_load, dt);
        }
    }

    /// One sub-step of `len` seconds with its events.
    fn substep(&mut self, plant: &mut Plant, band: Band, t_load: f64, len: f64) {
        let mut rem = len;
        let tol = EVENT_TOL * len;
        for _ in 0..MAX_EVENTS {
            let d = self.diodes.expect("resolved");
            let mut trial = plant.clone();
            advance(&mut trial, d, band, t_load, rem);
            let m = margins(&trial, d, band);
            if m.iter().all(|&x| x >= 0.0) {
                *plant = trial;
                return;
            }
            // the earliest event among the violated margins
            let mut t_ev = rem;
            let mut which = 0;
            for (x, &mx) in m.iter().enumerate() {
                if mx < 0.0 {
                    let t = locate(plant, d, band, t_load, x, rem, mx, tol);
                    if t < t_ev {
                        t_ev = t;
                        which = x;
                    }
                }
            }
            advance(plant, d, band, t_load, t_ev);
            rem -= t_ev;
            self.diodes = Some(transition(plant, d, band, which));
            if rem <= 0.0 {
                return;
            }
        }
        advance(plant, self.diodes.expect("resolved"), band, t_load, rem);
    }
}

/// Integrate `t` seconds with the diodes `d` held.
fn advance(plant: &mut Plant, d: [Diode; 3], band: Band, t_load: f64, t: f64) {
    if t <= 0.0 {
        return;
    }
    let blocked = d.iter().filter(|&&x| x == Diode::Blocked).count();
    let mut u = d.map(|x| band.level(x));
    match blocked {
        0 => plant.step_ab(clarke(u), t_load, t),
        1 => {
            let x = d.iter().position(|&v| v == Diode::Blocked).expect("one");
            let start = plant.clone();
            let u0 = blocking_voltage(plant, u, x, band);
            u[x] = u0;
            plant.step_ab(clarke(u), t_load, t);
            let u1 = blocking_voltage(plant, u, x, band);
            *plant = start;
            u[x] = 0.5 * (u0 + u1);
            plant.step_ab(clarke(u), t_load, t);
            zero_phase(plant, x);
        }
        _ => plant.step_open_circuit(t_load, t),
    }
}

/// The terminal voltage u_x0 (V) that holds di_x/dt = 0 with the other legs at `u` (V, to the
/// negative rail): di_x/dt is affine in u_x0 (slope e_x·M·Clarke(e_x) > 0 for a positive-definite
/// inverse inductance M), evaluated at u_x0 = 0 and u_x0 = U_s.
fn blocking_voltage(plant: &Plant, mut u: [f64; 3], x: usize, band: Band) -> f64 {
    let s = band.scale();
    u[x] = 0.0;
    let g0 = inv_clarke(plant.current_derivative(clarke(u)))[x];
    u[x] = s;
    let g1 = inv_clarke(plant.current_derivative(clarke(u)))[x];
    let slope = (g1 - g0) / s; // (A/s)/V
    if slope > 0.0 {
        -g0 / slope
    } else {
        0.5 * (band.lo + band.hi)
    }
}

/// The phase voltages to the star point (V) that hold di/dt = 0 (at zero current: the
/// back-EMF): u* = −M⁻¹ a from three evaluations of the stator equation.
fn holding_voltages(plant: &Plant, band: Band) -> [f64; 3] {
    inv_clarke(holding_ab(plant, band))
}

/// [`holding_voltages`] in α-β (V).
fn holding_ab(plant: &Plant, band: Band) -> AlphaBeta {
    let s = band.scale();
    let f0 = plant.current_derivative(AlphaBeta::ZERO);
    let fa = plant.current_derivative(AlphaBeta::new(s, 0.0));
    let fb = plant.current_derivative(AlphaBeta::new(0.0, s));
    let (m11, m21) = ((fa.alpha - f0.alpha) / s, (fa.beta - f0.beta) / s);
    let (m12, m22) = ((fb.alpha - f0.alpha) / s, (fb.beta - f0.beta) / s);
    let det = m11 * m22 - m12 * m21;
    if det == 0.0 || !det.is_finite() {
        return AlphaBeta::ZERO;
    }
    let ua = (-f0.alpha * m22 + f0.beta * m12) / det;
    let ub = (-m11 * f0.beta + m21 * f0.alpha) / det;
    AlphaBeta::new(ua, ub)
}

/// All legs blocked: the whole step `h` as one closed-form coast, if the back-EMF stays inside
/// the band throughout. The three phase values of the holding voltage u* spread by at most
/// √3 |u*|, and |u*| of an open-circuited permanent-magnet machine is ψ_f |ω_e| (surface or
/// interior magnets alike: at zero current the saliency does not act), so over a coast, whose
/// speed is monotonic, its largest value is at one of the two ends. Returns false (and leaves the
/// plant) when √3 max(|u*(0)|, |u*(h)|) reaches the band: then the step is taken sub-step by
/// sub-step with its events.
fn coast_whole_step(plant: &mut Plant, band: Band, t_load: f64, h: f64) -> bool {
    let width = band.hi - band.lo;
    let root3 = 3f64.sqrt();
    if root3 * holding_ab(plant, band).norm() >= width {
        return false;
    }
    let mut trial = plant.clone();
    trial.step_open_circuit(t_load, h);
    if root3 * holding_ab(&trial, band).norm() >= width {
        return false;
    }
    *plant = trial;
    true
}

/// The margin of each leg's state (≥ 0: consistent): a conducting leg's current in its
/// direction (A); a single blocked leg's distance of its blocking voltage from the band (V);
/// all blocked, u_dc + 2 v_drop less the largest line-to-line back-EMF (V, in slot 0).
fn margins(plant: &Plant, d: [Diode; 3], band: Band) -> [f64; 3] {
    let i = plant.i_abc();
    let blocked = d.iter().filter(|&&x| x == Diode::Blocked).count();
    if blocked >= 2 {
        let u = holding_voltages(plant, band);
        let spread =
            u.iter().fold(f64::MIN, |a, &b| a.max(b)) - u.iter().fold(f64::MAX, |a, &b| a.min(b));
        return [band.hi - band.lo - spread, f64::INFINITY, f64::INFINITY];
    }
    let u = d.map(|x| band.level(x));
    core::array::from_fn(|x| match d[x] {
        Diode::Lower => i[x],
        Diode::Upper => -i[x],
        Diode::Blocked => {
            let v = blocking_voltage(plant, u, x, band);
            (v - band.lo).min(band.hi - v)
        }
    })
}

/// The time in (0, rem] at which margin `x` turns negative (Illinois method on the sub-step's
/// integration from `plant`; `m_end` < 0 is its value at `rem`). Returns the end of the final
/// bracket, where the margin is just negative.
#[allow(clippy::too_many_arguments)]
fn locate(
    plant: &Plant,
    d: [Diode; 3],
    band: Band,
    t_load: f64,
    x: usize,
    rem: f64,
    m_end: f64,
    tol: f64,
) -> f64 {
    let (mut a, mut b) = (0.0, rem);
    let (mut ga, mut gb) = (margins(plant, d, band)[x].max(0.0), m_end);
    let mut side = 0;
    for _ in 0..100 {
        if b - a <= tol {
            break;
        }
        let mut c = b - gb * (b - a) / (gb - ga);
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        let mut p = plant.clone();
        advance(&mut p, d, band, t_load, c);
        let gc = margins(&p, d, band)[x];
        if gc < 0.0 {
            b = c;
            gb = gc;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            ga = gc;
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        }
    }
    b
}

/// Put phase `x`'s current to zero, the residual shared by the other two (Σ i = 0 kept).
fn zero_phase(plant: &mut Plant, x: usize) {
    let mut i = plant.i_abc();
    let r = i[x];
    for (y, v) in i.iter_mut().enumerate() {
        *v = if y == x { 0.0 } else { *v + 0.5 * r };
    }
    let mut s = *plant.state();
    s.i_ab = clarke(i);
    plant.set_state(s);
}

/// All currents zero: every leg blocked while the back-EMF's spread fits the band, else the
/// highest phase conducts upwards, the lowest downwards and the middle one is resolved as a
/// single blocked leg.
fn resolve_at_zero(plant: &mut Plant, band: Band) -> [Diode; 3] {
    let mut s = *plant.state();
    s.i_ab = AlphaBeta::ZERO;
    plant.set_state(s);
    let u = holding_voltages(plant, band);
    let hi = (0..3).fold(0, |k, x| if u[x] > u[k] { x } else { k });
    let lo = (0..3).fold(0, |k, x| if u[x] < u[k] { x } else { k });
    if u[hi] - u[lo] <= band.hi - band.lo || hi == lo {
        return [Diode::Blocked; 3];
    }
    let mut d = [Diode::Blocked; 3];
    d[hi] = Diode::Upper;
    d[lo] = Diode::Lower;
    let mid = 3 - hi - lo;
    d[mid] = single(plant, d, band, mid);
    d
}

/// Leg `x` with zero current and the others conducting as `d` says: blocked if its blocking
/// voltage lies in the band, else conducting through the diode on that side.
fn single(plant: &Plant, d: [Diode; 3], band: Band, x: usize) -> Diode {
    let v = blocking_voltage(plant, d.map(|y| band.level(y)), x, band);
    if v < band.lo {
        Diode::Lower
    } else if v > band.hi {
        Diode::Upper
    } else {
        Diode::Blocked
    }
}

/// The diodes for the currents as they are (when the gates have just gone off): by the sign of
/// each current, a current that is zero (to 10⁻¹² of the largest) resolved as blocked or not.
fn resolve(plant: &mut Plant, band: Band) -> [Diode; 3] {
    let i = plant.i_abc();
    let big = i.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    let zero: [bool; 3] = i.map(|v| v.abs() <= 1e-12 * big);
    let n_zero = zero.iter().filter(|&&z| z).count();
    if big == 0.0 || n_zero >= 2 {
        return resolve_at_zero(plant, band);
    }
    let mut d = i.map(|v| if v > 0.0 { Diode::Lower } else { Diode::Upper });
    if let Some(x) = zero.iter().position(|&z| z) {
        zero_phase(plant, x);
        d[x] = Diode::Blocked;
        d[x] = single(plant, d, band, x);
    }
    d
}

/// The diodes after the event of margin `x` under `d` (the plant at the event).
fn transition(plant: &mut Plant, d: [Diode; 3], band: Band, x: usize) -> [Diode; 3] {
    let blocked = d.iter().filter(|&&v| v == Diode::Blocked).count();
    if blocked >= 2 {
        return resolve_at_zero(plant, band);
    }
    let mut d = d;
    match d[x] {
        Diode::Blocked => {
            let v = blocking_voltage(plant, d.map(|y| band.level(y)), x, band);
            d[x] = if v < band.lo {
                Diode::Lower
            } else {
                Diode::Upper
            };
            d
        }
        _ => {
            if blocked == 1 {
                // the pair's common current reached zero: all three are
                return resolve_at_zero(plant, band);
            }
            zero_phase(plant, x);
            d[x] = Diode::Blocked;
            d[x] = single(plant, d, band, x);
            d
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::plant::{InverterParams, InverterPlant, PlantParams};

    /// Every state's code reads back; numbers beyond the 27 states are refused.
    #[test]
    fn codes_round_trip() {
        let all = [Diode::Blocked, Diode::Lower, Diode::Upper];
        let mut seen = Vec::new();
        for a in all {
            for b in all {
                for c in all {
                    let s = DiodeBridge {
                        diodes: Some([a, b, c]),
                    };
                    assert_eq!(DiodeBridge::from_code(s.code()), Some(s));
                    seen.push(s.code());
                }
            }
        }
        seen.sort();
        assert_eq!(seen, (1..=27).collect::<Vec<_>>());
        assert_eq!(DiodeBridge::from_code(0), Some(DiodeBridge::default()));
        assert_eq!(DiodeBridge::from_code(28), None);
    }

    /// The located commutation, against the closed form. Rotor at rest (no back-EMF), i_a = 20 A,
    /// i_b = −20 A, i_c = 0, gates off on 300 V with 1 V drops: a through its lower diode, b
    /// through its upper one, c blocked (its blocking voltage (u_a0 + u_b0)/2 = 150 V), so
    /// 2 L_s di/dt = −U − 2 R_s i, i(t) = (I + U/(2R_s)) e^{−t/τ} − U/(2R_s), zero at
    /// t₀ = τ ln(1 + 2 R_s I/U) (13.07 µs, inside the fourteenth 1 µs sub-step). A step to
    /// t₀ (1 − 10⁻⁶) ends with the closed-form current (to 10⁻⁹ A) and c still at zero; a step to
    /// t₀ (1 + 10⁻⁶) with every current exactly zero and every leg blocked: the zero crossing
    /// is located to better than 10⁻⁶ t₀ = 13 ps.
    #[test]
    fn the_commutation_is_located_inside_the_sub_step() {
        let p = PlantParams {
            j: 1e12,
            ..Default::default()
        };
        let inv = InverterParams {
            v_drop: 1.0,
            ..Default::default()
        };
        let (r, l, i0) = (p.r_s, p.l_s, 20.0);
        let u = inv.u_dc + 2.0 * inv.v_drop;
        let tau = l / r;
        let t0 = tau * (1.0 + 2.0 * r * i0 / u).ln();
        let closed = |t: f64| (i0 + u / (2.0 * r)) * (-t / tau).exp() - u / (2.0 * r);
        let start = || {
            let mut sys = InverterPlant::new(p, inv, Default::default()).unwrap();
            let mut s = *sys.plant.state();
            s.i_ab = clarke([i0, -i0, 0.0]);
            sys.plant.set_state(s);
            sys.set_pwm_enable(false);
            sys
        };
        let mut before = start();
        before.step([0.0; 3], [0.5; 3], 0.0, t0 * (1.0 - 1e-6));
        let i = before.i_true();
        assert_eq!(
            before.bridge.diodes(),
            Some([Diode::Lower, Diode::Upper, Diode::Blocked])
        );
        let want = closed(t0 * (1.0 - 1e-6));
        assert!(want > 0.0);
        assert!((i[0] - want).abs() < 1e-9, "{} vs {want}", i[0]);
        assert!((i[1] + want).abs() < 1e-9 && i[2].abs() < 1e-12, "{i:?}");
        let mut after = start();
        after.step([0.0; 3], [0.5; 3], 0.0, t0 * (1.0 + 1e-6));
        assert_eq!(after.i_true(), [0.0; 3]);
        assert_eq!(after.bridge.diodes(), Some([Diode::Blocked; 3]));
        // and the current stays zero (no back-EMF: no line-to-line voltage to conduct)
        after.step([0.0; 3], [0.5; 3], 0.0, 1e-3);
        assert_eq!(after.i_true(), [0.0; 3]);
    }

    /// Cost of a 100 µs step (paper motor, 1 µs sub-steps, averaged model): gates on with a
    /// turning voltage, gates off coasting below the bus (100 rad/s: √3 ê = 173 V), gates off
    /// rectifying (300 rad/s: 520 V, the rotor held). `cargo test --release --lib bridge_cost --
    /// --ignored --nocapture` (timings, not asserted).
    #[test]
    #[ignore]
    fn bridge_cost() {
        for (name, w, on) in [
            ("gates on", 100.0, true),
            ("gates off, coasting", 100.0, false),
            ("gates off, rectifying", 300.0, false),
        ] {
            let p = PlantParams {
                omega0: w,
                j: 1e9,
                ..Default::default()
            };
            let mut sys = InverterPlant::new(p, Default::default(), Default::default()).unwrap();
            sys.set_pwm_enable(on);
            let n = 2000;
            let t0 = std::time::Instant::now();
            for k in 0..n {
                let th = 400.0 * k as f64 * 1e-4;
                let u = inv_clarke(AlphaBeta::new(-th.sin(), th.cos()) * 100.0);
                sys.step(u, [0.5; 3], 0.0, 1e-4);
            }
            let dt = t0.elapsed().as_secs_f64() / n as f64;
            eprintln!("{name}: {:.2} us per 100 us step", dt * 1e6);
            assert!(sys.plant.state().i_ab.is_finite());
        }
    }

    /// The blocked-leg cases: the rotor at 120 rad/s and θ_e = 0.7 rad (salient with
    /// `l_d`, `l_q` > 0), 12 A in a and −12 A in b, the band −1…301 V; returns the plant, the
    /// electrical speed and the back-EMF per phase ψ_f ω_e (−sin θ_e, cos θ_e) (V).
    fn blocked_case(l_d: f64, l_q: f64) -> (Plant, Band, f64, [f64; 3]) {
        let p = PlantParams {
            omega0: 120.0,
            theta0: 0.7,
            l_d,
            l_q,
            ..Default::default()
        };
        let mut plant = Plant::new(p).unwrap();
        let mut s = *plant.state();
        s.i_ab = clarke([12.0, -12.0, 0.0]);
        plant.set_state(s);
        let band = Band {
            lo: -1.0,
            hi: 301.0,
        };
        let we = p.pole_pairs as f64 * p.omega0;
        let e = inv_clarke(AlphaBeta::new(-p.theta0.sin(), p.theta0.cos()) * (p.psi_f * we));
        (plant, band, we, e)
    }

    /// At zero current the holding voltages are the back-EMF `e`.
    fn assert_holding_is_the_emf(plant: &mut Plant, band: Band, we: f64, e: [f64; 3]) {
        let mut s = *plant.state();
        s.i_ab = AlphaBeta::ZERO;
        plant.set_state(s);
        let u = holding_voltages(plant, band);
        let psi_f = plant.params().psi_f;
        for x in 0..3 {
            assert!((u[x] - e[x]).abs() < 1e-9 * psi_f * we, "{u:?} vs {e:?}");
        }
    }

    /// The blocking voltage from the motor's own stator equation is the surface-magnet closed
    /// form (u_y0 + u_z0)/2 + (3/2)·e_x, and the holding voltages at zero current are the
    /// back-EMF ψ_f ω_e (−sin θ_e, cos θ_e).
    #[test]
    fn blocked_voltages_are_the_motor_s() {
        let (mut plant, band, we, e) = blocked_case(0.0, 0.0);
        let v = blocking_voltage(&plant, [band.lo, band.hi, 0.0], 2, band);
        let want = 0.5 * (band.lo + band.hi) + 1.5 * e[2];
        assert!((v - want).abs() < 1e-9 * want.abs(), "{v} vs {want}");
        assert_holding_is_the_emf(&mut plant, band, we, e);
    }

    /// With L_q = 2 L_d the blocked leg's voltage makes its current's derivative zero in the
    /// salient stator equation, written here in the rotor frame (u_dq = e^{−jθ} u_αβ,
    /// L_d di_d/dt = u_d − R i_d + ω L_q i_q, L_q di_q/dt = u_q − R i_q − ω L_d i_d − ω ψ_f,
    /// di_αβ/dt = e^{jθ}(di_dq/dt + jω i_dq)): |di_c/dt| ≤ 10⁻⁹ of the loop's di/dt; it differs
    /// from the surface-mounted closed form (u_y0 + u_z0)/2 + (3/2)·e_x (by more than 1 V
    /// here); the holding voltages at zero current are still the back-EMF ψ_f ω_e (−sin θ_e, cos θ_e).
    #[test]
    fn blocked_voltages_with_a_salient_rotor() {
        let (mut plant, band, we, e) = blocked_case(0.1e-3, 0.2e-3);
        let (p, s) = (*plant.params(), *plant.state());
        let didt = |u: [f64; 3]| {
            let (sin, cos) = p.theta0.sin_cos();
            let (ua, i) = (clarke(u), s.i_ab);
            let (ud, uq) = (
                cos * ua.alpha + sin * ua.beta,
                -sin * ua.alpha + cos * ua.beta,
            );
            let (id, iq) = (cos * i.alpha + sin * i.beta, -sin * i.alpha + cos * i.beta);
            let did = (ud - p.r_s * id + we * p.l_q * iq) / p.l_d;
            let diq = (uq - p.r_s * iq - we * p.l_d * id - we * p.psi_f) / p.l_q;
            let (a, b) = (did - we * iq, diq + we * id);
            inv_clarke(AlphaBeta::new(cos * a - sin * b, sin * a + cos * b))
        };
        let v = blocking_voltage(&plant, [band.lo, band.hi, 0.0], 2, band);
        let d = didt([band.lo, band.hi, v]);
        assert!(
            d[2].abs() <= 1e-9 * d[0].abs(),
            "di_c/dt {} vs di_a/dt {}",
            d[2],
            d[0]
        );
        let surface = 0.5 * (band.lo + band.hi) + 1.5 * e[2];
        assert!(
            (v - surface).abs() > 1.0,
            "{v} vs the surface-mounted {surface}"
        );
        // the plant's own derivative is the one written here
        let c = inv_clarke(plant.current_derivative(clarke([band.lo, band.hi, v])));
        for x in 0..3 {
            assert!((c[x] - d[x]).abs() <= 1e-9 * d[0].abs(), "{c:?} vs {d:?}");
        }
        assert_holding_is_the_emf(&mut plant, band, we, e);
    }

    /// Gates off with L_q = 2 L_d, the rotor held at 100 rad/s (√3 ψ_f ω_e = 173 V below the
    /// 302 V bus), 12 A in a and −12 A in b: the currents die (every leg blocked, every
    /// current exactly zero) within 2 L_q·12 A·3/(u_dc + 2 v_drop − √3 ψ_f ω_e − 2 R_s·12 A)
    /// (the a-b loop's inductance is at most 3 L_q in amplitude-invariant terms, its driving
    /// voltage at least the denominator) and stay zero; 1 µs and 0.1 µs sub-steps agree on the
    /// currents before that to 10⁻⁶ A.
    #[test]
    fn gates_off_extinction_with_a_salient_rotor() {
        let inv = InverterParams {
            v_drop: 1.0,
            ..Default::default()
        };
        let run = |h_int: f64| {
            let p = PlantParams {
                omega0: 100.0,
                j: 1e12,
                l_d: 0.1e-3,
                l_q: 0.2e-3,
                h_int,
                ..Default::default()
            };
            let mut sys = InverterPlant::new(p, inv, Default::default()).unwrap();
            let mut s = *sys.plant.state();
            s.i_ab = clarke([12.0, -12.0, 0.0]);
            sys.plant.set_state(s);
            sys.set_pwm_enable(false);
            let mut out = Vec::new();
            for _ in 0..400 {
                sys.step([0.0; 3], [0.5; 3], 0.0, 1e-6);
                out.push((sys.i_true(), sys.bridge.diodes()));
            }
            (p, out)
        };
        let (p, fine) = run(0.1e-6);
        let (_, coarse) = run(1e-6);
        let we = p.pole_pairs as f64 * p.omega0;
        let drive = inv.u_dc + 2.0 * inv.v_drop - 3f64.sqrt() * p.psi_f * we - 2.0 * p.r_s * 12.0;
        let bound = 3.0 * 2.0 * p.l_q * 12.0 / drive;
        let k_ext = coarse
            .iter()
            .position(|(i, _)| *i == [0.0; 3])
            .expect("the currents must die");
        assert!(
            (k_ext as f64) * 1e-6 <= bound,
            "extinct after {k_ext} us, bound {bound:e} s"
        );
        for (i, d) in &coarse[k_ext..] {
            assert_eq!(*i, [0.0; 3]);
            assert_eq!(*d, Some([Diode::Blocked; 3]));
        }
        for ((a, _), (b, _)) in coarse.iter().zip(&fine) {
            for x in 0..3 {
                assert!((a[x] - b[x]).abs() < 1e-6, "{a:?} vs {b:?}");
            }
        }
        eprintln!(
            "salient gates-off extinction after {k_ext} us (bound {:.1} us)",
            bound * 1e6
        );
    }
}
