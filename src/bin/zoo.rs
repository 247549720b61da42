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
use ifsmo_fmu::sim::zoo::{Motor, RunResult};
use ifsmo_fmu::sim::zoo_run::{jobs, motors_md, plan_line, results_csv, run_all};
use std::path::PathBuf;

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
    let jobs = jobs(&motors, &ts_list, identify, &extra)?;
    if plan {
        for r in &jobs {
            println!("{}", plan_line(r)?);
        }
        return Ok(());
    }
    let started = std::time::Instant::now();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let results = run_all(jobs, &out, threads)?;
    std::fs::write(out.join("results.csv"), results_csv(&results))?;
    let md = motors_md(&results);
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
