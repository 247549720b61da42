"""packaging/install-cross's decision path, as a fresh machine takes it, on every CI run.

The development machine already has the cross packages, so there the script never reaches the
branch that asks apt for candidates; a fresh Debian 12 machine does. These tests put stub
`dpkg-query`, `apt-cache`, `apt-get` and `sudo` first on PATH, each recording its call, and assert
what install-cross would install and what it says, for three machines: one that lacks the
packages, one that has them all, one whose Debian has no candidate for one of them.

The stub `apt-cache` prints its `Candidate:` line first and the version table after a pause, as
the real one does at length: a check that stops reading at the first match (`grep -q` in a
pipeline under `set -o pipefail`) then sees apt-cache die of SIGPIPE and reports "no package",
which is the bug these tests were written against.
"""
import os
import stat
import subprocess

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCRIPT = os.path.join(ROOT, "packaging", "install-cross")
WIN64 = ["rustc-web", "cargo-web", "rust-web-src", "gcc-mingw-w64-x86-64", "wine", "wine64"]

# The stubs read their world from files in $STUB_DIR: installed (one package per line),
# no-candidate (packages this Debian lacks); each call is appended to $STUB_DIR/calls.
DPKG_QUERY = r"""#!/bin/bash
echo "dpkg-query $*" >> "$STUB_DIR/calls"
p=${@: -1}
if grep -qx "$p" "$STUB_DIR/installed" 2>/dev/null; then
  printf 'install ok installed'
else
  echo "dpkg-query: no packages found matching $p" >&2; exit 1
fi
"""
APT_CACHE = r"""#!/bin/bash
echo "apt-cache $*" >> "$STUB_DIR/calls"
[ "$1" = policy ] || exit 100
p=$2
echo "$p:"
echo "  Installed: (none)"
if grep -qx "$p" "$STUB_DIR/no-candidate" 2>/dev/null; then
  echo "  Candidate: (none)"
else
  echo "  Candidate: 1.96.0+dfsg1-1~deb12u2"
fi
sleep 0.2
echo "  Version table:"
for i in $(seq 1 200); do echo "     1.96.0+dfsg1-1~deb12u2 500 (line $i)"; done
"""
APT_GET = r"""#!/bin/bash
echo "apt-get $*" >> "$STUB_DIR/calls"
"""
SUDO = r"""#!/bin/bash
exec "$@"
"""
RUSTC = r"""#!/bin/bash
echo "rustc 1.96.0 (stub)"
"""


def run(tmp_path, installed=(), no_candidate=(), args=("win64",)):
    stub = tmp_path / "bin"
    stub.mkdir()
    for name, text in [("dpkg-query", DPKG_QUERY), ("apt-cache", APT_CACHE),
                       ("apt-get", APT_GET), ("sudo", SUDO), ("rustc", RUSTC)]:
        f = stub / name
        f.write_text(text)
        f.chmod(f.stat().st_mode | stat.S_IXUSR)
    (tmp_path / "installed").write_text("".join(p + "\n" for p in installed))
    (tmp_path / "no-candidate").write_text("".join(p + "\n" for p in no_candidate))
    env = dict(os.environ, PATH=f"{stub}:{os.environ['PATH']}", STUB_DIR=str(tmp_path),
               CROSS_RUSTC=str(stub / "rustc"))
    r = subprocess.run(["bash", SCRIPT, *args], env=env, capture_output=True, text=True,
                       timeout=60)
    calls_file = tmp_path / "calls"
    calls = calls_file.read_text().splitlines() if calls_file.exists() else []
    return r, calls


def installs(calls):
    """The packages of every `apt-get install` call."""
    out = []
    for c in calls:
        words = c.split()
        if words[:2] == ["apt-get", "install"]:
            out += [w for w in words[2:] if not w.startswith("-")]
    return out


def test_fresh_machine_installs_every_missing_package(tmp_path):
    r, calls = run(tmp_path)
    assert r.returncode == 0, r.stderr
    assert installs(calls) == WIN64
    assert "apt-get update -qq" in calls
    assert "== apt: " + " ".join(WIN64) in r.stdout
    assert "has no package" not in r.stderr
    assert "install-cross: done" in r.stdout


def test_partly_installed_machine_installs_the_rest(tmp_path):
    r, calls = run(tmp_path, installed=WIN64[:3])
    assert r.returncode == 0, r.stderr
    assert installs(calls) == WIN64[3:]
    assert "== apt: " + " ".join(WIN64[3:]) in r.stdout


def test_machine_with_everything_calls_no_apt(tmp_path):
    r, calls = run(tmp_path, installed=WIN64)
    assert r.returncode == 0, r.stderr
    assert not [c for c in calls if c.startswith(("apt-get", "apt-cache"))]
    assert "nothing to install" in r.stdout
    assert "install-cross: done" in r.stdout


def test_debian_without_a_candidate_says_which_and_installs_nothing(tmp_path):
    r, calls = run(tmp_path, no_candidate=["wine64"])
    assert r.returncode == 1
    assert installs(calls) == []
    lines = r.stderr.strip().splitlines()
    assert lines == ["install-cross: this Debian has no package wine64 "
                     "(apt-cache policy wine64 shows no candidate)"]


@pytest.mark.parametrize("arg", ["win32", "--help-me"])
def test_unknown_argument_is_one_line_and_status_2(tmp_path, arg):
    r, calls = run(tmp_path, args=(arg,))
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1
    assert arg in r.stderr and "win64" in r.stderr
    assert calls == []
