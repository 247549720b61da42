//! The tuning study behind `cargo run --release --bin tuning` (docs/tuning.md): sweeps of the
//! boundary layer Δ, the PLL bandwidth λ0, the PLL error shaping, the reading of the speed PI and
//! the back-EMF feed-forward over S1–S3 at T_s = 1 µs (paper profile), IFSMO beside FSMO, and a
//! sweep of the digital-10k profile (S7a/S7b), as markdown tables, one function per section.
//! Every run uses the current defaults of `DriveParams` except what the row changes.

use crate::numeric::{DriveParams, ObserverKind, PllShaping, SpeedErrorUnit};
use crate::sim::{self, Metrics, Scenario};
use std::io::{self, Write};

/// A change of the drive parameters on top of a scenario's profile.
type Tweak = Box<dyn Fn(&mut DriveParams) + Send + Sync>;

/// One row of a table: label cells and the change it makes.
struct Job {
    labels: Vec<String>,
    kind: ObserverKind,
    tweak: Tweak,
}

/// What one scenario run yields for the tables.
#[derive(Clone, Copy, Default)]
struct Res {
    conv_ms: Option<f64>,
    fluct: f64,
    dn_st: f64,
    dn_tr: f64,
    ang_max: f64,
    overshoot: f64,
    /// Load segment: drop (r/min) and recovery (ms).
    drop: f64,
    rec_ms: Option<f64>,
    /// Smallest locked fraction of any steady window, 0 if the run diverged.
    locked: f64,
}

fn run_one(name: &str, kind: ObserverKind, tweak: &Tweak) -> Res {
    let mut sc = Scenario::named(name, kind).expect("known scenario");
    tweak(&mut sc.drive);
    let tr = match sim::run(&sc) {
        Ok(t) => t,
        Err(e) => panic!("{name}: {e}"),
    };
    let m = Metrics::compute(&sc, &tr);
    let f = m.first();
    let mut r = Res {
        conv_ms: f.convergence.map(|c| c * 1e3),
        fluct: f.fluctuation,
        dn_st: f.max_speed_err_steady,
        dn_tr: f.max_speed_err_transient,
        ang_max: f.angle_err_max,
        overshoot: f.overshoot,
        locked: m
            .segments
            .iter()
            .map(|s| s.locked_fraction)
            .fold(1.0, f64::min),
        ..Default::default()
    };
    if m.segments.len() > 1 {
        let l = m.last();
        r.drop = l.max_drop;
        r.rec_ms = l.convergence.map(|c| c * 1e3);
        r.locked = r.locked.min(l.locked_fraction);
    }
    if !m.finite {
        r.locked = 0.0;
        r.conv_ms = None;
    }
    r
}

fn ms(x: Option<f64>) -> String {
    x.map_or("never".into(), |v| format!("{v:.2}"))
}

/// Cap absurd numbers of diverged runs so the tables stay readable.
fn num(x: f64, prec: usize) -> String {
    if !x.is_finite() || x > 1e5 {
        "div".into()
    } else {
        format!("{x:.prec$}")
    }
}

/// Run `jobs` over `scen` on `threads` threads; results in job order.
fn run_jobs(jobs: &[Job], scen: &[&str], threads: usize) -> Vec<Vec<Res>> {
    let n = jobs.len();
    let mut out: Vec<Vec<Res>> = vec![Vec::new(); n];
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(&mut out);
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let j = &jobs[i];
                let r: Vec<Res> = scen.iter().map(|s| run_one(s, j.kind, &j.tweak)).collect();
                results.lock().unwrap()[i] = r;
            });
        }
    });
    out
}

/// A table of S1, S2, S3 results.
fn table_s123(
    w: &mut dyn Write,
    title: &str,
    label_heads: &[&str],
    jobs: Vec<Job>,
    threads: usize,
) -> io::Result<()> {
    let res = run_jobs(&jobs, &["S1", "S2", "S3"], threads);
    writeln!(w, "\n### {title}\n")?;
    let heads = [
        "S1 conv ms",
        "S1 fluct",
        "S1 max dn st",
        "S1 ang max rad",
        "S1 max dn tr",
        "S1 overshoot",
        "S2 conv ms",
        "S2 fluct",
        "S2 max dn st",
        "S2 ang max rad",
        "S3 drop",
        "S3 recovery ms",
        "locked",
    ];
    let all: Vec<&str> = label_heads.iter().copied().chain(heads).collect();
    writeln!(w, "| {} |", all.join(" | "))?;
    writeln!(
        w,
        "|{}|",
        all.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    )?;
    for (j, r) in jobs.iter().zip(&res) {
        let (s1, s2, s3) = (r[0], r[1], r[2]);
        let cells = [
            ms(s1.conv_ms),
            num(s1.fluct, 3),
            num(s1.dn_st, 3),
            num(s1.ang_max, 5),
            num(s1.dn_tr, 1),
            num(s1.overshoot, 1),
            ms(s2.conv_ms),
            num(s2.fluct, 3),
            num(s2.dn_st, 3),
            num(s2.ang_max, 5),
            num(s3.drop, 2),
            ms(s3.rec_ms),
            format!("{:.2}", s1.locked.min(s2.locked).min(s3.locked)),
        ];
        let row: Vec<String> = j.labels.iter().cloned().chain(cells).collect();
        writeln!(w, "| {} |", row.join(" | "))?;
    }
    Ok(())
}

fn kinds() -> [(ObserverKind, &'static str); 2] {
    [(ObserverKind::Ifsmo, "IFSMO"), (ObserverKind::Fsmo, "FSMO")]
}

/// A section: its tables written to `w`, its runs on `threads` threads.
type Section = fn(&mut dyn Write, usize) -> io::Result<()>;

/// The sections, in the order [`run`] prints them.
pub const SECTIONS: [&str; 5] = ["grid", "shaping", "pi", "kp", "digital"];

/// The defaults every row starts from, one line.
pub fn defaults(w: &mut dyn Write) -> io::Result<()> {
    let d = DriveParams::default();
    writeln!(
        w,
        "Defaults: observer.Delta = {}, pll.lambda0 = {}, pll.shaping = {:?}, speed_ctrl kp = {}, ki = {}, \
         error_unit = {:?}, int_band = {}, emf_feedforward = {}, T_s = {} s",
        d.observer.delta,
        d.pll.lambda0,
        d.pll.shaping,
        d.speed.kp,
        d.speed.ki,
        d.speed.error_unit,
        d.speed.int_band,
        d.current.emf_feedforward,
        d.control.t_s
    )
}

/// The defaults line and then every section `want` accepts, on `threads` threads.
pub fn run(w: &mut dyn Write, want: impl Fn(&str) -> bool, threads: usize) -> io::Result<()> {
    defaults(w)?;
    let sections: [Section; 5] = [grid, shaping, pi, kp, digital];
    for (name, f) in SECTIONS.iter().zip(sections) {
        if want(name) {
            f(w, threads)?;
        }
    }
    Ok(())
}

/// The boundary layer Δ × the PLL bandwidth λ0, IFSMO and FSMO (S1–S3, T_s = 1 µs).
pub fn grid(w: &mut dyn Write, threads: usize) -> io::Result<()> {
    let mut jobs = Vec::new();
    for (kind, kn) in kinds() {
        for &delta in &[2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0] {
            for &l0 in &[1000.0, 2000.0, 4000.0, 6000.0, 10000.0, 20000.0] {
                jobs.push(Job {
                    labels: vec![kn.into(), format!("{delta}"), format!("{l0}")],
                    kind,
                    tweak: Box::new(move |p: &mut DriveParams| {
                        p.observer.delta = delta;
                        p.pll.lambda0 = l0;
                        p.pll.lambda_min = p.pll.lambda_min.min(l0);
                    }),
                });
            }
        }
    }
    table_s123(
        w,
        "Boundary layer Δ × PLL bandwidth λ0 (S1–S3, T_s = 1 µs)",
        &["observer", "Delta A", "lambda0 rad/s"],
        jobs,
        threads,
    )?;
    Ok(())
}

/// The PLL error shaping (IFSMO).
pub fn shaping(w: &mut dyn Write, threads: usize) -> io::Result<()> {
    let mut jobs = Vec::new();
    for (sh, name) in [
        (PllShaping::Paper, "paper"),
        (PllShaping::Asin, "asin"),
        (PllShaping::Linear, "linear"),
    ] {
        jobs.push(Job {
            labels: vec!["IFSMO".into(), name.into()],
            kind: ObserverKind::Ifsmo,
            tweak: Box::new(move |p: &mut DriveParams| p.pll.shaping = sh),
        });
    }
    table_s123(
        w,
        "PLL error shaping (IFSMO; the FSMO's fixed-gain PLL is always linear)",
        &["observer", "pll.shaping"],
        jobs,
        threads,
    )?;
    Ok(())
}

/// The speed PI's reading and the back-EMF feed-forward, then its integral gain and band.
pub fn pi(w: &mut dyn Write, threads: usize) -> io::Result<()> {
    let d = DriveParams::default();
    let mut jobs = Vec::new();
    for (kind, kn) in kinds() {
        for ff in [true, false] {
            for (unit, ki, band, lab) in [
                (
                    SpeedErrorUnit::Mechanical,
                    d.speed.ki,
                    d.speed.int_band,
                    "mechanical, ours",
                ),
                (
                    SpeedErrorUnit::Mechanical,
                    0.02,
                    1e6,
                    "mechanical, 0.02 literal",
                ),
                (
                    SpeedErrorUnit::Electrical,
                    0.02,
                    1e6,
                    "electrical, 0.02 literal",
                ),
            ] {
                jobs.push(Job {
                    labels: vec![
                        kn.into(),
                        lab.into(),
                        format!("{ki}"),
                        if ff { "on" } else { "off" }.into(),
                    ],
                    kind,
                    tweak: Box::new(move |p: &mut DriveParams| {
                        p.speed.error_unit = unit;
                        p.speed.ki = ki;
                        p.speed.int_band = band;
                        p.current.emf_feedforward = ff;
                    }),
                });
            }
        }
    }
    table_s123(
        w,
        "Speed-PI reading and back-EMF feed-forward (kp = 0.5 in the unit of the error)",
        &[
            "observer",
            "speed_ctrl.error_unit, ki",
            "ki",
            "emf_feedforward",
        ],
        jobs,
        threads,
    )?;

    let mut jobs = Vec::new();
    for &ki in &[0.0, 25.0, 62.5, 100.0, 150.0] {
        for &band in &[2.0, 5.0, 10.0] {
            jobs.push(Job {
                labels: vec![format!("{ki}"), format!("{band}")],
                kind: ObserverKind::Ifsmo,
                tweak: Box::new(move |p: &mut DriveParams| {
                    p.speed.ki = ki;
                    p.speed.int_band = band;
                }),
            });
        }
    }
    table_s123(
        w,
        "Speed-PI integral gain and integration band (IFSMO, mechanical unit)",
        &["speed_ctrl.ki A/rad", "speed_ctrl.int_band rad/s"],
        jobs,
        threads,
    )?;
    Ok(())
}

/// The speed PI's proportional gain.
pub fn kp(w: &mut dyn Write, threads: usize) -> io::Result<()> {
    let mut jobs = Vec::new();
    for (kind, kn) in kinds() {
        for &kp in &[0.5, 0.8, 1.0, 1.5] {
            jobs.push(Job {
                labels: vec![kn.into(), format!("{kp}")],
                kind,
                tweak: Box::new(move |p: &mut DriveParams| p.speed.kp = kp),
            });
        }
    }
    table_s123(
        w,
        "Speed-PI proportional gain (what the 5 ms convergence target needs)",
        &["observer", "speed_ctrl.kp A.s/rad"],
        jobs,
        threads,
    )?;
    Ok(())
}

/// The digital-10k profile: Δ × λ0 × m, IFSMO and FSMO (S7a, S7b).
pub fn digital(w: &mut dyn Write, threads: usize) -> io::Result<()> {
    let mut jobs = Vec::new();
    for (kind, kn) in kinds() {
        for &delta in &[600.0, 1000.0, 2000.0, 4000.0] {
            for &l0 in &[400.0, 800.0, 1500.0, 2500.0, 4000.0] {
                for &m in &[125.0, 50.0] {
                    jobs.push(Job {
                        labels: vec![
                            kn.into(),
                            format!("{delta}"),
                            format!("{l0}"),
                            format!("{m}"),
                        ],
                        kind,
                        tweak: Box::new(move |p: &mut DriveParams| {
                            p.observer.delta = delta;
                            p.pll.lambda0 = l0;
                            p.pll.lambda_min = p.pll.lambda_min.min(l0);
                            p.observer.m = m;
                        }),
                    });
                }
            }
        }
    }
    let res = run_jobs(&jobs, &["S7a", "S7b"], threads);
    writeln!(
        w,
        "\n### digital-10k (T_s = 100 µs): S7a 0→1000 r/min, S7b 0→100 r/min\n"
    )?;
    writeln!(w, "| observer | Delta A | lambda0 rad/s | m V | S7a conv ms | S7a fluct | S7a max dn st | S7a ang max rad | S7b conv ms | S7b fluct | S7b max dn st | S7b ang max rad | locked |")?;
    writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|---|---|")?;
    for (j, r) in jobs.iter().zip(&res) {
        let (a, b) = (r[0], r[1]);
        writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} |",
            j.labels.join(" | "),
            ms(a.conv_ms),
            num(a.fluct, 3),
            num(a.dn_st, 3),
            num(a.ang_max, 4),
            ms(b.conv_ms),
            num(b.fluct, 3),
            num(b.dn_st, 3),
            num(b.ang_max, 4),
            a.locked.min(b.locked)
        )?;
    }
    Ok(())
}
