"""The sweep on a real Dask cluster: a `dask scheduler` and `dask worker` processes of the pinned
venv, started on a free loopback port in a temporary directory that is not this checkout (no
PYTHONPATH either), so the workers can reach neither the repository nor its target/fmu. A small
sweep through --scheduler must give the same rows as the LocalCluster run, and the workers must
have run the FMUs they were sent (their extraction cache is keyed by the FMUs' SHA-256). A point
that cannot run is counted, shown and makes the command exit 1."""
import csv
import hashlib
import importlib.util
import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

import cosim

sys.path.insert(0, os.path.join(cosim.ROOT, "packaging"))
import fmpy_loop  # noqa: E402

SWEEP = os.path.join(cosim.ROOT, "packaging", "sweep.py")


def spec(observers, parameters):
    """A sweep file: S1 shortened to 40 ms at 1000 r/min; parameters = {name: (kind, list)}."""
    lines = ['scenario = "S1"', "duration = 0.04", f"observers = {json.dumps(observers)}",
             "speeds = [1000]", f"axes = {json.dumps(list(parameters))}"]
    for name, (kind, values) in parameters.items():
        lines += [f'[parameters."{name}"]', f"{kind} = {json.dumps(values)}"]
    return "\n".join(lines) + "\n"


SWEEP_TOML = spec(["IFSMO", "FSMO"], {"motor.R_s": ("factors", [0.7, 1.3]), "motor.L_s": ("factors", [0.8, 1.2])})
# pll.lambda_min above pll.lambda0 (6000 rad/s, the FMU's default, which the paper profile keeps)
# is refused by the controller at initialization: that point cannot run.
FAILING = spec(["IFSMO"], {"pll.lambda_min": ("values", [200.0, 20000.0]), "motor.R_s": ("factors", [1.0])})
DASK = os.path.join(os.path.dirname(sys.executable), "dask")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(procs):
    """SIGTERM to each process group started here (scheduler, worker nanny and its children),
    SIGKILL after 20 s."""
    for p in reversed(procs):
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in reversed(procs):
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    from dask.distributed import Client
    wd = tmp_path_factory.mktemp("cluster")
    assert not str(wd).startswith(cosim.ROOT)
    port = free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    procs = []
    log = open(wd / "cluster.log", "w")
    try:
        procs.append(subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--no-dashboard"], cwd=wd, env=env, stdout=log,
                                      stderr=subprocess.STDOUT, start_new_session=True))
        procs.append(subprocess.Popen([DASK, "worker", addr, "--nworkers", "2", "--nthreads", "1",
                                       "--no-dashboard", "--local-directory", str(wd / "scratch")],
                                      cwd=wd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                      start_new_session=True))
        with Client(addr, timeout=60) as c:
            c.wait_for_workers(2, timeout=120)
            # the workers have no checkout: neither the module nor this working directory
            assert set(c.run(importlib.util.find_spec, "fmpy_loop").values()) == {None}
            assert all(not d.startswith(cosim.ROOT) for d in c.run(os.getcwd).values())
        yield addr
    finally:
        stop(procs)
        log.close()


def sweep(path, out, *extra):
    return subprocess.run([sys.executable, SWEEP, str(path), "--out", str(out), *extra],
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "MPLBACKEND": "Agg"})


def rows(out):
    with open(out / "results.csv", newline="") as f:
        return {r["key"]: r for r in csv.DictReader(f)}


def test_cluster_sweep_equals_local_cluster(cluster, tmp_path):
    from dask.distributed import Client
    path = tmp_path / "s.toml"
    path.write_text(SWEEP_TOML)
    t0 = time.time()
    r = sweep(path, tmp_path / "remote", "--scheduler", cluster)
    remote_s = time.time() - t0
    assert r.returncode == 0, r.stderr[-3000:]
    r = sweep(path, tmp_path / "local", "--workers", "2")
    assert r.returncode == 0, r.stderr[-3000:]
    remote, local = rows(tmp_path / "remote"), rows(tmp_path / "local")
    assert len(remote) == 8 and remote.keys() == local.keys()
    for key, a in remote.items():
        b = local[key]
        assert a["status"] == "ok" and a["error"] == "", a
        assert {k: v for k, v in a.items() if k != "seconds"} == {k: v for k, v in b.items() if k != "seconds"}
    # ±30 % R_s, ±20 % L_s at 1000 r/min: both observers stay locked on the true plant
    assert all(a["locked"] == "True" and a["converged"] == "True" for a in remote.values()), remote
    assert "All points ran (none failed)." in (tmp_path / "remote" / "summary.md").read_text()
    # the workers ran the FMUs they were sent: their extraction caches hold the content hashes
    sha = {hashlib.sha256(open(os.path.join(cosim.FMU_DIR, f"{m}.fmu"), "rb").read()).hexdigest()
           for m in ("IfsmoController", "SpmsmPlant")}
    with Client(cluster, timeout=30) as c:
        cached = c.run(fmpy_loop.cached)
    assert set().union(*cached.values()) == sha and all(set(v) <= sha for v in cached.values()), (cached, sha)
    print(f"cluster sweep of 8 points: {remote_s:.1f} s")


def test_failed_point_is_counted_shown_and_fails_the_command(cluster, tmp_path):
    path = tmp_path / "f.toml"
    path.write_text(FAILING)
    out = tmp_path / "out"
    r = sweep(path, out, "--scheduler", cluster)
    assert r.returncode == 1, (r.stdout[-2000:], r.stderr[-2000:])
    assert "sweep: 1 of 2 points failed" in r.stderr, r.stderr
    got = rows(out)
    failed = [g for g in got.values() if g["status"] == "failed"]
    ran = [g for g in got.values() if g["status"] == "ok"]
    assert len(failed) == 1 and len(ran) == 1, got
    assert '"pll.lambda_min": 20000.0' in failed[0]["params"], failed
    # the error is the controller's own reason
    assert "pll.lambda_min = 20000 is invalid: it must be <= pll.lambda0 = 6000" in failed[0]["error"], failed
    md = (out / "summary.md").read_text()
    assert "**1 of 2 points failed**" in md and failed[0]["error"][:60] in md, md
    assert "| IFSMO | 1000 | 2 | 1 | 1 | 1.00 |" in md, md  # the point that ran is stable
    assert (out / "map_locked_1000rpm.png").stat().st_size > 0
    # a rerun retries the failed point only (and it fails again: the parameters are refused)
    r = sweep(path, out, "--scheduler", cluster)
    assert r.returncode == 1 and "1 already done, 1 to run now" in r.stdout, r.stdout
    assert len(rows(out)) == 2
