"""Error paths of the C boundary, through raw ctypes (fmi2raw.py).

Every refused call must return fmi2Error, log a message naming what was wrong, and leave the
instance as it was (docs/design.md §5, docs/conventions.md, src/fmi2/glue/).
"""
import math
import re

import pytest

from conftest import IDS
from fmi2raw import ERROR, OK, WARNING, Callbacks, Instance, RawFMU, fmi2CoSimulation

T_S = 1e-6
RPM = 60.0 / (2.0 * math.pi)


@pytest.fixture(scope="module")
def raw(unzipped, md):
    return {i: RawFMU(unzipped[i], md[i].coSimulation.modelIdentifier) for i in IDS}


@pytest.fixture
def new(raw, md):
    """new(mid, **kw) -> Instance with the right GUID; all are freed after the test."""
    made = []

    def make(mid, guid=None, **kw):
        inst = Instance(raw[mid], md[mid].guid if guid is None else guid, **kw)
        made.append(inst)
        return inst

    yield make
    for inst in made:
        inst.free()


@pytest.fixture(scope="module")
def C(vr):
    return vr["IfsmoController"]


@pytest.fixture(scope="module")
def P(vr):
    return vr["SpmsmPlant"]


def ctrl_inputs(k):
    """Synthetic, deterministic measured currents and speed reference for sample k."""
    th = 2e-3 * k
    return [3.0 * math.cos(th), 3.0 * math.cos(th - 2.0944), 3.0 * math.cos(th + 2.0944), 300.0,
            500.0 / RPM]


CTRL_IN = ("i_a", "i_b", "i_c", "u_dc", "speed_ref")
CTRL_OUT = ("u_a", "u_b", "u_c", "theta_est", "speed_est", "e_alpha_est", "e_beta_est", "i_q")


def run_ctrl(inst, C, k0, n, hook=None):
    """n controller steps from sample k0 with ctrl_inputs; returns the outputs after each."""
    vin = [C[x] for x in CTRL_IN]
    vout = [C[x] for x in CTRL_OUT]
    out = []
    for k in range(k0, k0 + n):
        if hook:
            hook(k)
        assert inst.set_real(vin, ctrl_inputs(k)) == OK, inst.messages
        assert inst.step(k * T_S, T_S) == OK, inst.messages
        out.append(inst.real(vout))
    return out


def loop(ctrl, plant, C, P, k0, n, rpm=1000.0):
    """n samples of the Jacobi closed loop from sample k0 (both instances at k0 T_s)."""
    ci = [C[x] for x in CTRL_IN]
    co = [C[x] for x in CTRL_OUT]
    pi = [P[x] for x in ("u_a", "u_b", "u_c", "load_torque")]
    po = [P[x] for x in ("i_a", "i_b", "i_c", "theta_e", "omega_m")]
    rows = []
    for k in range(k0, k0 + n):
        y = plant.real(po)
        u = ctrl.real(co)
        assert ctrl.set_real(ci, [y[0], y[1], y[2], 300.0, rpm / RPM]) == OK
        assert plant.set_real(pi, [u[0], u[1], u[2], 0.0]) == OK
        assert ctrl.step(k * T_S, T_S) == OK, ctrl.messages
        assert plant.step(k * T_S, T_S) == OK, plant.messages
        rows.append(ctrl.real(co) + plant.real(po))
    return rows


# ---------------------------------------------------------------------------------------------
# Instantiation
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("mid", IDS)
def test_wrong_guid_refused_and_named(new, md, mid):
    bad = "{00000000-1111-2222-3333-444444444444}"
    inst = new(mid, guid=bad)
    assert inst.c is None
    msgs = inst.errors()
    assert msgs, "a refused fmi2Instantiate must log why"
    assert any("wrong GUID" in m and bad in m for m in msgs), msgs
    assert any(md[mid].guid in m for m in msgs), msgs     # and the expected one


@pytest.mark.parametrize("mid", IDS)
def test_null_guid_refused(raw, mid):
    msgs = []
    inst = Instance.__new__(Instance)  # build by hand: guid = NULL
    from fmi2raw import make_logger
    logger = make_logger(msgs)
    cb = Callbacks(logger=logger)
    from ctypes import byref
    c = raw[mid].fmi2Instantiate(b"x", fmi2CoSimulation, None, None, byref(cb), 0, 1)
    assert c is None
    assert any("GUID is NULL" in m[3] for m in msgs), msgs
    del inst


@pytest.mark.parametrize("mid", IDS)
def test_null_callbacks_or_logger_refused_without_crash(new, mid):
    assert new(mid, callbacks=None).c is None
    assert new(mid, callbacks=Callbacks()).c is None          # logger == NULL


@pytest.mark.parametrize("mid", IDS)
def test_empty_instance_name_and_model_exchange_refused(raw, md, new, mid):
    inst = new(mid, name="")
    assert inst.c is None
    assert any("instance name" in m for m in inst.errors()), inst.messages
    from ctypes import byref
    from fmi2raw import make_logger
    msgs = []
    lg = make_logger(msgs)
    cb = Callbacks(logger=lg)
    c = raw[mid].fmi2Instantiate(b"me", 0, md[mid].guid.encode(), None, byref(cb), 0, 1)
    assert c is None
    assert any("Co-Simulation" in m[3] for m in msgs), msgs


def test_null_instance_and_free_null_are_harmless(raw):
    for mid in IDS:
        r = raw[mid]
        r.fmi2FreeInstance(None)
        assert r.fmi2DoStep(None, 0.0, T_S, 1) == ERROR
        assert r.fmi2EnterInitializationMode(None) == ERROR
        assert r.fmi2Reset(None) == ERROR


def test_two_instances_are_independent(new, C):
    a, b = new("IfsmoController", name="a"), new("IfsmoController", name="b")
    a.init(reals={C["motor.R_s"]: 0.3})
    b.init()
    assert a.real([C["motor.R_s"]]) == [0.3]
    assert b.real([C["motor.R_s"]]) == [0.205]


# ---------------------------------------------------------------------------------------------
# State machine
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("mid", IDS)
def test_do_step_before_initialization_is_illegal(new, mid):
    inst = new(mid)
    assert inst.step(0.0, T_S) == ERROR
    assert "illegal call in state" in inst.last_error(), inst.messages
    assert "fmi2DoStep" in inst.last_error()
    assert inst.setup(0.0) == OK
    assert inst.enter() == OK
    assert inst.step(0.0, T_S) == ERROR
    assert "illegal call in state" in inst.last_error()
    assert inst.exit() == OK
    assert inst.step(0.0, T_S) == OK         # refused calls changed nothing
    assert inst.exit() == ERROR              # ExitInitializationMode twice
    assert "illegal call in state" in inst.last_error()


# ---------------------------------------------------------------------------------------------
# Value references and values
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("mid", IDS)
def test_unknown_value_reference_named(new, mid):
    inst = new(mid)
    inst.init()
    assert inst.set_real([999], [1.0]) == ERROR
    assert "unknown value reference 999 for type Real" in inst.last_error(), inst.messages
    st, _ = inst.get_real([12345])
    assert st == ERROR
    assert "unknown value reference 12345" in inst.last_error()
    assert inst.set_integer([998], [1]) == ERROR
    assert "998" in inst.last_error() and "Integer" in inst.last_error()


def test_errors_are_logged_with_logging_off(new):
    inst = new("SpmsmPlant", logging_on=False)
    inst.init()
    assert inst.messages == []                  # no chatter with logging off ...
    assert inst.set_real([999], [1.0]) == ERROR
    assert [m[1] for m in inst.messages] == [ERROR]   # ... but the error is reported
    assert inst.messages[0][2] == "logStatusError"


def test_wrong_type_and_output_refused(new, C):
    inst = new("IfsmoController")
    inst.init()
    assert inst.set_real([C["enable"]], [1.0]) == ERROR      # a Boolean through SetReal
    assert "enable" in inst.last_error() and "Boolean" in inst.last_error()
    assert inst.set_real([C["u_a"]], [1.0]) == ERROR         # an output
    assert "u_a" in inst.last_error() and "output" in inst.last_error()


def test_mixed_valid_invalid_set_writes_nothing(new, C):
    inst = new("IfsmoController")
    inst.init()
    assert inst.set_real([C["speed_ref"]], [5.0]) == OK
    assert inst.set_real([C["speed_ref"], C["u_dc"], 999], [7.0, 200.0, 1.0]) == ERROR
    assert "999" in inst.last_error()
    assert inst.real([C["speed_ref"], C["u_dc"]]) == [5.0, 300.0]
    # valid references, one bad value: nothing written either
    assert inst.set_real([C["speed_ref"], C["i_a"]], [7.0, float("nan")]) == ERROR
    assert inst.real([C["speed_ref"], C["i_a"]]) == [5.0, 0.0]
    # parameters after initialization: a valid R_s together with an invalid L_s
    assert inst.set_real([C["motor.R_s"], C["motor.L_s"]], [0.5, -1.0]) == ERROR
    assert inst.real([C["motor.R_s"], C["motor.L_s"]]) == [0.205, 1e-4]


def test_nan_input_refused_and_state_untouched(new, C):
    """A NaN i_a is refused (fmi2Error naming i_a); the instance then runs on exactly like one
    that never saw it (bit-identical outputs)."""
    a, b = new("IfsmoController", name="saw_nan"), new("IfsmoController", name="clean")
    a.init()
    b.init()
    refused = []

    def poison(k):
        if k in (100, 150):
            for bad in (float("nan"), float("inf"), -float("inf")):
                st = a.set_real([C["i_a"]], [bad])
                refused.append((st, a.last_error()))

    out_a = run_ctrl(a, C, 0, 300, hook=poison)
    out_b = run_ctrl(b, C, 0, 300)
    assert len(refused) == 6
    for st, msg in refused:
        assert st == ERROR
        assert "i_a" in msg and "not a finite number" in msg, msg
    assert out_a == out_b                # exact equality of every float
    assert all(math.isfinite(x) for row in out_a for x in row)


def test_nan_plant_input_refused(new, P):
    inst = new("SpmsmPlant")
    inst.init()
    assert inst.set_real([P["u_b"]], [float("nan")]) == ERROR
    assert "u_b" in inst.last_error() and "not a finite number" in inst.last_error()
    assert inst.step(0.0, T_S) == OK
    assert all(math.isfinite(x) for x in inst.real([P["i_a"], P["omega_m"]]))


def _limit(msg, word):
    m = re.search(word + r" (\S+)", msg)
    assert m, msg
    return float(m.group(1))


@pytest.mark.parametrize("mid,name", [("IfsmoController", "motor.L_s"), ("SpmsmPlant", "L_s")])
def test_negative_inductance_refused_naming_the_limit(new, vr, mid, name):
    v = vr[mid]
    inst = new(mid)
    assert inst.setup() == OK and inst.enter() == OK
    assert inst.set_real([v[name]], [-1e-4]) == ERROR
    msg = inst.last_error()
    assert name in msg and "-0.0001" in msg and "below its minimum" in msg, msg
    assert _limit(msg, "minimum") == 1e-9
    assert inst.set_real([v[name]], [0.0]) == ERROR
    assert inst.real([v[name]]) == [1e-4]
    assert inst.exit() == OK
    # tunable: the same check after initialization
    assert inst.set_real([v[name]], [-1.0]) == ERROR
    assert name in inst.last_error()
    assert inst.real([v[name]]) == [1e-4]
    assert inst.step(0.0, T_S) == OK


def test_out_of_range_enumeration_refused(new, C):
    inst = new("IfsmoController")
    assert inst.setup() == OK and inst.enter() == OK
    assert inst.set_integer([C["observer.kind"]], [7]) == ERROR
    assert "observer.kind" in inst.last_error() and "IFSMO" in inst.last_error()


def test_fixed_parameters_refused_after_initialization(new, C):
    inst = new("IfsmoController")
    assert inst.setup() == OK and inst.enter() == OK
    assert inst.set_integer([C["observer.kind"]], [2]) == OK    # fine before exit
    assert inst.exit() == OK
    assert inst.set_real([C["control.Ts"]], [2e-6]) == ERROR
    assert "control.Ts" in inst.last_error() and "is a fixed parameter" in inst.last_error()
    assert inst.set_integer([C["observer.kind"]], [1]) == ERROR
    assert "observer.kind" in inst.last_error() and "fixed parameter" in inst.last_error()
    assert inst.real([C["control.Ts"]]) == [1e-6]
    assert inst.get_integer([C["observer.kind"]]) == (OK, [2])
    # tunable parameters are accepted
    assert inst.set_real([C["observer.k"]], [210.0]) == OK
    assert inst.step(0.0, T_S) == OK


# ---------------------------------------------------------------------------------------------
# fmi2DoStep arguments
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("mid", IDS)
def test_do_step_bad_step_size(new, mid):
    inst = new(mid)
    inst.init()
    for h in (0.0, -T_S, float("nan"), float("inf")):
        assert inst.step(0.0, h) == ERROR, h
        assert "communicationStepSize" in inst.last_error()
    assert inst.step(0.0, T_S) == OK


@pytest.mark.parametrize("mid", IDS)
def test_do_step_wrong_communication_point(new, mid):
    inst = new(mid)
    inst.init()
    assert inst.step(T_S, T_S) == ERROR
    assert "does not match" in inst.last_error(), inst.messages
    assert inst.step(0.0, T_S) == OK
    assert inst.step(0.0, T_S) == ERROR          # the same step twice
    assert inst.step(T_S * (1 + 1e-9), T_S) == OK   # within the tolerance


@pytest.mark.parametrize("mid", IDS)
def test_step_past_stop_time(new, mid):
    inst = new(mid)
    inst.init(stop=10 * T_S)
    assert inst.step(0.0, 20 * T_S) == ERROR
    assert "passes the stop time" in inst.last_error()
    for k in range(10):
        assert inst.step(k * T_S, T_S) == OK, inst.messages
    assert inst.step(10 * T_S, T_S) == ERROR
    assert "stop time" in inst.last_error()


def test_start_time_offset(new, C):
    """t_start != 0: the first communication point is t_start."""
    inst = new("IfsmoController")
    inst.init(start=0.5)
    assert inst.step(0.0, T_S) == ERROR
    assert inst.step(0.5, T_S) == OK


# ---------------------------------------------------------------------------------------------
# Reset and FMU state
# ---------------------------------------------------------------------------------------------

def test_reset_then_normal_run(new, C):
    inst = new("IfsmoController")
    inst.init(reals={C["motor.R_s"]: 0.3})
    first = run_ctrl(inst, C, 0, 200)
    assert inst.raw.fmi2Terminate(inst.c) == OK
    assert inst.raw.fmi2Reset(inst.c) == OK
    assert inst.step(200 * T_S, T_S) == ERROR        # back in Instantiated
    assert inst.setup() == OK and inst.enter() == OK
    assert inst.real([C["motor.R_s"]]) == [0.205]     # start values restored
    assert inst.set_real([C["motor.R_s"]], [0.3]) == OK
    assert inst.exit() == OK
    assert run_ctrl(inst, C, 0, 200) == first
    # Reset straight from StepComplete works too
    assert inst.raw.fmi2Reset(inst.c) == OK
    inst.init(reals={C["motor.R_s"]: 0.3})
    assert run_ctrl(inst, C, 0, 200) == first


def test_fmu_state_get_set_and_serialize_round_trip(new, C, P):
    ctrl, plant = new("IfsmoController"), new("SpmsmPlant")
    ctrl.init()
    plant.init()
    loop(ctrl, plant, C, P, 0, 1500)
    st_c, s_c = ctrl.get_state()
    st_p, s_p = plant.get_state()
    assert st_c == OK and st_p == OK and s_c.value and s_p.value
    ref = loop(ctrl, plant, C, P, 1500, 400)
    # Set/Get state: the same steps again, bit for bit
    assert ctrl.set_state(s_c) == OK and plant.set_state(s_p) == OK
    assert loop(ctrl, plant, C, P, 1500, 400) == ref
    # Serialize, free, deserialize, set
    buf_c, buf_p = ctrl.serialize(s_c), plant.serialize(s_p)
    assert ctrl.free_state(s_c) == OK and s_c.value is None
    assert ctrl.free_state(s_c) == OK                     # freeing NULL again is harmless
    assert plant.free_state(s_p) == OK
    st, d_c = ctrl.deserialize(buf_c)
    assert st == OK, ctrl.messages
    st, d_p = plant.deserialize(buf_p)
    assert st == OK, plant.messages
    # serialize(deserialize(b)) == b: the byte format holds the whole state
    assert ctrl.serialize(d_c) == buf_c and plant.serialize(d_p) == buf_p
    assert ctrl.set_state(d_c) == OK and plant.set_state(d_p) == OK
    assert loop(ctrl, plant, C, P, 1500, 400) == ref
    assert ctrl.free_state(d_c) == OK and plant.free_state(d_p) == OK
    # ... and into a fresh pair of instances
    c2, p2 = new("IfsmoController", name="c2"), new("SpmsmPlant", name="p2")
    st, e_c = c2.deserialize(buf_c)
    assert st == OK
    st, e_p = p2.deserialize(buf_p)
    assert st == OK
    assert c2.set_state(e_c) == OK and p2.set_state(e_p) == OK
    assert loop(c2, p2, C, P, 1500, 400) == ref
    assert c2.free_state(e_c) == OK and p2.free_state(e_p) == OK


@pytest.mark.parametrize("mid", IDS)
def test_bad_serialized_state_refused(new, md, mid):
    inst = new(mid)
    inst.init()
    inst.step(0.0, T_S)
    st, s = inst.get_state()
    assert st == OK
    buf = inst.serialize(s)
    assert inst.free_state(s) == OK
    cases = {
        "truncated by 1": buf[:-1],
        "half": buf[: len(buf) // 2],
        "header only": buf[:12],
        "one extra byte": buf + b"\0",
        "flipped byte in the middle": buf[: len(buf) // 2] + bytes([buf[len(buf) // 2] ^ 0x40])
        + buf[len(buf) // 2 + 1:],
        "flipped checksum": buf[:-1] + bytes([buf[-1] ^ 1]),
        "wrong magic": b"X" + buf[1:],
        "zeros": bytes(len(buf)),
    }
    for what, data in cases.items():
        st, s2 = inst.deserialize(data)
        assert st == ERROR, what
        assert s2.value is None, what
        assert "fmi2DeSerializeFMUstate" in inst.last_error(), what
    st, s2 = inst.deserialize(b"", size=0)
    assert st == ERROR
    # another FMU's state is refused (GUID)
    other = [i for i in IDS if i != mid][0]
    o = new(other)
    o.init()
    st, so = o.get_state()
    obuf = o.serialize(so)
    assert o.free_state(so) == OK
    st, s3 = inst.deserialize(obuf)
    assert st == ERROR and s3.value is None
    assert "GUID" in inst.last_error() or "magic" in inst.last_error(), inst.messages
    # after all that the instance still works
    assert inst.step(T_S, T_S) == OK


def test_percent_in_instance_name_is_harmless(new, C):
    name = "%s%n%s"
    inst = new("IfsmoController", name=name)
    assert inst.c is not None
    inst.init()
    assert inst.set_real([999], [1.0]) == ERROR
    assert inst.step(5.0, T_S) == ERROR
    assert inst.raw.fmi2SetDebugLogging(inst.c, 1, 0, None) == OK
    run_ctrl(inst, C, 0, 5)
    assert inst.messages
    for n, st, cat, text in inst.messages:
        assert n == name
        assert not text.startswith("FORMAT:"), text    # always logger(..., "%s", msg)
        assert cat != "<NULL>"
    assert any("unknown value reference 999" in m for m in inst.errors())
    assert any("does not match" in m for m in inst.errors())


# ---------------------------------------------------------------------------------------------
# Nameplate (auto tuning): refused at initialization with the parameter, its value and the limit
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name,value,words", [
    ("motor.L_s", 0.0, ["motor.L_s", "below its minimum"]),
    ("motor.psi_f", -0.1, ["motor.psi_f", "below its minimum"]),
    ("motor.i_rated", 0.0, ["motor.i_rated", "below its minimum"]),
    ("motor.n_rated", float("nan"), ["motor.n_rated", "not a finite number"]),
    ("motor.J", -1e-3, ["motor.J", "below its minimum"]),
])
def test_nameplate_out_of_physical_range_refused(new, C, name, value, words):
    inst = new("IfsmoController")
    assert inst.setup() == OK and inst.enter() == OK
    assert inst.set_real([C[name]], [value]) == ERROR
    msg = inst.last_error()
    assert all(w in msg for w in words), msg
    assert inst.exit() == OK and inst.step(0.0, T_S) == OK


def test_zero_resistance_refused_in_auto_mode_at_initialization(new, C):
    inst = new("IfsmoController")
    assert inst.setup() == OK and inst.enter() == OK
    assert inst.set_real([C["motor.R_s"]], [0.0]) == OK       # a valid value in itself
    assert inst.exit() == ERROR
    msg = inst.last_error()
    assert "motor.R_s" in msg and "= 0" in msg and "auto" in msg, msg


def test_rated_current_beyond_the_dc_link_refused(new, C):
    inst = new("IfsmoController")
    assert inst.setup() == OK and inst.enter() == OK
    # 24 V through 0.205 Ohm: at most 24/sqrt(3)/0.205 = 67.6 A
    assert inst.set_real([C["u_dc"], C["motor.i_rated"]], [24.0, 100.0]) == OK
    assert inst.exit() == ERROR
    msg = inst.last_error()
    assert "motor.i_rated" in msg and "= 100" in msg and "67.5" in msg, msg


def test_unreachable_rated_speed_warns_with_the_reachable_speed(new, C):
    inst = new("IfsmoController")
    assert inst.setup() == OK and inst.enter() == OK
    # the paper motor needs 105 V of back-EMF at 1000 r/min; 60 V of DC link gives 34.6 V
    assert inst.set_real([C["u_dc"]], [60.0]) == OK
    assert inst.exit() == 1                                    # fmi2Warning
    warn = [m[3] for m in inst.messages if m[1] == 1]
    assert any("motor.n_rated" in w and "can reach about" in w for w in warn), warn
    assert inst.step(0.0, T_S) == OK


def test_bandwidth_beyond_the_sampling_bound_refused(new, C):
    inst = new("IfsmoController")
    assert inst.setup() == OK and inst.enter() == OK
    assert inst.set_real([C["tuning.observer_bandwidth"]], [1e6]) == OK
    assert inst.exit() == ERROR
    msg = inst.last_error()
    assert "tuning.observer_bandwidth" in msg and "250000" in msg, msg


# -- warnings a user needs before the results mislead: step size, sampling, identify mode ---------

def drone(C):
    """The zoo's drone motor's nameplate (7 pole pairs, 7500 r/min: 875 Hz electrical)."""
    import json
    import os
    from conftest import ROOT
    with open(os.path.join(ROOT, "packaging", "motors", "drone-dji2312-920kv.json")) as f:
        c = json.load(f)["controller"]
    return {k: v for k, v in c.items() if k.startswith("motor.") or k == "u_dc"}


def set_motor(inst, C, values):
    for k, v in values.items():
        setter = inst.set_integer if k == "motor.pole_pairs" else inst.set_real
        assert setter([C[k]], [v]) == OK, (k, v, inst.messages)


def warnings_of(inst):
    return [m[3] for m in inst.messages if m[1] == WARNING]


def test_communication_step_other_than_ts_warns_once_naming_both(new, C):
    inst = new("IfsmoController")
    inst.init()
    assert inst.step(0.0, 1e-4) == WARNING
    w = warnings_of(inst)
    assert len(w) == 1, w
    assert "communicationStepSize = 1e-4 s" in w[0] and "control.Ts = 1e-6 s" in w[0], w[0]
    assert "100 samples" in w[0] and "held" in w[0], w[0]
    for k in range(1, 4):                                      # said once, not every step
        assert inst.step(k * 1e-4, 1e-4) == OK
    assert len(warnings_of(inst)) == 1


def test_communication_step_not_a_multiple_of_ts_says_so(new, C):
    inst = new("IfsmoController")
    inst.init()
    assert inst.step(0.0, 2.5e-6) == WARNING
    w = warnings_of(inst)
    assert len(w) == 1 and "not a multiple" in w[0] and "2 or 3 samples" in w[0], w


def test_communication_step_equal_to_ts_says_nothing(new, C):
    inst = new("IfsmoController")
    inst.init()
    for k in range(5):
        assert inst.step(k * T_S, T_S) == OK
    assert warnings_of(inst) == []


def test_auto_tuning_warns_of_too_few_samples_per_electrical_period(new, C):
    # 1.25 x 7500 r/min x 7 pole pairs at 100 us: 2*pi/(1.25*7*785.4*1e-4) = 9.1 samples;
    # the largest T_s with 25.1: 0.25/(1.25*7*785.4) = 36.38 us
    inst = new("IfsmoController")
    assert inst.setup() == OK and inst.enter() == OK
    set_motor(inst, C, {**drone(C), "control.Ts": 1e-4})
    assert inst.exit() == WARNING
    w = [x for x in warnings_of(inst) if "samples per electrical period" in x]
    assert len(w) == 1, warnings_of(inst)
    assert "9.1 samples" in w[0] and "at least 25.1" in w[0] and "control.Ts <= 3.638e-5 s" in w[0], w[0]


def test_auto_tuning_at_a_sufficient_sample_period_says_nothing(new, C):
    inst = new("IfsmoController")
    assert inst.setup() == OK and inst.enter() == OK
    set_motor(inst, C, {**drone(C), "control.Ts": 2e-5})         # 45.7 samples
    assert inst.exit() == OK, warnings_of(inst)


def test_identify_mode_does_not_judge_the_supply_by_a_flux_not_yet_identified(new, C):
    # 3000 r/min with the default flux (another motor's) would need 314 V of back-EMF at 300 V
    inst = new("IfsmoController")
    assert inst.setup() == OK and inst.enter() == OK
    assert inst.set_integer([C["startup.mode"]], [3]) == OK    # identify
    assert inst.set_real([C["motor.n_rated"]], [3000 / RPM]) == OK
    assert inst.exit() == OK, warnings_of(inst)
    assert not [w for w in warnings_of(inst) if "back-EMF" in w]
