"""The RC circuit's equations written directly for two reference integrators:
scipy's solve_ivp with a vectorized numpy right-hand side (and its sparse
analytic Jacobian), and casadi's cvodes on the same equations as SX.

Each run_* returns (seconds of integration, x_N at the stop time); the
problem set-up (building the casadi function) is not counted.
"""
from __future__ import annotations

import time

import numpy as np

F_SOURCE = 10.0  # Hz


def rc_parameters(n: int):
    k = np.arange(1, n + 1, dtype=float)
    g = np.append(k, 0.0)  # 1/R_k, and no resistor after the last section
    cinv = k * k  # 1/C_k
    return g, cinv, k.copy()  # x0 = v_k(0) = k


def run_scipy(n: int, stop: float = 10.0, points: int = 1001, tol: float = 1e-6):
    from scipy.integrate import solve_ivp
    from scipy.sparse import diags
    g, cinv, x0 = rc_parameters(n)

    def rhs(t, x):
        left = np.empty(n)
        left[0] = np.sin(2 * np.pi * F_SOURCE * t)
        left[1:] = x[:-1]
        right = np.append(x[1:], 0.0)
        return cinv * (g[:-1] * (left - x) - g[1:] * (x - right))

    jac = diags([cinv[1:] * g[1:-1], -cinv * (g[:-1] + g[1:]), cinv[:-1] * g[1:-1]],
                [-1, 0, 1], format="csc")
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, stop), x0, method="BDF", jac=jac, rtol=tol, atol=tol,
                    t_eval=np.linspace(0.0, stop, points))
    seconds = time.perf_counter() - t0
    if not sol.success:
        raise RuntimeError(sol.message)
    return seconds, float(sol.y[-1, -1])


def run_casadi(n: int, stop: float = 10.0, points: int = 1001, tol: float = 1e-6):
    import casadi as ca
    g, cinv, x0 = rc_parameters(n)
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", n)
    dx = []
    left = ca.sin(2 * np.pi * F_SOURCE * t)
    for k in range(n):
        right = x[k + 1] if k + 1 < n else 0.0
        dx.append(cinv[k] * (g[k] * (left - x[k]) - g[k + 1] * (x[k] - right)))
        left = x[k]
    grid = np.linspace(0.0, stop, points)
    integrator = ca.integrator("rc", "cvodes", {"t": t, "x": x, "ode": ca.vertcat(*dx)},
                               0.0, grid[1:], {"abstol": tol, "reltol": tol,
                                               "linear_solver": "csparse",
                                               "max_num_steps": 1000000})
    t0 = time.perf_counter()
    out = integrator(x0=x0)
    seconds = time.perf_counter() - t0
    return seconds, float(np.array(out["xf"])[-1, -1])


if __name__ == "__main__":
    for fn in (run_scipy, run_casadi):
        print(fn.__name__, fn(10))
