//! The scenarios of docs/design.md §7 as JSON, one object per line, for other masters (the FMPy
//! reproduction in `packaging/reproduce.py`): the definition (duration, u_dc, events, the
//! controller and plant parameters that differ from the FMUs' defaults, by FMU variable name)
//! and the in-process metrics of the same run, so that FMPy and in-process results can be put
//! side by side.
//!
//! ```text
//! cargo run --release --bin reference -- S1 S3 --observer all [--no-run]
//! ```

use ifsmo_fmu::numeric::ObserverKind;
use ifsmo_fmu::sim::reference_json::json;
use ifsmo_fmu::sim::{self, scenario::NAMES, Metrics, Scenario};
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut names = Vec::new();
    let mut kinds = vec![ObserverKind::Ifsmo];
    let mut run = true;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--observer" => {
                kinds = match args.next().as_deref() {
                    Some("IFSMO") => vec![ObserverKind::Ifsmo],
                    Some("FSMO") => vec![ObserverKind::Fsmo],
                    Some("SMO_LPF") => vec![ObserverKind::SmoLpf],
                    Some("all") => vec![
                        ObserverKind::Ifsmo,
                        ObserverKind::Fsmo,
                        ObserverKind::SmoLpf,
                    ],
                    _ => {
                        eprintln!("--observer IFSMO|FSMO|SMO_LPF|all");
                        return ExitCode::from(2);
                    }
                }
            }
            "--no-run" => run = false,
            "all" => names.extend(NAMES.iter().map(|s| s.to_string())),
            s if NAMES.contains(&s) => names.push(s.to_string()),
            _ => {
                eprintln!(
                    "usage: reference <{}|all>... [--observer K] [--no-run]",
                    NAMES.join("|")
                );
                return ExitCode::from(2);
            }
        }
    }
    for name in &names {
        for &kind in &kinds {
            let sc = Scenario::named(name, kind).expect("known name");
            let m = if run {
                match sim::run(&sc) {
                    Ok(tr) => Some(Metrics::compute(&sc, &tr)),
                    Err(e) => {
                        eprintln!("{name}: {e}");
                        return ExitCode::FAILURE;
                    }
                }
            } else {
                None
            };
            println!("{}", json(&sc, kind, m.as_ref()));
        }
    }
    ExitCode::SUCCESS
}
