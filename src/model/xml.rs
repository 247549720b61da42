//! modelDescription.xml (FMI 2.0 Co-Simulation), written from the variable table with quick-xml.

use super::var::{Causality, VarType, UNITS};
use super::{Model, ModelInfo, Var};
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};
use quick_xml::Writer;

/// Shortest round-trip decimal form of a Real attribute.
fn real(v: f64) -> String {
    format!("{v:?}")
}

fn start_attr<M: Model>(v: &Var<M>) -> String {
    let s = M::start_value(v);
    match v.ty {
        VarType::Real => real(s),
        VarType::Integer | VarType::Enumeration(_) => format!("{}", s as i64),
        VarType::Boolean => (if s != 0.0 { "true" } else { "false" }).to_string(),
    }
}

struct W(Writer<Vec<u8>>);

impl W {
    fn start(&mut self, name: &str, attrs: &[(&str, String)]) {
        let mut e = BytesStart::new(name);
        for (k, v) in attrs {
            e.push_attribute((*k, v.as_str()));
        }
        self.0.write_event(Event::Start(e)).expect("write to Vec");
    }
    fn empty(&mut self, name: &str, attrs: &[(&str, String)]) {
        let mut e = BytesStart::new(name);
        for (k, v) in attrs {
            e.push_attribute((*k, v.as_str()));
        }
        self.0.write_event(Event::Empty(e)).expect("write to Vec");
    }
    fn end(&mut self, name: &str) {
        self.0
            .write_event(Event::End(BytesEnd::new(name)))
            .expect("write to Vec");
    }
}

fn s(x: &str) -> String {
    x.to_string()
}

/// The complete modelDescription.xml of model `M`.
pub fn model_description<M: Model>() -> String {
    let info = M::info();
    let vars = M::vars();
    let mut w = W(Writer::new_with_indent(Vec::new(), b' ', 2));
    w.0.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
        .expect("write to Vec");
    w.start(
        "fmiModelDescription",
        &[
            ("fmiVersion", s("2.0")),
            ("modelName", s(info.model_name)),
            ("guid", M::guid()),
            ("description", s(info.description)),
            ("author", s("ifsmo-fmu developers")),
            ("version", s(env!("CARGO_PKG_VERSION"))),
            ("license", s("MIT")),
            (
                "generationTool",
                format!("ifsmo-fmu {}", env!("CARGO_PKG_VERSION")),
            ),
            ("variableNamingConvention", s("structured")),
            ("numberOfEventIndicators", s("0")),
        ],
    );
    w.empty(
        "CoSimulation",
        &[
            ("modelIdentifier", s(info.model_identifier)),
            ("needsExecutionTool", s("false")),
            ("canHandleVariableCommunicationStepSize", s("true")),
            ("canInterpolateInputs", s("false")),
            ("maxOutputDerivativeOrder", s("0")),
            ("canRunAsynchronuously", s("false")),
            ("canBeInstantiatedOnlyOncePerProcess", s("false")),
            ("canNotUseMemoryManagementFunctions", s("true")),
            ("canGetAndSetFMUstate", s("true")),
            ("canSerializeFMUstate", s("true")),
            ("providesDirectionalDerivative", s("false")),
        ],
    );

    unit_definitions(&mut w, vars);
    type_definitions(&mut w, vars);
    log_categories_and_experiment(&mut w, info);
    model_variables(&mut w, vars);
    model_structure::<M>(&mut w, vars);
    w.end("fmiModelDescription");
    let mut out = String::from_utf8(w.0.into_inner()).expect("UTF-8");
    out.push('\n');
    out
}

/// UnitDefinitions: the units the variables use, in the order of UNITS.
fn unit_definitions<M>(w: &mut W, vars: &[Var<M>]) {
    let used = |u: &str| vars.iter().any(|v| v.unit == Some(u));
    w.start("UnitDefinitions", &[]);
    for u in UNITS.iter().filter(|u| used(u.name)) {
        w.start("Unit", &[("name", s(u.name))]);
        let base: Vec<(&str, String)> = u.base.iter().map(|(k, e)| (*k, e.to_string())).collect();
        w.empty("BaseUnit", &base);
        if let Some((name, factor)) = u.display {
            w.empty(
                "DisplayUnit",
                &[("name", s(name)), ("factor", real(factor))],
            );
        }
        w.end("Unit");
    }
    w.end("UnitDefinitions");
}

/// TypeDefinitions: enumerations, each once, in order of first use.
fn type_definitions<M>(w: &mut W, vars: &[Var<M>]) {
    let mut enums: Vec<&'static super::var::EnumType> = Vec::new();
    for v in vars {
        if let VarType::Enumeration(e) = v.ty {
            if !enums.iter().any(|x| x.name == e.name) {
                enums.push(e);
            }
        }
    }
    if !enums.is_empty() {
        w.start("TypeDefinitions", &[]);
        for e in &enums {
            w.start(
                "SimpleType",
                &[("name", s(e.name)), ("description", s(e.description))],
            );
            w.start("Enumeration", &[]);
            for (name, value, desc) in e.items {
                w.empty(
                    "Item",
                    &[
                        ("name", s(name)),
                        ("value", value.to_string()),
                        ("description", s(desc)),
                    ],
                );
            }
            w.end("Enumeration");
            w.end("SimpleType");
        }
        w.end("TypeDefinitions");
    }
}

/// LogCategories and DefaultExperiment.
fn log_categories_and_experiment(w: &mut W, info: &ModelInfo) {
    w.start("LogCategories", &[]);
    for (name, desc) in info.log_categories {
        w.empty("Category", &[("name", s(name)), ("description", s(desc))]);
    }
    w.end("LogCategories");

    w.empty(
        "DefaultExperiment",
        &[
            ("startTime", s("0.0")),
            ("stopTime", real(info.default_stop)),
            ("stepSize", real(info.default_step)),
        ],
    );
}

/// ModelVariables: one ScalarVariable per row of the table, with its index as a comment.
fn model_variables<M: Model>(w: &mut W, vars: &[Var<M>]) {
    w.start("ModelVariables", &[]);
    for (i, v) in vars.iter().enumerate() {
        w.0.write_event(Event::Comment(quick_xml::events::BytesText::new(&format!(
            " index {} ",
            i + 1
        ))))
        .expect("write to Vec");
        let mut attrs = vec![
            ("name", s(v.name)),
            ("valueReference", v.vr.to_string()),
            ("description", s(v.description)),
            ("causality", s(v.causality.name())),
            ("variability", s(v.variability.name())),
        ];
        match v.causality {
            Causality::Parameter => attrs.push(("initial", s("exact"))),
            Causality::Output => attrs.push(("initial", s("calculated"))),
            Causality::Input => {}
        }
        w.start("ScalarVariable", &attrs);
        let (elem, mut ta) = match v.ty {
            VarType::Real => ("Real", vec![]),
            VarType::Integer => ("Integer", vec![]),
            VarType::Boolean => ("Boolean", vec![]),
            VarType::Enumeration(e) => ("Enumeration", vec![("declaredType", s(e.name))]),
        };
        if let Some(u) = v.unit {
            ta.push(("unit", s(u)));
        }
        if let Some(d) = v.display_unit {
            ta.push(("displayUnit", s(d)));
        }
        let int_like = matches!(v.ty, VarType::Integer);
        if let Some(lo) = v.min {
            ta.push((
                "min",
                if int_like {
                    format!("{}", lo as i64)
                } else {
                    real(lo)
                },
            ));
        }
        if let Some(hi) = v.max {
            ta.push((
                "max",
                if int_like {
                    format!("{}", hi as i64)
                } else {
                    real(hi)
                },
            ));
        }
        if v.causality != Causality::Output {
            ta.push(("start", start_attr(v)));
        }
        w.empty(elem, &ta);
        w.end("ScalarVariable");
    }
    w.end("ModelVariables");
}

/// ModelStructure: the outputs and the initial unknowns with their dependencies.
fn model_structure<M: Model>(w: &mut W, vars: &[Var<M>]) {
    w.start("ModelStructure", &[]);
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    w.start("Outputs", &[]);
    for i in &outputs {
        w.empty(
            "Unknown",
            &[("index", i.to_string()), ("dependencies", s(""))],
        );
    }
    w.end("Outputs");
    w.start("InitialUnknowns", &[]);
    for i in &outputs {
        let deps: Vec<String> = M::initial_dependencies(vars[i - 1].name)
            .iter()
            .map(|d| {
                let j = vars
                    .iter()
                    .position(|v| v.name == *d)
                    .expect("dependency in the table");
                (j + 1).to_string()
            })
            .collect();
        w.empty(
            "Unknown",
            &[("index", i.to_string()), ("dependencies", deps.join(" "))],
        );
    }
    w.end("InitialUnknowns");
    w.end("ModelStructure");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::controller::Controller;
    use crate::model::plant::PlantModel;
    use std::path::Path;

    fn check_fresh<M: Model>() {
        let name = M::info().model_identifier;
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("modelDescription")
            .join(format!("{name}.xml"));
        let want = model_description::<M>();
        let have = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            have == want,
            "{} is stale: run `cargo run --bin write-model-descriptions` and commit it",
            path.display()
        );
    }

    #[test]
    fn committed_model_descriptions_are_fresh() {
        check_fresh::<Controller>();
        check_fresh::<PlantModel>();
    }

    #[test]
    fn table_is_consistent() {
        fn check<M: Model>() {
            let vars = M::vars();
            for (i, a) in vars.iter().enumerate() {
                assert!(!a.description.is_empty(), "{} has no description", a.name);
                for b in &vars[i + 1..] {
                    assert_ne!(a.name, b.name);
                    assert_ne!(
                        a.vr, b.vr,
                        "{} and {} share a value reference",
                        a.name, b.name
                    );
                }
                if a.causality != Causality::Output {
                    assert!(a.set.is_some(), "{} cannot be set", a.name);
                    let s = M::start_value(a);
                    a.check_value(s)
                        .unwrap_or_else(|e| panic!("start of {}: {e}", a.name));
                }
                if let Some(u) = a.unit {
                    assert!(UNITS.iter().any(|d| d.name == u), "unit {u} undeclared");
                }
            }
        }
        check::<Controller>();
        check::<PlantModel>();
    }

    #[test]
    fn spec_interface_names_exist() {
        let names: Vec<&str> = crate::model::controller::VARS
            .iter()
            .map(|v| v.name)
            .collect();
        for n in [
            "i_a",
            "i_b",
            "i_c",
            "u_dc",
            "speed_ref",
            "enable",
            "u_a",
            "u_b",
            "u_c",
            "u_alpha",
            "u_beta",
            "duty_a",
            "duty_b",
            "duty_c",
            "theta_est",
            "omega_est",
            "speed_est",
            "e_alpha_est",
            "e_beta_est",
            "i_d",
            "i_q",
            "i_d_ref",
            "i_q_ref",
            "observer_locked",
            "startup_phase",
            "motor.R_s",
            "motor.L_s",
            "motor.psi_f",
            "motor.pole_pairs",
            "observer.kind",
            "observer.k",
            "observer.m",
            "observer.chi",
            "observer.gamma",
            "observer.Delta",
            "pll.lambda0",
            "pll.omega_crit",
            "pll.shaping",
            "current_ctrl.kp",
            "current_ctrl.ki",
            "speed_ctrl.kp",
            "speed_ctrl.ki",
            "speed_ctrl.i_max",
            "current_ctrl.emf_feedforward",
            "control.Ts",
            "startup.mode",
        ] {
            assert!(names.contains(&n), "interface variable {n} missing");
        }
        let plant: Vec<&str> = crate::model::plant::VARS.iter().map(|v| v.name).collect();
        for n in [
            "u_a",
            "u_b",
            "u_c",
            "load_torque",
            "i_a",
            "i_b",
            "i_c",
            "theta_e",
            "omega_m",
            "torque",
            "R_s",
            "L_s",
            "psi_f",
            "pole_pairs",
            "J",
            "B",
            "theta0",
            "omega0",
        ] {
            assert!(plant.contains(&n), "interface variable {n} missing");
        }
    }

    #[test]
    fn guid_changes_with_the_table() {
        let g = Controller::guid();
        assert_eq!(g.len(), 38);
        assert_ne!(g, PlantModel::guid());
        assert!(model_description::<Controller>().contains(&g));
    }
}
