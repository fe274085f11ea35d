"""Accuracy benchmark (`make bench`): work-precision data of every bench model
(bench/, at small sizes) and the stiff examples (examples/Stiff/).

For each model and tolerance tol in 1e-3 .. 1e-10 the achieved error is
    max over the compared signals and output times of |x - x_ref| / range(x_ref)
against a reference: the exact solution for the RC ladder (it is linear: an
eigen-decomposition of the symmetrized system, forced response in closed form),
else scipy's Radau at rtol 1e-12 with the analytic Jacobian. Solvers: mdlc
`auto` and `bdf` (CPU time from --stats), scipy BDF and Radau, CVODES through
casadi, all with rtol = tol and atol = tol*nominal (the simulator's error test),
on the same output grid. Writes docs/accuracy-bench.md (the table) and
docs/accuracy.png (error against CPU time, one panel per model).

Environment: BENCH_REPEAT (default 1: the best of that many runs),
BENCH_ACCURACY_TOLS (default "1e-3,1e-4,...,1e-10"), BENCH_ACCURACY_MODELS (all).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "compiler"))
sys.path.insert(0, str(ROOT / "bench"))

from reference import PROBLEMS  # noqa: E402  (bench/: the bench models' equations by hand)

REPEAT = int(os.environ.get("BENCH_REPEAT", "1"))
TOLS = [float(t) for t in os.environ.get(
    "BENCH_ACCURACY_TOLS", "1e-3,1e-4,1e-5,1e-6,1e-7,1e-8,1e-9,1e-10").split(",")]
MDLC_SOLVERS = ["auto", "bdf"]
PEERS = ["scipy BDF", "scipy Radau", "cvodes"]


@dataclass
class Case:
    """A model as an ODE with its reference, on its output grid."""
    name: str
    model: str  # model text (the bench models with their size set)
    x0: np.ndarray
    rhs: Callable
    jac: Callable | object
    casadi_rhs: Callable
    stop: float
    points: int
    signals: list[tuple[str, int]]  # (CSV name, state index) compared
    nominal: float = 1.0
    exact: Callable | None = None  # times -> states, when known in closed form


def rc_exact(n: int, times) -> np.ndarray:
    """The RC ladder (bench/RCCircuit.mdl) exactly: C x' = -L x + e_1 g_1 sin(2 pi 10 t).
    With z = sqrt(C) x the matrix is symmetric: z' = S z + b, S = -C^-1/2 L C^-1/2."""
    k = np.arange(1, n + 1, dtype=float)
    g = np.append(k, 0.0)
    c = 1.0 / k**2
    lap = np.diag(g[:-1] + g[1:]) - np.diag(g[1:-1], 1) - np.diag(g[1:-1], -1)
    root = np.sqrt(c)
    lam, q = np.linalg.eigh(-(lap / root[:, None]) / root[None, :])
    b = np.zeros(n)
    b[0] = g[0] / root[0]
    beta, y0, w = q.T @ b, q.T @ (root * k), 2 * np.pi * 10.0
    # y' = lam y + beta sin(w t): y_p = a sin + b cos, plus the decaying rest
    den = lam**2 + w**2
    a_sin, a_cos = -beta * lam / den, -beta * w / den
    out = [(q @ (a_sin * np.sin(w * t) + a_cos * np.cos(w * t) + (y0 - a_cos) * np.exp(lam * t)))
           / root for t in times]
    return np.array(out)


def bench_case(name: str, n: int, signals) -> Case:
    p = PROBLEMS[name](n)
    text = (ROOT / "bench" / f"{name}.mdl").read_text()
    text = re.sub(r"parameter Integer N = \d+", f"parameter Integer N = {n}", text)
    sig = [(s.replace("{n}", str(n)), i if i >= 0 else len(p.x0) + i) for s, i in signals]
    jac = p.jacobian
    return Case(f"{name} N={n}", text, p.x0, p.rhs, lambda t, x: jac, p.casadi_rhs, p.stop,
                p.points, sig, exact=(lambda t: rc_exact(n, t)) if name == "RCCircuit" else None)


def robertson() -> Case:
    def rhs(t, y):
        return np.array([-0.04 * y[0] + 1e4 * y[1] * y[2],
                         0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2, 3e7 * y[1] ** 2])

    def jac(t, y):
        return np.array([[-0.04, 1e4 * y[2], 1e4 * y[1]],
                         [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]], [0.0, 6e7 * y[1], 0.0]])

    def crhs(t, y):
        return [-0.04 * y[0] + 1e4 * y[1] * y[2],
                0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2, 3e7 * y[1] ** 2]
    text = (ROOT / "examples" / "Stiff" / "Robertson.mdl").read_text()
    return Case("Robertson", text, np.array([1.0, 0.0, 0.0]), rhs, jac, crhs, 4e10, 101,
                [("y1", 0), ("y2", 1), ("y3", 2)], nominal=1e-6)


def van_der_pol() -> Case:
    mu = 1000.0

    def rhs(t, y):
        return np.array([y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]])

    def jac(t, y):
        return np.array([[0.0, 1.0], [-2 * mu * y[0] * y[1] - 1, mu * (1 - y[0] ** 2)]])
    text = (ROOT / "examples" / "Stiff" / "VanDerPol.mdl").read_text()
    return Case("VanDerPol", text, np.array([2.0, 0.0]), rhs, jac, lambda t, y: list(rhs(t, y)),
                3000.0, 3001, [("x", 0), ("y", 1)])


def cases() -> list[Case]:
    out = [bench_case("RCCircuit", 100, [("C[1].v", 0), ("C[{n}].v", -1)]),
           bench_case("MassSpringChain", 10, [("mass[1].s", 0), ("mass[{n}].s", -2)]),
           bench_case("ThermalGrid", 4, [("cell[1,1].T", 0), ("cell[{n},{n}].T", -1)]),
           bench_case("GearTrain", 10, [("load.w", -1)]),
           robertson(), van_der_pol()]
    only = os.environ.get("BENCH_ACCURACY_MODELS")
    return [c for c in out if not only or c.name.split()[0] in only.split(",")]


# ---------------------------------------------------------------- the runs

def grid(case: Case) -> np.ndarray:
    return np.linspace(0.0, case.stop, case.points)


def reference(case: Case, cache: Path) -> np.ndarray:
    """The states on the grid (rows: times), computed once per case (cached in `cache`)."""
    t = grid(case)
    if case.exact is not None:
        return case.exact(t)
    f = cache / (re.sub(r"\W+", "_", case.name) + ".npy")
    if f.exists():
        return np.load(f)
    from scipy.integrate import solve_ivp
    sol = solve_ivp(case.rhs, (0.0, case.stop), case.x0, method="Radau", jac=case.jac,
                    rtol=1e-12, atol=1e-12 * case.nominal * 1e-2, t_eval=t)
    assert sol.success, sol.message
    np.save(f, sol.y.T)
    return sol.y.T


def error(case: Case, ref: np.ndarray, got: dict[int, np.ndarray]) -> float:
    """max over the signals of max_t |x - ref| / range(ref)"""
    return max(float(np.max(np.abs(got[i] - ref[:, i])) / np.ptp(ref[:, i]))
               for _, i in case.signals)


def best(fn):
    runs = [fn() for _ in range(REPEAT)]
    return min(r[0] for r in runs), runs[-1][1]


def run_mdlc(exe: Path, case: Case, solver: str, tol: float, out: Path):
    from mdlc.resultfile import read_csv

    names = [s for s, _ in case.signals]
    # (--vars is comma-separated: names with commas, as cell[1,1].T, need the whole output)
    only = [] if any("," in s for s in names) else ["--vars", ",".join(names)]

    def once():
        proc = subprocess.run([str(exe), "--solver", solver, "--tolerance", repr(tol),
                               "--stop-time", repr(case.stop),
                               "--interval", repr(case.stop / (case.points - 1)), *only,
                               "--stats", "--quiet", "--output", str(out)],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            return float("nan"), None
        cpu = float(re.search(r"CPU time\s+([0-9.eE+-]+) s", proc.stderr).group(1))
        res = read_csv(out)
        return cpu, {i: np.array(res[s]) for s, i in case.signals}
    return best(once)


def run_scipy(case: Case, method: str, tol: float):
    from scipy.integrate import solve_ivp

    def once():
        t0 = time.process_time()
        sol = solve_ivp(case.rhs, (0.0, case.stop), case.x0, method=method, jac=case.jac,
                        rtol=tol, atol=tol * case.nominal, t_eval=grid(case))
        cpu = time.process_time() - t0
        if not sol.success or sol.y.shape[1] != case.points:
            return float("nan"), None
        return cpu, {i: sol.y[i] for _, i in case.signals}
    return best(once)


def run_cvodes(case: Case, tol: float):
    import casadi as ca
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", len(case.x0))
    f = ca.integrator("F", "cvodes", {"t": t, "x": x, "ode": ca.vertcat(*case.casadi_rhs(t, x))},
                      0.0, list(grid(case)[1:]), {"abstol": tol * case.nominal, "reltol": tol,
                                                  "max_num_steps": 10 ** 7})

    def once():
        t0 = time.process_time()
        try:
            xf = np.array(f(x0=case.x0)["xf"])
        except RuntimeError:
            return float("nan"), None
        cpu = time.process_time() - t0
        full = np.hstack([case.x0[:, None], xf])
        return cpu, {i: full[i] for _, i in case.signals}
    return best(once)


def main() -> None:
    from mdlc.build import build_executable
    from mdlc.driver import compile_model, load

    docs = ROOT / "docs"
    cache = Path(os.environ.get("MDLC_CACHE", Path.home() / ".cache" / "mdlc")) / "accuracy-ref"
    cache.mkdir(parents=True, exist_ok=True)
    rows = []  # (case, solver, tol, error, cpu)
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        for case in cases():
            ref = reference(case, cache)
            model = tmp / (case.name.split()[0] + ".mdl")
            model.write_text(case.model)
            exe = build_executable(compile_model(load(str(model))).sources, tmp / "sim")
            for tol in TOLS:
                runs = {s: run_mdlc(exe, case, s, tol, tmp / "out.csv") for s in MDLC_SOLVERS}
                runs["scipy BDF"] = run_scipy(case, "BDF", tol)
                runs["scipy Radau"] = run_scipy(case, "Radau", tol)
                runs["cvodes"] = run_cvodes(case, tol)
                for solver, (cpu, got) in runs.items():
                    err = error(case, ref, got) if got is not None else float("nan")
                    rows.append((case.name, solver, tol, err, cpu))
                    print(f"{case.name:22s} {solver:12s} tol {tol:.0e}: error {err:.2e} "
                          f"({err / tol:6.1f} tol), CPU {cpu:.4f} s", flush=True)
    write_table(rows, docs / "accuracy-bench.md")
    write_plot(rows, docs / "accuracy.png")


def write_table(rows, path: Path) -> None:
    lines = ["# Accuracy benchmark (generated by tests/bench/bench_accuracy.py)", "",
             "Achieved error (max |x - x_ref| / range(x_ref) over the compared signals and output "
             "times) and CPU seconds, rtol = tol, atol = tol*nominal for every solver.", ""]
    solvers = MDLC_SOLVERS + PEERS
    lines.append("| model | tol | " + " | ".join(solvers) + " |")
    lines.append("|---|---|" + "---|" * len(solvers))
    table = {(c, s, t): (e, cpu) for c, s, t, e, cpu in rows}
    for case in dict.fromkeys(c for c, *_ in rows):
        for tol in TOLS:
            cells = []
            for s in solvers:
                e, cpu = table.get((case, s, tol), (float("nan"), float("nan")))
                cells.append("failed" if np.isnan(e) else f"{e:.1e} ({cpu:.3g} s)")
            lines.append(f"| {case} | {tol:.0e} | " + " | ".join(cells) + " |")
    path.write_text("\n".join(lines) + "\n")
    print("wrote", path)


def write_plot(rows, path: Path) -> None:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("no matplotlib: no plot")
        return
    names = list(dict.fromkeys(c for c, *_ in rows))
    cols = 3
    fig, axes = plt.subplots((len(names) + cols - 1) // cols, cols, figsize=(15, 4.5 * ((len(names) + cols - 1) // cols)),
                             squeeze=False)
    for ax, name in zip(axes.flat, names):
        for solver in MDLC_SOLVERS + PEERS:
            pts = [(cpu, e) for c, s, t, e, cpu in rows if c == name and s == solver
                   and np.isfinite(e) and np.isfinite(cpu) and cpu > 0]
            if pts:
                ax.loglog(*zip(*pts), "o-" if solver in MDLC_SOLVERS else "s--", label=solver)
        ax.set_title(name)
        ax.set_xlabel("CPU seconds")
        ax.set_ylabel("error / range")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    print("wrote", path)


if __name__ == "__main__":
    main()
