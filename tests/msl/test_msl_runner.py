"""The MSL runner itself: finding examples in an MLS-layout library of our own,
and judging a run by the tube against an analytic reference."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "compliance"))
import suite_runner as sr  # noqa: E402

run = sr.load_script(Path(__file__).resolve().parent / "run.py", "msl_run")


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


@pytest.fixture
def library(tmp_path):
    """Modelica/ with a package in one file (Inline) and one stored as folders (Stored)."""
    m = tmp_path / "Modelica"
    _write(m / "package.mo", "package Modelica\n  package Icons\n    package ExamplesPackage\n"
           "    end ExamplesPackage;\n    package UtilitiesPackage\n    end UtilitiesPackage;\n"
           "  end Icons;\nend Modelica;\n")
    _write(m / "package.order", "Icons\nInline\nStored\n")
    _write(m / "Inline.mo", "within Modelica;\npackage Inline\n  package Examples\n"
           "    extends Modelica.Icons.ExamplesPackage;\n    model A\n"
           "      annotation(experiment(StopTime = 2, Interval = 0.5));\n    end A;\n"
           "    model B = A;\n  end Examples;\nend Inline;\n")
    ex = m / "Stored" / "Examples"
    _write(m / "Stored" / "package.mo", "within Modelica;\npackage Stored\nend Stored;\n")
    _write(m / "Stored" / "package.order", "Examples\n")
    _write(ex / "package.mo", "within Modelica.Stored;\npackage Examples\n"
           "  extends Modelica.Icons.ExamplesPackage;\n  model InPackage\n  end InPackage;\n"
           "end Examples;\n")
    _write(ex / "package.order", "First\nInPackage\nBase\nUtilities\nMore\n")
    _write(ex / "First.mo", "within Modelica.Stored.Examples;\nmodel First\nend First;\n")
    _write(ex / "Base.mo", "within Modelica.Stored.Examples;\npartial model Base\nend Base;\n")
    _write(ex / "Utilities" / "package.mo", "within Modelica.Stored.Examples;\npackage Utilities\n"
           "  extends Modelica.Icons.UtilitiesPackage;\n  model Helper\n  end Helper;\n"
           "end Utilities;\n")
    _write(ex / "More" / "package.mo", "within Modelica.Stored.Examples;\npackage More\n"
           "  extends Modelica.Icons.ExamplesPackage;\nend More;\n")
    _write(ex / "More" / "package.order", "Second\n")
    _write(ex / "More" / "Second.mo", "within Modelica.Stored.Examples.More;\nmodel Second\n"
           "end Second;\n")
    return tmp_path


def test_examples_are_found_by_the_folders(library):
    stored = run.examples_in(run.find_class(library, "Modelica.Stored.Examples"))
    # partial models, short classes and helper packages are left out
    assert [c.qualified for c in stored] == ["Modelica.Stored.Examples.InPackage",
                                             "Modelica.Stored.Examples.First",
                                             "Modelica.Stored.Examples.More.Second"]
    (a,) = run.examples_in(run.find_class(library, "Modelica.Inline.Examples"))
    assert a.qualified == "Modelica.Inline.Examples.A"
    assert sr.experiment_flags(a.annotations["experiment"], 1.0) == \
        ["--stop-time=2.0", "--interval=0.5"]
    assert sr.experiment_flags("", 1.0) == ["--stop-time=1.0"]


def _decay_case(tmp_path, rate: float) -> tuple[run.Example, sr.Case]:
    model = tmp_path / "Decay.mo"
    model.write_text("model Decay\n  Real x(start = 1, fixed = true);\nequation\n"
                     "  der(x) = -x;\nend Decay;\n")
    ref = tmp_path / f"ref{rate}.csv"
    ref.write_text("time,x\n" + "".join(f"{k / 100!r},{math.exp(-rate * k / 100)!r}\n"
                                        for k in range(101)))
    ex = run.Example("Decay", "Test", "StopTime = 1", ref, ("x",))
    case = sr.Case("Decay", str(model), [], sr.experiment_flags(ex.experiment, 1.0), str(ref),
                   ["x"])
    return ex, case


def test_a_run_is_judged_by_the_tube(tmp_path):
    """x' = -x from 1 is exp(-t): it matches exp(-t), not exp(-1.1 t) (0.035 off at t = 1,
    5% of the tube's base where the tube allows 0.2%)."""
    ex, case = _decay_case(tmp_path, 1.0)
    facts = sr.run_cases([case], jobs=1)["Decay"]
    o = run.classify(ex, facts)
    assert (o.compiles, o.simulates, o.matches, o.outcome) == (True, True, True, "PASS")
    ex, case = _decay_case(tmp_path, 1.1)
    o = run.classify(ex, sr.run_cases([case], jobs=1)["Decay"])
    assert (o.simulates, o.matches, o.outcome) == (True, False, "MISMATCH")
    assert o.message.startswith("x: ") and "outside the tube" in o.message


def test_the_ratchet_only_grows(tmp_path):
    passing = tmp_path / "passing.txt"
    ex = run.Example("M.A", "M", "", Path("ref.csv"))
    ok = sr.Facts("M.A", "done", "ok", matched=True)
    failed = sr.Facts("M.A", "run", "failed", "sim: error: at t = 0.5: singular")
    assert run.update_passing([run.classify(ex, ok)], passing) == 2
    assert run.read_passing(passing) == {("simulates", "M.A"), ("matches", "M.A")}
    lost = run.regressions([run.classify(ex, failed)], run.read_passing(passing))
    assert lost == ["M.A no longer matches: RUNTIME_FAIL: sim: error: at t = 0.5: singular",
                    "M.A no longer simulates: RUNTIME_FAIL: sim: error: at t = 0.5: singular"]
    assert run.update_passing([run.classify(ex, failed)], passing) == 0
    assert len(run.read_passing(passing)) == 2


def test_an_absent_library_is_skipped_with_a_message(tmp_path, capsys):
    assert run.main(["--msl", str(tmp_path / "nowhere")]) == 0
    assert "the library is not at" in capsys.readouterr().out
