"""Electrical examples of the Modelica Standard Library rebuilt with our stdlib
(examples/Electrical/<Name>.mdl), checked with `mdlc compare` against the MSL's reference
results (Dymola 2020x, DASSL, tolerance 1e-6) at the MSL's regression tolerance 2e-3, on
the signals of each case's comparisonSignals.txt.

* CauerLowPassAnalog      linear LC ladder with two capacitor loops (5 states of 7 stores),
                          a 1 V step at t = 1;
* ShowSaturatingInductor  the atan flux law of Electrical.SaturatingInductor, its current
                          scale Ipar solved from an initial equation;
* DCPM_Start              a permanent-magnet DC machine started on a voltage ramp, then
                          loaded by a torque step (time events at the ramp ends and the
                          step; rotor and load inertia form a rigid loop solved by Newton).

The references live outside the repository (/work/shared/reference-results, or
$MDLC_REFERENCE_RESULTS); without them the comparisons are skipped.
"""
from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT, mdlc

REFS = Path(os.environ.get("MDLC_REFERENCE_RESULTS")
            or ROOT.parent / "shared" / "reference-results")
CASES = ["CauerLowPassAnalog", "ShowSaturatingInductor", "DCPM_Start"]


def _ref(case: str) -> tuple[Path, Path]:
    return REFS / case / f"{case}.csv", REFS / case / "comparisonSignals.txt"


def _signals(case: str) -> list[str]:
    return [s for s in _ref(case)[1].read_text().split() if s != "time"]


def _needs(case: str):
    return pytest.mark.skipif(not _ref(case)[0].is_file(),
                              reason=f"MSL reference results not found at {REFS}")


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Each case simulated once with its experiment annotation: case -> CSV path."""
    out_dir = tmp_path_factory.mktemp("msl-electrical")
    done: dict[str, Path] = {}

    def get(case: str) -> Path:
        if case not in done:
            out = out_dir / f"{case}.csv"
            proc = mdlc("simulate", EXAMPLES / "Electrical" / f"{case}.mdl", "--quiet",
                        "--output", out)
            assert proc.returncode == 0, proc.stderr
            done[case] = out
        return done[case]
    return get


@pytest.mark.parametrize("case", [pytest.param(c, marks=_needs(c)) for c in CASES])
def test_matches_msl_reference(case, results, tmp_path):
    ref, signals = _ref(case)
    junit = tmp_path / f"{case}.xml"
    proc = mdlc("compare", results(case), ref, "--vars-file", signals, "--rel", "2e-3",
                "--junit", junit)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    names = _signals(case)
    lines = proc.stdout.splitlines()
    assert lines[-1] == f"compare: {len(names)} passed, 0 failed"
    assert [ln.split(":")[0] for ln in lines[:-1]] == names
    root = ET.parse(junit).getroot()
    assert root.get("tests") == str(len(names)) and root.get("failures") == "0"


@pytest.mark.parametrize("case", [pytest.param(c, marks=_needs(c)) for c in CASES])
def test_deviation_is_far_inside_the_tube(case, results):
    """Not just inside the 2e-3 tube: max |result - reference| < 2e-4 baseY on every
    signal (measured: 3e-5 for CauerLowPassAnalog, 2.4e-6 for ShowSaturatingInductor)."""
    from mdlc.compare import compare
    from mdlc.resultfile import read_csv
    report = compare(read_csv(results(case)), read_csv(_ref(case)[0]), _signals(case), rel=2e-3)
    assert report.passed
    for s in report.signals:
        assert s.rel_diff < 2e-4, (s.name, s.rel_diff)


def test_cauer_structure():
    """7 stores, two capacitor loops (C1-C2-C3, C3-C4-C5): 5 states, 2 dependent stores."""
    proc = mdlc("check", EXAMPLES / "Electrical" / "CauerLowPassAnalog.mdl", "--json")
    assert proc.returncode == 0, proc.stderr
    stats = json.loads(proc.stdout)
    assert len(stats["states"]) == 5
    assert len(stats["dependent_stores"]) == 2
    assert {"L1.i", "L2.i"} <= set(stats["states"])


@_needs("CauerLowPassAnalog")
def test_compare_detects_a_two_percent_load_change(tmp_path):
    ref, signals = _ref("CauerLowPassAnalog")
    out = tmp_path / "changed.csv"
    proc = mdlc("simulate", EXAMPLES / "Electrical" / "CauerLowPassAnalog.mdl", "--quiet",
                "--param", "R2.R=1.02", "--output", out)
    assert proc.returncode == 0, proc.stderr
    proc = mdlc("compare", out, ref, "--vars-file", signals)
    assert proc.returncode == 1
    assert proc.stdout.splitlines()[-1] == "compare: 0 passed, 5 failed"


def test_saturating_inductor_current_scale(results):
    """Ipar is solved at initialization from Psi(Inom) = Lnom Inom and stays constant;
    the secant inductance starts at Lzer and falls towards Linf as the current grows."""
    import numpy as np
    from golden.analytic import saturating_ipar
    from mdlc.resultfile import read_csv
    res = read_csv(results("ShowSaturatingInductor"))
    ipar = res["SaturatingInductance1.Ipar"]
    assert np.allclose(ipar, saturating_ipar(), rtol=1e-12, atol=0)
    lact = res["SaturatingInductance1.Lact"]
    i = np.abs(res["SaturatingInductance1.i"])
    assert abs(lact[0] - 2.0) < 1e-12
    assert np.all((lact > 0.5) & (lact <= 2.0 + 1e-12))
    order = np.argsort(i)
    assert np.all(np.diff(lact[order]) <= 1e-12)  # monotone in |i|
