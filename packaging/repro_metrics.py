"""Figures the report derives from the FMPy results beyond the per-segment metrics of
fmpy_loop: the noise curve's points and the agreement with the in-process runs."""
import math

from repro_run import NOISE_LSB


def noise_points(res, name, seg):
    """(noise in LSB rms, angle error max in deg, fluctuation in r/min) of the noise runs."""
    pts = []
    for k in NOISE_LSB:
        segs = res.get((name, f"IFSMO_noise{k}"))
        if segs and len(segs) > seg:
            s = segs[seg]
            pts.append((k, math.degrees(s["angle_err_max"]), s["fluctuation"], s["locked_fraction"]))
    return pts


def reference_differences(res, ref):
    """|FMPy − in-process| of fluctuation, steady speed error and angle error, every segment of
    every run that has an in-process reference."""
    diffs = []
    for (name, obs), segs in res.items():
        r = ref.get((name, obs))
        if r and "segments" in r:
            for a, b in zip(segs, r["segments"]):
                for key in ("fluctuation", "angle_err_max", "max_speed_err_steady"):
                    diffs.append(abs(a[key] - b[key]))
    return diffs
