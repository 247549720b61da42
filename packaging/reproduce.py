"""Reproduce the paper's simulation results by co-simulating IfsmoController.fmu with
SpmsmPlant.fmu through FMPy, and write target/report/ (report.md, report.html, PNG plots,
CSV traces).

The scenarios (docs/design.md §7) and the in-process reference metrics come from the Rust binary
`reference` (one JSON object per run), so both masters run the same definitions. The metrics of
the FMPy runs are computed here from the FMPy traces, independently of the Rust code.

Usage: python packaging/reproduce.py [--quick] [--jobs N] [--out DIR] [--scenarios S1,S2,...]
                                    [--csv-every N]
"""
import os
import sys
import time
from multiprocessing import Pool

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cli  # noqa: E402
# the runs (also what packaging/sweep.py takes from here: ROOT, FMU_DIR, reference_runs)
from repro_run import (FMU_DIR, ROOT, ablation_runs, auto_runs, job, realistic_runs,  # noqa: E402,F401
                       reference_runs, sign_runs, table3_runs)
from repro_plots import plot_compare, plot_noise, plot_run, plot_steady  # noqa: E402
from repro_report import write_report  # noqa: E402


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
