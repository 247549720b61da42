"""Raw ctypes access to an FMI 2.0 Co-Simulation binary, for error-path tests.

Why not FMPy's logger proxy: `fmpy.logging.addLoggerProxy` keeps ONE global Python logger
(the last one registered receives every instance's messages), and without it a ctypes callback
only sees the printf format, not the text. Our FMUs always call the logger as
`logger(env, instanceName, status, category, "%s", text)` (src/fmi2/glue/instance.rs, Instance::log), so
a callback that declares the vararg as a sixth pointer argument receives `text` directly: on
x86-64 System V the first six integer/pointer arguments travel in registers whether the callee
is variadic or not. Any other format is recorded verbatim (prefixed "FORMAT:") so a test can
see that the "%s" convention was broken; the extra argument is then not read.
"""
import ctypes
import os
from ctypes import (CFUNCTYPE, POINTER, Structure, byref, c_char_p, c_double, c_int, c_size_t,
                    c_uint, c_void_p)

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
fmi2CoSimulation = 1

LoggerTYPE = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p, c_void_p)


class Callbacks(Structure):
    _fields_ = [
        ("logger", LoggerTYPE),
        ("allocateMemory", c_void_p),
        ("freeMemory", c_void_p),
        ("stepFinished", c_void_p),
        ("componentEnvironment", c_void_p),
    ]


def make_logger(sink):
    """A LoggerTYPE callback appending (instance name, status, category, message) to `sink`."""

    def on_log(env, name, status, category, fmt, arg):
        if fmt == b"%s" and arg:
            text = ctypes.string_at(arg).decode("utf-8", "replace")
        else:
            text = "FORMAT:" + (fmt or b"").decode("utf-8", "replace")
        sink.append(((name or b"").decode("utf-8", "replace"), status,
                     (category or b"<NULL>").decode("utf-8", "replace"), text))

    return LoggerTYPE(on_log)


class RawFMU:
    """The shared library of one extracted FMU, with typed fmi2 entry points."""

    def __init__(self, unzipdir, model_identifier):
        self.path = os.path.join(unzipdir, "binaries", "linux64", model_identifier + ".so")
        self.lib = ctypes.CDLL(self.path)
        L = self.lib
        comp = c_void_p
        vrs = POINTER(c_uint)

        def sig(name, restype, *argtypes):
            f = getattr(L, name)
            f.restype = restype
            f.argtypes = list(argtypes)
            setattr(self, name, f)

        sig("fmi2Instantiate", c_void_p, c_char_p, c_int, c_char_p, c_char_p, POINTER(Callbacks),
            c_int, c_int)
        sig("fmi2FreeInstance", None, comp)
        sig("fmi2SetDebugLogging", c_int, comp, c_int, c_size_t, POINTER(c_char_p))
        sig("fmi2SetupExperiment", c_int, comp, c_int, c_double, c_double, c_int, c_double)
        sig("fmi2EnterInitializationMode", c_int, comp)
        sig("fmi2ExitInitializationMode", c_int, comp)
        sig("fmi2Terminate", c_int, comp)
        sig("fmi2Reset", c_int, comp)
        sig("fmi2GetReal", c_int, comp, vrs, c_size_t, POINTER(c_double))
        sig("fmi2SetReal", c_int, comp, vrs, c_size_t, POINTER(c_double))
        sig("fmi2GetInteger", c_int, comp, vrs, c_size_t, POINTER(c_int))
        sig("fmi2SetInteger", c_int, comp, vrs, c_size_t, POINTER(c_int))
        sig("fmi2GetBoolean", c_int, comp, vrs, c_size_t, POINTER(c_int))
        sig("fmi2SetBoolean", c_int, comp, vrs, c_size_t, POINTER(c_int))
        sig("fmi2DoStep", c_int, comp, c_double, c_double, c_int)
        sig("fmi2GetRealStatus", c_int, comp, c_int, POINTER(c_double))
        sig("fmi2GetBooleanStatus", c_int, comp, c_int, POINTER(c_int))
        sig("fmi2GetFMUstate", c_int, comp, POINTER(c_void_p))
        sig("fmi2SetFMUstate", c_int, comp, c_void_p)
        sig("fmi2FreeFMUstate", c_int, comp, POINTER(c_void_p))
        sig("fmi2SerializedFMUstateSize", c_int, comp, c_void_p, POINTER(c_size_t))
        sig("fmi2SerializeFMUstate", c_int, comp, c_void_p, c_char_p, c_size_t)
        sig("fmi2DeSerializeFMUstate", c_int, comp, c_char_p, c_size_t, POINTER(c_void_p))
        sig("fmi2GetTypesPlatform", c_char_p)
        sig("fmi2GetVersion", c_char_p)
        sig("fmi2GetString", c_int, comp, vrs, c_size_t, POINTER(c_char_p))
        sig("fmi2SetString", c_int, comp, vrs, c_size_t, POINTER(c_char_p))
        sig("fmi2GetDirectionalDerivative", c_int, comp, vrs, c_size_t, vrs, c_size_t,
            POINTER(c_double), POINTER(c_double))
        sig("fmi2SetRealInputDerivatives", c_int, comp, vrs, c_size_t, POINTER(c_int),
            POINTER(c_double))
        sig("fmi2GetRealOutputDerivatives", c_int, comp, vrs, c_size_t, POINTER(c_int),
            POINTER(c_double))
        sig("fmi2CancelStep", c_int, comp)
        sig("fmi2GetStatus", c_int, comp, c_int, POINTER(c_int))
        sig("fmi2GetIntegerStatus", c_int, comp, c_int, POINTER(c_int))
        sig("fmi2GetStringStatus", c_int, comp, c_int, POINTER(c_char_p))


class Instance:
    """One instance created through RawFMU, with its own message log."""

    def __init__(self, raw, guid, name="inst", logging_on=True, callbacks="default",
                 resource_location=b"file:///tmp/resources"):
        self.raw = raw
        self.messages = []
        self._logger = make_logger(self.messages)
        if callbacks == "default":
            self.cb = Callbacks(logger=self._logger)
            cb_arg = byref(self.cb)
        elif callbacks is None:
            self.cb = None
            cb_arg = None
        else:
            self.cb = callbacks
            cb_arg = byref(callbacks)
        gb = guid.encode() if isinstance(guid, str) else guid
        nb = name.encode() if isinstance(name, str) else name
        self.c = raw.fmi2Instantiate(nb, fmi2CoSimulation, gb, resource_location, cb_arg, 0,
                                     1 if logging_on else 0)

    # -- helpers returning the fmi2Status --
    def setup(self, start=0.0, stop=None):
        return self.raw.fmi2SetupExperiment(self.c, 0, 0.0, start, 0 if stop is None else 1,
                                            0.0 if stop is None else stop)

    def enter(self):
        return self.raw.fmi2EnterInitializationMode(self.c)

    def exit(self):
        return self.raw.fmi2ExitInitializationMode(self.c)

    def init(self, start=0.0, stop=None, reals=None, ints=None):
        """Setup, enter, set start values, exit; asserts every call returns fmi2OK."""
        assert self.setup(start, stop) == OK, self.messages
        assert self.enter() == OK, self.messages
        for vr, v in (reals or {}).items():
            assert self.set_real([vr], [v]) == OK, self.messages
        for vr, v in (ints or {}).items():
            assert self.set_integer([vr], [v]) == OK, self.messages
        assert self.exit() == OK, self.messages

    def step(self, t, h):
        return self.raw.fmi2DoStep(self.c, t, h, 1)

    def set_real(self, vrs, values):
        n = len(vrs)
        return self.raw.fmi2SetReal(self.c, (c_uint * n)(*vrs), n, (c_double * n)(*values))

    def get_real(self, vrs):
        n = len(vrs)
        out = (c_double * n)()
        st = self.raw.fmi2GetReal(self.c, (c_uint * n)(*vrs), n, out)
        return st, list(out)

    def real(self, vrs):
        st, v = self.get_real(vrs)
        assert st == OK, self.messages
        return v

    def set_integer(self, vrs, values):
        n = len(vrs)
        return self.raw.fmi2SetInteger(self.c, (c_uint * n)(*vrs), n, (c_int * n)(*values))

    def get_integer(self, vrs):
        n = len(vrs)
        out = (c_int * n)()
        st = self.raw.fmi2GetInteger(self.c, (c_uint * n)(*vrs), n, out)
        return st, list(out)

    def set_boolean(self, vrs, values):
        n = len(vrs)
        return self.raw.fmi2SetBoolean(self.c, (c_uint * n)(*vrs), n,
                                       (c_int * n)(*[int(bool(v)) for v in values]))

    def get_state(self):
        s = c_void_p()
        st = self.raw.fmi2GetFMUstate(self.c, byref(s))
        return st, s

    def set_state(self, s):
        return self.raw.fmi2SetFMUstate(self.c, s)

    def free_state(self, s):
        return self.raw.fmi2FreeFMUstate(self.c, byref(s))

    def serialize(self, s):
        size = c_size_t()
        assert self.raw.fmi2SerializedFMUstateSize(self.c, s, byref(size)) == OK, self.messages
        buf = ctypes.create_string_buffer(size.value)
        assert self.raw.fmi2SerializeFMUstate(self.c, s, buf, size.value) == OK, self.messages
        return buf.raw

    def deserialize(self, data, size=None):
        s = c_void_p()
        n = len(data) if size is None else size
        st = self.raw.fmi2DeSerializeFMUstate(self.c, data, n, byref(s))
        return st, s

    def errors(self):
        return [m[3] for m in self.messages if m[1] >= ERROR]

    def last_error(self):
        e = self.errors()
        return e[-1] if e else ""

    def free(self):
        if self.c:
            self.raw.fmi2FreeInstance(self.c)
            self.c = None
