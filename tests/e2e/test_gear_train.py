"""End-to-end: the 100-stage drive train of the benchmark (bench/GearTrain.mdl).

Each stage's two inertias, tied by an ideal gear, make a linear algebraic loop
of 11 unknowns with one tearing variable; the code generator solves it
symbolically through its tearing (no Newton iteration at run time). The truth
is the hand-reduced model of bench/reference.py (each stage one state pair
with the inertia J_b + r^2 J_a seen at b_k), integrated by scipy. At 100
stages gcc 12 once compiled this model into a simulator whose shafts never
twisted (a kernel call deleted as dead: build.SAFE_IPA); this test sees that.
"""
from __future__ import annotations

import sys

import numpy as np
import pytest

from conftest import ROOT, mdlc

scipy_integrate = pytest.importorskip("scipy.integrate")
sys.path.insert(0, str(ROOT / "bench"))
from reference import gear_train  # noqa: E402

N = 100


@pytest.fixture(scope="module")
def gear_model(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gears")
    text = (ROOT / "bench" / "GearTrain.mdl").read_text().replace("N = 10 ", f"N = {N} ")
    path = folder / "GearTrain.mdl"
    path.write_text(text)
    return path


def test_the_stage_loops_are_solved_symbolically(gear_model, tmp_path):
    keep = tmp_path / "c"
    proc = mdlc("build", gear_model, "-o", tmp_path / "sim", "--keep-c", keep)
    assert proc.returncode == 0, proc.stderr
    c = (keep / "model.c").read_text()
    assert c.count("(linear, solved symbolically through its tearing)") == N
    assert "mdlc_newton_solve" not in c


def test_a_hundred_stages_match_the_reduced_model(gear_model, tmp_path):
    from mdlc.resultfile import read_csv
    out = tmp_path / "gears.csv"
    proc = mdlc("simulate", gear_model, "--tolerance", "1e-9", "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    res = read_csv(out)
    problem = gear_train(N)
    times = np.linspace(0.0, 2.0, 21)
    ref = scipy_integrate.solve_ivp(problem.rhs, (0.0, 2.0), problem.x0, method="DOP853",
                                    rtol=1e-11, atol=1e-12, t_eval=times)
    assert ref.success
    # states in the reference's order: (phi, w) of every stage's b, then the load
    checks = {"b[1].w": 1, "b[2].phi": 2, "b[50].w": 99, "b[100].phi": 198, "load.w": 2 * N + 1}
    for name, row in checks.items():
        got = np.interp(times, res.time, res[name])
        scale = max(np.max(np.abs(ref.y[row])), 1e-3)
        assert np.max(np.abs(got - ref.y[row])) < 1e-5 * scale, name
