"""Self-commissioning of a motor FMU: co-simulate IfsmoController.fmu (startup.mode = identify)
with the user's plant FMU, then write the identified nameplate and the frozen auto-tuned gains
as a profile, a short report and a plot (docs/commissioning.md).

    packaging/commission PLANT.fmu [--param NAME=VALUE]... [--controller NAME=VALUE]...
        [--u-dc V] [--speed RPM] [--ts S] [--max-time S] [--out DIR] [--map CTRL=PLANT]...

--param sets a plant parameter, --controller a controller parameter (at least motor.pole_pairs,
motor.i_rated, motor.n_rated: the nameplate identification needs). The plant FMU must take the
phase voltages and give the phase currents; by default under SpmsmPlant's names (inputs u_a,
u_b, u_c; outputs i_a, i_b, i_c); --map u_a=Va renames one. A plant with inputs duty_a..duty_c
(a switched inverter) gets the controller's duty cycles as well. If the plant has an output omega_m
(rad/s) it is plotted beside the estimate.
"""

import json
import math
import os
import re
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "python"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cli  # noqa: E402
import cosim  # noqa: E402

RPM = 60.0 / (2.0 * math.pi)
NAMEPLATE = ("motor.pole_pairs", "motor.i_rated", "motor.n_rated")
# the plant's side of the loop: (name on the controller side, causality on the plant, meaning)
PLANT_PORTS = [("u_a", "input", "phase voltage"), ("u_b", "input", "phase voltage"),
               ("u_c", "input", "phase voltage"), ("i_a", "output", "phase current"),
               ("i_b", "output", "phase current"), ("i_c", "output", "phase current")]


def split_assignment(text, opt):
    name, eq, value = text.partition("=")
    if not eq or not name:
        raise cli.UsageError(f"{opt} {text!r}: expected NAME=VALUE")
    return name, value


def parse_assignments(items, md, opt):
    """NAME=VALUE options, each NAME a settable parameter of `md`, VALUE of its type and range."""
    out = {}
    for text in items or []:
        name, value = split_assignment(text, opt)
        var = cli.parameter(md, name, f"{opt} {text}")
        out[name] = cli.assignment_value(var, value, f"{opt} {text}")
    return out


def plant_names(md, path, maps):
    """Controller-side port -> the plant's variable, checked: the plant must take u_a..u_c and give
    i_a..i_c (under those names or the ones --map gives)."""
    names = {n: n for n, _, _ in PLANT_PORTS}
    for text in maps or []:
        ctrl_side, plant_side = split_assignment(text, "--map")
        if ctrl_side not in names:
            raise cli.UsageError(f"--map {text}: {ctrl_side} is not a port of the loop; the controller side "
                                 f"is one of {', '.join(names)}")
        names[ctrl_side] = plant_side
    have = {v.name: v.causality for v in md.modelVariables}
    for port, causality, meaning in PLANT_PORTS:
        name = names[port]
        if have.get(name) != causality:
            ports = sorted(n for n, c in have.items() if c == causality)
            what = f"has no {causality} {name}" if name not in have else f"has {name} as {have[name]}, not as {causality}"
            raise cli.UsageError(
                f"PLANT {path}: {md.modelName} {what} ({meaning}); the plant must take the phase voltages "
                f"u_a, u_b, u_c and give the phase currents i_a, i_b, i_c; its {causality}s: "
                f"{', '.join(ports) or 'none'}; a plant with other names: --map {port}=NAME")
    return names


def unit(path, role, name, params, **kw):
    """An instantiated and initialized FMU, or a UsageError with the FMU's own reason."""
    try:
        return cosim.Unit(path, name, params, **kw)
    except Exception as e:
        said = [m[2] for m in getattr(e, "fmu_messages", []) if m[0] >= 2]  # the FMU's error lines
        raise cli.UsageError(f"{role} {path} refused to start: {said[-1] if said else e}")


def main(argv=None):
    ap = cli.Parser(prog="commission", description=__doc__.splitlines()[0])
    ap.add_argument("plant", help="the plant FMU (FMI 2.0 co-simulation)")
    ap.add_argument("--param", action="append", help="plant parameter NAME=VALUE")
    ap.add_argument("--controller", action="append", help="controller parameter NAME=VALUE")
    ap.add_argument("--map", action="append", help="controller-side name = plant-side name")
    ap.add_argument("--u-dc", type=cli.number("voltage", 0, strict=True), default=300.0, help="DC link (V)")
    ap.add_argument("--speed", type=cli.number("speed in r/min"), default=None,
                    help="speed reference after identification (r/min; default half of n_rated)")
    ap.add_argument("--ts", type=cli.number("sample time in seconds", 0, strict=True), default=100e-6,
                    help="control.Ts (s)")
    ap.add_argument("--max-time", type=cli.number("time in seconds", 0, strict=True), default=4.0,
                    help="simulated time limit (s)")
    ap.add_argument("--out", default=os.path.join(ROOT, "target", "commission"))
    ap.add_argument("--controller-fmu",
                    default=os.path.join(ROOT, "target", "fmu", "IfsmoController.fmu"))
    a = ap.parse_args(argv)

    ctrl_md = cli.model_description(a.controller_fmu, "--controller-fmu")
    plant_md = cli.model_description(a.plant, "PLANT")
    ts_var = cli.parameter(ctrl_md, "control.Ts", "--ts")
    ctrl_params = {"startup.mode": "identify", "control.Ts": cli.assignment_value(ts_var, repr(a.ts), "--ts")}
    ctrl_params.update(parse_assignments(a.controller, ctrl_md, "--controller"))
    missing = [n for n in NAMEPLATE if n not in ctrl_params]
    if missing:
        raise cli.UsageError(f"the nameplate identification needs {', '.join(missing)}: give "
                             + " ".join(f"--controller {n}=VALUE" for n in missing))
    plant_params = parse_assignments(a.param, plant_md, "--param")
    names = plant_names(plant_md, a.plant, a.map)
    try:
        os.makedirs(a.out, exist_ok=True)
    except OSError as e:
        raise cli.UsageError(f"--out {a.out}: cannot make this directory ({e.strerror}); give a directory path")
    n_rated = float(ctrl_params["motor.n_rated"])
    speed = a.speed / RPM if a.speed is not None else 0.5 * n_rated

    ctrl = unit(a.controller_fmu, "the controller", "controller", ctrl_params, logging_on=True)
    try:
        plant = unit(a.plant, "PLANT", "plant", plant_params, logging_on=True)
    except BaseException:
        ctrl.close()
        raise
    try:
        c_in = [ctrl.vr(n) for n in ("i_a", "i_b", "i_c", "u_dc", "speed_ref")]
        c_out = [ctrl.vr(n) for n in ("u_a", "u_b", "u_c", "speed_est", "duty_a", "duty_b",
                                      "duty_c")]
        c_stage = ctrl.vr("id_stage")
        p_in = [plant.vr(names[n]) for n in ("u_a", "u_b", "u_c")]
        # a plant with a switched inverter takes the duty cycles (SpmsmPlant: inverter.model)
        duty = [d for d in ("duty_a", "duty_b", "duty_c") if d in plant.vars]
        if len(duty) == 3:
            p_in += [plant.vr(d) for d in duty]
        p_out = [plant.vr(names[n]) for n in ("i_a", "i_b", "i_c")]
        p_w = plant.vr("omega_m") if "omega_m" in plant.vars else None
        stage_names = {int(i.value): i.name for i in ctrl.vars["id_stage"].declaredType.items}
        t_s = float(ctrl_params["control.Ts"])  # --ts, or --controller control.Ts=...
        n = int(round(a.max_time / t_s))
        u = [0.0, 0.0, 0.0] + ([0.5, 0.5, 0.5] if len(duty) == 3 else [])
        rows, stages = [], []
        done_at = None
        for k in range(n):
            t = k * t_s
            y = plant.slave.getReal(p_out)
            ctrl.slave.setReal(c_in, [y[0], y[1], y[2], a.u_dc, speed])
            try:
                ctrl.slave.doStep(t, t_s)
            except Exception:  # a failed identification stops the controller (fmi2Discard)
                stages.append(((k + 1) * t_s, "failed"))
                break
            plant.slave.setReal(p_in, u)
            plant.slave.doStep(t, t_s)
            o = ctrl.slave.getReal(c_out)
            u = o[0:3] + (o[4:7] if len(duty) == 3 else [])
            stage = stage_names.get(ctrl.slave.getInteger([c_stage])[0], "?")
            if not stages or stages[-1][1] != stage:
                stages.append(((k + 1) * t_s, stage))
            if k % max(1, int(round(2e-4 / t_s))) == 0:
                w = plant.slave.getReal([p_w])[0] if p_w is not None else float("nan")
                rows.append(((k + 1) * t_s, y[0], y[1], y[2], o[3] * RPM, w * RPM, stage))
            if stage == "failed":
                break
            if stage == "done" and done_at is None:
                done_at = (k + 1) * t_s
            if done_at is not None and (k + 1) * t_s > done_at + 0.3:
                break
        ident = {n: ctrl.slave.getReal([ctrl.vr(n)])[0]
                 for n in ("id.R_s", "id.L_s", "id.L_d", "id.L_q", "id.psi_f", "id.J",
                           "id.dead_time")}
        tuned = {}
        for v in ctrl.md.modelVariables:
            if v.name.startswith("tuned."):
                val = ctrl.slave.getReal([v.valueReference])[0]
                target = ctrl.vars.get(v.name[len("tuned."):])
                if target is not None and target.type == "Boolean":
                    val = bool(val)
                tuned[v.name[len("tuned."):]] = val
        messages = [m[2] for m in ctrl.messages]
    finally:
        ctrl.close()
        plant.close()

    ok = done_at is not None
    profile = None
    if ok:
        profile = {"tuning.mode": "manual", "startup.mode": "if_ramp", "control.Ts": t_s,
                   "motor.R_s": ident["id.R_s"], "motor.L_s": ident["id.L_s"],
                   "motor.psi_f": ident["id.psi_f"], "motor.J": ident["id.J"]}
        # the two axes apart where they differ by more than 10 % of their mean (a salient
        # rotor), as the drive used them
        l_d, l_q = ident["id.L_d"], ident["id.L_q"]
        if abs(l_q - l_d) > 0.1 * 0.5 * (l_d + l_q):
            profile["motor.L_d"], profile["motor.L_q"] = l_d, l_q
        # the blanking time the drive used, identified or given, with its compensation
        for k in ("control.dead_time", "control.dead_time_comp"):
            if k in ctrl_params:
                profile[k] = ctrl_params[k]
        if ident["id.dead_time"] > 0.0:
            profile["control.dead_time"] = ident["id.dead_time"]
            profile["control.dead_time_comp"] = True
        for k in ("motor.pole_pairs", "motor.i_rated", "motor.n_rated"):
            profile[k] = ctrl_params[k]
        profile.update(tuned)
        with open(os.path.join(a.out, "profile.json"), "w") as f:
            json.dump(profile, f, indent=2)
    measured = []
    pat = re.compile(r"identification: (\S+(?: \(\S+\))?) = (\S+) \(uncertainty (\S+) %, stage took (\S+) s\)")
    for m in messages:
        g = pat.search(m)
        if g:
            measured.append(g.groups())
    lines = ["# Commissioning report", "",
             f"Plant `{os.path.basename(a.plant)}`, controller T_s = {t_s:g} s, u_dc = {a.u_dc:g} V, "
             f"nameplate {', '.join(f'{k} = {ctrl_params[k]:g}' for k in ('motor.pole_pairs', 'motor.i_rated', 'motor.n_rated'))}.",
             "", ("Identification **done** after %.3f s; the profile is `profile.json` "
                  "(identified nameplate and the frozen auto-tuned gains, tuning.mode = manual)." % done_at)
             if ok else "Identification **did not finish**: see the messages below.",
             "", "| value | identified | uncertainty | stage ended at |", "|---|---|---|---|"]
    for name, value, unc, t in measured:
        lines.append(f"| {name} | {float(value):.6g} | {unc} % | {t} s |")
    lines += ["", "| stage | from (s) |", "|---|---|"]
    for t, s in stages:
        lines.append(f"| {s} | {t:.4f} |")
    lines += ["", "Messages of the controller:", ""] + [f"- {m}" for m in messages]
    lines += ["", "![currents and speed](commission.png)"]
    with open(os.path.join(a.out, "commission.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        tt = [r[0] for r in rows]
        fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        for j, ph in enumerate("abc"):
            ax[0].plot(tt, [r[1 + j] for r in rows], lw=0.6, label=f"i_{ph}")
        ax[0].set_ylabel("phase current (A)")
        ax[0].legend(loc="upper right")
        ax[1].plot(tt, [r[4] for r in rows], lw=0.8, label="speed_est")
        if p_w is not None:
            ax[1].plot(tt, [r[5] for r in rows], lw=0.8, ls="--", label="plant omega_m")
        ax[1].set_ylabel("speed (r/min)")
        ax[1].set_xlabel("time (s)")
        ax[1].legend(loc="upper left")
        for t, s in stages:
            for x in ax:
                x.axvline(t, color="0.8", lw=0.5)
            ax[0].text(t, ax[0].get_ylim()[1], s, rotation=90, fontsize=6, va="top")
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, "commission.png"), dpi=110)
    except ImportError:
        pass
    print(f"{'done' if ok else 'FAILED'}: " + ", ".join(f"{k} = {v:.5g}" for k, v in ident.items()))
    print(f"report: {os.path.join(a.out, 'commission.md')}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(cli.run("commission", main))
