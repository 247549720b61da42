"""The report's plots (matplotlib, imported when a plot is drawn)."""
import os

import numpy as np

from fmpy_loop import STEADY_WINDOW, wrap_pi
from repro_metrics import noise_points


def plot_run(name, obs, tr, path):
    import matplotlib.pyplot as plt
    t = tr["t"] * 1e3
    fig, ax = plt.subplots(2, 3, figsize=(15, 7.5))
    a = ax.ravel()
    a[0].plot(t, tr["n"], label="actual n")
    a[0].plot(t, tr["n_est"], "--", label="estimated n̂")
    a[0].plot(t, tr["n_ref"], ":", color="gray", label="reference")
    a[0].set(title="(a) speed", xlabel="t [ms]", ylabel="r/min")
    a[0].legend()
    a[1].plot(t, tr["n_est"] - tr["n"])
    a[1].set(title="(b) speed error n̂ − n", xlabel="t [ms]", ylabel="r/min")
    a[2].plot(t, tr["e_alpha"], label="ê_α")
    a[2].plot(t, tr["e_beta"], label="ê_β")
    a[2].set(title="(c) estimated back-EMF", xlabel="t [ms]", ylabel="V")
    a[2].legend()
    a[3].plot(tr["e_alpha"], tr["e_beta"], lw=0.5)
    a[3].set(title="(d) Lissajous curve of ê", xlabel="ê_α [V]", ylabel="ê_β [V]", aspect="equal")
    a[4].plot(t, tr["theta"], label="actual θ")
    a[4].plot(t, tr["theta_est"], "--", label="estimated θ̂")
    a[4].set(title="(e) electrical angle", xlabel="t [ms]", ylabel="rad")
    a[4].legend()
    a[5].plot(t, wrap_pi(tr["theta_est"] - tr["theta"]))
    a[5].set(title="(f) angle error wrap(θ̂ − θ)", xlabel="t [ms]", ylabel="rad")
    fig.suptitle(f"{name}, {obs} (FMPy co-simulation of IfsmoController.fmu + SpmsmPlant.fmu)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_compare(name, traces, path, title):
    import matplotlib.pyplot as plt
    obs = [o for o in ("FSMO", "IFSMO", "SMO_LPF") if o in traces]
    fig, ax = plt.subplots(2, len(obs), figsize=(5.5 * len(obs), 7), squeeze=False)
    for j, o in enumerate(obs):
        tr = traces[o]
        t = tr["t"] * 1e3
        ax[0][j].plot(t, tr["n"], label="actual n")
        ax[0][j].plot(t, tr["n_est"], "--", label="estimated n̂")
        ax[0][j].plot(t, tr["n_ref"], ":", color="gray", label="reference")
        ax[0][j].set(title=f"{o}: speed", xlabel="t [ms]", ylabel="r/min")
        ax[0][j].legend()
        ax[1][j].plot(t, wrap_pi(tr["theta_est"] - tr["theta"]))
        ax[1][j].set(title=f"{o}: angle error", xlabel="t [ms]", ylabel="rad")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_steady(traces, out):
    """Like the paper's Figs. 6-8: the sign FSMO beside the IFSMO in steady state (the last 20 ms
    of S1 and S2, ideal and realistic-10k): estimated EMF, true and estimated speed, angle error."""
    import matplotlib.pyplot as plt
    for name in ("S1", "S2", "S1_r10k", "S2_r10k"):
        obs = [o for o in ("FSMO_sign", "IFSMO") if (name, o) in traces and "t" in traces[(name, o)]]
        if len(obs) < 2:
            continue
        fig, ax = plt.subplots(3, 2, figsize=(12, 9), squeeze=False)
        for j, o in enumerate(obs):
            tr = traces[(name, o)]
            w = tr["t"] > tr["t"][-1] - STEADY_WINDOW
            t = tr["t"][w] * 1e3
            ax[0][j].plot(t, tr["e_alpha"][w], label="ê_α")
            ax[0][j].plot(t, tr["e_beta"][w], label="ê_β")
            ax[0][j].set(title=f"{o}: estimated back-EMF", xlabel="t [ms]", ylabel="V")
            ax[0][j].legend()
            ax[1][j].plot(t, tr["n"][w], label="actual n")
            ax[1][j].plot(t, tr["n_est"][w], "--", label="estimated n̂")
            ax[1][j].set(title=f"{o}: speed", xlabel="t [ms]", ylabel="r/min")
            ax[1][j].legend()
            ax[2][j].plot(t, np.degrees(wrap_pi(tr["theta_est"][w] - tr["theta"][w])))
            ax[2][j].set(title=f"{o}: angle error θ̂ − θ", xlabel="t [ms]", ylabel="deg")
        for r in range(3):  # the same scale side by side
            lo = min(a.get_ylim()[0] for a in ax[r])
            hi = max(a.get_ylim()[1] for a in ax[r])
            for a in ax[r]:
                a.set_ylim(lo, hi)
        cond = "realistic-10k" if name.endswith("_r10k") else "ideal inverter and sensors (paper profile)"
        fig.suptitle(f"{name.split('_')[0]}, steady state (last 20 ms), {cond}: sign FSMO beside IFSMO")
        fig.tight_layout()
        fig.savefig(os.path.join(out, f"steady_{name}.png"), dpi=90)
        plt.close(fig)


def plot_noise(results, out, quick):
    import matplotlib.pyplot as plt
    res = {(n, o): s for n, o, s in results}
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for name, label in (("S3_r10k", "1000 r/min, 2 N·m"), ("S2L_r10k", "100 r/min, 2 N·m")):
        pts = noise_points(res, name, 1)
        if pts:
            k, ang, fl, _ = zip(*pts)
            ax[0].plot(k, ang, "o-", label=label)
            ax[1].plot(k, fl, "o-", label=label)
    ax[0].set(title="IFSMO, realistic-10k: steady angle error (max over 20 ms)",
              xlabel="current noise [LSB rms]", ylabel="deg", yscale="log")
    ax[1].set(title="IFSMO, realistic-10k: speed fluctuation (max − min over 20 ms)",
              xlabel="current noise [LSB rms]", ylabel="r/min", yscale="log")
    for a in ax:
        a.legend()
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "noise_curve.png"), dpi=90)
    plt.close(fig)
