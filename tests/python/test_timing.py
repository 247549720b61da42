"""Timing semantics of docs/design.md §5 and the initialization-mode values, through raw ctypes."""
import ctypes
import math

import pytest

from conftest import IDS
from fmi2raw import OK, WARNING, Instance, RawFMU

T_S = 1e-6


@pytest.fixture(scope="module")
def raw(unzipped, md):
    return {i: RawFMU(unzipped[i], md[i].coSimulation.modelIdentifier) for i in IDS}


@pytest.fixture
def new(raw, md):
    made = []

    def make(mid, **kw):
        inst = Instance(raw[mid], md[mid].guid, **kw)
        made.append(inst)
        return inst

    yield make
    for inst in made:
        inst.free()


def test_step_size_not_a_multiple_of_ts(new, vr):
    """h = 2.5 T_s, then 0.3/0.3/0.4 T_s: each step processes the sample instants in [t, t+h),
    so with inputs held the result equals h = T_s step by step."""
    C = vr["IfsmoController"]
    a, b = new("IfsmoController", name="a"), new("IfsmoController", name="b")
    a.init()
    b.init()
    vin = [C[x] for x in ("i_a", "i_b", "i_c", "speed_ref")]
    out = [C[x] for x in ("u_a", "u_b", "theta_est", "speed_est", "e_alpha_est")]
    for x in (a, b):
        assert x.set_real(vin, [3.0, -1.0, -2.0, 50.0]) == OK
    # (a first step other than control.Ts is warned about, once per instance: test_errors.py)
    assert a.step(0.0, 2.5 * T_S) == WARNING
    assert a.step(2.5 * T_S, 2.5 * T_S) == OK
    for k in range(5):
        assert b.step(k * T_S, T_S) == OK
    assert a.real(out) == b.real(out)
    # sub-sample steps: nothing new until a sample instant is inside [t, t+h)
    assert a.step(5 * T_S, 0.3 * T_S) == OK          # contains t_5: sample 5 runs
    after_first = a.real(out)
    assert a.step(5.3 * T_S, 0.3 * T_S) == OK        # no sample instant
    assert a.real(out) == after_first
    assert a.step(5.6 * T_S, 0.4 * T_S) == OK        # [5.6, 6.0): none either
    assert a.real(out) == after_first
    assert b.step(5 * T_S, T_S) == OK
    assert a.real(out) == b.real(out)


def test_long_run_with_accumulated_float_time(new):
    """A master that adds h to t in floating point (t_start = 1000 s) stays within the
    communication-point tolerance; the FMU counts samples by integer."""
    inst = new("IfsmoController")
    inst.init(start=1000.0)
    t = 1000.0
    for _ in range(2000):
        assert inst.step(t, T_S) == OK, inst.last_error()
        t += T_S


def test_status_queries(new, raw):
    inst = new("SpmsmPlant")
    inst.init()
    for k in range(3):
        assert inst.step(k * T_S, T_S) == OK
    v, b = ctypes.c_double(), ctypes.c_int(7)
    assert raw["SpmsmPlant"].fmi2GetRealStatus(inst.c, 2, ctypes.byref(v)) == OK
    assert v.value == pytest.approx(3 * T_S, rel=1e-12)
    assert raw["SpmsmPlant"].fmi2GetBooleanStatus(inst.c, 3, ctypes.byref(b)) == OK
    assert b.value == 0


def test_plant_long_step_is_integrated_in_sub_steps(new, vr):
    """h = 1 ms with integration_step = 1 us: the plant splits the step; free spinning
    (psi_f = 0) advances theta_e by p * omega0 * h."""
    P = vr["SpmsmPlant"]
    inst = new("SpmsmPlant")
    inst.init(reals={P["omega0"]: 10.0, P["psi_f"]: 0.0})
    assert inst.step(0.0, 1e-3) == OK
    assert inst.real([P["theta_e"]])[0] == pytest.approx(4 * 10.0 * 1e-3, abs=1e-12)


# Regression: in Initialization Mode the outputs reflect the parameters set so far (the plant's
# theta_e/omega_m follow theta0/omega0, declared as their InitialUnknowns dependencies).
def test_initial_unknowns_consistent_in_initialization_mode(new, vr):
    P = vr["SpmsmPlant"]
    inst = new("SpmsmPlant")
    assert inst.setup() == OK and inst.enter() == OK
    assert inst.set_real([P["theta0"], P["omega0"]], [1.0, 5.0]) == OK
    in_init = inst.real([P["theta_e"], P["omega_m"]])
    assert inst.exit() == OK
    after = inst.real([P["theta_e"], P["omega_m"]])
    assert after == pytest.approx([1.0, 5.0])            # correct after exit (passes)
    assert in_init == pytest.approx([1.0, 5.0]), in_init
