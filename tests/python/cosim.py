"""Closed loop of IfsmoController.fmu and SpmsmPlant.fmu through FMPy's FMU2Slave.

A Jacobi master at h = T_s: both units step from t_k with the outputs of t_k, exactly like
the Rust runner in src/sim (so the results can be compared sample by sample).
"""
import ctypes
import math
import os
import shutil
import sys
import tempfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from fmi2raw import make_logger

RPM = 60.0 / (2.0 * math.pi)
ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "packaging"))
from fmpy_loop import Setpoints  # noqa: E402  (the event loop of packaging/reproduce.py's master)
FMU_DIR = os.path.join(ROOT, "target", "fmu")


class _Sink(list):
    """Adapts make_logger's (name, status, category, text) records to (status, category, text)."""

    def __init__(self, target):
        super().__init__()
        self.target = target

    def append(self, rec):
        self.target.append(rec[1:])


class Unit:
    """One FMU instance with name-based access and a log of its messages."""

    def __init__(self, fmu_path, instance_name, start_values=None, t_start=0.0, stop=None,
                 logging_on=False):
        self.md = read_model_description(fmu_path)
        self.dir = extract(fmu_path, unzipdir=tempfile.mkdtemp(prefix="fmu_"))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages = []
        self._cb = fmi2CallbackFunctions()

        # A plain fmi2CallbackLoggerTYPE only sees the printf format ("%s"), not the text, and
        # FMPy's addLoggerProxy is one global logger for all instances; fmi2raw.make_logger
        # reads the single "%s" argument the FMUs pass (see fmi2raw.py).
        sink = _Sink(self.messages)
        self._logger = make_logger(sink)
        self._cb.logger = ctypes.cast(self._logger, fmi2CallbackLoggerTYPE)
        # canNotUseMemoryManagementFunctions = true: allocateMemory/freeMemory stay NULL.
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=instance_name)
        self.slave.instantiate(callbacks=self._cb, loggingOn=logging_on)
        try:
            self.slave.setupExperiment(startTime=t_start, stopTime=stop)
            self.slave.enterInitializationMode()
            if start_values:
                self.set_many(start_values)
            self.slave.exitInitializationMode()
        except Exception as e:  # the FMU's own log lines say why (commission.py reports them)
            e.fmu_messages = self.messages
            try:
                self.close()
            except Exception:
                pass
            raise

    def vr(self, name):
        return self.vars[name].valueReference

    def set_many(self, values):
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Real":
                self.slave.setReal([v.valueReference], [float(value)])
            elif v.type == "Boolean":
                self.slave.setBoolean([v.valueReference], [bool(value)])
            elif v.type == "Enumeration" and isinstance(value, str):
                item = next(i for i in v.declaredType.items if i.name == value)
                self.slave.setInteger([v.valueReference], [int(item.value)])
            else:
                self.slave.setInteger([v.valueReference], [int(value)])

    def close(self):
        try:
            self.slave.terminate()
        finally:
            self.slave.freeInstance()
            shutil.rmtree(self.dir, ignore_errors=True)


class FmuPlant:
    """SpmsmPlant.fmu behind the plant interface of closed_loop()."""

    def __init__(self, fmu_dir, plant_params):
        self.unit = Unit(os.path.join(fmu_dir, "SpmsmPlant.fmu"), "plant", plant_params)
        self._in = [self.unit.vr(n) for n in ("u_a", "u_b", "u_c", "load_torque")]
        self._out = [self.unit.vr(n) for n in ("i_a", "i_b", "i_c", "theta_e", "omega_m")]

    def outputs(self):
        """i_a, i_b, i_c (A), theta_e (rad), omega_m (rad/s)."""
        return self.unit.slave.getReal(self._out)

    def step(self, u_abc, load, t, h):
        self.unit.slave.setReal(self._in, [u_abc[0], u_abc[1], u_abc[2], load])
        self.unit.slave.doStep(t, h)

    def close(self):
        self.unit.close()


def closed_loop(events, duration, controller_params=None, plant_params=None, u_dc=300.0,
                fmu_dir=FMU_DIR, record_every=1, plant=None):
    """Run the loop. `events` = [(t, 'speed', rpm) | (t, 'load', Nm)], sorted by time.
    `plant`: any object with outputs() and step(u_abc, load, t, h) (default: SpmsmPlant.fmu).

    Returns a dict of numpy arrays (time t_k+1 after sample k): t, n_ref, n, n_est (r/min),
    theta, theta_est (rad), e_alpha, e_beta, i_q, locked, i_mag (|i_alpha_beta|, A).
    """
    ctrl = Unit(os.path.join(fmu_dir, "IfsmoController.fmu"), "controller", controller_params)
    plant = plant or FmuPlant(fmu_dir, plant_params)
    try:
        t_s = ctrl.slave.getReal([ctrl.vr("control.Ts")])[0]
        c_in = [ctrl.vr(n) for n in ("i_a", "i_b", "i_c", "u_dc", "speed_ref")]
        c_out = [ctrl.vr(n) for n in ("u_a", "u_b", "u_c", "speed_est", "theta_est",
                                      "e_alpha_est", "e_beta_est", "i_q")]
        c_lock = [ctrl.vr("observer_locked")]
        n = int(round(duration / t_s))
        rows = []
        u = [0.0, 0.0, 0.0]
        y = plant.outputs()
        setpoints = Setpoints(events)
        cs = ctrl.slave
        for k in range(n):
            t = k * t_s
            speed, load = setpoints.at(t)
            cs.setReal(c_in, [y[0], y[1], y[2], u_dc, speed / RPM])
            cs.doStep(t, t_s)
            plant.step(u, load, t, t_s)
            o = cs.getReal(c_out)
            u = o[0:3]
            y = plant.outputs()
            if k % record_every == 0 or k == n - 1:
                locked = cs.getBoolean(c_lock)[0]
                # |i_alpha_beta| (amplitude-invariant Clarke): the phase-current amplitude
                i_al = (2.0 * y[0] - y[1] - y[2]) / 3.0
                i_be = (y[1] - y[2]) / math.sqrt(3.0)
                rows.append(((k + 1) * t_s, speed, y[4] * RPM, o[3] * RPM, y[3], o[4],
                             o[5], o[6], o[7], load, bool(locked), math.hypot(i_al, i_be)))
        a = np.array(rows, dtype=float)
        names = ["t", "n_ref", "n", "n_est", "theta", "theta_est", "e_alpha", "e_beta",
                 "i_q", "load", "locked", "i_mag"]
        return {name: a[:, i] for i, name in enumerate(names)}
    finally:
        ctrl.close()
        plant.close()


def wrap_pi(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi
