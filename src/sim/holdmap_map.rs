//! The hold map behind `cargo run --release --bin holdmap` (docs/holdmap.md): every motor at
//! 10 %, 50 % and 100 % of rated speed with no load, half and full rated torque, and started from
//! rest against 30 % and 50 % of rated torque ([`motor_rows`], two motors at a time in
//! [`map`]); its `results.csv` ([`results_csv`]) and `holdmap.md` ([`report`]); and the one
//! operating point per motor of `--trace` ([`trace`]). The operating points themselves are
//! [`crate::sim::holdmap`]'s.

use crate::numeric::InverterModel;
use crate::sim::holdmap::{held, held_open_loop, run, setup_with, Run, Window};
use crate::sim::zoo::Motor;
use std::fmt::Write as _;
use std::path::Path;

/// How the map is run: the ADC noise, the drive's offset calibration, the inverter model.
#[derive(Clone, Copy, Debug)]
pub struct MapOptions {
    /// Current-sensor noise (LSB rms).
    pub noise_lsb: f64,
    /// The drive's current-sensor offset calibration on.
    pub offset_cal: bool,
    pub model: InverterModel,
}

/// One operating point's verdict.
pub struct Row {
    pub motor: String,
    pub f_pwm: f64,
    pub case: String,
    pub speed_frac: f64,
    pub load_frac: f64,
    pub w: Window,
    pub run_min_speed_pct: f64,
    pub events: usize,
    pub stopped: bool,
    pub held: bool,
    /// The speed held in the low-speed I/f (the flag false there).
    pub held_open_loop: bool,
}

/// The running speeds, fractions of rated.
pub const SPEEDS: [f64; 3] = [0.1, 0.5, 1.0];

/// Every operating point of one motor.
pub fn motor_rows(m: &Motor, o: MapOptions) -> Result<Vec<Row>, String> {
    let s = setup_with(m, o.noise_lsb, o.offset_cal, o.model)?;
    let t_rated = m.rated_torque;
    let mut rows = Vec::new();
    let mut push = |case: &str, sf: f64, lf: f64, w: Window, r: &Run, ok: bool| {
        rows.push(Row {
            motor: m.name.clone(),
            f_pwm: s.inv.f_pwm,
            case: case.into(),
            speed_frac: sf,
            load_frac: lf,
            w,
            run_min_speed_pct: r.min_speed_pct,
            events: r.events,
            stopped: r.stopped,
            held: ok,
            held_open_loop: held_open_loop(&w) && r.min_speed_pct >= -5.0,
        });
    };
    // running: no load, then the load step at 2.5 s (windows 2.3–2.5 s and 2.8–3.0 s)
    for sf in SPEEDS {
        let n_ref = sf * m.n_rated_rpm();
        for lf in [0.5, 1.0] {
            let r = run(
                &s,
                m,
                n_ref,
                3.0,
                |t| if t >= 2.5 { lf * t_rated } else { 0.0 },
                &[(2.3, 2.5), (2.8, 3.0)],
                None,
            )?;
            if lf == 0.5 {
                push(
                    "running",
                    sf,
                    0.0,
                    r.windows[0],
                    &r,
                    held(&r.windows[0], sf),
                );
            }
            push("running", sf, lf, r.windows[1], &r, held(&r.windows[1], sf));
        }
    }
    // started from rest against an active load: at speed within 3 s, never backwards by more
    // than 5 % of rated speed
    for lf in [0.3, 0.5] {
        let n_ref = 0.5 * m.n_rated_rpm();
        let r = run(&s, m, n_ref, 3.0, |_| lf * t_rated, &[(2.8, 3.0)], None)?;
        let ok = held(&r.windows[0], 0.5) && r.min_speed_pct >= -5.0;
        push("loaded start", 0.5, lf, r.windows[0], &r, ok);
    }
    Ok(rows)
}

/// The motors of `dir` (`*.json`, in the order of their file names), `only` the one named so
/// if given; an error names the file.
pub fn load_motors(dir: &Path, only: Option<&str>) -> Result<Vec<Motor>, String> {
    let mut motors = Vec::new();
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .expect("run from the repository root")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    for p in paths {
        let m = Motor::load(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        if only.is_none_or(|o| o == m.name) {
            motors.push(m);
        }
    }
    Ok(motors)
}

/// The map of every motor, on two threads (every other motor each); the rows by motor name.
pub fn map(motors: &[Motor], o: MapOptions) -> Result<Vec<Row>, String> {
    let results: Vec<Result<Vec<Row>, String>> = std::thread::scope(|sc| {
        let chunks: Vec<Vec<&Motor>> = (0..2)
            .map(|i| motors.iter().skip(i).step_by(2).collect())
            .collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|ms| {
                sc.spawn(move || ms.into_iter().map(|m| motor_rows(m, o)).collect::<Vec<_>>())
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let mut rows = Vec::new();
    for r in results {
        rows.append(&mut r?);
    }
    rows.sort_by(|a, b| a.motor.cmp(&b.motor));
    Ok(rows)
}

/// How a traced run ended: its supervision events, whether it stopped, its lowest speed (% of
/// rated).
pub type TraceEnd = (usize, bool, f64);

/// One run per motor at `speed_frac` of rated speed with `load_frac` of rated torque from
/// `t_load` s: the trace every 10th sample (CSV) and the run's events, stop and lowest speed.
pub fn trace(
    m: &Motor,
    o: MapOptions,
    speed_frac: f64,
    load_frac: f64,
    t_load: f64,
) -> Result<(String, Result<TraceEnd, String>), String> {
    let s = setup_with(m, o.noise_lsb, o.offset_cal, o.model)?;
    let mut tr =
        String::from("t,phase,n,n_est,angle_err,locked,i_d,i_q,i_d_ref,i_q_ref,speed_scale\n");
    let t_rated = m.rated_torque;
    let r = run(
        &s,
        m,
        speed_frac * m.n_rated_rpm(),
        3.0,
        |t| {
            if t >= t_load {
                load_frac * t_rated
            } else {
                0.0
            }
        },
        &[],
        Some(&mut tr),
    );
    Ok((tr, r.map(|r| (r.events, r.stopped, r.min_speed_pct))))
}

/// `results.csv`: one row per operating point.
pub fn results_csv(rows: &[Row]) -> String {
    let mut csv = String::from("motor,f_pwm_hz,case,speed_frac,load_frac,mean_err_pct,fluct_pct_rated,angle_max_deg,locked,min_speed_pct_rated,events,stopped,held,held_open_loop\n");
    for r in rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{:.4},{:.4},{:.3},{},{:.3},{},{},{},{}",
            r.motor,
            r.f_pwm,
            r.case,
            r.speed_frac,
            r.load_frac,
            r.w.mean_err_pct,
            r.w.fluct_pct,
            r.w.angle_deg,
            r.w.locked,
            r.run_min_speed_pct,
            r.events,
            r.stopped,
            r.held,
            r.held_open_loop
        );
    }
    csv
}

/// `holdmap.md`: the conditions, a table of every operating point and the lowest speed each
/// motor holds at rated torque (`wall`: the run's wall-clock time, s).
pub fn report(rows: &[Row], o: MapOptions, wall: f64) -> String {
    let (noise_lsb, offset_cal, model) = (o.noise_lsb, o.offset_cal, o.model);
    let mut s = String::new();
    let held = rows.iter().filter(|r| r.held).count();
    let held_ol = rows.iter().filter(|r| r.held_open_loop).count();
    let _ = writeln!(
        s,
        "# Hold map behind the {} inverter{}",
        if model == InverterModel::Switched {
            "switched"
        } else {
            "textbook-average"
        },
        if offset_cal {
            ""
        } else {
            " (offset calibration off)"
        }
    );
    let _ = writeln!(
        s,
        "\n\n\nBlanking 1 % of the carrier period (compensated), 12-bit ADC over ±2·i_max, {noise_lsb} LSB rms noise, per-phase sensor offsets +1 % / −0.6 % / 0 of the ADC range, T_s = carrier period, nameplate and auto tuning, I/f start from θ0 = 2.5 rad. {held} of {} points held in closed loop, {held_ol} more with the speed held in the low-speed I/f (flag false) ({wall:.0} s wall, `cargo run --release --bin holdmap`).\n",
        rows.len()
    );
    let _ = writeln!(s, "| motor | carrier | case | speed | load | held | mean err | fluct. (% rated) | angle max | locked | lowest speed (% rated) | events |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {:.0} kHz | {} | {:.0} % | {:.0} % | {} | {:+.2} % | {:.2} | {:.1}° | {} | {:.1} | {}{} |",
            r.motor,
            r.f_pwm / 1e3,
            r.case,
            100.0 * r.speed_frac,
            100.0 * r.load_frac,
            if r.held {
                "yes"
            } else if r.held_open_loop {
                "in I/f"
            } else {
                "**no**"
            },
            r.w.mean_err_pct,
            r.w.fluct_pct,
            r.w.angle_deg,
            if r.w.locked { "yes" } else { "no" },
            r.run_min_speed_pct,
            r.events,
            if r.stopped { ", stopped" } else { "" }
        );
    }
    let _ = writeln!(
        s,
        "\n| motor | lowest speed held at rated torque |\n|---|---|"
    );
    let mut names: Vec<&str> = rows.iter().map(|r| r.motor.as_str()).collect();
    names.dedup();
    for n in names {
        let low = rows
            .iter()
            .filter(|r| r.motor == n && r.case == "running" && r.load_frac == 1.0 && r.held)
            .map(|r| r.speed_frac)
            .fold(f64::INFINITY, f64::min);
        let text = if low.is_finite() {
            format!("{:.0} % of rated", 100.0 * low)
        } else {
            "none of 10, 50, 100 %".into()
        };
        let _ = writeln!(s, "| {n} | {text} |");
    }
    s
}
