//! One FMU instance: what it holds (the importer's callbacks, the logging switches, the
//! simulation and the resolved variable tables), the header that identifies it behind a C
//! pointer, and its logging.

use super::*;

pub(super) const INSTANCE_MAGIC: u64 = 0x4946_534d_4f5f_494e; // "IFSMO_IN"

/// Everything of an instance that an FMU state captures besides the model.
#[derive(Clone)]
pub(super) struct Sim<M> {
    pub(super) model: M,
    pub(super) state: State,
    /// Current communication point (s).
    pub(super) time: f64,
    pub(super) start_time: f64,
    pub(super) stop_time: Option<f64>,
    pub(super) terminated: bool,
}

impl<M: Model> Sim<M> {
    pub(super) fn new() -> Self {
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
pub(super) struct Header {
    pub(super) magic: u64,
    pub(super) model: usize,
}

/// Identifies the model `M` of this binary: the address of its static [`ModelInfo`].
pub(super) fn model_tag<M: Model>() -> usize {
    M::info() as *const ModelInfo as usize
}

/// Is `p` (non-NULL) an object with this magic number, of model `M`?
///
/// # Safety
/// `p` must point to at least 16 readable bytes.
pub(super) unsafe fn has_header<M: Model>(p: *const core::ffi::c_void, magic: u64) -> bool {
    // SAFETY: per the contract; only the two header words are read.
    let h = unsafe { &*(p as *const Header) };
    h.magic == magic && h.model == model_tag::<M>()
}

/// One FMU instance.
#[repr(C)]
pub struct Instance<M> {
    pub(super) magic: u64,
    pub(super) model: usize,
    pub(super) name: CString,
    pub(super) env: fmi2ComponentEnvironment,
    pub(super) logger: fmi2CallbackLogger,
    pub(super) logging_on: bool,
    /// Enabled log categories, bit i = `ModelInfo::log_categories[i]`.
    pub(super) categories: u64,
    pub(super) sim: Sim<M>,
    /// The variable table resolved by value reference, one entry more than the largest
    /// reference: the sentinel (see [`Slot`]).
    pub(super) by_vr: Vec<Slot>,
    /// The plain inputs, after the sentinel at index 0 (see [`InputSlot`]).
    pub(super) inputs: Vec<InputSlot<M>>,
    /// fmi2GetReal by value reference (see [`RealGet`]), one entry more than the largest
    /// reference.
    pub(super) real_get: Vec<RealGet>,
    /// fmi2SetReal by value reference (see [`RealSet`]), one entry more than the largest
    /// reference.
    pub(super) real_set: Vec<RealSet>,
}

pub(super) fn cstr_lossy(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{fffd}")).expect("NULs replaced")
}

impl<M: Model> Instance<M> {
    pub(super) fn category_index(name: &str) -> Option<usize> {
        M::info().log_categories.iter().position(|c| c.0 == name)
    }

    pub(super) fn category_enabled(&self, cat: &str) -> bool {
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

    pub(super) fn log_fail(&self, func: &str, f: &Fail) {
        match f {
            Fail::Error(m) => self.log(Status::Error, "logStatusError", &format!("{func}: {m}")),
            Fail::Discard(m) => {
                self.log(Status::Warning, "logStatusWarning", &format!("{func}: {m}"));
            }
        }
    }

    pub(super) fn var(&self, vr: u32, ty: AccessType) -> Result<&'static Var<M>, Fail> {
        Ok(slot::<M>(&self.by_vr, vr, ty)?.0)
    }
}
