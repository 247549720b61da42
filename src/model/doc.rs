//! documentation/index.html of an FMU, written from the same variable table.

use super::var::Causality;
use super::Model;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Model-specific prose (HTML) that precedes the tables.
pub fn intro(model_identifier: &str) -> &'static str {
    match model_identifier {
        "IfsmoController" => {
            r#"
<p>A sensorless field-oriented controller for a surface-mounted PMSM, after Xu, Qu, Zhao, Zhang, Du,
"An Improved Full-Order Sliding-Mode Observer for Rotor Position and Speed Estimation of SPMSM",
IEEE Access 9 (2021), with the corrections listed in the project's <code>SPEC.md</code> and
<code>docs/</code>. Observer (IFSMO, FSMO or SMO+LPF, <code>observer.kind</code>), normalised
gain-scheduled PLL, PI current control in the estimated d-q frame with i_d* = 0, PI speed control,
voltage limit u_dc/&radic;3 and centred SVPWM duty cycles.</p>
<h2>Conventions</h2>
<ul>
<li>Clarke amplitude-invariant, &alpha; on phase a; electrical angle &theta;_e of the magnet (d) axis from &alpha;.</li>
<li>Back-EMF e = &psi;_f &omega;_e [&minus;sin &theta;_e, cos &theta;_e]; stator L di/dt = &minus;R i + u &minus; e.</li>
<li>Park: i_d = cos &theta;&#770; i_&alpha; + sin &theta;&#770; i_&beta;, i_q = &minus;sin &theta;&#770; i_&alpha; + cos &theta;&#770; i_&beta;.</li>
<li>SI units at the interface (rad/s, rad, A, V); rpm and deg are display units only.</li>
</ul>
<h2>Timing</h2>
<p>Samples at t_k = t_start + k&middot;T_s (<code>control.Ts</code>), counted with an integer.
<code>fmi2DoStep(t, h)</code> processes every sample instant in [t, t+h): each reads the inputs as set
before the call, runs observer, PLL and controllers over one T_s and updates the outputs. Outputs after
the step describe t+h: the estimates for t+h and the voltage command for the interval that starts at
t+h, i.e. a one-sample computation delay as in a real drive. With h = T_s the FMU behaves as the
digital controller; with h &gt; T_s the inputs are held over several samples (allowed, worse). The
communication point must equal the FMU's time (tolerance 10<sup>&minus;4</sup> T_s), h &gt; 0, and no
step may pass a defined stop time. No output depends directly on an input (no feed-through).</p>
<h2>Use with a plant</h2>
<p>Connect the plant's phase currents to <code>i_a, i_b, i_c</code> and the controller's
<code>u_a, u_b, u_c</code> (star-point referenced phase voltages) to the plant's voltage inputs, or use
<code>duty_a..c</code> with a switching inverter model. <code>speed_ref</code> is the mechanical speed
in rad/s. Step both units with h = T_s. The project's <code>SpmsmPlant.fmu</code> follows these
conventions. Any plant that does (&alpha; on phase a, angle of the d axis, amplitude-invariant) works.</p>
<h2>Errors</h2>
<p>Every refused call returns fmi2Error and logs a message naming the variable, the value and the
limit; the instance is left as it was. NaN or infinite inputs and parameters are refused when set.
Parameters are validated as a set at <code>fmi2ExitInitializationMode</code> and whenever tunable
parameters change after it.</p>
"#
        }
        _ => {
            r#"
<p>A surface-mounted PMSM with mechanics, in the &alpha;-&beta; frame (amplitude-invariant Clarke, &alpha; on
phase a), the reference plant of the ifsmo-fmu project. L_s di/dt = &minus;R_s i + u &minus; e,
e = &psi;_f &omega;_e [&minus;sin &theta;_e, cos &theta;_e], d&theta;_e/dt = p &omega;_m,
J d&omega;_m/dt = 1.5 p &psi;_f i_q &minus; T_L &minus; B &omega;_m.</p>
<h2>Timing</h2>
<p>Inputs are held over a communication step (zero-order hold). Each step is split into the fewest equal
sub-steps no longer than <code>integration_step</code> and integrated with the classical 4th-order
Runge&ndash;Kutta method. Outputs are states (no feed-through) and describe t+h after
<code>fmi2DoStep(t, h)</code>. A step whose result is not finite is refused with fmi2Discard and
Terminated = true.</p>
"#
        }
    }
}

/// The complete documentation page of model `M`.
pub fn index_html<M: Model>() -> String {
    let info = M::info();
    let mut h = String::new();
    h.push_str(&format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{0}</title>\n\
         <style>body{{font-family:sans-serif;max-width:70em;margin:auto}}table{{border-collapse:collapse}}\
         td,th{{border:1px solid #ccc;padding:2px 6px;font-size:90%}}code{{background:#f4f4f4}}</style>\n\
         </head><body>\n<h1>{0}.fmu</h1>\n<p>{1}</p>\n<p>FMI 2.0 Co-Simulation, GUID <code>{2}</code>, version {3}.</p>\n",
        info.model_identifier,
        esc(info.description),
        M::guid(),
        env!("CARGO_PKG_VERSION")
    ));
    h.push_str(intro(info.model_identifier));
    for (title, causality) in [
        ("Inputs", Causality::Input),
        ("Outputs", Causality::Output),
        ("Parameters", Causality::Parameter),
    ] {
        h.push_str(&format!(
            "<h2>{title}</h2>\n<table><tr><th>name</th><th>vr</th><th>type</th><th>variability</th>\
             <th>unit</th><th>start</th><th>min</th><th>max</th><th>description</th></tr>\n"
        ));
        for v in M::vars().iter().filter(|v| v.causality == causality) {
            let ty = v.ty.describe();
            let unit = match (v.unit, v.display_unit) {
                (Some(u), Some(d)) => format!("{u} (display {d})"),
                (Some(u), None) => u.to_string(),
                _ => String::new(),
            };
            let start = if causality == Causality::Output {
                String::new()
            } else {
                format!("{}", M::start_value(v))
            };
            let f = |x: Option<f64>| x.map_or(String::new(), |x| format!("{x}"));
            h.push_str(&format!(
                "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
                 <td>{}</td><td>{}</td><td>{}</td></tr>\n",
                v.name,
                v.vr,
                esc(&ty),
                v.variability.name(),
                esc(&unit),
                start,
                f(v.min),
                f(v.max),
                esc(v.description)
            ));
        }
        h.push_str("</table>\n");
    }
    h.push_str("<h2>Log categories</h2>\n<ul>\n");
    for (n, d) in info.log_categories {
        h.push_str(&format!("<li><code>{n}</code>: {}</li>\n", esc(d)));
    }
    h.push_str("</ul>\n</body></html>\n");
    h
}
