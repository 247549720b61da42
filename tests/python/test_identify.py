"""Self-commissioning through the FMUs (FMPy): packaging/commission runs IfsmoController.fmu with
startup.mode = identify against SpmsmPlant.fmu set up as a zoo motor, given only the pole pairs,
i_rated and n_rated; the identified values are checked against the plant's, the written profile
against the controller's tuned.* outputs' names, and a rotor without flux must fail with its
message instead of producing values."""

import json
import os
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "packaging"))
import commission  # noqa: E402

PLANT = os.path.join(ROOT, "target", "fmu", "SpmsmPlant.fmu")


def motor(name):
    with open(os.path.join(ROOT, "packaging", "motors", name + ".json")) as f:
        return json.load(f)


def args(m, out, plant_extra=()):
    c, p = m["controller"], m["plant"]
    a = [PLANT, "--out", str(out), "--u-dc", str(c["u_dc"]), "--ts", "1e-4"]
    for k in ("motor.pole_pairs", "motor.i_rated", "motor.n_rated"):
        a += ["--controller", f"{k}={c[k]}"]
    for k in ("R_s", "L_s", "psi_f", "pole_pairs", "J", "B"):
        a += ["--param", f"{k}={p[k]}"]
    a += ["--param", "theta0=1.0", "--param", "integration_step=1e-5"]
    for x in plant_extra:
        a += ["--param", x]
    return a


@pytest.mark.parametrize("name", ["bldc-24v", "servo-400w-estun"])
def test_identifies_a_zoo_motor_through_both_fmus(name, tmp_path):
    m = motor(name)
    assert commission.main(args(m, tmp_path)) == 0
    with open(tmp_path / "profile.json") as f:
        prof = json.load(f)
    p = m["plant"]
    for key, truth, tol in [("motor.R_s", p["R_s"], 0.05), ("motor.L_s", p["L_s"], 0.05),
                            ("motor.psi_f", p["psi_f"], 0.03), ("motor.J", p["J"], 0.25)]:
        assert abs(prof[key] - truth) <= tol * truth, (key, prof[key], truth)
    assert prof["tuning.mode"] == "manual" and prof["startup.mode"] == "if_ramp"
    assert prof["observer.k"] > 0 and prof["current_ctrl.kp"] > 0
    report = (tmp_path / "commission.md").read_text()
    for v in ("R_s", "L_d", "L_q", "psi_f", "J"):
        assert f"| {v} |" in report, v
    assert "identification done" in report
    # the supply is judged by the identified flux and the u_dc of the run, once it is known
    # (the controller writes u_dc as Rust prints a float: 24, not 24.0)
    assert f"identification done: the identified motor at u_dc = {m['controller']['u_dc']:g}" in report


def test_rotor_without_flux_fails_with_its_message(tmp_path):
    m = motor("servo-400w-estun")
    assert commission.main(args(m, tmp_path, ["psi_f=1e-7"])) == 1
    assert not (tmp_path / "profile.json").exists()
    report = (tmp_path / "commission.md").read_text()
    assert "EMF too small to measure" in report
    assert "did not finish" in report


def test_identifies_the_blanking_time_behind_a_switched_inverter(tmp_path):
    """The 24 V motor behind the plant's switched inverter (10 kHz, 1 us of blanking, a 12-bit
    ADC over +-2 i_max with 2 LSB rms of noise), the controller told neither the blanking time
    nor the motor data: the blanking time within 5 %, every value within its bounds, and the
    profile carries the time and its compensation."""
    m = motor("bldc-24v")
    lsb = 4 * 1.35 * m["controller"]["motor.i_rated"] / 4096
    a = args(m, tmp_path, ["inverter.model=2", f"inverter.u_dc={m['controller']['u_dc']}",
                           "inverter.dead_time=1e-6", f"sensor.lsb={lsb}",
                           f"sensor.noise_rms={2 * lsb}"])
    a += ["--controller", "control.dead_time_comp=1"]
    assert commission.main(a) == 0
    with open(tmp_path / "profile.json") as f:
        prof = json.load(f)
    assert abs(prof["control.dead_time"] - 1e-6) <= 0.05e-6, prof["control.dead_time"]
    assert prof["control.dead_time_comp"] is True
    p = m["plant"]
    for key, truth, tol in [("motor.R_s", p["R_s"], 0.05), ("motor.L_s", p["L_s"], 0.05),
                            ("motor.psi_f", p["psi_f"], 0.03), ("motor.J", p["J"], 0.25)]:
        assert abs(prof[key] - truth) <= tol * truth, (key, prof[key], truth)
    assert "| dead_time |" in (tmp_path / "commission.md").read_text()
