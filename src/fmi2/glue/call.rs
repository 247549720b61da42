//! The call guard around every entry point but fmi2Instantiate/fmi2FreeInstance: the instance
//! pointer checked, the state machine consulted, the body run inside `catch_unwind`, and a
//! failure or a panic logged and mapped to its status.

use super::*;

pub(super) fn panic_message(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

/// Run `body` on the instance behind `c` if `func` is legal in its state; map the result and
/// any panic to an fmi2Status.
///
/// # Safety
/// `c` must be NULL or a pointer returned by [`instantiate`] for the same `M` and not freed.
pub(super) unsafe fn call<M: Model>(
    c: fmi2Component,
    func: Func,
    name: &str,
    body: impl FnOnce(&mut Instance<M>) -> R,
) -> fmi2Status {
    // SAFETY: per the contract above, c is NULL or an instance (of this or another FMU).
    if c.is_null() || !unsafe { has_header::<M>(c, INSTANCE_MAGIC) } {
        return Status::Error as c_int;
    }
    // SAFETY: an instance of model M, created by `instantiate`.
    let inst = unsafe { &mut *(c as *mut Instance<M>) };
    let result = catch_unwind(AssertUnwindSafe(|| {
        if !allowed(func, inst.sim.state) {
            return illegal(inst.sim.state);
        }
        body(&mut *inst)
    }));
    match result {
        Ok(Ok(s)) => s as c_int,
        Ok(Err(f)) => failed(inst, name, f),
        Err(p) => panicked(inst, name, p),
    }
}

/// The status of a call that failed, logged (out of line: the per-sample calls keep a small
/// frame).
#[cold]
#[inline(never)]
pub(super) fn failed<M: Model>(inst: &mut Instance<M>, name: &str, f: Fail) -> fmi2Status {
    inst.log_fail(name, &f);
    match f {
        Fail::Error(_) => Status::Error as c_int,
        Fail::Discard(_) => Status::Discard as c_int,
    }
}

/// A panic caught at the boundary: the instance becomes Fatal, and the panic is logged (out of
/// line).
#[cold]
#[inline(never)]
pub(super) fn panicked<M: Model>(
    inst: &mut Instance<M>,
    name: &str,
    p: Box<dyn Any + Send>,
) -> fmi2Status {
    inst.sim.state = State::Fatal;
    let msg = format!("{name}: internal error (panic): {}", panic_message(&*p));
    // Logging itself must not unwind into the importer.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        inst.log(Status::Fatal, "logStatusFatal", &msg)
    }));
    Status::Fatal as c_int
}

/// The refusal of a call the state machine does not allow (out of line).
#[cold]
#[inline(never)]
pub(super) fn illegal(state: State) -> R {
    err(format!("illegal call in state {}", state.name()))
}
