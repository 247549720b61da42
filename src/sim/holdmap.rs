//! The real-inverter operating points behind `cargo run --release --bin holdmap` and the
//! tests that hold the drive to them: a zoo motor from its nameplate (auto tuning, I/f start from
//! an unknown angle, restart on loss of lock), on the switched inverter with blanking of 1 % of
//! the carrier period, a 12-bit ADC over ±2·i_max with its noise and per-phase offsets, T_s =
//! the carrier period; judged on the plant's true speed and angle.

use crate::numeric::control::tuning::{MIN_SAMPLES_PER_PERIOD as MIN_SAMPLES, OVERSPEED};
use crate::numeric::math::frames::wrap_pi;
use crate::numeric::{
    Drive, DriveInputs, DriveParams, FaultAction, InverterModel, InverterParams, InverterPlant,
    PlantParams, SensorParams,
};
use crate::sim::zoo::Motor;
use std::f64::consts::TAU;
use std::fmt::Write as _;

pub const RPM: f64 = 60.0 / TAU;
/// Largest PWM current ripple accepted, as a fraction of the rated current.
pub const MAX_RIPPLE: f64 = 0.2;
/// Carriers tried, lowest first (Hz).
pub const CARRIERS: [f64; 5] = [10e3, 20e3, 40e3, 50e3, 100e3];

/// The carrier a drive designer would pick for the motor: the lowest of [`CARRIERS`] with at
/// least [`MIN_SAMPLES`] samples per electrical period at 1.25·n_rated and a peak-to-peak phase
/// current ripple u_dc/(8·L_s·f) (centred PWM, worst duty) of at most [`MAX_RIPPLE`]·i_rated.
pub fn carrier(m: &Motor) -> f64 {
    let w_max = OVERSPEED * TAU * m.f_e_rated();
    let ok = |f: f64| {
        TAU * f / w_max >= MIN_SAMPLES
            && m.u_dc / (8.0 * m.plant.l_s * f) <= MAX_RIPPLE * m.i_rated()
    };
    CARRIERS.into_iter().find(|&f| ok(f)).unwrap_or(CARRIERS[4])
}

/// One window's verdict.
#[derive(Clone, Copy, Debug, Default)]
pub struct Window {
    /// Mean true speed minus reference, % of the reference.
    pub mean_err_pct: f64,
    /// max − min of the true speed, % of rated speed.
    pub fluct_pct: f64,
    /// Largest |θ̂ − θ| (deg).
    pub angle_deg: f64,
    /// The flag was true over the whole window.
    pub locked: bool,
    /// The drive was in I/f (`startup_phase` = open_loop) over the whole window: the low-speed
    /// mode below the speed where the estimate is trusted.
    pub open_loop: bool,
}

/// One run: the windows it was judged on, and what happened.
#[derive(Clone, Debug, Default)]
pub struct Run {
    pub windows: Vec<Window>,
    /// Lowest true speed over the run, % of rated speed (negative: it ran backwards).
    pub min_speed_pct: f64,
    /// Supervision events (restarts, stops).
    pub events: usize,
    /// The drive stopped (a fault with action stop).
    pub stopped: bool,
}

pub struct Setup {
    pub drive: DriveParams,
    pub plant: PlantParams,
    pub inv: InverterParams,
    pub sensor: SensorParams,
}

pub fn setup(m: &Motor, noise_lsb: f64, offset_cal: bool) -> Result<Setup, String> {
    setup_with(m, noise_lsb, offset_cal, InverterModel::Switched)
}

/// As [`setup`] on the inverter model `model` (switched, or the textbook average of the
/// blanking error).
pub fn setup_with(
    m: &Motor,
    noise_lsb: f64,
    offset_cal: bool,
    model: InverterModel,
) -> Result<Setup, String> {
    let f = carrier(m);
    let t_s = 1.0 / f;
    let dead = 0.01 * t_s;
    let extra = [
        ("control.dead_time".to_string(), dead),
        ("control.dead_time_comp".to_string(), 1.0),
        (
            "control.offset_cal".to_string(),
            if offset_cal { 2.0 } else { 3.0 },
        ),
    ];
    let drive = m.drive_params(t_s, &extra)?;
    let i_max = 1.35 * m.i_rated();
    let lsb = 4.0 * i_max / 4096.0;
    Ok(Setup {
        drive,
        plant: PlantParams {
            theta0: 2.5,
            h_int: t_s / 10.0,
            ..m.plant
        },
        inv: InverterParams {
            model,
            u_dc: m.u_dc,
            f_pwm: f,
            dead_time: dead,
            v_drop: 0.0,
        },
        sensor: SensorParams {
            noise_rms: noise_lsb * lsb,
            lsb,
            seed: 1,
            // per-phase offsets of +1 % / −0.6 % / 0 of the ADC range (ordinary for shunt
            // amplifiers), calibrated by the drive at standstill
            offset_abc: [0.01 * 4.0 * i_max, -0.006 * 4.0 * i_max, 0.0],
            ..Default::default()
        },
    })
}

/// Run `duration` s at `n_ref` (r/min) with the load `load(t)` (N·m); judge the windows
/// `[(t0, t1)]` (s).
pub fn run(
    s: &Setup,
    m: &Motor,
    n_ref: f64,
    duration: f64,
    load: impl Fn(f64) -> f64,
    windows: &[(f64, f64)],
    trace: Option<&mut String>,
) -> Result<Run, String> {
    run_observed(s, m, n_ref, duration, load, windows, trace, |_, _| {})
}

/// [`run`], with `observe(drive, t)` after every sample of the drive (`t` the sample's end, s).
#[allow(clippy::too_many_arguments)]
pub fn run_observed(
    s: &Setup,
    m: &Motor,
    n_ref: f64,
    duration: f64,
    load: impl Fn(f64) -> f64,
    windows: &[(f64, f64)],
    mut trace: Option<&mut String>,
    mut observe: impl FnMut(&Drive, f64),
) -> Result<Run, String> {
    let t_s = s.drive.control.t_s;
    let mut drive = Drive::new(s.drive).map_err(|e| e.to_string())?;
    let mut sys = InverterPlant::new(s.plant, s.inv, s.sensor).map_err(|e| e.to_string())?;
    let mut inp = DriveInputs {
        u_dc: s.inv.u_dc,
        speed_ref: n_ref / RPM,
        ..Default::default()
    };
    let n_rated = m.n_rated_rpm();
    // (the plant's pwm_enable starts at its start value, true, as in sim::run)
    let (mut duty, mut u_abc, mut pwm) = ([0.5; 3], [0.0; 3], true);
    let mut acc: Vec<(f64, f64, f64, f64, bool)> =
        vec![(0.0, f64::INFINITY, f64::NEG_INFINITY, 0.0, true); windows.len()];
    let mut open = vec![true; windows.len()];
    let mut counts = vec![0usize; windows.len()];
    let mut r = Run {
        min_speed_pct: f64::INFINITY,
        ..Default::default()
    };
    let samples = (duration / t_s).round() as usize;
    for k in 0..samples {
        let t = k as f64 * t_s;
        inp.i_abc = sys.i_meas();
        let out = *drive.step(&inp).map_err(|e| e.to_string())?;
        observe(&drive, t + t_s);
        sys.set_pwm_enable(pwm);
        sys.step(u_abc, duty, load(t), t_s);
        (duty, u_abc, pwm) = (out.duty, out.u_abc, out.pwm_enable);
        let n = sys.plant.state().omega_m * RPM;

        r.min_speed_pct = r.min_speed_pct.min(100.0 * n / n_rated);
        if let Some(e) = out.event {
            if trace.is_some() {
                eprintln!("  t = {t:.4} s: {e:?}");
            }
            r.events += 1;
            if e.action == FaultAction::Stop {
                r.stopped = true;
            }
        }
        let t1 = t + t_s;
        if let Some(tr) = trace.as_deref_mut() {
            if k % 10 == 0 {
                let _ = writeln!(
                    tr,
                    "{t1:.6},{:?},{n:.3},{:.3},{:.4},{},{:.4},{:.4},{:.4},{:.4},{:.4}",
                    out.startup_phase,
                    out.speed_est,
                    wrap_pi(out.theta_est - sys.plant.theta_e()),
                    out.observer_locked as u8,
                    out.i_dq.d,
                    out.i_dq.q,
                    out.i_dq_ref.d,
                    out.i_dq_ref.q,
                    drive.state().speed_noise.scale
                );
            }
        }
        for (i, &(a, b)) in windows.iter().enumerate() {
            if t1 > a && t1 <= b {
                let w = &mut acc[i];
                let err = wrap_pi(out.theta_est - sys.plant.theta_e()).abs();
                *w = (
                    w.0 + n,
                    w.1.min(n),
                    w.2.max(n),
                    w.3.max(err),
                    w.4 && out.observer_locked,
                );
                open[i] &= out.startup_phase == crate::numeric::StartupPhase::OpenLoop;
                counts[i] += 1;
            }
        }
    }
    r.windows = acc
        .iter()
        .zip(&counts)
        .enumerate()
        .map(|(i, (w, &c))| Window {
            mean_err_pct: 100.0 * (w.0 / c.max(1) as f64 - n_ref) / n_ref,
            fluct_pct: 100.0 * (w.2 - w.1) / n_rated,
            angle_deg: w.3.to_degrees(),
            locked: w.4 && !r.stopped,
            open_loop: open[i] && !r.stopped,
        })
        .collect();
    Ok(r)
}

/// The verdict of a steady window: locked throughout, mean within 1 %, fluctuation ≤ 1 % of
/// rated speed, angle error ≤ 2° (≤ 5° at 10 % of rated speed).
/// The speed held in the low-speed I/f: in I/f over the whole window (the flag false), mean
/// within 1 %, fluctuation ≤ 1 % of rated speed.
pub fn held_open_loop(w: &Window) -> bool {
    w.open_loop && w.mean_err_pct.abs() <= 1.0 && w.fluct_pct <= 1.0
}

pub fn held(w: &Window, speed_frac: f64) -> bool {
    let angle = if speed_frac < 0.2 { 5.0 } else { 2.0 };
    w.locked && w.mean_err_pct.abs() <= 1.0 && w.fluct_pct <= 1.0 && w.angle_deg <= angle
}

/// A self-commissioning run behind the real inverter (see [`commission`]).
#[derive(Clone, Debug)]
pub struct Commissioning {
    /// The identified values (0 where not measured).
    pub identified: crate::numeric::control::ident::IdResult,
    /// When identification finished (s), None if it did not.
    pub done_at: Option<f64>,
    /// The failure's message, if it stopped.
    pub failure: Option<String>,
    /// The last 0.2 s of the run, at the speed reference after identification, judged as the
    /// hold map's windows ([`held`]).
    pub then: Window,
}

impl Commissioning {
    /// Relative errors (%) of R_s, L_d, L_q, ψ_f, J against the plant `truth`.
    pub fn errors_pct(&self, truth: &PlantParams) -> [f64; 5] {
        let r = &self.identified;
        let rel = |a: f64, b: f64| 100.0 * (a - b) / b;
        let (l_d, l_q) = truth.inductances();
        [
            rel(r.r_s, truth.r_s),
            rel(r.l_d, l_d),
            rel(r.l_q, l_q),
            rel(r.psi_f, truth.psi_f),
            rel(r.j, truth.j),
        ]
    }

    /// Within the bounds a commissioning must meet: R_s and L_s within 5 %, ψ_f within 3 %,
    /// J within 25 %, done within 3 s.
    pub fn within_bounds(&self, truth: &PlantParams) -> bool {
        let e = self.errors_pct(truth);
        let (l_d, l_q) = truth.inductances();
        let l_s = 100.0 * (self.identified.l_s() - 0.5 * (l_d + l_q)) / (0.5 * (l_d + l_q));
        self.done_at.is_some_and(|t| t <= 3.0)
            && e[0].abs() <= 5.0
            && l_s.abs() <= 5.0
            && e[3].abs() <= 3.0
            && e[4].abs() <= 25.0
    }
}

/// Self-commissioning (`startup.mode = identify`, only p, i_rated, n_rated known, and the
/// inverter's blanking time if `blanking_known`, else identified; R_s, L_s, ψ_f at another
/// motor's defaults, J unknown) behind the inverter of `s` from the rotor angle 2 rad, with the
/// speed reference half the rated speed, for `duration` s.
pub fn commission(
    s: &Setup,
    m: &Motor,
    duration: f64,
    blanking_known: bool,
) -> Result<Commissioning, String> {
    use crate::numeric::control::ident::{IdEvent, IdStage};
    let mut drive = s.drive;
    if !blanking_known {
        drive.control.dead_time = 0.0;
    }
    crate::sim::zoo::as_identify(&mut drive);
    let setup = Setup {
        drive,
        plant: PlantParams {
            theta0: 2.0,
            ..s.plant
        },
        ..*s
    };
    let mut c = Commissioning {
        identified: Default::default(),
        done_at: None,
        failure: None,
        then: Window::default(),
    };
    let r = run_observed(
        &setup,
        m,
        0.5 * m.n_rated_rpm(),
        duration,
        |_| 0.0,
        &[(duration - 0.2, duration)],
        None,
        |d, t| {
            if let Some(IdEvent::Failed(f)) = d.id_event() {
                c.failure.get_or_insert(f.to_string());
            }
            if c.done_at.is_none() && d.state().ident.stage == IdStage::Done {
                c.done_at = Some(t);
            }
            c.identified = *d.identified();
        },
    )?;
    c.then = r.windows[0];
    Ok(c)
}
