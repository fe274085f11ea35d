"""The tolerance delivers the accuracy it promises (docs/accuracy.md): the achieved
global error at tolerance tol is at most 10*tol of each signal's range, against
independent references: the RC ladder of bench/RCCircuit.mdl exactly (it is linear:
eigen-decomposition of the symmetrized system, the sine's forced response in closed
form), Robertson's kinetics against scipy's Radau at rtol 1e-12."""
from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT
from test_stiff import robertson_reference

RC_MODEL = ROOT / "bench" / "RCCircuit.mdl"


def rc_exact(n: int, times) -> np.ndarray:
    """C x' = -L x + e_1 g_1 sin(2 pi 10 t), R_k = 1/k, C_k = 1/k^2, x_k(0) = k. With
    z = sqrt(C) x the system matrix S = -C^-1/2 L C^-1/2 is symmetric; each eigenmode
    y' = lam y + beta sin(w t) is solved in closed form."""
    k = np.arange(1, n + 1, dtype=float)
    g = np.append(k, 0.0)  # 1/R_k; no resistor after the last section
    root = 1.0 / k  # sqrt(C_k)
    lap = np.diag(g[:-1] + g[1:]) - np.diag(g[1:-1], 1) - np.diag(g[1:-1], -1)
    lam, q = np.linalg.eigh(-(lap / root[:, None]) / root[None, :])
    b = np.zeros(n)
    b[0] = g[0] / root[0]
    beta, y0, w = q.T @ b, q.T @ (root * k), 2 * np.pi * 10.0
    den = lam**2 + w**2
    a_sin, a_cos = -beta * lam / den, -beta * w / den  # the forced response
    return np.array([q @ (a_sin * np.sin(w * t) + a_cos * np.cos(w * t)
                          + (y0 - a_cos) * np.exp(lam * t)) / root for t in times])


def rc_ladder(tmp_path, n: int):
    text = re.sub(r"parameter Integer N = \d+", f"parameter Integer N = {n}",
                  RC_MODEL.read_text())
    model = tmp_path / "RCCircuit.mdl"
    model.write_text(text)
    return model


def range_error(got, ref) -> float:
    return float(np.max(np.abs(np.asarray(got) - ref)) / np.ptp(ref))


def test_rc_exact_solution_is_a_solution():
    """The reference itself: the ODE's residual by central differences, and the start."""
    n, t, dt = 20, 0.3, 1e-6
    x = rc_exact(n, [t - dt, t, t + dt])
    k = np.arange(1, n + 1, dtype=float)
    left = np.append(np.sin(2 * np.pi * 10 * t), x[1, :-1])
    right = np.append(x[1, 1:], 0.0)
    g = np.append(k, 0.0)
    rhs = k**2 * (g[:-1] * (left - x[1]) - g[1:] * (x[1] - right))
    assert np.max(np.abs((x[2] - x[0]) / (2 * dt) - rhs)) < 1e-5 * np.max(np.abs(rhs))
    assert np.allclose(rc_exact(n, [0.0])[0], k, rtol=1e-12)


@pytest.mark.parametrize("tol", ["1e-4", "1e-6", "1e-8"])
def test_rc_ladder_100_error_within_10_tol(simulate, tmp_path, tol):
    res = simulate(rc_ladder(tmp_path, 100), "--tolerance", tol, "--vars", "C[1].v,C[100].v")
    ref = rc_exact(100, np.array(res.time))
    for name, j in [("C[1].v", 0), ("C[100].v", 99)]:
        err = range_error(res[name], ref[:, j])
        assert err <= 10 * float(tol), (name, err)


def test_rc_ladder_1000_at_the_default_tolerance(simulate, tmp_path):
    """The benchmark's check values at t = 10 within 1e-4 of the truth (C[1].v(10) is
    0.0077 on a signal of range 2.7)."""
    res = simulate(rc_ladder(tmp_path, 1000), "--vars", "C[1].v,C[1000].v")
    assert res.time[-1] == 10.0
    ref = rc_exact(1000, [10.0])[0]
    assert abs(res["C[1].v"][-1] / ref[0] - 1) < 1e-4
    assert abs(res["C[1000].v"][-1] / ref[-1] - 1) < 1e-4


@pytest.mark.parametrize("solver", ["auto", "bdf"])
@pytest.mark.parametrize("tol", ["1e-6", "1e-9"])
def test_robertson_error_within_10_tol(simulate, solver, tol):
    res = simulate(EXAMPLES / "Stiff" / "Robertson.mdl", "--solver", solver, "--tolerance", tol,
                   "--interval", "4e8")
    ref = robertson_reference(list(res.time))
    for j, name in enumerate(["y1", "y2", "y3"]):
        err = range_error(res[name], ref[j])
        assert err <= 10 * float(tol), (name, err)

