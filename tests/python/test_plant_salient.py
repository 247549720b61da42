"""SpmsmPlant.fmu with a salient rotor (parameters L_d, L_q; docs/plant.md "Salient rotor"):
the variables as declared (start 0 = "use L_s", L_s kept), the zero-voltage short circuit at a
held speed against its closed form in the rotor frame, and a negative L_q refused by name."""
import math
import os

import pytest

import cosim
from conftest import FMU_DIR

PLANT = os.path.join(FMU_DIR, "SpmsmPlant.fmu")
R_S, PSI_F, P = 0.205, 0.25, 4  # the FMU defaults (paper motor)
L_D, L_Q = 1e-4, 2e-4
W_M = 300.0  # rad/s, held by the largest inertia (1e6 kg m2: the speed moves by 2e-8 relative)


def test_inductance_variables_are_declared():
    unit = cosim.Unit(PLANT, "decl")
    try:
        for name in ("L_d", "L_q"):
            v = unit.vars[name]
            assert (v.causality, v.variability, v.unit) == ("parameter", "tunable", "H"), name
            assert float(v.start) == 0.0, name
        assert float(unit.vars["L_s"].start) == 1e-4
    finally:
        unit.close()


def short_circuit(t):
    """i_d, i_q at time t after the stator is shorted (u = 0) at electrical speed w from zero
    current, speed held: x' = A x + b, x(t) = x_inf - e^{At} x_inf, with e^{At} in closed form
    (A's eigenvalues -sigma +- j w_d)."""
    w = P * W_M
    a = [[-R_S / L_D, w * L_Q / L_D], [-w * L_D / L_Q, -R_S / L_Q]]
    den = R_S ** 2 + w ** 2 * L_D * L_Q
    x_inf = [-PSI_F * w ** 2 * L_Q / den, -PSI_F * w * R_S / den]
    sigma = 0.5 * R_S * (1 / L_D + 1 / L_Q)
    wd = math.sqrt(w ** 2 - 0.25 * R_S ** 2 * (1 / L_D - 1 / L_Q) ** 2)
    c, s = math.cos(wd * t), math.sin(wd * t) / wd
    e = [[math.exp(-sigma * t) * (c * (i == j) + s * (a[i][j] + sigma * (i == j))) for j in range(2)]
         for i in range(2)]
    return [x_inf[i] - e[i][0] * x_inf[0] - e[i][1] * x_inf[1] for i in range(2)]


@pytest.mark.parametrize("method", [1, 2, 3, 4])
def test_short_circuit_at_speed_is_the_closed_form(method):
    """Every integration method, 1 us sub-steps, 100 us steps over 3 ms at w_e = 1200 rad/s
    (the current swings to 1354 A): within 1e-7 of that peak (measured 1.6e-5 A, the same for
    every method: the speed's drift of 2e-8 under the braking torque, which the closed form
    leaves out)."""
    unit = cosim.Unit(PLANT, "sc", {"L_d": L_D, "L_q": L_Q, "omega0": W_M, "J": 1e6,
                                    "integration_method": method})
    try:
        s = unit.slave
        vout = [unit.vr(n) for n in ("i_a_true", "i_b_true", "theta_e")]
        s.setReal([unit.vr(n) for n in ("u_a", "u_b", "u_c")], [0.0, 0.0, 0.0])
        t, h, err, peak = 0.0, 100e-6, 0.0, 0.0
        for _ in range(30):
            s.doStep(t, h)
            t += h
            ia, ib, th = s.getReal(vout)
            alpha, beta = ia, (ia + 2 * ib) / math.sqrt(3)
            i_d = math.cos(th) * alpha + math.sin(th) * beta
            i_q = -math.sin(th) * alpha + math.cos(th) * beta
            want = short_circuit(t)
            err = max(err, math.hypot(i_d - want[0], i_q - want[1]))
            peak = max(peak, math.hypot(*want))
        print(f"method {method}: error {err:.2e} A of peak {peak:.1f} A")
        assert peak > 100.0, peak
        assert err < 1e-7 * peak, (err, peak)
    finally:
        unit.close()


def test_negative_l_q_is_refused_by_name():
    with pytest.raises(Exception) as e:
        cosim.Unit(PLANT, "bad", {"L_q": -1e-3})
    text = " ".join(str(m) for m in getattr(e.value, "fmu_messages", [])) + str(e.value)
    assert "L_q" in text, text
