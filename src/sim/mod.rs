//! In-process closed loop of drive + reference plant, the scenarios of docs/design.md §7 and their
//! metrics.
//!
//! The loop emulates a co-simulation master stepping both units from t_k to t_k+1 with the
//! outputs of t_k (Jacobi): the drive reads i(t_k) and returns the command for the next interval,
//! while the plant integrates over [t_k, t_k+1] with the previous command. This is exactly what an
//! FMI master does with the two FMUs at h = T_s.

pub mod holdmap;
pub mod holdmap_map;
pub mod json;
pub mod metrics;
pub mod reference_json;
pub mod scenario;
pub mod scenario_table;
pub mod soak;
pub mod tuning_study;
pub mod zoo;
pub mod zoo_run;

pub use metrics::{Metrics, SegmentMetrics, StartupSummary};
pub use scenario::{Event, Scenario};

use crate::numeric::check::ParamError;
use crate::numeric::control::drive::{Drive, DriveInputs};
use crate::numeric::control::startup::{FaultEvent, StartupPhase};
use crate::numeric::math::frames::wrap_pi;
use crate::numeric::plant::{InverterModel, InverterParams, InverterPlant, SensorParams};
use core::f64::consts::TAU;

/// rad/s → r/min.
pub const RAD_S_TO_RPM: f64 = 60.0 / TAU;

/// Trace of one run, one entry per controller sample (time t_k+1 after sample k).
#[derive(Clone, Debug, Default)]
pub struct Trace {
    /// Time (s).
    pub t: Vec<f64>,
    /// Speed reference n* (r/min).
    pub n_ref: Vec<f64>,
    /// True mechanical speed n (r/min).
    pub n: Vec<f64>,
    /// Estimated mechanical speed n̂ (r/min).
    pub n_est: Vec<f64>,
    /// True electrical angle θ_e (rad, wrapped).
    pub theta: Vec<f64>,
    /// Estimated electrical angle θ̂_e (rad, wrapped).
    pub theta_est: Vec<f64>,
    /// Estimated back-EMF (V).
    pub e_alpha: Vec<f64>,
    pub e_beta: Vec<f64>,
    /// q-current and its reference in the estimated frame (A).
    pub i_q: Vec<f64>,
    pub i_q_ref: Vec<f64>,
    /// Load torque (N·m).
    pub load: Vec<f64>,
    /// Lock flag.
    pub locked: Vec<bool>,
    /// Start-up phase.
    pub phase: Vec<StartupPhase>,
    /// Supervision faults (time of the sample, event).
    pub events: Vec<(f64, FaultEvent)>,
    /// Largest phase current magnitude seen (A).
    pub i_peak: f64,
    /// Whether any NaN/Inf appeared.
    pub non_finite: bool,
    /// Identified values at the end (`startup.mode = identify`; zero otherwise), and when
    /// identification finished (s).
    pub identified: crate::numeric::control::ident::IdResult,
    pub identified_at: Option<f64>,
}

impl Trace {
    fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        Self {
            t: v(),
            n_ref: v(),
            n: v(),
            n_est: v(),
            theta: v(),
            theta_est: v(),
            e_alpha: v(),
            e_beta: v(),
            i_q: v(),
            i_q_ref: v(),
            load: v(),
            locked: Vec::with_capacity(n),
            phase: Vec::with_capacity(n),
            events: Vec::new(),
            i_peak: 0.0,
            non_finite: false,
            identified: Default::default(),
            identified_at: None,
        }
    }

    /// wrap(θ̂ − θ) at sample `k` (rad).
    pub fn angle_error(&self, k: usize) -> f64 {
        wrap_pi(self.theta_est[k] - self.theta[k])
    }

    /// Write the trace as CSV, keeping every `every`-th sample.
    pub fn write_csv(&self, w: &mut impl std::io::Write, every: usize) -> std::io::Result<()> {
        writeln!(
            w,
            "t,n_ref_rpm,n_rpm,n_est_rpm,theta_rad,theta_est_rad,angle_err_rad,e_alpha_est,e_beta_est,i_q,i_q_ref,load_torque,observer_locked,startup_phase"
        )?;
        for k in (0..self.t.len()).step_by(every.max(1)) {
            writeln!(
                w,
                "{:.7},{:.6},{:.6},{:.6},{:.6},{:.6},{:.7},{:.5},{:.5},{:.5},{:.5},{:.4},{},{}",
                self.t[k],
                self.n_ref[k],
                self.n[k],
                self.n_est[k],
                self.theta[k],
                self.theta_est[k],
                self.angle_error(k),
                self.e_alpha[k],
                self.e_beta[k],
                self.i_q[k],
                self.i_q_ref[k],
                self.load[k],
                self.locked[k] as u8,
                self.phase[k] as u8
            )?;
        }
        Ok(())
    }
}

/// Run a scenario in process. Returns the trace (every sample).
pub fn run(sc: &Scenario) -> Result<Trace, ParamError> {
    let mut drive = Drive::new(sc.drive)?;
    // the averaged inverter with exact sensors is the bare motor model, bit for bit, while the
    // gates are on; with them off (`pwm_enable`) its diodes carry the current
    let inv = InverterParams {
        model: InverterModel::Averaged,
        u_dc: sc.u_dc,
        ..Default::default()
    };
    let mut sys = InverterPlant::new(sc.plant, inv, SensorParams::default())?;
    let t_s = sc.drive.control.t_s;
    let n = (sc.duration / t_s).round() as usize;
    let mut tr = Trace::with_capacity(n);
    // The command travels as phase voltages, as between two FMUs, so that the in-process loop
    // and an FMU co-simulation are bit-identical.
    // the plant's input starts at its start value (true) and follows the drive's output from
    // the first step on, as a master that connects them after initialization
    let (mut u_applied, mut pwm) = ([0.0; 3], true);
    let mut inp = DriveInputs {
        u_dc: sc.u_dc,
        ..Default::default()
    };
    for k in 0..n {
        let t = k as f64 * t_s;
        let (n_ref, load) = sc.references_at(t);
        inp.i_abc = sys.i_meas();
        inp.speed_ref = n_ref / RAD_S_TO_RPM;
        let out = *drive.step(&inp).expect("plant outputs are finite");
        sys.set_pwm_enable(pwm);
        sys.step(u_applied, [0.5; 3], load, t_s);
        (u_applied, pwm) = (out.u_abc, out.pwm_enable);

        let plant = &sys.plant;
        let ps = plant.state();
        tr.t.push((k + 1) as f64 * t_s);
        tr.n_ref.push(n_ref);
        tr.n.push(ps.omega_m * RAD_S_TO_RPM);
        tr.n_est.push(out.speed_est * RAD_S_TO_RPM);
        tr.theta.push(plant.theta_e());
        tr.theta_est.push(out.theta_est);
        tr.e_alpha.push(out.e_ab_est.alpha);
        tr.e_beta.push(out.e_ab_est.beta);
        tr.i_q.push(out.i_dq.q);
        tr.i_q_ref.push(out.i_dq_ref.q);
        tr.load.push(load);
        tr.locked.push(out.observer_locked);
        tr.phase.push(out.startup_phase);
        if let Some(e) = out.event {
            tr.events.push(((k + 1) as f64 * t_s, e));
        }
        tr.i_peak = tr.i_peak.max(ps.i_ab.norm());
        if tr.identified_at.is_none() && drive.identified().level >= 2 {
            tr.identified_at = Some((k + 1) as f64 * t_s);
        }
        if !(ps.omega_m.is_finite() && out.theta_est.is_finite() && out.u_ab.is_finite()) {
            tr.non_finite = true;
            break;
        }
    }
    tr.identified = *drive.identified();
    Ok(tr)
}
