"""Each parameter profile of packaging/profiles (docs/design.md §6) loads into the FMUs as FMPy start
values and runs the drive in closed loop to its speed, locked, with an accurate angle."""
import json
import os

import numpy as np
import pytest

import cosim

PROFILES = os.path.join(cosim.ROOT, "packaging", "profiles")


def load(name):
    with open(os.path.join(PROFILES, name)) as f:
        return json.load(f)


@pytest.mark.parametrize("profile,speed,duration,angle_tol", [
    # paper: T_s = 1 µs; digital-10k: T_s = 100 µs, so a longer run costs fewer samples.
    ("paper", 1000.0, 0.04, 0.01),
    # digital-10k starts with if_ramp (align, I/f, handover: closed loop from 0.18 s) and meets
    # the issue-5 target of 0.2° = 0.0035 rad (measured 0.00084 rad in S7a).
    ("digital-10k", 1000.0, 0.3, 0.0035),
    ("low-voltage", 1000.0, 0.06, 0.01),
])
def test_profile_runs(profile, speed, duration, angle_tol):
    ctrl = load(f"{profile}.json")
    plant = load(f"{profile}.plant.json")
    u_dc = ctrl.pop("u_dc", 300.0)
    r = cosim.closed_loop([(0.0, "speed", speed)], duration, controller_params=ctrl,
                          plant_params=plant, u_dc=u_dc)
    last = r["t"] > duration - 0.01
    assert np.all(np.isfinite(r["n"]))
    assert abs(np.mean(r["n"][last]) - speed) < 0.02 * speed, np.mean(r["n"][last])
    err = np.max(np.abs(cosim.wrap_pi(r["theta_est"] - r["theta"])[last]))
    assert err < angle_tol, f"{profile}: steady angle error {err} rad"
    assert r["locked"][-1] == 1.0


def test_paper_profile_is_the_default_with_manual_gains():
    # the FMU's defaults are the paper's motor with auto tuning; the paper profile selects
    # Table 2's gains, which are the manual parameters' defaults
    assert load("paper.json") == {"tuning.mode": "manual"}
    assert load("paper.plant.json") == {}
