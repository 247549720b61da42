"""The README's snippets, run as printed, so that a README that drifts from the code fails CI.

Every fenced code block of README.md is either run here or listed in EXEMPT with the reason.
A block that is neither fails `test_every_block_is_run_or_exempt`: a new snippet needs a test.

The blocks run in a temporary copy of the checkout (the tracked files, the packaged FMUs and the
built binaries), so the files they write (profiles, plots, a new motor) land there. Placeholders
are substituted as a user would: `MyMotor.fmu` becomes the shipped SpmsmPlant.fmu, which is the
paper's motor, the motor of the README's nameplate values.
"""
import os
import re
import shutil
import subprocess
import sys

import pytest

from conftest import ROOT

README = os.path.join(ROOT, "README.md")

# (a phrase of the block, why it is not run here)
EXEMPT = [
    ("./packaging/reproduce      # main job",
     "the two commands themselves: CI runs the test command, test_reproduce.py the main job"),
    ("from OMSimulator import SSP", "OMSimulator is not installable from the package registries"),
    ("from OMSimulator import Capi", "OMSimulator is not installable from the package registries"),
    ("cargo run --release --bin soak", "'Other commands': long runs, each with its own test"),
]


def blocks():
    """(language, text) of every fenced block, in order."""
    text = open(README, encoding="utf-8").read()
    return [(m.group(1), m.group(2)) for m in
            re.finditer(r"^```(\w*)\n(.*?)^```", text, flags=re.S | re.M)]


def block(phrase):
    found = [b for _, b in blocks() if phrase in b]
    assert len(found) == 1, f"README has {len(found)} blocks with {phrase!r}"
    return found[0]


RUN = {
    "five FMPy lines": "simulate_ssp(",
    "cosim.py": "import cosim",
    "commission": "./packaging/commission MyMotor.fmu",
    "own motor": "./packaging/zoo --only mine",
}


def test_every_block_is_run_or_exempt():
    phrases = list(RUN.values()) + [p for p, _ in EXEMPT]
    for lang, b in blocks():
        hits = [p for p in phrases if p in b]
        assert len(hits) == 1, (f"README block not covered by tests/python/test_readme.py "
                                f"(run it here or exempt it with a reason):\n{b}")


@pytest.fixture(scope="module")
def copy(tmp_path_factory):
    """A temporary copy of the checkout with the FMUs, the binaries and the venv of this one."""
    dst = tmp_path_factory.mktemp("readme") / "repo"
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True,
                           capture_output=True).stdout.decode().split("\0")
    for f in filter(None, files):
        src = os.path.join(ROOT, f)
        if os.path.isfile(src):
            os.makedirs(os.path.dirname(os.path.join(dst, f)), exist_ok=True)
            shutil.copy2(src, os.path.join(dst, f))
    shutil.copytree(os.path.join(ROOT, "target", "fmu"), dst / "target" / "fmu")
    # the release binaries the scripts run, and the pinned venv (python-env finds it in place)
    os.makedirs(dst / "target" / "release")
    for name in ("zoo",):
        shutil.copy2(os.path.join(ROOT, "target", "release", name), dst / "target" / "release")
    os.symlink(os.path.join(ROOT, ".venv"), dst / ".venv")
    return dst


def shell(cmd, cwd, timeout=900):
    """Run README shell lines; the scripts' own `cargo build` of a binary that is already
    built runs in the checkout that built it (the copy has no target/ of its own to compile into:
    a second full build would take longer than the suite)."""
    shim = cwd.parent / "shim"
    shim.mkdir(exist_ok=True)
    cargo = shutil.which("cargo")
    assert cargo, "cargo is not on PATH"
    (shim / "cargo").write_text(
        "#!/bin/bash\n"
        f"cd {ROOT!r} && exec {cargo!r} \"$@\"\n")
    (shim / "cargo").chmod(0o755)
    env = dict(os.environ, PATH=f"{shim}:{os.environ['PATH']}")
    r = subprocess.run(["bash", "-euo", "pipefail", "-c", cmd], cwd=cwd, env=env,
                       capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{cmd}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r.stdout


def python(code, cwd, timeout=600):
    r = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                       timeout=timeout)
    assert r.returncode == 0, f"{code}\n{r.stdout}\n{r.stderr[-3000:]}"
    return r.stdout


def test_five_fmpy_lines_print_what_the_readme_says(copy):
    out = python(block(RUN["five FMPy lines"]), copy).split()
    true, est = float(out[0]), float(out[1])
    # the README: "It prints `999.900… 999.923…`"
    claimed = re.search(r"It prints `([0-9.]+)… ([0-9.]+)…`", open(README).read())
    assert claimed, "the README no longer states what the five lines print"
    assert f"{true:.6f}".startswith(claimed.group(1)), (true, claimed.group(1))
    assert f"{est:.6f}".startswith(claimed.group(2)), (est, claimed.group(2))


def test_cosim_snippet_runs_and_reaches_the_reference(copy):
    out = python(block(RUN["cosim.py"]), copy).split()
    n, n_est = float(out[0]), float(out[1])
    assert abs(n - 1000.0) < 20.0 and abs(n_est - n) < 5.0, out


def test_commission_command_writes_a_profile(copy):
    cmd = block(RUN["commission"]).replace("MyMotor.fmu", "target/fmu/SpmsmPlant.fmu")
    shell(cmd, copy)
    import json
    prof = json.loads((copy / "target" / "commission" / "profile.json").read_text())
    # the shipped plant is the paper's motor: 0.205 Ohm, 0.1 mH, 0.25 Wb
    assert abs(prof["motor.R_s"] - 0.205) < 0.05 * 0.205, prof["motor.R_s"]
    assert abs(prof["motor.psi_f"] - 0.25) < 0.03 * 0.25, prof["motor.psi_f"]


def test_own_motor_lines_run_and_plot(copy):
    lines = [ln for ln in block(RUN["own motor"]).splitlines()
             if not ln.lstrip().startswith(("xdg-open", "#"))]   # xdg-open: opens a viewer
    shell("\n".join(lines), copy)
    assert (copy / "packaging" / "motors" / "mine.json").is_file()
    assert (copy / "target" / "zoo" / "mine-100us.png").stat().st_size > 10_000
