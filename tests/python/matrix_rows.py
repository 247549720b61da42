"""The bad-input matrix of the C boundary (issue 6): one row per case, each run in its own process.

`rows(mds)` lists the rows from the model descriptions; `python matrix_rows.py ROW_ID` runs one
row against the packaged binaries (environment IFSMO_MATRIX_DIRS: JSON {modelIdentifier:
extracted FMU directory}) and exits 0 when it passes. A crash (signal) or a failed check is a
non-zero exit: test_matrix.py turns each row into one pytest case.

Every row states the expected fmi2Status, checks that a logged message names the problem (when
there is an instance whose logger can be reached), and ends with the instance (or a fresh one,
when none was created) being reset and run normally: setup, initialization, 20 steps with every
Real output finite.
"""
import ctypes
import json
import math
import os
import struct
import sys
import traceback
import xml.etree.ElementTree as ET
from ctypes import byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
from fmi2raw import (DISCARD, ERROR, OK, WARNING, Callbacks, Instance, RawFMU,  # noqa: E402
                     make_logger)

IDS = ("IfsmoController", "SpmsmPlant")
T_S = 1e-6
STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
DENORMAL = 5e-324

# ---------------------------------------------------------------------------------------------
# Model descriptions
# ---------------------------------------------------------------------------------------------


def read_md(path):
    root = ET.parse(path).getroot()
    enums = {}
    for st in root.iter("SimpleType"):
        e = st.find("Enumeration")
        if e is not None:
            enums[st.get("name")] = [int(i.get("value")) for i in e.findall("Item")]
    out = []
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        t = sv[0]
        v = {
            "name": sv.get("name"),
            "vr": int(sv.get("valueReference")),
            "type": t.tag,
            "causality": sv.get("causality"),
            "variability": sv.get("variability"),
            "min": float(t.get("min")) if t.get("min") is not None else None,
            "max": float(t.get("max")) if t.get("max") is not None else None,
            "start": t.get("start"),
            "items": enums.get(t.get("declaredType")),
        }
        out.append(v)
    return {"guid": root.get("guid"), "vars": out, "by_name": {v["name"]: v for v in out}}


def repo_mds():
    return {m: read_md(os.path.join(ROOT, "modelDescription", m + ".xml")) for m in IDS}


# The state machine of src/fmi2/state.rs (FMI 2.0.4, section 4.2.4): where each function is legal.
ALL = {"Instantiated", "InitializationMode", "StepComplete", "StepFailed", "StepCanceled",
       "Terminated", "Error"}
LEGAL = {
    "fmi2SetDebugLogging": ALL,
    "fmi2SetupExperiment": {"Instantiated"},
    "fmi2EnterInitializationMode": {"Instantiated"},
    "fmi2ExitInitializationMode": {"InitializationMode"},
    "fmi2Terminate": {"StepComplete", "StepFailed"},
    "fmi2Reset": ALL,
    "fmi2GetReal": ALL - {"Instantiated"},
    "fmi2GetInteger": ALL - {"Instantiated"},
    "fmi2GetBoolean": ALL - {"Instantiated"},
    "fmi2GetString": ALL - {"Instantiated"},
    "fmi2SetReal": {"Instantiated", "InitializationMode", "StepComplete"},
    "fmi2SetInteger": {"Instantiated", "InitializationMode", "StepComplete"},
    "fmi2SetBoolean": {"Instantiated", "InitializationMode", "StepComplete"},
    "fmi2SetString": {"Instantiated", "InitializationMode", "StepComplete"},
    "fmi2GetFMUstate": ALL,
    "fmi2SetFMUstate": ALL,
    "fmi2FreeFMUstate": ALL,
    "fmi2SerializedFMUstateSize": ALL,
    "fmi2SerializeFMUstate": ALL,
    "fmi2DeSerializeFMUstate": ALL,
    "fmi2GetDirectionalDerivative": ALL - {"Instantiated"},
    "fmi2SetRealInputDerivatives": {"Instantiated", "InitializationMode", "StepComplete"},
    "fmi2GetRealOutputDerivatives": ALL - {"Instantiated", "InitializationMode"},
    "fmi2DoStep": {"StepComplete"},
    "fmi2CancelStep": set(),
    "fmi2GetStatus": {"StepComplete", "StepFailed", "StepCanceled", "Terminated"},
    "fmi2GetRealStatus": {"StepComplete", "StepFailed", "StepCanceled", "Terminated"},
    "fmi2GetIntegerStatus": {"StepComplete", "StepFailed", "StepCanceled", "Terminated"},
    "fmi2GetBooleanStatus": {"StepComplete", "StepFailed", "StepCanceled", "Terminated"},
    "fmi2GetStringStatus": {"StepComplete", "StepFailed", "StepCanceled", "Terminated"},
}
# States a test can reach through the C API (StepCanceled and Error are never entered: steps are
# synchronous and refused calls leave the state as it was; StepFailed only the plant reaches).
REACHABLE = {
    "IfsmoController": ("Instantiated", "InitializationMode", "StepComplete", "Terminated"),
    "SpmsmPlant": ("Instantiated", "InitializationMode", "StepComplete", "StepFailed",
                   "Terminated"),
}


def pick(md, causality=None, type_=None, variability=None):
    for v in md["vars"]:
        if ((causality is None or v["causality"] == causality)
                and (type_ is None or v["type"] == type_)
                and (variability is None or v["variability"] == variability)):
            return v
    return None


# ---------------------------------------------------------------------------------------------
# Running a row
# ---------------------------------------------------------------------------------------------


class Ctx:
    def __init__(self, mid, md, raw, other_raw, other_md):
        self.mid, self.md, self.raw = mid, md, raw
        self.other_raw, self.other_md = other_raw, other_md
        self.made = []

    def new(self, **kw):
        inst = Instance(self.raw, self.md["guid"], **kw)
        self.made.append(inst)
        return inst

    def new_other(self):
        inst = Instance(self.other_raw, self.other_md["guid"], name="other")
        self.made.append(inst)
        return inst

    def vr(self, name):
        return self.md["by_name"][name]["vr"]

    # ---- reaching a state ----
    def to_state(self, inst, state):
        assert inst.c, inst.messages
        if state == "Instantiated":
            return
        assert inst.setup() == OK, inst.messages
        assert inst.enter() == OK, inst.messages
        if state == "InitializationMode":
            return
        assert inst.exit() == OK, inst.messages
        if state == "StepComplete":
            return
        if state == "Terminated":
            assert inst.raw.fmi2Terminate(inst.c) == OK, inst.messages
            return
        if state == "StepFailed":
            assert self.mid == "SpmsmPlant"
            # RK4 with the largest voltage over the smallest inductance: R/L = 2e8 1/s makes the
            # 1 µs sub-steps unstable, the currents overflow to Inf within a 1 ms step, and the
            # plant refuses the step with fmi2Discard and Terminated = true (the default
            # exponential method is exact for the currents and stays finite)
            assert inst.set_integer([self.vr("integration_method")], [1]) == OK, inst.messages
            assert inst.set_real([self.vr("L_s"), self.vr("u_a")], [1e-9, 1e6]) == OK, \
                inst.messages
            assert inst.step(0.0, 1e-3) == DISCARD, inst.messages
            t = c_int()
            assert inst.raw.fmi2GetBooleanStatus(inst.c, 3, byref(t)) == OK and t.value == 1
            return
        raise AssertionError("unreachable state " + state)

    def ready(self, state="StepComplete", **kw):
        inst = self.new(**kw)
        self.to_state(inst, state)
        return inst

    # ---- the checks every row makes ----
    def run_normal(self, inst, steps=20):
        """Setup, initialization, `steps` steps with all statuses OK, every Real output finite."""
        assert inst.setup() == OK, inst.messages
        assert inst.enter() == OK, inst.messages
        assert inst.exit() == OK, inst.messages
        if self.mid == "IfsmoController":
            vin = [self.vr(n) for n in ("i_a", "i_b", "i_c", "u_dc", "speed_ref")]
        else:
            vin = [self.vr(n) for n in ("u_a", "u_b", "u_c", "load_torque")]
        outs = [v["vr"] for v in self.md["vars"]
                if v["causality"] == "output" and v["type"] == "Real"]
        for k in range(steps):
            vals = ([math.cos(1e-3 * k), -0.5, -0.5, 300.0, 10.0]
                    if self.mid == "IfsmoController" else [1.0, -0.5, -0.5, 0.0])
            assert inst.set_real(vin, vals) == OK, inst.messages
            st = inst.step(k * T_S, T_S)
            assert st in (OK, WARNING), (STATUS[st], inst.messages[-3:])
            y = inst.real(outs)
            assert all(math.isfinite(x) for x in y), y

    def usable_after_reset(self, inst):
        mark = len(inst.messages)
        st = inst.raw.fmi2Reset(inst.c)
        assert st == OK, ("fmi2Reset", STATUS[st], inst.messages[mark:])
        self.run_normal(inst)

    def fresh_usable(self):
        inst = self.new(name="fresh")
        assert inst.c, inst.messages
        self.run_normal(inst)

    def free_all(self):
        for inst in self.made:
            inst.free()


def expect(inst, mark, got, want, *words):
    """`got` must be the fmi2Status `want`; for Error/Discard a message logged since `mark`
    contains every word of `words`."""
    assert got == want, "status %s, expected %s; log: %s" % (
        STATUS[got] if 0 <= got < 6 else got, STATUS[want], inst.messages[mark:])
    if want in (ERROR, DISCARD) or words:
        new = [m[3] for m in inst.messages[mark:]]
        assert any(all(w in m for w in words) for m in new), (
            "no message names the problem %r; log: %r" % (words, new))
    for _, _, cat, text in inst.messages[mark:]:
        assert cat != "<NULL>" and not text.startswith("FORMAT:"), (cat, text)


def call_checked(inst, want, words, f):
    mark = len(inst.messages)
    expect(inst, mark, f(), want, *words)


# ---------------------------------------------------------------------------------------------
# Calls with valid arguments, for the NULL-instance and wrong-state rows
# ---------------------------------------------------------------------------------------------


def valid_call(ctx, fn, c, time=0.0):
    """Call `fn` on component pointer `c` with arguments that are valid except for the state."""
    r = ctx.raw
    md = ctx.md
    u = lambda *x: (c_uint * max(1, len(x)))(*x)  # noqa: E731
    real_in = pick(md, "input", "Real")["vr"]
    real_out = pick(md, "output", "Real")["vr"]
    int_var = (pick(md, "parameter", "Enumeration", "tunable") or pick(md, "parameter", "Integer"))
    bool_var = pick(md, "input", "Boolean")
    d = (c_double * 1)()
    i = (c_int * 1)()
    s = (c_char_p * 1)()
    if fn == "fmi2SetDebugLogging":
        return r.fmi2SetDebugLogging(c, 1, 0, None)
    if fn == "fmi2SetupExperiment":
        return r.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    if fn in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
              "fmi2Reset", "fmi2CancelStep"):
        return getattr(r, fn)(c)
    if fn == "fmi2GetReal":
        return r.fmi2GetReal(c, u(real_out), 1, d)
    if fn == "fmi2SetReal":
        d[0] = 0.0
        return r.fmi2SetReal(c, u(real_in), 1, d)
    if fn == "fmi2GetInteger":
        return r.fmi2GetInteger(c, u(int_var["vr"]), 1, i)
    if fn == "fmi2SetInteger":
        i[0] = int(int_var["start"])
        return r.fmi2SetInteger(c, u(int_var["vr"]), 1, i)
    if fn in ("fmi2GetBoolean", "fmi2SetBoolean"):
        if bool_var is None:  # a model without Boolean inputs: an empty call
            return getattr(r, fn)(c, None, 0, None)
        i[0] = 1
        return getattr(r, fn)(c, u(bool_var["vr"]), 1, i)
    if fn in ("fmi2GetString", "fmi2SetString"):  # no String variables: an empty call
        return getattr(r, fn)(c, None, 0, None)
    if fn == "fmi2GetFMUstate":
        st = c_void_p()
        res = r.fmi2GetFMUstate(c, byref(st))
        if st.value:
            r.fmi2FreeFMUstate(c, byref(st))
        return res
    if fn == "fmi2FreeFMUstate":
        st = c_void_p()
        return r.fmi2FreeFMUstate(c, byref(st))
    if fn in ("fmi2SetFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate"):
        # a NULL state: with a NULL instance the call is refused before the state is looked at
        if fn == "fmi2SetFMUstate":
            return r.fmi2SetFMUstate(c, None)
        n = c_size_t()
        if fn == "fmi2SerializedFMUstateSize":
            return r.fmi2SerializedFMUstateSize(c, None, byref(n))
        buf = ctypes.create_string_buffer(16)
        return r.fmi2SerializeFMUstate(c, None, buf, 16)
    if fn == "fmi2DeSerializeFMUstate":
        st = c_void_p()
        return r.fmi2DeSerializeFMUstate(c, b"x" * 16, 16, byref(st))
    if fn == "fmi2GetDirectionalDerivative":
        dv = (c_double * 1)(1.0)
        return r.fmi2GetDirectionalDerivative(c, u(real_out), 1, u(real_in), 1, dv, d)
    if fn == "fmi2SetRealInputDerivatives":
        i[0] = 1
        return r.fmi2SetRealInputDerivatives(c, u(real_in), 1, i, d)
    if fn == "fmi2GetRealOutputDerivatives":
        i[0] = 1
        return r.fmi2GetRealOutputDerivatives(c, u(real_out), 1, i, d)
    if fn == "fmi2DoStep":
        return r.fmi2DoStep(c, time, T_S, 1)
    if fn == "fmi2GetStatus":
        return r.fmi2GetStatus(c, 0, i)
    if fn == "fmi2GetRealStatus":
        return r.fmi2GetRealStatus(c, 2, d)
    if fn == "fmi2GetIntegerStatus":
        return r.fmi2GetIntegerStatus(c, 0, i)
    if fn == "fmi2GetBooleanStatus":
        return r.fmi2GetBooleanStatus(c, 3, i)
    if fn == "fmi2GetStringStatus":
        return r.fmi2GetStringStatus(c, 0, s)
    raise KeyError(fn)


# ---------------------------------------------------------------------------------------------
# The rows
# ---------------------------------------------------------------------------------------------

ROWS = {}


def row(rid, mid, want, what):
    """Register a row: id, model, expected status (name), what it checks."""

    def deco(f):
        assert rid not in ROWS, rid
        ROWS[rid] = (mid, want, what, f)
        return f

    return deco


def fmu_state_bytes(ctx, inst):
    st, s = inst.get_state()
    assert st == OK, inst.messages
    buf = inst.serialize(s)
    assert inst.free_state(s) == OK
    return buf


def fnv64(b):
    h = 0xcbf29ce484222325
    for x in b:
        h ^= x
        h = (h * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def reseal(body):
    """A serialized state with a recomputed (valid) checksum."""
    return body + struct.pack("<Q", fnv64(body))


def layout(buf):
    """Offsets of the serialized format (src/fmi2/glue/fmu_state.rs, serialize_sim)."""
    glen = struct.unpack_from("<I", buf, 12)[0]
    o_state = 16 + glen
    return {"version": 8, "guid": 16, "glen": glen, "state": o_state, "time": o_state + 2,
            "nvars": o_state + 2 + 8 + 8 + 1 + 8, "first_var": o_state + 2 + 8 + 8 + 1 + 8 + 4}


def build_rows(mds):
    ROWS.clear()
    for mid in IDS:
        md = mds[mid]
        other = [m for m in IDS if m != mid][0]
        _rows_for(mid, md, mds[other])
    return ROWS


def _rows_for(mid, md, omd):  # noqa: C901 (one flat list of cases)
    P = mid + "/"

    # ---- NULL instance: every function that takes one ----
    for fn in LEGAL:
        @row(P + "null-instance/" + fn, mid, "Error", fn + "(NULL, ...) is refused")
        def _(ctx, fn=fn):
            keep = ctx.ready()            # a live instance must not hear about it either
            mark = len(keep.messages)
            st = valid_call(ctx, fn, None)
            assert st == ERROR, STATUS[st]
            assert keep.messages[mark:] == []
            ctx.usable_after_reset(keep)

    @row(P + "null-instance/fmi2FreeInstance", mid, "(void)", "fmi2FreeInstance(NULL) is a no-op")
    def _(ctx):
        ctx.raw.fmi2FreeInstance(None)
        ctx.fresh_usable()

    @row(P + "other-fmu-instance/fmi2DoStep", mid, "Error",
         "the other FMU's instance pointer passed to this FMU's functions is refused")
    def _(ctx):
        o = ctx.new_other()
        ctx.to_state(o, "StepComplete")
        for fn in ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2Reset", "fmi2GetFMUstate"):
            st = valid_call(ctx, fn, o.c)
            assert st == ERROR, (fn, STATUS[st])
        ctx.fresh_usable()
        o.raw.fmi2Reset(o.c)
        assert o.raw.fmi2SetupExperiment(o.c, 0, 0.0, 0.0, 0, 0.0) == OK

    # ---- NULL arrays with n > 0 ----
    real_in = pick(md, "input", "Real")["vr"]
    real_out = pick(md, "output", "Real")["vr"]
    int_par = (pick(md, "parameter", "Enumeration", "tunable") or pick(md, "parameter", "Integer"))
    bool_in = pick(md, "input", "Boolean")
    getset = {"Real": (real_out, real_in, c_double), "Integer": (int_par["vr"], int_par["vr"], c_int),
              "Boolean": ((bool_in or {}).get("vr", 0), (bool_in or {}).get("vr", 0), c_int),
              "String": (real_in, real_in, c_char_p)}
    for ty, (gvr, svr, ct) in getset.items():
        for op in ("Get", "Set"):
            fn = "fmi2" + op + ty
            for arg in ("vr", "value"):
                @row(P + "null-array/%s/%s" % (fn, arg), mid, "Error",
                     "%s with %s = NULL and nvr = 1" % (fn, arg))
                def _(ctx, fn=fn, arg=arg, ty=ty, op=op, gvr=gvr, svr=svr, ct=ct):
                    inst = ctx.ready()
                    vr = (c_uint * 1)(gvr if op == "Get" else svr)
                    val = (ct * 1)()
                    if ct is not c_char_p:
                        val[0] = 0
                    args = (None, val) if arg == "vr" else (vr, None)
                    call_checked(inst, ERROR, (fn, arg + " is NULL but nvr = 1"),
                                 lambda: getattr(ctx.raw, fn)(inst.c, args[0], 1, args[1]))
                    ctx.usable_after_reset(inst)

            @row(P + "zero-count/" + fn, mid, "OK", fn + " with nvr = 0 and NULL arrays")
            def _(ctx, fn=fn):
                inst = ctx.ready()
                call_checked(inst, OK, (), lambda: getattr(ctx.raw, fn)(inst.c, None, 0, None))
                assert inst.errors() == []
                ctx.usable_after_reset(inst)

    @row(P + "null-array/fmi2SetDebugLogging", mid, "Error",
         "fmi2SetDebugLogging with categories = NULL and nCategories = 2")
    def _(ctx):
        inst = ctx.ready()
        call_checked(inst, ERROR, ("fmi2SetDebugLogging", "categories is NULL"),
                     lambda: ctx.raw.fmi2SetDebugLogging(inst.c, 1, 2, None))
        ctx.usable_after_reset(inst)

    @row(P + "zero-count/fmi2SetDebugLogging", mid, "OK",
         "fmi2SetDebugLogging(on, 0, NULL) switches every category")
    def _(ctx):
        inst = ctx.ready()
        call_checked(inst, OK, (), lambda: ctx.raw.fmi2SetDebugLogging(inst.c, 1, 0, None))
        ctx.usable_after_reset(inst)

    null_ptr_cases = {
        "fmi2GetFMUstate/FMUstate": (lambda r, c: r.fmi2GetFMUstate(c, None),
                                    "FMUstate pointer is NULL"),
        "fmi2SerializedFMUstateSize/size": (None, "size is NULL"),
        "fmi2SerializeFMUstate/serializedState": (None, "serializedState is NULL"),
        "fmi2DeSerializeFMUstate/serializedState": (
            lambda r, c: r.fmi2DeSerializeFMUstate(c, None, 100, byref(c_void_p())),
            "serializedState is NULL"),
        "fmi2DeSerializeFMUstate/FMUstate": (
            lambda r, c: r.fmi2DeSerializeFMUstate(c, b"x" * 100, 100, None),
            "FMUstate pointer is NULL"),
        "fmi2GetRealStatus/value": (lambda r, c: r.fmi2GetRealStatus(c, 2, None), "value is NULL"),
        "fmi2GetBooleanStatus/value": (lambda r, c: r.fmi2GetBooleanStatus(c, 3, None),
                                       "value is NULL"),
    }
    for key, (f, words) in null_ptr_cases.items():
        @row(P + "null-array/" + key, mid, "Error", key.replace("/", " with NULL "))
        def _(ctx, key=key, f=f, words=words):
            inst = ctx.ready()
            st, s = inst.get_state()
            assert st == OK
            if key.startswith("fmi2SerializedFMUstateSize"):
                f = lambda r, c: r.fmi2SerializedFMUstateSize(c, s, None)  # noqa: E731
            elif key.startswith("fmi2SerializeFMUstate"):
                f = lambda r, c: r.fmi2SerializeFMUstate(c, s, None, 100000)  # noqa: E731
            call_checked(inst, ERROR, (key.split("/")[0], words), lambda: f(ctx.raw, inst.c))
            assert inst.free_state(s) == OK
            ctx.usable_after_reset(inst)

    # ---- value references ----
    types = [("Real", real_out, real_in, c_double, 0.0),
             ("Integer", int_par["vr"], int_par["vr"], c_int, int(int_par["start"]))]
    if bool_in:
        types.append(("Boolean", bool_in["vr"], bool_in["vr"], c_int, 1))
    for ty, gvr, svr, ct, good in types:
        for bad in (999999, 4294967295):
            for op in ("Get", "Set"):
                fn = "fmi2" + op + ty

                @row(P + "unknown-vr/%s/%d" % (fn, bad), mid, "Error",
                     "%s with the unknown value reference %d" % (fn, bad))
                def _(ctx, fn=fn, bad=bad, op=op, ct=ct):
                    inst = ctx.ready()
                    val = (ct * 1)(7)
                    call_checked(inst, ERROR, (fn, "unknown value reference %d" % bad),
                                 lambda: getattr(ctx.raw, fn)(inst.c, (c_uint * 1)(bad), 1, val))
                    if op == "Get":
                        assert val[0] == 7, "nothing written"
                    ctx.usable_after_reset(inst)

        for op in ("Get", "Set"):
            fn = "fmi2" + op + ty

            @row(P + "mixed-vr/" + fn, mid, "Error",
                 fn + " with valid and invalid value references: nothing is read or written")
            def _(ctx, fn=fn, op=op, ct=ct, gvr=gvr, svr=svr, good=good, ty=ty):
                v = svr if op == "Set" else gvr
                fixed = [x for x in ctx.md["vars"] if x["vr"] == v][0]["variability"] == "fixed"
                inst = ctx.ready("InitializationMode" if fixed else "StepComplete")
                get = getattr(ctx.raw, "fmi2Get" + ty)
                before = (ct * 1)()
                assert get(inst.c, (c_uint * 1)(v), 1, before) == OK
                vrs = (c_uint * 3)(v, 999999, v)
                if op == "Set":
                    new = 1 if ty != "Real" else 123.0
                    if ty == "Boolean":
                        new = 0
                    if ty == "Integer":
                        new = good
                    vals = (ct * 3)(new, new, new)
                else:
                    vals = (ct * 3)(-7, -7, -7)
                call_checked(inst, ERROR, (fn, "unknown value reference 999999"),
                             lambda: getattr(ctx.raw, fn)(inst.c, vrs, 3, vals))
                after = (ct * 1)()
                assert get(inst.c, (c_uint * 1)(v), 1, after) == OK
                assert after[0] == before[0], "partial write"
                if op == "Get":
                    assert list(vals) == [-7, -7, -7], "partial read"
                ctx.usable_after_reset(inst)

    # a value reference of another type
    wrong_type = [("fmi2GetInteger", real_out, c_int, "Real"), ("fmi2SetInteger", real_in, c_int, "Real"),
                  ("fmi2GetReal", int_par["vr"], c_double, int_par["type"]),
                  ("fmi2SetReal", int_par["vr"], c_double, int_par["type"]),
                  ("fmi2GetString", real_out, c_char_p, "Real"), ("fmi2SetString", real_in, c_char_p, "Real"),
                  ("fmi2GetBoolean", real_out, c_int, "Real"), ("fmi2SetBoolean", real_in, c_int, "Real")]
    for fn, v, ct, vty in wrong_type:
        @row(P + "wrong-type-vr/" + fn, mid, "Error", fn + " with a value reference of another type")
        def _(ctx, fn=fn, v=v, ct=ct):
            inst = ctx.ready()
            name = [x["name"] for x in ctx.md["vars"] if x["vr"] == v][0]
            val = (ct * 1)()
            call_checked(inst, ERROR, (fn, "value reference %d is %s" % (v, name)),
                         lambda: getattr(ctx.raw, fn)(inst.c, (c_uint * 1)(v), 1, val))
            ctx.usable_after_reset(inst)

    # ---- every function in every wrong (reachable) state ----
    for state in REACHABLE[mid]:
        for fn, legal in LEGAL.items():
            if state in legal:
                continue

            @row(P + "wrong-state/%s/%s" % (state, fn), mid, "Error",
                 "%s in state %s" % (fn, state))
            def _(ctx, fn=fn, state=state):
                inst = ctx.ready(state)
                call_checked(inst, ERROR, (fn, "illegal call in state " + state),
                             lambda: valid_call(ctx, fn, inst.c))
                if state != "Terminated" or fn != "fmi2Reset":
                    ctx.usable_after_reset(inst)

    # ---- Instantiate ----
    def inst_row(label, want_words, **kw):
        @row(P + "instantiate/" + label, mid, "NULL", "fmi2Instantiate: " + label)
        def _(ctx):
            msgs = []
            lg = make_logger(msgs)
            cb = kw.get("cb", Callbacks(logger=lg))
            name = kw.get("name", b"x")
            guid = kw.get("guid", ctx.md["guid"].encode())
            if guid == "OTHER":
                guid = ctx.other_md["guid"].encode()
            ty = kw.get("ty", 1)
            c = ctx.raw.fmi2Instantiate(name, ty, guid, None,
                                        None if cb is None else byref(cb), 0, 1)
            assert c is None, "fmi2Instantiate must return NULL"
            if want_words:
                assert any(all(w in m[3] for w in want_words) for m in msgs), msgs
                assert all(m[1] == ERROR for m in msgs), msgs
            ctx.fresh_usable()

    inst_row("wrong-guid", ("wrong GUID", "{00000000-0000-0000-0000-000000000000}"),
             guid=b"{00000000-0000-0000-0000-000000000000}")
    inst_row("other-fmus-guid", ("wrong GUID", omd["guid"]), guid="OTHER")
    inst_row("empty-guid", ("wrong GUID",), guid=b"")
    inst_row("null-guid", ("GUID is NULL",), guid=None)
    inst_row("null-callbacks", (), cb=None)
    inst_row("null-logger", (), cb=Callbacks())
    inst_row("null-name", ("instance name is NULL or empty",), name=None)
    inst_row("empty-name", ("instance name is NULL or empty",), name=b"")
    inst_row("model-exchange", ("Co-Simulation",), ty=0)
    inst_row("fmutype-7", ("fmuType = 7",), ty=7)

    # ---- resource locations: all accepted ----
    for label, loc in [("null", None), ("empty", b""), ("file-colon-slash", b"file:/"),
                       ("file-3-slashes", b"file:///"), ("spaces", b"file:///tmp/a b/res ources"),
                       ("percent-encoded", b"file:///tmp/a%20b/%C3%BCber/"),
                       ("non-ascii", "file:///tmp/\u00fcber/\u65e5\u672c".encode()),
                       ("file-1-slash-path", b"file:/tmp/res"), ("host", b"file://host/share/x"),
                       ("not-a-uri", b"C:\\Program Files\\x"), ("http", b"http://example.com/r"),
                       ("invalid-utf8", b"file:///tmp/\xff\xfe"), ("long", b"file:///" + b"a" * 65536)]:
        @row(P + "resource-location/" + label, mid, "instance",
             "fmi2Instantiate accepts the resource location %r" % (loc[:40] if loc else loc))
        def _(ctx, loc=loc):
            inst = ctx.new(resource_location=loc)
            assert inst.c, inst.messages
            assert inst.errors() == []
            ctx.run_normal(inst)
            ctx.usable_after_reset(inst)

    # ---- instance names ----
    for label, name in [("percent-s-n", b"%s%n%s%n%x%p%%"), ("non-ascii", "\u00fcber-\u65e5".encode()),
                        ("invalid-utf8", b"a\xff\xfeb"), ("long", b"n" * 100000)]:
        @row(P + "instance-name/" + label, mid, "instance",
             "an instance name %r is copied and logged safely" % name[:16])
        def _(ctx, name=name):
            inst = ctx.new(name=name)
            assert inst.c, inst.messages
            ctx.to_state(inst, "StepComplete")
            mark = len(inst.messages)
            call_checked(inst, ERROR, ("unknown value reference 999",),
                         lambda: inst.set_real([999], [1.0]))
            call_checked(inst, ERROR, ("does not match",), lambda: inst.step(5.0, T_S))
            expected = name.decode("utf-8", "replace")
            for n, _, _, _ in inst.messages[mark:]:
                assert n == expected, (n[:40], expected[:40])
            ctx.usable_after_reset(inst)

    # ---- bad numbers and ranges, per variable ----
    for v in md["vars"]:
        if v["causality"] == "output":
            @row(P + "set-output/" + v["name"], mid, "Error",
                 "setting the output %s (Instantiated, InitializationMode, StepComplete)" % v["name"])
            def _(ctx, v=v):
                inst = ctx.new()
                fn = {"Real": "fmi2SetReal", "Boolean": "fmi2SetBoolean"}.get(v["type"], "fmi2SetInteger")
                ct = c_double if v["type"] == "Real" else c_int
                for state in ("Instantiated", "InitializationMode", "StepComplete"):
                    if state == "InitializationMode":
                        assert inst.setup() == OK and inst.enter() == OK, inst.messages
                    if state == "StepComplete":
                        assert inst.exit() == OK, inst.messages
                    call_checked(inst, ERROR, (fn, v["name"], "is an output"),
                                 lambda: getattr(ctx.raw, fn)(inst.c, (c_uint * 1)(v["vr"]), 1,
                                                              (ct * 1)(0)))
                ctx.usable_after_reset(inst)
            continue
        if v["type"] == "Real":
            @row(P + "bad-number/" + v["name"], mid, "Error",
                 "%s = NaN, +Inf, -Inf refused; +-denormal accepted when within [min, max]" % v["name"])
            def _(ctx, v=v):
                state = "StepComplete" if v["causality"] == "input" else "InitializationMode"
                inst = ctx.ready(state)
                before = inst.real([v["vr"]])
                for x in (float("nan"), float("inf"), -float("inf")):
                    call_checked(inst, ERROR, ("fmi2SetReal", v["name"], "not a finite number"),
                                 lambda: inst.set_real([v["vr"]], [x]))
                    assert inst.real([v["vr"]]) == before
                if v["variability"] == "tunable" and state == "InitializationMode":
                    assert inst.exit() == OK, inst.messages
                    for x in (float("nan"), float("inf")):
                        call_checked(inst, ERROR, (v["name"], "not a finite number"),
                                     lambda: inst.set_real([v["vr"]], [x]))
                    assert inst.step(0.0, T_S) in (OK, WARNING), inst.messages
                    assert inst.raw.fmi2Reset(inst.c) == OK
                    ctx.to_state(inst, "InitializationMode")
                for x in (DENORMAL, -DENORMAL):
                    lo, hi = v["min"], v["max"]
                    ok = (lo is None or x >= lo) and (hi is None or x <= hi)
                    if ok:
                        call_checked(inst, OK, (), lambda: inst.set_real([v["vr"]], [x]))
                    else:
                        call_checked(inst, ERROR, (v["name"], "below its minimum" if x < lo
                                                   else "above its maximum"),
                                     lambda: inst.set_real([v["vr"]], [x]))
                if state == "InitializationMode":
                    mark = len(inst.messages)
                    st = inst.exit()
                    # a denormal gain may make the set incoherent: refused with a message
                    assert st in (OK, ERROR), STATUS[st]
                    if st == ERROR:
                        expect(inst, mark, st, ERROR, "fmi2ExitInitializationMode")
                    else:
                        for k in range(5):
                            s2 = inst.step(k * T_S, T_S)
                            assert s2 in (OK, WARNING, DISCARD), STATUS[s2]
                            if s2 == DISCARD:
                                break
                            outs = [x["vr"] for x in ctx.md["vars"]
                                    if x["causality"] == "output" and x["type"] == "Real"]
                            assert all(math.isfinite(y) for y in inst.real(outs))
                else:
                    assert inst.step(0.0, T_S) in (OK, WARNING), inst.messages
                ctx.usable_after_reset(inst)

        if v["causality"] == "parameter" and (v["min"] is not None or v["max"] is not None
                                              or v["items"]):
            @row(P + "range/" + v["name"], mid, "Error",
                 "%s beyond its min/max refused naming the limit; the limits themselves accepted"
                 % v["name"])
            def _(ctx, v=v):
                inst = ctx.ready("InitializationMode")
                is_real = v["type"] == "Real"
                setf = inst.set_real if is_real else inst.set_integer
                getv = (lambda: inst.real([v["vr"]])) if is_real else \
                    (lambda: inst.get_integer([v["vr"]]))
                before = getv()
                cases = []
                if v["items"]:
                    cases += [(min(v["items"]) - 1, "not an item of"),
                              (max(v["items"]) + 1, "not an item of"), (-2**31, "not an item of")]
                if v["min"] is not None:
                    lo = v["min"]
                    below = math.nextafter(lo, -math.inf) if is_real else int(lo) - 1
                    cases += [(below, "below its minimum"), (-1e300 if is_real else -2**31,
                                                             "below its minimum")]
                if v["max"] is not None:
                    hi = v["max"]
                    above = math.nextafter(hi, math.inf) if is_real else int(hi) + 1
                    cases += [(above, "above its maximum"), (1e300 if is_real else 2**31 - 1,
                                                             "above its maximum")]
                for x, word in cases:
                    call_checked(inst, ERROR, (v["name"], word), lambda: setf([v["vr"]], [x]))
                    assert getv() == before
                for lim in (v["min"], v["max"]):
                    if lim is not None:
                        call_checked(inst, OK, (), lambda: setf([v["vr"]], [lim if is_real else int(lim)]))
                assert setf([v["vr"]], [before[0] if is_real else before[1][0]]) == OK
                assert inst.exit() == OK, inst.messages
                if v["variability"] == "tunable":
                    for x, word in cases:
                        call_checked(inst, ERROR, (v["name"], word), lambda: setf([v["vr"]], [x]))
                        assert getv() == before
                    assert inst.step(0.0, T_S) in (OK, WARNING), inst.messages
                ctx.usable_after_reset(inst)

        if v["causality"] == "parameter" and v["variability"] == "fixed":
            @row(P + "fixed-after-init/" + v["name"], mid, "Error",
                 "the fixed parameter %s set after initialization" % v["name"])
            def _(ctx, v=v):
                inst = ctx.ready("StepComplete")
                is_real = v["type"] == "Real"
                fn = "fmi2SetReal" if is_real else "fmi2SetInteger"
                val = (c_double * 1)(float(v["start"])) if is_real else (c_int * 1)(int(v["start"]))
                call_checked(inst, ERROR, (fn, v["name"], "is a fixed parameter"),
                             lambda: getattr(ctx.raw, fn)(inst.c, (c_uint * 1)(v["vr"]), 1, val))
                assert inst.step(0.0, T_S) in (OK, WARNING), inst.messages
                ctx.usable_after_reset(inst)

    # ---- incoherent parameter sets ----
    if mid == "IfsmoController":
        @row(P + "incoherent/pll.lambda_min-above-lambda0", mid, "Error",
             "pll.lambda_min > pll.lambda0: ExitInitializationMode and a later set refused")
        def _(ctx):
            inst = ctx.ready("InitializationMode")
            lmin, l0 = ctx.vr("pll.lambda_min"), ctx.vr("pll.lambda0")
            assert inst.set_real([lmin, l0], [500.0, 400.0]) == OK      # each within range
            call_checked(inst, ERROR, ("fmi2ExitInitializationMode", "pll.lambda_min",
                                       "pll.lambda0"), inst.exit)
            assert inst.set_real([lmin, l0], [200.0, 6000.0]) == OK
            assert inst.exit() == OK
            call_checked(inst, ERROR, ("fmi2SetReal", "pll.lambda_min"),
                         lambda: inst.set_real([lmin], [7000.0]))
            assert inst.real([lmin, l0]) == [200.0, 6000.0]
            assert inst.step(0.0, T_S) in (OK, WARNING)
            ctx.usable_after_reset(inst)

        @row(P + "incoherent/startup.ramp_current-above-i_max", mid, "Error",
             "startup.ramp_current above speed_ctrl.i_max (100 A): ExitInitializationMode refused")
        def _(ctx):
            inst = ctx.ready("InitializationMode")
            v = ctx.md["by_name"]["startup.ramp_current"]
            assert inst.set_real([v["vr"]], [150.0]) == OK
            call_checked(inst, ERROR, ("fmi2ExitInitializationMode", "startup.ramp_current"),
                         inst.exit)
            ctx.usable_after_reset(inst)

    if mid == "SpmsmPlant":
        @row(P + "incoherent/inverter.dead_time-not-below-half-period", mid, "Error",
             "inverter.dead_time >= 1/(2 inverter.f_pwm): ExitInitializationMode and a later set "
             "refused naming the limit")
        def _(ctx):
            inst = ctx.ready("InitializationMode")
            fp, td = ctx.vr("inverter.f_pwm"), ctx.vr("inverter.dead_time")
            assert inst.set_real([fp, td], [20e3, 25e-6]) == OK      # each within range
            call_checked(inst, ERROR, ("fmi2ExitInitializationMode", "inverter.dead_time",
                                       "half the carrier period", "2.5e-5"), inst.exit)
            assert inst.set_real([td], [1e-6]) == OK
            assert inst.exit() == OK, inst.messages
            call_checked(inst, ERROR, ("fmi2SetReal", "inverter.dead_time", "0.0001"),
                         lambda: inst.set_real([td], [100e-6]))
            assert inst.real([td]) == [1e-6]
            assert inst.step(0.0, T_S) in (OK, WARNING), inst.messages
            ctx.usable_after_reset(inst)

    @row(P + "incoherent/mixed-valid-invalid-parameters", mid, "Error",
         "one call with a valid and an out-of-range parameter after initialization changes nothing")
    def _(ctx):
        inst = ctx.ready()
        pars = [v for v in ctx.md["vars"] if v["causality"] == "parameter"
                and v["variability"] == "tunable" and v["type"] == "Real" and v["min"] is not None
                and v["min"] > 0]
        a, b = pars[0], pars[1]
        before = inst.real([a["vr"], b["vr"]])
        call_checked(inst, ERROR, ("fmi2SetReal", b["name"], "below its minimum"),
                     lambda: inst.set_real([a["vr"], b["vr"]], [before[0] * 1.01, -1.0]))
        assert inst.real([a["vr"], b["vr"]]) == before
        ctx.usable_after_reset(inst)

    # ---- SetupExperiment ----
    for label, args, words in [
            ("start-nan", (0, 0.0, float("nan"), 0, 0.0), ("startTime",)),
            ("start-inf", (0, 0.0, float("inf"), 0, 0.0), ("startTime",)),
            ("stop-before-start", (0, 0.0, 1.0, 1, 0.5), ("stopTime",)),
            ("stop-nan", (0, 0.0, 0.0, 1, float("nan")), ("stopTime",))]:
        @row(P + "setup-experiment/" + label, mid, "Error", "fmi2SetupExperiment " + label)
        def _(ctx, args=args, words=words):
            inst = ctx.new()
            call_checked(inst, ERROR, ("fmi2SetupExperiment",) + words,
                         lambda: ctx.raw.fmi2SetupExperiment(inst.c, *args))
            ctx.run_normal(inst)
            ctx.usable_after_reset(inst)

    # ---- DoStep ----
    for label, h in [("h-zero", 0.0), ("h-negative-zero", -0.0), ("h-negative", -T_S),
                     ("h-nan", float("nan")), ("h-inf", float("inf")), ("h-minus-inf", -float("inf"))]:
        @row(P + "do-step/" + label, mid, "Error", "fmi2DoStep with communicationStepSize " + label)
        def _(ctx, h=h):
            inst = ctx.ready()
            call_checked(inst, ERROR, ("fmi2DoStep", "communicationStepSize"),
                         lambda: inst.step(0.0, h))
            assert inst.step(0.0, T_S) == OK
            ctx.usable_after_reset(inst)

    for label, t in [("ahead", 2 * T_S), ("behind", -T_S), ("nan", float("nan")),
                     ("inf", float("inf")), ("far", 1e300)]:
        @row(P + "do-step/communication-point-" + label, mid, "Error",
             "fmi2DoStep at a wrong currentCommunicationPoint (%s)" % label)
        def _(ctx, t=t):
            inst = ctx.ready()
            call_checked(inst, ERROR, ("fmi2DoStep", "does not match"), lambda: inst.step(t, T_S))
            assert inst.step(0.0, T_S) == OK
            call_checked(inst, ERROR, ("does not match",), lambda: inst.step(0.0, T_S))  # twice
            ctx.usable_after_reset(inst)

    @row(P + "do-step/past-stop-time", mid, "Error", "fmi2DoStep past the defined stop time")
    def _(ctx):
        inst = ctx.new()
        assert inst.setup(0.0, 10 * T_S) == OK and inst.enter() == OK and inst.exit() == OK
        call_checked(inst, ERROR, ("fmi2DoStep", "passes the stop time"),
                     lambda: inst.step(0.0, 11 * T_S))
        for k in range(10):
            assert inst.step(k * T_S, T_S) == OK
        call_checked(inst, ERROR, ("passes the stop time",), lambda: inst.step(10 * T_S, T_S))
        ctx.usable_after_reset(inst)

    # ---- log categories ----
    for label, cats, words in [("unknown", [b"nope"], ('unknown log category "nope"',)),
                               ("mixed-known-unknown", [b"logAll", b"nope"], ('"nope"',)),
                               ("empty-string", [b""], ('unknown log category ""',)),
                               ("null-entry", [b"logAll", None], ("a category is NULL",))]:
        @row(P + "log-category/" + label, mid, "Error",
             "fmi2SetDebugLogging with categories %r: refused, logging unchanged" % cats)
        def _(ctx, cats=cats, words=words):
            inst = ctx.ready(logging_on=False)
            arr = (c_char_p * len(cats))(*cats)
            call_checked(inst, ERROR, ("fmi2SetDebugLogging",) + words,
                         lambda: ctx.raw.fmi2SetDebugLogging(inst.c, 1, len(cats), arr))
            mark = len(inst.messages)
            assert inst.step(0.0, T_S) == OK
            assert inst.set_real([pick(ctx.md, "parameter", "Real", "tunable")["vr"]],
                                 inst.real([pick(ctx.md, "parameter", "Real", "tunable")["vr"]])) == OK
            assert inst.messages[mark:] == [], "logging was switched on by a refused call"
            ctx.usable_after_reset(inst)

    # ---- Serialize / DeSerialize / FMU states ----
    @row(P + "serialize/short-buffer", mid, "Error",
         "fmi2SerializeFMUstate into a buffer one byte too short, or of size 0")
    def _(ctx):
        inst = ctx.ready()
        st, s = inst.get_state()
        n = c_size_t()
        assert ctx.raw.fmi2SerializedFMUstateSize(inst.c, s, byref(n)) == OK
        buf = ctypes.create_string_buffer(b"\xaa" * (n.value + 8), n.value + 8)
        call_checked(inst, ERROR, ("fmi2SerializeFMUstate", "too short"),
                     lambda: ctx.raw.fmi2SerializeFMUstate(inst.c, s, buf, n.value - 1))
        assert buf.raw == b"\xaa" * (n.value + 8), "a refused serialization wrote bytes"
        call_checked(inst, ERROR, ("too short",),
                     lambda: ctx.raw.fmi2SerializeFMUstate(inst.c, s, None, 0))
        assert ctx.raw.fmi2SerializeFMUstate(inst.c, s, buf, n.value + 8) == OK
        assert inst.free_state(s) == OK
        ctx.usable_after_reset(inst)

    @row(P + "serialize/null-state", mid, "Error",
         "fmi2SerializedFMUstateSize / fmi2SerializeFMUstate / fmi2SetFMUstate with a NULL state")
    def _(ctx):
        inst = ctx.ready()
        n = c_size_t()
        call_checked(inst, ERROR, ("fmi2SerializedFMUstateSize", "FMUstate is NULL"),
                     lambda: ctx.raw.fmi2SerializedFMUstateSize(inst.c, None, byref(n)))
        buf = ctypes.create_string_buffer(64)
        call_checked(inst, ERROR, ("fmi2SerializeFMUstate", "FMUstate is NULL"),
                     lambda: ctx.raw.fmi2SerializeFMUstate(inst.c, None, buf, 64))
        call_checked(inst, ERROR, ("fmi2SetFMUstate", "FMUstate is NULL"),
                     lambda: ctx.raw.fmi2SetFMUstate(inst.c, None))
        ctx.usable_after_reset(inst)

    def deser_row(label, words, make):
        @row(P + "deserialize/" + label, mid, "Error",
             "fmi2DeSerializeFMUstate of %s data: refused, no state created or changed" % label)
        def _(ctx):
            inst = ctx.ready()
            for k in range(3):
                assert inst.step(k * T_S, T_S) == OK
            good = fmu_state_bytes(ctx, inst)
            data = make(ctx, good)
            # into a new state: *state stays NULL
            s = c_void_p()
            call_checked(inst, ERROR, ("fmi2DeSerializeFMUstate",) + words,
                         lambda: ctx.raw.fmi2DeSerializeFMUstate(inst.c, data, len(data), byref(s)))
            assert s.value is None
            # into an existing state: left as it was
            st, keep = inst.get_state()
            assert st == OK
            call_checked(inst, ERROR, words,
                         lambda: ctx.raw.fmi2DeSerializeFMUstate(inst.c, data, len(data),
                                                                 byref(keep)))
            assert inst.serialize(keep) == good
            assert inst.set_state(keep) == OK
            assert inst.step(3 * T_S, T_S) == OK
            assert inst.free_state(keep) == OK
            ctx.usable_after_reset(inst)

    deser_row("empty", ("too short",), lambda ctx, b: b"")
    for cut in (1, 8, 12, 19, 40):
        deser_row("truncated-to-%d" % cut, ("",), lambda ctx, b, cut=cut: b[:cut])
    deser_row("truncated-half", ("",), lambda ctx, b: b[:len(b) // 2])
    deser_row("truncated-by-1", ("checksum",), lambda ctx, b: b[:-1])
    deser_row("truncated-by-9-resealed", ("truncated",), lambda ctx, b: reseal(b[:-17]))
    deser_row("one-extra-byte", ("checksum",), lambda ctx, b: b + b"\0")
    deser_row("extra-byte-resealed", ("trailing bytes",), lambda ctx, b: reseal(b[:-8] + b"\0"))
    deser_row("wrong-magic", ("wrong magic",), lambda ctx, b: b"X" + b[1:])
    deser_row("flipped-checksum", ("checksum",), lambda ctx, b: b[:-1] + bytes([b[-1] ^ 1]))
    deser_row("flipped-body-byte", ("checksum",),
              lambda ctx, b: b[:len(b) // 2] + bytes([b[len(b) // 2] ^ 0x40]) + b[len(b) // 2 + 1:])
    deser_row("zeros", ("wrong magic",), lambda ctx, b: bytes(len(b)))
    # the version after the one this FMU writes (read from the blob, so a format bump keeps it
    # "other")
    deser_row("other-version", ("has format version", "this FMU reads version"),
              lambda ctx, b: reseal(b[:8] + struct.pack("<I", struct.unpack("<I", b[8:12])[0] + 1)
                                    + b[12:-8]))
    deser_row("version-0xffffffff", ("format version 4294967295",),
              lambda ctx, b: reseal(b[:8] + struct.pack("<I", 0xFFFFFFFF) + b[12:-8]))
    deser_row("guid-length-huge", ("truncated",),
              lambda ctx, b: reseal(b[:12] + struct.pack("<I", 0xFFFFFFFF) + b[16:-8]))
    deser_row("other-guid-resealed", ("belongs to GUID",),
              lambda ctx, b: reseal(b[:17] + bytes([b[17] ^ 1]) + b[18:-8]))

    def other_fmus(ctx, b):
        o = ctx.new_other()
        ctx.to_state(o, "StepComplete")
        return fmu_state_bytes(ctx, o)

    deser_row("other-fmus-state", ("GUID",), other_fmus)

    def patch(b, off, raw):
        return reseal(b[:off] + raw + b[off + len(raw):-8])

    deser_row("unknown-fmi-state-resealed", ("unknown FMI state",),
              lambda ctx, b: patch(b, layout(b)["state"], b"\x09"))
    deser_row("nan-time-resealed", ("non-finite",),
              lambda ctx, b: patch(b, layout(b)["time"], struct.pack("<d", float("nan"))))
    deser_row("variable-count-resealed", ("variables",),
              lambda ctx, b: patch(b, layout(b)["nvars"], struct.pack("<I", 3)))
    def out_of_range(ctx, b):
        # the settable variables are serialized in table order; take the first with a maximum
        settable = [v for v in ctx.md["vars"] if v["causality"] != "output"]
        i = [k for k, v in enumerate(settable) if v["max"] is not None][0]
        return patch(b, layout(b)["first_var"] + 8 * i, struct.pack("<d", 1e308))

    deser_row("parameter-out-of-range-resealed", ("above its maximum",), out_of_range)
    deser_row("last-field-nan-resealed", ("non-finite",),
              lambda ctx, b: patch(b, len(b) - 16, struct.pack("<d", float("inf"))))

    @row(P + "fmu-state/free-twice", mid, "OK",
         "fmi2FreeFMUstate twice through the same pointer (set to NULL by the first) and of NULL")
    def _(ctx):
        inst = ctx.ready()
        st, s = inst.get_state()
        assert st == OK and s.value
        call_checked(inst, OK, (), lambda: inst.free_state(s))
        assert s.value is None
        call_checked(inst, OK, (), lambda: inst.free_state(s))
        call_checked(inst, OK, (), lambda: ctx.raw.fmi2FreeFMUstate(inst.c, None))
        ctx.usable_after_reset(inst)

    @row(P + "fmu-state/foreign-pointer", mid, "Error",
         "fmi2SetFMUstate / FreeFMUstate / GetFMUstate with a pointer the FMU did not create")
    def _(ctx):
        inst = ctx.ready()
        junk = ctypes.create_string_buffer(4096)
        p = ctypes.cast(junk, c_void_p)
        call_checked(inst, ERROR, ("fmi2SetFMUstate", "not created by this FMU"),
                     lambda: ctx.raw.fmi2SetFMUstate(inst.c, p))
        q = c_void_p(p.value)
        call_checked(inst, ERROR, ("fmi2FreeFMUstate", "not created by this FMU"),
                     lambda: ctx.raw.fmi2FreeFMUstate(inst.c, byref(q)))
        call_checked(inst, ERROR, ("fmi2GetFMUstate", "not created by this FMU"),
                     lambda: ctx.raw.fmi2GetFMUstate(inst.c, byref(q)))
        assert junk.raw == bytes(4096)
        ctx.usable_after_reset(inst)

    @row(P + "fmu-state/other-fmus-state", mid, "Error",
         "fmi2SetFMUstate / SerializedFMUstateSize with a live state of the other FMU")
    def _(ctx):
        inst = ctx.ready()
        o = ctx.new_other()
        ctx.to_state(o, "StepComplete")
        st, s = o.get_state()
        assert st == OK
        call_checked(inst, ERROR, ("fmi2SetFMUstate", "not created by this FMU"),
                     lambda: ctx.raw.fmi2SetFMUstate(inst.c, s))
        n = c_size_t()
        call_checked(inst, ERROR, ("not created by this FMU",),
                     lambda: ctx.raw.fmi2SerializedFMUstateSize(inst.c, s, byref(n)))
        assert o.set_state(s) == OK and o.free_state(s) == OK
        ctx.usable_after_reset(inst)

    @row(P + "fmu-state/set-restores-state-machine", mid, "OK",
         "a state taken in InitializationMode, set in StepComplete, brings the instance back")
    def _(ctx):
        inst = ctx.ready("InitializationMode")
        st, s = inst.get_state()
        assert inst.exit() == OK and inst.step(0.0, T_S) == OK
        call_checked(inst, OK, (), lambda: inst.set_state(s))
        call_checked(inst, ERROR, ("illegal call in state InitializationMode",),
                     lambda: inst.step(0.0, T_S))
        assert inst.exit() == OK and inst.step(0.0, T_S) == OK
        assert inst.free_state(s) == OK
        ctx.usable_after_reset(inst)

    # ---- optional functions and status queries in legal states ----
    for fn, want, words in [("fmi2GetDirectionalDerivative", ERROR, ("not provided",)),
                            ("fmi2SetRealInputDerivatives", ERROR, ("canInterpolateInputs",)),
                            ("fmi2GetRealOutputDerivatives", ERROR, ("maxOutputDerivativeOrder",)),
                            ("fmi2GetStatus", DISCARD, ("no status of this kind",)),
                            ("fmi2GetIntegerStatus", DISCARD, ("no status of this kind",)),
                            ("fmi2GetStringStatus", DISCARD, ("no status of this kind",))]:
        @row(P + "unsupported/" + fn, mid, STATUS[want], fn + " in StepComplete")
        def _(ctx, fn=fn, want=want, words=words):
            inst = ctx.ready()
            call_checked(inst, want, (fn,) + words, lambda: valid_call(ctx, fn, inst.c))
            ctx.usable_after_reset(inst)

    for fn, kind in [("fmi2GetRealStatus", 0), ("fmi2GetRealStatus", 99),
                     ("fmi2GetBooleanStatus", 0), ("fmi2GetBooleanStatus", -1)]:
        @row(P + "status-kind/%s/%d" % (fn, kind), mid, "Discard",
             "%s with the status kind %d" % (fn, kind))
        def _(ctx, fn=fn, kind=kind):
            inst = ctx.ready()
            out = (c_double if "Real" in fn else c_int)()
            call_checked(inst, DISCARD, (fn, "status kind %d" % kind),
                         lambda: getattr(ctx.raw, fn)(inst.c, kind, byref(out)))
            ctx.usable_after_reset(inst)


# ---------------------------------------------------------------------------------------------
# Entry point of a row process
# ---------------------------------------------------------------------------------------------


def main(argv):
    dirs = json.loads(os.environ["IFSMO_MATRIX_DIRS"])
    mds = {m: read_md(os.path.join(dirs[m], "modelDescription.xml")) for m in IDS}
    build_rows(mds)
    raws = {m: RawFMU(dirs[m], m) for m in IDS}
    failed = 0
    for rid in argv:
        mid, want, what, f = ROWS[rid]
        other = [m for m in IDS if m != mid][0]
        ctx = Ctx(mid, mds[mid], raws[mid], raws[other], mds[other])
        try:
            f(ctx)
            print("PASS", rid)
        except Exception:
            failed += 1
            print("FAIL", rid, "(expected %s: %s)" % (want, what))
            traceback.print_exc(file=sys.stdout)
        finally:
            ctx.free_all()
        sys.stdout.flush()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
