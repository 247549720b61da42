//! The generic FMI 2.0 Co-Simulation implementation for any [`Model`]: argument checks, the
//! state machine, logging, variable access through the table, time keeping, FMU states.
//!
//! Every entry point runs inside `catch_unwind`; a panic becomes fmi2Fatal with a logged
//! message and the instance enters the Fatal state. Every refused call returns fmi2Error with a
//! message through the importer's logger and leaves the instance as it was.

use super::state::{allowed, Func, State};
use super::types::*;
use crate::model::state_io::Reader;
use crate::model::{AccessType, Causality, Model, ModelInfo, StepError, Var, Variability};
use core::ffi::{c_char, c_int, CStr};
use std::any::Any;
use std::ffi::CString;
use std::panic::{catch_unwind, AssertUnwindSafe};

const INSTANCE_MAGIC: u64 = 0x4946_534d_4f5f_494e; // "IFSMO_IN"
const SNAPSHOT_MAGIC: u64 = 0x4946_534d_4f5f_534e; // "IFSMO_SN"
/// Header of the serialized FMU state.
const SER_MAGIC: &[u8; 8] = b"IFSMOFMU";
/// Version 2: the controller's state carries the rotated cos/sin of θ̂ and the plant's the
/// e^{jθ} memo of its integrator (version 1 had neither; it is refused, not converted).
/// Version 3: the controller's state adds the count of θ+π equilibrium corrections.
/// Version 4: the plant's state adds the switched inverter's carrier (whole periods, time into
/// the period, latched duty cycles, carried blanking, gate levels), the sensor-noise generator
/// and the last current sample. Older versions are refused, not converted.
const SER_VERSION: u32 = 5;

/// Why a call failed.
pub enum Fail {
    /// fmi2Error: the call was refused, nothing changed.
    Error(String),
    /// fmi2Discard.
    Discard(String),
}

type R = Result<Status, Fail>;

fn err<T>(msg: impl Into<String>) -> Result<T, Fail> {
    Err(Fail::Error(msg.into()))
}

/// Everything of an instance that an FMU state captures besides the model.
#[derive(Clone)]
struct Sim<M> {
    model: M,
    state: State,
    /// Current communication point (s).
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    terminated: bool,
}

impl<M: Model> Sim<M> {
    fn new() -> Self {
        Self {
            model: M::default(),
            state: State::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            terminated: false,
        }
    }
}

/// The first fields of an [`Instance`] and a [`Snapshot`] (both `repr(C)`): a magic number
/// and the model the object belongs to, read before a pointer from the importer is used as an
/// object of this model. Another FMU's instance or state (e.g. the plant's passed to the
/// controller) has a different `model` and is refused instead of being misread.
#[repr(C)]
struct Header {
    magic: u64,
    model: usize,
}

/// Identifies the model `M` of this binary: the address of its static [`ModelInfo`].
fn model_tag<M: Model>() -> usize {
    M::info() as *const ModelInfo as usize
}

/// Is `p` (non-NULL) an object with this magic number, of model `M`?
///
/// # Safety
/// `p` must point to at least 16 readable bytes.
unsafe fn has_header<M: Model>(p: *const core::ffi::c_void, magic: u64) -> bool {
    // SAFETY: per the contract; only the two header words are read.
    let h = unsafe { &*(p as *const Header) };
    h.magic == magic && h.model == model_tag::<M>()
}

/// A saved FMU state (fmi2GetFMUstate).
#[repr(C)]
struct Snapshot<M> {
    magic: u64,
    model: usize,
    sim: Sim<M>,
}

impl<M: Model> Snapshot<M> {
    fn new(sim: Sim<M>) -> Self {
        Self {
            magic: SNAPSHOT_MAGIC,
            model: model_tag::<M>(),
            sim,
        }
    }
}

/// One FMU instance.
#[repr(C)]
pub struct Instance<M> {
    magic: u64,
    model: usize,
    name: CString,
    env: fmi2ComponentEnvironment,
    logger: fmi2CallbackLogger,
    logging_on: bool,
    /// Enabled log categories, bit i = `ModelInfo::log_categories[i]`.
    categories: u64,
    sim: Sim<M>,
    /// The variable table resolved by value reference, one entry more than the largest
    /// reference: the sentinel (see [`Slot`]).
    by_vr: Vec<Slot>,
    /// The plain inputs, after the sentinel at index 0 (see [`InputSlot`]).
    inputs: Vec<InputSlot<M>>,
    /// fmi2GetReal by value reference (see [`RealGet`]), one entry more than the largest
    /// reference.
    real_get: Vec<RealGet>,
    /// fmi2SetReal by value reference (see [`RealSet`]), one entry more than the largest
    /// reference.
    real_set: Vec<RealSet>,
}

/// What the per-sample fmi2GetReal needs of a reference: the byte offset of its `f64` in the
/// model ([`Var::field`]), or the top bit set for a reference without one (another type, a
/// value computed by its `get`, an unknown or out-of-table reference: these are clamped to the
/// last entry, which has none), which sends the call to the general path.
#[derive(Clone, Copy, Debug)]
struct RealGet(u32);

impl RealGet {
    /// No field: the general path.
    const NONE: Self = Self(u32::MAX);

    /// The field at `offset` (below 2^31: an instance is far smaller).
    fn at(offset: u32) -> Self {
        assert!(offset < 1 << 31);
        Self(offset)
    }

    /// Has a field?
    #[inline(always)]
    fn fast(self) -> bool {
        self.0 >> 31 == 0
    }

    #[inline(always)]
    fn offset(self) -> usize {
        self.0 as usize
    }
}

/// What the per-sample fmi2SetReal needs of a reference: the accepted range and where the `f64`
/// of the input is in the model. A reference that is not a Real input with a field (including
/// the last entry, where unknown references are clamped) has the empty range (+Inf, −Inf),
/// which no value passes, and takes the general path, which names it. The range excludes NaN
/// and ±Inf (±f64::MAX where none is declared).
#[derive(Clone, Copy, Debug)]
struct RealSet {
    lo: f64,
    hi: f64,
    offset: u32,
}

/// The entry of `vr` in a per-reference table whose last entry is the sentinel.
#[inline(always)]
fn clamped<T: Copy>(table: &[T], vr: u32) -> T {
    let i = (vr as usize).min(table.len() - 1);
    // SAFETY: `resolve` makes every such table at least one entry long, so i < table.len().
    unsafe { *table.get_unchecked(i) }
}

/// A value reference resolved at instantiation (4 bytes): its row in the variable table, the
/// Get/Set family that serves it (`AccessType as u8`), and for a plain input (settable in every
/// state where Set is allowed, checked against its declared range only) its index in
/// [`Instance::inputs`]. Every other reference, known or not, has input index 0, the sentinel
/// input with an empty range; an unknown one also has the family [`NO_FAMILY`]. A reference
/// past the table is clamped to its last entry, such a sentinel, so the per-sample
/// fmi2Get/SetXXX resolve a reference with no branch of its own: it fails the one check of its
/// value and the call takes the slow path, which names it.
#[derive(Clone, Copy, Debug)]
struct Slot {
    row: u16,
    family: u8,
    input: u8,
}

/// The family of an unknown reference.
const NO_FAMILY: u8 = u8::MAX;

const UNKNOWN: Slot = Slot {
    row: 0,
    family: NO_FAMILY,
    input: 0,
};

/// The slot of `vr`: its own, or the sentinel for a reference past the table.
#[inline(always)]
fn entry(by_vr: &[Slot], vr: u32) -> Slot {
    let i = (vr as usize).min(by_vr.len() - 1);
    // SAFETY: `resolve` makes the table at least one entry long, so i < by_vr.len().
    unsafe { *by_vr.get_unchecked(i) }
}

/// What fmi2SetInteger/fmi2SetBoolean of a plain input needs: the accepted range (±f64::MAX where none is declared, so
/// that ±Inf and NaN fall outside) and the write accessor. The sentinel at index 0 has the
/// empty range (+Inf, −Inf), which no value passes.
struct InputSlot<M> {
    lo: f64,
    hi: f64,
    set: Setter<M>,
}

impl<M> Clone for InputSlot<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for InputSlot<M> {}

/// The sentinel's write accessor: never called (no value passes its range).
fn no_set<M>(_: &mut M, _: f64) {}

impl<M> InputSlot<M> {
    /// The sentinel input, at index 0 of every instance's table.
    const CLOSED: Self = InputSlot {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
        set: no_set::<M>,
    };

    /// The input of a slot.
    #[inline(always)]
    fn of(inputs: &[Self], s: Slot) -> &Self {
        debug_assert!((s.input as usize) < inputs.len());
        // SAFETY: every instance's table holds the sentinel at 0 from its creation, and
        // `resolve` gives a slot only the index of an input it pushed, so s.input < len.
        unsafe { inputs.get_unchecked(s.input as usize) }
    }
}

/// Resolve the variable table for an instance: slots by value reference, read accessors by
/// row, plain inputs densely (about 2 KiB for our models).
fn resolve<M: Model>(inst: &mut Instance<M>) {
    let vars = M::vars();
    let len = vars.iter().map(|v| v.vr).max().unwrap_or(0) as usize + 2;
    let mut by_vr = vec![UNKNOWN; len];
    let mut inputs = vec![InputSlot::CLOSED];
    for (row, v) in vars.iter().enumerate() {
        // (Real inputs are served by `real_set`, which covers each of them: test
        // every_real_input_has_a_field)
        let plain = v.causality == Causality::Input
            && matches!(
                v.ty,
                crate::model::VarType::Integer | crate::model::VarType::Boolean
            )
            && inputs.len() <= u8::MAX as usize;
        let input = match (plain, v.set) {
            (true, Some(set)) => {
                inputs.push(InputSlot {
                    lo: v.min.unwrap_or(-f64::MAX),
                    hi: v.max.unwrap_or(f64::MAX),
                    set,
                });
                (inputs.len() - 1) as u8
            }
            _ => 0,
        };
        by_vr[v.vr as usize] = Slot {
            row: row as u16,
            family: v.ty.access_type() as u8,
            input,
        };
    }
    inst.by_vr = by_vr;
    inst.inputs = inputs;
    // The direct tables, each one entry longer than the largest reference it serves (larger
    // references clamp to that last entry, which sends them to the general path). An entry
    // without a field is never read or written through.
    let fields = || {
        vars.iter()
            .filter(|v| v.ty == crate::model::VarType::Real)
            .filter_map(|v| Some((v, v.field?.offset() as u32)))
    };
    let end = |input: bool| {
        fields()
            .filter(|(v, _)| !input || v.causality == Causality::Input)
            .map(|(v, _)| v.vr as usize + 2)
            .max()
            .unwrap_or(1)
    };
    let mut real_get = vec![RealGet::NONE; end(false)];
    let mut real_set = vec![
        RealSet {
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
            offset: 0,
        };
        end(true)
    ];
    for (v, offset) in fields() {
        real_get[v.vr as usize] = RealGet::at(offset);
        if v.causality == Causality::Input {
            real_set[v.vr as usize] = RealSet {
                lo: v.min.unwrap_or(-f64::MAX),
                hi: v.max.unwrap_or(f64::MAX),
                offset,
            };
        }
    }
    inst.real_get = real_get;
    inst.real_set = real_set;
}

fn cstr_lossy(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{fffd}")).expect("NULs replaced")
}

fn panic_message(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".into()
    }
}

impl<M: Model> Instance<M> {
    fn category_index(name: &str) -> Option<usize> {
        M::info().log_categories.iter().position(|c| c.0 == name)
    }

    fn category_enabled(&self, cat: &str) -> bool {
        let all = Self::category_index("logAll").is_some_and(|i| self.categories & (1 << i) != 0);
        all || Self::category_index(cat).is_some_and(|i| self.categories & (1 << i) != 0)
    }

    /// Send a message to the importer. Errors and fatal errors are always sent; other messages
    /// when logging is on and their category is enabled.
    pub fn log(&self, status: Status, category: &str, msg: &str) {
        let forced = status >= Status::Error;
        if !(forced || self.logging_on && self.category_enabled(category)) {
            return;
        }
        let cat = cstr_lossy(category);
        let text = cstr_lossy(msg);
        // SAFETY: the logger comes from the importer's callback struct and was checked non-NULL
        // at instantiation; the format "%s" consumes exactly the one string argument passed.
        unsafe {
            (self.logger)(
                self.env,
                self.name.as_ptr(),
                status as c_int,
                cat.as_ptr(),
                c"%s".as_ptr(),
                text.as_ptr(),
            );
        }
    }

    fn log_fail(&self, func: &str, f: &Fail) {
        match f {
            Fail::Error(m) => self.log(Status::Error, "logStatusError", &format!("{func}: {m}")),
            Fail::Discard(m) => {
                self.log(Status::Warning, "logStatusWarning", &format!("{func}: {m}"));
            }
        }
    }

    fn var(&self, vr: u32, ty: AccessType) -> Result<&'static Var<M>, Fail> {
        Ok(slot::<M>(&self.by_vr, vr, ty)?.0)
    }
}

/// The variable with value reference `vr` served by the Get/Set family `ty`, and its slot.
#[inline]
fn slot<M: Model>(
    by_vr: &[Slot],
    vr: u32,
    ty: AccessType,
) -> Result<(&'static Var<M>, Slot), Fail> {
    if let Some(s) = by_vr.get(vr as usize) {
        if s.family == ty as u8 {
            if let Some(v) = M::vars().get(s.row as usize) {
                return Ok((v, *s));
            }
        }
    }
    lookup_failed::<M, _>(by_vr, vr, ty)
}

/// The slot of `vr` for the family `ty`, without touching the variable table.
#[inline]
fn slot_only<M: Model>(by_vr: &[Slot], vr: u32, ty: AccessType) -> Result<Slot, Fail> {
    match by_vr.get(vr as usize) {
        Some(s) if s.family == ty as u8 => Ok(*s),
        _ => lookup_failed::<M, _>(by_vr, vr, ty),
    }
}

/// Why `vr` does not resolve for `ty` (kept out of line: the per-sample path never gets here).
#[cold]
#[inline(never)]
fn lookup_failed<M: Model, T>(by_vr: &[Slot], vr: u32, ty: AccessType) -> Result<T, Fail> {
    let vars = M::vars();
    match by_vr.get(vr as usize).filter(|s| s.family != NO_FAMILY) {
        Some(s) => {
            let v = &vars[s.row as usize];
            err(format!(
                "value reference {vr} is {} of type {}, not {}",
                v.name,
                v.ty.access_type().name(),
                ty.name()
            ))
        }
        None => err(format!(
            "unknown value reference {vr} for type {}",
            ty.name()
        )),
    }
}

/// Run `body` on the instance behind `c` if `func` is legal in its state; map the result and
/// any panic to an fmi2Status.
///
/// # Safety
/// `c` must be NULL or a pointer returned by [`instantiate`] for the same `M` and not freed.
unsafe fn call<M: Model>(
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
fn failed<M: Model>(inst: &mut Instance<M>, name: &str, f: Fail) -> fmi2Status {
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
fn panicked<M: Model>(inst: &mut Instance<M>, name: &str, p: Box<dyn Any + Send>) -> fmi2Status {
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
fn illegal(state: State) -> R {
    err(format!("illegal call in state {}", state.name()))
}

/// The refusal of a NULL array with a count above 0 (out of line).
#[cold]
#[inline(never)]
fn null_array<T>(what: &str, n: usize) -> Result<T, Fail> {
    err(format!("{what} is NULL but nvr = {n}"))
}

/// The two arrays of an fmi2GetXXX call, `n` elements each: NULL is fine only for a count of
/// 0. (One length for both, so that a loop over the pair needs no bound of its own.)
#[inline(always)]
fn arrays_mut<'a, A, B>(a: *const A, b: *mut B, n: usize) -> Result<(&'a [A], &'a mut [B]), Fail> {
    if n == 0 {
        return Ok((&[], &mut []));
    }
    if a.is_null() | b.is_null() {
        return null_arrays(a.is_null(), n);
    }
    // SAFETY: non-NULL, and the FMI contract says each points to n elements.
    Ok(unsafe {
        (
            core::slice::from_raw_parts(a, n),
            core::slice::from_raw_parts_mut(b, n),
        )
    })
}

/// The two arrays of an fmi2SetXXX call, as [`arrays_mut`].
#[inline(always)]
fn arrays<'a, A, B>(a: *const A, b: *const B, n: usize) -> Result<(&'a [A], &'a [B]), Fail> {
    if n == 0 {
        return Ok((&[], &[]));
    }
    if a.is_null() | b.is_null() {
        return null_arrays(a.is_null(), n);
    }
    // SAFETY: non-NULL, and the FMI contract says each points to n elements.
    Ok(unsafe {
        (
            core::slice::from_raw_parts(a, n),
            core::slice::from_raw_parts(b, n),
        )
    })
}

/// The refusal of a NULL array with a count above 0, naming which (out of line).
#[cold]
#[inline(never)]
fn null_arrays<T>(vr_null: bool, n: usize) -> Result<T, Fail> {
    null_array(if vr_null { "vr" } else { "value" }, n)
}

/// Check a (pointer, count) pair: NULL is fine only for a count of 0.
#[inline]
fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], Fail> {
    if n == 0 {
        Ok(&[])
    } else if p.is_null() {
        null_array(what, n)
    } else {
        // SAFETY: non-NULL, and the FMI contract says it points to n elements.
        Ok(unsafe { core::slice::from_raw_parts(p, n) })
    }
}

#[inline]
fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], Fail> {
    if n == 0 {
        Ok(&mut [])
    } else if p.is_null() {
        null_array(what, n)
    } else {
        // SAFETY: non-NULL, and the FMI contract says it points to n writable elements.
        Ok(unsafe { core::slice::from_raw_parts_mut(p, n) })
    }
}

/// A C string argument as UTF-8 (lossy), None for NULL.
fn opt_str(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: non-NULL C strings from the importer are NUL-terminated per the FMI contract.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

// ---------------------------------------------------------------------------------------------
// Instantiation
// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------
// Initialization, termination, reset
// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------
// Variable access
// ---------------------------------------------------------------------------------------------

/// Read variables of one access type into `out` via `conv`.
///
/// # Safety
/// FMI 2.0 pointer contract.
unsafe fn get<M: Model, T>(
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
fn get_in<M: Model, T>(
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
fn unknown_reference<M: Model>(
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
fn get_preview<M: Model, T>(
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
fn settable<M>(v: &Var<M>, s: State) -> Result<(), Fail> {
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
unsafe fn set<M: Model, T: Copy>(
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
fn set_in<M: Model, T: Copy>(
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

/// A variable's write accessor (the `set` of its table row).
type Setter<M> = fn(&mut M, f64);

/// fmi2SetXXX with every check that names the variable and the limit, and parameters changed
/// after initialization validated as a set on a trial copy (out of line: the copy's stack
/// frame stays out of the per-sample path).
#[inline(never)]
fn set_checked<M: Model, T: Copy>(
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

fn real_out(x: f64) -> f64 {
    x
}
fn int_out(x: f64) -> c_int {
    x as c_int
}
fn bool_out(x: f64) -> c_int {
    if x != 0.0 {
        fmi2True
    } else {
        fmi2False
    }
}
fn real_in(x: f64) -> f64 {
    x
}
fn int_in(x: c_int) -> f64 {
    x as f64
}
fn bool_in(x: c_int) -> f64 {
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

// ---------------------------------------------------------------------------------------------
// Co-Simulation
// ---------------------------------------------------------------------------------------------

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
fn step_refused<M: Model>(sim: &Sim<M>, t: f64, h: f64, tol: f64) -> R {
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
fn step_finished<M: Model>(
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

// ---------------------------------------------------------------------------------------------
// FMU state
// ---------------------------------------------------------------------------------------------

fn snapshot<'a, M: Model>(s: fmi2FMUstate) -> Result<&'a mut Snapshot<M>, Fail> {
    if s.is_null() {
        return err("FMUstate is NULL");
    }
    // SAFETY: FMU states are created by this module with Box::into_raw; the header catches
    // some pointers that are not (another FMU's states, freed ones whose memory is intact).
    if !unsafe { has_header::<M>(s, SNAPSHOT_MAGIC) } {
        return err("FMUstate was not created by this FMU or has been freed");
    }
    // SAFETY: a state of model M.
    Ok(unsafe { &mut *(s as *mut Snapshot<M>) })
}

/// fmi2GetFMUstate: a new state, or the one in `*state` overwritten.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::FmuState, "fmi2GetFMUstate", |inst| {
            if state.is_null() {
                return err("FMUstate pointer is NULL");
            }
            if (*state).is_null() {
                let b = Box::new(Snapshot::new(inst.sim.clone()));
                *state = Box::into_raw(b) as fmi2FMUstate;
            } else {
                snapshot::<M>(*state)?.sim = inst.sim.clone();
            }
            Ok(Status::Ok)
        })
    }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::FmuState, "fmi2SetFMUstate", |inst| {
            inst.sim = snapshot::<M>(state)?.sim.clone();
            Ok(Status::Ok)
        })
    }
}

/// Frees `*state` and sets it to NULL; NULL or `*state == NULL` is a no-op, so freeing twice
/// through the same pointer is harmless.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::FmuState, "fmi2FreeFMUstate", |_| {
            if state.is_null() || (*state).is_null() {
                return Ok(Status::Ok);
            }
            let snap = snapshot::<M>(*state)?;
            snap.magic = 0;
            drop(Box::from_raw(*state as *mut Snapshot<M>));
            *state = core::ptr::null_mut();
            Ok(Status::Ok)
        })
    }
}

fn fnv64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Byte format (little-endian): magic "IFSMOFMU", format version u32, GUID length u32 and
/// bytes, state u8, terminated u8, time, start time f64, stop-time flag u8 and f64, the number of
/// settable variables u32 and their values as f64 in table order, the model's dynamic state,
/// and an FNV-1a 64 checksum of everything before it.
fn serialize_sim<M: Model>(sim: &Sim<M>) -> Vec<u8> {
    let mut w = Vec::with_capacity(1024);
    w.extend_from_slice(SER_MAGIC);
    w.extend_from_slice(&SER_VERSION.to_le_bytes());
    let guid = M::guid();
    w.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    w.extend_from_slice(guid.as_bytes());
    w.push(sim.state as u8);
    w.push(sim.terminated as u8);
    w.extend_from_slice(&sim.time.to_le_bytes());
    w.extend_from_slice(&sim.start_time.to_le_bytes());
    w.push(sim.stop_time.is_some() as u8);
    w.extend_from_slice(&sim.stop_time.unwrap_or(0.0).to_le_bytes());
    let settable: Vec<&Var<M>> = M::vars().iter().filter(|v| v.set.is_some()).collect();
    w.extend_from_slice(&(settable.len() as u32).to_le_bytes());
    for v in settable {
        w.extend_from_slice(&(v.get)(&sim.model).to_le_bytes());
    }
    sim.model.save_state(&mut w);
    let sum = fnv64(&w);
    w.extend_from_slice(&sum.to_le_bytes());
    w
}

fn deserialize_sim<M: Model>(buf: &[u8]) -> Result<Sim<M>, String> {
    if buf.len() < SER_MAGIC.len() + 12 {
        return Err(format!(
            "serialized state of {} bytes is too short",
            buf.len()
        ));
    }
    let (body, sum) = buf.split_at(buf.len() - 8);
    let mut r = Reader::new(body);
    if r.bytes(8)? != SER_MAGIC {
        return Err("not a serialized state of this FMU (wrong magic)".into());
    }
    let version = r.u32()?;
    if version != SER_VERSION {
        return Err(format!(
            "serialized state has format version {version}; this FMU reads version {SER_VERSION}"
        ));
    }
    let glen = r.u32()? as usize;
    let guid = String::from_utf8_lossy(r.bytes(glen)?).into_owned();
    if guid != M::guid() {
        return Err(format!(
            "serialized state belongs to GUID {guid}, this FMU is {}",
            M::guid()
        ));
    }
    if u64::from_le_bytes(sum.try_into().expect("8 bytes")) != fnv64(body) {
        return Err("serialized state is corrupted (checksum mismatch)".into());
    }
    let state = State::from_u8(r.bytes(1)?[0]).ok_or("serialized state: unknown FMI state")?;
    let terminated = r.bytes(1)?[0] != 0;
    let time = r.f64()?;
    let start_time = r.f64()?;
    let has_stop = r.bytes(1)?[0] != 0;
    let stop = r.f64()?;
    let n = r.u32()? as usize;
    let settable: Vec<&Var<M>> = M::vars().iter().filter(|v| v.set.is_some()).collect();
    if n != settable.len() {
        return Err(format!(
            "serialized state holds {n} variables, this FMU has {}",
            settable.len()
        ));
    }
    let mut model = M::default();
    for v in settable {
        let x = r.f64()?;
        v.check_value(x)?;
        (v.set.expect("settable"))(&mut model, x);
    }
    if matches!(state, State::Instantiated | State::InitializationMode) {
        // Before initialization ends the parameters need not be coherent yet (they are checked
        // as a set at fmi2ExitInitializationMode) and the dynamic state is the initial one: the
        // bytes are checked by reading them into a default model, then the initial state is kept.
        M::default().load_state(&mut r)?;
    } else {
        model.validate()?;
        model.load_state(&mut r)?;
    }
    if r.remaining() != 0 {
        return Err(format!(
            "serialized state has {} unexpected trailing bytes",
            r.remaining()
        ));
    }
    Ok(Sim {
        model,
        state,
        time,
        start_time,
        stop_time: has_stop.then_some(stop),
        terminated,
    })
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::FmuState, "fmi2SerializedFMUstateSize", |_| {
            if size.is_null() {
                return err("size is NULL");
            }
            *size = serialize_sim(&snapshot::<M>(state)?.sim).len();
            Ok(Status::Ok)
        })
    }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::FmuState, "fmi2SerializeFMUstate", |_| {
            let data = serialize_sim(&snapshot::<M>(state)?.sim);
            if size < data.len() {
                return err(format!(
                    "buffer of {size} bytes is too short: the state needs {} (fmi2SerializedFMUstateSize)",
                    data.len()
                ));
            }
            let out = slice_mut(bytes as *mut u8, data.len(), "serializedState")?;
            out.copy_from_slice(&data);
            Ok(Status::Ok)
        })
    }
}

/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        call::<M>(c, Func::FmuState, "fmi2DeSerializeFMUstate", |_| {
            if state.is_null() {
                return err("FMUstate pointer is NULL");
            }
            let data = slice(bytes as *const u8, size, "serializedState")?;
            let sim = deserialize_sim::<M>(data).map_err(Fail::Error)?;
            if (*state).is_null() {
                *state = Box::into_raw(Box::new(Snapshot::new(sim))) as fmi2FMUstate;
            } else {
                snapshot::<M>(*state)?.sim = sim;
            }
            Ok(Status::Ok)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::controller::Controller;
    use crate::model::plant::PlantModel;

    /// The f64 at a field of a model, as the per-sample fmi2GetReal reads it.
    fn at<M>(m: &M, f: crate::model::var::Field) -> f64 {
        // SAFETY: `Field`s come from f64_field!, the offset of an f64 inside M.
        unsafe {
            (m as *const M as *const u8)
                .add(f.offset())
                .cast::<f64>()
                .read()
        }
    }

    /// Every variable with a field reads there what its `get` returns; a value written at the
    /// field is what `get` then returns and no other variable's `get` changes (so a field cannot
    /// be a neighbour's, even one that always holds the same value, like u_a and u_alpha); an
    /// input's `set` stores to its field. Over a model stepped into a running state.
    fn fields_agree<M: Model>(m: &mut M) {
        let vars = M::vars();
        let with_field: Vec<_> = vars.iter().filter(|v| v.field.is_some()).collect();
        assert!(!with_field.is_empty());
        m.validate().unwrap();
        m.start(0.0).unwrap();
        for v in vars.iter().filter(|v| v.field.is_some() && v.set.is_some()) {
            (v.set.unwrap())(m, 0.25 + v.vr as f64 / 64.0);
        }
        for k in 0..200 {
            m.do_step(k as f64 * m.time_resolution(), m.time_resolution())
                .unwrap();
        }
        for v in &with_field {
            let f = v.field.unwrap();
            assert_eq!(v.ty, crate::model::VarType::Real, "{}", v.name);
            assert_eq!(at(m, f).to_bits(), (v.get)(m).to_bits(), "{}", v.name);
            let before: Vec<u64> = vars.iter().map(|w| (w.get)(m).to_bits()).collect();
            let mark = 12345.678 + v.vr as f64;
            // SAFETY: as `at`, for a write to the f64.
            unsafe {
                (m as *mut M as *mut u8)
                    .add(f.offset())
                    .cast::<f64>()
                    .write(mark)
            };
            for (w, b) in vars.iter().zip(&before) {
                let now = (w.get)(m);
                if w.vr == v.vr {
                    assert_eq!(now, mark, "{}: get does not read its field", v.name);
                } else {
                    assert_eq!(
                        now.to_bits(),
                        *b,
                        "writing {}'s field changed {}",
                        v.name,
                        w.name
                    );
                }
            }
            // SAFETY: as above.
            unsafe {
                (m as *mut M as *mut u8)
                    .add(f.offset())
                    .cast::<f64>()
                    .write(f64::from_bits(
                        before[vars.iter().position(|w| w.vr == v.vr).unwrap()],
                    ))
            };
            if let Some(set) = v.set {
                let x = 0.5 + v.vr as f64 / 128.0;
                set(m, x);
                assert_eq!(at(m, f), x, "{}: set does not store to its field", v.name);
            }
        }
    }

    /// Every Real input of `M` has a field (the per-sample fmi2SetReal path).
    fn every_real_input_has_a_field<M: Model>() {
        for v in M::vars() {
            if v.causality == Causality::Input && v.ty == crate::model::VarType::Real {
                assert!(v.field.is_some(), "{} has no field", v.name);
            }
        }
    }

    #[test]
    fn controller_fields_are_the_variables() {
        fields_agree(&mut Controller::default());
        every_real_input_has_a_field::<Controller>();
        // the outputs a master reads every sample
        for name in [
            "u_a",
            "u_b",
            "u_c",
            "duty_a",
            "theta_est",
            "speed_est",
            "i_q",
        ] {
            let v = Controller::vars().iter().find(|v| v.name == name).unwrap();
            assert!(v.field.is_some(), "{name} has no field");
        }
    }

    #[test]
    fn plant_fields_are_the_variables() {
        fields_agree(&mut PlantModel::default());
        every_real_input_has_a_field::<PlantModel>();
    }
}
