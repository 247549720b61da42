//! Co-Simulation stepping: fmi2DoStep with its argument checks and events, the status queries,
//! and the functions of capabilities the FMUs do not declare.

use super::*;

/// fmi2DoStep: the communication point must be the FMU's time, h > 0, not past the stop time.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn do_step<M: Model>(
    c: fmi2Component,
    t: fmi2Real,
    h: fmi2Real,
    _no_set_prior: fmi2Boolean,
) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::DoStep, "fmi2DoStep", |inst| {
            let sim = &mut inst.sim;
            let tol = 1e-4 * sim.model.time_resolution() + 1e-12 * sim.time.abs();
            // Every argument check in one branch (NaN fails each comparison); the refusals,
            // which name the argument and the limit, are out of line.
            let stop = sim.stop_time.unwrap_or(f64::INFINITY);
            // 0 < h < ∞ in one comparison: the bits of a positive finite double minus one are
            // below those of +∞ minus one; 0, negatives, ∞ and NaN wrap or lie above.
            let h_ok = h.to_bits().wrapping_sub(1) < f64::INFINITY.to_bits() - 1;
            let valid = h_ok & ((t - sim.time).abs() <= tol);
            if !(valid && t + h <= stop + tol) {
                return step_refused(sim, t, h, tol);
            }
            let result = sim.model.do_step(sim.time, h);
            if result.is_ok() && !sim.model.has_events() {
                sim.time = t + h;
                return Ok(Status::Ok);
            }
            step_finished(inst, t, h, result)
        })
    }
}

/// Why fmi2DoStep(t, h) is refused (out of line).
#[cold]
#[inline(never)]
pub(super) fn step_refused<M: Model>(sim: &Sim<M>, t: f64, h: f64, tol: f64) -> R {
    if !(h.is_finite() && h > 0.0) {
        return err(format!(
            "communicationStepSize = {h} must be > 0 and finite"
        ));
    }
    if !t.is_finite() || (t - sim.time).abs() > tol {
        return err(format!(
            "currentCommunicationPoint = {t} does not match the FMU's time {} (tolerance {tol:e} s)",
            sim.time
        ));
    }
    match sim.stop_time {
        Some(stop) => err(format!("the step to {} passes the stop time {stop}", t + h)),
        None => err(format!("fmi2DoStep({t}, {h}) refused")),
    }
}

/// The end of a step that raised events or failed: log the events, set the time or the state
/// (out of line: the per-sample step has neither).
#[cold]
#[inline(never)]
pub(super) fn step_finished<M: Model>(
    inst: &mut Instance<M>,
    t: f64,
    h: f64,
    result: Result<(), StepError>,
) -> R {
    let mut events = Vec::new();
    if inst.sim.model.has_events() {
        inst.sim.model.drain_events(&mut |e| events.push(e));
    }
    for e in &events {
        let status = if e.warning {
            Status::Warning
        } else {
            Status::Ok
        };
        inst.log(status, e.category, &format!("t = {}: {}", t + h, e.text));
    }
    let sim = &mut inst.sim;
    match result {
        Ok(()) => {
            sim.time = t + h;
            // A warning raised during the step (e.g. loss of lock) is also the status.
            Ok(if events.iter().any(|e| e.warning) {
                Status::Warning
            } else {
                Status::Ok
            })
        }
        Err(StepError::Error(m)) => err(m),
        Err(StepError::Terminate(m)) => {
            sim.state = State::StepFailed;
            sim.terminated = true;
            Err(Fail::Discard(format!(
                "{m}; the simulation cannot go on (Terminated = true)"
            )))
        }
    }
}

/// fmi2CancelStep: steps are never asynchronous, so there is nothing to cancel.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn cancel_step<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::CancelStep, "fmi2CancelStep", |_| {
            err("not supported")
        })
    }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn get_real_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::GetStatus, "fmi2GetRealStatus", |inst| {
            if value.is_null() {
                return err("value is NULL");
            }
            if kind != fmi2LastSuccessfulTime {
                return Err(Fail::Discard(format!(
                    "status kind {kind} is not available as Real (only fmi2LastSuccessfulTime = 2)"
                )));
            }
            *value = inst.sim.time;
            Ok(Status::Ok)
        })
    }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn get_boolean_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::GetStatus, "fmi2GetBooleanStatus", |inst| {
            if value.is_null() {
                return err("value is NULL");
            }
            if kind != fmi2Terminated {
                return Err(Fail::Discard(format!(
                    "status kind {kind} is not available as Boolean (only fmi2Terminated = 3)"
                )));
            }
            *value = if inst.sim.terminated {
                fmi2True
            } else {
                fmi2False
            };
            Ok(Status::Ok)
        })
    }
}

/// fmi2GetStatus, fmi2GetIntegerStatus, fmi2GetStringStatus: nothing to report (no
/// asynchronous steps): fmi2Discard with a log line.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn get_other_status<M: Model>(c: fmi2Component, name: &str) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::GetStatus, name, |_| {
            Err(Fail::Discard(
                "no status of this kind is provided (steps are never asynchronous)".into(),
            ))
        })
    }
}

/// Functions of capabilities the FMUs do not declare: fmi2Error with a log line.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn unsupported<M: Model>(
    c: fmi2Component,
    func: Func,
    name: &str,
    why: &str,
) -> fmi2Status {
    unsafe { call::<M>(c, func, name, |_| err(why.to_string())) }
}
