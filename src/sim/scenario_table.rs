//! The tables behind `cargo run --release --bin scenarios`: which runs a list of scenario names
//! and observers makes ([`runs`], the S8 family expanded), a parameter change on top of a
//! scenario's profile ([`configure`]), one line per segment of a run's metrics
//! ([`segment_rows`]) and the start-up table of the I/f runs ([`startup_table`]).

use crate::model::{controller::Controller, set_by_name};
use crate::numeric::FaultEvent;
use crate::numeric::{Kernels, ObserverKind, StartupMode};
use crate::sim::{scenario::S8_ANGLES_DEG, Metrics, Scenario, StartupSummary};
use std::fmt::Write as _;

/// The observer kinds an `--observer` argument names (`all`: every kind), case-insensitive.
pub fn parse_kind(s: &str) -> Option<Vec<ObserverKind>> {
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

/// Every run of `names` (known scenario names; S8: every initial angle, both directions) with
/// each of `kinds`, in that order.
pub fn runs(names: &[String], kinds: &[ObserverKind]) -> Vec<(Scenario, ObserverKind)> {
    let mut runs = Vec::new();
    for name in names {
        for &kind in kinds {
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
    runs
}

/// Set the controller parameters `sets` (by FMU name, range-checked as the FMU checks them) on
/// top of the scenario's profile, and the libm reference kernels if `libm`.
pub fn configure(sc: &mut Scenario, sets: &[(String, f64)], libm: bool) -> Result<(), String> {
    if !sets.is_empty() {
        let mut m = Controller {
            params: sc.drive,
            ..Default::default()
        };
        let a: Vec<(&str, f64)> = sets.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        set_by_name(&mut m, &a).map_err(|e| e.to_string())?;
        sc.drive = m.params;
    }
    if libm {
        sc.drive.control.kernels = Kernels::Libm;
    }
    Ok(())
}

fn fmt_opt_ms(x: Option<f64>) -> String {
    x.map_or("never".into(), |v| format!("{:.2}", v * 1e3))
}

/// The heading of [`segment_rows`]' columns, one line.
pub fn header() -> String {
    format!(
        "{:<5} {:<7} {:>5} {:>8} {:>9} {:>8} {:>9} {:>9} {:>9} {:>9} {:>8} {:>7}\n",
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
    )
}

/// One line per segment of a run's metrics, and one more if the run diverged.
pub fn segment_rows(sc: &Scenario, kind: ObserverKind, m: &Metrics) -> String {
    let mut out = String::new();
    for s in &m.segments {
        let _ = writeln!(
            out,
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
        let _ = writeln!(
            out,
            "{:<5} {:<7} diverged (non-finite values)",
            sc.name,
            format!("{kind:?}")
        );
    }
    out
}

/// Whether a run goes into [`startup_table`]: started by the I/f sequencer.
pub fn has_startup(sc: &Scenario) -> bool {
    sc.drive.startup.mode == StartupMode::IfRamp
}

/// A run in the start-up table: its name, its summary and its supervision events.
pub type StartupRow = (String, StartupSummary, Vec<(f64, FaultEvent)>);

/// The start-up table of the I/f runs (name, summary, supervision events), with its heading;
/// empty if there are none.
pub fn startup_table(summaries: &[StartupRow]) -> String {
    let mut out = String::new();
    if summaries.is_empty() {
        return out;
    }
    let _ = writeln!(
        out,
        "\nstart-up (if_ramp), true plant quantities: t_band = into the 2 % band for good, t_locked = locked for good, wrong = most negative dir*n after align, align = during align"
    );
    let _ = writeln!(
        out,
        "{:<9} {:>10} {:>10} {:>10} {:>10} {:>10} {:>8} {:>6}",
        "scen", "t_band[s]", "t_lock[s]", "t_cl[s]", "wrong", "align", "i_peak", "faults"
    );
    let f = |x: Option<f64>| x.map_or("never".into(), |v| format!("{v:.4}"));
    for (name, s, events) in summaries {
        let _ = writeln!(
            out,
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
            let _ = writeln!(out, "          t = {t:.4} s: {e}");
        }
    }
    out
}
