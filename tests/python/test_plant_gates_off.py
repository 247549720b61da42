"""SpmsmPlant.fmu with its gates off (input pwm_enable, docs/plant.md "Gates off: the diode
bridge"): through FMPy, the currents of a running motor die out through the diodes within the
commutation bound and stay exactly zero while the line-to-line back-EMF is below the bus, the
rotor coasting; re-enabled, the plant is driven again. Through raw ctypes: the input's start
value, any nonzero fmi2Boolean read as true, a NaN input still refused with the gates off, and a
gates-off FMU state (also serialised) continuing bit for bit."""
import ctypes
import math
import os
import struct

import pytest

import cosim
from conftest import FMU_DIR
from fmi2raw import ERROR, OK, Instance, RawFMU

# the FMU defaults: the paper motor on 300 V
R_S, L_S, PSI_F, P, U_DC = 0.205, 1e-4, 0.25, 4, 300.0
W_M = 100.0  # rad/s: sqrt(3)*psi_f*p*w_m = 173 V < U_DC
T = 100e-6
I_Q = 30.0


def feed_forward(theta, w_m):
    """Phase voltages for i_d = 0, i_q = I_Q in the steady state at the angle of the middle of
    the next step."""
    we = P * w_m
    ud, uq = -we * L_S * I_Q, R_S * I_Q + we * PSI_F
    th = theta + 0.5 * we * T
    ua, ub = ud * math.cos(th) - uq * math.sin(th), ud * math.sin(th) + uq * math.cos(th)
    return [ua, -0.5 * ua + math.sqrt(3) / 2 * ub, -0.5 * ua - math.sqrt(3) / 2 * ub]


def test_gates_off_currents_die_out_and_the_rotor_coasts():
    unit = cosim.Unit(os.path.join(FMU_DIR, "SpmsmPlant.fmu"), "gates_off",
                      {"omega0": W_M, "J": 1e3})
    try:
        s = unit.slave
        vin = [unit.vr(n) for n in ("u_a", "u_b", "u_c")]
        vout = [unit.vr(n) for n in ("i_a_true", "i_b_true", "i_c_true", "theta_e", "omega_m")]
        en = unit.vr("pwm_enable")
        assert s.getBoolean([en]) == [True]
        t = 0.0
        for _ in range(100):  # 10 ms = 20 L/R: the current settles
            y = s.getReal(vout)
            s.setReal(vin, feed_forward(y[3], y[4]))
            s.doStep(t, T)
            t += T
        y = s.getReal(vout)
        i_max = max(abs(x) for x in y[:3])
        assert i_max > 0.9 * I_Q, y
        # gates off: the commands are ignored, the currents commutate into the DC link
        s.setBoolean([en], [False])
        s.setReal(vin, [50.0, -25.0, -25.0])
        e_hat = PSI_F * P * W_M
        t_up = 2 * L_S * i_max / (U_DC - math.sqrt(3) * e_hat)  # docs/plant.md
        h, t_zero = 1e-6, None
        for k in range(1, 201):
            s.doStep(t, h)
            t += h
            y = s.getReal(vout)
            if t_zero is None and y[:3] == [0.0, 0.0, 0.0]:
                t_zero = k * h
            if t_zero is not None:
                assert y[:3] == [0.0, 0.0, 0.0], (k, y)
        assert t_zero is not None and t_zero <= t_up + h, (t_zero, t_up)
        # the coast: no torque, no friction, no load: the speed stays
        w = s.getReal([unit.vr("omega_m")])[0]
        for _ in range(50):
            s.doStep(t, T)
            t += T
        assert s.getReal(vout[:3]) == [0.0, 0.0, 0.0]
        assert abs(s.getReal([unit.vr("omega_m")])[0] - w) <= 1e-12 * w
        # re-enabled: the feed-forward drives the current again
        s.setBoolean([en], [True])
        for _ in range(100):
            y = s.getReal(vout)
            s.setReal(vin, feed_forward(y[3], y[4]))
            s.doStep(t, T)
            t += T
        assert max(abs(x) for x in s.getReal(vout[:3])) > 0.9 * I_Q
    finally:
        unit.close()


@pytest.fixture(scope="module")
def raw(unzipped, md):
    return RawFMU(unzipped["SpmsmPlant"], md["SpmsmPlant"].coSimulation.modelIdentifier)


def test_pwm_enable_through_the_raw_interface(raw, md, vr):
    """Start value true; fmi2SetBoolean takes any nonzero value as true (a Boolean has no bad
    value, so the plant's bad-input check has nothing to refuse in it); with the gates off a NaN
    input is refused as before; a gates-off state in mid-commutation (in memory and serialised)
    continues bit for bit."""
    V = vr["SpmsmPlant"]
    inst = Instance(raw, md["SpmsmPlant"].guid, name="gates_raw")
    try:
        inst.init(reals={V["omega0"]: 300.0, V["J"]: 1e-3})  # sqrt(3)*e = 520 V: rectifying
        n = 1
        vb = (ctypes.c_uint * n)(V["pwm_enable"])
        out = (ctypes.c_int * n)()
        assert raw.fmi2GetBoolean(inst.c, vb, n, out) == OK and out[0] == 1
        vin = [V["u_a"], V["u_b"], V["u_c"]]
        for k in range(50):
            u = feed_forward(*inst.real([V["theta_e"], V["omega_m"]]))
            assert inst.set_real(vin, u) == OK
            assert inst.step(k * T, T) == OK
        assert inst.set_real(vin, [0.0, 0.0, 0.0]) == OK
        two = (ctypes.c_int * n)(2)
        assert raw.fmi2SetBoolean(inst.c, vb, n, two) == OK
        assert raw.fmi2GetBoolean(inst.c, vb, n, out) == OK and out[0] == 1
        assert inst.set_boolean([V["pwm_enable"]], [False]) == OK
        assert raw.fmi2GetBoolean(inst.c, vb, n, out) == OK and out[0] == 0
        assert inst.set_real([V["u_b"]], [float("nan")]) == ERROR
        assert "u_b" in inst.last_error() and "not a finite number" in inst.last_error()
        outs = [V[x] for x in ("i_a_true", "i_b_true", "i_c_true", "omega_m", "torque")]
        t = 50 * T
        for k in range(7):  # into the commutation (1 us steps)
            assert inst.step(t + k * 1e-6, 1e-6) == OK
        t += 7e-6
        st, s = inst.get_state()
        assert st == OK
        data = inst.serialize(s)

        def run(t0):
            rec = []
            for k in range(300):
                assert inst.step(t0 + k * 1e-6, 1e-6) == OK, inst.messages[-3:]
                rec.append(struct.pack("<5d", *inst.real(outs)))
            return rec

        first = run(t)
        assert any(x != 0.0 for x in struct.unpack("<5d", first[0])[:3])
        # rectifying: the braking torque is negative, the rotor slows
        w = [struct.unpack("<5d", r)[3] for r in first]
        assert w[-1] < w[0]
        assert inst.set_state(s) == OK
        assert run(t) == first
        st, s2 = inst.deserialize(data)
        assert st == OK, inst.messages[-3:]
        assert inst.set_state(s2) == OK
        assert run(t) == first
        inst.free_state(s)
        inst.free_state(s2)
    finally:
        inst.free()

