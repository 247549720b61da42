//! `SystemStructure.ssd` of `ClosedLoop.ssp` (SSP 1.0): IfsmoController and SpmsmPlant connected
//! (currents plant → controller, phase voltages and `pwm_enable` controller → plant), with the speed reference
//! and the load torque as system inputs and the true and estimated speed and angle as system
//! outputs. Connectors come from the two variable tables.

use super::controller::Controller;
use super::plant::PlantModel;
use super::var::{Causality, Var, VarType};
use super::Model;

fn connector_type<M>(v: &Var<M>) -> Option<String> {
    match (v.ty, v.unit) {
        (VarType::Real, Some(u)) => Some(format!("<ssc:Real unit=\"{u}\"/>")),
        (VarType::Real, None) => Some("<ssc:Real/>".into()),
        (VarType::Boolean, _) => Some("<ssc:Boolean/>".into()),
        // Enumerations and integers are not exchanged between the units.
        _ => None,
    }
}

/// Inputs of each unit that the system connects; other inputs keep their start values (an SSP
/// importer may initialise every declared connector, so unconnected inputs are not declared).
const CONNECTED_INPUTS: &[&str] = &[
    "i_a",
    "i_b",
    "i_c",
    "speed_ref",
    "u_a",
    "u_b",
    "u_c",
    "load_torque",
    "pwm_enable",
];

fn component<M: Model>(name: &str, params_ssv: &str) -> String {
    let id = M::info().model_identifier;
    let mut s = format!(
        "      <ssd:Component name=\"{name}\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/{id}.fmu\">\n        <ssd:Connectors>\n"
    );
    for v in M::vars() {
        let kind = match v.causality {
            Causality::Input if CONNECTED_INPUTS.contains(&v.name) => "input",
            Causality::Input => continue,
            Causality::Output => "output",
            Causality::Parameter => continue,
        };
        if let Some(t) = connector_type(v) {
            s.push_str(&format!(
                "          <ssd:Connector name=\"{}\" kind=\"{kind}\">{t}</ssd:Connector>\n",
                v.name
            ));
        }
    }
    s.push_str("        </ssd:Connectors>\n");
    s.push_str(&format!(
        "        <ssd:ParameterBindings>\n          <ssd:ParameterBinding type=\"application/x-ssp-parameter-set\" source=\"resources/{params_ssv}\"/>\n        </ssd:ParameterBindings>\n"
    ));
    s.push_str("      </ssd:Component>\n");
    s
}

/// The system structure description; `profile` names the parameter sets bound to the units
/// (`resources/<profile>.ssv` and `resources/<profile>.plant.ssv`).
pub fn ssd(profile: &str, stop_time: f64) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
<ssd:SystemStructureDescription xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\" version=\"1.0\" name=\"ClosedLoop\" generationTool=\"ifsmo-fmu\">\n\
  <ssd:System name=\"ClosedLoop\" description=\"IfsmoController driving SpmsmPlant; step both with h = control.Ts (1e-6 s in the paper profile)\">\n\
    <ssd:Connectors>\n\
      <ssd:Connector name=\"speed_ref\" kind=\"input\"><ssc:Real unit=\"rad/s\"/></ssd:Connector>\n\
      <ssd:Connector name=\"load_torque\" kind=\"input\"><ssc:Real unit=\"N.m\"/></ssd:Connector>\n\
      <ssd:Connector name=\"omega_m\" kind=\"output\"><ssc:Real unit=\"rad/s\"/></ssd:Connector>\n\
      <ssd:Connector name=\"theta_e\" kind=\"output\"><ssc:Real unit=\"rad\"/></ssd:Connector>\n\
      <ssd:Connector name=\"speed_est\" kind=\"output\"><ssc:Real unit=\"rad/s\"/></ssd:Connector>\n\
      <ssd:Connector name=\"theta_est\" kind=\"output\"><ssc:Real unit=\"rad\"/></ssd:Connector>\n\
    </ssd:Connectors>\n\
    <ssd:Elements>\n",
    );
    s.push_str(&component::<Controller>(
        "controller",
        &format!("{profile}.ssv"),
    ));
    s.push_str(&component::<PlantModel>(
        "plant",
        &format!("{profile}.plant.ssv"),
    ));
    s.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    let mut conn = |a: &str, ac: &str, b: &str, bc: &str| {
        let start = if a.is_empty() {
            String::new()
        } else {
            format!(" startElement=\"{a}\"")
        };
        let end = if b.is_empty() {
            String::new()
        } else {
            format!(" endElement=\"{b}\"")
        };
        s.push_str(&format!(
            "      <ssd:Connection{start} startConnector=\"{ac}\"{end} endConnector=\"{bc}\"/>\n"
        ));
    };
    for p in ["a", "b", "c"] {
        conn("plant", &format!("i_{p}"), "controller", &format!("i_{p}"));
        conn("controller", &format!("u_{p}"), "plant", &format!("u_{p}"));
    }
    // all six switches off whenever the controller says so (a disabled drive, the flying
    // start's waits, the safe state)
    conn("controller", "pwm_enable", "plant", "pwm_enable");
    conn("", "speed_ref", "controller", "speed_ref");
    conn("", "load_torque", "plant", "load_torque");
    conn("plant", "omega_m", "", "omega_m");
    conn("plant", "theta_e", "", "theta_e");
    conn("controller", "speed_est", "", "speed_est");
    conn("controller", "theta_est", "", "theta_est");
    s.push_str("    </ssd:Connections>\n  </ssd:System>\n");
    s.push_str(&format!(
        "  <ssd:DefaultExperiment startTime=\"0.0\" stopTime=\"{stop_time:?}\"/>\n</ssd:SystemStructureDescription>\n"
    ));
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn connections_refer_to_existing_connectors() {
        let s = super::ssd("paper", 0.06);
        for name in [
            "i_a",
            "u_a",
            "speed_ref",
            "load_torque",
            "omega_m",
            "theta_est",
            "pwm_enable",
        ] {
            assert!(
                s.contains(&format!("<ssd:Connector name=\"{name}\"")),
                "{name}"
            );
        }
        assert_eq!(s.matches("<ssd:Connection ").count(), 13);
    }
}
