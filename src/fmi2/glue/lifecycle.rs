//! Instantiation, debug logging, experiment set-up, initialization, termination and reset.

use super::*;

/// fmi2Instantiate.
///
/// # Safety
/// Pointer arguments must be NULL or valid per the FMI 2.0 contract.
pub unsafe fn instantiate<M: Model>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    let r = catch_unwind(|| {
        if functions.is_null() {
            return core::ptr::null_mut();
        }
        // SAFETY: non-NULL; copied so that the importer's struct need not outlive this call.
        let cb = unsafe { *functions };
        let Some(logger) = cb.logger else {
            return core::ptr::null_mut();
        };
        let name = opt_str(instance_name).unwrap_or_default();
        let all_categories = (1u64 << M::info().log_categories.len()) - 1;
        let inst = Instance::<M> {
            magic: INSTANCE_MAGIC,
            model: model_tag::<M>(),
            name: cstr_lossy(if name.is_empty() { "?" } else { &name }),
            env: cb.componentEnvironment,
            logger,
            logging_on: logging_on != fmi2False,
            categories: all_categories,
            sim: Sim::new(),
            by_vr: vec![UNKNOWN],
            inputs: vec![InputSlot::CLOSED],
            real_get: Vec::new(),
            real_set: Vec::new(),
        };
        let refuse = |msg: String| {
            inst.log(
                Status::Error,
                "logStatusError",
                &format!("fmi2Instantiate: {msg}"),
            );
            core::ptr::null_mut()
        };
        if name.is_empty() {
            return refuse("the instance name is NULL or empty".into());
        }
        if fmu_type != fmi2CoSimulation {
            return refuse(format!(
                "fmuType = {fmu_type}: {} supports Co-Simulation (fmi2CoSimulation = 1) only",
                M::info().model_identifier
            ));
        }
        let expected = M::guid();
        match opt_str(guid) {
            None => return refuse(format!("the GUID is NULL; expected {expected}")),
            Some(g) if g != expected => {
                return refuse(format!(
                    "wrong GUID {g}: this binary is {} with GUID {expected} (modelDescription.xml and binary do not match)",
                    M::info().model_identifier
                ))
            }
            Some(_) => {}
        }
        let mut inst = inst;
        resolve(&mut inst);
        // The models use no resources; the location is accepted in any form, or NULL.
        inst.log(
            Status::Ok,
            "logEvents",
            &format!(
                "fmi2Instantiate: {} (GUID {expected}), resources {:?}",
                M::info().model_identifier,
                opt_str(resource_location)
            ),
        );
        Box::into_raw(Box::new(inst)) as fmi2Component
    });
    r.unwrap_or(core::ptr::null_mut())
}

/// fmi2FreeInstance; NULL is a no-op.
///
/// # Safety
/// `c` must be NULL or a live instance of `M`.
pub unsafe fn free_instance<M: Model>(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(|| {
        // SAFETY: per the contract.
        if !unsafe { has_header::<M>(c, INSTANCE_MAGIC) } {
            return;
        }
        // SAFETY: an instance of model M.
        let inst = unsafe { &mut *(c as *mut Instance<M>) };
        inst.magic = 0;
        // SAFETY: created by Box::into_raw in `instantiate`.
        drop(unsafe { Box::from_raw(c as *mut Instance<M>) });
    });
}

/// fmi2SetDebugLogging.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn set_debug_logging<M: Model>(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::SetDebugLogging, "fmi2SetDebugLogging", |inst| {
            let on = logging_on != fmi2False;
            let cats = slice(categories, n, "categories")?;
            let mut mask = 0u64;
            for &p in cats {
                let name = opt_str(p).ok_or_else(|| Fail::Error("a category is NULL".into()))?;
                let i = Instance::<M>::category_index(&name).ok_or_else(|| {
                    let known: Vec<&str> = M::info().log_categories.iter().map(|c| c.0).collect();
                    Fail::Error(format!(
                        "unknown log category {name:?}; known: {}",
                        known.join(", ")
                    ))
                })?;
                mask |= 1 << i;
            }
            if n == 0 {
                inst.logging_on = on;
                inst.categories = (1u64 << M::info().log_categories.len()) - 1;
            } else if on {
                inst.logging_on = true;
                inst.categories |= mask;
            } else {
                inst.categories &= !mask;
            }
            Ok(Status::Ok)
        })
    }
}

/// fmi2SetupExperiment.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn setup_experiment<M: Model>(
    c: fmi2Component,
    _tolerance_defined: fmi2Boolean,
    _tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::SetupExperiment, "fmi2SetupExperiment", |inst| {
            if !start_time.is_finite() {
                return err(format!("startTime = {start_time} is not finite"));
            }
            let stop = if stop_time_defined != fmi2False {
                if !(stop_time.is_finite() && stop_time >= start_time) {
                    return err(format!(
                        "stopTime = {stop_time} must be finite and >= startTime = {start_time}"
                    ));
                }
                Some(stop_time)
            } else {
                None
            };
            inst.sim.start_time = start_time;
            inst.sim.time = start_time;
            inst.sim.stop_time = stop;
            Ok(Status::Ok)
        })
    }
}

/// fmi2EnterInitializationMode.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn enter_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe {
        call::<M>(
            c,
            Func::EnterInitializationMode,
            "fmi2EnterInitializationMode",
            |inst| {
                inst.sim.state = State::InitializationMode;
                Ok(Status::Ok)
            },
        )
    }
}

/// fmi2ExitInitializationMode: the parameters are validated as a whole and the core is built.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn exit_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe {
        call::<M>(
            c,
            Func::ExitInitializationMode,
            "fmi2ExitInitializationMode",
            |inst| {
                inst.sim.model.validate().map_err(Fail::Error)?;
                let t0 = inst.sim.start_time;
                inst.sim.model.start(t0).map_err(Fail::Error)?;
                inst.sim.time = t0;
                inst.sim.state = State::StepComplete;
                // what the model has to say about its configuration (e.g. the auto-tuning
                // design, a rated speed the DC link cannot reach)
                let mut events = Vec::new();
                if inst.sim.model.has_events() {
                    inst.sim.model.drain_events(&mut |e| events.push(e));
                }
                let mut status = Status::Ok;
                for e in &events {
                    let s = if e.warning {
                        status = Status::Warning;
                        Status::Warning
                    } else {
                        Status::Ok
                    };
                    inst.log(s, e.category, &e.text);
                }
                Ok(status)
            },
        )
    }
}

/// fmi2Terminate.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::Terminate, "fmi2Terminate", |inst| {
            inst.sim.state = State::Terminated;
            Ok(Status::Ok)
        })
    }
}

/// fmi2Reset: back to the state after fmi2Instantiate, start values included.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::Reset, "fmi2Reset", |inst| {
            inst.sim = Sim::new();
            Ok(Status::Ok)
        })
    }
}
