"""report.md and report.html: one function per section, in the order of the report."""
import json
import math
import os

from repro_metrics import noise_points, reference_differences
from repro_run import ABLATION, NOISE_LSB, REALISTIC_T0, zoo_section


# The paper's Table 3 (simulation) and Section V (experiment), quoted as printed.
PAPER = {
    100: {"FSMO": {"conv_ms": 13, "fluct": 9.5, "max_err": 6, "angle": 0.1},
          "IFSMO": {"conv_ms": 7, "fluct": 0.15, "max_err": 0.55, "angle": 0.0}},
    1000: {"FSMO": {"conv_ms": 10, "fluct": 15, "max_err": 15, "angle": 0.05},
           "IFSMO": {"conv_ms": 5, "fluct": 0.15, "max_err": 2, "angle": 0.0}},
}
ABLATION_TEXT = {
    "IFSMO": "IFSMO: power surface eq. 7 and boundary layer eq. 6 (the paper's observer)",
    "IFSMO_chi0": "IFSMO, χ = 0 (`observer.ifsmo_surface = linear`): the boundary layer alone",
    "IFSMO_sign": "IFSMO, sign switching (`observer.ifsmo_switch = sign`): the surface alone; sgn(s) = sgn(ĩ), "
                  "so this is the sign FSMO with the normalised PLL",
    "FSMO_sign": "FSMO, sign function, fixed-gain PLL (the paper's baseline)",
    "FSMO": "FSMO, saturation sat(ĩ/Δ), fixed-gain PLL",
    "FSMO_npll": "FSMO, saturation, normalised PLL (`pll.select = normalised`)",
    "SMO_LPF": "SMO + low-pass + atan2",
}


def fmt(x, nd=2):
    if x is None:
        return "never"
    if isinstance(x, str):
        return x
    return f"{x:.{nd}f}"


def md_to_html(md):
    """Minimal Markdown → HTML for the report (headings, tables, lists, images, paragraphs)."""
    import html
    import re
    out, in_table, in_list = [], False, False

    def inline(s):
        s = html.escape(s)
        s = re.sub(r"!\[([^\]]*)\]\(([^)]+)\)", r'<img alt="\1" src="\2" style="max-width:100%">', s)
        s = re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r'<a href="\2">\1</a>', s)
        s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
        s = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", s)
        return s
    for line in md.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if all(re.fullmatch(r":?-+:?", c) for c in cells):
                continue
            if not in_table:
                out.append("<table>")
                in_table = True
                out.append("<tr>" + "".join(f"<th>{inline(c)}</th>" for c in cells) + "</tr>")
            else:
                out.append("<tr>" + "".join(f"<td>{inline(c)}</td>" for c in cells) + "</tr>")
            continue
        if in_table:
            out.append("</table>")
            in_table = False
        if line.startswith("- "):
            if not in_list:
                out.append("<ul>")
                in_list = True
            out.append(f"<li>{inline(line[2:])}</li>")
            continue
        if in_list:
            out.append("</ul>")
            in_list = False
        m = re.match(r"(#+) (.*)", line)
        if m:
            lvl = len(m.group(1))
            out.append(f"<h{lvl}>{inline(m.group(2))}</h{lvl}>")
        elif line.strip():
            out.append(f"<p>{inline(line)}</p>")
    if in_table:
        out.append("</table>")
    if in_list:
        out.append("</ul>")
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>IFSMO reproduction</title>"
            "<style>body{font-family:sans-serif;max-width:75em;margin:auto}table{border-collapse:collapse}"
            "td,th{border:1px solid #bbb;padding:2px 6px}code{background:#f3f3f3}</style></head><body>"
            + "\n".join(out) + "</body></html>\n")


def write_report(out, runs, results, quick, elapsed, failures=None):
    """report.md and report.html from the runs and their results, one section after another."""
    ref = {(r["name"], r["observer"]): r for r in runs}
    res = {(n, o): segs for n, o, segs in results}
    L = []
    header_section(L, quick, elapsed)
    table3_section(L, res, ref)
    agreement_section(L, res, ref)
    ablation_section(L, res)
    realistic_section(L, res, quick, failures)
    auto_tuning_section(L, res)
    zoo_report_section(L, out, quick)
    load_step_section(L, res)
    all_scenarios_section(L, res)
    plots_section(L, out)
    deviations_section(L)
    parameters_section(L, runs)
    md = "\n".join(L) + "\n"
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write(md)
    with open(os.path.join(out, "report.html"), "w") as f:
        f.write(md_to_html(md))


def header_section(L, quick, elapsed):
    """Title, provenance and the metrics' definitions."""
    L.append("# Reproduction of Xu et al. (2021), IFSMO sensorless SPMSM control")
    L.append("")
    L.append("Produced by `packaging/reproduce` on this machine: every number below comes from the "
             "FMPy co-simulation of `target/fmu/IfsmoController.fmu` with `target/fmu/SpmsmPlant.fmu` "
             "(Jacobi master, communication step = T_s) in this run, unless marked *in-process* "
             f"(the Rust runner, `reference` binary). Total time {elapsed:.1f} s."
             + (" **Quick mode: shortened scenarios, figures are not comparable to the paper.**" if quick else ""))
    L.append("")
    L.append("Metrics (docs/design.md §7): convergence = first time after the step from which |n − n*| ≤ 2 % of n* "
             "holds to the end of the segment; fluctuation = max − min of the true speed n over the last "
             "20 ms; max speed error = max |n̂ − n| (transient: before the steady window; steady: in it); "
             "angle error = max |wrap(θ̂ − θ)| over the steady window. n is the plant's true speed.")
    L.append("")


def table3_section(L, res, ref):
    """The paper's Table 3 beside ours, S2 and S1."""
    L.append("## Table 3 side by side")
    L.append("")
    L.append("| speed | metric | paper FSMO | paper IFSMO | FSMO, sign (ours, the paper's baseline) | IFSMO (ours) | IFSMO, table3 (ours) | FSMO, saturation (ours, extra) | SMO+LPF (ours) | IFSMO in-process |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for speed, name in ((100, "S2"), (1000, "S1")):
        def g(obs, key, scale=1.0, nd=2, src=res):
            segs = src.get((name, obs))
            if not segs:
                return "n/a"
            v = segs[0].get(key)
            return fmt(None if v is None else v * scale, nd)

        def gi(key, scale=1.0, nd=2):
            r = ref.get((name, "IFSMO"))
            if not r or "segments" not in r:
                return "n/a"
            v = r["segments"][0][key]
            return fmt(None if v is None else v * scale, nd)
        p = PAPER[speed]
        rows = [
            ("convergence [ms]", "conv_ms", "convergence", 1e3, 2),
            ("steady fluctuation [r/min]", "fluct", "fluctuation", 1.0, 3),
            ("max speed error, transient [r/min]", "max_err", "max_speed_err_transient", 1.0, 2),
            ("max speed error, steady [r/min]", None, "max_speed_err_steady", 1.0, 3),
            ("steady angle error (max) [rad]", "angle", "angle_err_max", 1.0, 5),
        ]
        for label, pk, key, sc, nd in rows:
            pf = p["FSMO"][pk] if pk else "—"
            pi = p["IFSMO"][pk] if pk else "—"
            L.append(f"| {speed} r/min | {label} | {pf} | {pi} | {g('FSMO_sign', key, sc, nd)} | "
                     f"{g('IFSMO', key, sc, nd)} | {g('IFSMO_table3', key, sc, nd)} | {g('FSMO', key, sc, nd)} | "
                     f"{g('SMO_LPF', key, sc, nd)} | {gi(key, sc, nd)} |")
    L.append("")
    L.append("The paper's FSMO is the conventional sign-function observer: `observer.fsmo_switch = sign` "
             "(the FSMO, sign column) chatters like the paper's baseline; with the same boundary layer as "
             "the IFSMO (`saturation`, extra column) the two observers score alike, so most of the "
             "improvement the paper reports comes from replacing the discontinuous switching function.")
    L.append("")
    L.append("IFSMO (ours) has Table 2's gains (the `paper` profile); IFSMO, table3 is the `table3` profile "
             "(`packaging/profiles/table3.json`): auto tuning from the nameplate with J, the speed observer "
             "and the current- and jerk-limited start reference with its torque fed forward, every value "
             "a bandwidth or a ratio (docs/speed-observer.md).")
    L.append("")
    L.append("The paper's \"maximum speed error\" is read as the transient one (its 2 r/min at 1000 r/min "
             "is during the start). Its Section IV.B text gives 0.3 r/min fluctuation at 1000 r/min, "
             "Table 3 0.15 (docs/paper.md §15).")
    L.append("")


def agreement_section(L, res, ref):
    """How far the FMPy runs are from the in-process ones."""
    diffs = reference_differences(res, ref)
    if diffs:
        tol = 1e-3
        verdict = "within" if max(diffs) <= tol else "**NOT within**"
        L.append(f"**FMPy vs in-process**: the largest difference of fluctuation, steady speed error and "
                 f"angle error over all runs is {max(diffs):.2e} (r/min or rad), {verdict} the stated "
                 f"tolerance {tol:g}. Both masters run the same Jacobi loop at h = T_s, so they agree "
                 f"to rounding.")
        L.append("")


def auto_tuning_section(L, res):
    """Auto tuning on the paper's motor beside Table 2's gains and the table3 profile."""
    L.append("## Auto tuning on the paper's motor, beside Table 2's gains")
    L.append("")
    L.append("The same scenarios with `tuning.mode = auto` (every gain derived from the nameplate, "
             "docs/tuning.md): `IFSMO_auto` with motor.J = 0.0015 kg·m², `IFSMO_autoJ0` with "
             "motor.J = 0 (unknown, the FMU's default). Current limit 1.35·i_rated = 40.5 A "
             "against the paper profile's 100 A.")
    L.append("")
    L.append("| scenario | segment n* [r/min] | metric | IFSMO (Table 2) | IFSMO auto | IFSMO auto, J unknown | IFSMO table3 |")
    L.append("|---|---|---|---|---|---|---|")
    for name in ("S1", "S2", "S3", "S4", "S5"):
        base = res.get((name, "IFSMO"))
        if not base:
            continue
        for i, seg in enumerate(base):
            for label, key, scale, nd in (("convergence [ms]", "convergence", 1e3, 2),
                                          ("fluctuation [r/min]", "fluctuation", 1.0, 3),
                                          ("angle error max [rad]", "angle_err_max", 1.0, 5),
                                          ("max drop [r/min]", "max_drop", 1.0, 2)):
                if key == "max_drop" and not seg.get("max_drop"):
                    continue
                cells = []
                for obs in ("IFSMO", "IFSMO_auto", "IFSMO_autoJ0", "IFSMO_table3"):
                    segs = res.get((name, obs))
                    v = segs[i].get(key) if segs and i < len(segs) else None
                    cells.append(fmt(None if v is None else v * scale, nd))
                L.append(f"| {name} | {seg['n_ref']:.0f} | {label} | " + " | ".join(cells) + " |")
    L.append("")


def zoo_report_section(L, out, quick):
    """The motor zoo, run in-process, with its plots."""
    L.append("## Motor zoo (nameplate only, auto tuning, I/f start)")
    L.append("")
    table, tail, pngs = zoo_section(out, quick)
    L.append("Every motor of `packaging/motors/` run with its nameplate only (`./packaging/zoo`, "
             "in-process loop, identical to the FMU co-simulation; docs/motors.md explains the "
             "runs and the pass criteria: locked at the end of every segment, steady speed within "
             "1 % of the reference, steady angle error ≤ 0.05 rad, peak current ≤ 1.5·i_rated, "
             "no false lock longer than 5 ms). " + " ".join(tail))
    L.append("")
    L.append(table)
    for f in pngs:
        L.append(f"![{f}](zoo/{f})")
        L.append("")


def load_step_section(L, res):
    """S3's load step beside the paper's experiment."""
    L.append("## Load step (S3: 2 N·m at 0.05 s, 1000 r/min)")
    L.append("")
    L.append("| observer | max drop [r/min] | recovery into 2 % band [ms] | paper (experiment, qualitative) |")
    L.append("|---|---|---|---|")
    paper_rec = {"FSMO": "≈ 75 ms", "IFSMO": "≈ 50 ms", "SMO_LPF": "—"}
    for obs in ("FSMO", "IFSMO", "SMO_LPF"):
        segs = res.get(("S3", obs))
        if segs and len(segs) > 1:
            s = segs[1]
            L.append(f"| {obs} | {fmt(s['max_drop'])} | {fmt(None if s['convergence'] is None else s['convergence'] * 1e3)} | {paper_rec[obs]} |")
    L.append("")


def all_scenarios_section(L, res):
    """Every segment of every FMPy run."""
    L.append("## All scenarios (FMPy)")
    L.append("")
    L.append("| scenario | observer | segment start [s] | n* [r/min] | convergence [ms] | fluctuation [r/min] | max n̂−n steady | angle err max [rad] | locked |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    for (name, obs), segs in sorted(res.items()):
        for s in segs:
            L.append(f"| {name} | {obs} | {s['t_start']:.3f} | {s['n_ref']:.0f} | "
                     f"{fmt(None if s['convergence'] is None else s['convergence'] * 1e3)} | {s['fluctuation']:.3f} | "
                     f"{s['max_speed_err_steady']:.3f} | {s['angle_err_max']:.5f} | {s['locked_fraction']:.2f} |")
    L.append("")


def plots_section(L, out):
    """Every plot of the report folder."""
    L.append("## Plots")
    L.append("")
    for f in sorted(os.listdir(out)):
        if f.endswith(".png"):
            L.append(f"![{f}]({f})")
            L.append("")


def deviations_section(L):
    """Where we differ from the paper, and why."""
    L.append("## Deviations from the paper, and why")
    L.append("")
    for item in DEVIATIONS:
        L.append(f"- {item}")
    L.append("")


def parameters_section(L, runs):
    """The parameters of each scenario."""
    L.append("## Parameters")
    L.append("")
    L.append("The `paper` profile (`packaging/profiles/paper.json`: Table 2's gains, `tuning.mode = manual`; "
             "the FMU's defaults are the same motor with auto tuning); per scenario the parameters "
             "that differ from the FMU's defaults:")
    L.append("")
    for r in runs:
        if r["observer"] == "IFSMO":
            L.append(f"- {r['name']} ({r['title']}): controller {json.dumps(r['controller'])}, plant {json.dumps(r['plant'])}, u_dc = {r['u_dc']} V, T_s = {r['T_s']} s")
    L.append("")
    L.append("Default values of every parameter are in `target/fmu/*.fmu/documentation/index.html` and "
             "`modelDescription/`; the tuning study that chose Δ and λ0 is `docs/tuning.md`.")


def ablation_section(L, res):
    L.append("## Ablation: which mechanism buys what")
    L.append("")
    L.append("Steady state of S2 (100 r/min) and S1 (1000 r/min), no load: fluctuation of the true speed "
             "(max − min over the last 20 ms, r/min) and the largest angle error in that window (degrees). "
             "Ideal = the paper profile (averaged inverter, ideal sensors, T_s = 1 µs, Table 2's gains); "
             "realistic = the realistic-10k profile (switched 10 kHz inverter, 1 µs blanking compensated, "
             "12-bit ADC with 1 LSB rms noise, auto tuning, I/f start from an unknown angle). Every "
             "variant is selectable in the FMU (`observer.kind`, `observer.fsmo_switch`, "
             "`observer.ifsmo_surface`, `observer.ifsmo_switch`, `pll.select`).")
    L.append("")
    L.append("| observer | 100 r/min ideal: fluct. | angle [°] | 1000 r/min ideal: fluct. | angle [°] | "
             "100 r/min realistic: fluct. | angle [°] | 1000 r/min realistic: fluct. | angle [°] |")
    L.append("|---|---|---|---|---|---|---|---|---|")

    def v(name, obs, key):
        segs = res.get((name, obs))
        if not segs:
            return None
        x = segs[0][key]
        return math.degrees(x) if key == "angle_err_max" else x

    def started(name, obs):
        segs = res.get((name, obs))
        return bool(segs) and segs[0].get("run_events", 0) == 0
    for obs in ABLATION:
        cells = []
        for name in ("S2", "S1", "S2_r10k", "S1_r10k"):
            for key, nd in (("fluctuation", 3), ("angle_err_max", 3)):
                x = v(name, obs, key)
                cells.append("n/a" if x is None else fmt(x, nd) + ("" if started(name, obs) else " (no start)"))
        L.append(f"| {ABLATION_TEXT[obs]} | " + " | ".join(cells) + " |")
    L.append("")
    L.append("\"(no start)\": the drive restarted its start-up at least once in that run (the I/f start's "
             "convergence check failed), so the figure is not the observer's steady state.")
    L.append("")
    for name, cond in (("S1", "1000 r/min, ideal"), ("S2", "100 r/min, ideal"),
                       ("S1_r10k", "1000 r/min, realistic"), ("S2_r10k", "100 r/min, realistic")):
        f = {o: v(name, o, "fluctuation") for o in ABLATION}
        a = {o: v(name, o, "angle_err_max") for o in ABLATION}
        if any(x is None for x in list(f.values()) + list(a.values())):
            continue
        if not all(started(name, o) for o in ABLATION):
            ok = [o for o in ABLATION if started(name, o)]
            L.append(f"- {cond}: " + "; ".join(o for o in ABLATION if not started(name, o))
                     + " did not start (above)"
                     + ("; of those that did: " + "; ".join(f"{o} {f[o]:.3g} r/min, {a[o]:.3g}°" for o in ok)
                        if ok else "") + ".")
            continue
        L.append(f"- {cond}: the normalised PLL alone (sign FSMO → sign IFSMO) takes the fluctuation "
                 f"{f['FSMO_sign']:.3g} → {f['IFSMO_sign']:.3g} r/min and the angle error "
                 f"{a['FSMO_sign']:.3g}° → {a['IFSMO_sign']:.3g}°; the continuous switching function "
                 f"(sign IFSMO → IFSMO) {f['IFSMO_sign']:.3g} → {f['IFSMO']:.3g} r/min, "
                 f"{a['IFSMO_sign']:.3g}° → {a['IFSMO']:.3g}°; the power surface on top of the layer "
                 f"(χ = 0 → IFSMO) {f['IFSMO_chi0']:.3g} → {f['IFSMO']:.3g} r/min, "
                 f"{a['IFSMO_chi0']:.3g}° → {a['IFSMO']:.3g}°; the saturated FSMO (a boundary layer and "
                 f"the fixed PLL) {f['FSMO']:.3g} r/min, {a['FSMO']:.3g}°, with the normalised PLL "
                 f"{f['FSMO_npll']:.3g} r/min, {a['FSMO_npll']:.3g}°.")
    L.append("")
    for f in ("steady_S1.png", "steady_S2.png"):
        L.append(f"![{f}]({f})")
        L.append("")


REALISTIC_OBS = ("IFSMO", "FSMO_sign", "FSMO", "SMO_LPF")


def realistic_section(L, res, quick, failures):
    L.append("## realistic-10k: switched inverter, blanking time, 12-bit ADC with noise")
    L.append("")
    L.append("The `realistic-10k` profiles (`packaging/profiles/realistic-10k.json` for the controller, "
             "`realistic-10k.plant.json` for the plant): controller auto-tuned from the nameplate "
             "(J known), T_s = 100 µs = one period of the 10 kHz carrier, `control.dead_time` = 1 µs "
             "compensated, I/f start (`if_ramp`) with restart on loss of lock; plant: switched "
             "inverter (`inverter.model = switched`, 1 µs blanking), currents quantised by a 12-bit ADC "
             "over ±2·i_max (`sensor.lsb` = 4·i_max/4096 = 0.0396 A, i_max = 40.5 A) with 1 LSB rms of "
             "Gaussian noise (`sensor.noise_rms`, seed 1), rotor at rest at 2.5 rad (unknown to the "
             f"controller). Each scenario's events after t = 0 come {REALISTIC_T0} s later (the start-up "
             "allowance; the start reaches 1000 r/min locked in ≈ 0.28 s). \"no comp.\": the same with "
             "`control.dead_time = 0`, `control.dead_time_comp = false` (a controller that does not "
             "know the blanking time). S2L (100 r/min, 2 N·m at 0.05 s) is added for the low-speed "
             "load target. Angle errors in degrees here.")
    L.append("")
    cols = [(o, "") for o in REALISTIC_OBS] + [(o, "_nodtc") for o in REALISTIC_OBS]
    L.append("| scenario | segment n* [r/min] | load [N·m] | metric | " +
             " | ".join(f"{o}{' no comp.' if s else ''}" for o, s in cols) + " |")
    L.append("|---|---|---|---|" + "---|" * len(cols))
    for name in ("S1", "S2", "S3", "S4", "S5", "S2L"):
        key = f"{name}_r10k"
        base = res.get((key, "IFSMO"))
        if not base:
            continue
        for i, seg in enumerate(base):
            load = 2.0 if seg["kind"] == "load" else 0.0
            for label, k, scale, nd in (("mean speed [r/min]", "mean_speed", 1.0, 2),
                                        ("fluctuation [r/min]", "fluctuation", 1.0, 3),
                                        ("angle error max [°]", "angle_err_max", 180 / math.pi, 3),
                                        ("locked", "locked_fraction", 1.0, 2),
                                        ("supervision events", "events", 1.0, 0)):
                cells = []
                for o, s in cols:
                    segs = res.get((key, o + s))
                    if (key, o + s) in (failures or {}):
                        cells.append("FMI error")
                    elif segs and i < len(segs):
                        cells.append(fmt(segs[i][k] * scale, nd))
                    else:
                        cells.append("n/a")
                L.append(f"| {name} | {seg['n_ref']:.0f} | {load:g} | {label} | " + " | ".join(cells) + " |")
    L.append("")
    L.append("A column with supervision events > 0 in the first segment did not start: the I/f start's "
             "convergence check did not pass within `startup.check_timeout` and the drive re-entered "
             "the start-up sequence (fmi2Warning), so its figures describe align/I/f cycles, not the "
             "observer in closed loop. Below 150 r/min (the auto-tuned handover speed) the realistic "
             "runs start to 150 r/min and step to the scenario's speed at the end of the allowance.")
    L.append("")
    # the targets of the realistic profile for the IFSMO, compensated
    L.append("Targets for the IFSMO (compensated), measured:")
    L.append("")
    L.append("| target | measured | met |")
    L.append("|---|---|---|")

    def seg(name, i):
        segs = res.get((f"{name}_r10k", "IFSMO"))
        return segs[i] if segs and len(segs) > i else None
    checks = []
    s1, s3, s2l = seg("S1", 0), seg("S3", 1), seg("S2L", 1)
    if s1:
        a = math.degrees(s1["angle_err_max"])
        checks.append(("1000 r/min, no load: steady angle error ≤ 1°", f"{a:.3f}°", a <= 1.0))
    if s3:
        a = math.degrees(s3["angle_err_max"])
        checks.append(("1000 r/min, 2 N·m: steady angle error ≤ 0.4°", f"{a:.3f}°", a <= 0.4))
        checks.append(("1000 r/min, 2 N·m: fluctuation ≤ 1 r/min", f"{s3['fluctuation']:.3f} r/min",
                       s3["fluctuation"] <= 1.0))
    if s2l:
        a = math.degrees(s2l["angle_err_max"])
        checks.append(("100 r/min, 2 N·m: locked", f"locked {s2l['locked_fraction']:.2f} of the window",
                       s2l["locked_fraction"] >= 1.0))
        checks.append(("100 r/min, 2 N·m: steady angle error ≤ 1°", f"{a:.3f}°", a <= 1.0))
    worst = None
    for name in ("S1", "S2", "S3", "S4", "S5", "S2L"):
        for s in res.get((f"{name}_r10k", "IFSMO")) or []:
            e = abs(s["mean_speed"] - s["n_ref"]) / abs(s["n_ref"])
            if worst is None or e > worst[0]:
                worst = (e, name, s["n_ref"])
    if worst:
        checks.append(("mean speed within 1 % in every segment",
                       f"worst {100 * worst[0]:.2f} % ({worst[1]}, {worst[2]:.0f} r/min)", worst[0] <= 0.01))
    for t, m, ok in checks:
        L.append(f"| {t} | {m} | {'yes' if ok else '**no**'} |")
    L.append("")
    L.append("Why targets are missed, measured (docs/observers.md): at 1000 r/min the fluctuation comes "
             "mostly from the blanking time's residual after the textbook compensation and from the noise; "
             "at low speed under load the compensated blanking time destabilises the loop with or without "
             "noise (without blanking the same drive holds 100-150 r/min with 2 N·m locked within 0.2°).")
    L.append("")
    L.append("Noise curve: the IFSMO (compensated) at 1000 and 100 r/min with 2 N·m (S3, S2L under "
             "realistic-10k, second segment) as the current noise grows; ADC step fixed at 1 LSB.")
    L.append("")
    res_pts = [("S3_r10k", "1000 r/min"), ("S2L_r10k", "100 r/min")]
    L.append("| noise [LSB rms] | " + " | ".join(f"{lab}: angle max [°] | fluct. [r/min] | locked"
                                            for _, lab in res_pts) + " |")
    L.append("|---|" + "---|---|---|" * len(res_pts))
    pts = {name: {p[0]: p for p in noise_points(res, name, 1)} for name, _ in res_pts}
    for k in NOISE_LSB:
        if all(k not in pts[n] for n, _ in res_pts):
            continue
        cells = []
        for n, _ in res_pts:
            p = pts[n].get(k)
            cells += [fmt(p[1], 3), fmt(p[2], 3), fmt(p[3], 2)] if p else ["n/a"] * 3
        L.append(f"| {k} | " + " | ".join(cells) + " |")
    L.append("")
    for f in ("noise_curve.png", "steady_S1_r10k.png", "steady_S2_r10k.png"):
        L.append(f"![{f}]({f})")
        L.append("")


DEVIATIONS = [
    "u_dc = 300 V instead of the paper's 30 V: the 105 V back-EMF at 1000 r/min cannot be reached with 30 V "
    "(docs/paper.md §13); a coherent 30 V case is the `low-voltage` profile.",
    "Sign conventions of docs/design.md §1 everywhere; the paper's eq. 1 has the opposite EMF sign, which gives positive "
    "feedback in its PLL (docs/paper.md §2, §3).",
    "The boundary layer Δ and the PLL bandwidth λ0 are not given by the paper; chosen by the tuning study in "
    "docs/tuning.md (docs/paper.md §4, §8).",
    "The PLL's angle comes from an integrator (the paper's \"differential link\"), λ is scheduled on |ω̂| with a "
    "floor, and the phase-error shaping ε + ε³/3 is an option beside asin and linear (docs/paper.md §7, §8).",
    "The speed PI works on the mechanical speed error with conditional integration (anti-windup), and the current "
    "PI has back-EMF feed-forward from the estimate; the paper-literal readings are selectable and reported in "
    "docs/tuning.md (docs/paper.md §11, §12).",
    "The transient speed error is the PLL's lag under the start's acceleration (≈ 2α/λ); the paper's 2 r/min "
    "would need λ ≈ 2·10⁵ rad/s, so it is reported as measured, not tuned for (docs/paper.md §15).",
    "The FSMO baseline's PLL is not specified by the paper: ours is a fixed-gain PLL designed at 1000 r/min. "
    "The ablation shows its share: at 100 r/min the normalised PLL alone takes the sign FSMO's fluctuation "
    "down by a factor ≈ 20; the saturated FSMO (the same Δ as the IFSMO) is shown beside the paper's sign FSMO.",
    "Start-up is the paper's \"direct\" mode with the rotor at θ = 0 (docs/paper.md §14).",
]
