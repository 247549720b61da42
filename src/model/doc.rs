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
IEEE Access 9 (2021), with the corrections described in the last section of this page,
<a href='#paper'>The paper, as this project implements it</a>. Observer (IFSMO, FSMO or SMO+LPF, <code>observer.kind</code>), normalised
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
digital controller; with h &gt; T_s the inputs are held over several samples (allowed, worse); when h
is not a multiple of T_s the outputs describe the first sample instant at or after t+h. The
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
<p>A PMSM with mechanics, in the &alpha;-&beta; frame (amplitude-invariant Clarke, &alpha; on
phase a), the reference plant of the ifsmo-fmu project. Surface-mounted (L_d = L_q = L_s, the default):
L_s di/dt = &minus;R_s i + u &minus; e, e = &psi;_f &omega;_e [&minus;sin &theta;_e, cos &theta;_e],
d&theta;_e/dt = p &omega;_m, J d&omega;_m/dt = T_e &minus; T_L &minus; B &omega;_m. Interior magnets (L_d and L_q
given, &gt; 0, they win over L_s), in the rotor frame: u_d = R_s i_d + L_d di_d/dt &minus; &omega;_e L_q i_q,
u_q = R_s i_q + L_q di_q/dt + &omega;_e L_d i_d + &omega;_e &psi;_f,
T_e = 1.5 p (&psi;_f i_q + (L_d &minus; L_q) i_d i_q).</p>
<h2>Timing</h2>
<p>Inputs are held over a communication step (zero-order hold). Each step is split into the fewest equal
sub-steps no longer than <code>integration_step</code> and integrated by <code>integration_method</code>:
exponential (the default: exact electrical solution at the predicted mean speed of the sub-step) or
rk4 (classical fourth-order Runge&ndash;Kutta). With <code>inverter.model = switched</code> the duty
cycles drive a centre-aligned carrier of period 1/<code>inverter.f_pwm</code>; step with h equal to
that period. Outputs are states (no feed-through) and describe t+h after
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
    h.push_str("</ul>\n");
    h.push_str(&appendix(info.model_identifier));
    h.push_str("</body></html>\n");
    h
}

/// The project's account of the paper (docs/paper.md), which the controller's page carries so
/// that the FMU alone explains its equations and every deviation from the printed paper.
pub const PAPER_MD: &str = include_str!("../../docs/paper.md");

/// Model-specific sections (HTML) after the tables.
pub fn appendix(model_identifier: &str) -> String {
    match model_identifier {
        "IfsmoController" => format!("<div id=\"paper\">\n{}</div>\n", markdown(PAPER_MD, 1)),
        _ => String::new(),
    }
}

/// Inline Markdown: `code` and **bold**, everything else escaped.
fn inline(s: &str) -> String {
    let mut out = String::new();
    for (i, part) in s.split('`').enumerate() {
        if i % 2 == 1 {
            out.push_str(&format!("<code>{}</code>", esc(part)));
        } else {
            let pieces: Vec<&str> = part.split("**").collect();
            let paired = pieces.len() % 2 == 1;
            for (j, p) in pieces.iter().enumerate() {
                if j > 0 {
                    out.push_str(match (paired, j % 2) {
                        (false, _) => "**",
                        (true, 1) => "<b>",
                        _ => "</b>",
                    });
                }
                out.push_str(&esc(p));
            }
        }
    }
    out
}

/// One block of the Markdown subset `markdown` understands.
enum Block {
    None,
    Para(String),
    List(Vec<String>),
    Table(Vec<Vec<String>>),
    Code(Vec<String>),
}

fn flush(b: &mut Block, out: &mut String) {
    match std::mem::replace(b, Block::None) {
        Block::None => {}
        Block::Para(t) => out.push_str(&format!("<p>{}</p>\n", inline(&t))),
        Block::List(items) => {
            out.push_str("<ul>\n");
            for i in items {
                out.push_str(&format!("<li>{}</li>\n", inline(&i)));
            }
            out.push_str("</ul>\n");
        }
        Block::Table(rows) => {
            out.push_str("<table>\n");
            for (k, r) in rows.iter().enumerate() {
                let tag = if k == 0 { "th" } else { "td" };
                out.push_str("<tr>");
                for c in r {
                    out.push_str(&format!("<{tag}>{}</{tag}>", inline(c)));
                }
                out.push_str("</tr>\n");
            }
            out.push_str("</table>\n");
        }
        Block::Code(lines) => out.push_str(&format!("<pre>{}</pre>\n", esc(&lines.join("\n")))),
    }
}

/// The cells of a table row `| a | b \| c |` (`\|` is a literal bar).
fn cells(line: &str) -> Vec<String> {
    let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
    let mut cells = vec![String::new()];
    let mut chars = inner.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek() == Some(&'|') => {
                chars.next();
                cells.last_mut().expect("one cell").push('|');
            }
            '|' => cells.push(String::new()),
            _ => cells.last_mut().expect("one cell").push(c),
        }
    }
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

/// HTML of the Markdown subset the project's docs/paper.md is written in: headings (shifted down
/// by `shift` levels; a heading "§n …" gets the anchor `paper-n`), paragraphs, `- ` lists with
/// indented continuation lines, tables, code blocks indented by four spaces, `code` and **bold**.
pub fn markdown(md: &str, shift: usize) -> String {
    let mut out = String::new();
    let mut b = Block::None;
    for line in md.lines() {
        let t = line.trim_end();
        if t.is_empty() {
            flush(&mut b, &mut out);
            continue;
        }
        if let Block::Code(lines) = &mut b {
            if let Some(code) = t.strip_prefix("    ") {
                lines.push(code.to_string());
                continue;
            }
        }
        if let Block::List(items) = &mut b {
            if let Some(more) = t.strip_prefix("  ") {
                let last = items.last_mut().expect("a list has an item");
                last.push(' ');
                last.push_str(more.trim_start());
                continue;
            }
        }
        if let Block::Para(p) = &mut b {
            if !t.starts_with('#') && !t.starts_with('|') && !t.starts_with("- ") {
                p.push(' ');
                p.push_str(t.trim_start());
                continue;
            }
        }
        if t.starts_with('#') {
            flush(&mut b, &mut out);
            let level = t.chars().take_while(|&c| c == '#').count();
            let text = t[level..].trim();
            let n = (level + shift).min(6);
            let id = text
                .strip_prefix('§')
                .and_then(|r| r.split(' ').next())
                .map_or(String::new(), |k| format!(" id=\"paper-{k}\""));
            out.push_str(&format!("<h{n}{id}>{}</h{n}>\n", inline(text)));
        } else if t.starts_with('|') {
            let row = cells(t);
            let separator = row
                .iter()
                .all(|c| !c.is_empty() && c.chars().all(|x| matches!(x, '-' | ':')));
            if !matches!(b, Block::Table(_)) {
                flush(&mut b, &mut out);
                b = Block::Table(Vec::new());
            }
            if let (Block::Table(rows), false) = (&mut b, separator) {
                rows.push(row);
            }
        } else if let Some(item) = t.strip_prefix("- ") {
            if !matches!(b, Block::List(_)) {
                flush(&mut b, &mut out);
                b = Block::List(Vec::new());
            }
            if let Block::List(items) = &mut b {
                items.push(item.to_string());
            }
        } else if let (Some(code), Block::None) = (t.strip_prefix("    "), &b) {
            b = Block::Code(vec![code.to_string()]);
        } else {
            flush(&mut b, &mut out);
            b = Block::Para(t.trim_start().to_string());
        }
    }
    flush(&mut b, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_subset_renders_every_block() {
        let md = "# T\n\n## §7 PLL\n\nA `x<y` and **b**\nmore.\n\n- one\n  two\n- three\n\n\
                  | a | b \\| c |\n|---|---|\n| 1 | 2 |\n\n    code & <x>\n    more\n";
        let h = markdown(md, 1);
        assert!(h.contains("<h2>T</h2>"), "{h}");
        assert!(h.contains("<h3 id=\"paper-7\">§7 PLL</h3>"), "{h}");
        assert!(
            h.contains("<p>A <code>x&lt;y</code> and <b>b</b> more.</p>"),
            "{h}"
        );
        assert!(
            h.contains("<ul>\n<li>one two</li>\n<li>three</li>\n</ul>"),
            "{h}"
        );
        assert!(
            h.contains("<tr><th>a</th><th>b | c</th></tr>\n<tr><td>1</td><td>2</td></tr>"),
            "{h}"
        );
        assert!(h.contains("<pre>code &amp; &lt;x&gt;\nmore</pre>"), "{h}");
    }

    #[test]
    fn the_controller_page_carries_the_paper_account() {
        let h = index_html::<super::super::controller::Controller>();
        for k in 1..=17 {
            assert!(
                h.contains(&format!("id=\"paper-{k}\"")),
                "section §{k} missing"
            );
        }
        for tag in ["table", "ul", "pre", "p", "b", "code"] {
            let open =
                h.matches(&format!("<{tag}>")).count() + h.matches(&format!("<{tag} ")).count();
            let close = h.matches(&format!("</{tag}>")).count();
            assert_eq!(open, close, "<{tag}> not balanced");
        }
        assert!(
            !h.contains("**") && !h.contains("```"),
            "unrendered Markdown"
        );
    }
}
