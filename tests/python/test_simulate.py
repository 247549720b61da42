"""Each FMU alone through fmpy.simulate_fmu, with inputs from a structured numpy array.

FMPy uses `output_interval` as the Co-Simulation communication step (step_size is ignored for
CS), so output_interval = 1 us here: one fmi2DoStep per controller sample / plant step.
"""
import math

import numpy as np
import pytest
from fmpy import simulate_fmu

H = 1e-6  # communication step = T_s = plant integration step


def inputs(names, values, t_end):
    dtype = [("time", np.float64)] + [(n, np.float64) for n in names]
    return np.array([(0.0, *values), (t_end, *values)], dtype=dtype)


def sim(path, stop, **kw):
    return simulate_fmu(path, stop_time=stop, output_interval=H, **kw)


def test_plant_locked_rotor_current_rises_to_u_over_r(fmu_path):
    """theta0 = 0, u along alpha: the current is pure d-axis, so no torque; J huge besides.
    i_alpha(t) = (u/R)(1 - exp(-t R/L)) exactly for the held voltage (RL circuit)."""
    R, L, stop = 0.205, 1e-4, 3e-3
    u_a, u_b, u_c = 10.0, -5.0, -5.0           # u_alpha = 10 V, u_beta = 0
    res = sim(fmu_path["SpmsmPlant"], stop,
              start_values={"J": 1e6, "R_s": R, "L_s": L},
              input=inputs(["u_a", "u_b", "u_c", "load_torque"], [u_a, u_b, u_c, 0.0], stop),
              output=["i_a", "i_b", "i_c", "theta_e", "omega_m", "torque"])
    t = res["time"]
    assert len(t) == round(stop / H) + 1
    assert np.allclose(np.diff(t), H, rtol=1e-9, atol=1e-15)
    for n in ("i_a", "i_b", "i_c", "theta_e", "omega_m", "torque"):
        assert np.all(np.isfinite(res[n])), n
    expected = 10.0 / R * (1.0 - np.exp(-t * R / L))
    # RK4 at h = 1 us on tau = 0.49 ms: local error ~ (h/tau)^5 / 120, far below 1e-6 A.
    assert np.max(np.abs(res["i_a"] - expected)) < 1e-6
    assert np.max(np.abs(res["i_b"] + expected / 2)) < 1e-6
    assert np.max(np.abs(res["i_a"] + res["i_b"] + res["i_c"])) < 1e-9
    assert np.max(np.abs(res["omega_m"])) < 1e-9
    assert np.max(np.abs(res["torque"])) < 1e-6


def test_plant_free_spinning_without_magnet_flux(fmu_path):
    """u = 0, psi_f = 0, B = 0: no EMF, no current, no torque, so the rotor keeps omega0 and
    theta_e advances at p * omega0."""
    omega0, p, theta0, stop = 10.0, 4, 0.3, 0.02
    res = sim(fmu_path["SpmsmPlant"], stop,
              start_values={"psi_f": 0.0, "B": 0.0, "omega0": omega0, "theta0": theta0},
              input=inputs(["u_a", "u_b", "u_c", "load_torque"], [0.0] * 4, stop),
              output=["i_a", "theta_e", "omega_m", "torque"])
    t = res["time"]
    assert np.all(res["omega_m"] == pytest.approx(omega0, abs=1e-12))
    assert np.max(np.abs(res["i_a"])) < 1e-12
    th = res["theta_e"]
    assert np.all((th >= 0) & (th < 2 * math.pi))
    err = np.angle(np.exp(1j * (th - (theta0 + p * omega0 * t))))
    assert np.max(np.abs(err)) < 1e-9


def test_plant_short_circuit_dissipates_energy(fmu_path):
    """u = 0 with the magnet: a shorted winding. With this machine the electromechanical mode is
    underdamped (zeta ~ 0.3), so the speed is not monotonic, but the stored energy
    E = J w^2 / 2 + (3/2) L |i_ab|^2 / 2 (amplitude-invariant Clarke) can only decrease:
    dE/dt = -(3/2) R |i_ab|^2 <= 0."""
    omega0, stop, J, L, R = 10.0, 3e-3, 0.0015, 1e-4, 0.205
    res = sim(fmu_path["SpmsmPlant"], stop, start_values={"omega0": omega0},
              input=inputs(["u_a", "u_b", "u_c", "load_torque"], [0.0] * 4, stop),
              output=["i_a", "i_b", "omega_m", "torque"])
    w, ia, ib = res["omega_m"], res["i_a"], res["i_b"]
    assert np.all(np.isfinite(w)) and np.all(np.isfinite(ia)) and np.all(np.isfinite(ib))
    i_alpha, i_beta = ia, (ia + 2 * ib) / math.sqrt(3)
    e = 0.5 * J * w ** 2 + 0.75 * L * (i_alpha ** 2 + i_beta ** 2)
    assert e[0] == pytest.approx(0.5 * J * omega0 ** 2)
    assert np.all(np.diff(e) <= 1e-12 * e[0])
    assert e[-1] < 0.1 * e[0]
    # Dissipated power integrates to the energy lost (trapezoid; RK4 makes this tight).
    p_loss = 1.5 * R * (i_alpha ** 2 + i_beta ** 2)
    lost = np.sum(0.5 * (p_loss[1:] + p_loss[:-1])) * H
    assert lost == pytest.approx(e[0] - e[-1], rel=1e-4)


def test_controller_alone_bounded_voltages(fmu_path):
    """speed_ref = 1000 r/min and zero measured currents (open loop): the PIs wind up, but the
    command stays finite, within the linear SVPWM limit u_dc/sqrt(3), duties in [0, 1]."""
    stop, u_dc = 2e-3, 300.0
    res = sim(fmu_path["IfsmoController"], stop,
              input=inputs(["i_a", "i_b", "i_c", "u_dc", "speed_ref"],
                           [0.0, 0.0, 0.0, u_dc, 1000 * 2 * math.pi / 60], stop),
              output=["u_a", "u_b", "u_c", "u_alpha", "u_beta", "duty_a", "duty_b", "duty_c",
                      "theta_est", "speed_est", "i_q_ref", "observer_locked"])
    names = ["u_a", "u_b", "u_c", "u_alpha", "u_beta", "duty_a", "duty_b", "duty_c",
             "theta_est", "speed_est", "i_q_ref"]
    for n in names:
        assert np.all(np.isfinite(res[n])), n
    mag = np.hypot(res["u_alpha"], res["u_beta"])
    assert np.max(mag) <= u_dc / math.sqrt(3) * (1 + 1e-9)
    assert np.max(mag) > 1.0          # it does command something
    for d in ("duty_a", "duty_b", "duty_c"):
        assert np.all((res[d] >= 0.0) & (res[d] <= 1.0)), d
    assert np.all(np.abs(res["u_a"] + res["u_b"] + res["u_c"]) < 1e-9)
    assert np.all((res["theta_est"] >= 0) & (res["theta_est"] < 2 * math.pi))
    assert np.all(np.abs(res["i_q_ref"]) <= 100.0 + 1e-9)   # speed_ctrl.i_max
    # t = 0: nothing has been computed yet (outputs are the last completed sample).
    assert res["u_a"][0] == 0.0


def test_controller_disabled_outputs_zero_voltage(fmu_path):
    stop = 5e-4
    inp = np.array([(0.0, 10.0, -5.0, -5.0, 100.0, 0.0), (stop, 10.0, -5.0, -5.0, 100.0, 0.0)],
                   dtype=[("time", float), ("i_a", float), ("i_b", float), ("i_c", float),
                          ("speed_ref", float), ("enable", float)])
    res = sim(fmu_path["IfsmoController"], stop, input=inp,
              output=["u_a", "u_b", "u_c", "observer_locked", "startup_phase"])
    assert np.all(res["u_a"] == 0.0) and np.all(res["u_b"] == 0.0) and np.all(res["u_c"] == 0.0)
    assert not np.any(res["observer_locked"])
