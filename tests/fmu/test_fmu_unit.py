"""compiler/mdlc/fmu.py in isolation: XML escaping, units, names, dependencies."""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import pytest

from fmu_support import ROOT, compiled

from mdlc import fmu as F


def test_xml_escape_round_trips_through_a_parser():
    text = 'a<b & "c" \'d\' >e\tf\ng\r\u03a9\u20ac'
    doc = ET.fromstring(f'<x a="{F.xml_escape(text)}">{F.xml_escape(text)}</x>')
    assert doc.get("a") == text and doc.text == text.replace("\r", "\r")
    # characters XML 1.0 cannot carry are replaced, not emitted
    assert F.xml_escape("a\x00b\x1bc") == "a?b?c"


@pytest.mark.parametrize("unit,expected", [
    ("V", ((1, 2, -3, -1, 0, 0, 0, 0), 1.0, 0.0)),
    ("Ohm", ((1, 2, -3, -2, 0, 0, 0, 0), 1.0, 0.0)),
    ("m/s2", ((0, 1, -2, 0, 0, 0, 0, 0), 1.0, 0.0)),
    ("kg.m2", ((1, 2, 0, 0, 0, 0, 0, 0), 1.0, 0.0)),
    ("1/s", ((0, 0, -1, 0, 0, 0, 0, 0), 1.0, 0.0)),
    ("V/s", ((1, 2, -4, -1, 0, 0, 0, 0), 1.0, 0.0)),
    ("mA", ((0, 0, 0, 1, 0, 0, 0, 0), 1e-3, 0.0)),
    ("degC", ((0, 0, 0, 0, 1, 0, 0, 0), 1.0, 273.15)),
    ("(m/s)/s", ((0, 1, -2, 0, 0, 0, 0, 0), 1.0, 0.0)),
])
def test_parse_unit(unit, expected):
    exps, factor, offset = F.parse_unit(unit)
    assert exps == expected[0]
    assert factor == pytest.approx(expected[1]) and offset == expected[2]


@pytest.mark.parametrize("unit", ["", "furlong", "m/", "degC/s", "V..A"])
def test_unknown_units_have_no_base_unit(unit):
    assert F.parse_unit(unit) is None


def test_derivative_units():
    assert F._derivative_unit("V") == "V/s"
    assert F._derivative_unit("m/s") == "m/s2"
    assert F._derivative_unit("1/s2") == "1/s3"
    assert F._derivative_unit("") == ""
    assert F.parse_unit(F._derivative_unit("kg/m")) is not None


def test_names():
    assert F._top_level("y") and F._top_level("y[2]") and F._top_level("a[1,2]")
    assert not F._top_level("R.v") and not F._top_level("R[3].i")
    for name in ("C.v", "der(C.v)", "R[3].i", "a.b[1,2].c", "'quoted name'.x"):
        assert F._structured_name(name), name
    for name in ("a..b", "1a", "a[x]", "der(a"):
        assert not F._structured_name(name), name
    assert F._identifier("Pkg.My-Model") == "My_Model" and F._identifier("3x") == "_3x"


def test_log_categories_match_the_c_core():
    text = (ROOT / "runtime" / "fmi" / "fmu_core.c").read_text()
    body = re.search(r"mdlc_fmu_log_category_names\[MDLC_LOG_COUNT\] = \{(.*?)\};", text, re.S)
    assert re.findall(r'"(\w+)"', body.group(1)) == [name for name, _ in F.LOG_CATEGORIES]


def test_value_references_follow_the_documented_scheme():
    """vr = index in v for variables, n_vars + k for parameters, n_vars + n_params = time."""
    import json
    c = compiled(ROOT / "examples" / "Electrical" / "RLC.mdl")
    info = json.loads(c.sources.info())
    desc = F.describe(c.causal, info, internal=True)
    n_vars = len(info["vars"])
    for k, row in enumerate(info["vars"]):
        assert desc.by_vr()[k].name == row["name"]
    for j, row in enumerate(info["params"]):
        assert desc.by_vr()[n_vars + j].name == row["name"]
    xml3 = F.model_description(desc, fmi=3)
    assert f'name="time" valueReference="{n_vars + len(info["params"])}"' in xml3
    # derivatives point at their states, in state order
    assert desc.derivative_vrs == [s["der_var_index"] for s in info["states"]]
    assert [desc.by_vr()[vr].derivative_of for vr in desc.derivative_vrs] == desc.state_vrs


def test_dependencies_follow_the_blocks():
    """RLC: der(C.v) = L.i / C; der(L.i) = (source - R*L.i - C.v) / L."""
    import json
    c = compiled(ROOT / "examples" / "Electrical" / "RLC.mdl")
    info = json.loads(c.sources.info())
    desc = F.describe(c.causal, info)
    by = desc.by_vr()
    named = {by[vr].name: sorted(by[d].name for d in deps)
             for vr, deps in desc.dependencies.items()}
    assert named == {"der(C.v)": ["L.i"], "der(L.i)": ["C.v", "L.i"]}
    init = {by[vr].name: sorted(by[d].name for d in deps)
            for vr, deps in desc.initial_dependencies.items()}
    assert init["der(C.v)"] == ["C.C"]  # L.i starts at its (constant) start value
    assert "C.v" in init["der(L.i)"] and "R.R" in init["der(L.i)"] and "V" in init["der(L.i)"]
    assert init["source.V"] == ["V"]


def test_export_warns_when_the_fmu_would_record_nothing(tmp_path):
    """A model without states or top-level outputs (a resistor driven by a source)
    exposes only parameters: the export says so and names --internal-variables."""
    from conftest import EXAMPLES, mdlc
    quiet = mdlc("fmu", EXAMPLES / "Electrical" / "RLC.mdl", "-o", tmp_path / "rlc.fmu")
    assert quiet.returncode == 0 and "warning" not in quiet.stderr, quiet.stderr
    warned = mdlc("fmu", EXAMPLES / "Electrical" / "Resistor.mdl", "-o", tmp_path / "r.fmu")
    assert warned.returncode == 0, warned.stderr
    assert "records nothing" in warned.stderr and "--internal-variables" in warned.stderr
    full = mdlc("fmu", EXAMPLES / "Electrical" / "Resistor.mdl", "-o", tmp_path / "r2.fmu",
                "--internal-variables")
    assert full.returncode == 0 and "warning" not in full.stderr, full.stderr
