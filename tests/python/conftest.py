"""Shared fixtures. Builds nothing: run ./packaging/build-fmu first.

Run:  .venv/bin/python -m pytest -q tests/python   (the venv of ./packaging/python-env)
"""
import os
import platform
import shutil
import tempfile

import pytest
from fmpy import extract, read_model_description

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
FMU_DIR = os.path.join(ROOT, "target", "fmu")
IDS = ("IfsmoController", "SpmsmPlant")
FMUS = {i: os.path.join(FMU_DIR, i + ".fmu") for i in IDS}
MISSING = [p for p in FMUS.values() if not os.path.isfile(p)]


def pytest_collection_modifyitems(config, items):
    if MISSING:
        reason = ("FMU(s) not built: " + ", ".join(os.path.relpath(p, ROOT) for p in MISSING)
                  + " -- run ./packaging/build-fmu first (the test suite builds nothing)")
    elif not (platform.system() == "Linux" and platform.machine() in ("x86_64", "AMD64")):
        reason = "the FMUs ship binaries/linux64 only; these tests need Linux x86-64"
    else:
        return
    for item in items:
        item.add_marker(pytest.mark.skip(reason=reason))


@pytest.fixture(scope="session")
def fmu_path():
    return dict(FMUS)


@pytest.fixture(scope="session")
def md():
    """Model descriptions by model identifier."""
    return {i: read_model_description(p) for i, p in FMUS.items()}


@pytest.fixture(scope="session")
def vr(md):
    """vr[id][name] -> value reference."""
    return {i: {v.name: v.valueReference for v in m.modelVariables} for i, m in md.items()}


@pytest.fixture(scope="session")
def unzipped():
    """Each FMU extracted once into its own temporary directory."""
    base = tempfile.mkdtemp(prefix="ifsmo_fmu_test_")
    dirs = {i: extract(p, unzipdir=os.path.join(base, i)) for i, p in FMUS.items()}
    yield dirs
    shutil.rmtree(base, ignore_errors=True)
