//! Metrics of docs/design.md §7, computed from a [`Trace`].
//!
//! The timeline is split into segments at every event. For each segment:
//! * steady window: the last 20 ms of the segment;
//! * convergence time: first time after the segment start from which |n − n*| ≤ 2 % of |n*|
//!   holds to the end of the segment (for a load segment this is the recovery time);
//! * fluctuation: max − min of n over the steady window;
//! * max |n̂ − n| over the transient (segment start to steady window) and the steady window;
//! * mean and max |wrap(θ̂ − θ)| over the steady window;
//! * load segments: the largest drop of n below the reference.

use super::{Scenario, Trace};
use crate::sim::Event;

/// Steady window length (s).
pub const STEADY_WINDOW: f64 = 0.020;
/// Convergence band (fraction of |n*|).
pub const BAND: f64 = 0.02;

/// Metrics of one segment of the timeline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentMetrics {
    /// Segment start (s) and what happened there.
    pub t_start: f64,
    pub event: Event,
    /// Speed reference in the segment (r/min).
    pub n_ref: f64,
    /// Time from the segment start into the 2 % band for good (s); None if never.
    pub convergence: Option<f64>,
    /// max − min of n in the steady window (r/min).
    pub fluctuation: f64,
    /// max |n̂ − n| before the steady window (r/min).
    pub max_speed_err_transient: f64,
    /// max |n̂ − n| in the steady window (r/min).
    pub max_speed_err_steady: f64,
    /// mean and max |wrap(θ̂ − θ)| in the steady window (rad).
    pub angle_err_mean: f64,
    pub angle_err_max: f64,
    /// Mean of n − n* in the steady window (r/min).
    pub steady_offset: f64,
    /// Largest drop of n below n* in the segment (r/min) — meaningful for load steps.
    pub max_drop: f64,
    /// Overshoot of n beyond n* in the direction of the step (r/min).
    pub overshoot: f64,
    /// Fraction of the steady window with `observer_locked`.
    pub locked_fraction: f64,
}

/// Metrics of a whole run.
#[derive(Clone, Debug)]
pub struct Metrics {
    pub segments: Vec<SegmentMetrics>,
    pub i_peak: f64,
    pub finite: bool,
}

impl Metrics {
    pub fn compute(sc: &Scenario, tr: &Trace) -> Self {
        let b = sc.boundaries();
        let mut segments = Vec::new();
        let idx = |t: f64| tr.t.partition_point(|&x| x <= t + 1e-12);
        for (j, &(t0, ev)) in sc.events.iter().enumerate() {
            let t1 = b
                .iter()
                .copied()
                .find(|&x| x > t0 + 1e-12)
                .unwrap_or(sc.duration);
            // skip an event that shares its time with a later one
            if sc
                .events
                .get(j + 1)
                .is_some_and(|e| (e.0 - t0).abs() < 1e-12)
            {
                continue;
            }
            let (k0, k1) = (idx(t0), idx(t1).min(tr.t.len()));
            if k1 <= k0 {
                continue;
            }
            let ks = idx((t1 - STEADY_WINDOW).max(t0)).min(k1 - 1);
            let n_ref = tr.n_ref[k1 - 1];
            let n_prev = if k0 > 0 { tr.n[k0 - 1] } else { 0.0 };
            let band = BAND * n_ref.abs();
            // convergence: last sample outside the band
            let mut last_out = None;
            for k in (k0..k1).rev() {
                if (tr.n[k] - n_ref).abs() > band {
                    last_out = Some(k);
                    break;
                }
            }
            let convergence = match last_out {
                None => Some(0.0),
                Some(k) if k + 1 < k1 => Some(tr.t[k + 1] - t0),
                Some(_) => None,
            };
            let steady = ks..k1;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            let (mut e_st, mut a_sum, mut a_max, mut off, mut locked) =
                (0.0f64, 0.0, 0.0f64, 0.0, 0);
            for k in steady.clone() {
                lo = lo.min(tr.n[k]);
                hi = hi.max(tr.n[k]);
                e_st = e_st.max((tr.n_est[k] - tr.n[k]).abs());
                let a = tr.angle_error(k).abs();
                a_sum += a;
                a_max = a_max.max(a);
                off += tr.n[k] - n_ref;
                locked += tr.locked[k] as usize;
            }
            let m = steady.len() as f64;
            let mut e_tr = 0.0f64;
            let (mut drop, mut over) = (0.0f64, 0.0f64);
            let dir = (n_ref - n_prev).signum();
            for k in k0..k1 {
                if k < ks {
                    e_tr = e_tr.max((tr.n_est[k] - tr.n[k]).abs());
                }
                drop = drop.max(n_ref.signum() * (n_ref - tr.n[k]));
                over = over.max(dir * (tr.n[k] - n_ref));
            }
            segments.push(SegmentMetrics {
                t_start: t0,
                event: ev,
                n_ref,
                convergence,
                fluctuation: hi - lo,
                max_speed_err_transient: e_tr,
                max_speed_err_steady: e_st,
                angle_err_mean: a_sum / m,
                angle_err_max: a_max,
                steady_offset: off / m,
                max_drop: if matches!(ev, Event::Load(_)) {
                    drop
                } else {
                    0.0
                },
                overshoot: if matches!(ev, Event::Speed(_)) {
                    over
                } else {
                    0.0
                },
                locked_fraction: locked as f64 / m,
            });
        }
        Self {
            segments,
            i_peak: tr.i_peak,
            finite: !tr.non_finite,
        }
    }

    /// The first segment (the start-up step).
    pub fn first(&self) -> &SegmentMetrics {
        &self.segments[0]
    }

    /// The last segment.
    pub fn last(&self) -> &SegmentMetrics {
        self.segments.last().expect("at least one segment")
    }
}

/// Start-up figures of a run from standstill (S8), all on the plant's true speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartupSummary {
    /// Time (s) from which |n − n*| ≤ 2 % of |n*| holds to the end; None if never.
    pub t_band: Option<f64>,
    /// Time (s) from which `observer_locked` holds to the end; None if not locked at the end.
    pub t_locked: Option<f64>,
    /// Time (s) the closed loop was entered (last time), None if never.
    pub t_closed: Option<f64>,
    /// Most negative dir·n (r/min) after the align phase (0 if never against the command).
    pub wrong_way: f64,
    /// Most negative dir·n (r/min) during the align phase (the rotor turning into the align axis).
    pub align_excursion: f64,
    /// Largest phase-current magnitude (A).
    pub i_peak: f64,
    /// Supervision faults.
    pub faults: usize,
}

impl StartupSummary {
    pub fn compute(tr: &Trace) -> Self {
        use crate::numeric::StartupPhase as P;
        let n_ref = *tr.n_ref.last().expect("non-empty trace");
        let dir = n_ref.signum();
        let band = BAND * n_ref.abs();
        let last_out = (0..tr.n.len())
            .rev()
            .find(|&k| (tr.n[k] - n_ref).abs() > band);
        let after = |last: Option<usize>| match last {
            None => Some(tr.t[0]),
            Some(k) if k + 1 < tr.t.len() => Some(tr.t[k + 1]),
            Some(_) => None,
        };
        let last_unlocked = (0..tr.locked.len()).rev().find(|&k| !tr.locked[k]);
        let t_closed = (1..tr.phase.len())
            .rev()
            .find(|&k| tr.phase[k] == P::ClosedLoop && tr.phase[k - 1] != P::ClosedLoop)
            .map(|k| tr.t[k]);
        let mut wrong_way = 0.0f64;
        let mut align_excursion = 0.0f64;
        for k in 0..tr.n.len() {
            let v = (dir * tr.n[k]).min(0.0);
            match tr.phase[k] {
                P::Align | P::Stopped => align_excursion = align_excursion.min(v),
                _ => wrong_way = wrong_way.min(v),
            }
        }
        Self {
            t_band: after(last_out),
            t_locked: after(last_unlocked),
            t_closed,
            wrong_way,
            align_excursion,
            i_peak: tr.i_peak,
            faults: tr.events.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::control::params::ObserverKind;

    /// A synthetic trace with known properties: the metrics must recover them.
    #[test]
    fn metrics_of_a_synthetic_first_order_response() {
        let mut sc = Scenario::named("S1", ObserverKind::Ifsmo).unwrap();
        sc.duration = 0.05;
        let t_s = 1e-5;
        let tau = 0.002;
        let mut tr = Trace::default();
        let n = (sc.duration / t_s) as usize;
        for k in 0..n {
            let t = (k + 1) as f64 * t_s;
            let v = 1000.0 * (1.0 - (-t / tau).exp());
            tr.t.push(t);
            tr.n_ref.push(1000.0);
            tr.n.push(v);
            tr.n_est.push(v + 0.5);
            tr.theta.push(1.0);
            tr.theta_est.push(1.01);
            tr.e_alpha.push(0.0);
            tr.e_beta.push(0.0);
            tr.i_q.push(0.0);
            tr.i_q_ref.push(0.0);
            tr.load.push(0.0);
            tr.locked.push(true);
            tr.phase.push(crate::numeric::StartupPhase::ClosedLoop);
        }
        let m = Metrics::compute(&sc, &tr);
        let s = m.first();
        let expect = -tau * (0.02f64).ln();
        assert!(
            (s.convergence.unwrap() - expect).abs() < 2.0 * t_s,
            "{:?}",
            s.convergence
        );
        assert!((s.angle_err_max - 0.01).abs() < 1e-9);
        assert!((s.max_speed_err_steady - 0.5).abs() < 1e-9);
        assert!(s.fluctuation < 1e-3);
        assert_eq!(s.locked_fraction, 1.0);
    }
}
