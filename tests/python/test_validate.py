"""Static checks of the two archives: FMPy's validator, fmutool -check, layout, XML content."""
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy.validation import validate_fmu

from conftest import IDS

FMUTOOL = os.path.join(os.path.dirname(sys.executable), "fmutool")


def model_description(path):
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("mid", IDS)
def test_fmpy_validate(fmu_path, mid):
    assert validate_fmu(fmu_path[mid]) == []


@pytest.mark.parametrize("mid", IDS)
def test_fmutool_check(fmu_path, mid):
    if not os.path.exists(FMUTOOL):
        pytest.skip(f"{FMUTOOL} not found (pip install fmu-manipulation-toolbox==2.0)")
    r = subprocess.run([FMUTOOL, "-input", fmu_path[mid], "-check"], capture_output=True,
                       text=True, timeout=60)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "ERROR" not in out, out
    assert "compliant with FMI-2.0" in out, out


@pytest.mark.parametrize("mid", IDS)
def test_archive_layout(fmu_path, mid):
    with zipfile.ZipFile(fmu_path[mid]) as z:
        infos = z.infolist()
        names = [i.filename for i in infos]
        assert "modelDescription.xml" in names
        assert f"binaries/linux64/{mid}.so" in names
        assert "documentation/index.html" in names
        for i in infos:
            assert "\\" not in i.filename, i.filename
            assert not i.filename.startswith("/"), i.filename
            if not i.filename.endswith("/"):
                assert i.compress_type == zipfile.ZIP_DEFLATED, i.filename
        assert z.testzip() is None
        so = z.read(f"binaries/linux64/{mid}.so")
        assert so[:4] == b"\x7fELF"
        html = z.read("documentation/index.html").decode("utf-8")
        assert "<html" in html.lower()
        # The cargo name (lib<id>.so) must have been renamed.
        assert not any(n.endswith(f"lib{mid}.so") for n in names)
    root = model_description(fmu_path[mid])
    assert root.get("fmiVersion") == "2.0"
    cs = root.find("CoSimulation")
    assert cs is not None and cs.get("modelIdentifier") == mid


@pytest.mark.parametrize("mid", IDS)
def test_every_variable_has_a_description(fmu_path, mid):
    root = model_description(fmu_path[mid])
    svs = root.find("ModelVariables").findall("ScalarVariable")
    assert svs
    missing = [sv.get("name") for sv in svs if not (sv.get("description") or "").strip()]
    assert missing == []


@pytest.mark.parametrize("mid", IDS)
def test_units_and_display_units(fmu_path, mid):
    root = model_description(fmu_path[mid])
    units = {u.get("name"): u for u in root.find("UnitDefinitions").findall("Unit")}
    disp = {n: {d.get("name") for d in u.findall("DisplayUnit")} for n, u in units.items()}
    assert "rpm" in disp.get("rad/s", set())
    assert "deg" in disp.get("rad", set())
    rpm = next(d for d in units["rad/s"].findall("DisplayUnit") if d.get("name") == "rpm")
    assert float(rpm.get("factor")) == pytest.approx(60 / (2 * 3.141592653589793), rel=1e-12)
    # Every unit used by a variable is declared, and so is every display unit it names.
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        t = sv[0]
        u = t.get("unit")
        if u is not None:
            assert u in units, (sv.get("name"), u)
            if t.get("displayUnit") is not None:
                assert t.get("displayUnit") in disp[u], sv.get("name")


@pytest.mark.parametrize("mid", IDS)
def test_model_structure_lists_every_output_without_feedthrough(fmu_path, mid):
    root = model_description(fmu_path[mid])
    svs = root.find("ModelVariables").findall("ScalarVariable")
    outputs = {i + 1 for i, sv in enumerate(svs) if sv.get("causality") == "output"}
    assert outputs
    listed = root.find("ModelStructure").find("Outputs").findall("Unknown")
    assert {int(u.get("index")) for u in listed} == outputs
    for u in listed:
        assert u.get("dependencies") == "", (svs[int(u.get("index")) - 1].get("name"),
                                             u.get("dependencies"))


def test_contract_names(md):
    """The names of docs/design.md §3 and §4 (tests outside the project drive them)."""
    c = {v.name: v for v in md["IfsmoController"].modelVariables}
    for n in ("i_a", "i_b", "i_c", "u_dc", "speed_ref", "enable"):
        assert c[n].causality == "input", n
    for n in ("u_a", "u_b", "u_c", "u_alpha", "u_beta", "duty_a", "duty_b", "duty_c",
              "theta_est", "omega_est", "speed_est", "e_alpha_est", "e_beta_est", "i_d", "i_q",
              "i_d_ref", "i_q_ref", "observer_locked", "startup_phase"):
        assert c[n].causality == "output", n
    assert c["control.Ts"].variability == "fixed"
    assert c["observer.kind"].variability == "fixed"
    assert {i.name: int(i.value) for i in c["observer.kind"].declaredType.items} == \
        {"IFSMO": 1, "FSMO": 2, "SMO_LPF": 3}
    p = {v.name: v for v in md["SpmsmPlant"].modelVariables}
    for n in ("u_a", "u_b", "u_c", "load_torque"):
        assert p[n].causality == "input", n
    for n in ("i_a", "i_b", "i_c", "theta_e", "omega_m", "torque"):
        assert p[n].causality == "output", n
    for n in ("R_s", "L_s", "psi_f", "pole_pairs", "J", "B", "theta0", "omega0"):
        assert p[n].causality == "parameter", n
