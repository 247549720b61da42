//! Where the drive holds behind a real inverter (docs/holdmap.md): every motor of
//! `packaging/motors/` from its nameplate (auto tuning, I/f start from an unknown angle, restart
//! on loss of lock), on the switched inverter with blanking, a 12-bit ADC and its noise, at
//! 10 %, 50 % and 100 % of rated speed with no load, half and full rated torque, and started from
//! rest against 30 % and 50 % of rated torque. Judged on the plant's true speed and angle.
//!
//!     cargo run --release --bin holdmap -- [--only NAME] [--lsb-noise 2] [--out target/holdmap]
//!         [--trace SPEED,LOAD,LOAD_AT] [--no-offset-cal] [--inverter switched|textbook]
//!
//! `--trace` runs one operating point per motor instead (speed and load as fractions of rated,
//! the load applied from LOAD_AT s) and writes `trace-NAME.csv` every 10th sample;
//! `--no-offset-cal` runs the drive without its current-sensor offset calibration (the sensors'
//! per-phase offsets are there either way).
//! Writes `results.csv` (one row per operating point) and `holdmap.md` (a table per motor and
//! the lowest speed held at rated torque). The carrier is 10 kHz unless the motor needs more
//! (see [`carrier`]); the blanking time stays 1 % of the period, T_s is the carrier period.

use ifsmo_fmu::numeric::InverterModel;
use ifsmo_fmu::sim::holdmap::{held, held_open_loop, run, setup_with, Run, Window};
use ifsmo_fmu::sim::zoo::Motor;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

struct Row {
    motor: String,
    f_pwm: f64,
    case: String,
    speed_frac: f64,
    load_frac: f64,
    w: Window,
    run_min_speed_pct: f64,
    events: usize,
    stopped: bool,
    held: bool,
    /// The speed held in the low-speed I/f (the flag false there).
    held_open_loop: bool,
}

const SPEEDS: [f64; 3] = [0.1, 0.5, 1.0];

fn motor_rows(
    m: &Motor,
    noise_lsb: f64,
    offset_cal: bool,
    model: InverterModel,
) -> Result<Vec<Row>, String> {
    let s = setup_with(m, noise_lsb, offset_cal, model)?;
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

fn main() -> ExitCode {
    let mut only: Option<String> = None;
    let mut noise_lsb = 2.0;
    let mut out = PathBuf::from("target/holdmap");
    let mut trace: Option<(f64, f64, f64)> = None;
    let mut offset_cal = true;
    let mut model = InverterModel::Switched;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--no-offset-cal" {
            offset_cal = false;
            continue;
        }
        let v = args.next();
        match (a.as_str(), v) {
            ("--only", Some(v)) => only = Some(v),
            ("--lsb-noise", Some(v)) if v.parse::<f64>().is_ok_and(|x| x >= 0.0) => {
                noise_lsb = v.parse().unwrap()
            }
            ("--out", Some(v)) => out = v.into(),
            ("--inverter", Some(v)) if v == "switched" || v == "textbook" => {
                model = if v == "switched" {
                    InverterModel::Switched
                } else {
                    InverterModel::Textbook
                }
            }
            ("--trace", Some(v)) => {
                let x: Vec<f64> = v.split(',').filter_map(|x| x.parse().ok()).collect();
                if x.len() != 3 {
                    eprintln!("holdmap: --trace {v}: give SPEED,LOAD,LOAD_AT (fractions of rated, s), e.g. 0.5,0.5,2.5");
                    return ExitCode::from(2);
                }
                trace = Some((x[0], x[1], x[2]));
            }
            _ => {
                eprintln!("holdmap: bad argument {a} (accepted: --only NAME, --lsb-noise X >= 0, --out DIR, --trace SPEED,LOAD,LOAD_AT, --no-offset-cal, --inverter switched|textbook)");
                return ExitCode::from(2);
            }
        }
    }
    let mut motors = Vec::new();
    let mut paths: Vec<_> = std::fs::read_dir("packaging/motors")
        .expect("run from the repository root")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    for p in paths {
        let m = match Motor::load(&p) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("holdmap: {}: {e}", p.display());
                return ExitCode::from(2);
            }
        };
        if only.as_ref().is_none_or(|o| *o == m.name) {
            motors.push(m);
        }
    }
    if motors.is_empty() {
        eprintln!("holdmap: no motor named {}", only.unwrap_or_default());
        return ExitCode::from(2);
    }
    if let Some((sf, lf, t_load)) = trace {
        for m in &motors {
            let s = match setup_with(m, noise_lsb, offset_cal, model) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("holdmap: {e}");
                    return ExitCode::from(1);
                }
            };
            let mut tr = String::from("t,phase,n,n_est,angle_err,locked,i_d,i_q,i_d_ref,i_q_ref\n");
            let t_rated = m.rated_torque;
            let r = run(
                &s,
                m,
                sf * m.n_rated_rpm(),
                3.0,
                |t| if t >= t_load { lf * t_rated } else { 0.0 },
                &[],
                Some(&mut tr),
            );
            std::fs::create_dir_all(&out).expect("output directory");
            let path = out.join(format!("trace-{}.csv", m.name));
            std::fs::write(&path, tr).expect("write the trace");
            println!(
                "{}: {:?} -> {}",
                m.name,
                r.map(|r| (r.events, r.stopped, r.min_speed_pct)),
                path.display()
            );
        }
        return ExitCode::SUCCESS;
    }
    let start = std::time::Instant::now();
    let results: Vec<Result<Vec<Row>, String>> = std::thread::scope(|sc| {
        let chunks: Vec<Vec<&Motor>> = (0..2)
            .map(|i| motors.iter().skip(i).step_by(2).collect())
            .collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|ms| {
                sc.spawn(move || {
                    ms.into_iter()
                        .map(|m| motor_rows(m, noise_lsb, offset_cal, model))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let mut rows = Vec::new();
    for r in results {
        match r {
            Ok(mut r) => rows.append(&mut r),
            Err(e) => {
                eprintln!("holdmap: {e}");
                return ExitCode::from(1);
            }
        }
    }
    rows.sort_by(|a, b| a.motor.cmp(&b.motor));
    std::fs::create_dir_all(&out).expect("output directory");
    let mut csv = String::from("motor,f_pwm_hz,case,speed_frac,load_frac,mean_err_pct,fluct_pct_rated,angle_max_deg,locked,min_speed_pct_rated,events,stopped,held,held_open_loop\n");
    for r in &rows {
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
    std::fs::write(out.join("results.csv"), csv).expect("write results.csv");
    let md = report(
        &rows,
        noise_lsb,
        start.elapsed().as_secs_f64(),
        offset_cal,
        model,
    );
    std::fs::write(out.join("holdmap.md"), &md).expect("write holdmap.md");
    print!("{md}");
    ExitCode::SUCCESS
}

fn report(
    rows: &[Row],
    noise_lsb: f64,
    wall: f64,
    offset_cal: bool,
    model: InverterModel,
) -> String {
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
