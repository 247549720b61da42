"""Table 3's start rows with the table3 profile (packaging/profiles/table3.json: auto tuning from
the nameplate with J, speed observer, current- and jerk-limited start reference;
docs/speed-observer.md) through FMPy: the paper's motor, ideal inverter, T_s = 1 µs, direct start.
Bounds are the paper's (Table 3): into the 2 % band within 5 ms at 1000 r/min and 7 ms at
100 r/min, the speed estimate within 2 and 0.55 r/min of the true speed during the start."""
import json
import os

import numpy as np
import pytest

import cosim

PROFILES = os.path.join(cosim.ROOT, "packaging", "profiles")


def load(name):
    with open(os.path.join(PROFILES, name)) as f:
        return json.load(f)


@pytest.mark.parametrize("speed,conv_ms,err_rpm", [(1000.0, 5.0, 2.0), (100.0, 7.0, 0.55)])
def test_table3_start(speed, conv_ms, err_rpm):
    duration = 0.04
    r = cosim.closed_loop([(0.0, "speed", speed)], duration, controller_params=load("table3.json"),
                          plant_params=load("table3.plant.json"))
    outside = np.abs(r["n"] - speed) > 0.02 * speed
    # first time from which the speed stays in the 2 % band to the end
    conv = r["t"][np.nonzero(outside)[0][-1] + 1] if outside.any() else r["t"][0]
    start = r["t"] <= duration - 0.020  # before the steady window
    err = np.max(np.abs(r["n_est"] - r["n"])[start])
    assert conv * 1e3 <= conv_ms, f"{speed} r/min: convergence {conv * 1e3:.3f} ms"
    assert err <= err_rpm, f"{speed} r/min: max |n_est - n| in the start {err:.3f} r/min"
    assert r["locked"][-1] == 1.0
