"""The bench models' equations written by hand for two reference integrators:
scipy's solve_ivp BDF with a vectorized numpy right-hand side (and its sparse
analytic Jacobian), and casadi's cvodes on the same equations as SX.

Each model is a `Problem`: the ODE dx/dt = rhs(t, x) with the states in the
generated simulator's order, its start values, the experiment's grid and the
state whose final value the benchmark prints as a check. The numpy and the
casadi right-hand sides are written separately (vectorized, and one state at
a time), so each one is checked against the generated simulator on its own.

run_scipy and run_casadi return (median seconds of integration over the
repeats, the checked state at the stop time); the problem set-up (building
the casadi integrator, once) is not counted.
"""
from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from scipy import sparse


@dataclass(frozen=True)
class Problem:
    """One bench model as an ODE on its experiment's output grid."""
    model: str
    x0: np.ndarray
    rhs: Callable[[float, np.ndarray], np.ndarray]  # numpy, vectorized over the states
    jacobian: Any  # d rhs/dx, scipy sparse; constant: every bench model is linear
    casadi_rhs: Callable[[Any, Any], list]  # (t, x) as casadi SX -> one SX per state
    stop: float
    points: int  # output at linspace(0, stop, points)
    check: int  # index of the state whose final value is reported
    check_name: str  # that state's variable name in the simulators' CSV
    tol: float = 1e-6


def run_scipy(problem: Problem, repeats: int = 1) -> tuple[float, float]:
    from scipy.integrate import solve_ivp
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = solve_ivp(problem.rhs, (0.0, problem.stop), problem.x0, method="BDF",
                        jac=problem.jacobian, rtol=problem.tol, atol=problem.tol,
                        t_eval=np.linspace(0.0, problem.stop, problem.points))
        times.append(time.perf_counter() - t0)
        if not sol.success:
            raise RuntimeError(sol.message)
    return statistics.median(times), float(sol.y[problem.check, -1])


def run_casadi(problem: Problem, repeats: int = 1) -> tuple[float, float]:
    import casadi as ca
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", len(problem.x0))
    ode = ca.vertcat(*problem.casadi_rhs(t, x))
    grid = np.linspace(0.0, problem.stop, problem.points)
    integrator = ca.integrator(problem.model, "cvodes", {"t": t, "x": x, "ode": ode},
                               0.0, grid[1:], {"abstol": problem.tol, "reltol": problem.tol,
                                               "linear_solver": "csparse",
                                               "max_num_steps": 1000000})
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = integrator(x0=problem.x0)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), float(np.array(out["xf"])[problem.check, -1])


def _path_laplacian(n: int) -> sparse.csr_matrix:
    """The graph Laplacian of n nodes in a row (degree on the diagonal, -1 for a neighbour)."""
    degree = np.full(n, 2.0)
    degree[[0, -1]] = 1.0 if n > 1 else 0.0
    return sparse.diags([-np.ones(n - 1), degree, -np.ones(n - 1)], [-1, 0, 1], format="csr")


def _second_order(n: int, stiffness: sparse.spmatrix, damping: sparse.spmatrix):
    """Jacobian of x = (q_1, w_1, q_2, w_2, ...) with dq = w, dw = stiffness q + damping w."""
    dq = sparse.kron(sparse.identity(n), [[0.0, 1.0], [0.0, 0.0]])
    return (dq + sparse.kron(stiffness, [[0.0, 0.0], [1.0, 0.0]])
            + sparse.kron(damping, [[0.0, 0.0], [0.0, 1.0]])).tocsc()


# ------------------------------------------------------------ RCCircuit.mdl
# Capacitor voltages x_k, R_k = 1/k, C_k = 1/k^2, v_k(0) = k; a 10 Hz sine
# source left of R_1:  C_k dx_k/dt = (x_{k-1} - x_k)/R_k - (x_k - x_{k+1})/R_{k+1}

RC_SOURCE_HZ = 10.0


def rc_circuit(n: int) -> Problem:
    k = np.arange(1, n + 1, dtype=float)
    g = np.append(k, 0.0)  # 1/R_k, and no resistor after the last section
    cinv = k * k  # 1/C_k

    def rhs(t, x):
        left = np.empty(n)
        left[0] = np.sin(2 * np.pi * RC_SOURCE_HZ * t)
        left[1:] = x[:-1]
        right = np.append(x[1:], 0.0)
        return cinv * (g[:-1] * (left - x) - g[1:] * (x - right))

    def casadi_rhs(t, x):
        import casadi as ca
        dx = []
        left = ca.sin(2 * np.pi * RC_SOURCE_HZ * t)
        for j in range(n):
            right = x[j + 1] if j + 1 < n else 0.0
            dx.append(cinv[j] * (g[j] * (left - x[j]) - g[j + 1] * (x[j] - right)))
            left = x[j]
        return dx

    jac = sparse.diags([cinv[1:] * g[1:-1], -cinv * (g[:-1] + g[1:]), cinv[:-1] * g[1:-1]],
                       [-1, 0, 1], format="csc")
    return Problem("RCCircuit", k.copy(), rhs, jac, casadi_rhs, stop=10.0, points=1001,
                   check=n - 1, check_name=f"C[{n}].v")


# ------------------------------------------------------- MassSpringChain.mdl
# Masses m at s_k (start 1e-3*k, at rest); link k (c, d) from mass k-1 (the
# wall at 0 for k = 1) to mass k, tension f_k = c*(s_k - s_{k-1}) + d*(v_k - v_{k-1});
# the pull F on the last mass:  m dv_k/dt = f_{k+1} - f_k  (f_{N+1} = F).
# States s_1, v_1, s_2, v_2, ...

MSC_C, MSC_D, MSC_M, MSC_F = 1e3, 1.0, 1.0, 10.0


def mass_spring_chain(n: int) -> Problem:
    def rhs(t, x):
        s, v = x[0::2], x[1::2]
        tension = MSC_C * np.diff(s, prepend=0.0) + MSC_D * np.diff(v, prepend=0.0)
        dx = np.empty_like(x)
        dx[0::2] = v
        dx[1::2] = (np.append(tension[1:], MSC_F) - tension) / MSC_M
        return dx

    def casadi_rhs(t, x):
        def tension(k):  # link k+1, from mass k-1 (or the wall) to mass k
            if k == 0:
                return MSC_C * x[0] + MSC_D * x[1]
            return MSC_C * (x[2 * k] - x[2 * k - 2]) + MSC_D * (x[2 * k + 1] - x[2 * k - 1])
        dx = []
        for k in range(n):
            pull = tension(k + 1) if k + 1 < n else MSC_F
            dx += [x[2 * k + 1], (pull - tension(k)) / MSC_M]
        return dx

    # dv_k/dt = -(L (c s + d v))_k / m with L the Laplacian of the chain tied to the wall
    chain = _path_laplacian(n).tolil()
    chain[0, 0] += 1.0  # link 1 ties mass 1 to the wall
    jac = _second_order(n, -MSC_C / MSC_M * chain.tocsr(), -MSC_D / MSC_M * chain.tocsr())
    x0 = np.zeros(2 * n)
    x0[0::2] = 1e-3 * np.arange(1, n + 1)
    return Problem("MassSpringChain", x0, rhs, jac, casadi_rhs, stop=1.0, points=101,
                   check=2 * n - 2, check_name=f"mass[{n}].s")


# ----------------------------------------------------------- ThermalGrid.mdl
# Cell temperatures T_ij (heat capacity C, start 293.15 + i + j, i, j from 1),
# a conductor G to the right and lower neighbour, cell (1, 1) tied to the
# boundary T_b through G_sink:  C dT_ij/dt = sum over neighbours G*(T_nb - T_ij)
# (+ G_sink*(T_b - T_11)). States row by row: T_11, T_12, ..., T_1N, T_21, ...

GRID_C, GRID_G, GRID_SINK_G, GRID_BOUNDARY_T = 1.0, 1.0, 10.0, 273.15


def thermal_grid(n: int) -> Problem:
    def rhs(t, x):
        temp = x.reshape(n, n)
        heat_in = np.zeros((n, n))
        right = GRID_G * (temp[:, :-1] - temp[:, 1:])  # from (i, j) to (i, j + 1)
        heat_in[:, :-1] -= right
        heat_in[:, 1:] += right
        down = GRID_G * (temp[:-1, :] - temp[1:, :])  # from (i, j) to (i + 1, j)
        heat_in[:-1, :] -= down
        heat_in[1:, :] += down
        heat_in[0, 0] += GRID_SINK_G * (GRID_BOUNDARY_T - temp[0, 0])
        return heat_in.ravel() / GRID_C

    def casadi_rhs(t, x):
        def cell(i, j):
            return x[i * n + j]
        dx = []
        for i in range(n):
            for j in range(n):
                heat_in = GRID_SINK_G * (GRID_BOUNDARY_T - cell(0, 0)) if i == j == 0 else 0.0
                for ni, nj in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)):
                    if 0 <= ni < n and 0 <= nj < n:
                        heat_in += GRID_G * (cell(ni, nj) - cell(i, j))
                dx.append(heat_in / GRID_C)
        return dx

    line = _path_laplacian(n)
    grid = sparse.kron(sparse.identity(n), line) + sparse.kron(line, sparse.identity(n))
    sink = sparse.csr_matrix(([GRID_SINK_G], ([0], [0])), shape=(n * n, n * n))
    jac = (-(GRID_G * grid + sink) / GRID_C).tocsc()
    i, j = np.meshgrid(np.arange(1, n + 1), np.arange(1, n + 1), indexing="ij")
    x0 = (293.15 + i + j).ravel().astype(float)
    return Problem("ThermalGrid", x0, rhs, jac, casadi_rhs, stop=10.0, points=101,
                   check=n * n - 1, check_name=f"cell[{n},{n}].T")


# ------------------------------------------------------------- GearTrain.mdl
# Stage k: inertia a_k (J_a), ideal gear (a_k.phi = r*b_k.phi), inertia b_k
# (J_b), shaft k (c, d) from b_k to a_{k+1} (to the load after the last
# stage). The gear ties a_k to b_k rigidly, so each stage has one state pair
# (phi_k, w_k) of b_k, with the inertia J_b + r^2*J_a seen at b_k:
#   tau_k = c*(phi_ahead - phi_k) + d*(w_ahead - w_k)   (ahead: r*phi_{k+1}, or the load)
#   (J_b + r^2 J_a) dw_k/dt = r*tau_in,k + tau_k        (tau_in,1 = motor, tau_in,k = -tau_{k-1})
#   J_L dw_L/dt = -tau_N - d_bearing*w_L
# States phi_1, w_1, ..., phi_N, w_N, phi_L, w_L, all starting at 0.

GEAR_RATIO, GEAR_J_A, GEAR_J_B, GEAR_C, GEAR_D = 1.1, 0.01, 0.02, 100.0, 0.1
GEAR_MOTOR, GEAR_J_LOAD, GEAR_BEARING_D = 1.0, 1.0, 0.5
GEAR_J_STAGE = GEAR_J_B + GEAR_RATIO**2 * GEAR_J_A


def gear_train(n: int) -> Problem:
    ahead_scale = np.append(np.full(n - 1, GEAR_RATIO), 1.0)  # a_{k+1} turns r times b_{k+1}

    def rhs(t, x):
        phi, w = x[0::2], x[1::2]  # the stages' b_k, then the load
        tau = (GEAR_C * (ahead_scale * phi[1:] - phi[:-1])
               + GEAR_D * (ahead_scale * w[1:] - w[:-1]))
        tau_in = np.append(GEAR_MOTOR, -tau[:-1])
        dx = np.empty_like(x)
        dx[0::2] = w
        dx[1:-1:2] = (GEAR_RATIO * tau_in + tau) / GEAR_J_STAGE
        dx[-1] = (-tau[-1] - GEAR_BEARING_D * w[-1]) / GEAR_J_LOAD
        return dx

    def casadi_rhs(t, x):
        def shaft(k):
            scale = GEAR_RATIO if k + 1 < n else 1.0
            return (GEAR_C * (scale * x[2 * k + 2] - x[2 * k])
                    + GEAR_D * (scale * x[2 * k + 3] - x[2 * k + 1]))
        dx = []
        for k in range(n):
            tau_in = GEAR_MOTOR if k == 0 else -shaft(k - 1)
            dx += [x[2 * k + 1], (GEAR_RATIO * tau_in + shaft(k)) / GEAR_J_STAGE]
        dx += [x[2 * n + 1], (-shaft(n - 1) - GEAR_BEARING_D * x[2 * n + 1]) / GEAR_J_LOAD]
        return dx

    # tau = shafts @ (c phi + d w); the accelerations are torques_to_accel @ tau
    shafts = sparse.diags([-np.ones(n), ahead_scale], [0, 1], shape=(n, n + 1))
    stage_rows = (sparse.identity(n) - GEAR_RATIO * sparse.eye(n, k=-1)) / GEAR_J_STAGE
    load_row = sparse.csr_matrix(([-1.0 / GEAR_J_LOAD], ([0], [n - 1])), shape=(1, n))
    to_accel = sparse.vstack([stage_rows, load_row]) @ shafts
    bearing = sparse.csr_matrix(([-GEAR_BEARING_D / GEAR_J_LOAD], ([n], [n])), shape=(n + 1, n + 1))
    jac = _second_order(n + 1, GEAR_C * to_accel, GEAR_D * to_accel + bearing)
    return Problem("GearTrain", np.zeros(2 * n + 2), rhs, jac, casadi_rhs, stop=2.0, points=201,
                   check=2 * n + 1, check_name="load.w")


PROBLEMS = {"RCCircuit": rc_circuit, "MassSpringChain": mass_spring_chain,
            "ThermalGrid": thermal_grid, "GearTrain": gear_train}


if __name__ == "__main__":
    for name, make in PROBLEMS.items():
        problem = make(10)
        # the analytic Jacobian against central differences of rhs
        x = problem.x0 + np.linspace(0.1, 0.2, len(problem.x0))
        eye = np.eye(len(x))
        fd = np.column_stack([(problem.rhs(0.3, x + 1e-6 * e) - problem.rhs(0.3, x - 1e-6 * e)) / 2e-6
                              for e in eye])
        print(name, "jacobian error", np.abs(fd - problem.jacobian.toarray()).max())
        for run in (run_scipy, run_casadi):
            print(" ", run.__name__, run(problem))
