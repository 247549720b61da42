"""Reproduce the paper's simulation results by co-simulating IfsmoController.fmu with
SpmsmPlant.fmu through FMPy, and write target/report/ (report.md, report.html, PNG plots,
CSV traces).

The scenarios (docs/design.md §7) and the in-process reference metrics come from the Rust binary
`reference` (one JSON object per run), so both masters run the same definitions. The metrics of
the FMPy runs are computed here from the FMPy traces, independently of the Rust code.

Usage: python packaging/reproduce.py [--quick] [--jobs N] [--out DIR] [--scenarios S1,S2,...]
                                    [--csv-every N]
"""
import json
import math
import os
import subprocess
import sys
import time
from multiprocessing import Pool

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fmpy_loop import STEADY_WINDOW, metrics, wrap_pi  # noqa: E402  (shared with the sweep)
import cli  # noqa: E402
import fmpy_loop  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
FMU_DIR = os.path.join(ROOT, "target", "fmu")

# The paper's Table 3 (simulation) and Section V (experiment), quoted as printed.
PAPER = {
    100: {"FSMO": {"conv_ms": 13, "fluct": 9.5, "max_err": 6, "angle": 0.1},
          "IFSMO": {"conv_ms": 7, "fluct": 0.15, "max_err": 0.55, "angle": 0.0}},
    1000: {"FSMO": {"conv_ms": 10, "fluct": 15, "max_err": 15, "angle": 0.05},
           "IFSMO": {"conv_ms": 5, "fluct": 0.15, "max_err": 2, "angle": 0.0}},
}


def reference_runs(names, quick):
    exe = os.path.join(ROOT, "target", "release", "reference")
    out = subprocess.run([exe, *names, "--observer", "all"] + (["--no-run"] if quick else []),
                         check=True, capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def cosimulate(run, scale=1.0):
    """fmpy_loop.cosimulate with this checkout's target/fmu/."""
    return fmpy_loop.cosimulate(run, os.path.join(FMU_DIR, "IfsmoController.fmu"),
                                os.path.join(FMU_DIR, "SpmsmPlant.fmu"), scale)


def sign_runs(runs):
    """The paper's FSMO baseline as printed: the sign function (no boundary layer), S1-S5."""
    out = []
    for r in runs:
        if r["observer"] == "FSMO" and r["name"] in ("S1", "S2", "S3", "S4", "S5"):
            q = {k: v for k, v in r.items() if k != "segments"}  # no in-process reference
            q["controller"] = {**r["controller"], "observer.fsmo_switch": 2}
            q["observer"] = "FSMO_sign"
            out.append(q)
    return out


def auto_runs(runs):
    """S1-S5 again with auto tuning on the paper's motor: nameplate with J (IFSMO_auto) and with
    J unknown (IFSMO_autoJ0), beside the Table 2 gains of the paper profile."""
    out = []
    for r in runs:
        if r["observer"] == "IFSMO" and r["name"] in ("S1", "S2", "S3", "S4", "S5"):
            for label, j in (("IFSMO_auto", 0.0015), ("IFSMO_autoJ0", 0.0)):
                q = {k: v for k, v in r.items() if k != "segments"}  # no in-process reference
                q["controller"] = {**r["controller"], "tuning.mode": 2, "motor.J": j}
                q["observer"] = label
                out.append(q)
    return out


# ---------------------------------------------------------------------------------------------
# realistic-10k, the ablation and the noise curve
# ---------------------------------------------------------------------------------------------

PROFILES = os.path.join(ROOT, "packaging", "profiles")
# Start-up allowance of the realistic runs (s): the I/f start from the unknown rotor angle reaches
# 1000 r/min, locked, 0.28 s after enable (measured with realistic-10k); every event of a scenario
# after t = 0 comes this much later, and the run is this much longer.
REALISTIC_T0 = 0.5
# Observers of the realistic table: kind 1 IFSMO, 2 FSMO, 3 SMO_LPF; fsmo_switch 2 = sign.
OBSERVERS = {"IFSMO": {"observer.kind": 1}, "FSMO_sign": {"observer.kind": 2, "observer.fsmo_switch": 2},
             "FSMO": {"observer.kind": 2}, "SMO_LPF": {"observer.kind": 3}}
# The ablation: the IFSMO with its surface alone (linear surface = chi 0, or sign switching) and
# the sign IFSMO, which is the sign FSMO with the normalised PLL.
ABLATION = {"IFSMO": {}, "IFSMO_chi0": {"observer.ifsmo_surface": 2},
            "IFSMO_sign": {"observer.ifsmo_switch": 2}, "FSMO_sign": None, "FSMO": None,
            "FSMO_npll": {"observer.kind": 2, "pll.select": 2}, "SMO_LPF": None}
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
# The auto-tuned start hands over at 0.15·n_rated (src/core/tuning.rs).
HANDOVER_RPM = 150.0
NOISE_LSB = (0, 1, 2, 3, 5, 7, 10)
NOISE_LSB_QUICK = (0, 5, 10)
# 100 r/min with 2 N·m (a target of the realistic profile; not one of S1-S5): load at 0.05 s.
S2L = {"name": "S2L", "title": "100 r/min, 2 N*m load step at 0.05 s", "duration": 0.15,
       "events": [[0.0, "speed", 100.0], [0.05, "load", 2.0]]}


def _profile(name):
    with open(os.path.join(PROFILES, name)) as f:
        return json.load(f)


def table3_runs(runs):
    """S1-S5 with the table3 profile (packaging/profiles/table3.json: auto tuning with J, speed
    observer, start reference; docs/speed-observer.md) on the paper's plant (table3.plant.json)."""
    ctrl, plant = _profile("table3.json"), _profile("table3.plant.json")
    out = []
    for r in runs:
        if r["observer"] == "IFSMO" and r["name"] in ("S1", "S2", "S3", "S4", "S5"):
            q = {k: v for k, v in r.items() if k != "segments"}  # no in-process reference
            q["controller"], q["plant"], q["observer"] = dict(ctrl), dict(plant), "IFSMO_table3"
            out.append(q)
    return out


def realistic_runs(runs, quick):
    """S1-S5 (those selected) and S2L under the realistic-10k profile, every observer, with and
    without dead-time compensation (without: the controller is not told of the blanking time);
    the ablation's IFSMO variants at 100 and 1000 r/min; the IFSMO's noise curve at 1000 and
    100 r/min with 2 N·m."""
    ctrl, plant = _profile("realistic-10k.json"), _profile("realistic-10k.plant.json")
    base = [r for r in runs if r["observer"] == "IFSMO" and r["name"] in ("S1", "S2", "S3", "S4", "S5")]
    scen = [{k: r[k] for k in ("name", "title", "duration", "events")} for r in base] + [S2L]
    lsb = plant["sensor.lsb"]

    def make(sc, label, extra_c=None, extra_p=None):
        ev = [[t + REALISTIC_T0 if t > 0 else t, k, v] for t, k, v in sc["events"]]
        # below the handover speed the start stays in I/f (its convergence check needs
        # 2·lock_omega_min = 100 r/min): start to the handover speed, then the scenario's speed
        first = ev[0][2]
        start = abs(first) < HANDOVER_RPM
        if start:
            ev = [[0.0, "speed", math.copysign(HANDOVER_RPM, first)], [REALISTIC_T0, "speed", first]] + ev[1:]
        return {"name": f"{sc['name']}_r10k", "title": sc["title"], "observer": label, "realistic": True,
                "duration": sc["duration"] + REALISTIC_T0, "u_dc": 300.0, "T_s": ctrl["control.Ts"],
                "events": ev, "drop_first": start,
                "controller": {**ctrl, **(extra_c or {})}, "plant": {**plant, **(extra_p or {})}}
    out = []
    no_comp = {"control.dead_time": 0.0, "control.dead_time_comp": False}
    for sc in scen:
        for obs, c in OBSERVERS.items():
            out.append(make(sc, obs, c))
            out.append(make(sc, obs + "_nodtc", {**c, **no_comp}))
        if sc["name"] in ("S1", "S2"):
            out += [make(sc, obs, c) for obs, c in ABLATION.items() if c]
        if sc["name"] in ("S3", "S2L"):
            for k in (NOISE_LSB_QUICK if quick else NOISE_LSB):
                out.append(make(sc, f"IFSMO_noise{k}", None, {"sensor.noise_rms": k * lsb}))
    return out


def ablation_runs(runs):
    """The ablation's IFSMO variants under ideal conditions (paper profile), S1 and S2."""
    out = []
    for r in runs:
        if r["observer"] == "IFSMO" and r["name"] in ("S1", "S2"):
            for obs, c in ((o, c) for o, c in ABLATION.items() if c):
                q = {k: v for k, v in r.items() if k != "segments"}
                q["controller"] = {**r["controller"], **c}
                q["observer"] = obs
                out.append(q)
    return out


def zoo_section(out, quick):
    """The motor zoo (src/bin/zoo.rs), in-process, with its plots; quick mode: the paper motor."""
    exe = os.path.join(ROOT, "target", "release", "zoo")
    zdir = os.path.join(out, "zoo")
    args = [exe, "--out", zdir] + (["--only", "paper"] if quick else [])
    p = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
    sys.path.insert(0, os.path.join(ROOT, "packaging"))
    import zoo_plots
    zoo_plots.main(zdir, zdir)
    with open(os.path.join(zdir, "motors.md")) as f:
        table = f.read()
    tail = [line.replace(zdir, "zoo/") for line in p.stderr.splitlines() if line.strip()][-1:]
    return table, tail, sorted(f for f in os.listdir(zdir) if f.endswith(".png"))


def job(args):
    run, scale, out, csv_every = args
    t0 = time.time()
    if run.get("realistic"):
        scale = 1.0  # the start from an unknown angle takes what it takes
    try:
        tr = cosimulate(run, scale)
    except RuntimeError as e:  # reported as a failed run, not a failed report
        return run["name"], run["observer"], [], {"error": str(e)}, time.time() - t0
    segs = metrics(run, tr, scale)
    for s in segs:  # supervision events anywhere in the run (a failed start shows here)
        s["run_events"] = int(np.sum(tr["warnings"]))
    if run.get("drop_first"):  # the start to the handover speed, not a segment of the scenario
        segs = segs[1:]
    # CSV trace, decimated to 10 µs (every sample for coarser T_s)
    every = csv_every or max(1, int(round(1e-5 / run["T_s"])))
    path = os.path.join(out, "traces", f"{run['name']}_{run['observer']}.csv")
    cols = ["t", "n_ref", "n", "n_est", "theta", "theta_est", "e_alpha", "e_beta", "i_q", "load", "locked"]
    data = np.column_stack([tr[c] for c in cols])[::every]
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.9g")
    small = {c: tr[c][::every] for c in cols}
    return run["name"], run["observer"], segs, small, time.time() - t0


# ---------------------------------------------------------------------------------------------
# Plots
# ---------------------------------------------------------------------------------------------

def plot_run(name, obs, tr, path):
    import matplotlib.pyplot as plt
    t = tr["t"] * 1e3
    fig, ax = plt.subplots(2, 3, figsize=(15, 7.5))
    a = ax.ravel()
    a[0].plot(t, tr["n"], label="actual n")
    a[0].plot(t, tr["n_est"], "--", label="estimated n̂")
    a[0].plot(t, tr["n_ref"], ":", color="gray", label="reference")
    a[0].set(title="(a) speed", xlabel="t [ms]", ylabel="r/min")
    a[0].legend()
    a[1].plot(t, tr["n_est"] - tr["n"])
    a[1].set(title="(b) speed error n̂ − n", xlabel="t [ms]", ylabel="r/min")
    a[2].plot(t, tr["e_alpha"], label="ê_α")
    a[2].plot(t, tr["e_beta"], label="ê_β")
    a[2].set(title="(c) estimated back-EMF", xlabel="t [ms]", ylabel="V")
    a[2].legend()
    a[3].plot(tr["e_alpha"], tr["e_beta"], lw=0.5)
    a[3].set(title="(d) Lissajous curve of ê", xlabel="ê_α [V]", ylabel="ê_β [V]", aspect="equal")
    a[4].plot(t, tr["theta"], label="actual θ")
    a[4].plot(t, tr["theta_est"], "--", label="estimated θ̂")
    a[4].set(title="(e) electrical angle", xlabel="t [ms]", ylabel="rad")
    a[4].legend()
    a[5].plot(t, wrap_pi(tr["theta_est"] - tr["theta"]))
    a[5].set(title="(f) angle error wrap(θ̂ − θ)", xlabel="t [ms]", ylabel="rad")
    fig.suptitle(f"{name}, {obs} (FMPy co-simulation of IfsmoController.fmu + SpmsmPlant.fmu)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_compare(name, traces, path, title):
    import matplotlib.pyplot as plt
    obs = [o for o in ("FSMO", "IFSMO", "SMO_LPF") if o in traces]
    fig, ax = plt.subplots(2, len(obs), figsize=(5.5 * len(obs), 7), squeeze=False)
    for j, o in enumerate(obs):
        tr = traces[o]
        t = tr["t"] * 1e3
        ax[0][j].plot(t, tr["n"], label="actual n")
        ax[0][j].plot(t, tr["n_est"], "--", label="estimated n̂")
        ax[0][j].plot(t, tr["n_ref"], ":", color="gray", label="reference")
        ax[0][j].set(title=f"{o}: speed", xlabel="t [ms]", ylabel="r/min")
        ax[0][j].legend()
        ax[1][j].plot(t, wrap_pi(tr["theta_est"] - tr["theta"]))
        ax[1][j].set(title=f"{o}: angle error", xlabel="t [ms]", ylabel="rad")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_steady(traces, out):
    """Like the paper's Figs. 6-8: the sign FSMO beside the IFSMO in steady state (the last 20 ms
    of S1 and S2, ideal and realistic-10k): estimated EMF, true and estimated speed, angle error."""
    import matplotlib.pyplot as plt
    for name in ("S1", "S2", "S1_r10k", "S2_r10k"):
        obs = [o for o in ("FSMO_sign", "IFSMO") if (name, o) in traces and "t" in traces[(name, o)]]
        if len(obs) < 2:
            continue
        fig, ax = plt.subplots(3, 2, figsize=(12, 9), squeeze=False)
        for j, o in enumerate(obs):
            tr = traces[(name, o)]
            w = tr["t"] > tr["t"][-1] - STEADY_WINDOW
            t = tr["t"][w] * 1e3
            ax[0][j].plot(t, tr["e_alpha"][w], label="ê_α")
            ax[0][j].plot(t, tr["e_beta"][w], label="ê_β")
            ax[0][j].set(title=f"{o}: estimated back-EMF", xlabel="t [ms]", ylabel="V")
            ax[0][j].legend()
            ax[1][j].plot(t, tr["n"][w], label="actual n")
            ax[1][j].plot(t, tr["n_est"][w], "--", label="estimated n̂")
            ax[1][j].set(title=f"{o}: speed", xlabel="t [ms]", ylabel="r/min")
            ax[1][j].legend()
            ax[2][j].plot(t, np.degrees(wrap_pi(tr["theta_est"][w] - tr["theta"][w])))
            ax[2][j].set(title=f"{o}: angle error θ̂ − θ", xlabel="t [ms]", ylabel="deg")
        for r in range(3):  # the same scale side by side
            lo = min(a.get_ylim()[0] for a in ax[r])
            hi = max(a.get_ylim()[1] for a in ax[r])
            for a in ax[r]:
                a.set_ylim(lo, hi)
        cond = "realistic-10k" if name.endswith("_r10k") else "ideal inverter and sensors (paper profile)"
        fig.suptitle(f"{name.split('_')[0]}, steady state (last 20 ms), {cond}: sign FSMO beside IFSMO")
        fig.tight_layout()
        fig.savefig(os.path.join(out, f"steady_{name}.png"), dpi=90)
        plt.close(fig)


def noise_points(res, name, seg):
    """(noise in LSB rms, angle error max in deg, fluctuation in r/min) of the noise runs."""
    pts = []
    for k in NOISE_LSB:
        segs = res.get((name, f"IFSMO_noise{k}"))
        if segs and len(segs) > seg:
            s = segs[seg]
            pts.append((k, math.degrees(s["angle_err_max"]), s["fluctuation"], s["locked_fraction"]))
    return pts


def plot_noise(results, out, quick):
    import matplotlib.pyplot as plt
    res = {(n, o): s for n, o, s in results}
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for name, label in (("S3_r10k", "1000 r/min, 2 N·m"), ("S2L_r10k", "100 r/min, 2 N·m")):
        pts = noise_points(res, name, 1)
        if pts:
            k, ang, fl, _ = zip(*pts)
            ax[0].plot(k, ang, "o-", label=label)
            ax[1].plot(k, fl, "o-", label=label)
    ax[0].set(title="IFSMO, realistic-10k: steady angle error (max over 20 ms)",
              xlabel="current noise [LSB rms]", ylabel="deg", yscale="log")
    ax[1].set(title="IFSMO, realistic-10k: speed fluctuation (max − min over 20 ms)",
              xlabel="current noise [LSB rms]", ylabel="r/min", yscale="log")
    for a in ax:
        a.legend()
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "noise_curve.png"), dpi=90)
    plt.close(fig)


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


# ---------------------------------------------------------------------------------------------
# Report
# ---------------------------------------------------------------------------------------------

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
    ref = {(r["name"], r["observer"]): r for r in runs}
    res = {(n, o): segs for n, o, segs in results}
    L = []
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
    # agreement between FMPy and in-process
    diffs = []
    for (name, obs), segs in res.items():
        r = ref.get((name, obs))
        if r and "segments" in r:
            for a, b in zip(segs, r["segments"]):
                for key in ("fluctuation", "angle_err_max", "max_speed_err_steady"):
                    diffs.append(abs(a[key] - b[key]))
    if diffs:
        tol = 1e-3
        verdict = "within" if max(diffs) <= tol else "**NOT within**"
        L.append(f"**FMPy vs in-process**: the largest difference of fluctuation, steady speed error and "
                 f"angle error over all runs is {max(diffs):.2e} (r/min or rad), {verdict} the stated "
                 f"tolerance {tol:g}. Both masters run the same Jacobi loop at h = T_s, so they agree "
                 f"to rounding.")
        L.append("")
    ablation_section(L, res)
    realistic_section(L, res, quick, failures)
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
    L.append("## Plots")
    L.append("")
    for f in sorted(os.listdir(out)):
        if f.endswith(".png"):
            L.append(f"![{f}]({f})")
            L.append("")
    L.append("## Deviations from the paper, and why")
    L.append("")
    for item in DEVIATIONS:
        L.append(f"- {item}")
    L.append("")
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
    md = "\n".join(L) + "\n"
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write(md)
    with open(os.path.join(out, "report.html"), "w") as f:
        f.write(md_to_html(md))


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


def main(argv=None):
    ap = cli.Parser(prog="reproduce", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shortened scenarios (for tests)")
    ap.add_argument("--jobs", type=cli.integer(1), default=os.cpu_count() or 1)
    ap.add_argument("--out", default=os.path.join(ROOT, "target", "report"))
    ap.add_argument("--scenarios", default="S1,S2,S3,S4,S5,S6a,S6b,S6c,S6d")
    ap.add_argument("--csv-every", type=cli.integer(0), default=0,
                    help="keep every N-th sample in the CSV traces (default: 10 µs spacing)")
    a = ap.parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    start = time.time()
    names = a.scenarios.split(",")
    if not os.access(os.path.join(ROOT, "target", "release", "reference"), os.X_OK):
        raise cli.UsageError("target/release/reference is missing: run ./packaging/build-fmu first "
                             "(./packaging/reproduce does)")
    known = list(dict.fromkeys(r["name"] for r in reference_runs(["all"], True)))
    for n in names:
        if n not in known:
            raise cli.UsageError(f"--scenarios {a.scenarios}: no scenario {n!r}; the scenarios: "
                                 f"{', '.join(known)} (comma-separated, no spaces); closest: {cli.closest(n, known)}")
    try:
        os.makedirs(os.path.join(a.out, "traces"), exist_ok=True)
    except OSError as e:
        raise cli.UsageError(f"--out {a.out}: cannot make this directory ({e.strerror}); give a directory path")
    scale = 0.5 if a.quick else 1.0
    runs = reference_runs(names, a.quick)
    runs += sign_runs(runs) + auto_runs(runs) + table3_runs(runs) + ablation_runs(runs) + realistic_runs(runs, a.quick)
    for f in os.listdir(a.out):
        if f.endswith(".png"):
            os.remove(os.path.join(a.out, f))
    print(f"{len(runs)} co-simulations through FMPy ({a.jobs} processes)", flush=True)
    results, traces, failures = [], {}, {}
    with Pool(a.jobs) as pool:
        for name, obs, segs, tr, dt in pool.imap_unordered(job, [(r, scale, a.out, a.csv_every) for r in runs]):
            if "error" in tr:
                print(f"  {name:<4} {obs:<8} {dt:5.1f} s  FAILED: {tr['error']}", flush=True)
                failures[(name, obs)] = tr["error"]
                continue
            s0 = segs[0] if segs else {}
            conv = s0.get("convergence")
            print(f"  {name:<4} {obs:<8} {dt:5.1f} s  convergence "
                  f"{'never' if conv is None else f'{conv * 1e3:.2f} ms'}, "
                  f"angle error {s0.get('angle_err_max', float('nan')):.5f} rad", flush=True)
            results.append((name, obs, segs))
            traces[(name, obs)] = tr
    for (name, obs), tr in traces.items():
        if name in ("S1", "S2") and obs in ("FSMO", "IFSMO"):
            plot_run(name, obs, tr, os.path.join(a.out, f"{name}_{obs}.png"))
    titles = {"S3": "S3: 1000 r/min, 2 N·m load step at 0.05 s",
              "S4": "S4: speed profile 0 → 300 → 1000 → 500 → 100 r/min",
              "S5": "S5: reversal +500 → −500 r/min"}
    for name, title in titles.items():
        group = {o: tr for (n, o), tr in traces.items() if n == name}
        if group:
            plot_compare(name, group, os.path.join(a.out, f"{name}_compare.png"), title)
    plot_steady(traces, a.out)
    plot_noise(results, a.out, a.quick)
    write_report(a.out, runs, results, a.quick, time.time() - start, failures)
    print(f"wrote {os.path.join(a.out, 'report.md')} and report.html, "
          f"{len([f for f in os.listdir(a.out) if f.endswith('.png')])} plots, "
          f"{len(runs)} CSV traces in {time.time() - start:.1f} s")


if __name__ == "__main__":
    sys.exit(cli.run("reproduce", main))
