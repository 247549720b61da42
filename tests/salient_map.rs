//! The salient zoo motors over the operating points (ignored, a measurement):
//! `cargo test --release --test salient_map -- --ignored --nocapture`.
//!
//! Every motor of `packaging/motors-salient`, the ideal inverter and the switched one (1 % of
//! the period dead time, compensated, 2 LSB of noise, offsets calibrated at standstill), 50 % and
//! 100 % of rated speed, no load and then rated torque: I/f start from an unknown angle (2.5 rad),
//! the load applied at 2.5 s. One line per run: mean speed error and largest angle error over
//! the last 0.25 s before the load and before the end, the lock flag over both windows, and the
//! longest time the flag was true with the angle more than 20° off (a false lock).
//! `SAL=NAME` runs one motor; `SAL_ROUND=1` runs their round twins (L_q = L_d, the drive told
//! `motor.L_s` alone), to tell the saliency's part from the inverter's; `SAL_P=name=value,...`
//! sets controller parameters (the switched runs keep the dead time and calibration);
//! `SAL_T=t0,t1,dt` prints a trace; `SAL_INV=ideal|real` runs one inverter.
use ifsmo_fmu::numeric::math::frames::wrap_pi;
use ifsmo_fmu::numeric::{Drive, DriveInputs, InverterModel, InverterPlant};
use ifsmo_fmu::sim::holdmap::setup_with;
use ifsmo_fmu::sim::zoo::Motor;

#[derive(Default)]
struct Window {
    sum: f64,
    n: usize,
    angle: f64,
    locked: bool,
}

impl Window {
    fn add(&mut self, speed: f64, angle: f64, locked: bool) {
        if self.n == 0 {
            self.locked = true;
        }
        self.sum += speed;
        self.n += 1;
        self.angle = self.angle.max(angle);
        self.locked &= locked;
    }
    fn show(&self, w: f64) -> String {
        format!(
            "{:+6.2} % {:5.2}° {}",
            100.0 * (self.sum / self.n.max(1) as f64 / w - 1.0),
            self.angle.to_degrees(),
            if self.locked { "locked" } else { "-" }
        )
    }
}

fn run(m: &Motor, real: bool, speed: f64, load: f64) -> String {
    // SAL_MODEL=textbook: the real inverter's blanking as the textbook model has it
    let model = match (real, std::env::var("SAL_MODEL").as_deref()) {
        (false, _) => InverterModel::Averaged,
        (true, Ok("textbook")) => InverterModel::Textbook,
        (true, _) => InverterModel::Switched,
    };
    // SAL_LSB=x: the sensor noise behind the real inverter (LSB rms, 2 by default)
    let lsb: f64 = std::env::var("SAL_LSB").map_or(2.0, |v| v.parse().expect("SAL_LSB: a number"));
    let mut s = setup_with(m, if real { lsb } else { 0.0 }, true, model).unwrap();
    // SAL_NODT=1: no blanking in the plant, none compensated (the PWM, sampling and noise alone)
    let no_blanking = !real || std::env::var("SAL_NODT").is_ok();
    if no_blanking {
        s.inv.dead_time = 0.0;
    }
    if !real {
        // nothing to compensate or calibrate
        s.sensor.lsb = 0.0;
        s.sensor.offset_abc = [0.0; 3];
    }
    // SAL_P=name=value,...: controller settings on top of the inverter's own
    let user = std::env::var("SAL_P").ok();
    if no_blanking || user.is_some() {
        let mut extra: Vec<(String, f64)> = match (real, no_blanking) {
            (false, _) => Vec::new(),
            (true, true) => vec![("control.offset_cal".to_string(), 2.0)],
            (true, false) => vec![
                ("control.dead_time".to_string(), s.drive.control.dead_time),
                ("control.dead_time_comp".to_string(), 1.0),
                ("control.offset_cal".to_string(), 2.0),
            ],
        };
        for kv in user.iter().flat_map(|v| v.split(',')) {
            let (k, x) = kv.split_once('=').expect("SAL_P: name=value,...");
            extra.push((k.to_string(), x.parse().expect("SAL_P: a number")));
        }
        s.drive = m.drive_params(s.drive.control.t_s, &extra).unwrap();
    }
    let t_s = s.drive.control.t_s;
    let mut drive = Drive::new(s.drive).unwrap();
    let mut sys = InverterPlant::new(s.plant, s.inv, s.sensor).unwrap();
    let w = speed * m.n_rated();
    let mut inp = DriveInputs {
        u_dc: s.inv.u_dc,
        speed_ref: w,
        ..Default::default()
    };
    let (mut u, mut duty, mut pwm) = ([0.0; 3], [0.5; 3], true);
    let (t_load, t_end) = (2.5, 4.0);
    let (mut before, mut after) = (Window::default(), Window::default());
    let (mut false_lock, mut run_fl, mut events) = (0.0f64, 0.0, 0);
    let n = (t_end / t_s) as usize;
    // SAL_T=t0,t1,dt: print a line every dt over [t0, t1) (s), and the events
    let trace: Option<(f64, f64, f64)> = std::env::var("SAL_T").ok().map(|v| {
        let x: Vec<f64> = v
            .split(',')
            .map(|y| y.parse().expect("SAL_T: t0,t1,dt"))
            .collect();
        (x[0], x[1], x[2])
    });
    for k in 0..n {
        let t = k as f64 * t_s;
        inp.i_abc = sys.i_meas();
        let out = *drive.step(&inp).unwrap();
        sys.set_pwm_enable(pwm);
        let tl = if t >= t_load {
            load * m.rated_torque
        } else {
            0.0
        };
        sys.step(u, duty, tl, t_s);
        (u, duty, pwm) = (out.u_abc, out.duty, out.pwm_enable);
        let sp = sys.plant.state().omega_m;
        let err = wrap_pi(out.theta_est - sys.plant.theta_e()).abs();
        if out.observer_locked && err > 20f64.to_radians() {
            run_fl += t_s;
            false_lock = false_lock.max(run_fl);
        } else {
            run_fl = 0.0;
        }
        if let Some(e) = out.event {
            events += 1;
            if trace.is_some() {
                eprintln!("  {t:.4} {:?} {:?}", e.kind, e.action);
            }
        }
        if let Some((t0, t1, dt)) = trace {
            if (t0..t1).contains(&t) && k % ((dt / t_s).round() as usize).max(1) == 0 {
                eprintln!(
                    "  {t:.4} {:?} w {sp:.2} w_est {:.2} err {:.1}° i_dq* {:.2} {:.2} i_dq {:.2} {:.2} e {:.1} locked {}",
                    out.startup_phase,
                    out.omega_est / m.plant.pole_pairs as f64,
                    err.to_degrees(),
                    out.i_dq_ref.d,
                    out.i_dq_ref.q,
                    out.i_dq.d,
                    out.i_dq.q,
                    out.e_ab_est.norm(),
                    out.observer_locked
                );
            }
        }
        if (t_load - 0.3..t_load - 0.05).contains(&t) {
            before.add(sp, err, out.observer_locked);
        }
        if t >= t_end - 0.25 {
            after.add(sp, err, out.observer_locked);
        }
    }
    format!(
        "{:28} {:5} {:4.0} % load {:3.0} %: no load {}  loaded {}  false lock {:.1} ms, {events} events",
        m.name,
        if real { "real" } else { "ideal" },
        100.0 * speed,
        100.0 * load,
        before.show(w),
        after.show(w),
        1e3 * false_lock
    )
}

#[test]
#[ignore = "a measurement: prints the salient motors' operating points"]
fn salient_map() {
    let only = std::env::var("SAL").ok();
    let mut files: Vec<_> = std::fs::read_dir("packaging/motors-salient")
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "json").then_some(p)
        })
        .collect();
    files.sort();
    for f in files {
        let mut m = Motor::load(&f).unwrap();
        if std::env::var("SAL_ROUND").is_ok() {
            (m.plant.l_d, m.plant.l_q) = (0.0, 0.0);
            m.nameplate
                .retain(|(k, _)| k != "motor.L_d" && k != "motor.L_q");
        }
        if only.as_deref().is_some_and(|o| o != m.name) {
            continue;
        }
        for real in [false, true] {
            let inv = std::env::var("SAL_INV").ok();
            if inv.is_some_and(|v| v != if real { "real" } else { "ideal" }) {
                continue;
            }
            for speed in [0.5, 1.0] {
                eprintln!("{}", run(&m, real, speed, 1.0));
            }
        }
    }
}
