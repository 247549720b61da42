"""Robustness maps: sweep controller parameters (mismatch against the plant's true motor),
operating points and observers, each point an independent FMPy co-simulation of
IfsmoController.fmu with SpmsmPlant.fmu, executed on Dask.

    python packaging/sweep.py SWEEP.toml [--scheduler tcp://host:8786] [--workers N]
                              [--out DIR] [--max-points N]

Sweep file (TOML):

    scenario  = "S1"                        # a scenario of docs/design.md §7 (its events and duration)
    duration  = 0.05                        # optional: override the scenario's length (s)
    observers = ["IFSMO", "FSMO", "SMO_LPF"]
    profile   = "paper"                     # packaging/profiles/<profile>.json (+ .plant.json)
    speeds    = [100, 1000]                 # optional: replace the scenario's speed steps (r/min)
    axes      = ["motor.R_s", "motor.L_s"]  # the two axes of the maps

    [parameters."motor.R_s"]                # controller parameter; one of:
    factors = [0.5, 0.75, 1.0, 1.25, 1.5]   #   multiples of the plant's / profile's value
    # values = [...]                        #   absolute values
    # range = {start = 0.1, stop = 0.3, num = 5}

Results are appended to DIR/results.csv as points finish (one row per point, all metrics); a
rerun skips the points already there, so an interrupted sweep resumes. Maps: DIR/map_<metric>.png
(one panel per observer), summary: DIR/summary.md.
"""
import argparse
import csv
import hashlib
import itertools
import json
import math
import os
import sys
import time
import tomllib

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import reproduce  # noqa: E402  (co-simulation and metrics shared with the reproduction)

ROOT = reproduce.ROOT
OBSERVERS = {"IFSMO": 1, "FSMO": 2, "SMO_LPF": 3}
# Mismatched motor data: the plant keeps the true value, the controller gets factor × true value.
PLANT_NAME = {"motor.R_s": "R_s", "motor.L_s": "L_s", "motor.psi_f": "psi_f"}
FIELDS = ["key", "observer", "speed_rpm", "params", "ok", "locked", "converged",
          "convergence_ms", "fluctuation_rpm", "speed_err_steady_rpm", "angle_err_mean_rad",
          "angle_err_max_rad", "error", "seconds"]


class SweepError(Exception):
    pass


def controller_variables():
    from fmpy import read_model_description
    md = read_model_description(os.path.join(reproduce.FMU_DIR, "IfsmoController.fmu"))
    return {v.name: v for v in md.modelVariables}


def load_profile(name):
    d = os.path.join(ROOT, "packaging", "profiles")
    try:
        with open(os.path.join(d, f"{name}.json")) as f:
            ctrl = json.load(f)
        with open(os.path.join(d, f"{name}.plant.json")) as f:
            plant = json.load(f)
    except FileNotFoundError:
        raise SweepError(f"profile = {name!r}: no packaging/profiles/{name}.json")
    return ctrl, plant


def parse(path):
    """Read and check a sweep file; every problem is refused before anything runs."""
    try:
        with open(path, "rb") as f:
            spec = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise SweepError(f"{path}: {e}")
    variables = controller_variables()
    known = {r["name"] for r in reproduce.reference_runs(["all"], True)}
    scenario = spec.get("scenario")
    if scenario not in known:
        raise SweepError(f"scenario = {scenario!r}: not one of {sorted(known)}")
    obs = spec.get("observers", ["IFSMO"])
    for o in obs:
        if o not in OBSERVERS:
            raise SweepError(f"observers: {o!r} is not one of {list(OBSERVERS)}")
    ctrl_profile, plant_profile = load_profile(spec.get("profile", "paper"))
    params = spec.get("parameters", {})
    if not params:
        raise SweepError("[parameters]: no parameter to sweep")
    axes = {}
    for name, entry in params.items():
        v = variables.get(name)
        if v is None or v.causality != "parameter":
            raise SweepError(f"parameters.{name}: not a parameter of IfsmoController")
        if v.variability != "tunable" and v.variability != "fixed":
            raise SweepError(f"parameters.{name}: cannot be set")
        if v.type != "Real":
            raise SweepError(f"parameters.{name}: only Real parameters can be swept (it is {v.type})")
        if "values" in entry:
            vals = [float(x) for x in entry["values"]]
        elif "factors" in entry:
            base = ctrl_profile.get(name, float(v.start))
            vals = [base * float(x) for x in entry["factors"]]
        elif "range" in entry:
            r = entry["range"]
            if int(r.get("num", 0)) < 1:
                raise SweepError(f"parameters.{name}.range: num must be >= 1")
            vals = list(np.linspace(float(r["start"]), float(r["stop"]), int(r["num"])))
        else:
            raise SweepError(f"parameters.{name}: give values, factors or range")
        if not vals:
            raise SweepError(f"parameters.{name}: empty list of values")
        lo = float(v.min) if v.min is not None else -math.inf
        hi = float(v.max) if v.max is not None else math.inf
        for x in vals:
            if not (lo <= x <= hi) or not math.isfinite(x):
                raise SweepError(f"parameters.{name}: value {x} outside the variable's range [{lo}, {hi}]")
        axes[name] = vals
    map_axes = spec.get("axes", list(axes)[:2])
    for a in map_axes:
        if a not in axes:
            raise SweepError(f"axes: {a!r} is not a swept parameter")
    speeds = [float(s) for s in spec.get("speeds", [])] or [None]
    return {"scenario": scenario, "duration": spec.get("duration"), "observers": obs,
            "ctrl_profile": ctrl_profile, "plant_profile": plant_profile, "axes": axes,
            "map_axes": map_axes, "speeds": speeds}


def points(sw):
    names = list(sw["axes"])
    for obs in sw["observers"]:
        for speed in sw["speeds"]:
            for combo in itertools.product(*(sw["axes"][n] for n in names)):
                p = dict(zip(names, combo))
                key = hashlib.sha1(json.dumps([obs, speed, sorted(p.items())]).encode()).hexdigest()[:16]
                yield {"key": key, "observer": obs, "speed": speed, "params": p}


def run_point(point, base_run, ctrl_profile, plant_profile):
    """One co-simulation (runs on a Dask worker; FMUs are extracted once per worker process)."""
    t0 = time.time()
    run = dict(base_run)
    run["controller"] = {**ctrl_profile, **base_run["controller"], **point["params"],
                         "observer.kind": OBSERVERS[point["observer"]]}
    run["plant"] = {**plant_profile, **base_run["plant"]}
    if point["speed"] is not None:
        run["events"] = [[t, k, point["speed"] if k == "speed" else v] for t, k, v in base_run["events"]]
    row = {"key": point["key"], "observer": point["observer"],
           "speed_rpm": point["speed"] if point["speed"] is not None else "",
           "params": json.dumps(point["params"], sort_keys=True), "error": ""}
    try:
        tr = reproduce.cosimulate(run)
        s = reproduce.metrics(run, tr)[-1]
        finite = bool(np.all(np.isfinite(tr["n"])))
        row.update({
            "ok": finite, "locked": s["locked_fraction"] >= 0.99,
            "converged": s["convergence"] is not None,
            "convergence_ms": "" if s["convergence"] is None else s["convergence"] * 1e3,
            "fluctuation_rpm": s["fluctuation"], "speed_err_steady_rpm": s["max_speed_err_steady"],
            "angle_err_mean_rad": s["angle_err_mean"], "angle_err_max_rad": s["angle_err_max"],
        })
    except Exception as e:  # a diverged point is a result, not a crash of the sweep
        row.update({"ok": False, "locked": False, "converged": False, "error": str(e)[:200]})
    row["seconds"] = round(time.time() - t0, 3)
    return row


def read_done(path):
    if not os.path.isfile(path):
        return {}
    with open(path, newline="") as f:
        return {r["key"]: r for r in csv.DictReader(f)}


def maps(sw, rows, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ax_x, ax_y = (sw["map_axes"] + [None, None])[:2]
    if ax_y is None:
        return []
    xs, ys = sw["axes"][ax_x], sw["axes"][ax_y]
    written = []
    metrics = [("angle_err_max_rad", "steady angle error max [rad]", "viridis"),
               ("locked", "lock success (locked and converged)", "RdYlGn"),
               ("fluctuation_rpm", "steady speed fluctuation [r/min]", "magma")]
    for speed in sw["speeds"]:
        for key, label, cmap in metrics:
            fig, axs = plt.subplots(1, len(sw["observers"]), figsize=(4.6 * len(sw["observers"]), 4.2),
                                    squeeze=False)
            for j, obs in enumerate(sw["observers"]):
                grid = np.full((len(ys), len(xs)), np.nan)
                for r in rows:
                    sp = float(r["speed_rpm"]) if r["speed_rpm"] != "" else None
                    if r["observer"] != obs or sp != speed:
                        continue
                    p = json.loads(r["params"])
                    ix, iy = xs.index(p[ax_x]), ys.index(p[ax_y])
                    if key == "locked":
                        grid[iy, ix] = float(r["locked"] == "True" and r["converged"] == "True")
                    elif r[key] != "":
                        grid[iy, ix] = float(r[key])
                a = axs[0][j]
                im = a.imshow(grid, origin="lower", aspect="auto", cmap=cmap,
                              extent=(-0.5, len(xs) - 0.5, -0.5, len(ys) - 0.5),
                              vmin=0.0 if key == "locked" else None, vmax=1.0 if key == "locked" else None)
                a.set_xticks(range(len(xs)), [f"{x:.3g}" for x in xs], rotation=45)
                a.set_yticks(range(len(ys)), [f"{y:.3g}" for y in ys])
                a.set(title=obs, xlabel=ax_x, ylabel=ax_y)
                fig.colorbar(im, ax=a)
            sp = "" if speed is None else f" at {speed:g} r/min"
            fig.suptitle(f"{label}{sp} ({sw['scenario']}, plant = profile's true motor)")
            fig.tight_layout()
            name = f"map_{key}" + ("" if speed is None else f"_{speed:g}rpm") + ".png"
            fig.savefig(os.path.join(out, name), dpi=80)
            plt.close(fig)
            written.append(name)
    return written


def summary(sw, rows, out, elapsed, workers):
    L = ["# Robustness sweep", "",
         f"Scenario {sw['scenario']}, axes {', '.join(sw['map_axes'])}, {len(rows)} points, "
         f"{elapsed:.1f} s with {workers} worker(s).", "",
         "Stable = the observer is locked over the whole steady window and the speed converged into "
         "the 2 % band.", "",
         "| observer | speed [r/min] | points | stable | stable fraction | median angle error [rad] (stable points) |",
         "|---|---|---|---|---|---|"]
    for obs in sw["observers"]:
        for speed in sw["speeds"]:
            sel = [r for r in rows if r["observer"] == obs and
                   (float(r["speed_rpm"]) if r["speed_rpm"] != "" else None) == speed]
            st = [r for r in sel if r["locked"] == "True" and r["converged"] == "True"]
            med = np.median([float(r["angle_err_max_rad"]) for r in st]) if st else float("nan")
            L.append(f"| {obs} | {'' if speed is None else f'{speed:g}'} | {len(sel)} | {len(st)} | "
                     f"{len(st) / max(len(sel), 1):.2f} | {med:.5f} |")
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write("\n".join(L) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep")
    ap.add_argument("--scheduler", help="address of an existing Dask scheduler (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="LocalCluster workers")
    ap.add_argument("--out", default=None, help="output directory (default target/sweeps/<name>)")
    ap.add_argument("--max-points", type=int, default=None,
                    help="stop after this many new points (an interruption, for tests)")
    a = ap.parse_args(argv)
    try:
        sw = parse(a.sweep)
    except SweepError as e:
        print(f"sweep file refused: {e}", file=sys.stderr)
        return 2
    out = a.out or os.path.join(ROOT, "target", "sweeps", os.path.splitext(os.path.basename(a.sweep))[0])
    os.makedirs(out, exist_ok=True)
    results = os.path.join(out, "results.csv")
    done = read_done(results)
    every_point = list(points(sw))
    todo = [p for p in every_point if p["key"] not in done]
    if a.max_points is not None:
        todo = todo[:a.max_points]
    base = reproduce.reference_runs([sw["scenario"]], True)[0]
    if sw["duration"]:
        base["duration"] = float(sw["duration"])
    print(f"{len(every_point)} points, {len(done)} already done, {len(todo)} to run now", flush=True)
    start = time.time()
    workers = a.workers
    if todo:
        from dask.distributed import Client, LocalCluster, as_completed
        from tqdm import tqdm
        if a.scheduler:
            # Workers of an existing cluster need this repository (with target/fmu) at the same
            # path; the co-simulation module is shipped to them.
            client = Client(a.scheduler)
            client.upload_file(reproduce.__file__)
            workers = len(client.scheduler_info()["workers"])
        else:
            here = os.path.dirname(os.path.abspath(__file__))
            os.environ["PYTHONPATH"] = here + os.pathsep + os.environ.get("PYTHONPATH", "")
            cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        try:
            futures = [client.submit(run_point, p, base, sw["ctrl_profile"], sw["plant_profile"],
                                     key=f"point-{p['key']}", pure=False) for p in todo]
            new_file = not os.path.isfile(results)
            with open(results, "a", newline="") as f:
                w = csv.DictWriter(f, fieldnames=FIELDS)
                if new_file:
                    w.writeheader()
                for fut in tqdm(as_completed(futures), total=len(futures), unit="pt", mininterval=2.0):
                    w.writerow(fut.result())
                    f.flush()
        finally:
            client.close()
            if not a.scheduler:
                cluster.close()
    rows = list(read_done(results).values())
    elapsed = time.time() - start
    written = maps(sw, rows, out)
    summary(sw, rows, out, elapsed, workers)
    print(f"wrote {results} ({len(rows)} rows), {len(written)} maps, summary.md in {elapsed:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
