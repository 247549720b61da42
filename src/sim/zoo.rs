//! The motor zoo: SPMSMs from public data (`packaging/motors/<name>.json`), each run with its
//! nameplate only (`tuning.mode = auto`, `startup.mode = if_ramp`) through the closed loop, and
//! judged on physics: the true speed and angle of the plant against the reference and the
//! estimate.
//!
//! Runs per motor and sample period: an I/f start to 50 % of n_rated from 12 rotor angles, and a
//! profile from one angle: 50 % → 100 % of n_rated, the rated load on and off, a reversal to
//! −50 %. Pass criteria per run ([`Criteria`]): locked at the end of every segment, steady speed
//! within 1 % of the reference, steady angle error within 0.05 rad (0.01 rad at T_s ≤ 1 µs),
//! peak phase current ≤ 1.5·i_rated, and no false lock (no stretch longer than 5 ms with
//! `observer_locked` true while the angle is more than 0.3 rad off).

use super::json::Json;
use super::{run, Event, Scenario, Trace, RAD_S_TO_RPM};
use crate::model::{controller::Controller, set_by_name};
use crate::numeric::control::drive::configure;
use crate::numeric::control::params::{DriveParams, LossOfLockAction, StartupMode, TuningMode};
use crate::numeric::plant::PlantParams;

/// A motor of the zoo: the nameplate a user types into the controller, and the plant.
#[derive(Clone, Debug)]
pub struct Motor {
    pub name: String,
    pub class: String,
    pub description: String,
    pub source: String,
    /// Controller parameters by FMU name (motor.*).
    pub nameplate: Vec<(String, f64)>,
    pub u_dc: f64,
    pub plant: PlantParams,
    /// Rated torque K_t·i_rated (N·m).
    pub rated_torque: f64,
    pub rated_power_w: f64,
}

fn num(j: &Json, key: &str) -> Result<f64, String> {
    j.get(key)
        .and_then(Json::as_f64)
        .ok_or_else(|| format!("missing number \"{key}\""))
}

impl Motor {
    /// Parse a motor file (see `packaging/motors/README.md` for the format).
    pub fn from_json(text: &str) -> Result<Motor, String> {
        let j = Json::parse(text)?;
        let s = |k: &str| j.get(k).and_then(Json::as_str).unwrap_or("").to_string();
        let c = j.get("controller").ok_or("missing \"controller\"")?;
        let nameplate: Vec<(String, f64)> = c
            .as_obj()
            .ok_or("\"controller\" is not an object")?
            .iter()
            .filter(|(k, _)| k.as_str() != "u_dc")
            .map(|(k, v)| Ok((k.clone(), v.as_f64().ok_or(format!("{k}: not a number"))?)))
            .collect::<Result<_, String>>()?;
        let p = j.get("plant").ok_or("missing \"plant\"")?;
        let plant = PlantParams {
            r_s: num(p, "R_s")?,
            l_s: num(p, "L_s")?,
            // interior magnets: the plant's own L_d and L_q (0, absent: L_s)
            l_d: p.get("L_d").and_then(Json::as_f64).unwrap_or(0.0),
            l_q: p.get("L_q").and_then(Json::as_f64).unwrap_or(0.0),
            psi_f: num(p, "psi_f")?,
            pole_pairs: num(p, "pole_pairs")? as u32,
            j: num(p, "J")?,
            b: p.get("B").and_then(Json::as_f64).unwrap_or(0.0),
            ..Default::default()
        };
        let get = |n: &str| nameplate.iter().find(|x| x.0 == n).map(|x| x.1);
        let i_rated = get("motor.i_rated").ok_or("missing motor.i_rated")?;
        let psi = get("motor.psi_f").ok_or("missing motor.psi_f")?;
        let pp = get("motor.pole_pairs").ok_or("missing motor.pole_pairs")?;
        Ok(Motor {
            name: s("name"),
            class: s("class"),
            description: s("description"),
            source: s("source"),
            u_dc: num(c, "u_dc")?,
            rated_torque: 1.5 * pp * psi * i_rated,
            rated_power_w: j.get("rated_power_w").and_then(Json::as_f64).unwrap_or(0.0),
            nameplate,
            plant,
        })
    }

    pub fn load(path: &std::path::Path) -> Result<Motor, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Self::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Every motor file (`*.json`) of a folder, in the order of their file names; a motor is
    /// known by its file name (a copied file keeps the original "name" inside).
    pub fn load_dir(dir: &std::path::Path) -> Result<Vec<Motor>, String> {
        let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| format!("{}: {e}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "json"))
            .collect();
        files.sort();
        files
            .iter()
            .map(|f| {
                let mut m = Self::load(f)?;
                if let Some(stem) = f.file_stem().and_then(|s| s.to_str()) {
                    m.name = stem.to_string();
                }
                Ok(m)
            })
            .collect()
    }

    /// The controller configuration a user gets from the nameplate: auto tuning, I/f start,
    /// restart on loss of lock, sample period `t_s`.
    pub fn drive_params(&self, t_s: f64, extra: &[(String, f64)]) -> Result<DriveParams, String> {
        let mut c = Controller::default();
        let sets: Vec<(&str, f64)> = self
            .nameplate
            .iter()
            .map(|(k, v)| (k.as_str(), *v))
            .collect();
        set_by_name(&mut c, &sets)?;
        let mut p = c.params;
        p.tuning.mode = TuningMode::Auto;
        p.startup.mode = StartupMode::IfRamp;
        p.startup.on_loss_of_lock = LossOfLockAction::Restart;
        p.control.t_s = t_s;
        c.params = p;
        let extra: Vec<(&str, f64)> = extra.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        set_by_name(&mut c, &extra)?;
        Ok(c.params)
    }

    /// The controller configuration of self-commissioning: [`Motor::drive_params`] with the
    /// nameplate limited to the pole pairs, i_rated and n_rated (R_s, L_s, ψ_f left at the
    /// defaults, another motor's; J unknown) and `startup.mode = identify`.
    pub fn identify_params(
        &self,
        t_s: f64,
        extra: &[(String, f64)],
    ) -> Result<DriveParams, String> {
        let mut p = self.drive_params(t_s, extra)?;
        as_identify(&mut p);
        Ok(p)
    }

    pub fn i_rated(&self) -> f64 {
        self.value("motor.i_rated")
    }

    /// Rated mechanical speed (rad/s).
    pub fn n_rated(&self) -> f64 {
        self.value("motor.n_rated")
    }

    /// Rated speed in r/min.
    pub fn n_rated_rpm(&self) -> f64 {
        self.n_rated() * RAD_S_TO_RPM
    }

    fn value(&self, name: &str) -> f64 {
        self.nameplate
            .iter()
            .find(|x| x.0 == name)
            .map_or(0.0, |x| x.1)
    }

    /// Electrical frequency at the rated speed (Hz).
    pub fn f_e_rated(&self) -> f64 {
        self.value("motor.pole_pairs") * self.value("motor.n_rated") / core::f64::consts::TAU
    }
}

/// Pass criteria of a zoo run.
#[derive(Clone, Copy, Debug)]
pub struct Criteria {
    /// |n − n*| ≤ this fraction of |n*| over every steady window.
    pub speed_tol: f64,
    /// max |wrap(θ̂ − θ)| (rad) over every steady window.
    pub angle_tol: f64,
    /// Peak phase current ≤ this multiple of i_rated.
    pub current_factor: f64,
    /// A stretch with `observer_locked` and |wrap(θ̂ − θ)| > `false_lock_angle` longer than
    /// `false_lock_time` (s) is a false lock.
    pub false_lock_angle: f64,
    pub false_lock_time: f64,
}

impl Criteria {
    pub fn for_ts(t_s: f64) -> Self {
        Self {
            speed_tol: 0.01,
            angle_tol: if t_s <= 1e-6 { 0.01 } else { 0.05 },
            current_factor: 1.5,
            false_lock_angle: 0.3,
            false_lock_time: 5e-3,
        }
    }
}

/// One zoo experiment.
#[derive(Clone, Debug)]
pub struct ZooRun {
    pub motor: String,
    /// `start θ0=…°` or `profile`.
    pub kind: String,
    pub t_s: f64,
    pub scenario: Scenario,
    /// Segment boundaries (s): every steady window is the last quarter of a segment.
    pub segments: Vec<(f64, f64, String)>,
    pub i_rated: f64,
    /// Self-commissioning run: the identified values are judged too.
    pub identify: bool,
}

/// Time allowed for self-commissioning before a zoo run's segments begin (s).
pub const IDENTIFY_TIME: f64 = 3.0;

/// The runs of [`runs`] with `startup.mode = identify` and the nameplate limited to the pole
/// pairs, i_rated and n_rated (R_s, L_s, ψ_f at the defaults, another motor's; J = 0): every
/// segment starts [`IDENTIFY_TIME`] later.
pub fn runs_identify(m: &Motor, t_s: f64, extra: &[(String, f64)]) -> Result<Vec<ZooRun>, String> {
    let mut out = runs(m, t_s, extra)?;
    for r in &mut out {
        as_identify(&mut r.scenario.drive);
        r.identify = true;
        r.scenario.duration += IDENTIFY_TIME;
        for (t, _) in r.scenario.events.iter_mut().skip(1) {
            *t += IDENTIFY_TIME;
        }
        for (i, (t0, t1, _)) in r.segments.iter_mut().enumerate() {
            if i > 0 {
                *t0 += IDENTIFY_TIME;
            }
            *t1 += IDENTIFY_TIME;
        }
        r.kind = format!("identify, {}", r.kind);
    }
    Ok(out)
}

/// Forget what identification measures and identify it: see [`Motor::identify_params`].
pub(crate) fn as_identify(p: &mut DriveParams) {
    let def = crate::numeric::MotorParams::default();
    p.motor.r_s = def.r_s;
    p.motor.l_s = def.l_s;
    (p.motor.l_d, p.motor.l_q) = (def.l_d, def.l_q);
    p.motor.psi_f = def.psi_f;
    p.motor.j = 0.0;
    p.startup.mode = StartupMode::Identify;
}

/// Bounds of a self-commissioning run: R_s and L_s within 5 %, ψ_f within 3 %, J within 25 %,
/// done within [`IDENTIFY_TIME`].
fn identification_failures(r: &ZooRun, tr: &Trace) -> Vec<String> {
    let (id, truth) = (&tr.identified, &r.scenario.plant);
    let mut f = Vec::new();
    match tr.identified_at {
        Some(t) if t <= IDENTIFY_TIME => {}
        Some(t) => f.push(format!(
            "identification took {t:.2} s (> {IDENTIFY_TIME} s)"
        )),
        None => f.push("identification not done".into()),
    }
    for (name, v, t, tol) in [
        ("R_s", id.r_s, truth.r_s, 0.05),
        ("L_s", id.l_s(), truth.l_s, 0.05),
        ("psi_f", id.psi_f, truth.psi_f, 0.03),
        ("J", id.j, truth.j, 0.25),
    ] {
        let e = (v - t) / t;
        if e.is_nan() || e.abs() > tol {
            f.push(format!(
                "identified {name} {v:.4e} vs {t:.4e} ({:+.1} %, limit {:.0} %)",
                100.0 * e,
                100.0 * tol
            ));
        }
    }
    f
}

/// The timings of a motor's runs, from the configuration in use.
fn timings(m: &Motor, p: &DriveParams) -> Result<(f64, f64), String> {
    let (a, design) = configure(p).map_err(|e| e.to_string())?;
    let s = &a.startup;
    let t_start = s.align_time + s.ramp_time + s.check_time + s.handover_time;
    let k_t = a.motor.torque_constant();
    let alpha_s = design.map_or(100.0, |d| d.alpha_s);
    let tau_acc = m.plant.j * a.motor.n_rated / (k_t * a.speed.i_max);
    let t_seg = 0.25 + 6.0 * tau_acc + 20.0 / alpha_s;
    Ok((t_start, t_seg))
}

/// The runs of one motor at sample period `t_s` (12 starts and one profile).
/// `extra`: controller parameters by FMU name applied after the nameplate (studies).
pub fn runs(m: &Motor, t_s: f64, extra: &[(String, f64)]) -> Result<Vec<ZooRun>, String> {
    let p = m.drive_params(t_s, extra)?;
    let (t_start, t_seg) = timings(m, &p)?;
    let n_r = m.n_rated_rpm();
    let plant = PlantParams {
        h_int: t_s / 10.0,
        ..m.plant
    };
    let mut out = Vec::new();
    let mk = |name: String, duration: f64, events: Vec<(f64, Event)>, theta0: f64| Scenario {
        name,
        title: String::new(),
        duration,
        events,
        drive: p,
        plant: PlantParams { theta0, ..plant },
        u_dc: m.u_dc,
    };
    for k in 0..12 {
        let deg = 7.5 + 30.0 * k as f64;
        let dur = t_start + t_seg;
        out.push(ZooRun {
            motor: m.name.clone(),
            kind: format!("start {deg:.1} deg"),
            t_s,
            scenario: mk(
                format!("{}-start-{k}", m.name),
                dur,
                vec![(0.0, Event::Speed(0.5 * n_r))],
                deg.to_radians(),
            ),
            segments: vec![(0.0, dur, format!("start to {:.0} r/min", 0.5 * n_r))],
            i_rated: m.i_rated(),
            identify: false,
        });
    }
    let t1 = t_start + t_seg;
    let b: Vec<f64> = (0..6).map(|i| t1 + i as f64 * t_seg).collect();
    let events = vec![
        (0.0, Event::Speed(0.5 * n_r)),
        (b[0], Event::Speed(n_r)),
        (b[1], Event::Load(m.rated_torque)),
        (b[2], Event::Load(0.0)),
        (b[3], Event::Speed(-0.5 * n_r)),
    ];
    let segments = vec![
        (0.0, b[0], format!("start to {:.0} r/min", 0.5 * n_r)),
        (b[0], b[1], format!("step to {n_r:.0} r/min")),
        (b[1], b[2], format!("rated load {:.3} N.m", m.rated_torque)),
        (b[2], b[3], "load off".into()),
        (b[3], b[4], format!("reversal to {:.0} r/min", -0.5 * n_r)),
    ];
    out.push(ZooRun {
        motor: m.name.clone(),
        kind: "profile".into(),
        t_s,
        scenario: mk(format!("{}-profile", m.name), b[4], events, 1.0),
        segments,
        i_rated: m.i_rated(),
        identify: false,
    });
    Ok(out)
}

/// The figures of one segment's steady window.
#[derive(Clone, Debug)]
pub struct SegmentResult {
    pub label: String,
    pub n_ref: f64,
    /// max |n − n*| / |n*| over the steady window.
    pub speed_err: f64,
    /// max |wrap(θ̂ − θ)| over the steady window (rad).
    pub angle_err: f64,
    pub locked_at_end: bool,
}

/// The verdict of one run.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub motor: String,
    pub kind: String,
    pub t_s: f64,
    pub segments: Vec<SegmentResult>,
    /// Peak |i_αβ| over the run / i_rated.
    pub i_peak_ratio: f64,
    /// Longest stretch (s) with `observer_locked` true and |wrap(θ̂ − θ)| > 0.3 rad.
    pub false_lock: f64,
    /// Restarts of the start-up sequence (supervision events).
    pub restarts: usize,
    pub pass: bool,
    /// Why not, in words.
    pub failures: Vec<String>,
}

/// Longest stretch (s) with the lock flag true while the angle error exceeds `angle` (rad).
pub fn longest_false_lock(tr: &Trace, angle: f64, t_s: f64) -> f64 {
    let (mut run, mut best) = (0usize, 0usize);
    for k in 0..tr.t.len() {
        if tr.locked[k] && tr.angle_error(k).abs() > angle {
            run += 1;
            best = best.max(run);
        } else {
            run = 0;
        }
    }
    best as f64 * t_s
}

/// Judge a trace.
pub fn evaluate(r: &ZooRun, tr: &Trace, c: &Criteria) -> RunResult {
    let mut failures = Vec::new();
    let mut segs = Vec::new();
    let idx = |t: f64| ((t / r.t_s).round() as usize).min(tr.t.len());
    for (t0, t1, label) in &r.segments {
        let (a, b) = (idx(t1 - 0.25 * (t1 - t0)), idx(*t1));
        let (mut sp, mut an) = (0.0f64, 0.0f64);
        let n_ref = if b > a { tr.n_ref[b - 1] } else { 0.0 };
        for k in a..b {
            sp = sp.max((tr.n[k] - n_ref).abs() / n_ref.abs().max(1e-9));
            an = an.max(tr.angle_error(k).abs());
        }
        let locked_at_end = b > 0 && tr.locked[b - 1];
        if b <= a {
            failures.push(format!("{label}: the run ended early"));
        }
        if sp > c.speed_tol {
            failures.push(format!(
                "{label}: speed off by {:.2} % (> {:.0} %)",
                100.0 * sp,
                100.0 * c.speed_tol
            ));
        }
        if an > c.angle_tol {
            failures.push(format!(
                "{label}: angle error {an:.4} rad (> {} rad)",
                c.angle_tol
            ));
        }
        if !locked_at_end {
            failures.push(format!("{label}: not locked at the end"));
        }
        segs.push(SegmentResult {
            label: label.clone(),
            n_ref,
            speed_err: sp,
            angle_err: an,
            locked_at_end,
        });
    }
    let i_peak_ratio = tr.i_peak / r.i_rated;
    if i_peak_ratio > c.current_factor {
        failures.push(format!(
            "peak current {:.2}·i_rated (> {})",
            i_peak_ratio, c.current_factor
        ));
    }
    let false_lock = longest_false_lock(tr, c.false_lock_angle, r.t_s);
    if false_lock > c.false_lock_time {
        failures.push(format!("false lock for {:.1} ms", false_lock * 1e3));
    }
    if tr.non_finite {
        failures.push("non-finite values".into());
    }
    if r.identify {
        failures.extend(identification_failures(r, tr));
    }
    RunResult {
        motor: r.motor.clone(),
        kind: r.kind.clone(),
        t_s: r.t_s,
        segments: segs,
        i_peak_ratio,
        false_lock,
        restarts: tr.events.len(),
        pass: failures.is_empty(),
        failures,
    }
}

/// Run and judge.
pub fn run_one(r: &ZooRun) -> Result<(Trace, RunResult), String> {
    let tr = run(&r.scenario).map_err(|e| e.to_string())?;
    let res = evaluate(r, &tr, &Criteria::for_ts(r.t_s));
    Ok((tr, res))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER: &str = r#"{"name": "paper", "class": "c", "source": "s",
      "controller": {"motor.R_s": 0.205, "motor.L_s": 0.0001, "motor.psi_f": 0.25,
        "motor.pole_pairs": 4, "motor.J": 0.0015, "motor.i_rated": 30, "motor.n_rated": 104.72,
        "u_dc": 300},
      "plant": {"R_s": 0.205, "L_s": 0.0001, "psi_f": 0.25, "pole_pairs": 4, "J": 0.0015, "B": 0}}"#;

    /// A clean trace passes; an injected false lock (flag true, angle π off for 6 ms) fails.
    #[test]
    fn false_lock_measurement_catches_an_injected_false_lock() {
        let m = Motor::from_json(PAPER).unwrap();
        let rs = runs(&m, 100e-6, &[]).unwrap();
        let r = &rs[0];
        let (mut tr, res) = run_one(r).unwrap();
        assert!(res.pass, "{:?}", res.failures);
        assert!(res.false_lock <= 5e-3);
        // inject: 60 samples (6 ms) in the steady window with θ̂ = θ + π and the flag true
        let k0 = tr.t.len() - 200;
        for k in k0..k0 + 60 {
            tr.theta_est[k] =
                crate::numeric::math::frames::wrap_2pi(tr.theta[k] + core::f64::consts::PI);
            tr.locked[k] = true;
        }
        let bad = evaluate(r, &tr, &Criteria::for_ts(r.t_s));
        assert!((bad.false_lock - 6e-3).abs() < 1e-9, "{}", bad.false_lock);
        assert!(!bad.pass);
        assert!(bad.failures.iter().any(|f| f.contains("false lock")));
    }

    /// The salient motor files (packaging/motors-salient) read with their plant's L_d and L_q
    /// (L_s = L_d for older readers, saliency 1.2 to 3, the controller's L_d/L_q equal to the
    /// plant's); every zoo file reads without them (L_d = L_q = 0: L_s, surface-mounted).
    #[test]
    fn salient_motor_files_read_their_inductances() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("packaging");
        let sal = Motor::load_dir(&root.join("motors-salient")).unwrap();
        assert!(sal.len() >= 3, "{} salient motors", sal.len());
        for m in &sal {
            let p = &m.plant;
            let ratio = p.l_q / p.l_d;
            assert!(
                (1.2..=3.0).contains(&ratio),
                "{}: L_q/L_d = {ratio}",
                m.name
            );
            assert_eq!(p.l_s, p.l_d, "{}", m.name);
            assert!(p.is_salient(), "{}", m.name);
            assert!(!m.source.is_empty(), "{}", m.name);
            let get = |k: &str| m.nameplate.iter().find(|x| x.0 == k).map(|x| x.1);
            assert_eq!(get("motor.L_d"), Some(p.l_d), "{}", m.name);
            assert_eq!(get("motor.L_q"), Some(p.l_q), "{}", m.name);
            assert_eq!(get("motor.L_s"), Some(p.l_d), "{}", m.name);
            p.validate().unwrap();
        }
        let names: Vec<&str> = sal.iter().map(|m| m.name.as_str()).collect();
        assert!(names.contains(&"ipm-2k2-motulator"), "{names:?}");
        for m in Motor::load_dir(&root.join("motors")).unwrap() {
            assert_eq!((m.plant.l_d, m.plant.l_q), (0.0, 0.0), "{}", m.name);
            assert!(!m.plant.is_salient(), "{}", m.name);
        }
    }
}
