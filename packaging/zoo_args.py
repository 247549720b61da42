"""The arguments of packaging/zoo, checked before anything is built or run: a mistake is one line
naming it and what is accepted (exit status 2); the zoo runner (src/bin/zoo.rs) gets them as given.

    python packaging/zoo_args.py ARG...
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cli  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
VALUED = {"--motors": "DIR", "--out": "DIR", "--only": "NAME", "--ts": "S", "--set": "NAME=VALUE"}
FLAGS = ("--plan", "--identify")
USAGE = "accepted: " + ", ".join([f"{k} {v}" for k, v in VALUED.items()] + list(FLAGS))


def controller():
    """The controller's model description: the repository's copy (modelDescription/, kept current
    by a test), so no build is needed to check a name."""
    from fmpy import read_model_description
    return read_model_description(os.path.join(ROOT, "modelDescription", "IfsmoController.xml"))


def check(args):
    if "-h" in args or "--help" in args:
        print("usage: packaging/zoo [--motors DIR] [--only NAME]... [--ts S]... [--out DIR] "
              "[--set NAME=VALUE]... [--plan] [--identify]   (docs/motors.md)")
        sys.exit(0)
    got = {k: [] for k in VALUED}
    i = 0
    while i < len(args):
        a = args[i]
        if a in FLAGS:
            i += 1
            continue
        if a not in VALUED:
            raise cli.UsageError(f"unknown argument {a}; {USAGE}")
        if i + 1 >= len(args) or args[i + 1].startswith("--"):
            raise cli.UsageError(f"{a} needs a value, {a} {VALUED[a]}; {USAGE}")
        got[a].append(args[i + 1])
        i += 2
    motors = got["--motors"][-1] if got["--motors"] else os.path.join(ROOT, "packaging", "motors")
    if not os.path.isdir(motors):
        raise cli.UsageError(f"--motors {motors}: no such directory; give a directory of motor .json files "
                             "(as packaging/motors/)")
    names = sorted(f[:-5] for f in os.listdir(motors) if f.endswith(".json"))
    if not names:
        raise cli.UsageError(f"--motors {motors}: no motor .json file in it (packaging/motors/ has the format)")
    for n in got["--only"]:
        if n not in names:
            raise cli.UsageError(f"--only {n}: no motor {n} in {motors}; the motors: {', '.join(names)}; "
                                 f"closest: {cli.closest(n, names)}")
    md = None
    for t in got["--ts"]:
        md = md or controller()
        cli.assignment_value(cli.parameter(md, "control.Ts", "--ts"), t, f"--ts {t}")
    for text in got["--set"]:
        md = md or controller()
        name, eq, value = text.partition("=")
        if not eq or not name:
            raise cli.UsageError(f"--set {text!r}: expected NAME=VALUE (a controller parameter)")
        cli.assignment_value(cli.parameter(md, name, f"--set {text}"), value, f"--set {text}")


if __name__ == "__main__":
    cli.run("zoo", check, sys.argv[1:])
