//! The plant with its gates off (`pwm_enable` false, docs/plant.md "Gates off: the diode
//! bridge"), on every motor of the zoo (packaging/motors/*.json), in the averaged, the switched
//! and the textbook inverter model. Run with
//! `cargo test --release --test gates_off -- --nocapture` for the figures.
//!
//! Notation: U = u_dc + 2 v_drop (the bridge's DC side as the phases see it), ê = ψ_f ω_e (the
//! phase back-EMF amplitude), √3 ê the line-to-line back-EMF amplitude, τ = L_s/R_s.

use ifsmo_fmu::numeric::control::modulation::svpwm;
use ifsmo_fmu::numeric::math::frames::AlphaBeta;
use ifsmo_fmu::numeric::{
    Diode, InverterModel, InverterParams, InverterPlant, PlantParams, SensorParams,
};
use ifsmo_fmu::sim::zoo::Motor;

const T_PWM: f64 = 100e-6;
/// The textbook model goes through the same bridge as the averaged one (it differs only with
/// the gates on), so it is run too.
const MODELS: [InverterModel; 3] = [
    InverterModel::Averaged,
    InverterModel::Switched,
    InverterModel::Textbook,
];

fn zoo() -> Vec<Motor> {
    let m = Motor::load_dir(std::path::Path::new("packaging/motors")).unwrap();
    assert!(m.len() >= 8, "the zoo has {} motors", m.len());
    m
}

fn inverter(model: InverterModel, u_dc: f64, v_drop: f64) -> InverterParams {
    InverterParams {
        model,
        u_dc,
        f_pwm: 1.0 / T_PWM,
        v_drop,
        ..Default::default()
    }
}

/// Step with the gates on and the α-β voltage `u` (averaged: its phase voltages; switched: its
/// centred SVPWM duty cycles).
fn step_on(sys: &mut InverterPlant, u: AlphaBeta, t_load: f64, h: f64) {
    let u_dc = sys.inverter.params().u_dc;
    let (abc, duty) = svpwm(u, u_dc);
    sys.step(abc, duty, t_load, h);
}

/// The steady-state voltage for i_d = 0, i_q at the plant's true speed and its angle in the
/// middle of the next step of T_PWM (the feed-forward of a perfect current controller with
/// delay compensation): u_dq = (−ω_e L i_q, R i_q + ω_e ψ_f).
fn feed_forward(sys: &InverterPlant, i_q: f64) -> AlphaBeta {
    let p = *sys.plant.params();
    let s = sys.plant.state();
    let we = p.pole_pairs as f64 * s.omega_m;
    let (ud, uq) = (-we * p.l_s * i_q, p.r_s * i_q + we * p.psi_f);
    let (sin, cos) = (s.theta_e + 0.5 * we * T_PWM).sin_cos();
    AlphaBeta::new(ud * cos - uq * sin, ud * sin + uq * cos)
}

/// The largest i_q ≤ i_rated whose feed-forward voltage at ω_e stays within 90 % of the
/// modulation limit u_dc/√3.
fn i_q_that_fits(p: &PlantParams, we: f64, i_rated: f64, u_dc: f64) -> f64 {
    let lim = 0.9 * u_dc / 3f64.sqrt();
    let norm = |i: f64| ((we * p.l_s * i).powi(2) + (p.r_s * i + we * p.psi_f).powi(2)).sqrt();
    if norm(i_rated) <= lim {
        return i_rated;
    }
    let (mut lo, mut hi) = (0.0, i_rated);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if norm(mid) <= lim {
            lo = mid
        } else {
            hi = mid
        }
    }
    lo
}

/// (a) Rated speed, the feed-forward current flowing (i_d = 0, i_q = i_rated or what the bus
/// allows; the load following the motor's torque, five τ to settle), then gates off with that
/// load held: every phase current reaches zero — exactly — within the diode
/// commutation, and stays exactly zero while √3 ê < U; the rotor then coasts,
/// J dω/dt = −B ω − T_L, against the closed-form coast.
///
/// Commutation time, bounds derived in docs/plant.md: the largest phase current |i|_max falls at
/// a rate of at least (U − √3 ê)/(2 L_s) (a conducting pair: 2 L di/dt = −U − e_ab − 2 R i; the
/// lone phase of three conducting: L di/dt = −(2/3) U − e_x − R i, which is faster), so it is
/// zero by t_up = 2 L_s |i|_max / (U − √3 ê); and no phase current changes faster than
/// ((2/3) U + R |i|_max + ê)/L_s, so not before t_lo = L_s |i|_max / ((2/3) U + R |i|_max + ê).
/// The coast: the rotor speed within 10⁻⁹ of the closed form ω_∞ + (ω_1 − ω_∞) e^{−B t/J}
/// (ω_∞ = −T_L/B; B = 0: ω_1 − T_L t/J) from the state at the extinction (it is integrated in
/// closed form, so what is left is rounding).
#[test]
fn gates_off_at_rated_speed_currents_die_and_the_rotor_coasts() {
    for m in zoo() {
        for model in MODELS {
            let w_m = m.n_rated();
            let p = PlantParams {
                omega0: w_m,
                ..m.plant
            };
            let pp = p.pole_pairs as f64;
            let mut sys =
                InverterPlant::new(p, inverter(model, m.u_dc, 0.0), SensorParams::default())
                    .unwrap();
            let u = m.u_dc;
            let e_ll = 3f64.sqrt() * p.psi_f * pp * w_m;
            assert!(e_ll < u, "{}: √3 ê = {e_ll} V above u_dc = {u} V", m.name);
            let i_q = i_q_that_fits(&p, pp * w_m, m.i_rated(), u);
            let tau = p.l_s / p.r_s;
            let n_settle = (5.0 * tau / T_PWM).ceil() as usize;
            // the load follows the motor's torque: the speed stays at rated
            for _ in 0..n_settle {
                let (cmd, t_load) = (feed_forward(&sys, i_q), sys.plant.torque());
                step_on(&mut sys, cmd, t_load, T_PWM);
            }
            let t_load = sys.plant.torque();
            let i0 = sys.i_true();
            let i_max = i0.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            assert!(i_max > 0.5 * i_q, "{}: {i0:?}", m.name);
            let w_off = sys.plant.state().omega_m;
            // gates off: steps of 1 µs until every current is exactly zero
            sys.set_pwm_enable(false);
            assert!(!sys.pwm_enable());
            let h = 1e-6;
            let e_hat = p.psi_f * pp * w_off.abs() * 1.001;
            let t_up = 2.0 * p.l_s * i_max / (u - 3f64.sqrt() * e_hat);
            let t_lo = p.l_s * i_max / (2.0 / 3.0 * u + p.r_s * i_max + e_hat);
            let mut t = 0.0;
            let mut w_peak = w_off.abs();
            while sys.i_true().iter().any(|&x| x != 0.0) {
                sys.step([0.0; 3], [0.5; 3], t_load, h);
                t += h;
                w_peak = w_peak.max(sys.plant.state().omega_m.abs());
                assert!(t < 2.0 * t_up + 1e-3, "{} {model:?}: no extinction", m.name);
            }
            assert!(w_peak <= w_off.abs() * 1.001, "{}: speed rose", m.name);
            assert_eq!(sys.bridge.diodes(), Some([Diode::Blocked; 3]));
            eprintln!(
                "{:22} {model:?}: |i|max {i_max:8.3} A at {:7.1} rad/s, extinct after {:9.3e} s (bounds {t_lo:.3e} .. {t_up:.3e} s)",
                m.name, w_off, t
            );
            assert!(
                t <= t_up + h && t >= t_lo - h,
                "{} {model:?}: extinction after {t:e} s, bounds [{t_lo:e}, {t_up:e}]",
                m.name
            );
            // the coast: currents exactly zero, the speed the closed form
            let w1 = sys.plant.state().omega_m;
            // ω_∞ + (ω_1 − ω_∞) e^{−Bt/J}, ω_∞ = −T_L/B, written without the cancellation of
            // a large ω_∞: ω_1 e^{−Bt/J} − T_L (1 − e^{−Bt/J})/B
            let coast = |t: f64| {
                let k = p.b / p.j;
                let decay = if k == 0.0 { t } else { -(-k * t).exp_m1() / k };
                w1 * (-k * t).exp() - t_load / p.j * decay
            };
            // long enough to see the deceleration, short of standstill: 20 ms or a quarter of
            // the time to standstill under the load alone
            let t_coast = (0.02f64).min(0.25 * w1.abs() * p.j / t_load.abs().max(1e-30));
            let n = 200;
            let hc = t_coast / n as f64;
            let mut worst = 0.0f64;
            for k in 1..=n {
                sys.step([0.0; 3], [0.5; 3], t_load, hc);
                assert_eq!(sys.i_true(), [0.0; 3], "{} {model:?}", m.name);
                let w = sys.plant.state().omega_m;
                worst = worst.max((w - coast(k as f64 * hc)).abs());
            }
            let dw = (w1 - sys.plant.state().omega_m).abs();
            assert!(dw > 0.0, "{}: no deceleration", m.name);
            assert!(
                worst <= 1e-9 * w1.abs(),
                "{} {model:?}: coast off the closed form by {worst:e} rad/s",
                m.name
            );
        }
    }
}

/// Trapezoidal integrals over steps of the true currents with the gates off: ∫ R Σ i² (J),
/// ∫ i_dc (A·s, i_dc = Σ over the phases with i_x < 0 of −i_x, the current into the positive
/// rail through the upper diodes), ∫ Σ |i_x| (A·s: every conducting phase has one diode drop),
/// and of the electromagnetic torque.
#[derive(Default, Debug)]
struct Integrals {
    copper: f64,
    dc_charge: f64,
    diode_charge: f64,
    i_peak: f64,
    /// ∫ T_e dt (N·m·s).
    torque: f64,
}

impl Integrals {
    fn add(&mut self, r_s: f64, a: [f64; 3], b: [f64; 3], h: f64) {
        let sq = |i: [f64; 3]| i.iter().map(|x| x * x).sum::<f64>();
        let dc = |i: [f64; 3]| i.iter().map(|&x| (-x).max(0.0)).sum::<f64>();
        let ab = |i: [f64; 3]| i.iter().map(|x| x.abs()).sum::<f64>();
        self.copper += 0.5 * h * r_s * (sq(a) + sq(b));
        self.dc_charge += 0.5 * h * (dc(a) + dc(b));
        self.diode_charge += 0.5 * h * (ab(a) + ab(b));
        self.i_peak = b.iter().fold(self.i_peak, |m, x| m.max(x.abs()));
    }
}

/// Run `periods` electrical periods (at the start speed) with the gates off from the start in
/// steps of `h`; returns the integrals.
fn run_open(sys: &mut InverterPlant, periods: f64, h: f64) -> Integrals {
    let p = *sys.plant.params();
    let we = p.pole_pairs as f64 * sys.plant.state().omega_m.abs();
    let n = (periods * std::f64::consts::TAU / we / h).round() as usize;
    let mut acc = Integrals::default();
    for _ in 0..n {
        let (a, ta) = (sys.i_true(), sys.plant.torque());
        sys.step([0.0; 3], [0.5; 3], 0.0, h);
        acc.add(p.r_s, a, sys.i_true(), h);
        acc.torque += 0.5 * h * (ta + sys.plant.torque());
    }
    acc
}

/// (b, threshold) The bridge conducts exactly when the line-to-line back-EMF exceeds
/// U = u_dc + 2 v_drop: at √3 ê = (1 − 10⁻³) U no current at all over three electrical periods
/// (every phase exactly zero), at (1 + 10⁻³) U current within one period. Rotor held at speed
/// (J = 10⁹ kg·m²), v_drop = 2 % of u_dc.
#[test]
fn the_bridge_conducts_above_the_line_to_line_threshold() {
    for m in zoo() {
        for model in MODELS {
            let v_drop = 0.02 * m.u_dc;
            let u = m.u_dc + 2.0 * v_drop;
            for (k, flows) in [(1.0 - 1e-3, false), (1.0 + 1e-3, true)] {
                let pp = m.plant.pole_pairs as f64;
                let we = k * u / (3f64.sqrt() * m.plant.psi_f);
                let p = PlantParams {
                    omega0: we / pp,
                    j: 1e9,
                    b: 0.0,
                    ..m.plant
                };
                let mut sys =
                    InverterPlant::new(p, inverter(model, m.u_dc, v_drop), Default::default())
                        .unwrap();
                sys.set_pwm_enable(false);
                let acc = run_open(&mut sys, if flows { 1.0 } else { 3.0 }, 1e-6);
                eprintln!(
                    "{:22} {model:?}: sqrt3 e = {k} U: peak current {:.3e} A",
                    m.name, acc.i_peak
                );
                if flows {
                    assert!(acc.i_peak > 0.0 && acc.dc_charge > 0.0, "{}", m.name);
                } else {
                    assert_eq!(acc.i_peak, 0.0, "{} {model:?}", m.name);
                }
            }
        }
    }
}

/// (b, energy) Above the bus (√3 ê = 1.3 U at the start, v_drop = 2 % of u_dc, the rotor free:
/// its own J, B = 0, no load) the bridge rectifies and brakes. Over five electrical periods the
/// kinetic energy the rotor loses equals what the DC link takes, u_dc ∫ i_dc, plus the copper
/// loss ∫ R Σ i², the diode loss v_drop ∫ Σ |i|, and the change of the magnetic energy
/// (3/4) L_s |i_αβ|²: −ΔE_kin = E_dc + E_cu + E_diode + ΔW_mag, within 10⁻⁴ of E_kin's change
/// (the test's trapezoidal quadrature at 0.25 µs steps; its error is second order in the step
/// with kinks at the commutations, the plant's own integration error is smaller).
#[test]
fn rectification_balances_the_energy() {
    for m in zoo() {
        for model in MODELS {
            let v_drop = 0.02 * m.u_dc;
            let u = m.u_dc + 2.0 * v_drop;
            let pp = m.plant.pole_pairs as f64;
            let we = 1.3 * u / (3f64.sqrt() * m.plant.psi_f);
            let p = PlantParams {
                omega0: we / pp,
                b: 0.0,
                h_int: 0.25e-6,
                ..m.plant
            };
            let mut sys =
                InverterPlant::new(p, inverter(model, m.u_dc, v_drop), Default::default()).unwrap();
            sys.set_pwm_enable(false);
            let w0 = sys.plant.state().omega_m;
            let acc = run_open(&mut sys, 5.0, 0.25e-6);
            let w1 = sys.plant.state().omega_m;
            let d_kin = 0.5 * p.j * (w1 * w1 - w0 * w0);
            let i1 = sys.plant.state().i_ab;
            let w_mag = 0.75 * p.l_s * (i1.alpha * i1.alpha + i1.beta * i1.beta);
            let e_dc = m.u_dc * acc.dc_charge;
            let e_d = v_drop * acc.diode_charge;
            let out = e_dc + acc.copper + e_d + w_mag;
            let err = (-d_kin - out) / d_kin.abs();
            eprintln!(
                "{:22} {model:?}: -dE_kin {:.6e} J = dc {e_dc:.6e} + copper {:.6e} + diodes {e_d:.6e} + magnetic {w_mag:.3e}; rel. error {err:.2e}; peak {:.2} A",
                m.name, -d_kin, acc.copper, acc.i_peak
            );
            assert!(d_kin < 0.0 && e_dc > 0.0, "{}: no braking", m.name);
            assert!(err.abs() < 1e-4, "{} {model:?}: {err:e}", m.name);
        }
    }
}

/// (b, six-pulse) In the small-inductance limit the bridge is the classical uncontrolled
/// six-pulse rectifier into a stiff DC voltage: with R_s only, the pair with the largest
/// line-to-line EMF Ê cos φ (|φ| ≤ 30° about its peak, Ê = √3 ê) conducts while Ê cos φ > U,
/// i = (Ê cos φ − U)/(2 R_s), so the mean DC current is
///
///   I_dc = (3/π)/R_s · (Ê sin φ₀ − U φ₀),   cos φ₀ = U/Ê   (φ₀ < 30°)
///
/// The inductance's effect (docs/plant.md): the mean is exact (∫ i = ∫ (e − U)/(2R) over the
/// conduction interval, which the lag only prolongs by about τ), so the relative error is
/// ε ≈ (3/4)(ω_e τ)²/φ₀² to leading order. At U/Ê = 0.95 (φ₀ = 18.2°) and ω_e τ = 0.01 that
/// is 7.4·10⁻⁴; asserted within 2ε (+ the quadrature's 10⁻⁵). The braking torque likewise:
/// −T̄_e ω_m, the mean of e_LL·i, against (3/(2π R_s))(Ê²(φ₀ + sin φ₀ cos φ₀) − 2 U Ê sin φ₀),
/// within the same bound: with e_LL = U + 2 R_s f, ∫ e_LL i = U ∫ i + 2 R_s ∫ f i, the first
/// term low by ε as above, the second (a few % of the whole at U/Ê = 0.95) by
/// τ² ∫ f'²/∫ f² ≈ 2.5 (ω_e τ)²/φ₀² (i = f − τ f' + τ² f'' …, the first-order term vanishing
/// since f is zero at both ends), so the power is low by slightly more than ε, well inside 2ε.
/// Rotor held at speed.
#[test]
fn six_pulse_mean_dc_current_in_the_small_inductance_limit() {
    for m in zoo() {
        for model in MODELS {
            let v_drop = 0.02 * m.u_dc;
            let u = m.u_dc + 2.0 * v_drop;
            let pp = m.plant.pole_pairs as f64;
            let e_ll = u / 0.95;
            let we = e_ll / (3f64.sqrt() * m.plant.psi_f);
            let tau = 0.01 / we;
            let h = (tau / 8.0).min(1e-6);
            let p = PlantParams {
                omega0: we / pp,
                l_s: tau * m.plant.r_s,
                j: 1e9,
                b: 0.0,
                h_int: h,
                ..m.plant
            };
            let mut sys =
                InverterPlant::new(p, inverter(model, m.u_dc, v_drop), Default::default()).unwrap();
            sys.set_pwm_enable(false);
            run_open(&mut sys, 1.0, h);
            let periods = 3.0;
            let acc = run_open(&mut sys, periods, h);
            let t = periods * std::f64::consts::TAU / we;
            let n = (t / h).round();
            let i_dc = acc.dc_charge / (n * h);
            let phi0 = (u / e_ll).acos();
            let want = 3.0 / std::f64::consts::PI / p.r_s * (e_ll * phi0.sin() - u * phi0);
            let eps = 0.75 * (we * tau).powi(2) / (phi0 * phi0);
            let err = i_dc / want - 1.0;
            // the braking power −T̄_e ω_m = mean of e_LL i = (3/(2π R))(Ê²(φ₀ + sin φ₀ cos φ₀)
            // − 2 U Ê sin φ₀)
            let t_mean = acc.torque / (n * h);
            let p_brake = -t_mean * p.omega0;
            let p_want = 3.0 / (2.0 * std::f64::consts::PI * p.r_s)
                * (e_ll * e_ll * (phi0 + phi0.sin() * phi0.cos()) - 2.0 * u * e_ll * phi0.sin());
            let err_p = p_brake / p_want - 1.0;
            eprintln!(
                "{:22} {model:?}: mean i_dc {i_dc:.6e} A, six-pulse formula {want:.6e} A, rel. {err:+.2e} (estimate -{eps:.1e}); braking torque {:.4e} N.m, power {p_brake:.5e} W vs {p_want:.5e} W, rel. {err_p:+.2e}",
                m.name, -t_mean
            );
            assert!(
                err.abs() < 2.0 * eps + 1e-5,
                "{} {model:?}: {err:e}",
                m.name
            );
            assert!(
                err_p.abs() < 2.0 * eps + 1e-5,
                "{} {model:?}: braking power {err_p:e}",
                m.name
            );
        }
    }
}

/// (c) Re-enabled, the plant behaves as before: a run that had its gates off for a while,
/// re-enabled, is bit for bit the run of a plant that never had them off, started from the same
/// state; switching off and on again between two steps changes nothing at all; and 5 τ after
/// the re-enable the feed-forward current is within 2 % of i_q of a twin that kept its gates on
/// (rated speed, the load following the motor's torque, v_drop = 1 % of u_dc).
#[test]
fn re_enabled_the_plant_is_the_plant_with_gates_on() {
    for m in zoo() {
        for model in MODELS {
            let w_m = m.n_rated();
            let p = PlantParams {
                omega0: w_m,
                ..m.plant
            };
            let pp = p.pole_pairs as f64;
            let inv = inverter(model, m.u_dc, 0.01 * m.u_dc);
            let i_q = i_q_that_fits(&p, pp * w_m, m.i_rated(), m.u_dc);
            let mut sys = InverterPlant::new(p, inv, SensorParams::default()).unwrap();
            let mut toggled = sys.clone();
            for k in 0..40 {
                let (cmd, t_load) = (feed_forward(&sys, i_q), sys.plant.torque());
                step_on(&mut sys, cmd, t_load, T_PWM);
                toggled.set_pwm_enable(false);
                toggled.set_pwm_enable(true);
                step_on(&mut toggled, cmd, t_load, T_PWM);
                assert_eq!(
                    toggled.plant.state(),
                    sys.plant.state(),
                    "{} step {k}",
                    m.name
                );
            }
            // gates off for 2 ms, then on again; the twin keeps them on
            let mut twin = sys.clone();
            for _ in 0..20 {
                let (cmd, t_load) = (feed_forward(&twin, i_q), twin.plant.torque());
                step_on(&mut twin, cmd, t_load, T_PWM);
            }
            sys.set_pwm_enable(false);
            for _ in 0..20 {
                sys.step([0.0; 3], [0.5; 3], 0.0, T_PWM);
            }
            sys.set_pwm_enable(true);
            let mut fresh = InverterPlant::new(p, inv, SensorParams::default()).unwrap();
            fresh.plant.set_state(*sys.plant.state());
            fresh.plant.set_memo(sys.plant.memo());
            fresh.inverter.set_state(*sys.inverter.state());
            fresh.set_i_meas(sys.i_meas());
            for _ in 0..40 {
                let (cmd, t_load) = (feed_forward(&sys, i_q), sys.plant.torque());
                step_on(&mut sys, cmd, t_load, T_PWM);
                step_on(&mut fresh, cmd, t_load, T_PWM);
                assert_eq!(fresh.plant.state(), sys.plant.state(), "{}", m.name);
                assert_eq!(fresh.i_meas(), sys.i_meas());
            }
            // and the current is back where the twin's is: its mean over 2 ms, 5 τ on, within
            // 2 % of i_q
            let iq = |x: &InverterPlant| {
                let s = x.plant.state();
                let (sin, cos) = s.theta_e.sin_cos();
                -sin * s.i_ab.alpha + cos * s.i_ab.beta
            };
            let tau = p.l_s / p.r_s;
            let (settle, window) = ((5.0 * tau / T_PWM).ceil() as usize, 20);
            let (mut a, mut b) = (0.0, 0.0);
            for k in 0..settle + window {
                for x in [&mut sys, &mut twin] {
                    let (cmd, t_load) = (feed_forward(x, i_q), x.plant.torque());
                    step_on(x, cmd, t_load, T_PWM);
                }
                if k >= settle {
                    a += iq(&sys) / window as f64;
                    b += iq(&twin) / window as f64;
                }
            }
            eprintln!("{} {model:?}: {a} vs {b}", m.name);
            assert!(
                (a - b).abs() < 0.02 * i_q,
                "{} {model:?}: i_q {a} vs the twin's {b}",
                m.name
            );
        }
    }
}
