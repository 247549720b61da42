//! What the wall-clock benchmark (benches/step.rs) and the instruction counter
//! (examples/perf_count.rs) share: the recorded closed loop every controller row replays, the
//! plain reference loop the ratios refer to, and a C host's view of an FMU binary (dlopen and
//! function pointers).
#![allow(dead_code)]

use ifsmo_fmu::numeric::math::frames::AlphaBeta;
use ifsmo_fmu::numeric::{
    Drive, DriveInputs, DriveParams, DriveState, Plant, PlantParams, PlantState,
};
use std::ffi::{c_char, c_int, c_void};
use std::path::Path;

/// Samples replayed per row before the state is restored.
pub const RING: usize = 4096;
/// 1000 r/min (mechanical rad/s).
pub const SPEED_REF: f64 = 104.72;

/// A recorded closed loop: the controller inputs of `warm` samples from standstill to the locked
/// state, followed by `RING` samples in it, and the drive's state at the start of the ring.
pub struct Trace {
    pub params: DriveParams,
    pub warm: usize,
    pub inputs: Vec<DriveInputs>,
    pub start: DriveState,
    /// The plant: its parameters, the voltage it was given at every sample, its state at the
    /// start of the ring.
    pub plant: PlantParams,
    pub u_ab: Vec<AlphaBeta>,
    pub plant_start: PlantState,
    /// Locked at both ends of the ring.
    pub locked: bool,
}

impl Trace {
    /// Drive and plant at 1000 r/min; `warm` samples must reach the locked state.
    pub fn record(params: DriveParams, plant_params: PlantParams, warm: usize) -> Self {
        let t_s = params.control.t_s;
        let mut d = Drive::new(params).unwrap();
        let mut plant = Plant::new(plant_params).unwrap();
        let mut inputs = Vec::with_capacity(warm + RING);
        let mut u_ab = Vec::with_capacity(warm + RING);
        let mut start = *d.state();
        let mut plant_start = *plant.state();
        let mut u = AlphaBeta::ZERO;
        for k in 0..warm + RING {
            if k == warm {
                start = *d.state();
                plant_start = *plant.state();
            }
            let inp = DriveInputs {
                i_abc: plant.i_abc(),
                speed_ref: SPEED_REF,
                ..Default::default()
            };
            inputs.push(inp);
            let o = *d.step(&inp).unwrap();
            plant.step_ab(u, 0.0, t_s);
            u_ab.push(u);
            u = o.u_ab;
        }
        Trace {
            params,
            warm,
            inputs,
            start,
            plant: plant_params,
            u_ab,
            plant_start,
            locked: d.outputs().observer_locked && start.out.observer_locked,
        }
    }

    pub fn ring(&self) -> &[DriveInputs] {
        &self.inputs[self.warm..]
    }

    /// The FMU's input values of sample k (the order of `INPUTS`).
    pub fn fmu_values(&self, k: usize) -> [f64; 5] {
        let i = &self.inputs[k];
        [i.i_abc[0], i.i_abc[1], i.i_abc[2], i.u_dc, i.speed_ref]
    }

    /// The plain loop's state vector at the start of the ring.
    pub fn plain_start(&self) -> [f64; 12] {
        let st = &self.start;
        let mut x0 = [0.0; 12];
        x0[0] = st.observer.i_hat.alpha;
        x0[1] = st.observer.i_hat.beta;
        x0[2] = st.observer.e_hat.alpha;
        x0[3] = st.observer.e_hat.beta;
        x0[4] = st.pll.theta;
        x0[5] = st.pll.omega;
        x0[6] = st.speed_pi.integral;
        x0[7] = st.current_pi.integral.d;
        x0[8] = st.current_pi.integral.q;
        x0[9] = st.u_applied.alpha;
        x0[10] = st.u_applied.beta;
        x0
    }
}

/// The FMU inputs a master sets every sample.
pub const INPUTS: [&str; 5] = ["i_a", "i_b", "i_c", "u_dc", "speed_ref"];

/// The baseline the ratios refer to (issue 7): one IFSMO controller sample written as plainly as
/// possible — the same arithmetic as `Drive::step` in the locked steady state (Clarke, Park,
/// speed and current PI, inverse Park, SVPWM, IFSMO current/EMF update with powf and tanh, EMF
/// rotation, normalised PLL with asin), no structs, no checks, no supervision.
#[inline(never)]
pub fn plain_sample(x: &mut [f64; 12], i_abc: [f64; 3], speed_ref: f64) -> [f64; 3] {
    let (r, l, psi, p, ts) = (0.205, 1e-4, 0.25, 4.0, 1e-6);
    let (k, m, chi, gam, delta) = (200.0, 125.0, 2.0, 0.6, 50.0);
    let (lam, wcrit) = (6000.0, 10.0);
    // x: i_hat a/b, e_hat a/b, theta, omega, int_speed, int_d, int_q, u_prev a/b, unused
    let ia = (2.0 / 3.0) * (i_abc[0] - 0.5 * i_abc[1] - 0.5 * i_abc[2]);
    let ib = (i_abc[1] - i_abc[2]) * 0.577_350_269_189_625_8;
    let (sn, cs) = x[4].sin_cos();
    let id = cs * ia + sn * ib;
    let iq = -sn * ia + cs * ib;
    let err_w = speed_ref - x[5] / p;
    x[6] += 62.5 * ts * err_w;
    let iq_ref = (0.5 * err_w + x[6]).clamp(-100.0, 100.0);
    let ed = cs * x[2] + sn * x[3];
    let eq = -sn * x[2] + cs * x[3];
    x[7] += 400.0 * ts * (0.0 - id);
    x[8] += 400.0 * ts * (iq_ref - iq);
    let ud = 0.3 * (0.0 - id) + x[7] + ed - x[5] * l * iq;
    let uq = 0.3 * (iq_ref - iq) + x[8] + eq + x[5] * l * id;
    let ua = cs * ud - sn * uq;
    let ub = sn * ud + cs * uq;
    let pa = ua;
    let pb = -0.5 * ua + 0.866_025_403_784_438_6 * ub;
    let pc = -0.5 * ua - 0.866_025_403_784_438_6 * ub;
    let u0 = -0.5 * (pa.max(pb).max(pc) + pa.min(pb).min(pc));
    let duty = [
        0.5 + (pa + u0) / 300.0,
        0.5 + (pb + u0) / 300.0,
        0.5 + (pc + u0) / 300.0,
    ];
    let gamma = |e: f64| {
        let s = e + chi * e.abs().powf(gam) * e.signum();
        if s.abs() >= delta {
            s.signum()
        } else {
            (std::f64::consts::PI * s / delta).tanh()
        }
    };
    let (ga, gb) = (gamma(x[0] - ia), gamma(x[1] - ib));
    let (ea, eb) = (x[2], x[3]);
    x[0] += ts / l * (-r * x[0] + x[9] - ea - k * ga);
    x[1] += ts / l * (-r * x[1] + x[10] - eb - k * gb);
    let (rs, rc) = (x[5] * ts).sin_cos();
    x[2] = rc * ea - rs * eb + m * ts / l * ga;
    x[3] = rs * ea + rc * eb + m * ts / l * gb;
    let eps = (-ea * cs - eb * sn) / (psi * x[5].abs().max(wcrit) * x[5].signum());
    let dth = eps.clamp(-1.0, 1.0).asin();
    let w = x[5];
    x[5] += ts * lam * lam * dth;
    x[4] = (x[4] + ts * (w + 2.0 * lam * dth)).rem_euclid(std::f64::consts::TAU);
    x[9] = ua;
    x[10] = ub;
    duty
}

pub type Comp = *mut c_void;

/// fmi2CallbackFunctions with the logger declared with the one string argument our FMUs pass
/// ("%s", message): a Rust function cannot be variadic; on x86-64 SysV the call through the
/// variadic pointer is the same.
#[repr(C)]
pub struct Callbacks {
    pub logger: unsafe extern "C" fn(
        *mut c_void,
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const c_char,
    ),
    pub alloc: *const c_void,
    pub free: *const c_void,
    pub step_finished: *const c_void,
    pub env: *mut c_void,
}

unsafe extern "C" fn quiet(
    _: *mut c_void,
    _: *const c_char,
    _: c_int,
    _: *const c_char,
    _: *const c_char,
    _: *const c_char,
) {
}

pub static QUIET: Callbacks = Callbacks {
    logger: quiet,
    alloc: std::ptr::null(),
    free: std::ptr::null(),
    step_finished: std::ptr::null(),
    env: std::ptr::null_mut(),
};

// SAFETY: the callbacks are plain function pointers and NULLs, never written.
unsafe impl Sync for Callbacks {}

type Inst = unsafe extern "C" fn(
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const Callbacks,
    c_int,
    c_int,
) -> Comp;
type Setup = unsafe extern "C" fn(Comp, c_int, f64, f64, c_int, f64) -> c_int;
type Phase = unsafe extern "C" fn(Comp) -> c_int;
type SetR = unsafe extern "C" fn(Comp, *const u32, usize, *const f64) -> c_int;
type GetR = unsafe extern "C" fn(Comp, *const u32, usize, *mut f64) -> c_int;
type SetI = unsafe extern "C" fn(Comp, *const u32, usize, *const c_int) -> c_int;
type Step = unsafe extern "C" fn(Comp, f64, f64, c_int) -> c_int;
type GetS = unsafe extern "C" fn(Comp, *mut *mut c_void) -> c_int;
type SetS = unsafe extern "C" fn(Comp, *mut c_void) -> c_int;
type Free = unsafe extern "C" fn(Comp);

/// The FMI functions a C host calls, resolved from an FMU binary, and one instance.
pub struct RawFmu {
    _lib: libloading::Library,
    pub comp: Comp,
    pub set_real: SetR,
    pub get_real: GetR,
    pub set_integer: SetI,
    pub do_step: Step,
    pub get_state: GetS,
    pub set_state: SetS,
    pub free_state: GetS,
    exit: Phase,
    free: Free,
}

impl RawFmu {
    /// Load the binary `so`, instantiate it as Co-Simulation with `guid`, set up the experiment
    /// at t = 0 and enter Initialization Mode.
    pub fn load(so: &Path, guid: &str) -> RawFmu {
        // SAFETY: the library is one of our FMUs; the signatures are those of FMI 2.0.
        unsafe {
            let lib = libloading::Library::new(so).unwrap();
            let inst: Inst = *lib.get(b"fmi2Instantiate").unwrap();
            let setup: Setup = *lib.get(b"fmi2SetupExperiment").unwrap();
            let guid = std::ffi::CString::new(guid).unwrap();
            let comp = inst(
                c"raw".as_ptr(),
                1,
                guid.as_ptr(),
                std::ptr::null(),
                &QUIET,
                0,
                0,
            );
            assert!(!comp.is_null(), "fmi2Instantiate failed");
            assert_eq!(setup(comp, 0, 0.0, 0.0, 0, 0.0), 0);
            let enter: Phase = *lib.get(b"fmi2EnterInitializationMode").unwrap();
            assert_eq!(enter(comp), 0);
            RawFmu {
                comp,
                set_real: *lib.get(b"fmi2SetReal").unwrap(),
                get_real: *lib.get(b"fmi2GetReal").unwrap(),
                set_integer: *lib.get(b"fmi2SetInteger").unwrap(),
                do_step: *lib.get(b"fmi2DoStep").unwrap(),
                get_state: *lib.get(b"fmi2GetFMUstate").unwrap(),
                set_state: *lib.get(b"fmi2SetFMUstate").unwrap(),
                free_state: *lib.get(b"fmi2FreeFMUstate").unwrap(),
                exit: *lib.get(b"fmi2ExitInitializationMode").unwrap(),
                free: *lib.get(b"fmi2FreeInstance").unwrap(),
                _lib: lib,
            }
        }
    }

    /// fmi2ExitInitializationMode.
    pub fn exit_init(&self) {
        // SAFETY: an instance of this library in Initialization Mode.
        assert_eq!(unsafe { (self.exit)(self.comp) }, 0);
    }
}

impl Drop for RawFmu {
    fn drop(&mut self) {
        // SAFETY: the instance was created by this library and is freed once.
        unsafe { (self.free)(self.comp) }
    }
}
