"""The hold map as a picture: one row per motor, one cell per operating point (speed × load,
then the loaded starts), coloured by the verdict of src/bin/holdmap.rs — held (locked, mean
speed within 1 %, fluctuation within 1 % of rated speed, angle within 2°, 5° at 10 % speed),
the speed held in the low-speed I/f (the lock flag false there), locked but outside a bound
(the worst bound written in the cell), or not locked.

Usage: python packaging/holdmap_plot.py target/holdmap/results.csv target/holdmap/holdmap.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

COLOURS = {"held": "#2e8b57", "low": "#7fb3d5", "locked": "#e0b030", "lost": "#c0392b"}


def verdict(r):
    if r["held"] == "true":
        return "held", ""
    if r.get("held_open_loop") == "true":
        return "low", "I/f"
    if r["locked"] == "true":
        f = float(r["fluct_pct_rated"])
        a = float(r["angle_max_deg"])
        m = float(r["mean_err_pct"])
        back = float(r["min_speed_pct_rated"])
        if f > 1:
            text = f"{f:.1f}%"
        elif a > 2:
            text = f"{a:.0f}°"
        elif abs(m) > 1:
            text = f"{m:+.1f}%"
        else:
            text = f"back\n{-back:.0f}%"
        return "locked", text
    return "lost", ""


def main(src, dst):
    with open(src, newline="") as f:
        rows = list(csv.DictReader(f))
    motors = sorted({r["motor"] for r in rows})
    cols = []
    for r in rows:
        key = (r["case"], float(r["speed_frac"]), float(r["load_frac"]))
        if key not in cols:
            cols.append(key)
    cols.sort(key=lambda k: (k[0] != "running", k[1], k[2]))
    fig, ax = plt.subplots(figsize=(1.0 + 0.62 * len(cols), 0.9 + 0.42 * len(motors)))
    for y, m in enumerate(motors):
        for x, c in enumerate(cols):
            r = next((r for r in rows if r["motor"] == m and (r["case"], float(r["speed_frac"]),
                                                               float(r["load_frac"])) == c), None)
            if r is None:
                continue
            v, text = verdict(r)
            ax.add_patch(plt.Rectangle((x, y), 0.95, 0.9, color=COLOURS[v]))
            if text:
                ax.text(x + 0.47, y + 0.45, text, ha="center", va="center", fontsize=6.5)
    ax.set_xlim(0, len(cols))
    ax.set_ylim(0, len(motors))
    ax.invert_yaxis()
    ax.set_yticks([i + 0.45 for i in range(len(motors))], motors, fontsize=8)
    labels = [(f"{c[1]*100:.0f}% n\n{c[2]*100:.0f}% T" if c[0] == "running" else
               f"start\n{c[2]*100:.0f}% T") for c in cols]
    ax.set_xticks([i + 0.47 for i in range(len(cols))], labels, fontsize=7)
    ax.tick_params(length=0)
    for s in ax.spines.values():
        s.set_visible(False)
    held = sum(r["held"] == "true" for r in rows)
    ax.set_title(f"{held} of {len(rows)} operating points held", fontsize=9)
    ax.legend(handles=[Patch(color=COLOURS["held"], label="held"),
                       Patch(color=COLOURS["low"], label="speed held in the low-speed I/f"),
                       Patch(color=COLOURS["locked"], label="locked, a bound missed"),
                       Patch(color=COLOURS["lost"], label="not locked")],
              loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=4, fontsize=7, frameon=False)
    fig.tight_layout()
    fig.savefig(dst, dpi=130)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: holdmap_plot.py RESULTS.csv OUT.png")
    main(sys.argv[1], sys.argv[2])
