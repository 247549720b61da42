"""Each observer of the ablation (docs/observers.md) is selectable through the FMU's start values
and drives the paper's motor to 1000 r/min: the IFSMO, its linear surface (chi = 0), its sign
switching, the sign IFSMO with the fixed PLL (= the sign FSMO), the sign FSMO with the
normalised PLL (= the sign IFSMO), the saturated FSMO, SMO+LPF."""
import numpy as np
import pytest

import cosim

VARIANTS = {
    "IFSMO": {},
    "IFSMO_chi0": {"observer.ifsmo_surface": "linear"},
    "IFSMO_sign": {"observer.ifsmo_switch": "sign"},
    "IFSMO_sign_fixed_pll": {"observer.ifsmo_switch": "sign", "pll.select": "fixed"},
    "FSMO_sign_normalised_pll": {"observer.kind": "FSMO", "observer.fsmo_switch": "sign",
                                 "pll.select": "normalised"},
    "FSMO_sign": {"observer.kind": "FSMO", "observer.fsmo_switch": "sign"},
    "FSMO": {"observer.kind": "FSMO"},
    "SMO_LPF": {"observer.kind": "SMO_LPF"},
}
DURATION = 0.03


@pytest.fixture(scope="module")
def runs():
    return {k: cosim.closed_loop([(0.0, "speed", 1000.0)], DURATION,
                                 controller_params={"tuning.mode": "manual", **v}, record_every=10)
            for k, v in VARIANTS.items()}


@pytest.mark.parametrize("name", VARIANTS)
def test_variant_runs_to_speed_with_a_sound_angle(runs, name):
    r = runs[name]
    last = r["t"] > DURATION - 0.005
    assert np.all(np.isfinite(r["n"]))
    # within 5 % of the speed and 3 degrees of angle: every variant works in ideal conditions;
    # the chattering of the sign variants is up to 0.5 degrees here (report, ablation table)
    assert abs(np.mean(r["n"][last]) - 1000.0) < 50.0, np.mean(r["n"][last])
    err = np.max(np.abs(cosim.wrap_pi(r["theta_est"] - r["theta"])[last]))
    assert err < np.radians(3.0), (name, err)


def test_the_switches_act(runs):
    # each selection changes the run; sgn(s) = sgn(i_err), so the sign IFSMO with the fixed PLL is
    # the sign FSMO and the sign FSMO with the normalised PLL is the sign IFSMO, bit for bit
    def same(a, b):
        return all(np.array_equal(runs[a][k], runs[b][k]) for k in ("n", "theta_est", "e_alpha"))
    assert same("IFSMO_sign_fixed_pll", "FSMO_sign")
    assert same("FSMO_sign_normalised_pll", "IFSMO_sign")
    names = ["IFSMO", "IFSMO_chi0", "IFSMO_sign", "FSMO_sign", "FSMO", "SMO_LPF"]
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not same(a, b), (a, b)
