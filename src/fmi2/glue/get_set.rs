//! fmi2GetXXX and fmi2SetXXX: the per-sample Real paths on the field tables, the general paths
//! through the variables' accessors, every reference resolved and every value checked before
//! anything is written.

use super::*;

/// Read variables of one access type into `out` via `conv`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub(super) unsafe fn get<M: Model, T>(
    c: fmi2Component,
    name: &str,
    ty: AccessType,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut T,
    conv: fn(f64) -> T,
) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::Get, name, |inst| {
            let (vrs, out) = arrays_mut(vr, value, n)?;
            get_in(inst, ty, vrs, out, conv)
        })
    }
}

/// fmi2GetXXX through the read accessors, on checked arrays (out of line for fmi2GetReal,
/// whose per-sample case reads the fields directly).
#[inline(never)]
pub(super) fn get_in<M: Model, T>(
    inst: &Instance<M>,
    ty: AccessType,
    vrs: &[fmi2ValueReference],
    out: &mut [T],
    conv: fn(f64) -> T,
) -> R {
    // Resolve every reference before writing anything: one check per reference, one branch
    // per call.
    let by_vr = inst.by_vr.as_slice();
    let family = ty as u8;
    let known = vrs
        .iter()
        .fold(true, |ok, &r| ok & (entry(by_vr, r).family == family));
    if !known {
        return unknown_reference(inst, vrs, ty);
    }
    if inst.sim.state == State::InitializationMode {
        return get_preview(inst, vrs, out, ty, conv);
    }
    let model = &inst.sim.model;
    for (o, &r) in out.iter_mut().zip(vrs) {
        *o = conv((M::vars()[entry(by_vr, r).row as usize].get)(model));
    }
    Ok(Status::Ok)
}

/// The error of the first reference in `vrs` that `ty` does not serve (out of line).
#[cold]
#[inline(never)]
pub(super) fn unknown_reference<M: Model>(
    inst: &Instance<M>,
    vrs: &[fmi2ValueReference],
    ty: AccessType,
) -> R {
    for &r in vrs {
        slot_only::<M>(&inst.by_vr, r, ty)?;
    }
    err("a value reference does not resolve")
}

/// In Initialization Mode the outputs are the initial values the parameters set so far imply
/// (e.g. the plant's initial angle): read them from a started copy. (Out of line: the copy's
/// stack frame stays out of the per-sample fmi2GetXXX.)
#[inline(never)]
pub(super) fn get_preview<M: Model, T>(
    inst: &Instance<M>,
    vrs: &[fmi2ValueReference],
    out: &mut [T],
    ty: AccessType,
    conv: fn(f64) -> T,
) -> R {
    let mut m = inst.sim.model.clone();
    let started = m.validate().is_ok() && m.start(inst.sim.start_time).is_ok();
    let model = if started { &m } else { &inst.sim.model };
    for (o, &r) in out.iter_mut().zip(vrs) {
        *o = conv((slot::<M>(&inst.by_vr, r, ty)?.0.get)(model));
    }
    Ok(Status::Ok)
}

/// May `v` be set in state `s`?
#[inline]
pub(super) fn settable<M>(v: &Var<M>, s: State) -> Result<(), Fail> {
    match (v.causality, v.variability, s) {
        (Causality::Output, _, _) => err(format!("{} is an output and cannot be set", v.name)),
        (Causality::Parameter, Variability::Fixed, State::StepComplete) => err(format!(
            "{} is a fixed parameter: it can only be set before fmi2ExitInitializationMode",
            v.name
        )),
        _ => Ok(()),
    }
}

/// Write variables of one access type; all references and values are checked first, and
/// parameters changed after initialization are validated as a set before the model sees them.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub(super) unsafe fn set<M: Model, T: Copy>(
    c: fmi2Component,
    name: &str,
    ty: AccessType,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const T,
    conv: fn(T) -> f64,
) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::Set, name, |inst| {
            let (vrs, vals) = arrays(vr, value, n)?;
            set_in(inst, name, ty, vrs, vals, conv)
        })
    }
}

/// fmi2SetInteger/fmi2SetBoolean (and fmi2SetString, which has no variables) through the write
/// accessors, on checked arrays (fmi2SetReal writes the fields of its inputs directly and
/// takes [`set_checked`] for everything else).
#[inline(never)]
pub(super) fn set_in<M: Model, T: Copy>(
    inst: &mut Instance<M>,
    name: &str,
    ty: AccessType,
    vrs: &[fmi2ValueReference],
    vals: &[T],
    conv: fn(T) -> f64,
) -> R {
    // Plain inputs, every value inside its range. One check per value (the sentinel's empty
    // range refuses unknown and non-plain references), one branch per call, then the writes.
    let (by_vr, inputs) = (inst.by_vr.as_slice(), inst.inputs.as_slice());
    let family = ty as u8;
    let plain = vrs.iter().zip(vals).fold(true, |ok, (&r, &x)| {
        let s = entry(by_vr, r);
        let p = InputSlot::of(inputs, s);
        let v = conv(x);
        ok & (s.family == family) & (v >= p.lo) & (v <= p.hi)
    });
    if plain {
        let m = &mut inst.sim.model;
        for (&r, &x) in vrs.iter().zip(vals) {
            (InputSlot::of(inputs, entry(by_vr, r)).set)(m, conv(x));
        }
        return Ok(Status::Ok);
    }
    set_checked(inst, name, ty, vrs, vals, conv)
}

/// fmi2SetXXX with every check that names the variable and the limit, and parameters changed
/// after initialization validated as a set on a trial copy (out of line: the copy's stack
/// frame stays out of the per-sample path).
#[inline(never)]
pub(super) fn set_checked<M: Model, T: Copy>(
    inst: &mut Instance<M>,
    name: &str,
    ty: AccessType,
    vrs: &[fmi2ValueReference],
    vals: &[T],
    conv: fn(T) -> f64,
) -> R {
    let by_vr = &inst.by_vr;
    let apply = |m: &mut M| {
        for (&r, &x) in vrs.iter().zip(vals) {
            if let Ok((Var { set: Some(set), .. }, _)) = slot::<M>(by_vr, r, ty) {
                set(m, conv(x));
            }
        }
    };
    let state = inst.sim.state;
    let mut any_param = false;
    for (&r, &x) in vrs.iter().zip(vals) {
        let v = inst.var(r, ty)?;
        settable(v, state)?;
        v.check_value(conv(x)).map_err(Fail::Error)?;
        any_param |= v.causality == Causality::Parameter;
    }
    if any_param && state == State::StepComplete {
        let mut trial = inst.sim.model.clone();
        apply(&mut trial);
        trial.validate().map_err(Fail::Error)?;
        trial.apply_params().map_err(Fail::Error)?;
        inst.sim.model = trial;
        inst.log(
            Status::Ok,
            "logEvents",
            &format!("{name}: parameters changed"),
        );
    } else {
        apply(&mut inst.sim.model);
    }
    Ok(Status::Ok)
}

pub(super) fn real_out(x: f64) -> f64 {
    x
}

pub(super) fn int_out(x: f64) -> c_int {
    x as c_int
}

pub(super) fn bool_out(x: f64) -> c_int {
    if x != 0.0 {
        fmi2True
    } else {
        fmi2False
    }
}

pub(super) fn real_in(x: f64) -> f64 {
    x
}

pub(super) fn int_in(x: c_int) -> f64 {
    x as f64
}

pub(super) fn bool_in(x: c_int) -> f64 {
    (x != fmi2False) as u8 as f64
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn get_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *mut fmi2Real,
) -> fmi2Status {
    let body = |inst: &mut Instance<M>| {
        let (vrs, out) = arrays_mut(vr, v, n)?;
        // The per-sample case: every reference an f64 field of the model, read directly
        // (outside Initialization Mode, where outputs are previewed). Every reference is
        // resolved before anything is written (a failing call leaves `value` as it was): one
        // check per reference, one branch per call, then the loads; anything else goes to the
        // general path.
        let table = inst.real_get.as_slice();
        let fast = vrs.iter().all(|&r| clamped(table, r).fast());
        if fast & (inst.sim.state != State::InitializationMode) {
            let base = &inst.sim.model as *const M as *const u8;
            for (o, &r) in out.iter_mut().zip(vrs) {
                // SAFETY: every reference passed, so each is inside the table (one past it would
                // have met the last entry, which has no field) and has the offset of an f64
                // inside M (`Var::field`, made by f64_field!).
                *o = unsafe {
                    let e = table.get_unchecked(r as usize);
                    base.add(e.offset()).cast::<f64>().read()
                };
            }
            return Ok(Status::Ok);
        }
        get_in::<M, f64>(inst, AccessType::Real, vrs, out, real_out)
    };
    // SAFETY: the FMI 2.0 contract of the arguments.
    unsafe { call::<M>(c, Func::Get, "fmi2GetReal", body) }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn get_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *mut fmi2Integer,
) -> fmi2Status {
    unsafe { get::<M, c_int>(c, "fmi2GetInteger", AccessType::Integer, vr, n, v, int_out) }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn get_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe { get::<M, c_int>(c, "fmi2GetBoolean", AccessType::Boolean, vr, n, v, bool_out) }
}

/// There are no String variables: only n = 0 succeeds.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        get::<M, fmi2String>(c, "fmi2GetString", AccessType::String, vr, n, v, |_| {
            core::ptr::null()
        })
    }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn set_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *const fmi2Real,
) -> fmi2Status {
    const NAME: &str = "fmi2SetReal";
    let body = |inst: &mut Instance<M>| {
        let (vrs, vals) = arrays(vr, v, n)?;
        // The per-sample case: Real inputs with a field, every value inside its range. One
        // check per value (every other reference has an empty range), one branch per call,
        // then the stores; anything else goes to the general path, which names it.
        let table = inst.real_set.as_slice();
        let fits = vrs.iter().zip(vals).all(|(&r, &x)| {
            let e = clamped(table, r);
            (x >= e.lo) & (x <= e.hi)
        });
        if fits {
            let base = &mut inst.sim.model as *mut M as *mut u8;
            for (&r, &x) in vrs.iter().zip(vals) {
                // SAFETY: every reference passed, so each is inside the table (one past it
                // would have met the sentinel, which no value passes) and has the offset of an
                // f64 input of M (`Var::field`, made by f64_field!), whose `set` is the plain
                // store to it.
                unsafe {
                    let e = table.get_unchecked(r as usize);
                    base.add(e.offset as usize).cast::<f64>().write(x)
                };
            }
            return Ok(Status::Ok);
        }
        set_checked::<M, f64>(inst, NAME, AccessType::Real, vrs, vals, real_in)
    };
    // SAFETY: the FMI 2.0 contract of the arguments.
    unsafe { call::<M>(c, Func::Set, NAME, body) }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn set_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *const fmi2Integer,
) -> fmi2Status {
    unsafe { set::<M, c_int>(c, "fmi2SetInteger", AccessType::Integer, vr, n, v, int_in) }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn set_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *const fmi2Boolean,
) -> fmi2Status {
    unsafe { set::<M, c_int>(c, "fmi2SetBoolean", AccessType::Boolean, vr, n, v, bool_in) }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    v: *const fmi2String,
) -> fmi2Status {
    unsafe { set::<M, fmi2String>(c, "fmi2SetString", AccessType::String, vr, n, v, |_| 0.0) }
}
