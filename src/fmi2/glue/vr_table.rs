//! The variable table resolved by value reference at instantiation: the per-sample tables of
//! fmi2GetReal/fmi2SetReal (field offsets and ranges), the slots of every reference and the
//! plain Integer/Boolean inputs, and the lookup that names a reference that does not resolve.

use super::*;

/// What the per-sample fmi2GetReal needs of a reference: the byte offset of its `f64` in the
/// model ([`Var::field`]), or the top bit set for a reference without one (another type, a
/// value computed by its `get`, an unknown or out-of-table reference: these are clamped to the
/// last entry, which has none), which sends the call to the general path.
#[derive(Clone, Copy, Debug)]
pub(super) struct RealGet(pub(super) u32);

impl RealGet {
    /// No field: the general path.
    pub(super) const NONE: Self = Self(u32::MAX);

    /// The field at `offset` (below 2^31: an instance is far smaller).
    pub(super) fn at(offset: u32) -> Self {
        assert!(offset < 1 << 31);
        Self(offset)
    }

    /// Has a field?
    #[inline(always)]
    pub(super) fn fast(self) -> bool {
        self.0 >> 31 == 0
    }

    #[inline(always)]
    pub(super) fn offset(self) -> usize {
        self.0 as usize
    }
}

/// What the per-sample fmi2SetReal needs of a reference: the accepted range and where the `f64`
/// of the input is in the model. A reference that is not a Real input with a field (including
/// the last entry, where unknown references are clamped) has the empty range (+Inf, −Inf),
/// which no value passes, and takes the general path, which names it. The range excludes NaN
/// and ±Inf (±f64::MAX where none is declared).
#[derive(Clone, Copy, Debug)]
pub(super) struct RealSet {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) offset: u32,
}

/// The entry of `vr` in a per-reference table whose last entry is the sentinel.
#[inline(always)]
pub(super) fn clamped<T: Copy>(table: &[T], vr: u32) -> T {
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
pub(super) struct Slot {
    pub(super) row: u16,
    pub(super) family: u8,
    pub(super) input: u8,
}

/// The family of an unknown reference.
pub(super) const NO_FAMILY: u8 = u8::MAX;

pub(super) const UNKNOWN: Slot = Slot {
    row: 0,
    family: NO_FAMILY,
    input: 0,
};

/// The slot of `vr`: its own, or the sentinel for a reference past the table.
#[inline(always)]
pub(super) fn entry(by_vr: &[Slot], vr: u32) -> Slot {
    let i = (vr as usize).min(by_vr.len() - 1);
    // SAFETY: `resolve` makes the table at least one entry long, so i < by_vr.len().
    unsafe { *by_vr.get_unchecked(i) }
}

/// What fmi2SetInteger/fmi2SetBoolean of a plain input needs: the accepted range (±f64::MAX where none is declared, so
/// that ±Inf and NaN fall outside) and the write accessor. The sentinel at index 0 has the
/// empty range (+Inf, −Inf), which no value passes.
pub(super) struct InputSlot<M> {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) set: Setter<M>,
}

impl<M> Clone for InputSlot<M> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M> Copy for InputSlot<M> {}

/// The sentinel's write accessor: never called (no value passes its range).
pub(super) fn no_set<M>(_: &mut M, _: f64) {}

impl<M> InputSlot<M> {
    /// The sentinel input, at index 0 of every instance's table.
    pub(super) const CLOSED: Self = InputSlot {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
        set: no_set::<M>,
    };

    /// The input of a slot.
    #[inline(always)]
    pub(super) fn of(inputs: &[Self], s: Slot) -> &Self {
        debug_assert!((s.input as usize) < inputs.len());
        // SAFETY: every instance's table holds the sentinel at 0 from its creation, and
        // `resolve` gives a slot only the index of an input it pushed, so s.input < len.
        unsafe { inputs.get_unchecked(s.input as usize) }
    }
}

/// Resolve the variable table for an instance: slots by value reference, read accessors by
/// row, plain inputs densely (about 2 KiB for our models).
pub(super) fn resolve<M: Model>(inst: &mut Instance<M>) {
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

/// The variable with value reference `vr` served by the Get/Set family `ty`, and its slot.
#[inline]
pub(super) fn slot<M: Model>(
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
pub(super) fn slot_only<M: Model>(by_vr: &[Slot], vr: u32, ty: AccessType) -> Result<Slot, Fail> {
    match by_vr.get(vr as usize) {
        Some(s) if s.family == ty as u8 => Ok(*s),
        _ => lookup_failed::<M, _>(by_vr, vr, ty),
    }
}

/// Why `vr` does not resolve for `ty` (kept out of line: the per-sample path never gets here).
#[cold]
#[inline(never)]
pub(super) fn lookup_failed<M: Model, T>(
    by_vr: &[Slot],
    vr: u32,
    ty: AccessType,
) -> Result<T, Fail> {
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

/// A variable's write accessor (the `set` of its table row).
pub(super) type Setter<M> = fn(&mut M, f64);
