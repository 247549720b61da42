"""Gates off through the two FMUs (docs/flying-start.md): the controller's pwm_enable wired to
the plant's, a 400 W servo from its nameplate with the realistic-10k profile on the switched
plant. Disabled at half speed the plant's true currents die out and the rotor coasts; enabled
again the drive catches the turning rotor (startup_phase = catch, never align) and is back at
the reference."""
import json
import math
import os

import cosim

RPM = 60.0 / (2.0 * math.pi)
T = 100e-6
MOTOR = os.path.join(cosim.ROOT, "packaging", "motors", "servo-400w-estun.json")
PROFILE = os.path.join(cosim.ROOT, "packaging", "profiles", "realistic-10k.json")
CATCH, ALIGN = 7, 1


def units():
    with open(MOTOR) as f:
        m = json.load(f)
    with open(PROFILE) as f:
        prof = json.load(f)
    ctrl = dict(prof)
    ctrl.update({k: v for k, v in m["controller"].items() if k != "u_dc"})
    plant = dict(m["plant"])
    plant.update({"inverter.model": 2, "inverter.u_dc": m["controller"]["u_dc"],
                  "inverter.f_pwm": 1.0 / T, "inverter.dead_time": 1e-6,
                  "integration_step": T / 10, "theta0": 2.5})
    c = cosim.Unit(os.path.join(cosim.FMU_DIR, "IfsmoController.fmu"), "controller", ctrl)
    p = cosim.Unit(os.path.join(cosim.FMU_DIR, "SpmsmPlant.fmu"), "plant", plant)
    return c, p, m


def test_disabled_motor_coasts_and_is_caught_again():
    c, p, m = units()
    try:
        cs, ps = c.slave, p.slave
        w_ref = 0.5 * m["controller"]["motor.n_rated"]
        c_in = [c.vr(n) for n in ("i_a", "i_b", "i_c", "u_dc", "speed_ref")]
        c_out = [c.vr(n) for n in ("duty_a", "duty_b", "duty_c")]
        c_enable, c_pwm, c_phase = c.vr("enable"), c.vr("pwm_enable"), c.vr("startup_phase")
        p_in = [p.vr(n) for n in ("duty_a", "duty_b", "duty_c")]
        p_pwm = p.vr("pwm_enable")
        p_out = [p.vr(n) for n in ("i_a", "i_b", "i_c", "omega_m")]
        p_true = [p.vr(n) for n in ("i_a_true", "i_b_true", "i_c_true")]
        duty, pwm = [0.5] * 3, True
        rec = []
        t_off, t_on, t_end = 1.5, 1.6, 2.6
        for k in range(int(round(t_end / T))):
            t = k * T
            y = ps.getReal(p_out)
            cs.setReal(c_in, [y[0], y[1], y[2], m["controller"]["u_dc"], w_ref])
            cs.setBoolean([c_enable], [not (t_off <= t < t_on)])
            cs.doStep(t, T)
            ps.setReal(p_in, duty)
            ps.setBoolean([p_pwm], [pwm])
            ps.doStep(t, T)
            duty = cs.getReal(c_out)
            pwm = cs.getBoolean([c_pwm])[0]
            phase = cs.getInteger([c_phase])[0]
            i_true = max(abs(x) for x in ps.getReal(p_true))
            rec.append((t + T, ps.getReal(p_out)[3], i_true, pwm, phase))
        before = [r for r in rec if t_off - 0.05 <= r[0] < t_off]
        off = [r for r in rec if t_off + 5e-3 <= r[0] < t_on]
        on = [r for r in rec if r[0] >= t_on]
        assert all(abs(r[1] / w_ref - 1) < 0.02 for r in before)
        # gates off: no pwm, no current once the diodes have commutated, the rotor coasting
        assert not any(r[3] for r in off)
        assert max(r[2] for r in off) == 0.0
        assert abs(off[-1][1] / before[-1][1] - 1) < 1e-3
        # enabled again: caught, not aligned, never below half the speed, back at the reference
        phases = {r[4] for r in on}
        assert CATCH in phases and ALIGN not in phases, phases
        assert min(r[1] for r in on) > 0.5 * w_ref
        assert all(abs(r[1] / w_ref - 1) < 0.02 for r in on[-500:])
    finally:
        c.close()
        p.close()
