"""The built archives stand on their own: nothing in target/fmu/*.fmu or ClosedLoop.ssp (the
modelDescription.xml, documentation/index.html with its Platforms section, binaries, the SSD and
parameter sets, and the FMUs nested in the SSP) cites a document users do not have (the project's
former specification, its private notes on the paper and on FMI behaviour) or a path outside the
repository.

tests/self_contained.rs checks the tracked files and what the code generates; this file checks
what packaging/build-fmu put into the archives. Nothing is exempt. The patterns are assembled from
pieces so that this file itself does not contain them.
"""
import io
import os
import re
import zipfile

import pytest

from conftest import FMU_DIR, FMUS

SUBSTRINGS = ["paper" + "-notes", "fmi-" + "behaviour", "motor-control-" + "anchors", ".." + "/shared",
              "shared" + "/reference", "shared" + "/paper", "SP" + "EC" + ".md"]
WORD = re.compile(r"(?<![A-Za-z0-9_])" + "SP" + "EC" + r"(?![A-Za-z0-9_])")
ABS_PATH = re.compile(r"(?<![A-Za-z0-9_./-])" + "/wo" + "rk/")


def findings(text):
    low = text.lower()
    out = [f'contains "{s}"' for s in SUBSTRINGS if s.lower() in low]
    out += [f"the word at offset {m.start()}" for m in WORD.finditer(text)]
    out += [f"an absolute path at offset {m.start()}" for m in ABS_PATH.finditer(text)]
    return out


def archive_findings(data, where):
    """Findings in every member of the zip `data`, recursing into nested .fmu archives."""
    bad = []
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        for name in z.namelist():
            if name.endswith("/"):
                continue
            member = z.read(name)
            if name.endswith(".fmu"):
                bad += archive_findings(member, f"{where}!{name}")
                continue
            bad += [f"{where}!{name}: {f}" for f in findings(member.decode("utf-8", "replace"))]
    return bad


def test_the_checker_finds_what_it_must():
    assert len(findings("see " + "SP" + "EC §5")) == 1
    assert len(findings("(paper" + "-notes 13)")) == 1
    assert len(findings("cd /wo" + "rk/main")) == 1
    assert findings("fuzz/work/ and SPECTRUM, spec, docs/paper.md §7") == []


@pytest.mark.parametrize("name", sorted(os.path.basename(p) for p in FMUS.values()) + ["ClosedLoop.ssp"])
def test_archive_stands_alone(name):
    path = os.path.join(FMU_DIR, name)
    with open(path, "rb") as f:
        bad = archive_findings(f.read(), name)
    assert bad == [], "\n".join(bad)


def test_controller_documentation_carries_the_paper_account():
    with zipfile.ZipFile(FMUS["IfsmoController"]) as z:
        html = z.read("documentation/index.html").decode("utf-8")
    for k in range(1, 18):
        assert f'id="paper-{k}"' in html, f"section §{k} of docs/paper.md missing"
