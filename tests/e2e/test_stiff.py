"""Stiff models through the implicit solver: Robertson's kinetics against
scipy's Radau at rtol 1e-12, Van der Pol with mu = 1000, and `auto`
switching from dopri5 to bdf on its own."""
from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import EXAMPLES, mdlc

scipy_integrate = pytest.importorskip("scipy.integrate")

ROBERTSON = EXAMPLES / "Stiff" / "Robertson.mdl"
VANDERPOL = EXAMPLES / "Stiff" / "VanDerPol.mdl"


def robertson_reference(times):
    def f(t, y):
        return [-0.04 * y[0] + 1e4 * y[1] * y[2],
                0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2, 3e7 * y[1] ** 2]

    def jac(t, y):
        return [[-0.04, 1e4 * y[2], 1e4 * y[1]],
                [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]], [0.0, 6e7 * y[1], 0.0]]
    sol = scipy_integrate.solve_ivp(f, (0.0, max(times)), [1.0, 0.0, 0.0], method="Radau",
                                    rtol=1e-12, atol=[1e-20, 1e-24, 1e-20], jac=jac,
                                    t_eval=times)
    assert sol.success
    return sol.y


def stats(stderr: str) -> dict[str, str]:
    out = {}
    for line in stderr.splitlines():
        m = re.match(r"\s+([A-Za-z ]+?)\s{2,}(.+)$", line)
        if m:
            out[m.group(1)] = m.group(2)
    return out


@pytest.mark.parametrize("solver", ["bdf", "auto"])
def test_robertson_matches_radau_at_40_4e5_4e10(simulate, solver):
    ref = robertson_reference([40.0, 4e5, 4e10])
    long = simulate(ROBERTSON, "--solver", solver, "--tolerance", "1e-8")  # 0 .. 4e10, every 4e5
    short = simulate(ROBERTSON, "--solver", solver, "--tolerance", "1e-8", "--stop-time", "40",
                     "--interval", "1")
    assert long.time[-1] == 4e10 and short.time[-1] == 40.0
    k = int(np.argmin(np.abs(long.time - 4e5)))
    assert long.time[k] == 4e5
    for j, name in enumerate(["y1", "y2", "y3"]):
        got = [short[name][-1], long[name][k], long[name][-1]]
        rel = np.abs(np.array(got) / ref[j] - 1)
        assert np.all(rel < 1e-4), (name, rel)
    total = long["y1"] + long["y2"] + long["y3"]
    assert np.max(np.abs(total - 1)) < 1e-7  # mass is conserved


def test_robertson_stats_and_automatic_switch(tmp_path):
    out = tmp_path / "r.csv"
    proc = mdlc("simulate", ROBERTSON, "--stats", "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    st = stats(proc.stderr)
    assert st["solver"].startswith("auto: dopri5, bdf from t=")
    for key in ("steps", "rejected steps", "function evaluations", "Jacobian evaluations",
                "Newton iterations", "LU factorizations"):
        assert int(st[key]) >= 0
    assert int(st["steps"]) < 5000  # explicit steps alone would be ~1e10
    assert int(st["LU factorizations"]) < int(st["steps"])  # the factors are reused


def test_van_der_pol_mu_1000_runs_3000_s(simulate, tmp_path):
    res = simulate(VANDERPOL, "--tolerance", "1e-8")
    assert res.time[-1] == 3000.0
    x = res["x"]
    assert np.all(np.abs(x) < 2.1)
    # relaxation oscillations of period about (3 - 2 ln 2) mu = 1614 s: x jumps at
    # about 807, 1614 and 2421 s
    assert np.count_nonzero(np.diff(np.sign(x)) != 0) == 3

    def f(t, z):
        return [z[1], 1000.0 * (1 - z[0] ** 2) * z[1] - z[0]]

    def jac(t, z):
        return [[0.0, 1.0], [-2000.0 * z[0] * z[1] - 1.0, 1000.0 * (1 - z[0] ** 2)]]
    times = np.arange(0.0, 3001.0, 100.0)
    ref = scipy_integrate.solve_ivp(f, (0, 3000), [2.0, 0.0], method="Radau", rtol=1e-11,
                                    atol=1e-11, jac=jac, t_eval=times)
    got = np.interp(times, res.time, x)
    assert np.max(np.abs(got - ref.y[0])) < 1e-4
    proc = mdlc("simulate", VANDERPOL, "--solver", "bdf", "--stats", "--quiet", "--output",
                tmp_path / "v.csv")
    assert proc.returncode == 0, proc.stderr
    # (bdf's local error test runs at tol/500: docs/accuracy.md; 3137 steps at 1e-6)
    assert int(stats(proc.stderr)["steps"]) < 4000


def test_dopri5_on_robertson_gives_up_cleanly(tmp_path):
    """The explicit method is stability-bound: it hits its step limit and says so."""
    out = tmp_path / "r.csv"
    proc = mdlc("simulate", ROBERTSON, "--solver", "dopri5", "--quiet", "--stop-time", "4e5",
                "--interval", "4e5", "--output", out)
    assert proc.returncode == 2
    assert "stiff" in proc.stderr


def _ladder_text(n: int) -> str:
    """A flat RC ladder (1 ohm, 1 mF per section) driven by a 10 Hz sine: its
    fast modes (|lambda| up to 4000/s) stay weakly excited, so dopri5's step
    settles at h*rho ~ 2, below the stage test's threshold."""
    lines = ["model Ladder", "  parameter Real R = 1;", "  parameter Real C = 1e-3;"]
    lines += [f"  Real v{k}(start = 0, fixed = true);" for k in range(1, n + 1)]
    lines.append("equation")
    for k in range(1, n + 1):
        left = "sin(2*3.141592653589793*10*time)" if k == 1 else f"v{k - 1}"
        outflow = f" - (v{k} - v{k + 1})/R" if k < n else ""
        lines.append(f"  C*der(v{k}) = ({left} - v{k})/R{outflow};")
    return "\n".join(lines + ["end Ladder;", ""])


def test_auto_finds_weakly_excited_stiffness(tmp_path):
    """auto's spectral-radius check switches the driven ladder to bdf early, and
    the result matches scipy's Radau (tridiagonal Jacobian, rtol 1e-10)."""
    n = 200
    model = tmp_path / "Ladder.mdl"
    model.write_text(_ladder_text(n))
    runs = {}
    for solver in ("auto", "dopri5"):
        out = tmp_path / f"{solver}.csv"
        proc = mdlc("simulate", model, "--solver", solver, "--stop-time", "1", "--interval",
                    "0.01", "--stats", "--quiet", "--output", out)
        assert proc.returncode == 0, proc.stderr
        runs[solver] = stats(proc.stderr)
    m = re.match(r"auto: dopri5, bdf from t=([\d.eE+-]+)", runs["auto"]["solver"])
    assert m, runs["auto"]["solver"]
    assert float(m.group(1)) < 0.1
    assert int(runs["auto"]["function evaluations"]) * 4 < int(
        runs["dopri5"]["function evaluations"])

    def f(t, v):
        left = np.concatenate(([np.sin(2 * np.pi * 10 * t)], v[:-1]))
        right = np.concatenate((v[1:], [0.0]))
        out = (left - v) - np.concatenate((v[:-1] - right[:-1], [0.0]))
        return out / 1e-3

    diag = np.full(n, -2e3)
    diag[-1] = -1e3
    jac = np.diag(diag) + np.diag(np.full(n - 1, 1e3), 1) + np.diag(np.full(n - 1, 1e3), -1)
    times = np.linspace(0.0, 1.0, 101)
    ref = scipy_integrate.solve_ivp(f, (0, 1), np.zeros(n), method="Radau", rtol=1e-10,
                                    atol=1e-12, jac=jac, t_eval=times)
    assert ref.success
    from mdlc.resultfile import read_csv
    got = read_csv(tmp_path / "auto.csv")
    for k in (1, 2, 50, n):
        err = np.max(np.abs(np.interp(times, got.time, got[f"v{k}"]) - ref.y[k - 1]))
        assert err < 1e-4, (k, err)


def _switch_time(solver_line: str) -> float | None:
    m = re.match(r"auto: dopri5, bdf from t=([\d.eE+-]+)", solver_line)
    return float(m.group(1)) if m else None


@pytest.mark.parametrize("tol, after, before", [("1e-4", 0.001, 0.004), ("1e-6", 0.003, 0.006),
                                                ("1e-8", 0.006, 0.012)])
def test_auto_switches_where_the_ladder_step_passes_the_radius_bound(tmp_path, tol, after,
                                                                   before):
    """The step-driven RC ladder (100 sections, rho ~ 4000/s): dopri5's
    accuracy-bound step grows while the fast transient decays and passes
    h*rho = 1.5 at about t = 0.0014, 0.0034, 0.0064 (tolerance 1e-4, 1e-6,
    1e-8). auto checks rho there (the latest estimate says so) and switches 2
    steps later, not at the next point of the check schedule (after 20, 40,
    80 steps: t = 0.0123, 0.0103, 0.038), and not before the crossing."""
    text = (EXAMPLES / "Electrical" / "RCLadder.mdl").read_text()
    model = tmp_path / "RCLadder.mdl"
    model.write_text(text.replace("N = 10", "N = 100"))
    out = tmp_path / "auto.csv"
    # over 2 s, rho*(t_end - t0) ~ 7500 is below the bound of the start check: dopri5 starts
    proc = mdlc("simulate", model, "--stop-time", "2", "--interval", "1", "--tolerance", tol,
                "--stats", "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    t = _switch_time(stats(proc.stderr)["solver"])
    assert t is not None and after < t < before, (tol, t)


@pytest.mark.parametrize("example, tol", [("MultiBody/MissileSeeker.mdl", "1e-4"),
                                          ("MultiBody/MissileSeeker.mdl", None),
                                          ("Hydraulic/PumpCylinder.mdl", None)])
def test_auto_keeps_dopri5_on_non_stiff_examples(tmp_path, example, tol):
    """Non-stiff examples never switch, and auto's results are dopri5's bit for
    bit: MissileSeeker's accuracy-bound step reaches h*rho ~ 0.9-1.0 (the
    closest of the examples to the 1.5 bound), PumpCylinder's stage estimate
    makes the check after 5 steps."""
    model = EXAMPLES / example
    flags = ["--tolerance", tol] if tol else []
    runs = {}
    for solver in ("auto", "dopri5"):
        out = tmp_path / f"{solver}.csv"
        proc = mdlc("simulate", model, "--solver", solver, *flags, "--stats", "--quiet",
                    "--output", out)
        assert proc.returncode == 0, proc.stderr
        runs[solver] = (stats(proc.stderr), out.read_bytes())
    st, csv = runs["auto"]
    assert st["solver"] == "dopri5", st["solver"]
    assert csv == runs["dopri5"][1]
    assert st["steps"] == runs["dopri5"][0]["steps"]
    extra = int(st["function evaluations"]) - int(runs["dopri5"][0]["function evaluations"])
    # the checks at the start, after 5 steps and on the schedule: 12 evaluations at most each
    assert 0 <= extra <= 12 * (6 + int(st["steps"]) // 160)


@pytest.mark.parametrize("stop, from_start", [("10", True), ("2", False)])
def test_auto_starts_with_bdf_when_stiff_over_the_whole_run(tmp_path, stop, from_start):
    """The step-driven RC ladder (100 sections): its dominant mode is real and
    decaying (rho ~ 3760/s at the start), so over 10 s explicit steps would be
    held below 3.3/rho for the whole run (rho*T ~ 37600 > 1e4): auto takes bdf
    before the first step, and then computes what bdf does. Over 2 s (rho*T ~
    7500) dopri5 starts and the checks while it runs decide."""
    text = (EXAMPLES / "Electrical" / "RCLadder.mdl").read_text()
    model = tmp_path / "RCLadder.mdl"
    model.write_text(text.replace("N = 10", "N = 100"))
    runs = {}
    for solver in ("auto", "bdf"):
        out = tmp_path / f"{solver}.csv"
        proc = mdlc("simulate", model, "--solver", solver, "--stop-time", stop, "--interval",
                    "0.5", "--stats", "--quiet", "--output", out)
        assert proc.returncode == 0, proc.stderr
        runs[solver] = (stats(proc.stderr), out.read_bytes())
    st, csv = runs["auto"]
    if from_start:
        assert st["solver"] == "auto: bdf from the start (stiff at t=0)", st["solver"]
        assert csv == runs["bdf"][1]  # bdf's run, bit for bit
        assert st["steps"] == runs["bdf"][0]["steps"]
        extra = int(st["function evaluations"]) - int(runs["bdf"][0]["function evaluations"])
        assert 0 < extra <= 12  # the power iteration of the check
    else:
        assert _switch_time(st["solver"]) is not None, st["solver"]


# ------------------------------------------------------------ restarts far from t = 0

@pytest.mark.parametrize("solver", ["bdf", "auto"])
def test_robertson_started_at_2e10_matches_radau(simulate, solver):
    """The same initial value problem started at t = 2e10 (where t's ulp is 4e-6 and the
    first reactions take microseconds) gives Radau's solution of the one started at 0."""
    start = 2e10
    ref = robertson_reference([4e5, 4e6])
    res = simulate(ROBERTSON, "--solver", solver, "--start-time", repr(start),
                   "--stop-time", repr(start + 4e6))
    assert res.time[0] == start and res.time[-1] == start + 4e6
    for j, name in enumerate(["y1", "y2", "y3"]):
        got = [res[name][1], res[name][-1]]
        rel = np.abs(np.array(got) / ref[j] - 1)
        assert np.all(rel < 1e-4), (name, rel)


OSCILLATOR = """model Oscillator
  Real x(start = 0, fixed = true);
  Real y(start = 1, fixed = true);
equation
  der(x) = 10*y;
  der(y) = -10*x;
end Oscillator;
"""


@pytest.mark.parametrize("solver", ["dopri5", "bdf", "auto", "rk4"])
def test_solvers_far_from_t0_advance_state_and_time_alike(simulate, tmp_path, solver):
    """At t = 1e12 (ulp 1.2e-4) a step of 0.01 cannot be added to t exactly: each solver must
    advance the state by the step t really moves (x = sin(10 (t - t0)))."""
    model = tmp_path / "Oscillator.mdl"
    model.write_text(OSCILLATOR)
    start = 1e12
    res = simulate(model, "--solver", solver, "--start-time", repr(start), "--stop-time",
                   repr(start + 10), "--interval", "0.01", "--tolerance", "1e-8")
    x = np.array(res["x"])
    exact = np.sin(10 * (np.array(res.time) - start))
    assert np.max(np.abs(x - exact)) < 1e-4, solver
