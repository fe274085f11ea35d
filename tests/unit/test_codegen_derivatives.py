"""codegen: the derivatives-only evaluation (`derivatives` in mdlc_model.h).

A two-section RC circuit with output-only variables (the resistors' loss
powers, the heat port quantities, and y from y^3 + y = C2.v, a Newton block
nobody reads): the derivative blocks exclude them, `derivatives` gives the
same dx as `evaluate` (both checked against the circuit's analytic
derivatives) without touching the output-only entries of v, and a simulation
through the runtime (whose integrators call `derivatives`) still writes
every output consistent with its row's states. A relation on an otherwise
output-only variable puts it in the derivative set (the event search checks
the zero crossings after `derivatives`), and its event is found on time.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mdlc.build import build_executable
from mdlc.codegen import casadi_backend as cb
from mdlc.codegen import generate
from mdlc.ir.expr import to_text
from mdlc.resultfile import read_csv

from helpers import compiled

ROOT = Path(__file__).resolve().parents[2]
INCLUDE = ROOT / "runtime" / "include"
NEWTON_C = ROOT / "runtime" / "src" / "newton.c"
GCC = shutil.which("gcc")

pytestmark = pytest.mark.skipif(GCC is None, reason="gcc not found")

V, R1, C1, R2, C2 = 2.0, 10.0, 0.01, 5.0, 0.02

MODEL = f"""
model Split
  Electrical.ConstantVoltage source(V = {V});
  Electrical.Resistor R1(R = {R1});
  Electrical.Capacitor C1(C = {C1}, v(start = 0.5, fixed = true));
  Electrical.Resistor R2(R = {R2});
  Electrical.Capacitor C2(C = {C2}, v(start = 0, fixed = true));
  Electrical.Ground ground;
  Real y(start = 1) "read by nobody: a Newton block for an output";
equation
  connect(source.p, R1.p);
  connect(R1.n, C1.p);
  connect(R1.n, R2.p);
  connect(R2.n, C2.p);
  connect(C1.n, ground.p);
  connect(C2.n, ground.p);
  connect(source.n, ground.p);
  y^3 + y = C2.v;
  annotation(experiment(StopTime = 1, Interval = 0.01));
end Split;
"""

OUTPUT_ONLY = {"R1.LossPower", "R2.LossPower", "R1.Q_heatPort", "R2.Q_heatPort", "y"}

HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include "mdlc_model.h"

void mdlc_report(int status, const char *fmt, ...) { (void)status; (void)fmt; }
const char *mdlc_last_message(void) { return ""; }

#define SENTINEL 12345.0

/* usage: main X0 X1 [K...]: evaluate and derivatives at (t = 0.3, x); before
   derivatives every v entry but the K (the variables of parameters alone, which
   initialize computes once) is overwritten */
int main(int argc, char **argv)
{
    const mdlc_model *m = &mdlc_generated_model;
    int ns = m->n_states, nw = m->n_work > m->n_vars ? m->n_work : m->n_vars, k;
    double *p = calloc((size_t)m->n_params + 1, sizeof(double));
    double *x = calloc((size_t)ns + 1, sizeof(double));
    double *v = calloc((size_t)nw + 1, sizeof(double));
    double *dx = calloc((size_t)ns + 1, sizeof(double));
    if (argc < 1 + ns || m->derivatives == NULL) {
        printf("derivatives %d\n", m->derivatives != NULL);
        return 1;
    }
    for (k = 0; k < m->n_params; k++) p[k] = m->params[k].default_value;
    m->bind_parameters(p);
    m->initialize(0.0, p, x, v);
    for (k = 0; k < ns; k++) x[k] = atof(argv[1 + k]);
    printf("evaluate %d\n", m->evaluate(0.3, x, p, v, dx));
    for (k = 0; k < ns; k++) printf("dx_eval %d %.17g\n", k, dx[k]);
    {
        double *kept = calloc((size_t)nw + 1, sizeof(double));
        for (k = 0; k < m->n_vars; k++) kept[k] = v[k];
        for (k = 0; k < m->n_vars; k++) v[k] = SENTINEL;
        for (k = 1 + ns; k < argc; k++) v[atoi(argv[k])] = kept[atoi(argv[k])];
        free(kept);
    }
    printf("derivatives %d\n", m->derivatives(0.3, x, p, v, dx));
    for (k = 0; k < ns; k++) printf("dx_der %d %.17g\n", k, dx[k]);
    for (k = 0; k < m->n_vars; k++)
        if (v[k] == SENTINEL) printf("untouched %s\n", m->vars[k].name);
    free(p); free(x); free(v); free(dx);
    return 0;
}
"""


@pytest.fixture(scope="module")
def causal():
    return compiled(MODEL, "Split").causal


def analytic_dx(v1: float, v2: float) -> list[float]:
    i1, i2 = (V - v1) / R1, (v1 - v2) / R2
    return [(i1 - i2) / C1, i2 / C2]


def test_the_derivative_blocks_exclude_the_output_only_ones(causal):
    the_plan = cb.plan(causal)
    n = the_plan.n_derivative_steps
    assert n is not None and 0 < n < len(the_plan.ode_steps)

    def unknowns(steps):
        out = set()
        for step in steps:
            blocks = [b for _, b, _ in step.blocks] if isinstance(step, cb.ExplicitStep) \
                else [step.block]
            out |= {to_text(u) for b in blocks for u in b.unknowns}
        return out
    derivative, output = unknowns(the_plan.ode_steps[:n]), unknowns(the_plan.ode_steps[n:])
    constant = unknowns(the_plan.param_steps)  # of parameters alone: once, at initialization
    assert OUTPUT_ONLY - constant <= output and not OUTPUT_ONLY & derivative
    assert {"der(C1.v)", "der(C2.v)"} <= derivative
    # R1.i has one reader (C1.i): inlined there, and computed again with the outputs
    assert "R1.i" in output and "R1.i" not in derivative
    assert {"R1.R_actual", "source.v", "C1.n.v"} <= constant
    assert not derivative & output and not constant & (derivative | output)
    # every block is in one of the three groups
    assert derivative | output | constant == \
        {to_text(u) for b in causal.blocks for u in b.unknowns}
    # the Newton block for y is output-only: the analytic Jacobian exists all the same
    assert any(isinstance(s, cb.LoopStep) for s in the_plan.ode_steps[n:])
    assert not any(isinstance(s, cb.LoopStep) for s in the_plan.ode_steps[:n])
    assert the_plan.jacobian is not None


def test_derivatives_and_evaluate_give_the_same_dx(causal, tmp_path):
    files = generate(causal)
    (tmp_path / "model.c").write_text(files["model.c"], encoding="utf-8")
    (tmp_path / "main.c").write_text(HARNESS)
    subprocess.run([GCC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1",
                    "-I", str(INCLUDE), "model.c", "main.c", str(NEWTON_C),
                    "-lm", "-o", "harness"], cwd=tmp_path, check=True, capture_output=True,
                   text=True)
    names = [s.name for s in causal.states]
    column = {to_text(var): k for k, (var, _) in enumerate(causal.outputs)}
    kept = [str(column[to_text(u)]) for step in cb.plan(causal).param_steps
            for _, b, _ in step.blocks for u in b.unknowns]
    assert kept  # R1.R_actual, source.v, ...
    for x in ([0.5, 0.0], [1.7, -0.4], [-3.0, 2.5]):
        out = subprocess.run([str(tmp_path / "harness"), *map(repr, x), *kept],
                             capture_output=True, text=True, check=True).stdout.splitlines()
        assert "evaluate 0" in out and "derivatives 0" in out
        dx_eval = [float(line.split()[2]) for line in out if line.startswith("dx_eval")]
        dx_der = [float(line.split()[2]) for line in out if line.startswith("dx_der")]
        assert dx_der == dx_eval  # the same kernels: bit for bit
        by_state = dict(zip(names, dx_der))
        truth = analytic_dx(*(x[names.index(n)] for n in ("C1.v", "C2.v")))
        assert by_state["C1.v"] == pytest.approx(truth[0], rel=1e-12)
        assert by_state["C2.v"] == pytest.approx(truth[1], rel=1e-12)
        untouched = {line.split(" ", 1)[1] for line in out if line.startswith("untouched")}
        assert OUTPUT_ONLY <= untouched
        assert not untouched & {"der(C1.v)", "der(C2.v)", "C2.i", "C1.v", "C2.v"}
        assert "R1.i" in untouched  # inlined into C1.i: only `evaluate` stores it


def test_a_simulation_still_writes_every_output_consistent(tmp_path):
    c = compiled(MODEL, "Split", until="codegen")
    exe = build_executable(c.sources, tmp_path / "split", cache=False)
    for solver in ("dopri5", "bdf"):
        csv = tmp_path / f"{solver}.csv"
        subprocess.run([str(exe), "--solver", solver, "--quiet", "--output", str(csv)],
                       check=True, capture_output=True, text=True)
        r = read_csv(csv)
        v1, v2, y = np.asarray(r["C1.v"]), np.asarray(r["C2.v"]), np.asarray(r["y"])
        assert len(v1) == 101
        i1, i2 = (V - v1) / R1, (v1 - v2) / R2
        np.testing.assert_allclose(r["R1.LossPower"], R1 * i1 ** 2, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(r["R2.LossPower"], R2 * i2 ** 2, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(y ** 3 + y, v2, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(r["der(C1.v)"], (i1 - i2) / C1, rtol=1e-9, atol=1e-12)


WATCHED = f"""
model Watched
  Electrical.ConstantVoltage source(V = {V});
  Electrical.Resistor R1(R = {R1});
  Electrical.Capacitor C1(C = {C1}, v(start = 0, fixed = true));
  Electrical.Ground ground;
  Real t_low(start = -1, fixed = true) "when the loss power fell below 0.1 W";
equation
  connect(source.p, R1.p);
  connect(R1.n, C1.p);
  connect(C1.n, ground.p);
  connect(source.n, ground.p);
  der(t_low) = 0;
  when R1.LossPower < 0.1 then
    reinit(t_low, time);
  end when;
  annotation(experiment(StopTime = 0.5, Interval = 0.05));
end Watched;
"""


def test_a_zero_crossing_on_an_output_puts_it_in_the_derivative_set(tmp_path):
    # the event search evaluates only the derivative blocks at each accepted step,
    # so the relation's operand R1.LossPower must be among them
    c = compiled(WATCHED, "Watched", until="codegen")
    the_plan = cb.plan(c.causal)
    n = the_plan.n_derivative_steps
    derivative = {to_text(u) for step in the_plan.ode_steps[:n]
                  for b in ([b for _, b, _ in step.blocks] if isinstance(step, cb.ExplicitStep)
                            else [step.block]) for u in b.unknowns}
    assert "R1.LossPower" in derivative and n < len(the_plan.ode_steps)
    exe = build_executable(c.sources, tmp_path / "watched", cache=False)
    csv = tmp_path / "w.csv"
    subprocess.run([str(exe), "--quiet", "--output", str(csv)], check=True,
                   capture_output=True, text=True)
    r = read_csv(csv)
    # v1 = V (1 - exp(-t/RC)); P = (V - v1)^2 / R = V^2 exp(-2t/RC) / R = 0.1 at t*
    t_star = -R1 * C1 / 2 * np.log(0.1 * R1 / V ** 2)
    assert r["t_low"][-1] == pytest.approx(t_star, abs=1e-6)
    np.testing.assert_allclose(r["R1.LossPower"], (V - np.asarray(r["C1.v"])) ** 2 / R1,
                               rtol=1e-9, atol=1e-12)
