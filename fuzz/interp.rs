// The FMI call-sequence interpreter shared by the libFuzzer target (`fuzz/fuzz_targets/fmi_calls.rs`)
// and the deterministic seeded harness (`tests/fuzz_sequences.rs`), included into both with
// `include!`. `run(bytes)` decodes the bytes into a sequence of calls of the generic glue functions
// (the code behind every exported fmi2 symbol) on up to two controller and two plant instances,
// with good and bad arguments, and panics (a finding) when an invariant fails:
//
// * no call returns fmi2Fatal (a caught panic) or fmi2Pending, or any value outside 0..=4;
// * a function called in a state where it is illegal returns fmi2Error and changes nothing;
// * calls whose arguments are all valid succeed, calls with a bad argument are refused (fmi2Error),
//   every fmi2Error on a live instance is logged through the logger with the "%s" format;
// * a refused Get leaves the output buffer untouched, a refused Set changes no Real variable;
// * Real values returned with fmi2OK are finite;
// * the time (fmi2LastSuccessfulTime) and Terminated status follow the calls exactly;
// * instances and FMU states of the other model, freed states and foreign pointers are refused.

#[allow(unused_imports)]
use ifsmo_fmu::fmi2::glue;
use ifsmo_fmu::fmi2::state::{allowed, Func, State};
use ifsmo_fmu::fmi2::types::*;
use ifsmo_fmu::model::controller::Controller;
use ifsmo_fmu::model::plant::PlantModel;
use ifsmo_fmu::model::{AccessType, Causality, Model, Var, Variability};
use ifsmo_fmu::numeric::Code;
use std::cell::Cell;
use std::ffi::{c_char, c_int, CStr, CString};
use std::marker::PhantomData;

const OK: c_int = Status::Ok as c_int;
const WARNING: c_int = Status::Warning as c_int;
const DISCARD: c_int = Status::Discard as c_int;
const ERROR: c_int = Status::Error as c_int;

/// Calls per input at most (keeps an execution short).
const MAX_OPS: usize = 64;

/// Per-instance logger environment: counts messages, records a malformed call.
#[derive(Default)]
struct Env {
    messages: Cell<u64>,
    errors: Cell<u64>,
}

/// Checks what the FMU passes (non-NULL strings, the "%s" format, a legal status) and counts.
unsafe extern "C" fn logger(
    env: fmi2ComponentEnvironment,
    name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    text: *const c_char,
) {
    if env.is_null() || name.is_null() || category.is_null() || format.is_null() || text.is_null() {
        eprintln!("logger called with a NULL argument");
        std::process::abort();
    }
    // SAFETY: non-NULL C strings from the FMU.
    let (fmt, text) = unsafe { (CStr::from_ptr(format), CStr::from_ptr(text)) };
    if fmt.to_bytes() != b"%s" || !(0..=4).contains(&status) {
        eprintln!("logger called with format {fmt:?}, status {status}");
        std::process::abort();
    }
    if verbose() {
        eprintln!("[log {status}] {}", text.to_string_lossy());
    }
    // SAFETY: env is the Env of the instance (see `callbacks`), alive while the instance is.
    let env = unsafe { &*(env as *const Env) };
    env.messages.set(env.messages.get() + 1);
    if status >= ERROR {
        env.errors.set(env.errors.get() + 1);
    }
}

/// FUZZ_LOG set: print every call and logged message (for reading a crash input).
fn verbose() -> bool {
    static VERBOSE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *VERBOSE.get_or_init(|| std::env::var_os("FUZZ_LOG").is_some())
}

fn callbacks(env: *const Env, with_logger: bool) -> fmi2CallbackFunctions {
    type Six = unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        *const c_char,
    );
    // SAFETY: the FMUs always call the logger with exactly one vararg (a string); on x86-64
    // System V a call through the variadic pointer type is the same as this one.
    let l = unsafe { std::mem::transmute::<Six, fmi2CallbackLogger>(logger as Six) };
    fmi2CallbackFunctions {
        logger: if with_logger { Some(l) } else { None },
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: env as *mut _,
    }
}

/// The input bytes; zeros once exhausted.
struct Bytes<'a> {
    d: &'a [u8],
    i: usize,
}

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let b = self.d.get(self.i).copied().unwrap_or(0);
        self.i += 1;
        b
    }
    fn done(&self) -> bool {
        self.i >= self.d.len()
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn f64_raw(&mut self) -> f64 {
        let mut a = [0u8; 8];
        for x in &mut a {
            *x = self.u8();
        }
        f64::from_le_bytes(a)
    }
}

/// What the harness expects an instance's (or FMU state's) FMI-level state to be.
#[derive(Clone, Copy, Debug)]
struct Shadow {
    state: State,
    time: f64,
    start: f64,
    stop: Option<f64>,
    terminated: bool,
}

impl Shadow {
    fn new() -> Self {
        Self {
            state: State::Instantiated,
            time: 0.0,
            start: 0.0,
            stop: None,
            terminated: false,
        }
    }
}

struct Inst {
    c: fmi2Component,
    env: Box<Env>,
    sh: Shadow,
}

/// Up to two instances of one model, its FMU states and serialized states.
struct Side<M: Model> {
    inst: [Option<Inst>; 2],
    states: [fmi2FMUstate; 3],
    st_sh: [Shadow; 3],
    bufs: Vec<Vec<u8>>,
    _m: PhantomData<M>,
}

/// Pointers of the other model (must be refused by this model's functions).
#[derive(Clone, Copy)]
struct Foreign {
    inst: fmi2Component,
    state: fmi2FMUstate,
}

fn status_ok(s: c_int, what: &str) {
    assert!(
        (0..=3).contains(&s),
        "{what} returned {s} (4 = fmi2Fatal: a panic was caught; 5 = fmi2Pending)"
    );
}

fn fnv64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn reseal(buf: &mut [u8]) {
    if buf.len() >= 8 {
        let n = buf.len() - 8;
        let s = fnv64(&buf[..n]);
        buf[n..].copy_from_slice(&s.to_le_bytes());
    }
}

/// The state, terminated flag, time and stop time recorded in a serialized FMU state.
fn parse_shadow<M: Model>(buf: &[u8]) -> Shadow {
    let o = 16 + guid_of::<M>().len();
    let f = |i: usize| f64::from_le_bytes(buf[i..i + 8].try_into().unwrap());
    Shadow {
        state: State::from_code(buf[o]).expect("accepted state"),
        terminated: buf[o + 1] != 0,
        time: f(o + 2),
        start: f(o + 10),
        stop: (buf[o + 18] != 0).then(|| f(o + 19)),
    }
}

/// `M::guid()`, computed once per model (it hashes the model description).
fn guid_of<M: Model>() -> &'static str {
    static CTRL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    static PLANT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    if M::info().model_identifier == Controller::info().model_identifier {
        CTRL.get_or_init(M::guid)
    } else {
        PLANT.get_or_init(M::guid)
    }
}

/// The variable served by `ty` with value reference `vr`, if any.
fn var_of<M: Model>(vr: u32, ty: AccessType) -> Option<&'static Var<M>> {
    M::vars()
        .iter()
        .find(|v| v.vr == vr && v.ty.access_type() == ty)
}

fn real_vrs<M: Model>() -> Vec<u32> {
    M::vars()
        .iter()
        .filter(|v| v.ty.access_type() == AccessType::Real)
        .map(|v| v.vr)
        .collect()
}

/// The variable that sets the time resolution (sample period / RK4 step).
fn resolution_vr<M: Model>() -> u32 {
    M::vars()
        .iter()
        .find(|v| v.name == "control.Ts" || v.name == "integration_step")
        .expect("a resolution parameter")
        .vr
}

impl<M: Model> Side<M> {
    fn new() -> Self {
        Self {
            inst: [None, None],
            states: [std::ptr::null_mut(); 3],
            st_sh: [Shadow::new(); 3],
            bufs: Vec::new(),
            _m: PhantomData,
        }
    }

    fn ptr(&self, k: usize) -> fmi2Component {
        self.inst[k].as_ref().map_or(std::ptr::null_mut(), |i| i.c)
    }

    /// Check the status of `func` on slot `k` against the shadow: legal value, fmi2Error when the
    /// function is illegal in the state, every fmi2Error logged. Returns whether it was legal.
    fn check(&self, k: usize, func: Func, errors_before: u64, s: c_int, what: &str) -> bool {
        status_ok(s, what);
        let i = self.inst[k].as_ref().expect("live");
        if s == ERROR {
            assert!(
                i.env.errors.get() > errors_before,
                "{what}: fmi2Error without a logged message"
            );
        }
        let legal = allowed(func, i.sh.state);
        if !legal {
            assert_eq!(s, ERROR, "{what} in state {:?}", i.sh.state);
        }
        legal
    }

    fn errors(&self, k: usize) -> u64 {
        self.inst[k].as_ref().map_or(0, |i| i.env.errors.get())
    }

    /// All Real values of slot `k` (None when Get is illegal in its state).
    fn all_reals(&self, k: usize) -> Option<Vec<u64>> {
        let i = self.inst[k].as_ref()?;
        if !allowed(Func::Get, i.sh.state) {
            return None;
        }
        let vrs = real_vrs::<M>();
        let mut out = vec![0.0; vrs.len()];
        // SAFETY: a live instance, arrays of the stated length.
        let s = unsafe { glue::get_real::<M>(i.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        assert_eq!(s, OK, "fmi2GetReal of all Real variables");
        for (v, x) in vrs.iter().zip(&out) {
            let name = M::vars()
                .iter()
                .find(|w| w.vr == *v)
                .map_or("?", |w| w.name);
            assert!(
                x.is_finite(),
                "{}: Real {name} (vr {v}) = {x} returned with fmi2OK in {:?}",
                M::info().model_identifier,
                i.sh.state
            );
        }
        Some(out.iter().map(|x| x.to_bits()).collect())
    }

    fn free(&mut self, k: usize) {
        if let Some(i) = self.inst[k].take() {
            // SAFETY: a live instance of M.
            unsafe { glue::free_instance::<M>(i.c) };
        }
    }

    fn free_all(&mut self) {
        for j in 0..3 {
            if !self.states[j].is_null() {
                // free through any live instance, or a temporary one
                let k = (0..2).find(|&k| self.inst[k].is_some());
                let k = match k {
                    Some(k) => k,
                    None => {
                        self.instantiate(0, 0, &mut Bytes { d: &[], i: 0 });
                        0
                    }
                };
                let mut p = self.states[j];
                // SAFETY: live instance, live state.
                let s = unsafe { glue::free_fmu_state::<M>(self.ptr(k), &mut p) };
                if s == OK {
                    self.states[j] = std::ptr::null_mut();
                } else {
                    // the instance was in Fatal: free through a fresh one
                    self.free(k);
                    self.instantiate(k, 0, &mut Bytes { d: &[], i: 0 });
                    // SAFETY: as above.
                    let s = unsafe { glue::free_fmu_state::<M>(self.ptr(k), &mut p) };
                    assert_eq!(s, OK, "fmi2FreeFMUstate through a fresh instance");
                    self.states[j] = std::ptr::null_mut();
                }
            }
        }
        self.free(0);
        self.free(1);
    }

    fn instantiate(&mut self, k: usize, variant: u8, b: &mut Bytes) {
        self.free(k);
        let env = Box::new(Env::default());
        let good_guid = CString::new(guid_of::<M>()).unwrap();
        let other_guid = CString::new(if guid_of::<M>() == guid_of::<Controller>() {
            guid_of::<PlantModel>()
        } else {
            guid_of::<Controller>()
        })
        .unwrap();
        let name = CString::new("fuzz").unwrap();
        let odd_name = CString::new("%s%n%x%p\u{e9}").unwrap();
        let empty = CString::new("").unwrap();
        let res = CString::new("file:///tmp/r e s/").unwrap();
        let mut cb = callbacks(&*env, true);
        let logging = (b.u8() & 1) as c_int;
        let (mut nm, mut ty, mut guid, mut fns) = (
            name.as_ptr(),
            fmi2CoSimulation,
            good_guid.as_ptr(),
            &cb as *const _,
        );
        let good = variant % 16 < 7;
        match variant % 16 {
            0..=4 => {}
            5 => nm = odd_name.as_ptr(),
            6 => {}
            7 => guid = other_guid.as_ptr(),
            8 => guid = std::ptr::null(),
            9 => guid = empty.as_ptr(),
            10 => ty = fmi2ModelExchange,
            11 => ty = 7,
            12 => nm = std::ptr::null(),
            13 => nm = empty.as_ptr(),
            14 => fns = std::ptr::null(),
            _ => {
                cb = callbacks(&*env, false);
                fns = &cb;
            }
        }
        let rl = if variant % 16 == 6 {
            res.as_ptr()
        } else {
            std::ptr::null()
        };
        // SAFETY: valid or NULL pointers, as the FMI contract allows.
        let c = unsafe { glue::instantiate::<M>(nm, ty, guid, rl, fns, fmi2False, logging) };
        if good {
            assert!(!c.is_null(), "fmi2Instantiate with valid arguments failed");
            self.inst[k] = Some(Inst {
                c,
                env,
                sh: Shadow::new(),
            });
        } else {
            assert!(
                c.is_null(),
                "fmi2Instantiate variant {} accepted",
                variant % 16
            );
            if variant % 16 < 14 {
                assert!(env.errors.get() > 0, "refused fmi2Instantiate not logged");
            }
        }
    }

    /// A Real value for a variable: in range, at/beyond a limit, non-finite, raw bytes.
    fn value_for(v: Option<&Var<M>>, b: &mut Bytes) -> f64 {
        let (lo, hi) = v.map_or((None, None), |v| (v.min, v.max));
        let sel = b.u8();
        match sel % 16 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => lo.unwrap_or(-1e300),
            4 => hi.unwrap_or(1e300),
            5 => lo.map_or(-1e308, |l| l - l.abs().max(1e-300) * 1e-9),
            6 => hi.map_or(1e308, |h| h + h.abs().max(1e-300) * 1e-9),
            7 => 0.0,
            8 => 5e-324,
            9 => -5e-324,
            10 => f64::from(b.u8()) - 128.0,
            11 => b.f64_raw(),
            _ => {
                // in range, from one byte
                let f = f64::from(b.u8()) / 255.0;
                match (lo, hi) {
                    (Some(l), Some(h)) => l + (h - l) * f,
                    (Some(l), None) => l + l.abs().max(1.0) * f * 4.0,
                    (None, Some(h)) => h - h.abs().max(1.0) * f * 4.0,
                    (None, None) => (f - 0.5) * 2000.0,
                }
            }
        }
    }

    /// A value reference for access type `ty`: mostly a variable of that type, sometimes one of
    /// another type, one beyond the table or a random one.
    fn vr_for(ty: AccessType, b: &mut Bytes) -> u32 {
        let vars = M::vars();
        let sel = b.u8();
        match sel % 16 {
            0 => vars.iter().map(|v| v.vr).max().unwrap() + 1 + u32::from(b.u8()),
            1 => u32::MAX,
            2 => b.u32(),
            3 => vars[b.u8() as usize % vars.len()].vr,
            _ => {
                let own: Vec<&Var<M>> = vars.iter().filter(|v| v.ty.access_type() == ty).collect();
                if own.is_empty() {
                    b.u32()
                } else {
                    own[b.u8() as usize % own.len()].vr
                }
            }
        }
    }

    fn op_set(&mut self, k: usize, ty: AccessType, b: &mut Bytes) {
        let n = (b.u8() % 5) as usize;
        let mut vrs = Vec::with_capacity(n);
        let mut vals = Vec::with_capacity(n);
        for _ in 0..n {
            let vr = Self::vr_for(ty, b);
            let v = var_of::<M>(vr, ty);
            let x = match ty {
                AccessType::Real => Self::value_for(v, b),
                AccessType::Integer => match b.u8() % 4 {
                    0 => b.u32() as i32 as f64,
                    1 => v.and_then(|v| v.min).unwrap_or(-1.0),
                    _ => f64::from(b.u8() % 8) - 1.0,
                },
                _ => f64::from(b.u8() % 3),
            };
            vrs.push(vr);
            vals.push(x);
        }
        let null_sel = b.u8() % 16;
        let (null_vr, null_val) = (null_sel == 0, null_sel == 1);
        let i = self.inst[k].as_ref().unwrap();
        let state = i.sh.state;
        let before = self.all_reals(k);
        let e0 = self.errors(k);
        let vp = if null_vr {
            std::ptr::null()
        } else {
            vrs.as_ptr()
        };
        let ints: Vec<c_int> = vals.iter().map(|&x| x as c_int).collect();
        // SAFETY: live instance; arrays of n elements or NULL.
        let s = unsafe {
            match ty {
                AccessType::Real => {
                    let p = if null_val {
                        std::ptr::null()
                    } else {
                        vals.as_ptr()
                    };
                    glue::set_real::<M>(i.c, vp, n, p)
                }
                AccessType::Integer => {
                    let p = if null_val {
                        std::ptr::null()
                    } else {
                        ints.as_ptr()
                    };
                    glue::set_integer::<M>(i.c, vp, n, p)
                }
                AccessType::Boolean => {
                    let p = if null_val {
                        std::ptr::null()
                    } else {
                        ints.as_ptr()
                    };
                    glue::set_boolean::<M>(i.c, vp, n, p)
                }
                AccessType::String => {
                    let strs = vec![c"x".as_ptr(); n];
                    let p = if null_val {
                        std::ptr::null()
                    } else {
                        strs.as_ptr()
                    };
                    glue::set_string::<M>(i.c, vp, n, p)
                }
            }
        };
        let what = format!("fmi2Set{} {vrs:?} = {vals:?} in {state:?}", ty.name());
        if !self.check(k, Func::Set, e0, s, &what) {
            return;
        }
        // Which outcome the arguments imply.
        let mut valid = !(n > 0 && (null_vr || null_val));
        let mut param_after_init = false;
        for (j, &vr) in vrs.iter().enumerate() {
            let Some(v) = var_of::<M>(vr, ty) else {
                valid = false;
                continue;
            };
            let x = match ty {
                AccessType::Real => vals[j],
                AccessType::Integer => f64::from(ints[j]),
                _ => f64::from((ints[j] != 0) as u8),
            };
            if v.causality == Causality::Output
                || (v.causality == Causality::Parameter
                    && v.variability == Variability::Fixed
                    && state == State::StepComplete)
                || v.check_value(x).is_err()
            {
                valid = false;
            }
            param_after_init |= v.causality == Causality::Parameter && state == State::StepComplete;
        }
        if !valid {
            assert_eq!(s, ERROR, "{what}: invalid arguments accepted");
        } else if !param_after_init {
            assert_eq!(s, OK, "{what}: valid arguments refused");
        } else {
            assert!(s == OK || s == ERROR, "{what}: {s}");
        }
        if s == ERROR {
            assert_eq!(before, self.all_reals(k), "{what}: refused but changed");
        }
    }

    fn op_get(&mut self, k: usize, ty: AccessType, b: &mut Bytes) {
        let n = (b.u8() % 6) as usize;
        let vrs: Vec<u32> = (0..n).map(|_| Self::vr_for(ty, b)).collect();
        let null_sel = b.u8() % 16;
        let (null_vr, null_val) = (null_sel == 0, null_sel == 1);
        let i = self.inst[k].as_ref().unwrap();
        let e0 = self.errors(k);
        let vp = if null_vr {
            std::ptr::null()
        } else {
            vrs.as_ptr()
        };
        const SENT: f64 = -1.234_567e89;
        const ISENT: c_int = -7_654_321;
        let mut reals = vec![SENT; n];
        let mut ints = vec![ISENT; n];
        let mut strs = vec![c"sentinel".as_ptr(); n];
        // SAFETY: live instance; arrays of n elements or NULL.
        let s = unsafe {
            match ty {
                AccessType::Real => {
                    let p = if null_val {
                        std::ptr::null_mut()
                    } else {
                        reals.as_mut_ptr()
                    };
                    glue::get_real::<M>(i.c, vp, n, p)
                }
                AccessType::Integer => {
                    let p = if null_val {
                        std::ptr::null_mut()
                    } else {
                        ints.as_mut_ptr()
                    };
                    glue::get_integer::<M>(i.c, vp, n, p)
                }
                AccessType::Boolean => {
                    let p = if null_val {
                        std::ptr::null_mut()
                    } else {
                        ints.as_mut_ptr()
                    };
                    glue::get_boolean::<M>(i.c, vp, n, p)
                }
                AccessType::String => {
                    let p = if null_val {
                        std::ptr::null_mut()
                    } else {
                        strs.as_mut_ptr()
                    };
                    glue::get_string::<M>(i.c, vp, n, p)
                }
            }
        };
        let what = format!("fmi2Get{} {vrs:?} in {:?}", ty.name(), i.sh.state);
        let legal = self.check(k, Func::Get, e0, s, &what);
        let valid = !(n > 0 && (null_vr || null_val))
            && vrs.iter().all(|&vr| var_of::<M>(vr, ty).is_some());
        if legal {
            assert_eq!(s, if valid { OK } else { ERROR }, "{what}");
        }
        if s == OK {
            if ty == AccessType::Real {
                for (vr, x) in vrs.iter().zip(&reals) {
                    assert!(x.is_finite(), "{what}: vr {vr} = {x} with fmi2OK");
                }
            }
            if ty == AccessType::Boolean {
                assert!(ints.iter().all(|&x| x == 0 || x == 1), "{what}: {ints:?}");
            }
        } else {
            assert!(
                reals.iter().all(|x| x.to_bits() == SENT.to_bits()),
                "{what}: partial write"
            );
            assert!(ints.iter().all(|&x| x == ISENT), "{what}: partial write");
        }
    }

    fn op_do_step(&mut self, k: usize, b: &mut Bytes) {
        // the current resolution, to keep every step short (at most ~1000 samples)
        let res = if self.all_reals(k).is_some() {
            let mut r = 0.0;
            let vr = resolution_vr::<M>();
            let i = self.inst[k].as_ref().unwrap();
            // SAFETY: live instance, one element.
            let s = unsafe { glue::get_real::<M>(i.c, &vr, 1, &mut r) };
            assert_eq!(s, OK);
            r
        } else {
            1e-6
        };
        let i = self.inst[k].as_ref().unwrap();
        let sh = i.sh;
        let tol = 1e-4 * res + 1e-12 * sh.time.abs();
        let (t, t_good) = match b.u8() % 10 {
            0 => (sh.time + 10.0 * (res + tol), false),
            1 => (sh.time - 10.0 * (res + tol), false),
            2 => (f64::NAN, false),
            3 => (f64::INFINITY, false),
            4 => (sh.time + 0.1 * tol, true),
            _ => (sh.time, true),
        };
        let sel = b.u8();
        let (h, h_good) = match sel % 16 {
            0 => (0.0, false),
            1 => (-res, false),
            2 => (f64::NAN, false),
            3 => (f64::INFINITY, false),
            4 => (f64::NEG_INFINITY, false),
            5 => (1e-300, true),
            6 => (res * 0.37, true),
            7 => (res * 100.0, true),
            _ => (res * f64::from(1 + b.u8() % 32), true),
        };
        let e0 = self.errors(k);
        // SAFETY: live instance.
        let s = unsafe { glue::do_step::<M>(i.c, t, h, (sel & 0x80 != 0) as c_int) };
        let what = format!(
            "fmi2DoStep(t = {t}, h = {h}) at time {} in {:?}",
            sh.time, sh.state
        );
        if !self.check(k, Func::DoStep, e0, s, &what) {
            return;
        }
        let past_stop = sh.stop.is_some_and(|stop| t + h > stop + tol);
        if !(t_good && h_good) || past_stop {
            assert_eq!(s, ERROR, "{what}: accepted");
            return;
        }
        let i = self.inst[k].as_mut().unwrap();
        match s {
            OK | WARNING => i.sh.time = t + h,
            DISCARD => {
                i.sh.state = State::StepFailed;
                i.sh.terminated = true;
            }
            _ => {}
        }
        self.all_reals(k);
    }

    fn op_status(&mut self, k: usize, b: &mut Bytes) {
        let i = self.inst[k].as_ref().unwrap();
        let sh = i.sh;
        let kind = match b.u8() % 8 {
            0 => b.u32() as c_int,
            x => c_int::from(x % 5),
        };
        let null = b.u8() % 8 == 0;
        let e0 = self.errors(k);
        let which = b.u8() % 3;
        let mut r = -1.0f64;
        let mut bo: c_int = -1;
        // SAFETY: live instance; a valid out pointer or NULL.
        let s = unsafe {
            match which {
                0 => glue::get_real_status::<M>(
                    i.c,
                    kind,
                    if null { std::ptr::null_mut() } else { &mut r },
                ),
                1 => glue::get_boolean_status::<M>(
                    i.c,
                    kind,
                    if null { std::ptr::null_mut() } else { &mut bo },
                ),
                _ => glue::get_other_status::<M>(i.c, "fmi2GetStatus"),
            }
        };
        let what = format!("status call {which} kind {kind} in {:?}", sh.state);
        if !self.check(k, Func::GetStatus, e0, s, &what) {
            return;
        }
        match which {
            0 if null => assert_eq!(s, ERROR, "{what}"),
            0 if kind == fmi2LastSuccessfulTime => {
                assert_eq!(s, OK, "{what}");
                assert_eq!(
                    r.to_bits(),
                    sh.time.to_bits(),
                    "{what}: time {r} != {}",
                    sh.time
                );
            }
            1 if null => assert_eq!(s, ERROR, "{what}"),
            1 if kind == fmi2Terminated => {
                assert_eq!(s, OK, "{what}");
                assert_eq!(bo, sh.terminated as c_int, "{what}");
            }
            _ => assert_eq!(s, DISCARD, "{what}"),
        }
    }

    fn op_logging(&mut self, k: usize, b: &mut Bytes) {
        let cats = [
            c"logAll".as_ptr(),
            c"logEvents".as_ptr(),
            c"logStatusError".as_ptr(),
            c"noSuchCategory".as_ptr(),
            c"".as_ptr(),
            std::ptr::null(),
        ];
        let n = (b.u8() % 4) as usize;
        let list: Vec<fmi2String> = (0..n).map(|_| cats[b.u8() as usize % cats.len()]).collect();
        let null_arr = n > 0 && b.u8() % 8 == 0;
        let on = (b.u8() & 1) as c_int;
        let i = self.inst[k].as_ref().unwrap();
        let e0 = self.errors(k);
        let p = if null_arr {
            std::ptr::null()
        } else {
            list.as_ptr()
        };
        // SAFETY: live instance, n strings or NULL.
        let s = unsafe { glue::set_debug_logging::<M>(i.c, on, n, p) };
        let what = format!("fmi2SetDebugLogging n = {n} in {:?}", i.sh.state);
        if self.check(k, Func::SetDebugLogging, e0, s, &what) {
            let known = |p: fmi2String| {
                !p.is_null() && {
                    // SAFETY: a static C string.
                    let c = unsafe { CStr::from_ptr(p) };
                    M::info()
                        .log_categories
                        .iter()
                        .any(|x| x.0.as_bytes() == c.to_bytes())
                }
            };
            let valid = !null_arr && list.iter().all(|&p| known(p));
            assert_eq!(s, if valid { OK } else { ERROR }, "{what}");
        }
    }

    /// A pointer to pass as an FMU state: own slots, the other model's, garbage, the instance.
    fn state_arg(
        &self,
        k: usize,
        foreign: Foreign,
        b: &mut Bytes,
        garbage: &[u64; 8],
    ) -> (fmi2FMUstate, Option<usize>) {
        match b.u8() % 12 {
            0 => (foreign.state, None),
            1 => (garbage.as_ptr() as fmi2FMUstate, None),
            2 => (self.ptr(k), None),
            3 => (std::ptr::null_mut(), None),
            x => {
                let j = x as usize % 3;
                (self.states[j], (!self.states[j].is_null()).then_some(j))
            }
        }
    }

    fn op_fmu_state(&mut self, k: usize, foreign: Foreign, b: &mut Bytes) {
        let garbage = [0x4946_534d_4f5f_534e_u64, 0, 1, 2, 3, 4, 5, 6];
        let sub = b.u8() % 8;
        let i = self.inst[k].as_ref().unwrap();
        let (c, sh, e0) = (i.c, i.sh, self.errors(k));
        let legal = allowed(Func::FmuState, sh.state);
        match sub {
            0 | 1 => {
                // get into slot j (new or overwrite), or into a NULL pointer
                let j = b.u8() as usize % 3;
                let null = b.u8() % 16 == 0;
                let mut p = self.states[j];
                // SAFETY: live instance; a valid pointer to a state pointer or NULL.
                let s = unsafe {
                    glue::get_fmu_state::<M>(c, if null { std::ptr::null_mut() } else { &mut p })
                };
                if self.check(k, Func::FmuState, e0, s, "fmi2GetFMUstate") {
                    assert_eq!(s, if null { ERROR } else { OK }, "fmi2GetFMUstate");
                }
                if s == OK {
                    assert!(!p.is_null());
                    if !self.states[j].is_null() {
                        assert_eq!(p, self.states[j], "overwritten in place");
                    }
                    self.states[j] = p;
                    self.st_sh[j] = sh;
                } else {
                    assert_eq!(p, self.states[j]);
                }
            }
            2 | 3 => {
                let (p, slot) = self.state_arg(k, foreign, b, &garbage);
                // SAFETY: live instance; a live state, NULL or a foreign pointer.
                let s = unsafe { glue::set_fmu_state::<M>(c, p) };
                if self.check(k, Func::FmuState, e0, s, "fmi2SetFMUstate") {
                    assert_eq!(
                        s,
                        if slot.is_some() { OK } else { ERROR },
                        "fmi2SetFMUstate"
                    );
                }
                if s == OK {
                    self.inst[k].as_mut().unwrap().sh = self.st_sh[slot.unwrap()];
                    self.all_reals(k);
                }
            }
            4 => {
                let (mut p, slot) = self.state_arg(k, foreign, b, &garbage);
                let orig = p;
                // SAFETY: live instance; a live state, NULL or a foreign pointer.
                let s = unsafe { glue::free_fmu_state::<M>(c, &mut p) };
                if self.check(k, Func::FmuState, e0, s, "fmi2FreeFMUstate") {
                    let expect = if slot.is_some() || orig.is_null() {
                        OK
                    } else {
                        ERROR
                    };
                    assert_eq!(s, expect, "fmi2FreeFMUstate");
                }
                if s == OK {
                    assert!(p.is_null());
                    if let Some(j) = slot {
                        self.states[j] = std::ptr::null_mut();
                    }
                    // freeing again through the NULLed pointer is a no-op
                    // SAFETY: as above.
                    let s2 = unsafe { glue::free_fmu_state::<M>(c, &mut p) };
                    assert_eq!(s2, OK, "second fmi2FreeFMUstate");
                } else {
                    assert_eq!(p, orig, "a refused free leaves the pointer");
                }
            }
            5 => {
                // size + serialize with a buffer of some size
                let (p, slot) = self.state_arg(k, foreign, b, &garbage);
                let mut size = usize::MAX;
                // SAFETY: live instance; pointer as above; a valid size pointer.
                let s = unsafe { glue::serialized_fmu_state_size::<M>(c, p, &mut size) };
                if self.check(k, Func::FmuState, e0, s, "fmi2SerializedFMUstateSize") {
                    assert_eq!(s, if slot.is_some() { OK } else { ERROR }, "size");
                }
                let size = if s == OK { size } else { 64 };
                let give = match b.u8() % 6 {
                    0 => 0,
                    1 => size.saturating_sub(1),
                    2 => size / 2,
                    3 => size + 16,
                    _ => size,
                };
                let mut buf = vec![0xa5u8; give.max(1)];
                let e0 = self.errors(k);
                // SAFETY: a buffer of at least `give` bytes.
                let s2 = unsafe {
                    glue::serialize_fmu_state::<M>(c, p, buf.as_mut_ptr() as *mut fmi2Byte, give)
                };
                if self.check(k, Func::FmuState, e0, s2, "fmi2SerializeFMUstate") {
                    let fits = s == OK && give >= size;
                    assert_eq!(
                        s2,
                        if fits { OK } else { ERROR },
                        "serialize into {give} of {size}"
                    );
                }
                if s2 == OK {
                    buf.truncate(size);
                    if self.bufs.len() >= 3 {
                        self.bufs.remove(0);
                    }
                    self.bufs.push(buf);
                } else {
                    assert!(buf.iter().all(|&x| x == 0xa5), "refused serialize wrote");
                }
            }
            _ => {
                // deserialize a (possibly corrupted, possibly re-sealed) buffer
                let mut data = match (self.bufs.len(), b.u8() % 8) {
                    (0, _) | (_, 0) => {
                        let n = b.u8() as usize;
                        let mut v: Vec<u8> = (0..n).map(|_| b.u8()).collect();
                        if b.u8() & 1 == 0 && v.len() >= 24 {
                            v[..8].copy_from_slice(b"IFSMOFMU");
                            v[8..12].copy_from_slice(&1u32.to_le_bytes());
                        }
                        v
                    }
                    (n, x) => self.bufs[x as usize % n].clone(),
                };
                let mut accept_possible = self.bufs.contains(&data);
                if !data.is_empty() {
                    let len = data.len();
                    let pos = (b.u16le() as usize) % len;
                    match b.u8() % 10 {
                        0 => {
                            data[pos] ^= 1 << (b.u8() % 8);
                            accept_possible = false;
                        }
                        1 => {
                            data.truncate(pos);
                            accept_possible = false;
                        }
                        2 => {
                            data.push(b.u8());
                            accept_possible = false;
                        }
                        3 => {
                            // change a byte and re-seal the checksum
                            data[pos] = b.u8();
                            reseal(&mut data);
                            accept_possible = true;
                        }
                        4 => {
                            // another FMI state, re-sealed
                            let o = 16 + guid_of::<M>().len();
                            if o < len {
                                data[o] = b.u8() % 10;
                                reseal(&mut data);
                                accept_possible = true;
                            }
                        }
                        5 => {
                            // a non-finite or odd time, re-sealed
                            let o = 16 + guid_of::<M>().len() + 2;
                            if o + 8 <= len {
                                let t = [f64::NAN, f64::INFINITY, -1.0, 1e300][b.u8() as usize % 4];
                                data[o..o + 8].copy_from_slice(&t.to_le_bytes());
                                reseal(&mut data);
                                accept_possible = true;
                            }
                        }
                        6 => {
                            // an f64 in the variable / model state area, re-sealed
                            let o = pos & !7;
                            if o + 8 <= len.saturating_sub(8) {
                                let x = [f64::NAN, f64::INFINITY, 1e300, -1e300, 0.0, 1e-310]
                                    [b.u8() as usize % 6];
                                data[o..o + 8].copy_from_slice(&x.to_le_bytes());
                                reseal(&mut data);
                                accept_possible = true;
                            }
                        }
                        _ => {}
                    }
                }
                // unchanged (or changed back) from a state this model serialized
                let intact = !data.is_empty() && self.bufs.contains(&data);
                accept_possible |= intact;
                let into = b.u8() % 4;
                let (j, null_ptr) = (into as usize % 3, into == 3 && b.u8() % 4 == 0);
                let mut p = self.states[j];
                let null_bytes = b.u8() % 16 == 0 && !data.is_empty();
                let bp = if null_bytes {
                    std::ptr::null()
                } else {
                    data.as_ptr() as *const fmi2Byte
                };
                let e0 = self.errors(k);
                // SAFETY: live instance; `data.len()` bytes or NULL; a valid state pointer or NULL.
                let s = unsafe {
                    glue::deserialize_fmu_state::<M>(
                        c,
                        bp,
                        data.len(),
                        if null_ptr {
                            std::ptr::null_mut()
                        } else {
                            &mut p
                        },
                    )
                };
                let what = format!("fmi2DeSerializeFMUstate of {} bytes", data.len());
                if self.check(k, Func::FmuState, e0, s, &what) {
                    if intact && !null_ptr && !null_bytes {
                        assert_eq!(s, OK, "{what}: an intact state refused");
                    }
                    if !accept_possible || null_ptr || null_bytes {
                        assert_eq!(s, ERROR, "{what}: a corrupted state accepted");
                    }
                }
                if s == OK {
                    assert!(!p.is_null());
                    self.states[j] = p;
                    self.st_sh[j] = parse_shadow::<M>(&data);
                } else {
                    assert_eq!(p, self.states[j]);
                }
            }
        }
        let _ = legal;
    }

    /// One operation on this model.
    fn op(&mut self, b: &mut Bytes, foreign: Foreign) {
        let k = (b.u8() & 1) as usize;
        let op = b.u8() % 32;
        if verbose() {
            eprintln!("{} #{k} op {op}", M::info().model_identifier);
        }
        if self.inst[k].is_none() || op == 0 {
            let v = b.u8();
            self.instantiate(k, v, b);
            return;
        }
        let i = self.inst[k].as_ref().unwrap();
        let (c, sh, e0) = (i.c, i.sh, self.errors(k));
        match op {
            1 => self.free(k),
            2 | 3 => {
                let start =
                    [0.0, 0.0, 1.5, -2.0, 1e9, f64::NAN, f64::INFINITY, -0.0][b.u8() as usize % 8];
                let stop_def = b.u8() & 1 != 0;
                let stop = match b.u8() % 6 {
                    0 => start - 1.0,
                    1 => f64::NAN,
                    2 => f64::INFINITY,
                    3 => start,
                    _ => start + 1e-6 * (1.0 + f64::from(b.u8())),
                };
                // SAFETY: live instance.
                let s = unsafe {
                    glue::setup_experiment::<M>(c, 0, 0.0, start, stop_def as c_int, stop)
                };
                let what = format!(
                    "fmi2SetupExperiment({start}, {stop_def}, {stop}) in {:?}",
                    sh.state
                );
                if self.check(k, Func::SetupExperiment, e0, s, &what) {
                    let valid =
                        start.is_finite() && (!stop_def || stop.is_finite() && stop >= start);
                    assert_eq!(s, if valid { OK } else { ERROR }, "{what}");
                    if s == OK {
                        let i = self.inst[k].as_mut().unwrap();
                        i.sh.time = start;
                        i.sh.start = start;
                        i.sh.stop = stop_def.then_some(stop);
                    }
                }
            }
            4 | 5 => {
                // SAFETY: live instance.
                let s = unsafe { glue::enter_initialization_mode::<M>(c) };
                if self.check(
                    k,
                    Func::EnterInitializationMode,
                    e0,
                    s,
                    "fmi2EnterInitializationMode",
                ) {
                    assert_eq!(s, OK);
                    self.inst[k].as_mut().unwrap().sh.state = State::InitializationMode;
                }
            }
            6 | 7 => {
                // SAFETY: live instance.
                let s = unsafe { glue::exit_initialization_mode::<M>(c) };
                if self.check(
                    k,
                    Func::ExitInitializationMode,
                    e0,
                    s,
                    "fmi2ExitInitializationMode",
                ) && s == OK
                {
                    let i = self.inst[k].as_mut().unwrap();
                    i.sh.state = State::StepComplete;
                    i.sh.time = i.sh.start;
                    self.all_reals(k);
                }
            }
            8 => {
                // SAFETY: live instance.
                let s = unsafe { glue::terminate::<M>(c) };
                if self.check(k, Func::Terminate, e0, s, "fmi2Terminate") {
                    assert_eq!(s, OK);
                    self.inst[k].as_mut().unwrap().sh.state = State::Terminated;
                }
            }
            9 => {
                // SAFETY: live instance.
                let s = unsafe { glue::reset::<M>(c) };
                if self.check(k, Func::Reset, e0, s, "fmi2Reset") {
                    assert_eq!(s, OK);
                    self.inst[k].as_mut().unwrap().sh = Shadow::new();
                }
            }
            10..=12 => self.op_set(k, AccessType::Real, b),
            13 => self.op_set(
                k,
                [AccessType::Integer, AccessType::Boolean, AccessType::String][b.u8() as usize % 3],
                b,
            ),
            14 | 15 => self.op_get(k, AccessType::Real, b),
            16 => self.op_get(
                k,
                [AccessType::Integer, AccessType::Boolean, AccessType::String][b.u8() as usize % 3],
                b,
            ),
            17..=21 => self.op_do_step(k, b),
            22 => self.op_status(k, b),
            23 => self.op_logging(k, b),
            24..=27 => self.op_fmu_state(k, foreign, b),
            28 => {
                // the other model's instance or a NULL instance must be refused
                let p = if b.u8() & 1 == 0 {
                    foreign.inst
                } else {
                    std::ptr::null_mut()
                };
                let mut x = 0.0;
                let vr = real_vrs::<M>()[0];
                // SAFETY: NULL or a live instance of the other model (refused by the header).
                let ss = unsafe {
                    [
                        glue::do_step::<M>(p, 0.0, 1e-6, 1),
                        glue::get_real::<M>(p, &vr, 1, &mut x),
                        glue::reset::<M>(p),
                        glue::terminate::<M>(p),
                        glue::enter_initialization_mode::<M>(p),
                        glue::set_fmu_state::<M>(p, self.states[0]),
                    ]
                };
                assert!(
                    ss.iter().all(|&s| s == ERROR),
                    "foreign/NULL instance: {ss:?}"
                );
                // SAFETY: as above: a no-op.
                unsafe { glue::free_instance::<M>(p) };
            }
            29 => {
                // CancelStep and the unsupported capabilities: always fmi2Error
                let s = unsafe { glue::cancel_step::<M>(c) };
                status_ok(s, "fmi2CancelStep");
                assert_eq!(s, ERROR, "fmi2CancelStep");
                let f = [
                    Func::GetDirectionalDerivative,
                    Func::SetRealInputDerivatives,
                    Func::GetRealOutputDerivatives,
                ][b.u8() as usize % 3];
                // SAFETY: live instance.
                let s = unsafe { glue::unsupported::<M>(c, f, "fmi2Unsupported", "not supported") };
                assert_eq!(s, ERROR, "{f:?}");
            }
            _ => {
                // a short good run: set inputs in range and step a few samples
                self.op_get(k, AccessType::Real, b);
                self.op_do_step(k, b);
            }
        }
    }
}

impl Bytes<'_> {
    fn u16le(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }
}

/// Interpret `data` as a sequence of calls on controller and plant instances; panics on a
/// violated invariant.
pub fn run(data: &[u8]) {
    let mut b = Bytes { d: data, i: 0 };
    let mut ctrl = Side::<Controller>::new();
    let mut plant = Side::<PlantModel>::new();
    let mut ops = 0;
    while !b.done() && ops < MAX_OPS {
        ops += 1;
        let fc = Foreign {
            inst: plant.ptr(0),
            state: plant.states[0],
        };
        let fp = Foreign {
            inst: ctrl.ptr(0),
            state: ctrl.states[0],
        };
        if b.u8() & 1 == 0 {
            ctrl.op(&mut b, fc);
        } else {
            plant.op(&mut b, fp);
        }
    }
    ctrl.free_all();
    plant.free_all();
}
