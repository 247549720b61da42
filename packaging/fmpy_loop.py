"""The FMPy co-simulation of IfsmoController.fmu with SpmsmPlant.fmu and the metrics of
docs/design.md §7, shared by packaging/reproduce.py and packaging/sweep.py.

This module derives no path from its own location: a sweep ships it to Dask workers that have
no checkout of this repository, together with the FMUs themselves (`fmu_blob`), which each
worker process extracts once and keeps, keyed by the SHA-256 of their bytes.
"""
import atexit
import ctypes
import hashlib
import io
import math
import shutil
import tempfile
import time

import numpy as np

RPM = 60.0 / (2.0 * math.pi)
STEADY_WINDOW = 0.020
BAND = 0.02


# ---------------------------------------------------------------------------------------------
# FMPy co-simulation
# ---------------------------------------------------------------------------------------------

_EXTRACTED = {}


def fmu_blob(path):
    """An FMU as data: {"name", "sha256", "data"}; what a sweep sends to its workers."""
    with open(path, "rb") as f:
        data = f.read()
    return {"name": path.replace("\\", "/").rsplit("/", 1)[-1], "sha256": hashlib.sha256(data).hexdigest(),
            "data": data}


def _extracted(fmu):
    """Extract each FMU once per process (a sweep worker runs many points). `fmu` is a path or
    a blob of fmu_blob(); a blob is known by its content hash, a path by itself."""
    from fmpy import extract, read_model_description
    key = fmu["sha256"] if isinstance(fmu, dict) else fmu
    if key not in _EXTRACTED:
        src = io.BytesIO(fmu["data"]) if isinstance(fmu, dict) else fmu
        d = extract(src, unzipdir=tempfile.mkdtemp(prefix="fmu_"))
        atexit.register(shutil.rmtree, d, True)
        if isinstance(fmu, dict):
            src.seek(0)
        _EXTRACTED[key] = (d, read_model_description(src))
    return _EXTRACTED[key]


# The FMUs call their logger as logger(env, instance, status, category, "%s", text): with the
# vararg declared as a sixth pointer argument the callback gets the text (x86-64 passes the first
# six pointer arguments in registers, variadic or not).
_LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                           ctypes.c_char_p, ctypes.c_void_p)


def _errors_logger(errors):
    """A logger keeping the text of the FMU's error messages (status >= fmi2Discard) in `errors`."""
    def log(env, instance, status, category, fmt, text):
        if status >= 2:
            errors.append(ctypes.string_at(text).decode("utf-8", "replace") if fmt == b"%s" and text
                          else (fmt or b"").decode("utf-8", "replace"))
    return _LOGGER(log)


def _unit(fmu, name, start_values):
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    d, md = _extracted(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.fmu_errors = []
    s.fmu_logger = _errors_logger(s.fmu_errors)  # kept alive with the slave
    cb = fmi2CallbackFunctions()
    cb.logger = ctypes.cast(s.fmu_logger, fmi2CallbackLoggerTYPE)
    s.instantiate(callbacks=cb)
    try:
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        vars_ = {v.name: v for v in md.modelVariables}
        for k, v in start_values.items():
            var = vars_[k]
            if var.type == "Enumeration" and isinstance(v, str):  # a profile's item name
                v = next(int(i.value) for i in var.declaredType.items if i.name == v)
            if var.type == "Real":
                s.setReal([var.valueReference], [float(v)])
            elif var.type == "Boolean":
                s.setBoolean([var.valueReference], [bool(v)])
            else:
                s.setInteger([var.valueReference], [int(v)])
        s.exitInitializationMode()
    except Exception as e:
        s.freeInstance()
        said = f": {s.fmu_errors[-1]}" if s.fmu_errors else ""
        raise RuntimeError(f"{md.modelName} refused to initialize ({e}){said}") from e
    return s, {k: v.valueReference for k, v in vars_.items()}


def _raw(slave, name):
    """The C function `name` of the library an FMPy slave loaded, with its FMI 2.0 signature."""
    from fmpy.fmi2 import fmi2Real, fmi2ValueReference
    f = getattr(slave.dll, name)
    vr = ctypes.POINTER(fmi2ValueReference)
    f.argtypes = {
        "fmi2SetReal": [ctypes.c_void_p, vr, ctypes.c_size_t, ctypes.POINTER(fmi2Real)],
        "fmi2GetReal": [ctypes.c_void_p, vr, ctypes.c_size_t, ctypes.POINTER(fmi2Real)],
        "fmi2GetBoolean": [ctypes.c_void_p, vr, ctypes.c_size_t, ctypes.POINTER(ctypes.c_int)],
        "fmi2DoStep": [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int],
    }[name]
    f.restype = ctypes.c_int
    return f


class Stopped(RuntimeError):
    """The controller ended the simulation (fmi2Discard from fmi2DoStep: its supervision
    stopped the drive); a result of the point, not a failure to run it."""


class Setpoints:
    """A scenario's events as a closed loop reaches them: `events` = [(t, "speed", r/min) |
    (t, "load", N·m)] in time order; `at(t)` applies every event due by t (1 ps of slack) and
    returns the speed reference and the load torque. The one event loop of the FMPy masters
    (cosimulate below and tests/python/cosim.py)."""

    def __init__(self, events):
        self.events, self.next = events, 0
        self.speed, self.load = 0.0, 0.0

    def at(self, t):
        ev = self.events
        while self.next < len(ev) and ev[self.next][0] <= t + 1e-12:
            if ev[self.next][1] == "speed":
                self.speed = ev[self.next][2]
            else:
                self.load = ev[self.next][2]
            self.next += 1
        return self.speed, self.load


def cosimulate(run, controller, plant, scale=1.0):
    """Closed loop at h = T_s, Jacobi (both units step from t_k with the outputs of t_k).
    `controller`, `plant`: the FMUs (paths or fmu_blob()s).

    Returns full-rate numpy arrays of the true and estimated quantities at t_k+1.
    """
    from fmpy.fmi2 import fmi2Real, fmi2ValueReference
    ctrl, cv = _unit(controller, "controller", run["controller"])
    try:
        plant, pv = _unit(plant, "plant", run["plant"])
    except BaseException:
        ctrl.terminate()
        ctrl.freeInstance()
        raise
    try:
        t_s = run["T_s"]
        n = int(round(run["duration"] * scale / t_s))

        def arr(ty, xs):
            return (ty * len(xs))(*xs)

        c_in_vr = arr(fmi2ValueReference, [cv[k] for k in ("i_a", "i_b", "i_c", "u_dc", "speed_ref")])
        c_out_names = ("u_a", "u_b", "u_c", "speed_est", "theta_est", "e_alpha_est",
                       "e_beta_est", "i_q", "duty_a", "duty_b", "duty_c")
        c_out_vr = arr(fmi2ValueReference, [cv[k] for k in c_out_names])
        lock_vr = arr(fmi2ValueReference, [cv["observer_locked"]])
        # the plant takes the phase voltages (averaged inverter) and the duty cycles (switched)
        p_in_vr = arr(fmi2ValueReference, [pv[k] for k in ("u_a", "u_b", "u_c", "load_torque",
                                                           "duty_a", "duty_b", "duty_c")])
        p_out_vr = arr(fmi2ValueReference, [pv[k] for k in ("i_a", "i_b", "i_c", "theta_e", "omega_m")])
        c_in = (fmi2Real * 5)()
        c_out = (fmi2Real * 11)()
        p_in = (fmi2Real * 7)(0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.5)
        p_out = (fmi2Real * 5)()
        lock = (ctypes.c_int * 1)()
        # The per-sample calls go straight to the functions of the libraries FMPy loaded, with
        # fixed argument arrays; every status is checked (FMPy's checked wrappers cost ~3x more).
        c_set, c_get, c_step, c_getb = (_raw(ctrl, f) for f in ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep", "fmi2GetBoolean"))
        p_set, p_get, p_step = (_raw(plant, f) for f in ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep"))
        cc, pc = ctrl.component, plant.component
        setpoints = Setpoints(sorted(run["events"]))
        rec_c = np.empty((n, 11))  # controller outputs, c_out_names order
        rec_p = np.empty((n, 5))  # plant outputs i_a, i_b, i_c, theta_e, omega_m
        rec_x = np.empty((n, 3))  # speed reference (r/min), load (N·m), observer_locked
        warn = np.zeros(n)
        c_view, p_view = np.frombuffer(c_out), np.frombuffer(p_out)
        p_get(pc, p_out_vr, 5, p_out)
        c_in[3] = run["u_dc"]
        for k in range(n):
            t = k * t_s
            speed, load = setpoints.at(t)
            c_in[0], c_in[1], c_in[2], c_in[4] = p_out[0], p_out[1], p_out[2], speed / RPM
            p_in[3] = load
            # fmi2Warning (1) is a supervision event of the controller (a restart of the start-up),
            # counted; anything worse fails the run
            status = c_set(cc, c_in_vr, 5, c_in)
            stepped = c_step(cc, t, t_s, 1)
            status = max(status, stepped, p_set(pc, p_in_vr, 7, p_in), p_step(pc, t, t_s, 1),
                         c_get(cc, c_out_vr, 11, c_out), p_get(pc, p_out_vr, 5, p_out),
                         c_getb(cc, lock_vr, 1, lock))
            if status > 1:
                said = "; ".join(ctrl.fmu_errors[-1:] + plant.fmu_errors[-1:])
                if stepped == 2 and status == 2:  # fmi2Discard from the controller's step alone
                    raise Stopped(f"{run['name']} {run['observer']}: the controller stopped the simulation "
                                  f"at t = {t}: {said}")
                raise RuntimeError(f"{run['name']} {run['observer']}: an FMI call failed at t = {t}: {said}")
            warn[k] = status
            p_in[0], p_in[1], p_in[2] = c_out[0], c_out[1], c_out[2]
            p_in[4], p_in[5], p_in[6] = c_out[8], c_out[9], c_out[10]
            rec_c[k] = c_view
            rec_p[k] = p_view
            rec_x[k] = (speed, load, lock[0])
        return {
            "t": (np.arange(n) + 1) * t_s, "n_ref": rec_x[:, 0], "n": rec_p[:, 4] * RPM,
            "n_est": rec_c[:, 3] * RPM, "theta": rec_p[:, 3], "theta_est": rec_c[:, 4],
            "e_alpha": rec_c[:, 5], "e_beta": rec_c[:, 6], "i_q": rec_c[:, 7],
            "load": rec_x[:, 1], "locked": rec_x[:, 2], "warnings": warn,
        }
    finally:
        for s in (ctrl, plant):
            s.terminate()
            s.freeInstance()


def wrap_pi(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def metrics(run, tr, scale=1.0):
    """Metrics of docs/design.md §7 per segment (the same definitions as src/sim/metrics.rs)."""
    t = tr["t"]
    dur = run["duration"] * scale
    times = sorted({e[0] for e in run["events"]} | {dur})
    segs = []
    evs = sorted(run["events"])
    for j, (t0, kind, value) in enumerate(evs):
        if j + 1 < len(evs) and abs(evs[j + 1][0] - t0) < 1e-12:
            continue
        if t0 >= dur:
            continue
        t1 = min(x for x in times if x > t0 + 1e-12)
        k0 = np.searchsorted(t, t0 + 1e-12, side="right")
        k1 = min(np.searchsorted(t, t1 + 1e-12, side="right"), len(t))
        ks = min(np.searchsorted(t, max(t1 - STEADY_WINDOW, t0) + 1e-12, side="right"), k1 - 1)
        n, n_est, n_ref = tr["n"][k0:k1], tr["n_est"][k0:k1], tr["n_ref"][k1 - 1]
        outside = np.nonzero(np.abs(n - n_ref) > BAND * abs(n_ref))[0]
        if len(outside) == 0:
            conv = 0.0
        elif outside[-1] + 1 < len(n):
            conv = t[k0 + outside[-1] + 1] - t0
        else:
            conv = None
        st = slice(ks, k1)
        ang = np.abs(wrap_pi(tr["theta_est"][st] - tr["theta"][st]))
        tr_part = slice(k0, ks)
        segs.append({
            "t_start": t0, "kind": kind, "n_ref": n_ref, "convergence": conv,
            "fluctuation": float(np.ptp(tr["n"][st])),
            "mean_speed": float(np.mean(tr["n"][st])),
            "max_speed_err_transient": float(np.max(np.abs(tr["n_est"][tr_part] - tr["n"][tr_part]), initial=0.0)),
            "max_speed_err_steady": float(np.max(np.abs(tr["n_est"][st] - tr["n"][st]))),
            "angle_err_mean": float(ang.mean()), "angle_err_max": float(ang.max()),
            "max_drop": float(np.max(np.sign(n_ref) * (n_ref - n))) if kind == "load" else 0.0,
            "locked_fraction": float(tr["locked"][st].mean()),
            "events": int(np.sum(tr["warnings"][k0:k1])) if "warnings" in tr else 0,
        })
    return segs


# ---------------------------------------------------------------------------------------------
# One point of a robustness sweep (packaging/sweep.py); runs on a Dask worker
# ---------------------------------------------------------------------------------------------

SWEEP_OBSERVERS = {"IFSMO": 1, "FSMO": 2, "SMO_LPF": 3}


def sweep_point(point, base_run, ctrl_profile, plant_profile, controller, plant):
    """One co-simulation of a sweep. Returns its row: status "ok" (it ran; stable or not is in
    the metrics), "stopped" (the controller's supervision ended it: unstable) or "failed" (it
    could not be run: the error says why)."""
    t0 = time.time()
    run = dict(base_run)
    run["controller"] = {**ctrl_profile, **base_run["controller"], **point["params"],
                         "observer.kind": SWEEP_OBSERVERS[point["observer"]]}
    run["plant"] = {**plant_profile, **base_run["plant"]}
    if point["speed"] is not None:
        run["events"] = [[t, k, point["speed"] if k == "speed" else v] for t, k, v in base_run["events"]]
    row = {"key": point["key"], "observer": point["observer"],
           "speed_rpm": point["speed"] if point["speed"] is not None else "",
           "params": point["params_json"], "error": ""}
    try:
        tr = cosimulate(run, controller, plant)
        s = metrics(run, tr)[-1]
        finite = bool(np.all(np.isfinite(tr["n"])))
        row.update({
            "status": "ok", "ok": finite, "locked": s["locked_fraction"] >= 0.99,
            "converged": s["convergence"] is not None,
            "convergence_ms": "" if s["convergence"] is None else s["convergence"] * 1e3,
            "fluctuation_rpm": s["fluctuation"], "speed_err_steady_rpm": s["max_speed_err_steady"],
            "angle_err_mean_rad": s["angle_err_mean"], "angle_err_max_rad": s["angle_err_max"],
        })
    except Stopped as e:  # a diverged point is a result, not a crash of the sweep
        row.update({"status": "stopped", "ok": False, "locked": False, "converged": False,
                    "error": str(e)[:200]})
    except Exception as e:  # could not be run at all: counted and reported as failed
        row.update({"status": "failed", "ok": False, "locked": False, "converged": False,
                    "error": f"{type(e).__name__}: {e}"[:300]})
    row["seconds"] = round(time.time() - t0, 3)
    return row


def cached():
    """The keys (content hashes, or paths) of the FMUs this process has extracted."""
    return sorted(_EXTRACTED)
