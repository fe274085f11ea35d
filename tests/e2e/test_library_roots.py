"""The real libraries, as Modelica stores them: a class of the Modelica
Standard Library 4.0.0 found by name on an -I root and read lazily, and a
compliance-suite test run with its file and by name alone. Skipped when the
libraries are not on this machine (<repo>/../shared or /work/shared)."""
from __future__ import annotations

from pathlib import Path

import pytest

from conftest import ROOT, mdlc
from mdlc import driver
from mdlc.resultfile import read_csv


def shared(name: str) -> Path:
    for folder in (ROOT.parent / "shared" / name, Path("/work/shared") / name):
        if folder.is_dir():
            return folder
    pytest.skip(f"{name} is not on this machine (looked in {ROOT.parent / 'shared'} "
                "and /work/shared)")


def test_an_msl_class_by_name_reads_only_the_files_it_needs():
    msl = shared("msl")
    c = driver.load(None, [str(msl)], "Modelica.Electrical.Analog.Basic.Capacitor")
    driver.compile_model(c, "flat")
    units = {name: v.unit for name, v in c.flat.variables.items()}
    # MSL: C is SI.Capacitance (unit "F"), v and i come from OnePort via TwoPin
    assert units["C"] == "F" and units["v"] == "V" and units["i"] == "A"
    assert units["p.v"] == "V" and units["n.i"] == "A"
    read = [p for p in c.library.files if p.endswith(".mo")]
    stored = sum(1 for _ in msl.rglob("*.mo"))
    assert stored > 800 and len(read) < 20  # Capacitor, its bases, units, enclosing packages
    assert not any("Examples" in p for p in read)


def test_an_unknown_msl_class_suggests_close_names():
    msl = shared("msl")
    proc = mdlc("check", "-I", msl, "Modelica.Electrical.Analog.Basic.Capacitr")
    assert proc.returncode == 1
    assert "did you mean 'Modelica.Electrical.Analog.Basic.Capacitor'?" in proc.stderr


def test_a_compliance_model_runs_with_its_file_and_by_name(tmp_path):
    suite = shared("modelica-compliance")
    name = "ModelicaCompliance.Equations.Equality.SimpleEquality"
    file = suite / "ModelicaCompliance" / "Equations" / "Equality" / "SimpleEquality.mo"
    runs = [("-I", suite, file, "--model", name), ("-I", suite, name)]
    for i, args in enumerate(runs):
        out = tmp_path / f"run{i}.csv"
        proc = mdlc("simulate", *args, "--quiet", "--output", out)
        assert proc.returncode == 0, proc.stderr
        x = read_csv(out).columns["x"]
        assert len(x) > 1 and (x == 3.0).all()  # the model's equation x = 3.0
