//! The motor zoo (docs/motors.md): every motor of `packaging/motors/` with its nameplate only
//! (auto tuning, I/f start), 12 start angles and a step/load/reversal profile, judged on the
//! plant's true speed and angle.
//!
//! ```text
//! cargo run --release --bin zoo -- [--motors DIR] [--only NAME]... [--ts S]... [--out DIR]
//!     [--set NAME=VALUE]...   (a controller parameter after the nameplate, for studies)
//!     [--plan]                (print each run and its in-process end state as JSON lines)
//!     [--identify]            (startup.mode = identify with only p, i_rated, n_rated given;
//!                              the identified values are judged too; docs/commissioning.md)
//! ```
//! Default: every motor at T_s = 100 µs, and at 20 µs where the rated electrical frequency
//! exceeds 500 Hz; writes `DIR/results.csv`, `DIR/motors.md` and a trace CSV per motor
//! (`DIR/<motor>-<T_s>.csv`, the profile run) for the plots. Exit status 1 if any run fails.

use ifsmo_fmu::model::{controller::Controller, parse_assignment};
use ifsmo_fmu::sim::zoo::{run_one, runs, runs_identify, Motor, RunResult};
use ifsmo_fmu::sim::Event;
use std::io::Write;
use std::path::PathBuf;
use std::sync::mpsc;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut dir = PathBuf::from("packaging/motors");
    let mut out = PathBuf::from("target/zoo");
    let mut only: Vec<String> = Vec::new();
    let mut ts_list: Vec<f64> = Vec::new();
    let mut extra: Vec<(String, f64)> = Vec::new();
    let mut plan = false;
    let mut identify = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--motors" => dir = args.next().ok_or("--motors DIR")?.into(),
            "--out" => out = args.next().ok_or("--out DIR")?.into(),
            "--only" => only.push(args.next().ok_or("--only NAME")?),
            "--ts" => ts_list.push(args.next().ok_or("--ts S")?.parse()?),
            "--plan" => plan = true,
            "--identify" => identify = true,
            "--set" => extra.push(parse_assignment::<Controller>(
                &args.next().ok_or("--set NAME=VALUE")?,
            )?),
            _ => return Err(format!("unknown argument {a}").into()),
        }
    }
    std::fs::create_dir_all(&out)?;
    let motors: Vec<Motor> = Motor::load_dir(&dir)?
        .into_iter()
        .filter(|m| only.is_empty() || only.contains(&m.name))
        .collect();
    let mut jobs = Vec::new();
    for m in &motors {
        let list = if ts_list.is_empty() {
            let mut l = vec![100e-6];
            if m.f_e_rated() > 500.0 {
                l.push(20e-6);
            }
            l
        } else {
            ts_list.clone()
        };
        for t_s in list {
            let list = if identify {
                runs_identify(m, t_s, &extra)?
            } else {
                runs(m, t_s, &extra)?
            };
            for r in list {
                jobs.push(r);
            }
        }
    }
    if plan {
        // one JSON object per line: the run as a master would replay it, and the in-process
        // verdict and end state to compare an FMU co-simulation with
        for r in &jobs {
            let (tr, res) = run_one(r)?;
            let sc = &r.scenario;
            let events: Vec<String> = sc
                .events
                .iter()
                .map(|(t, e)| match e {
                    Event::Speed(v) => format!("[{t:?}, \"speed\", {v:?}]"),
                    Event::Load(v) => format!("[{t:?}, \"load\", {v:?}]"),
                })
                .collect();
            let k = tr.t.len() - 1;
            println!(
                "{{\"motor\": \"{}\", \"kind\": \"{}\", \"t_s\": {:?}, \"duration\": {:?}, \"theta0\": {:?}, \"events\": [{}], \"pass\": {}, \"i_peak_ratio\": {:?}, \"false_lock\": {:?}, \"n_end_rpm\": {:?}, \"theta_est_end\": {:?}, \"locked_end\": {}}}",
                r.motor,
                r.kind,
                r.t_s,
                sc.duration,
                sc.plant.theta0,
                events.join(", "),
                res.pass,
                res.i_peak_ratio,
                res.false_lock,
                tr.n[k],
                tr.theta_est[k],
                tr.locked[k]
            );
        }
        return Ok(());
    }
    let started = std::time::Instant::now();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let (tx, rx) = mpsc::channel();
    let queue = std::sync::Arc::new(std::sync::Mutex::new(
        jobs.into_iter().enumerate().collect::<Vec<_>>(),
    ));
    std::thread::scope(|s| {
        for _ in 0..threads {
            let (tx, queue, out) = (tx.clone(), queue.clone(), out.clone());
            s.spawn(move || loop {
                let job = queue.lock().unwrap().pop();
                let Some((i, r)) = job else { break };
                let res = run_one(&r).map(|(tr, res)| {
                    if r.kind.ends_with("profile") || !res.pass {
                        let tag = if r.kind.ends_with("profile") {
                            String::new()
                        } else {
                            format!("-{}", r.kind.replace(' ', "_"))
                        };
                        let name = format!("{}-{}us{tag}.csv", r.motor, (r.t_s * 1e6).round());
                        if let Ok(f) = std::fs::File::create(out.join(name)) {
                            let every = ((2e-4 / r.t_s).round() as usize).max(1);
                            let _ = tr.write_csv(&mut std::io::BufWriter::new(f), every);
                        }
                    }
                    res
                });
                let _ = tx.send((i, res));
            });
        }
        drop(tx);
    });
    let mut results: Vec<(usize, RunResult)> = Vec::new();
    for (i, r) in rx {
        results.push((i, r?));
    }
    results.sort_by_key(|x| x.0);
    let results: Vec<RunResult> = results.into_iter().map(|x| x.1).collect();

    // CSV: one row per run and segment
    let mut csv = std::fs::File::create(out.join("results.csv"))?;
    writeln!(
        csv,
        "motor,t_s,run,segment,n_ref_rpm,speed_err_pct,angle_err_rad,locked_at_end,i_peak_over_rated,false_lock_ms,restarts,pass"
    )?;
    for r in &results {
        for s in &r.segments {
            writeln!(
                csv,
                "{},{:e},{},{},{:.1},{:.4},{:.5},{},{:.3},{:.2},{},{}",
                r.motor,
                r.t_s,
                r.kind,
                s.label,
                s.n_ref,
                100.0 * s.speed_err,
                s.angle_err,
                s.locked_at_end,
                r.i_peak_ratio,
                r.false_lock * 1e3,
                r.restarts,
                r.pass
            )?;
        }
    }
    // Markdown: per motor and T_s, the starts summarised and the profile by segment
    let mut md = String::new();
    md.push_str("| motor | T_s | run | segment | n* (r/min) | max speed error | max angle error (rad) | locked | peak current / i_rated | longest false lock (ms) | restarts | pass |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut keys: Vec<(String, u64)> = Vec::new();
    for r in &results {
        let k = (r.motor.clone(), (r.t_s * 1e9) as u64);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for (motor, ts_ns) in &keys {
        let group: Vec<&RunResult> = results
            .iter()
            .filter(|r| &r.motor == motor && (r.t_s * 1e9) as u64 == *ts_ns)
            .collect();
        let starts: Vec<&&RunResult> = group
            .iter()
            .filter(|r| !r.kind.ends_with("profile"))
            .collect();
        let ts = format!("{} µs", *ts_ns as f64 / 1e3);
        if !starts.is_empty() {
            let sp = starts
                .iter()
                .map(|r| r.segments[0].speed_err)
                .fold(0.0, f64::max);
            let an = starts
                .iter()
                .map(|r| r.segments[0].angle_err)
                .fold(0.0, f64::max);
            let ip = starts.iter().map(|r| r.i_peak_ratio).fold(0.0, f64::max);
            let fl = starts.iter().map(|r| r.false_lock).fold(0.0, f64::max);
            let rs: usize = starts.iter().map(|r| r.restarts).sum();
            let locked = starts
                .iter()
                .filter(|r| r.segments[0].locked_at_end)
                .count();
            let pass = starts.iter().filter(|r| r.pass).count();
            md.push_str(&format!(
                "| {motor} | {ts} | {} starts (7.5°…337.5°) | start | {:.0} | {:.3} % | {:.4} | {locked}/{} | {:.2} | {:.1} | {rs} | {pass}/{} |\n",
                starts.len(),
                starts[0].segments[0].n_ref,
                100.0 * sp,
                an,
                starts.len(),
                ip,
                fl * 1e3,
                starts.len()
            ));
        }
        for r in group.iter().filter(|r| r.kind.ends_with("profile")) {
            for s in &r.segments {
                md.push_str(&format!(
                    "| {motor} | {ts} | profile | {} | {:.0} | {:.3} % | {:.4} | {} | {:.2} | {:.1} | {} | {} |\n",
                    s.label,
                    s.n_ref,
                    100.0 * s.speed_err,
                    s.angle_err,
                    if s.locked_at_end { "yes" } else { "no" },
                    r.i_peak_ratio,
                    r.false_lock * 1e3,
                    r.restarts,
                    if r.pass { "yes" } else { "**no**" }
                ));
            }
        }
    }
    std::fs::write(out.join("motors.md"), &md)?;
    print!("{md}");
    let failed: Vec<&RunResult> = results.iter().filter(|r| !r.pass).collect();
    for r in &failed {
        eprintln!(
            "FAIL {} {} T_s = {:e}: {}",
            r.motor,
            r.kind,
            r.t_s,
            r.failures.join("; ")
        );
    }
    eprintln!(
        "{} runs, {} passed, in {:.1} s wall ({} threads); results in {}",
        results.len(),
        results.len() - failed.len(),
        started.elapsed().as_secs_f64(),
        threads,
        out.display()
    );
    if !failed.is_empty() {
        std::process::exit(1);
    }
    Ok(())
}
