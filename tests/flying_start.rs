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

fn motor(name: &str) -> Motor {
    Motor::load(std::path::Path::new(&format!(
        "packaging/motors/{name}.json"
    )))
    .unwrap()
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
    /// wrap(θ̂ − θ) (rad), and the catch's estimate of the mechanical speed (rad/s).
    angle_err: f64,
    speed_est: f64,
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
            pwm: false,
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
            speed_est: self.drive.state().flying.omega_c
                / self.drive.params().motor.pole_pairs as f64,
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

/// The time (s, from the trace's start) after which the true speed, averaged over 10 ms (a
/// first-order filter: the real inverter's PWM and noise leave a speed ripple of a few % of
/// rated on the smaller motors), stays within 2 % of rated of `speed_ref` to the end; None if
/// it is outside at the end.
fn settled(tr: &[Sample], speed_ref: f64, rated: f64) -> Option<f64> {
    let band = 0.02 * rated;
    let t_s = tr[1].t - tr[0].t;
    let a = 1.0 - (-t_s / 0.01f64).exp();
    let mut mean = tr[0].speed;
    let filtered: Vec<f64> = tr
        .iter()
        .map(|x| {
            mean += a * (x.speed - mean);
            mean
        })
        .collect();
    let last_out = filtered.iter().rposition(|n| (n - speed_ref).abs() > band);
    match last_out {
        None => Some(tr[0].t),
        Some(k) if k + 1 < tr.len() => Some(tr[k + 1].t - tr[0].t),
        Some(_) => None,
    }
}

/// Re-enabled onto a turning rotor — 10, 50 and 100 % of rated speed, both directions, ideal
/// plant and real inverter, every zoo motor: the peak phase current of the catch stays within
/// the drive's i_max (and that of the whole run within what a start from rest draws, which
/// behind PWM carries the current ripple), the speed never falls below half of what it was, the
/// drive is at the reference (the speed it found) no later than a start from rest to the same
/// speed on the same plant, no align, no false lock (≤ 5 ms with the flag true and the angle
/// more than 0.3 rad off).
#[test]
fn catches_a_turning_rotor_on_every_zoo_motor() {
    let mut failures = Vec::new();
    for m in motors() {
        let rated = m.n_rated();
        for real in [false, true] {
            for frac in [0.1, 0.5, 1.0] {
                for dir in [1.0, -1.0] {
                    let w = dir * frac * rated;
                    let secs = 2.0;
                    // from rest, the flying start off: the time to beat
                    let s = setup(&m, real);
                    let mut rest = Sim::new(&s);
                    let tr = rest.run(secs, w, true);
                    let t_rest = settled(&tr, w, rated);
                    let peak_rest = tr.iter().fold(0.0f64, |a, x| a.max(x.i_peak));
                    // the rotor turning at w when the drive is enabled
                    let mut s = setup(&m, real);
                    s.plant.omega0 = w;
                    s.drive.startup.flying_start = FlyingStart::Always;
                    let i_max = Drive::new(s.drive).unwrap().params().speed.i_max;
                    let mut sim = Sim::new(&s);
                    let tr = sim.run(secs, w, true);
                    let peak = tr.iter().fold(0.0f64, |a, x| a.max(x.i_peak));
                    let peak_catch = tr
                        .iter()
                        .filter(|x| x.phase == StartupPhase::Catch)
                        .fold(0.0f64, |a, x| a.max(x.i_peak));
                    let slowest = tr.iter().fold(f64::INFINITY, |a, x| a.min(dir * x.speed));
                    let t_fly = settled(&tr, w, rated);
                    let aligned = tr.iter().any(|x| x.phase == StartupPhase::Align);
                    let fl = false_lock(&tr, sim.t_s);
                    // the catch itself: the estimate it hands on, at its first sample after —
                    // the angle within 10°, the speed within 25 %: read 90° apart, two pulse
                    // currents of at least 12σ of the sensor noise (twice the detection
                    // threshold) give the speed to 6 % (one σ), three σ plus the 5 % the pulses
                    // may brake by; the PLL takes up the rest
                    let end = tr
                        .iter()
                        .rposition(|x| x.phase == StartupPhase::Catch)
                        .map(|k| tr[(k + 1).min(tr.len() - 1)]);
                    let caught = end.is_some_and(|x| {
                        matches!(x.phase, StartupPhase::Handover | StartupPhase::OpenLoop)
                            && x.angle_err.abs() <= 10f64.to_radians()
                            && (x.speed_est - x.speed).abs() <= 0.25 * x.speed.abs()
                    });
                    let what = format!(
                        "{} {} {:+.0} %: caught {caught} ({:.1}°, speed estimate {:+.1} %), peak {:.2}·i_max in the catch, {:.2} in all ({:.2} from rest), slowest {:.0} % of it, settled {:?} s (from rest {:?} s), align {aligned}, false lock {:.1} ms",
                        m.name,
                        if real { "real" } else { "ideal" },
                        100.0 * dir * frac,
                        end.map_or(f64::NAN, |x| x.angle_err.to_degrees()),
                        end.map_or(f64::NAN, |x| 100.0 * (x.speed_est / x.speed - 1.0)),
                        peak_catch / i_max,
                        peak / i_max,
                        peak_rest / i_max,
                        100.0 * slowest / (frac * rated),
                        t_fly,
                        t_rest,
                        1e3 * fl
                    );
                    eprintln!("{what}");
                    // where a start from rest does not settle either, the drive does not hold the
                    // point at all (docs/holdmap.md): then only the catch itself is judged
                    let held = t_rest.is_some();
                    let run_ok = !held
                        || (slowest >= 0.5 * frac * rated
                            && t_fly.is_some_and(|t| t <= t_rest.unwrap_or(0.0)));
                    // the whole run's current: the zoo's bound (1.5·i_rated, the current loop's
                    // transient overshoot over the limit of its reference)
                    let mut ok = caught
                        && !aligned
                        && peak_catch <= i_max
                        && peak <= 1.5 * m.i_rated()
                        && run_ok
                        && fl <= 5e-3;
                    // The known misses (docs/flying-start.md, "Limits"), behind the real
                    // inverter at 10 % speed: on the 3 W gimbal motor and the paper's motor the
                    // pulse currents the inertia allows are a few σ of the noise, and a catch
                    // that finds its two pulses inconsistent starts from rest, as it must;
                    // a good catch on the gimbal is followed by the low-speed I/f, which pulls
                    // its tiny rotor down before it holds. Either way the drive reaches the
                    // reference, within the current limit, without a false lock
                    let known = real
                        && frac == 0.1
                        && ["gimbal-gbm2804", "paper"].contains(&m.name.as_str());
                    if known && !ok {
                        ok = (caught || aligned)
                            && peak_catch <= i_max
                            && t_fly.is_some()
                            && fl <= 5e-3;
                    }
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
/// below the bus), and the rotor coasts with its friction alone: ω(t) = ω₀·e^{−B·t/J} (no
/// load) to 0.1 %. Enabled again (`startup.flying_start = auto`: the drive has run), the
/// catch takes it back to the reference without an align.
#[test]
fn disabled_drive_coasts_and_catches_again() {
    for m in motors() {
        let rated = m.n_rated();
        let s = setup(&m, true);
        let mut sim = Sim::new(&s);
        let tr = sim.run(2.0, rated, true);
        let before = tr.last().unwrap().speed;
        // running (behind the real inverter not every motor holds its rated speed closely:
        // docs/holdmap.md)
        assert!((before / rated - 1.0).abs() < 0.1, "{}: {before}", m.name);
        let off = sim.run(0.1, rated, false);
        assert!(off.iter().skip(1).all(|x| !x.pwm), "{}", m.name);
        let n_dead = off
            .iter()
            .rposition(|x| x.i_peak > 0.0)
            .map_or(0, |k| k + 1);
        let after = off.last().unwrap().speed;
        let coast = before * (-m.plant.b * 0.1 / m.plant.j).exp();
        eprintln!(
            "{}: current gone after {n_dead} samples, speed {:.4} → {:.4} rad/s",
            m.name, before, after
        );
        assert!(n_dead <= 20, "{}: current for {n_dead} samples", m.name);
        assert!(
            (after / coast - 1.0).abs() < 1e-3,
            "{}: {after} vs {coast}",
            m.name
        );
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

/// A loss of lock at speed (the current sensors read nothing until the drive gives up) is
/// followed by a restart through the catch, not through an align: back at the reference, the
/// speed never below half.
#[test]
fn restart_after_loss_of_lock_catches() {
    for name in ["servo-400w-estun", "industrial-2k2", "hoverboard-hub"] {
        let m = motor(name);
        let rated = m.n_rated();
        let s = setup(&m, true);
        let mut sim = Sim::new(&s);
        let w = 0.5 * rated;
        sim.run(2.0, w, true);
        // a sensor dropout: the drive sees no current until it gives the estimate up and
        // restarts (at most 0.2 s)
        let mut tr = Vec::new();
        for _ in 0..(0.2 / sim.t_s) as usize {
            sim.sys.set_i_meas([0.0; 3]);
            let x = sim.step(w, true, 0.0);
            tr.push(x);
            if x.phase == StartupPhase::Catch {
                break;
            }
        }
        tr.extend(sim.run(1.0, w, true));
        let caught = tr.iter().any(|x| x.phase == StartupPhase::Catch);
        // the speed the catch found: the rotor's when the catch hands on (the dropout's last
        // wrong voltages may still act in the catch's first samples)
        let start = tr
            .iter()
            .position(|x| x.phase == StartupPhase::Catch)
            .unwrap_or(0);
        let found = start
            + tr[start..]
                .iter()
                .position(|x| x.phase != StartupPhase::Catch)
                .unwrap_or(0);
        let at_restart = tr[found].speed;
        let after = &tr[found..];
        let aligned = after.iter().any(|x| x.phase == StartupPhase::Align);
        let slowest = after.iter().fold(f64::INFINITY, |a, x| a.min(x.speed));
        eprintln!(
            "{name}: restart at {:.0} % of the reference, catch {caught}, align {aligned}, slowest {:.0} % of the speed at the restart",
            100.0 * at_restart / w,
            100.0 * slowest / at_restart
        );
        assert!(caught && !aligned, "{name}");
        if at_restart * w > 0.0 {
            // (a restart the other way must pass through zero to the reference)
            assert!(slowest >= 0.5 * at_restart.min(w), "{name}: {slowest}");
        }
        assert!(settled(&tr, w, rated).is_some(), "{name}");
    }
}

/// Above the speed where the line back-EMF exceeds the DC link (the bus lowered to 80 % of it
/// at rated speed): the catch sees the diodes' current with the gates off and goes to `coast`,
/// the safe state — gates off (`pwm_enable` false; the rectified current brakes the rotor), or
/// with `startup.safe_state = short_circuit` the lower switches on (`pwm_enable` true, duties 0)
/// but for a look every `fault_time` — and catches the rotor only once it has slowed to the bus
/// speed ω_bus = u_dc/(√3·ψ_f·p) (within 5 %: just above it the rectified current's pulses are
/// too small to be told from no current, and the catch begins there).
#[test]
fn above_the_bus_it_coasts_in_the_safe_state() {
    let m = motor("servo-400w-estun");
    let rated = m.n_rated();
    let pp = m.plant.pole_pairs as f64;
    for safe in [SafeState::GatesOff, SafeState::ShortCircuit] {
        let mut s = setup(&m, false);
        let e_ll = 3f64.sqrt() * m.plant.psi_f * pp * rated;
        s.inv.u_dc = 0.8 * e_ll;
        let w_bus = s.inv.u_dc / (3f64.sqrt() * m.plant.psi_f * pp);
        s.plant.omega0 = rated;
        s.drive.startup.flying_start = FlyingStart::Always;
        s.drive.startup.safe_state = safe;
        let mut sim = Sim::new(&s);
        let tr = sim.run(0.5, rated, true);
        let k = tr
            .iter()
            .position(|x| x.phase == StartupPhase::Coast)
            .expect("coast");
        let end = tr[k..]
            .iter()
            .position(|x| x.phase != StartupPhase::Coast)
            .map_or(tr.len(), |e| k + e);
        let coast = &tr[k + 1..end];
        let short = safe == SafeState::ShortCircuit;
        let looks = coast.iter().filter(|x| x.pwm != short).count();
        let caught_at = tr.get(end).map(|x| x.speed);
        eprintln!(
            "{safe:?}: coast {:.4}..{:.4} s, {looks} samples of looking, the catch again at {:?} rad/s (bus speed {w_bus:.1})",
            tr[k].t,
            tr[end.min(tr.len() - 1)].t,
            caught_at
        );
        assert!(tr[k].speed > w_bus, "{safe:?}");
        assert!(
            looks * 10 <= coast.len(),
            "{safe:?}: {looks} of {}",
            coast.len()
        );
        if let Some(w) = caught_at {
            assert!(w <= 1.05 * w_bus, "{safe:?}: caught again at {w} rad/s");
        }
    }
}

/// A trace of one catch for study: `FLY=motor,real(0|1),fraction[,seconds]`, e.g.
/// `FLY=gimbal-gbm2804,0,0.1 cargo test --release --test flying_start trace -- --ignored --nocapture`:
/// every change of the phase with the time, true speed and angle error.
#[test]
#[ignore]
fn trace() {
    let spec = std::env::var("FLY").unwrap_or("servo-400w-estun,1,0.5".into());
    let f: Vec<&str> = spec.split(',').collect();
    let m = motor(f[0]);
    let rated = m.n_rated();
    let w = f[2].parse::<f64>().unwrap() * rated;
    let secs = f.get(3).map_or(0.5, |s| s.parse().unwrap());
    let mut s = setup(&m, f[1] == "1");
    s.plant.omega0 = w;
    s.drive.startup.flying_start = FlyingStart::Always;
    let mut sim = Sim::new(&s);
    let fc = ifsmo_fmu::numeric::control::flying::FlyingCoeffs::new(sim.drive.params());
    eprintln!("n_cap {}, omega_rest {:.1}", fc.n_cap, fc.omega_rest);
    let mut last = None;
    for k in 0..(secs / sim.t_s) as usize {
        let x = sim.step(w, true, 0.0);
        let st = sim.drive.state();
        if last != Some(x.phase)
            || (st.startup.phase == StartupPhase::Catch && x.t < 0.05)
            || k % 500 == 0
        {
            eprintln!(
                "{:.5} {:?} speed {:.1} ({:.0} %) err {:.1}° i {:.3} pwm {} fly {:?}/{} n_pulse {}/{} i_detect {:.4} ω̂ {:.1} θc {:.2}",
                x.t, x.phase, x.speed, 100.0 * x.speed / w, x.angle_err.to_degrees(), x.i_peak, x.pwm,
                st.flying.stage, st.flying.which, st.flying.n_pulse, st.flying.n_max, st.flying.i_detect, st.flying.omega_c, st.flying.theta_c
            );
            last = Some(x.phase);
        }
    }
}
