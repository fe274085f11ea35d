"""Compile and simulate one Modelica file with one peer compiler; runs inside
that peer's own virtualenv (see bench/peers.py) and prints one JSON line:
{"compile_s": ..., "simulate_s": ..., "check": value of a probe variable at the end}.

usage: run_peer.py rumoca|pymoca|modelica FILE.mo MODEL STOP POINTS PROBE
"""
from __future__ import annotations

import json
import sys
import time


def run_rumoca(path, model, stop, points, probe):
    import rumoca
    t0 = time.perf_counter()
    m = rumoca.Session().load(path, model=model)
    m.structure()  # the whole translation, not only the parse
    t1 = time.perf_counter()
    r = m.simulate(t=(0.0, stop), dt=stop / (points - 1))
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1, float(r[probe][-1])


def run_pymoca(path, model, stop, points, probe):
    import os

    import casadi as ca
    import numpy as np
    from pymoca.backends.casadi.api import transfer_model
    t0 = time.perf_counter()
    m = transfer_model(os.path.dirname(path), model, {"replace_constant_values": True,
                       "replace_parameter_values": True, "detect_aliases": True,
                       "cache": False})
    # semi-explicit DAE for IDAS: x' = z_der, residual(t, x, z_der, z_alg) = 0
    x = ca.vertcat(*[s.symbol for s in m.states])
    dx = ca.vertcat(*[s.symbol for s in m.der_states])
    z = ca.vertcat(*[s.symbol for s in m.alg_states])
    res = m.dae_residual_function
    p_const = ca.vertcat(*[c.value for c in m.constants]) if m.constants else ca.DM()
    p_par = ca.vertcat(*[float(p.value) for p in m.parameters]) if m.parameters else ca.DM()
    t = ca.MX.sym("t")
    xs, dxs, zs = (ca.MX.sym(n, v.numel()) for n, v in (("x", x), ("dx", dx), ("z", z)))
    alg = res(t, xs, dxs, zs, ca.MX(), p_const, p_par)
    x0 = np.array([float(s.start) for s in m.states])
    grid = np.linspace(0.0, stop, points)
    F = ca.integrator("F", "idas", {"t": t, "x": xs, "z": ca.vertcat(dxs, zs), "ode": dxs,
                                     "alg": alg}, 0.0, grid[1:],
                      {"abstol": 1e-6, "reltol": 1e-6, "calc_ic": True})
    t1 = time.perf_counter()
    out = F(x0=x0, z0=np.zeros(dxs.numel() + zs.numel()))
    t2 = time.perf_counter()
    names = [s.symbol.name() for s in m.states]
    return t1 - t0, t2 - t1, float(np.array(out["xf"])[names.index(probe), -1])


def run_modelica(path, model, stop, points, probe):
    import numpy as np
    from modelica.lang import parse
    from modelica.sim import causalize, flatten, simulate
    t0 = time.perf_counter()
    with open(path, encoding="utf-8") as fh:
        program = parse(fh.read())
    system = causalize(flatten(program, model))
    t1 = time.perf_counter()
    r = simulate(system, stop=stop, points=points)
    t2 = time.perf_counter()
    try:
        value = float(np.asarray(r[probe])[-1])
    except Exception:  # noqa: BLE001 - the probe is only a sanity check
        value = float("nan")
    return t1 - t0, t2 - t1, value


def main() -> None:
    peer, path, model, stop, points, probe = sys.argv[1:7]
    fn = {"rumoca": run_rumoca, "pymoca": run_pymoca, "modelica": run_modelica}[peer]
    compile_s, simulate_s, check = fn(path, model, float(stop), int(points), probe)
    print(json.dumps({"compile_s": compile_s, "simulate_s": simulate_s, "check": check}))


if __name__ == "__main__":
    # the peers' recursive tree walkers overflow Python's default limits on
    # thousands of sections: give them a deep stack rather than fail them
    import threading
    sys.setrecursionlimit(1_000_000)
    threading.stack_size(1 << 30)
    worker = threading.Thread(target=main)
    worker.start()
    worker.join()
