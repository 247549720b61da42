"""The runs of the reproduction report and their co-simulation: the scenarios from the Rust
`reference` binary, the extra observers and profiles derived from them (sign FSMO, auto tuning,
table3, ablation, realistic-10k with its noise curve), one run through FMPy with its CSV trace
(`job`), and the motor zoo in-process."""
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fmpy_loop import metrics  # noqa: E402  (shared with the sweep)
import fmpy_loop  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
FMU_DIR = os.path.join(ROOT, "target", "fmu")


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
# The auto-tuned start hands over at 0.15·n_rated (src/numeric/control/tuning.rs).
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
