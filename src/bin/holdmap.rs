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
//! (see `sim::holdmap::carrier`); the blanking time stays 1 % of the period, T_s is the carrier period.

use ifsmo_fmu::numeric::InverterModel;
use ifsmo_fmu::sim::holdmap_map::{load_motors, map, report, results_csv, trace, MapOptions};
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut only: Option<String> = None;
    let mut noise_lsb = 2.0;
    let mut out = PathBuf::from("target/holdmap");
    let mut trace_at: Option<(f64, f64, f64)> = None;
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
                trace_at = Some((x[0], x[1], x[2]));
            }
            _ => {
                eprintln!("holdmap: bad argument {a} (accepted: --only NAME, --lsb-noise X >= 0, --out DIR, --trace SPEED,LOAD,LOAD_AT, --no-offset-cal, --inverter switched|textbook)");
                return ExitCode::from(2);
            }
        }
    }
    let o = MapOptions {
        noise_lsb,
        offset_cal,
        model,
    };
    let motors = match load_motors("packaging/motors".as_ref(), only.as_deref()) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("holdmap: {e}");
            return ExitCode::from(2);
        }
    };
    if motors.is_empty() {
        eprintln!("holdmap: no motor named {}", only.unwrap_or_default());
        return ExitCode::from(2);
    }
    if let Some((sf, lf, t_load)) = trace_at {
        for m in &motors {
            let (tr, r) = match trace(m, o, sf, lf, t_load) {
                Ok(x) => x,
                Err(e) => {
                    eprintln!("holdmap: {e}");
                    return ExitCode::from(1);
                }
            };
            std::fs::create_dir_all(&out).expect("output directory");
            let path = out.join(format!("trace-{}.csv", m.name));
            std::fs::write(&path, tr).expect("write the trace");
            println!("{}: {:?} -> {}", m.name, r, path.display());
        }
        return ExitCode::SUCCESS;
    }
    let start = std::time::Instant::now();
    let rows = match map(&motors, o) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("holdmap: {e}");
            return ExitCode::from(1);
        }
    };
    std::fs::create_dir_all(&out).expect("output directory");
    std::fs::write(out.join("results.csv"), results_csv(&rows)).expect("write results.csv");
    let md = report(&rows, o, start.elapsed().as_secs_f64());
    std::fs::write(out.join("holdmap.md"), &md).expect("write holdmap.md");
    print!("{md}");
    ExitCode::SUCCESS
}
