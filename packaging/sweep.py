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
rerun skips the points already there, so an interrupted sweep resumes (and retries the points that
failed). Maps: DIR/map_<metric>.png (one panel per observer), summary: DIR/summary.md.

The workers (a LocalCluster's or an existing cluster's) get everything they run from here: the
co-simulation module packaging/fmpy_loop.py (Client.upload_file) and the two FMUs as bytes,
scattered once to every worker and extracted once per worker process (keyed by their SHA-256).
A worker needs the pinned Python packages (tests/python/requirements.txt), not this checkout.
A point that could not be run is a failed point: counted in summary.md with its first errors,
marked on the maps, and the command exits with status 1.
"""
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
import cli  # noqa: E402
import fmpy_loop  # noqa: E402  (the co-simulation a worker runs; it derives no path)
import reproduce  # noqa: E402  (the scenarios, from this checkout's reference binary)

ROOT = reproduce.ROOT
OBSERVERS = fmpy_loop.SWEEP_OBSERVERS
FIELDS = ["key", "observer", "speed_rpm", "params", "status", "ok", "locked", "converged",
          "convergence_ms", "fluctuation_rpm", "speed_err_steady_rpm", "angle_err_mean_rad",
          "angle_err_max_rad", "error", "seconds"]
FIRST_ERRORS = 5  # failed points listed in summary.md (stderr names the first)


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
    if not isinstance(obs, list):
        raise SweepError(f"observers: a list of {list(OBSERVERS)} is needed")
    for o in obs:
        if o not in OBSERVERS:
            raise SweepError(f"observers: {o!r} is not one of {list(OBSERVERS)}")
    ctrl_profile, plant_profile = load_profile(spec.get("profile", "paper"))
    params = spec.get("parameters", {})
    if not params:
        raise SweepError("[parameters]: no parameter to sweep")
    axes = {}
    settable = [n for n, v in variables.items() if v.causality == "parameter" and v.type == "Real"
                and v.variability in ("tunable", "fixed")]
    for name, entry in params.items():
        v = variables.get(name)
        if v is None or v.causality != "parameter":
            raise SweepError(f"parameters.{name}: not a parameter of IfsmoController; "
                             f"the closest: {cli.closest(name, settable)}")
        if v.variability != "tunable" and v.variability != "fixed":
            raise SweepError(f"parameters.{name}: cannot be set")
        if v.type != "Real":
            raise SweepError(f"parameters.{name}: only Real parameters can be swept (it is {v.type})")
        if not isinstance(entry, dict):
            raise SweepError(f"parameters.{name}: a table with values, factors or range is needed")
        try:
            if "values" in entry:
                vals = [float(x) for x in entry["values"]]
            elif "factors" in entry:
                base = ctrl_profile.get(name, float(v.start))
                vals = [base * float(x) for x in entry["factors"]]
            elif "range" in entry:
                r = entry["range"]
                if int(r.get("num", 0)) < 1:
                    raise SweepError(f"parameters.{name}.range: num must be >= 1")
                vals = [float(x) for x in np.linspace(float(r["start"]), float(r["stop"]), int(r["num"]))]
            else:
                raise SweepError(f"parameters.{name}: give values, factors or range")
        except (TypeError, ValueError, KeyError, AttributeError) as e:
            raise SweepError(f"parameters.{name}: values and factors are lists of numbers, range is "
                             f"{{start, stop, num}} ({type(e).__name__}: {e})")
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
            raise SweepError(f"axes: {a!r} is not a swept parameter; swept: {', '.join(axes)}")
    try:
        speeds = [float(s) for s in spec.get("speeds", [])] or [None]
        duration = None if spec.get("duration") is None else float(spec["duration"])
    except (TypeError, ValueError) as e:
        raise SweepError(f"speeds is a list of numbers (r/min) and duration a number (s): {e}")
    if duration is not None and not duration > 0:
        raise SweepError(f"duration = {duration}: must be > 0 (s)")
    return {"scenario": scenario, "duration": duration, "observers": obs,
            "ctrl_profile": ctrl_profile, "plant_profile": plant_profile, "axes": axes,
            "map_axes": map_axes, "speeds": speeds}


def points(sw):
    names = list(sw["axes"])
    for obs in sw["observers"]:
        for speed in sw["speeds"]:
            for combo in itertools.product(*(sw["axes"][n] for n in names)):
                p = dict(zip(names, combo))
                key = hashlib.sha1(json.dumps([obs, speed, sorted(p.items())]).encode()).hexdigest()[:16]
                yield {"key": key, "observer": obs, "speed": speed, "params": p,
                       "params_json": json.dumps(p, sort_keys=True)}


def read_rows(path):
    """The rows of results.csv by key (the last row of a key wins: a retried point)."""
    if not os.path.isfile(path):
        return {}
    with open(path, newline="") as f:
        rows = {r["key"]: r for r in csv.DictReader(f)}
    for r in rows.values():  # a file written before the status column: an error was a failure
        if not r.get("status"):
            r["status"] = "failed" if r.get("error") else "ok"
    return rows


def write_rows(path, rows):
    """results.csv with one row per point, in the columns of FIELDS (written atomically)."""
    with open(path + ".tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in FIELDS})
    os.replace(path + ".tmp", path)


def failed_row(point, error):
    """The row of a point whose task did not return (a worker lost, a task that could not run)."""
    return {"key": point["key"], "observer": point["observer"],
            "speed_rpm": point["speed"] if point["speed"] is not None else "",
            "params": point["params_json"], "status": "failed", "ok": False, "locked": False,
            "converged": False, "error": error[:300], "seconds": ""}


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
                failed = []
                for r in rows:
                    sp = float(r["speed_rpm"]) if r["speed_rpm"] != "" else None
                    if r["observer"] != obs or sp != speed:
                        continue
                    p = json.loads(r["params"])
                    ix, iy = xs.index(p[ax_x]), ys.index(p[ax_y])
                    if r["status"] == "failed":  # not run: no value, a cross
                        failed.append((ix, iy))
                    elif key == "locked":
                        grid[iy, ix] = float(r["locked"] == "True" and r["converged"] == "True")
                    elif r[key] != "":
                        grid[iy, ix] = float(r[key])
                a = axs[0][j]
                im = a.imshow(grid, origin="lower", aspect="auto", cmap=cmap,
                              extent=(-0.5, len(xs) - 0.5, -0.5, len(ys) - 0.5),
                              vmin=0.0 if key == "locked" else None, vmax=1.0 if key == "locked" else None)
                a.set_xticks(range(len(xs)), [f"{x:.3g}" for x in xs], rotation=45)
                a.set_yticks(range(len(ys)), [f"{y:.3g}" for y in ys])
                for ix, iy in failed:
                    a.text(ix, iy, "×", ha="center", va="center", color="red", fontsize=16)
                title = obs + (f" (× = {len(failed)} failed, not run)" if failed else "")
                a.set(title=title, xlabel=ax_x, ylabel=ax_y)
                fig.colorbar(im, ax=a)
            sp = "" if speed is None else f" at {speed:g} r/min"
            fig.suptitle(f"{label}{sp} ({sw['scenario']}, plant = profile's true motor)")
            fig.tight_layout()
            name = f"map_{key}" + ("" if speed is None else f"_{speed:g}rpm") + ".png"
            fig.savefig(os.path.join(out, name), dpi=80)
            plt.close(fig)
            written.append(name)
    return written


def describe(r):
    sp = f", {float(r['speed_rpm']):g} r/min" if r["speed_rpm"] != "" else ""
    return f"{r['observer']}{sp}, {r['params']}: {r['error']}"


def summary(sw, rows, out, elapsed, workers):
    failed = [r for r in rows if r["status"] == "failed"]
    L = ["# Robustness sweep", "",
         f"Scenario {sw['scenario']}, axes {', '.join(sw['map_axes'])}, {len(rows)} points, "
         f"{elapsed:.1f} s with {workers} worker(s).", ""]
    if failed:
        L += [f"**{len(failed)} of {len(rows)} points failed**: they could not be run, so they have no "
              "result; they are left out of the stable fractions, marked × on the maps, and a rerun "
              f"retries them. The first {min(len(failed), FIRST_ERRORS)}:", ""]
        L += [f"- {describe(r)}" for r in failed[:FIRST_ERRORS]]
        L.append("")
    else:
        L += ["All points ran (none failed).", ""]
    L += ["Stable = the observer is locked over the whole steady window and the speed converged into "
          "the 2 % band (a run the controller's supervision stopped is unstable).", "",
          "| observer | speed [r/min] | points | failed | stable | stable fraction (of the points run) "
          "| median angle error [rad] (stable points) |",
          "|---|---|---|---|---|---|---|"]
    for obs in sw["observers"]:
        for speed in sw["speeds"]:
            sel = [r for r in rows if r["observer"] == obs and
                   (float(r["speed_rpm"]) if r["speed_rpm"] != "" else None) == speed]
            bad = [r for r in sel if r["status"] == "failed"]
            st = [r for r in sel if r["status"] == "ok" and r["locked"] == "True" and r["converged"] == "True"]
            med = np.median([float(r["angle_err_max_rad"]) for r in st]) if st else float("nan")
            ran = len(sel) - len(bad)
            frac = f"{len(st) / ran:.2f}" if ran else "n/a"
            L.append(f"| {obs} | {'' if speed is None else f'{speed:g}'} | {len(sel)} | {len(bad)} | "
                     f"{len(st)} | {frac} | {med:.5f} |")
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write("\n".join(L) + "\n")


def connect(a):
    """The Dask client: the cluster at --scheduler, or a LocalCluster of --workers processes."""
    from dask.distributed import Client, LocalCluster
    if not a.scheduler:
        cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        return Client(cluster), cluster
    try:
        client = Client(a.scheduler, timeout=a.connect_timeout)
    except (OSError, ValueError, TypeError) as e:
        raise cli.UsageError(f"--scheduler {a.scheduler}: no Dask scheduler answered there within "
                             f"{a.connect_timeout:g} s ({type(e).__name__}: {e}); give the address "
                             "a `dask scheduler` prints, tcp://HOST:PORT")
    try:
        client.wait_for_workers(1, timeout=a.connect_timeout)
    except Exception:
        client.close()
        raise cli.UsageError(f"--scheduler {a.scheduler}: the scheduler has no worker after "
                             f"{a.connect_timeout:g} s; start one with `dask worker {a.scheduler}`")
    return client, None


def run_points(client, todo, base, sw, results):
    """Submit every point and append its row to results.csv as it finishes."""
    from dask.distributed import as_completed
    from tqdm import tqdm
    # the code and the FMUs travel with the work: the module is uploaded, the FMUs are sent
    # once to every worker as bytes (in a list: scatter would take a dict for {key: data})
    try:
        client.upload_file(fmpy_loop.__file__)
    except Exception as e:  # a worker without NumPy, say: the module does not import there
        raise cli.UsageError(f"the workers could not load packaging/fmpy_loop.py ({type(e).__name__}: {e}); "
                             "a worker needs the packages of tests/python/requirements.txt")
    fmus = client.scatter([fmpy_loop.fmu_blob(os.path.join(reproduce.FMU_DIR, f"{m}.fmu"))
                           for m in ("IfsmoController", "SpmsmPlant")], broadcast=True, hash=False)
    futures = {client.submit(fmpy_loop.sweep_point, p, base, sw["ctrl_profile"], sw["plant_profile"],
                             *fmus, key=f"point-{p['key']}", pure=False): p for p in todo}
    with open(results, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
        for fut in tqdm(as_completed(futures), total=len(futures), unit="pt", mininterval=2.0):
            try:
                row = fut.result()
            except Exception as e:  # the task itself did not return
                row = failed_row(futures[fut], f"{type(e).__name__}: {e}")
            w.writerow(row)
            f.flush()


def main(argv=None):
    ap = cli.Parser(prog="sweep", description=__doc__.splitlines()[0])
    ap.add_argument("sweep", help="the sweep file (TOML)")
    ap.add_argument("--scheduler", help="address of an existing Dask scheduler, tcp://HOST:PORT "
                    "(default: a LocalCluster)")
    ap.add_argument("--workers", type=cli.integer(1), default=os.cpu_count() or 1, help="LocalCluster workers")
    ap.add_argument("--out", default=None, help="output directory (default target/sweeps/<name>)")
    ap.add_argument("--max-points", type=cli.integer(0), default=None,
                    help="stop after this many new points (an interruption, for tests)")
    ap.add_argument("--connect-timeout", type=cli.number("time in seconds", 0, strict=True), default=30.0,
                    help="seconds to wait for the scheduler at --scheduler and its first worker")
    a = ap.parse_args(argv)
    try:
        sw = parse(a.sweep)
    except SweepError as e:
        raise cli.UsageError(f"sweep file refused: {e}")
    out = a.out or os.path.join(ROOT, "target", "sweeps", os.path.splitext(os.path.basename(a.sweep))[0])
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as e:
        raise cli.UsageError(f"--out {out}: cannot make this directory ({e.strerror}); give a directory path")
    results = os.path.join(out, "results.csv")
    every_point = list(points(sw))
    wanted = {p["key"] for p in every_point}
    # one row per point of this sweep file; a failed point is run again
    kept = [r for r in read_rows(results).values() if r["key"] in wanted]
    write_rows(results, kept)
    done = {r["key"] for r in kept if r["status"] != "failed"}
    todo = [p for p in every_point if p["key"] not in done]
    if a.max_points is not None:
        todo = todo[:a.max_points]
    base = reproduce.reference_runs([sw["scenario"]], True)[0]
    if sw["duration"]:
        base["duration"] = sw["duration"]
    print(f"{len(every_point)} points, {len(done)} already done, {len(todo)} to run now", flush=True)
    start = time.time()
    workers = a.workers
    if todo:
        client, cluster = connect(a)
        try:
            workers = len(client.nthreads())
            run_points(client, todo, base, sw, results)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    rows = list(read_rows(results).values())
    write_rows(results, rows)
    elapsed = time.time() - start
    written = maps(sw, rows, out)
    summary(sw, rows, out, elapsed, workers)
    failed = [r for r in rows if r["status"] == "failed"]
    print(f"wrote {results} ({len(rows)} rows), {len(written)} maps, summary.md in {elapsed:.1f} s")
    if failed:
        print(f"sweep: {len(failed)} of {len(rows)} points failed (not run; see {os.path.join(out, 'summary.md')}); "
              f"first: {describe(failed[0])}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(cli.run("sweep", main))
