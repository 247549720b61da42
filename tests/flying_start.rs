//! Gates off and the flying start (docs/flying-start.md), on every zoo motor from its nameplate
//! (auto tuning, I/f start, restart on loss of lock), with the controller's `pwm_enable` wired to
//! the plant's: on the ideal plant (averaged inverter, exact sensors) and behind the real
//! inverter of the hold map (switched PWM, blanking of 1 % of the carrier period compensated, a
//! 12-bit ADC with 2 LSB of noise and per-phase offsets). Judged on the plant's true currents,
//! speed and angle.

use ifsmo_fmu::numeric::math::frames::wrap_pi;
use ifsmo_fmu::numeric::{
    Drive, DriveInputs, FlyingStart, InverterModel, InverterPlant, SafeState, StartupPhase,
};
use ifsmo_fmu::sim::holdmap::{setup_with, Setup};
use ifsmo_fmu::sim::zoo::Motor;

fn motors() -> Vec<Motor> {
    Motor::load_dir(std::path::Path::new("packaging/motors")).unwrap()
}

/// The hold map's real inverter, or (`real` false) the ideal plant with the same carrier and
/// sample period: averaged inverter, no blanking, exact sensors.
fn setup(m: &Motor, real: bool) -> Setup {
    if real {
        return setup_with(m, 2.0, true, InverterModel::Switched).unwrap();
    }
    let mut s = setup_with(m, 0.0, true, InverterModel::Averaged).unwrap();
    let t_s = s.drive.control.t_s;
    s.drive = m.drive_params(t_s, &[]).unwrap();
    s.inv.dead_time = 0.0;
    s.sensor.lsb = 0.0;
    s.sensor.offset_abc = [0.0; 3];
    s
}

/// Drive and plant in a Jacobi loop at h = T_s, the drive's outputs applied one sample later
/// (as between two FMUs), `pwm_enable` included.
struct Sim {
    drive: Drive,
    sys: InverterPlant,
    inp: DriveInputs,
    duty: [f64; 3],
    u_abc: [f64; 3],
    pwm: bool,
    t_s: f64,
    k: u64,
}

/// What one sample shows.
#[derive(Clone, Copy, Debug)]
struct Sample {
    t: f64,
    /// True mechanical speed (rad/s), largest true phase current (A).
    speed: f64,
    i_peak: f64,
    /// wrap(θ̂ − θ) (rad).
    angle_err: f64,
    locked: bool,
    phase: StartupPhase,
    pwm: bool,
}

impl Sim {
    fn new(s: &Setup) -> Sim {
        let drive = Drive::new(s.drive).unwrap();
        let sys = InverterPlant::new(s.plant, s.inv, s.sensor).unwrap();
        Sim {
            drive,
            sys,
            inp: DriveInputs {
                u_dc: s.inv.u_dc,
                ..Default::default()
            },
            duty: [0.5; 3],
            u_abc: [0.0; 3],
            pwm: true,
            t_s: s.drive.control.t_s,
            k: 0,
        }
    }

    fn step(&mut self, speed_ref: f64, enable: bool, load: f64) -> Sample {
        self.inp.i_abc = self.sys.i_meas();
        self.inp.speed_ref = speed_ref;
        self.inp.enable = enable;
        let out = *self.drive.step(&self.inp).unwrap();
        self.sys.set_pwm_enable(self.pwm);
        self.sys.step(self.u_abc, self.duty, load, self.t_s);
        (self.duty, self.u_abc, self.pwm) = (out.duty, out.u_abc, out.pwm_enable);
        self.k += 1;
        let i = self.sys.i_true();
        Sample {
            t: self.k as f64 * self.t_s,
            speed: self.sys.plant.state().omega_m,
            i_peak: i.iter().fold(0.0f64, |a, x| a.max(x.abs())),
            angle_err: wrap_pi(out.theta_est - self.sys.plant.theta_e()),
            locked: out.observer_locked,
            phase: out.startup_phase,
            pwm: out.pwm_enable,
        }
    }

    fn run(&mut self, secs: f64, speed_ref: f64, enable: bool) -> Vec<Sample> {
        let n = (secs / self.t_s).round() as usize;
        (0..n).map(|_| self.step(speed_ref, enable, 0.0)).collect()
    }
}

/// The longest stretch (s) with the flag true and the angle more than 0.3 rad off.
fn false_lock(tr: &[Sample], t_s: f64) -> f64 {
    let (mut run, mut worst) = (0usize, 0usize);
    for s in tr {
        run = if s.locked && s.angle_err.abs() > 0.3 {
            run + 1
        } else {
            0
        };
        worst = worst.max(run);
    }
    worst as f64 * t_s
}

/// The time (s, from the trace's start) after which the true speed stays within 2 % of rated of
/// `speed_ref` to the end; None if it is outside at the end.
fn settled(tr: &[Sample], speed_ref: f64, rated: f64) -> Option<f64> {
    let band = 0.02 * rated;
    let last_out = tr.iter().rposition(|s| (s.speed - speed_ref).abs() > band);
    match last_out {
        None => Some(tr[0].t),
        Some(k) if k + 1 < tr.len() => Some(tr[k + 1].t - tr[0].t),
        Some(_) => None,
    }
}

/// Re-enabled onto a turning rotor — 10, 50 and 100 % of rated speed, both directions, ideal
/// plant and real inverter, every zoo motor: the peak phase current stays within the drive's
/// i_max, the speed never falls below half of what it was, the drive is at the reference (the
/// speed it found) no later than a start from rest to the same speed on the same plant, no
/// align, no false lock (≤ 5 ms with the flag true and the angle more than 0.3 rad off).
#[test]
fn catches_a_turning_rotor_on_every_zoo_motor() {
    let mut failures = Vec::new();
    for m in motors() {
        let rated = m.n_rated_rpm() * std::f64::consts::TAU / 60.0;
        for real in [false, true] {
            for frac in [0.1, 0.5, 1.0] {
                for dir in [1.0, -1.0] {
                    let w = dir * frac * rated;
                    let secs = 2.0;
                    // from rest, the flying start off: the time to beat
                    let s = setup(&m, real);
                    let mut rest = Sim::new(&s);
                    let tr = rest.run(secs, w, true);
                    let t_rest = settled(&tr, w, rated).unwrap_or(secs);
                    // the rotor turning at w when the drive is enabled
                    let mut s = setup(&m, real);
                    s.plant.omega0 = w;
                    s.drive.startup.flying_start = FlyingStart::Always;
                    let i_max = Drive::new(s.drive).unwrap().params().speed.i_max;
                    let mut sim = Sim::new(&s);
                    let tr = sim.run(secs, w, true);
                    let peak = tr.iter().fold(0.0f64, |a, x| a.max(x.i_peak));
                    let slowest = tr.iter().fold(f64::INFINITY, |a, x| a.min(dir * x.speed));
                    let t_fly = settled(&tr, w, rated);
                    let aligned = tr.iter().any(|x| x.phase == StartupPhase::Align);
                    let fl = false_lock(&tr, sim.t_s);
                    let what = format!(
                        "{} {} {:+.0} %: peak {:.2}·i_max, slowest {:.0} % of it, settled {:?} s (from rest {:.3} s), align {aligned}, false lock {:.1} ms",
                        m.name,
                        if real { "real" } else { "ideal" },
                        100.0 * dir * frac,
                        peak / i_max,
                        100.0 * slowest / (frac * rated),
                        t_fly,
                        t_rest,
                        1e3 * fl
                    );
                    eprintln!("{what}");
                    let ok = peak <= i_max
                        && slowest >= 0.5 * frac * rated
                        && t_fly.is_some_and(|t| t <= t_rest)
                        && !aligned
                        && fl <= 5e-3;
                    if !ok {
                        failures.push(what);
                    }
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// Disabled at rated speed: `pwm_enable` false from the next sample, the phase currents die
/// away within a few samples through the diodes and are zero after that (the line back-EMF is
/// below the bus), and the rotor coasts: no load and no friction in the zoo plants, so its speed
/// stays within 0.1 %. Enabled again (`startup.flying_start = auto`: the drive has run), the
/// catch takes it back to the reference without an align.
#[test]
fn disabled_drive_coasts_and_catches_again() {
    for m in motors() {
        let rated = m.n_rated_rpm() * std::f64::consts::TAU / 60.0;
        let s = setup(&m, true);
        let mut sim = Sim::new(&s);
        let tr = sim.run(2.0, rated, true);
        let before = tr.last().unwrap().speed;
        assert!((before / rated - 1.0).abs() < 0.02, "{}: {before}", m.name);
        let off = sim.run(0.1, rated, false);
        assert!(off.iter().skip(1).all(|x| !x.pwm), "{}", m.name);
        let n_dead = off
            .iter()
            .rposition(|x| x.i_peak > 0.0)
            .map_or(0, |k| k + 1);
        let after = off.last().unwrap().speed;
        eprintln!(
            "{}: current gone after {n_dead} samples, speed {:.4} → {:.4} rad/s",
            m.name, before, after
        );
        assert!(n_dead <= 20, "{}: current for {n_dead} samples", m.name);
        assert!((after / before - 1.0).abs() < 1e-3, "{}", m.name);
        let on = sim.run(1.0, rated, true);
        assert!(
            on.iter().any(|x| x.phase == StartupPhase::Catch),
            "{}",
            m.name
        );
        assert!(
            !on.iter().any(|x| x.phase == StartupPhase::Align),
            "{}",
            m.name
        );
        let slowest = on.iter().fold(f64::INFINITY, |a, x| a.min(x.speed));
        assert!(slowest >= 0.5 * after, "{}: {slowest}", m.name);
        assert!(settled(&on, rated, rated).is_some(), "{}", m.name);
    }
}

/// A loss of lock at speed (the current sensors read nothing for 30 ms) is followed by a restart
/// through the catch, not through an align: back at the reference, the speed never below half.
#[test]
fn restart_after_loss_of_lock_catches() {
    for name in ["servo-400w-estun", "industrial-2k2", "hoverboard-hub"] {
        let m = Motor::load(std::path::Path::new(&format!(
            "packaging/motors/{name}.json"
        )))
        .unwrap();
        let rated = m.n_rated_rpm() * std::f64::consts::TAU / 60.0;
        let s = setup(&m, true);
        let mut sim = Sim::new(&s);
        let w = 0.5 * rated;
        sim.run(2.0, w, true);
        let n_drop = (0.03 / sim.t_s) as usize;
        let mut tr = Vec::new();
        for _ in 0..n_drop {
            // a sensor dropout: the drive sees no current
            sim.sys.set_i_meas([0.0; 3]);
            sim.inp.i_abc = [0.0; 3];
            tr.push(sim.step(w, true, 0.0));
        }
        tr.extend(sim.run(1.0, w, true));
        let caught = tr.iter().any(|x| x.phase == StartupPhase::Catch);
        let aligned = tr.iter().any(|x| x.phase == StartupPhase::Align);
        let slowest = tr.iter().fold(f64::INFINITY, |a, x| a.min(x.speed));
        eprintln!(
            "{name}: catch {caught}, align {aligned}, slowest {:.0} %",
            100.0 * slowest / w
        );
        assert!(caught && !aligned, "{name}");
        assert!(slowest >= 0.5 * w, "{name}: {slowest}");
        assert!(settled(&tr, w, rated).is_some(), "{name}");
    }
}

/// Above the speed where the line back-EMF exceeds the DC link (the bus lowered to 80 % of it):
/// the catch sees the diodes' current with the gates off and goes to `coast`, the safe state:
/// gates off (`pwm_enable` false), or with `startup.safe_state = short_circuit` the lower switches
/// on (`pwm_enable` true, duties 0); never a pulse of its own beyond the first wait.
#[test]
fn above_the_bus_it_coasts_in_the_safe_state() {
    let m = Motor::load(std::path::Path::new(
        "packaging/motors/servo-400w-estun.json",
    ))
    .unwrap();
    let rated = m.n_rated_rpm() * std::f64::consts::TAU / 60.0;
    for safe in [SafeState::GatesOff, SafeState::ShortCircuit] {
        let mut s = setup(&m, false);
        let e_ll = 3f64.sqrt() * m.plant.psi_f * m.plant.pole_pairs as f64 * rated;
        s.inv.u_dc = 0.8 * e_ll;
        s.plant.omega0 = rated;
        s.drive.startup.flying_start = FlyingStart::Always;
        s.drive.startup.safe_state = safe;
        let mut sim = Sim::new(&s);
        let tr = sim.run(0.2, rated, true);
        let k = tr
            .iter()
            .position(|x| x.phase == StartupPhase::Coast)
            .expect("coast");
        let coast = &tr[k + 1..];
        assert!(
            coast.iter().all(|x| x.phase == StartupPhase::Coast),
            "{safe:?}"
        );
        let short = safe == SafeState::ShortCircuit;
        // shorted, the gates open for a look every fault_time
        let looks = coast.iter().filter(|x| x.pwm != short).count();
        eprintln!(
            "{safe:?}: coast from {:.4} s, {looks} samples of looking",
            tr[k].t
        );
        assert!(
            looks * 10 < coast.len(),
            "{safe:?}: {looks} of {}",
            coast.len()
        );
    }
}
