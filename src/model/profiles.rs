//! Parameter profiles (docs/design.md §6) for the controller FMU, as flat JSON objects (variable
//! name → value, enumerations by item name) and as SSP 1.0 parameter sets (.ssv). The values
//! come from the core (`DriveParams::default()`, `DriveParams::digital_10k()`, …), so the files
//! in `packaging/profiles/` are generated, and a test fails when they are stale.

use super::controller::Controller;
use super::plant::PlantModel;
use super::var::{Causality, Var, VarType};
use super::Model;
use crate::numeric::control::params::{LossOfLockAction, StartupMode, TuningMode};
use crate::numeric::{
    DriveInputs, DriveParams, InverterModel, InverterParams, PlantParams, SensorParams,
};

/// A named set of start values for the controller (parameters and inputs) and the plant
/// parameters it is meant for.
pub struct Profile {
    pub name: &'static str,
    pub description: &'static str,
    pub controller: Controller,
    pub plant: PlantModel,
}

/// `low-voltage`: the Table 1 motor with ψ_f scaled to 0.025 Wb, so that 1000 r/min needs 10.5 V
/// of back-EMF and fits u_dc = 30 V (u_dc/√3 = 17.3 V). The torque constant falls 10×, so the
/// speed-PI gains rise 10× to keep the speed-loop bandwidth; the EMF-observer gain m falls 10×
/// with k so that M = m/(k L_s) and the switching margin k/|e| stay as in `paper`.
pub fn low_voltage() -> DriveParams {
    let mut p = DriveParams::default();
    p.motor.psi_f = 0.025;
    p.speed.kp *= 10.0;
    p.speed.ki *= 10.0;
    p.observer.k = 20.0;
    p.observer.m = 12.5;
    p
}

/// The plant for `digital-10k`: the default motor with one coupled sub-step per 100 µs sample.
/// In the closed loop it stays within 0.01 r/min and 10⁻⁵ rad of the exponential method at 1 µs
/// over S10 (test in `model::plant`, figures in docs/performance.md) at about one exponential
/// sub-step's cost (`packaging/perf-count`).
pub fn digital_10k_plant() -> PlantParams {
    PlantParams {
        h_int: 100e-6,
        method: crate::numeric::IntegrationMethod::Coupled,
        ..Default::default()
    }
}

/// `realistic-10k`: the paper's motor as a drive engineer meets it: nameplate with J, auto
/// tuning, T_s = 100 µs = one period of the 10 kHz carrier, 1 µs blanking time compensated, I/f
/// start from an unknown rotor angle with restart on loss of lock.
pub fn realistic_10k() -> DriveParams {
    let mut p = DriveParams::default();
    p.tuning.mode = TuningMode::Auto;
    p.motor.j = 0.0015;
    p.control.t_s = 100e-6;
    p.control.dead_time = REALISTIC_DEAD_TIME;
    p.control.dead_time_comp = true;
    p.startup.mode = StartupMode::IfRamp;
    p.startup.on_loss_of_lock = LossOfLockAction::Restart;
    p
}

/// Blanking time of `realistic-10k` (s): 1 % of the 10 kHz carrier period.
pub const REALISTIC_DEAD_TIME: f64 = 1e-6;

/// ADC step of `realistic-10k` (A): 12 bits over ±2·i_max, i_max = 1.35·i_rated the auto-tuned
/// current limit, so lsb = 4·i_max/4096.
pub fn realistic_lsb(p: &DriveParams) -> f64 {
    4.0 * 1.35 * p.motor.i_rated / 4096.0
}

/// The plant of `realistic-10k`: switched inverter at 10 kHz with 1 µs blanking, currents
/// quantised by the 12-bit ADC with 1 LSB rms of Gaussian noise (seed 1), the rotor at rest at
/// 2.5 rad electrical (unknown to the controller), 10 µs sub-steps.
pub fn realistic_10k_plant() -> (PlantParams, InverterParams, SensorParams) {
    let lsb = realistic_lsb(&realistic_10k());
    (
        PlantParams {
            h_int: 10e-6,
            theta0: 2.5,
            ..Default::default()
        },
        InverterParams {
            model: InverterModel::Switched,
            dead_time: REALISTIC_DEAD_TIME,
            ..Default::default()
        },
        SensorParams {
            noise_rms: lsb,
            lsb,
            seed: 1,
            ..Default::default()
        },
    )
}

/// The profiles of docs/design.md §6.
pub fn all() -> Vec<Profile> {
    let with = |params: DriveParams, inputs: DriveInputs| Controller {
        params,
        inputs,
        ..Default::default()
    };
    let low_voltage_plant = PlantParams {
        psi_f: 0.025,
        ..Default::default()
    };
    vec![
        Profile {
            name: "paper",
            description: "Tables 1-2 of the paper (tuning.mode = manual with Table 2's gains), ideal inverter, u_dc = 300 V, T_s = 1 us, direct start; the FMU's defaults are the same motor with tuning.mode = auto",
            controller: with(DriveParams::default(), DriveInputs::default()),
            plant: PlantModel::default(),
        },
        Profile {
            name: "digital-10k",
            description: "sampled drive: T_s = 100 us, boundary layer and PLL re-tuned for sampling, mid-interval PLL phase detector, delay compensation on, if_ramp start with restart on loss of lock; plant: one coupled 100 us sub-step per sample",
            controller: with(DriveParams::digital_10k(), DriveInputs::default()),
            plant: PlantModel {
                params: digital_10k_plant(),
                ..Default::default()
            },
        },
        Profile {
            name: "realistic-10k",
            description: "what a drive meets: auto tuning from the nameplate (J known), T_s = 100 us = the 10 kHz carrier period, 1 us blanking time compensated, if_ramp start with restart; plant: switched inverter with 1 us blanking, 12-bit ADC over +-2 i_max with 1 LSB rms noise, rotor at 2.5 rad",
            controller: with(realistic_10k(), DriveInputs::default()),
            plant: {
                let (params, inverter, sensor) = realistic_10k_plant();
                PlantModel {
                    params,
                    inverter,
                    sensor,
                    ..Default::default()
                }
            },
        },
        Profile {
            name: "table3",
            description: "the paper's motor and scenarios (ideal inverter, u_dc = 300 V, T_s = 1 us, direct start) with auto tuning from the nameplate with J, the speed observer and the current- and jerk-limited start reference (docs/speed-observer.md)",
            controller: with(super::table3::table3(), DriveInputs::default()),
            plant: PlantModel::default(),
        },
        Profile {
            name: "low-voltage",
            description: "physically coherent 30 V case: psi_f = 0.025 Wb in controller and plant, speed gains scaled with the torque constant",
            controller: with(
                low_voltage(),
                DriveInputs {
                    u_dc: 30.0,
                    ..Default::default()
                },
            ),
            plant: PlantModel {
                params: low_voltage_plant,
                ..Default::default()
            },
        },
    ]
}

fn settable<M: Model>() -> impl Iterator<Item = &'static Var<M>> {
    M::vars()
        .iter()
        .filter(|v| v.causality != Causality::Output)
}

fn json_value<M>(v: &Var<M>, x: f64) -> String {
    match v.ty {
        VarType::Real => format!("{x:?}"),
        VarType::Integer => format!("{}", x as i64),
        VarType::Boolean => (x != 0.0).to_string(),
        VarType::Enumeration(e) => format!("\"{}\"", e.item_name(x as i32).unwrap_or("?")),
    }
}

/// Flat JSON of the values of `m` that differ from the defaults (an empty object for the defaults).
pub fn json<M: Model>(m: &M) -> String {
    let d = M::default();
    let rows: Vec<String> = settable::<M>()
        .filter(|v| (v.get)(m).to_bits() != (v.get)(&d).to_bits())
        .map(|v| format!("  \"{}\": {}", v.name, json_value(v, (v.get)(m))))
        .collect();
    if rows.is_empty() {
        "{}\n".into()
    } else {
        format!("{{\n{}\n}}\n", rows.join(",\n"))
    }
}

/// SSP 1.0 parameter set with every parameter of `m` (not only the changed ones, so that an SSP
/// tool applying it needs no knowledge of the defaults).
pub fn ssv<M: Model>(name: &str, m: &M) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<ssv:ParameterSet xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" version=\"1.0\" name=\"",
    );
    s.push_str(name);
    s.push_str("\">\n  <ssv:Parameters>\n");
    for v in settable::<M>().filter(|v| v.causality == Causality::Parameter) {
        let x = (v.get)(m);
        let (elem, val) = match v.ty {
            VarType::Real => ("Real", format!("{x:?}")),
            VarType::Integer => ("Integer", format!("{}", x as i64)),
            VarType::Boolean => ("Boolean", (x != 0.0).to_string()),
            VarType::Enumeration(e) => (
                "Enumeration",
                e.item_name(x as i32).unwrap_or("?").to_string(),
            ),
        };
        let unit = match (v.ty, v.unit) {
            (VarType::Real, Some(u)) => format!(" unit=\"{u}\""),
            _ => String::new(),
        };
        s.push_str(&format!(
            "    <ssv:Parameter name=\"{}\">\n      <ssv:{elem} value=\"{val}\"{unit}/>\n    </ssv:Parameter>\n",
            v.name
        ));
    }
    s.push_str("  </ssv:Parameters>\n</ssv:ParameterSet>\n");
    s
}

/// Every generated profile file: (file name, contents).
pub fn files() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for p in all() {
        out.push((format!("{}.json", p.name), json(&p.controller)));
        out.push((format!("{}.ssv", p.name), ssv(p.name, &p.controller)));
        out.push((format!("{}.plant.json", p.name), json(&p.plant)));
        out.push((
            format!("{}.plant.ssv", p.name),
            ssv(&format!("{}.plant", p.name), &p.plant),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn committed_profiles_are_fresh_and_valid() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("packaging/profiles");
        for (name, want) in files() {
            let have = std::fs::read_to_string(dir.join(&name)).unwrap_or_default();
            assert!(
                have == want,
                "packaging/profiles/{name} is stale: run `cargo run --release --bin write-model-descriptions`"
            );
        }
        for p in all() {
            p.controller.validate().unwrap();
            p.plant.validate().unwrap();
        }
        assert_eq!(
            json(&Controller::default()),
            "{}\n",
            "paper = the FMU's defaults"
        );
    }

    /// The digital-10k plant's sub-step is converged for what a controller test measures:
    /// closed-loop traces (S7a start to 1000 r/min, S10 reversals) within 0.01 r/min and 10⁻⁴
    /// rad of rk4 at 0.1 µs (measured with the coupled method: 1.1·10⁻³ / 1.0·10⁻³ r/min,
    /// 1.9·10⁻⁶ / 1.0·10⁻⁶ rad).
    #[test]
    fn digital_10k_plant_matches_the_rk4_reference() {
        use crate::numeric::{IntegrationMethod, ObserverKind};
        use crate::sim::{run, scenario::Scenario};
        for name in ["S7a", "S10"] {
            let mut sc = Scenario::named(name, ObserverKind::Ifsmo).unwrap();
            sc.plant = PlantParams {
                theta0: sc.plant.theta0,
                ..digital_10k_plant()
            };
            let ours = run(&sc).unwrap();
            sc.plant.method = IntegrationMethod::Rk4;
            sc.plant.h_int = 0.1e-6;
            let reference = run(&sc).unwrap();
            let (dn, da) = crate::model::plant::step_accuracy::trace_difference(&ours, &reference);
            eprintln!("{name}: {dn:.2e} r/min, {da:.2e} rad");
            assert!(dn < 0.01 && da < 1e-4, "{name}: {dn} r/min, {da} rad");
        }
    }
}
