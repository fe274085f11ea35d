"""Stiff-solver benchmark (`make bench`, after bench_compile.py).

The stiff RC ladder (examples/Electrical/RCLadder.mdl, 1 Ohm / 1 mF sections,
fastest mode about -4000/s) at 100, 1000 and 5000 sections over 10 s, and
Robertson's kinetics (examples/Stiff/Robertson.mdl) over [0, 4e10], each
solved by

  * the mdlc simulator: `auto` (the default) and `bdf`, CPU time from its
    --stats (initialization and integration; the CSV output is excluded);
  * scipy's solve_ivp, BDF and Radau, with a vectorized numpy right-hand side
    and the analytic Jacobian (scipy.sparse for the ladder);
  * casadi's cvodes integrator (SUNDIALS CVODES, BDF, sparse direct solver)
    on the same right-hand side as a casadi SX expression;

and, for the ladder, a yardstick: stiff_bound.c (beside this file), the
least work of a BDF code on this ladder alone that takes mdlc bdf's steps and
factorizations (every pass a plain loop, -O3 -march=native, no model, no
Jacobian, no output). scipy BDF's time over the bound's is the largest ratio
any BDF code taking those steps could reach on this machine;

with the same tolerances (rtol = tol, atol = tol*nominal, as the simulator's
error test) and the same output times. Times are CPU seconds of the solve
alone (the machine may be shared); ratios are relative to mdlc `auto`.
Each solve's final state is compared with mdlc's (max relative difference).

Environment: BENCH_STIFF_SIZES (default "100,1000,5000"), BENCH_REPEAT (3).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "compiler"))

from mdlc.build import build_executable  # noqa: E402
from mdlc.driver import compile_model, load  # noqa: E402
from mdlc.resultfile import read_csv  # noqa: E402

from bench_compile import machine  # noqa: E402  (same folder: one machine description)

SIZES = [int(s) for s in os.environ.get("BENCH_STIFF_SIZES", "100,1000,5000").split(",")]
REPEAT = int(os.environ.get("BENCH_REPEAT", "3"))
LADDER_STOP, LADDER_TOL, LADDER_RS, LADDER_CS = 10.0, 1e-6, 1.0, 1e-3
ROBER_STOP, ROBER_TOL, ROBER_NOMINAL = 4e10, 1e-8, 1e-6


def best(fn, repeat=REPEAT):
    """(min CPU seconds, last result) over `repeat` runs of fn() -> (seconds, result)."""
    times, result = [], None
    for _ in range(repeat):
        t, result = fn()
        times.append(t)
    return min(times), result


# ---------------------------------------------------------------- mdlc

def build(model_path: Path, out: Path) -> Path:
    c = compile_model(load(str(model_path)))
    return build_executable(c.sources, out)


def run_mdlc(exe: Path, solver: str, stop: float, interval: float, tol: float, csv: Path):
    def once():
        proc = subprocess.run([str(exe), "--solver", solver, "--stop-time", repr(stop),
                               "--interval", repr(interval), "--tolerance", repr(tol),
                               "--quiet", "--stats", "--output", str(csv)],
                              capture_output=True, text=True, check=True)
        m = re.search(r"CPU time\s+([0-9.eE+-]+) s", proc.stderr)
        steps = re.search(r"\n\s+steps\s+(\d+)", proc.stderr)
        lu = re.search(r"\n\s+LU factorizations\s+(\d+)", proc.stderr)
        return float(m.group(1)), (int(steps.group(1)) if steps else -1,
                                   int(lu.group(1)) if lu else 1)
    seconds, (steps, lu) = best(once)
    return seconds, steps, lu, read_csv(csv)


# ---------------------------------------------------------------- the bound

def build_bound(tmp: Path) -> Path | None:
    """stiff_bound.c compiled for this machine (None without a C compiler)."""
    cc = os.environ.get("CC", "gcc")
    src, exe = Path(__file__).with_name("stiff_bound.c"), tmp / "stiff_bound"
    for flags in (["-O3", "-march=native"], ["-O3"]):
        proc = subprocess.run([cc, "-std=c99", *flags, str(src), "-o", str(exe), "-lm"],
                              capture_output=True, text=True)
        if proc.returncode == 0:
            return exe
    return None


def run_bound(exe: Path, n: int, steps: int, lu: int):
    def once():
        out = subprocess.run([str(exe), str(n), str(steps), str(max(lu, 1))],
                             capture_output=True, text=True, check=True).stdout
        return float(re.search(r"seconds ([0-9.eE+-]+)", out).group(1)), None
    seconds, _ = best(once)
    return seconds


# ---------------------------------------------------------------- scipy

def run_scipy(method, f, jac, y0, grid, rtol, atol):
    from scipy.integrate import solve_ivp

    def once():
        t = time.process_time()
        sol = solve_ivp(f, (0.0, grid[-1]), y0, method=method, t_eval=grid, rtol=rtol,
                        atol=atol, jac=jac)
        return time.process_time() - t, sol
    seconds, sol = best(once)
    assert sol.success, sol.message
    return seconds, sol.t.size and len(sol.t), sol.y[:, -1], sol.nfev


# ---------------------------------------------------------------- casadi cvodes

def run_cvodes(x, ode, y0, grid, rtol, atol):
    import casadi as ca
    F = ca.integrator("F", "cvodes", {"x": x, "ode": ode}, 0.0, list(grid[1:]),
                      {"abstol": atol, "reltol": rtol, "max_num_steps": 10 ** 7})

    def once():
        t = time.process_time()
        r = F(x0=y0)
        return time.process_time() - t, np.array(r["xf"])
    seconds, xf = best(once)
    return seconds, F.stats().get("nsteps", -1), xf[:, -1]


# ---------------------------------------------------------------- problems

def ladder_problem(n: int):
    import casadi as ca
    import scipy.sparse as sp
    R, C = LADDER_RS, LADDER_CS

    def f(t, v):
        prev = np.empty_like(v)
        prev[0] = 1.0  # the step source, 1 V from t = 0
        prev[1:] = v[:-1]
        i_in = (prev - v) / R
        i_out = np.zeros_like(v)
        i_out[:-1] = i_in[1:]
        return (i_in - i_out) / C

    main = np.full(n, -2.0 / (R * C))
    main[-1] = -1.0 / (R * C)
    off = np.full(n - 1, 1.0 / (R * C))
    J = sp.diags([off, main, off], [-1, 0, 1], format="csc")
    x = ca.SX.sym("v", n)
    prev = ca.vertcat(ca.SX(1.0), x[:-1])
    i_in = (prev - x) / R
    i_out = ca.vertcat(i_in[1:], ca.SX(0.0))
    ode = (i_in - i_out) / C
    return f, (lambda t, v: J), np.zeros(n), x, ode


def robertson_problem():
    import casadi as ca

    def f(t, y):
        return np.array([-0.04 * y[0] + 1e4 * y[1] * y[2],
                         0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2, 3e7 * y[1] ** 2])

    def jac(t, y):
        return np.array([[-0.04, 1e4 * y[2], 1e4 * y[1]],
                         [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]], [0.0, 6e7 * y[1], 0.0]])
    x = ca.SX.sym("y", 3)
    ode = ca.vertcat(-0.04 * x[0] + 1e4 * x[1] * x[2],
                     0.04 * x[0] - 1e4 * x[1] * x[2] - 3e7 * x[1] ** 2, 3e7 * x[1] ** 2)
    return f, jac, np.array([1.0, 0.0, 0.0]), x, ode


# ---------------------------------------------------------------- report

def rel_diff(a, b) -> float:
    """Largest difference relative to each component's size, components below
    1e-3 of the largest measured against that floor (the far end of the ladder is
    ~1e-10 V)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    floor = 1e-3 * np.max(np.abs(b))
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), floor)))


def report(name: str, states: int, results: dict, reference):
    base = results["mdlc auto"][0]
    print(f"\n{name} ({states} states)")
    print(f"  {'solver':<14} {'CPU s':>9} {'steps':>7} {'x slower':>9} {'final state vs mdlc':>20}")
    for solver, (seconds, steps, final) in results.items():
        diff = "" if final is None else f"{rel_diff(final, reference):.1e}"
        print(f"  {solver:<14} {seconds:>9.4f} {steps:>7} {seconds / base:>9.1f} {diff:>20}")
    bdf = results.get("scipy BDF")
    cv = results.get("cvodes")
    if bdf and cv:
        print(f"  mdlc auto is {bdf[0] / base:.0f}x faster than scipy BDF "
              f"(goal >= 20x) and {cv[0] / base:.1f}x the speed of cvodes (goal >= 1)")
    bound = results.get("bound")
    if bdf and bound:
        print(f"  the bound (an idealized BDF loop taking mdlc bdf's steps) is "
              f"{bdf[0] / bound[0]:.0f}x faster than scipy BDF; mdlc auto takes "
              f"{base / bound[0]:.2f}x its time")


def load_average() -> str:
    """The 1/5/15-minute load averages: the times are only comparable on an idle machine."""
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def main() -> None:
    print(f"machine: {machine()}, load {load_average()}")
    print(f"(CPU seconds, best of {REPEAT}; mdlc: solver CPU time from --stats, output "
          "excluded; scipy/cvodes: the solve call)")
    src = (ROOT / "examples" / "Electrical" / "RCLadder.mdl").read_text()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bound_exe = build_bound(tmp)
        for n in SIZES:
            model = tmp / "RCLadder.mdl"
            model.write_text(src.replace("N = 10", f"N = {n}"))
            exe = build(model, tmp / f"ladder{n}")
            grid = np.linspace(0.0, LADDER_STOP, 11)
            results = {}
            names = [f"C[{k}].v" for k in range(1, n + 1)]
            final = None
            for solver in ("auto", "bdf"):
                sec, steps, lu, res = run_mdlc(exe, solver, LADDER_STOP, 1.0, LADDER_TOL,
                                               tmp / "out.csv")
                last = np.array([res[nm][-1] for nm in names])
                final = last if final is None else final
                results[f"mdlc {solver}"] = (sec, steps, last)
            if bound_exe is not None:
                results["bound"] = (run_bound(bound_exe, n, steps, lu), steps, None)
            f, jac, y0, x, ode = ladder_problem(n)
            for method in ("BDF", "Radau"):
                sec, _, yf, nfev = run_scipy(method, f, jac, y0, grid, LADDER_TOL, LADDER_TOL)
                results[f"scipy {method}"] = (sec, nfev, yf)
            sec, steps, xf = run_cvodes(x, ode, y0, grid, LADDER_TOL, LADDER_TOL)
            results["cvodes"] = (sec, steps, xf)
            report(f"RC ladder, {n} sections, 0..{LADDER_STOP:g} s, tol {LADDER_TOL:g}", n,
                   results, final)

        exe = build(ROOT / "examples" / "Stiff" / "Robertson.mdl", tmp / "robertson")
        grid = np.linspace(0.0, ROBER_STOP, 11)
        results = {}
        final = None
        for solver in ("auto", "bdf"):
            sec, steps, _, res = run_mdlc(exe, solver, ROBER_STOP, ROBER_STOP / 10, ROBER_TOL,
                                          tmp / "out.csv")
            last = np.array([res[nm][-1] for nm in ("y1", "y2", "y3")])
            final = last if final is None else final
            results[f"mdlc {solver}"] = (sec, steps, last)
        f, jac, y0, x, ode = robertson_problem()
        atol = ROBER_TOL * ROBER_NOMINAL
        for method in ("BDF", "Radau"):
            sec, _, yf, nfev = run_scipy(method, f, jac, y0, grid, ROBER_TOL, atol)
            results[f"scipy {method}"] = (sec, nfev, yf)
        sec, steps, xf = run_cvodes(x, ode, y0, grid, ROBER_TOL, atol)
        results["cvodes"] = (sec, steps, xf)
        report(f"Robertson, 0..4e10, rtol {ROBER_TOL:g}, atol {atol:g}", 3, results, final)
    print("\n(steps: mdlc and cvodes accepted steps; scipy: right-hand-side evaluations)")
    print(f"load at the end: {load_average()}")


if __name__ == "__main__":
    main()
