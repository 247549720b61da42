//! FMU states: the in-memory snapshots (fmi2Get/Set/FreeFMUstate) and their serialised form
//! (format, version, checksum, and every value checked when read back).

use super::*;
use crate::numeric::Code;

pub(super) const SNAPSHOT_MAGIC: u64 = 0x4946_534d_4f5f_534e; // "IFSMO_SN"

/// Header of the serialized FMU state.
pub(super) const SER_MAGIC: &[u8; 8] = b"IFSMOFMU";

/// Version 2: the controller's state carries the rotated cos/sin of θ̂ and the plant's the
/// e^{jθ} memo of its integrator (version 1 had neither; it is refused, not converted).
/// Version 3: the controller's state adds the count of θ+π equilibrium corrections.
/// Version 4: the plant's state adds the switched inverter's carrier (whole periods, time into
/// the period, latched duty cycles, carried blanking, gate levels), the sensor-noise generator
/// and the last current sample. Version 6: the plant's settable variables add the input
/// `pwm_enable` and its state the diode states of the gates-off bridge; the controller's state
/// adds the flying start's, the start-up sequencer's `spun` flag and the `pwm_enable` output.
/// Version 7: the controller's state adds a salient rotor's last observer inputs.
/// Version 8: the controller's state adds the speed estimate's noise measure.
/// Older versions are refused, not converted.
pub(super) const SER_VERSION: u32 = 10;

/// A saved FMU state (fmi2GetFMUstate).
#[repr(C)]
pub(super) struct Snapshot<M> {
    pub(super) magic: u64,
    pub(super) model: usize,
    pub(super) sim: Sim<M>,
}

impl<M: Model> Snapshot<M> {
    pub(super) fn new(sim: Sim<M>) -> Self {
        Self {
            magic: SNAPSHOT_MAGIC,
            model: model_tag::<M>(),
            sim,
        }
    }
}

pub(super) fn snapshot<'a, M: Model>(s: fmi2FMUstate) -> Result<&'a mut Snapshot<M>, Fail> {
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

pub(super) fn fnv64(bytes: &[u8]) -> u64 {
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
pub(super) fn serialize_sim<M: Model>(sim: &Sim<M>) -> Vec<u8> {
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

pub(super) fn deserialize_sim<M: Model>(buf: &[u8]) -> Result<Sim<M>, String> {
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
    let state = State::from_code(r.bytes(1)?[0]).ok_or("serialized state: unknown FMI state")?;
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
