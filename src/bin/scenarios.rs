//! Run scenarios of docs/design.md §7 in process and print their metrics.
//!
//! ```text
//! cargo run --release --bin scenarios -- S1 S3 --observer IFSMO --csv target/traces
//! cargo run --release --bin scenarios -- all --observer all
//! cargo run --release --bin scenarios -- S2 --set pll.lambda0=5000 --set pll.shaping=paper
//! ```
//!
//! `--set NAME=VALUE` changes a controller parameter by its FMU name (enumerations by item name
//! or value) on top of the scenario's profile; values are range-checked as the FMU checks them.

use ifsmo_fmu::model::{controller::Controller, parse_assignment};
use ifsmo_fmu::numeric::ObserverKind;
use ifsmo_fmu::sim::scenario_table::{
    configure, has_startup, header, parse_kind, runs, segment_rows, startup_table,
};
use ifsmo_fmu::sim::{self, scenario::NAMES, Metrics, StartupSummary};
use std::process::ExitCode;

fn usage() -> ExitCode {
    eprintln!(
        "usage: scenarios <S1|S2|...|all>... [--observer IFSMO|FSMO|SMO_LPF|all] [--csv DIR]\n\
         \x20                [--set NAME=VALUE]... [--libm]\n\
         --libm: the libm reference kernels instead of the fast ones (verification)\n\
         scenarios: {}",
        NAMES.join(" ")
    );
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let mut names: Vec<String> = Vec::new();
    let mut kinds = vec![ObserverKind::Ifsmo];
    let mut csv_dir: Option<String> = None;
    let mut sets: Vec<(String, f64)> = Vec::new();
    let mut libm = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--observer" => match args.next().as_deref().and_then(parse_kind) {
                Some(k) => kinds = k,
                None => return usage(),
            },
            "--csv" => match args.next() {
                Some(d) => csv_dir = Some(d),
                None => return usage(),
            },
            "--set" => match args.next().as_deref().map(parse_assignment::<Controller>) {
                Some(Ok(a)) => sets.push(a),
                Some(Err(e)) => {
                    eprintln!("{e}");
                    return ExitCode::from(2);
                }
                None => return usage(),
            },
            "--libm" => libm = true,
            "-h" | "--help" => return usage(),
            "all" => names.extend(NAMES.iter().map(|s| s.to_string())),
            s if NAMES.contains(&s) => names.push(s.into()),
            _ => return usage(),
        }
    }
    if names.is_empty() {
        return usage();
    }
    print!("{}", header());
    let mut summaries = Vec::new();
    for (mut sc, kind) in runs(&names, &kinds) {
        if let Err(e) = configure(&mut sc, &sets, libm) {
            eprintln!("--set: {e}");
            return ExitCode::from(2);
        }
        let tr = match sim::run(&sc) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("{}: {e}", sc.name);
                return ExitCode::FAILURE;
            }
        };
        let m = Metrics::compute(&sc, &tr);
        if has_startup(&sc) {
            summaries.push((
                sc.name.clone(),
                StartupSummary::compute(&tr),
                tr.events.clone(),
            ));
        }
        print!("{}", segment_rows(&sc, kind, &m));
        if let Some(dir) = &csv_dir {
            std::fs::create_dir_all(dir).expect("create csv dir");
            let path = format!("{dir}/{}_{kind:?}.csv", sc.name);
            let mut f = std::io::BufWriter::new(std::fs::File::create(&path).expect("csv"));
            let every = ((1e-5 / sc.drive.control.t_s).round() as usize).max(1);
            tr.write_csv(&mut f, every).expect("write csv");
        }
    }
    print!("{}", startup_table(&summaries));
    ExitCode::SUCCESS
}
