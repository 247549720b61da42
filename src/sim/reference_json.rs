//! The scenarios as JSON behind `cargo run --release --bin reference`, one object per line,
//! for other masters (the FMPy reproduction in `packaging/reproduce.py`): the definition
//! (duration, u_dc, events, the controller and plant parameters that differ from the FMUs'
//! defaults, by FMU variable name) and the in-process metrics of the same run.

use crate::model::{controller::Controller, plant::PlantModel, Causality, Model};
use crate::numeric::ObserverKind;
use crate::sim::{Event, Metrics, Scenario};
use std::fmt::Write;

/// Parameters of `m` that differ from the model's defaults, as a JSON object.
pub fn param_diff<M: Model>(m: &M) -> String {
    let d = M::default();
    let mut s = String::from("{");
    for v in M::vars()
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        let (a, b) = ((v.get)(m), (v.get)(&d));
        if a.to_bits() != b.to_bits() {
            if s.len() > 1 {
                s.push(',');
            }
            write!(s, "\"{}\":{a:?}", v.name).unwrap();
        }
    }
    s.push('}');
    s
}

fn num(x: Option<f64>) -> String {
    x.map_or("null".into(), |v| format!("{v:?}"))
}

/// The scenario `sc` run with `kind` as one JSON object: its definition (duration, u_dc, T_s,
/// events, the controller and plant parameters that differ from the FMUs' defaults) and, if
/// given, its in-process metrics.
pub fn json(sc: &Scenario, kind: ObserverKind, metrics: Option<&Metrics>) -> String {
    let ctrl = Controller {
        params: sc.drive,
        ..Default::default()
    };
    let plant = PlantModel {
        params: sc.plant,
        ..Default::default()
    };
    let mut s = String::new();
    write!(
        s,
        "{{\"name\":\"{}\",\"title\":\"{}\",\"observer\":\"{}\",\"duration\":{:?},\"u_dc\":{:?},\"T_s\":{:?},\"events\":[",
        sc.name,
        sc.title,
        match kind {
            ObserverKind::Ifsmo => "IFSMO",
            ObserverKind::Fsmo => "FSMO",
            ObserverKind::SmoLpf => "SMO_LPF",
        },
        sc.duration,
        sc.u_dc,
        sc.drive.control.t_s
    )
    .unwrap();
    for (i, (t, e)) in sc.events.iter().enumerate() {
        let (kind, v) = match e {
            Event::Speed(v) => ("speed", v),
            Event::Load(v) => ("load", v),
        };
        write!(
            s,
            "{}[{t:?},\"{kind}\",{v:?}]",
            if i > 0 { "," } else { "" }
        )
        .unwrap();
    }
    write!(
        s,
        "],\"controller\":{},\"plant\":{}",
        param_diff(&ctrl),
        param_diff(&plant)
    )
    .unwrap();
    if let Some(m) = metrics {
        s.push_str(",\"segments\":[");
        for (i, g) in m.segments.iter().enumerate() {
            write!(
                s,
                "{}{{\"t_start\":{:?},\"n_ref\":{:?},\"convergence\":{},\"fluctuation\":{:?},\"max_speed_err_transient\":{:?},\"max_speed_err_steady\":{:?},\"angle_err_mean\":{:?},\"angle_err_max\":{:?},\"steady_offset\":{:?},\"max_drop\":{:?},\"overshoot\":{:?},\"locked_fraction\":{:?}}}",
                if i > 0 { "," } else { "" },
                g.t_start,
                g.n_ref,
                num(g.convergence),
                g.fluctuation,
                g.max_speed_err_transient,
                g.max_speed_err_steady,
                g.angle_err_mean,
                g.angle_err_max,
                g.steady_offset,
                g.max_drop,
                g.overshoot,
                g.locked_fraction
            )
            .unwrap();
        }
        write!(s, "],\"i_peak\":{:?},\"finite\":{}", m.i_peak, m.finite).unwrap();
    }
    s.push('}');
    s
}
