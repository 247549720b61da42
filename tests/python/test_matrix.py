"""The bad-input matrix (issue 6, matrix_rows.py): every row in its own process, so that a crash
of the FMU binary fails that row instead of ending the run.

Rows come from the committed modelDescription/*.xml; each runs against the packaged FMU
(target/fmu) extracted by the `unzipped` fixture. Figures: docs/hardening.md.
"""
import json
import os
import signal
import subprocess
import sys

import pytest

import matrix_rows

HERE = os.path.dirname(os.path.abspath(__file__))
ROWS = matrix_rows.build_rows(matrix_rows.repo_mds())


@pytest.fixture(scope="module")
def row_env(unzipped):
    env = dict(os.environ)
    env["IFSMO_MATRIX_DIRS"] = json.dumps({k: str(v) for k, v in unzipped.items()})
    return env


@pytest.mark.parametrize("rid", sorted(ROWS))
def test_row(row_env, rid):
    mid, want, what, _ = ROWS[rid]
    # -S: the row needs the standard library only (ctypes), which keeps a row process short.
    p = subprocess.run([sys.executable, "-S", os.path.join(HERE, "matrix_rows.py"), rid],
                       env=row_env, capture_output=True, text=True, timeout=60)
    if p.returncode < 0:
        pytest.fail("row %s (expected %s: %s) CRASHED with %s\n%s%s" % (
            rid, want, what, signal.Signals(-p.returncode).name, p.stdout, p.stderr))
    assert p.returncode == 0, "row %s (expected %s: %s)\n%s%s" % (rid, want, what, p.stdout,
                                                                  p.stderr)
