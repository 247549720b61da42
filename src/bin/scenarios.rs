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

use ifsmo_fmu::model::{controller::Controller, parse_assignment, set_by_name};
use ifsmo_fmu::numeric::ObserverKind;
use ifsmo_fmu::sim::{
    self, scenario::NAMES, scenario::S8_ANGLES_DEG, Metrics, Scenario, StartupSummary,
};
use std::process::ExitCode;

fn parse_kind(s: &str) -> Option<Vec<ObserverKind>> {
    Some(match s.to_ascii_uppercase().as_str() {
        "IFSMO" => vec![ObserverKind::Ifsmo],
        "FSMO" => vec![ObserverKind::Fsmo],
        "SMO_LPF" | "SMO+LPF" => vec![ObserverKind::SmoLpf],
        "ALL" => vec![
            ObserverKind::Ifsmo,
            ObserverKind::Fsmo,
            ObserverKind::SmoLpf,
        ],
        _ => return None,
    })
}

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

fn fmt_opt_ms(x: Option<f64>) -> String {
    x.map_or("never".into(), |v| format!("{:.2}", v * 1e3))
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
    println!(
        "{:<5} {:<7} {:>5} {:>8} {:>9} {:>8} {:>9} {:>9} {:>9} {:>9} {:>8} {:>7}",
        "scen",
        "observer",
        "t[s]",
        "n*[rpm]",
        "conv[ms]",
        "fluct",
        "|dn|tr",
        "|dn|st",
        "ang_mean",
        "ang_max",
        "drop",
        "locked"
    );
    let mut runs: Vec<(Scenario, ObserverKind)> = Vec::new();
    for name in &names {
        for &kind in &kinds {
            if name == "S8" {
                // the S8 family: every initial angle, both directions
                for &n in &[1000.0, -1000.0] {
                    for &a in S8_ANGLES_DEG {
                        let mut sc = Scenario::s8(a, n);
                        sc.drive.observer.kind = kind;
                        runs.push((sc, kind));
                    }
                }
            } else {
                runs.push((Scenario::named(name, kind).expect("known name"), kind));
            }
        }
    }
    let mut summaries = Vec::new();
    for (mut sc, kind) in runs {
        {
            if !sets.is_empty() {
                let mut m = Controller {
                    params: sc.drive,
                    ..Default::default()
                };
                let a: Vec<(&str, f64)> = sets.iter().map(|(n, v)| (n.as_str(), *v)).collect();
                if let Err(e) = set_by_name(&mut m, &a) {
                    eprintln!("--set: {e}");
                    return ExitCode::from(2);
                }
                sc.drive = m.params;
            }
            if libm {
                sc.drive.control.kernels = ifsmo_fmu::numeric::Kernels::Libm;
            }
            let tr = match sim::run(&sc) {
                Ok(t) => t,
                Err(e) => {
                    eprintln!("{}: {e}", sc.name);
                    return ExitCode::FAILURE;
                }
            };
            let m = Metrics::compute(&sc, &tr);
            if sc.drive.startup.mode == ifsmo_fmu::numeric::StartupMode::IfRamp {
                summaries.push((
                    sc.name.clone(),
                    StartupSummary::compute(&tr),
                    tr.events.clone(),
                ));
            }
            for s in &m.segments {
                println!(
                    "{:<5} {:<7} {:>5.3} {:>8.1} {:>9} {:>8.3} {:>9.3} {:>9.3} {:>8.5}r {:>8.5}r {:>8.2} {:>7.2}",
                    sc.name,
                    format!("{kind:?}"),
                    s.t_start,
                    s.n_ref,
                    fmt_opt_ms(s.convergence),
                    s.fluctuation,
                    s.max_speed_err_transient,
                    s.max_speed_err_steady,
                    s.angle_err_mean,
                    s.angle_err_max,
                    s.max_drop,
                    s.locked_fraction
                );
            }
            if !m.finite {
                println!(
                    "{:<5} {:<7} diverged (non-finite values)",
                    sc.name,
                    format!("{kind:?}")
                );
            }
            if let Some(dir) = &csv_dir {
                std::fs::create_dir_all(dir).expect("create csv dir");
                let path = format!("{dir}/{}_{kind:?}.csv", sc.name);
                let mut f = std::io::BufWriter::new(std::fs::File::create(&path).expect("csv"));
                let every = ((1e-5 / sc.drive.control.t_s).round() as usize).max(1);
                tr.write_csv(&mut f, every).expect("write csv");
            }
        }
    }
    if !summaries.is_empty() {
        println!(
            "\nstart-up (if_ramp), true plant quantities: t_band = into the 2 % band for good, t_locked = locked for good, wrong = most negative dir*n after align, align = during align"
        );
        println!(
            "{:<9} {:>10} {:>10} {:>10} {:>10} {:>10} {:>8} {:>6}",
            "scen", "t_band[s]", "t_lock[s]", "t_cl[s]", "wrong", "align", "i_peak", "faults"
        );
        let f = |x: Option<f64>| x.map_or("never".into(), |v| format!("{v:.4}"));
        for (name, s, events) in &summaries {
            println!(
                "{:<9} {:>10} {:>10} {:>10} {:>10.2} {:>10.2} {:>8.2} {:>6}",
                name,
                f(s.t_band),
                f(s.t_locked),
                f(s.t_closed),
                s.wrong_way,
                s.align_excursion,
                s.i_peak,
                s.faults
            );
            for (t, e) in events {
                println!("          t = {t:.4} s: {e}");
            }
        }
    }
    ExitCode::SUCCESS
}
