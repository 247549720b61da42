//! The motor zoo behind `cargo run --release --bin zoo` (docs/motors.md): the runs of every
//! motor and sample period ([`jobs`]), run on a pool of threads with their traces written
//! ([`run_all`]), the `results.csv` ([`results_csv`]) and `motors.md` ([`motors_md`]) they make,
//! and the JSON line of a run for a master to replay ([`plan_line`]). The runs and their
//! verdicts are [`crate::sim::zoo`]'s.

use crate::sim::zoo::{run_one, runs, runs_identify, Motor, RunResult, ZooRun};
use crate::sim::Event;
use std::path::Path;
use std::sync::mpsc;

/// Every run of every motor: at each of `ts_list`, or (empty) at T_s = 100 µs and also 20 µs
/// where the rated electrical frequency exceeds 500 Hz; self-commissioning runs if `identify`;
/// `extra` controller parameters after the nameplate.
pub fn jobs(
    motors: &[Motor],
    ts_list: &[f64],
    identify: bool,
    extra: &[(String, f64)],
) -> Result<Vec<ZooRun>, String> {
    let mut jobs = Vec::new();
    for m in motors {
        let list = if ts_list.is_empty() {
            let mut l = vec![100e-6];
            if m.f_e_rated() > 500.0 {
                l.push(20e-6);
            }
            l
        } else {
            ts_list.to_vec()
        };
        for t_s in list {
            let list = if identify {
                runs_identify(m, t_s, extra)?
            } else {
                runs(m, t_s, extra)?
            };
            for r in list {
                jobs.push(r);
            }
        }
    }
    Ok(jobs)
}

/// Run `r` and describe it as one JSON object: the run as a master would replay it, and the
/// in-process verdict and end state to compare an FMU co-simulation with.
pub fn plan_line(r: &ZooRun) -> Result<String, String> {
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
    Ok(format!(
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
    ))
}

/// Run every job on `threads` threads; the trace of every profile run and of every failed run
/// goes to `out` (`<motor>-<T_s in µs>us[-<kind>].csv`, a sample every 200 µs). The results in
/// the order of the jobs.
pub fn run_all(jobs: Vec<ZooRun>, out: &Path, threads: usize) -> Result<Vec<RunResult>, String> {
    let (tx, rx) = mpsc::channel();
    let queue = std::sync::Arc::new(std::sync::Mutex::new(
        jobs.into_iter().enumerate().collect::<Vec<_>>(),
    ));
    std::thread::scope(|s| {
        for _ in 0..threads {
            let (tx, queue, out) = (tx.clone(), queue.clone(), out.to_path_buf());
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
    Ok(results.into_iter().map(|x| x.1).collect())
}

/// `results.csv`: one row per run and segment.
pub fn results_csv(results: &[RunResult]) -> String {
    let mut csv = String::from(
        "motor,t_s,run,segment,n_ref_rpm,speed_err_pct,angle_err_rad,locked_at_end,i_peak_over_rated,false_lock_ms,restarts,pass\n",
    );
    for r in results {
        for s in &r.segments {
            csv.push_str(&format!(
                "{},{:e},{},{},{:.1},{:.4},{:.5},{},{:.3},{:.2},{},{}\n",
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
            ));
        }
    }
    csv
}

/// `motors.md`: per motor and T_s, the starts summarised and the profile by segment.
pub fn motors_md(results: &[RunResult]) -> String {
    let mut md = String::new();
    md.push_str("| motor | T_s | run | segment | n* (r/min) | max speed error | max angle error (rad) | locked | peak current / i_rated | longest false lock (ms) | restarts | pass |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut keys: Vec<(String, u64)> = Vec::new();
    for r in results {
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
    md
}
