"""Mistakes on the command line of the user-facing scripts (commission, sweep, reproduce, zoo,
build-fmu): each is answered by one line on stderr that names what was wrong and what is
accepted (for an unknown variable: the FMU's parameters closest to it), exit status 2, no
traceback. Every case here stops before anything is built or simulated."""
import os
import re
import socket
import subprocess
import sys
import zipfile

import pytest

import cosim

PKG = os.path.join(cosim.ROOT, "packaging")
PLANT = os.path.join(cosim.FMU_DIR, "SpmsmPlant.fmu")
CTRL = os.path.join(cosim.FMU_DIR, "IfsmoController.fmu")
NAMEPLATE = ["--controller", "motor.pole_pairs=4", "--controller", "motor.i_rated=30",
             "--controller", "motor.n_rated=104.72"]


def one_line_refusal(cmd, *needles, cwd=None):
    """Run cmd; it must exit 2 with exactly one line on stderr holding every needle."""
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=120,
                       env={**os.environ, "MPLBACKEND": "Agg"})
    err = r.stderr.strip()
    assert r.returncode == 2, (r.returncode, r.stdout[-2000:], r.stderr[-2000:])
    assert "Traceback" not in r.stderr, r.stderr
    assert err and "\n" not in err, f"not one line: {r.stderr!r}"
    for n in needles:
        assert n in err, (n, err)
    return err


def commission(*args):
    return [os.path.join(PKG, "commission"), *args]


def py(script, *args):
    return [sys.executable, os.path.join(PKG, script), *args]


# ------------------------------------------------------------------------------------ commission

def test_commission_unknown_plant_parameter_names_the_closest(tmp_path):
    """The reported case: SpmsmPlant's parameter is R_s, not the controller's motor.R_s."""
    err = one_line_refusal(commission(PLANT, "--param", "motor.R_s=1.6", *NAMEPLATE, "--out", str(tmp_path)),
                           "--param motor.R_s=1.6", "SpmsmPlant has no variable motor.R_s")
    closest = err.split("closest parameters:")[1].split(", ")
    assert closest[0].strip() == "R_s", err


def test_commission_unknown_controller_parameter_names_the_closest(tmp_path):
    err = one_line_refusal(commission(PLANT, *NAMEPLATE, "--controller", "motor.Rs=0.2", "--out", str(tmp_path)),
                           "IfsmoController has no variable motor.Rs", "motor.R_s")
    assert re.search(r"closest parameters: motor\.R_s\b", err), err


def test_commission_output_is_not_a_parameter(tmp_path):
    one_line_refusal(commission(PLANT, *NAMEPLATE, "--param", "omega_m=1", "--out", str(tmp_path)),
                     "omega_m is an output of SpmsmPlant, not a parameter")


@pytest.mark.parametrize("value,needle", [
    ("abc", "R_s is a Real; give a number"),
    ("-1", "-1 is outside the range of R_s"),
])
def test_commission_bad_parameter_value(tmp_path, value, needle):
    one_line_refusal(commission(PLANT, *NAMEPLATE, "--param", f"R_s={value}", "--out", str(tmp_path)), needle)


def test_commission_bad_integer_and_enumeration(tmp_path):
    one_line_refusal(commission(PLANT, *NAMEPLATE, "--param", "pole_pairs=4.5", "--out", str(tmp_path)),
                     "pole_pairs is an Integer; give a whole number")
    one_line_refusal(commission(PLANT, *NAMEPLATE, "--controller", "startup.mode=guess", "--out", str(tmp_path)),
                     "startup.mode is an enumeration; give one of ", "identify")


def test_commission_file_is_not_an_fmu(tmp_path):
    text = tmp_path / "plant.fmu"
    text.write_text("not an archive\n")
    one_line_refusal(commission(str(text), *NAMEPLATE), "is not an FMU (not a zip archive)", str(text))
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("readme.txt", "no model description")
    one_line_refusal(commission(str(empty), *NAMEPLATE), "no modelDescription.xml")
    one_line_refusal(commission(str(tmp_path / "missing.fmu"), *NAMEPLATE), "no such file")


def test_commission_plant_without_the_needed_ports(tmp_path):
    """The controller FMU given as the plant: it has u_a..u_c as outputs, not inputs."""
    one_line_refusal(commission(CTRL, *NAMEPLATE, "--out", str(tmp_path)),
                     "has u_a as output, not as input", "phase voltages u_a, u_b, u_c", "--map u_a=NAME")
    one_line_refusal(commission(PLANT, *NAMEPLATE, "--map", "u_a=Va", "--out", str(tmp_path)),
                     "SpmsmPlant has no input Va", "its inputs:")
    one_line_refusal(commission(PLANT, *NAMEPLATE, "--map", "v_a=Va", "--out", str(tmp_path)),
                     "v_a is not a port of the loop", "u_a, u_b, u_c, i_a, i_b, i_c")


@pytest.mark.parametrize("args,needle", [
    (["--ts", "abc"], "argument --ts: 'abc' is not a sample time in seconds"),
    (["--ts=-1e-4"], "give a finite number > 0"),
    (["--u-dc", "0"], "argument --u-dc: '0' is not a voltage"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_commission_bad_argument(tmp_path, args, needle):
    err = one_line_refusal(commission(PLANT, *NAMEPLATE, *args, "--out", str(tmp_path)), needle)
    assert "usage: commission PLANT" in err and "--param" in err, err


def test_commission_assignment_without_value(tmp_path):
    one_line_refusal(commission(PLANT, *NAMEPLATE, "--controller", "motor.R_s", "--out", str(tmp_path)),
                     "--controller 'motor.R_s': expected NAME=VALUE")


def test_commission_nameplate_missing(tmp_path):
    one_line_refusal(commission(PLANT, "--controller", "motor.pole_pairs=4", "--out", str(tmp_path)),
                     "needs motor.i_rated, motor.n_rated", "--controller motor.i_rated=VALUE")


# ------------------------------------------------------------------------------------ sweep

GOOD = """
scenario = "S1"
observers = ["IFSMO"]
[parameters."motor.R_s"]
factors = [0.7, 1.3]
[parameters."motor.L_s"]
factors = [0.7, 1.3]
"""


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_sweep_unknown_parameter_names_the_closest(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(GOOD.replace('"motor.R_s"]', '"motor.Rs"]'))
    err = one_line_refusal([os.path.join(PKG, "sweep"), str(spec), "--out", str(tmp_path / "o")],
                           "parameters.motor.Rs: not a parameter of IfsmoController")
    assert re.search(r"closest: motor\.R_s\b", err), err


@pytest.mark.parametrize("args,needle", [
    (["--workers", "0"], "argument --workers: '0' is not an integer >= 1"),
    (["--max-points", "x"], "argument --max-points"),
    (["--frobnicate"], "unrecognized arguments: --frobnicate"),
])
def test_sweep_bad_argument(tmp_path, args, needle):
    spec = tmp_path / "s.toml"
    spec.write_text(GOOD)
    err = one_line_refusal(py("sweep.py", str(spec), "--out", str(tmp_path / "o"), *args), needle)
    assert "usage: sweep SWEEP" in err and "--scheduler" in err, err


def test_sweep_missing_file_and_bad_entry(tmp_path):
    one_line_refusal(py("sweep.py", str(tmp_path / "nope.toml")), "sweep file refused", "nope.toml")
    spec = tmp_path / "s.toml"
    spec.write_text(GOOD.replace("factors = [0.7, 1.3]", 'factors = ["a"]', 1))
    one_line_refusal(py("sweep.py", str(spec), "--out", str(tmp_path / "o")),
                     "parameters.motor.R_s: values and factors are lists of numbers")


def test_sweep_no_scheduler_at_the_address(tmp_path):
    """Nothing listens on the port: refused within --connect-timeout, before any point runs."""
    spec = tmp_path / "s.toml"
    spec.write_text(GOOD)
    addr = f"tcp://127.0.0.1:{free_port()}"
    one_line_refusal(py("sweep.py", str(spec), "--out", str(tmp_path / "o"), "--scheduler", addr,
                        "--connect-timeout", "2"),
                     f"--scheduler {addr}: no Dask scheduler answered there within 2 s", "tcp://HOST:PORT")


# ------------------------------------------------------------------------------------ reproduce

@pytest.mark.parametrize("args,needle", [
    (["--scenarios", "S1,S99"], "no scenario 'S99'; the scenarios: S1, "),
    (["--jobs", "0"], "argument --jobs: '0' is not an integer >= 1"),
    (["--quik"], "unrecognized arguments: --quik"),
])
def test_reproduce_bad_argument(tmp_path, args, needle):
    one_line_refusal(py("reproduce.py", "--out", str(tmp_path), *args), needle)


# ------------------------------------------------------------------------------------ zoo

@pytest.mark.parametrize("args,needles", [
    (["--only", "paperr"], ["no motor paperr", "closest: paper", "the motors: "]),
    (["--set", "motor.Rs=0.2"], ["IfsmoController has no variable motor.Rs", "closest parameters: motor.R_s"]),
    (["--set", "pll.lambda0=fast"], ["pll.lambda0 is a Real; give a number"]),
    (["--ts", "0"], ["outside the range of control.Ts"]),
    (["--ts"], ["--ts needs a value, --ts S"]),
    (["--speed", "10"], ["unknown argument --speed", "accepted: --motors DIR"]),
])
def test_zoo_bad_argument(args, needles):
    """packaging/zoo checks its arguments before building or running anything."""
    one_line_refusal([os.path.join(PKG, "zoo"), *args], *needles)


def test_zoo_help_builds_nothing():
    r = subprocess.run([os.path.join(PKG, "zoo"), "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.startswith("usage: packaging/zoo"), (r.stdout, r.stderr)


# ------------------------------------------------------------------------------------ build-fmu

@pytest.mark.parametrize("args,needle", [
    (["--platforms", "linux64,beos"], "unknown platform beos"),
    (["--platforms"], "--platforms needs a list"),
    (["--platforms", ","], "names no platform"),
    (["--target", "x"], "unknown argument --target"),
])
def test_build_fmu_bad_argument(args, needle):
    err = one_line_refusal([os.path.join(PKG, "build-fmu"), *args], needle)
    assert "accepted: --platforms LIST" in err and "linux64, win64, darwin64, aarch64-darwin" in err, err


# ------------------------------------------------------------------------------------ pipelines

EARLY_READER = re.compile(r"\|\s*(grep\s+(-\w*[qmlL]\w*|--quiet|--silent|--max-count|--files-with)|head\b)")


def test_no_pipeline_ends_in_an_early_exit_reader():
    """Under `set -o pipefail` a reader that stops at its first match (grep -q, head) can kill the
    writer with SIGPIPE, and the pipeline's status is then 141, not the reader's answer. No shell
    script of packaging/ or .ci/ may have such a pipeline."""
    found = []
    for d in ("packaging", ".ci"):
        for name in sorted(os.listdir(os.path.join(cosim.ROOT, d))):
            path = os.path.join(cosim.ROOT, d, name)
            if not os.path.isfile(path):
                continue
            with open(path, errors="replace") as f:
                text = f.read()
            if not text.startswith("#!") or "sh" not in text.splitlines()[0]:
                continue
            for i, line in enumerate(text.splitlines(), 1):
                if not line.lstrip().startswith("#") and EARLY_READER.search(line):
                    found.append(f"{d}/{name}:{i}: {line.strip()}")
    assert not found, "pipelines whose status can be a reader's early exit:\n" + "\n".join(found)
