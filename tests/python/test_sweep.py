"""The sweep command on a LocalCluster: a 4-point sweep writes its result file and maps, resumes
after an interruption without recomputing or duplicating points, and bad sweep files are refused
before anything runs with a message naming the entry."""
import csv
import os
import subprocess
import sys

import pytest

import cosim

SWEEP = os.path.join(cosim.ROOT, "packaging", "sweep.py")
GOOD = """
scenario = "S1"
duration = 0.04
observers = ["IFSMO"]
speeds = [1000]
axes = ["motor.R_s", "motor.L_s"]
[parameters."motor.R_s"]
factors = [0.7, 1.3]
[parameters."motor.L_s"]
factors = [0.7, 1.3]
"""


def sweep(path, out, *extra):
    return subprocess.run([sys.executable, SWEEP, str(path), "--out", str(out), "--workers", "2", *extra],
                          capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})


def rows(out):
    with open(out / "results.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_four_points_resume_and_maps(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(GOOD)
    out = tmp_path / "out"
    r = sweep(spec, out, "--max-points", "2")  # interrupted after 2 points
    assert r.returncode == 0, r.stderr
    assert len(rows(out)) == 2
    r = sweep(spec, out)
    assert r.returncode == 0, r.stderr
    assert "2 already done, 2 to run" in r.stdout
    got = rows(out)
    assert len(got) == 4 and len({g["key"] for g in got}) == 4, "no duplicates"
    for name in ("map_angle_err_max_rad_1000rpm.png", "map_locked_1000rpm.png",
                 "map_fluctuation_rpm_1000rpm.png", "summary.md"):
        assert (out / name).stat().st_size > 0, name
    # ±30 % R_s and L_s at 1000 r/min: the IFSMO stays locked on the true plant (the S6 range of docs/design.md §7)
    assert all(g["locked"] == "True" and g["converged"] == "True" for g in got), got
    r = sweep(spec, out)  # nothing left to do
    assert "0 to run" in r.stdout and len(rows(out)) == 4


@pytest.mark.parametrize("patch,needle", [
    (('"motor.R_s"]', '"motor.R_x"]'), "parameters.motor.R_x"),
    (("factors = [0.7, 1.3]\n[parameters.\"motor.L_s\"]", "values = []\n[parameters.\"motor.L_s\"]"),
     "parameters.motor.R_s: empty"),
    (("factors = [0.7, 1.3]\n[parameters.\"motor.L_s\"]", "values = [-1.0]\n[parameters.\"motor.L_s\"]"),
     "parameters.motor.R_s: value -1.0 outside"),
    (('scenario = "S1"', 'scenario = "S99"'), "scenario = 'S99'"),
    (('observers = ["IFSMO"]', 'observers = ["KALMAN"]'), "observers: 'KALMAN'"),
])
def test_bad_sweep_files_are_refused(tmp_path, patch, needle):
    spec = tmp_path / "bad.toml"
    spec.write_text(GOOD.replace(*patch))
    out = tmp_path / "out"
    r = sweep(spec, out)
    assert r.returncode == 2
    assert needle in r.stderr, r.stderr
    assert not (out / "results.csv").exists(), "nothing ran"
