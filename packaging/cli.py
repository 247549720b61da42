"""Mistakes on the command line of the packaging scripts: one line on stderr that names what was
wrong and what is accepted, exit status 2, no traceback."""
import argparse
import difflib
import os
import sys
import zipfile


class UsageError(Exception):
    """A mistake of the user (an argument, a file, a name); main() turns it into one line."""


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error: the problem and the accepted arguments."""

    def error(self, message):
        opts = sorted({s for a in self._actions for s in a.option_strings if s.startswith("--")} - {"--help"})
        pos = [a.dest.upper() for a in self._actions if not a.option_strings]
        fail(self.prog, f"{message}; usage: {' '.join([self.prog, *pos])} [{' | '.join(opts)}] (--help)")


def fail(prog, message):
    print(f"{prog}: {' '.join(str(message).split())}", file=sys.stderr)
    sys.exit(2)


def run(prog, main, argv=None):
    """main(argv) with every UsageError as one line and exit status 2."""
    try:
        return main(argv)
    except UsageError as e:
        fail(prog, e)


def number(kind="number", low=None, strict=False):
    """An argparse type: a finite float, > low (strict) or >= low."""
    def parse(text):
        try:
            x = float(text)
        except ValueError:
            x = None
        if x is None or x != x or x in (float("inf"), float("-inf")) or \
                (low is not None and (x <= low if strict else x < low)):
            bound = "" if low is None else f" {'>' if strict else '>='} {low:g}"
            raise argparse.ArgumentTypeError(f"{text!r} is not a {kind}; give a finite number{bound}")
        return x
    return parse


def integer(low):
    def parse(text):
        try:
            x = int(text)
        except ValueError:
            x = None
        if x is None or x < low:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer >= {low}")
        return x
    return parse


def closest(name, candidates, n=4):
    """The candidates nearest to a mistyped name (difflib), those with the same last part first."""
    candidates = list(candidates)
    tail = name.rsplit(".", 1)[-1].lower()
    same = [c for c in candidates if c.rsplit(".", 1)[-1].lower() == tail]
    near = difflib.get_close_matches(name, candidates, n=n, cutoff=0.5)
    out = list(dict.fromkeys(same + near))[:n]
    return ", ".join(out) if out else "none is close"


def model_description(path, role):
    """The model description of an FMI 2.0 co-simulation FMU, or a UsageError saying why `path`
    is not one."""
    from fmpy import read_model_description
    if not os.path.isfile(path):
        raise UsageError(f"{role} {path}: no such file; give the path of a .fmu file")
    if not zipfile.is_zipfile(path):
        raise UsageError(f"{role} {path} is not an FMU (not a zip archive); give a .fmu file "
                         "(an FMI 2.0 co-simulation archive)")
    with zipfile.ZipFile(path) as z:
        if "modelDescription.xml" not in z.namelist():
            raise UsageError(f"{role} {path} is not an FMU (no modelDescription.xml in the archive); "
                             "give an FMI 2.0 co-simulation .fmu file")
    try:
        md = read_model_description(path)
    except Exception as e:
        raise UsageError(f"{role} {path}: unreadable modelDescription.xml ({e})")
    if md.fmiVersion != "2.0":
        raise UsageError(f"{role} {path} is an FMI {md.fmiVersion} FMU; an FMI 2.0 co-simulation FMU is needed")
    if md.coSimulation is None:
        raise UsageError(f"{role} {path} has no co-simulation interface (model exchange only); "
                         "an FMI 2.0 co-simulation FMU is needed")
    return md


def assignment_value(var, text, where):
    """The value of NAME=VALUE for the variable `var` (Real, Integer, Boolean, Enumeration by item
    name or number), checked against its range; a UsageError naming what is accepted."""
    if var.type == "Enumeration":
        items = {i.name: int(i.value) for i in var.declaredType.items}
        if text in items:
            return text
        try:
            v = int(text)
        except ValueError:
            raise UsageError(f"{where}: {var.name} is an enumeration; give one of {', '.join(items)}")
        if v not in items.values():
            raise UsageError(f"{where}: {v} is not an item of {var.name}; give one of {', '.join(items)}")
        return v
    if var.type == "Boolean":
        if text in ("true", "1"):
            return True
        if text in ("false", "0"):
            return False
        raise UsageError(f"{where}: {var.name} is a Boolean; give true or false")
    try:
        v = float(text)
        if var.type != "Real":  # an Integer: a whole number, also written 4.0
            if not v.is_integer():
                raise ValueError(text)
            v = int(v)
    except (ValueError, OverflowError):
        raise UsageError(f"{where}: {var.name} is {'a Real' if var.type == 'Real' else 'an Integer'}; "
                         f"give a {'number' if var.type == 'Real' else 'whole number'}")
    if v != v or v in (float("inf"), float("-inf")):
        raise UsageError(f"{where}: {var.name} must be finite")
    lo = float(var.min) if var.min is not None else None
    hi = float(var.max) if var.max is not None else None
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        rng = f"[{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"
        raise UsageError(f"{where}: {v:g} is outside the range of {var.name}, {rng}")
    return v


def parameter(md, name, where):
    """The settable parameter `name` of an FMU, or a UsageError naming the closest ones."""
    fmu = md.modelName
    params = [v.name for v in md.modelVariables if v.causality == "parameter"
              and v.variability in ("fixed", "tunable")]
    var = next((v for v in md.modelVariables if v.name == name), None)
    if var is None:
        raise UsageError(f"{where}: {fmu} has no variable {name}; its closest parameters: {closest(name, params)}")
    if name not in params:
        raise UsageError(f"{where}: {name} is {'an' if var.causality[0] in 'aeiou' else 'a'} {var.causality} "
                         f"of {fmu}, not a parameter that can be set; its closest parameters: {closest(name, params)}")
    return var
