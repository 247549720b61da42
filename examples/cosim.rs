//! A fast closed loop for parameter sweeps: IfsmoController.fmu and SpmsmPlant.fmu loaded through
//! the fmi-rs importer and stepped by a Jacobi master at h = T_s, reporting simulated seconds per
//! wall-clock second.
//!
//! ```text
//! ./packaging/build-fmu
//! cargo run --release --example cosim -- [--profile paper|digital-10k] [--duration S] [--rpm N]
//!     [--plant-step S]   (the plant's integration_step instead of the profile's)
//!     [--warm S]         (S simulated seconds first, not timed: the figures of the locked drive)
//! ```

use fmi_rs::fmi2::log::Logger;
use fmi_rs::fmi2::types::{fmi2Status, fmi2True};
use fmi_rs::fmi2::{CS, FMU2};
use fmi_rs::model_description::fmi2::ModelDescription;
use ifsmo_fmu::model::{controller::Controller, plant::PlantModel, var_by_name, Model, VarType};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

struct Stderr;
impl Logger for Stderr {
    fn log_call(&self, _: fmi2Status, _: &str) {}
    fn log_message(&self, status: fmi2Status, category: &str, message: &str) {
        eprintln!("[{status:?}] {category}: {message}");
    }
}

struct Unit {
    fmu: Arc<FMU2<CS>>,
    md: ModelDescription,
    dir: PathBuf,
}

impl Unit {
    fn load(root: &Path, id: &str) -> Result<Unit, Box<dyn std::error::Error>> {
        let dir = std::env::temp_dir().join(format!("ifsmo-cosim-{}-{id}", std::process::id()));
        fmi_rs::zip::extract_zip_archive(root.join(format!("target/fmu/{id}.fmu")), &dir)?;
        let md = ModelDescription::from_path(&dir.join("modelDescription.xml"))?;
        let fmu = FMU2::<CS>::new(
            &dir,
            id,
            id,
            &md.guid,
            false,
            false,
            false,
            Arc::new(Stderr),
            false,
        )?;
        Ok(Unit { fmu, md, dir })
    }
    fn vrs(&self, names: &[&str]) -> Vec<u32> {
        names
            .iter()
            .map(|n| self.md.variable_by_name(n).expect(n).valueReference)
            .collect()
    }
    /// Set the values of a profile file (flat JSON: numbers, booleans, enumeration item names).
    fn apply_profile<M: Model>(&self, path: &Path) -> Result<(), Box<dyn std::error::Error>> {
        let text = std::fs::read_to_string(path)?;
        for line in text.lines().filter(|l| l.contains(':')) {
            let (k, v) = line.split_once(':').unwrap();
            let name = k.trim().trim_matches('"');
            let v = v.trim().trim_end_matches(',');
            let vr = self.vrs(&[name]);
            let var = var_by_name::<M>(name).ok_or(format!("unknown variable {name}"))?;
            let s = match var.ty {
                VarType::Boolean => self.fmu.setBoolean(&vr, &[(v == "true") as i32]),
                VarType::Enumeration(e) => {
                    let item = e
                        .value_of(v.trim_matches('"'))
                        .ok_or(format!("{name} = {v}"))?;
                    self.fmu.setInteger(&vr, &[item])
                }
                VarType::Integer => self.fmu.setInteger(&vr, &[v.parse()?]),
                VarType::Real => self.fmu.setReal(&vr, &[v.parse()?]),
            };
            Unit::ok(s, name)?;
        }
        Ok(())
    }

    fn ok(s: fmi2Status, what: &str) -> Result<(), String> {
        match s {
            fmi2Status::Ok | fmi2Status::Warning => Ok(()),
            e => Err(format!("{what}: {e:?}")),
        }
    }
}

impl Drop for Unit {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The value references the master exchanges every step, and the speed reference.
struct Io<'a> {
    c_in: &'a [u32],
    c_out: &'a [u32],
    p_in: &'a [u32],
    p_out: &'a [u32],
    speed_ref: f64,
}

/// Jacobi steps k0 .. k0 + n of both units at h = `t_s`; `y` holds the plant's outputs (i_a,
/// i_b, i_c, theta_e, omega_m), `o` the controller's (u_a, u_b, u_c, speed_est, theta_est).
#[inline(always)]
fn steps(
    ctrl: &Unit,
    plant: &Unit,
    io: &Io,
    (k0, n): (u64, u64),
    t_s: f64,
    y: &mut [f64; 5],
    o: &mut [f64; 5],
) -> Result<(), String> {
    for k in k0..k0 + n {
        let t = k as f64 * t_s;
        ctrl.fmu
            .setReal(io.c_in, &[y[0], y[1], y[2], 300.0, io.speed_ref]);
        Unit::ok(ctrl.fmu.doStep(t, t_s, fmi2True), "controller doStep")?;
        plant.fmu.setReal(io.p_in, &[o[0], o[1], o[2], 0.0]);
        Unit::ok(plant.fmu.doStep(t, t_s, fmi2True), "plant doStep")?;
        ctrl.fmu.getReal(io.c_out, o);
        plant.fmu.getReal(io.p_out, y);
    }
    Ok(())
}

/// The timed steps (see [`steps`]). Not inlined: `packaging/perf-count` counts its instructions
/// under callgrind (`--toggle-collect=cosim_loop`).
#[no_mangle]
#[inline(never)]
fn cosim_loop(
    ctrl: &Unit,
    plant: &Unit,
    io: &Io,
    span: (u64, u64),
    t_s: f64,
    y: &mut [f64; 5],
    o: &mut [f64; 5],
) -> Result<(), String> {
    steps(ctrl, plant, io, span, t_s, y, o)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut profile = "paper".to_string();
    let mut duration = 0.1;
    let mut rpm = 1000.0;
    let mut plant_step: Option<f64> = None;
    let mut warm = 0.0;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--profile" => profile = args.next().ok_or("--profile NAME")?,
            "--duration" => duration = args.next().ok_or("--duration S")?.parse()?,
            "--rpm" => rpm = args.next().ok_or("--rpm N")?.parse()?,
            "--plant-step" => plant_step = Some(args.next().ok_or("--plant-step S")?.parse()?),
            "--warm" => warm = args.next().ok_or("--warm S")?.parse()?,
            _ => return Err(format!("unknown argument {a}").into()),
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ctrl = Unit::load(root, "IfsmoController")?;
    let plant = Unit::load(root, "SpmsmPlant")?;
    for u in [&ctrl, &plant] {
        Unit::ok(u.fmu.setupExperiment(None, 0.0, None), "setup")?;
        Unit::ok(u.fmu.enterInitializationMode(), "enter")?;
    }
    // The profile's values for both units (flat JSON: numbers, booleans, enumeration items).
    let profiles = root.join("packaging/profiles");
    ctrl.apply_profile::<Controller>(&profiles.join(format!("{profile}.json")))?;
    plant.apply_profile::<PlantModel>(&profiles.join(format!("{profile}.plant.json")))?;
    if let Some(h) = plant_step {
        // a coarser plant sub-step than the profile's, for sweeps that trade accuracy for speed
        Unit::ok(
            plant.fmu.setReal(&plant.vrs(&["integration_step"]), &[h]),
            "integration_step",
        )?;
    }
    Unit::ok(ctrl.fmu.exitInitializationMode(), "exit")?;
    Unit::ok(plant.fmu.exitInitializationMode(), "exit")?;
    let mut t_s = [0.0];
    ctrl.fmu.getReal(&ctrl.vrs(&["control.Ts"]), &mut t_s);
    let t_s = t_s[0];
    let c_in = ctrl.vrs(&["i_a", "i_b", "i_c", "u_dc", "speed_ref"]);
    let c_out = ctrl.vrs(&["u_a", "u_b", "u_c", "speed_est", "theta_est"]);
    let p_in = plant.vrs(&["u_a", "u_b", "u_c", "load_torque"]);
    let p_out = plant.vrs(&["i_a", "i_b", "i_c", "theta_e", "omega_m"]);
    let n = (duration / t_s).round() as u64;
    let (mut y, mut o) = ([0.0; 5], [0.0; 5]);
    let speed_ref = rpm * std::f64::consts::TAU / 60.0;
    let io = Io {
        c_in: &c_in,
        c_out: &c_out,
        p_in: &p_in,
        p_out: &p_out,
        speed_ref,
    };
    let n_warm = (warm / t_s).round() as u64;
    // untimed, and outside the function callgrind counts
    steps(&ctrl, &plant, &io, (0, n_warm), t_s, &mut y, &mut o)?;
    let start = Instant::now();
    cosim_loop(&ctrl, &plant, &io, (n_warm, n), t_s, &mut y, &mut o)?;
    let wall = start.elapsed().as_secs_f64();
    let err = ifsmo_fmu::numeric::math::frames::wrap_pi(o[4] - y[3]);
    println!(
        "profile {profile}, T_s = {t_s:e} s, {n} samples after {warm} s: {duration} s simulated in {wall:.3} s wall = {:.2} simulated s per wall s ({:.0} ns per sample)",
        duration / wall,
        wall / n as f64 * 1e9
    );
    println!(
        "final: n = {:.3} r/min, n_est = {:.3} r/min, angle error {:.2e} rad",
        y[4] * 60.0 / std::f64::consts::TAU,
        o[3] * 60.0 / std::f64::consts::TAU,
        err
    );
    Ok(())
}
