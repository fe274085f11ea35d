"""codegen: hand-built CausalModels -> model.c, compiled with gcc and run.

Each test links model.c with a small test main (below) that binds the
parameters, initializes, evaluates at given states and prints every value;
the numbers are checked against values computed here in Python.
"""
from __future__ import annotations

import json
import math
import re
import resource
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from mdlc.codegen import generate
from mdlc.codegen import casadi_backend
from mdlc.codegen.cnames import Identifiers, c_comment, c_string
from mdlc.ir.causal import Block, CausalModel, State
from mdlc.ir.equations import Equation
from mdlc.ir.expr import BinOp, Call, Compare, If, Neg, Num, TIME, Var
from mdlc.ir.flat import Experiment, FlatVariable
from mdlc.ir.source import Span

ROOT = Path(__file__).resolve().parents[2]
INCLUDE = ROOT / "runtime" / "include"
NEWTON_C = ROOT / "runtime" / "src" / "newton.c"
GCC = shutil.which("gcc")
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

pytestmark = pytest.mark.skipif(GCC is None, reason="gcc not found")

TEST_MAIN = r"""
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "mdlc_model.h"

static char last[1024];

void mdlc_report(int status, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(last, sizeof last, fmt, ap);
    va_end(ap);
    printf("report %d %s\n", status, last);
}

const char *mdlc_last_message(void) { return last; }

static void put(const char *key, int n, const double *a)
{
    int k;
    for (k = 0; k < n; k++) printf("%s %d %.17g\n", key, k, a[k]);
}

/* usage: main [p K=VALUE]... [eval T X0 X1 ...]... */
int main(int argc, char **argv)
{
    const mdlc_model *m = &mdlc_generated_model;
    int ns = m->n_states, nv = m->n_vars, np = m->n_params, k, a = 1, status;
    int nw = m->n_work > nv ? m->n_work : nv; /* v: the variables, then event memory, hidden */
    double *p = calloc((size_t)np + 1, sizeof(double));
    double *x = calloc((size_t)ns + 1, sizeof(double));
    double *v = calloc((size_t)nw + 1, sizeof(double));
    double *dx = calloc((size_t)ns + 1, sizeof(double));
    double *J = calloc((size_t)(ns * ns) + 1, sizeof(double));
    double *v_init = calloc((size_t)nw + 1, sizeof(double));
    printf("model %s\nguid %s\ncounts %d %d %d\njacobian %d\n", m->name, m->guid, ns, nv, np,
           m->jacobian != NULL);
    for (k = 0; k < nv; k++) printf("var %d [%s] [%s] [%s]\n", k, m->vars[k].name,
                                    m->vars[k].unit, m->vars[k].description);
    for (k = 0; k < np; k++) printf("param %d [%s] %d [%s]\n", k, m->params[k].name,
                                    m->params[k].kind, m->params[k].binding);
    for (k = 0; k < ns; k++) printf("state %d %d %d\n", k, m->state_var_index[k],
                                    m->der_var_index[k]);
    printf("experiment %.17g %.17g %.17g %.17g\n", m->start_time, m->stop_time, m->interval,
           m->tolerance);
    for (k = 0; k < np; k++) p[k] = m->params[k].default_value;
    while (a + 1 < argc && strcmp(argv[a], "p") == 0) {
        int idx = atoi(argv[a + 1]);
        p[idx] = atof(strchr(argv[a + 1], '=') + 1);
        a += 2;
    }
    printf("bind %d\n", m->bind_parameters(p));
    put("p", np, p);
    status = m->initialize(m->start_time, p, x, v);
    printf("init %d\n", status);
    put("x0", ns, x);
    put("v0", nv, v);
    memcpy(v_init, v, (size_t)nw * sizeof(double));
    while (a < argc && strcmp(argv[a], "eval") == 0) {
        double t = atof(argv[a + 1]);
        a += 2;
        for (k = 0; k < ns; k++) x[k] = atof(argv[a++]);
        status = m->evaluate(t, x, p, v, dx);
        printf("eval %d\n", status);
        put("v", nv, v);
        put("dx", ns, dx);
        if (m->jacobian != NULL) {
            printf("jac %d\n", m->jacobian(t, x, p, v, J));
            put("J", ns * ns, J);
        }
        if (m->jacobian_sparse != NULL && m->jac_nnz > 0) { /* scattered to dense as "Js" */
            double *nz = calloc((size_t)m->jac_nnz, sizeof(double));
            int j, q;
            /* from v as initialized (stale but for what it computes itself) */
            memcpy(v, v_init, (size_t)nw * sizeof(double));
            printf("jacs %d\n", m->jacobian_sparse(t, x, p, v, nz));
            for (k = 0; k < ns * ns; k++) J[k] = 0.0;
            for (j = 0; j < ns; j++)
                for (q = m->jac_colptr[j]; q < m->jac_colptr[j + 1]; q++)
                    J[m->jac_rowind[q] * ns + j] = nz[q];
            put("Js", ns * ns, J);
            free(nz);
        }
    }
    free(p); free(x); free(v); free(dx); free(J); free(v_init);
    return 0;
}
"""


# ---------------------------------------------------------------- helpers

SPAN = Span("/home/someone/models/rc.mdl", 12, 3)


def span(line: int) -> Span:
    return Span("/home/someone/models/rc.mdl", line, 3)


def cont(name: str, unit: str = "", description: str = "", start=None) -> FlatVariable:
    return FlatVariable(name, "continuous", "local", "Real", SPAN, unit=unit,
                        description=description, start=start)


def param(name: str, value: float, binding=None, variability: str = "parameter",
          structural: bool = False, unit: str = "") -> FlatVariable:
    return FlatVariable(name, variability, "local", "Real", SPAN, unit=unit,
                        binding=binding if binding is not None else Num(value), value=value,
                        structural=structural)


def eq(lhs, rhs, line: int = 12) -> Equation:
    return Equation(lhs, rhs, "user", "", span(line))


def explicit(unknown: Var, lhs, rhs, solution, line: int = 12) -> Block:
    return Block((unknown,), (eq(lhs, rhs, line),), solution=solution)


def mul(a, b):
    return BinOp("*", a, b)


def div(a, b):
    return BinOp("/", a, b)


def sub(a, b):
    return BinOp("-", a, b)


def add(a, b):
    return BinOp("+", a, b)


class Run:
    """Parsed output of the test main."""

    def __init__(self, text: str):
        self.text = text
        self.lines = text.splitlines()
        self.values: dict[str, list[list[float]]] = {}
        self.status: dict[str, list[int]] = {}
        self.vars: list[tuple[str, str, str]] = []
        self.params: list[tuple[str, int, str]] = []
        self.reports: list[str] = []
        for line in self.lines:
            key, _, rest = line.partition(" ")
            if key in ("p", "x0", "v0", "v", "dx", "J", "Js"):
                k, val = rest.split()
                series = self.values.setdefault(key, [])
                if int(k) == 0 or not series:
                    series.append([])
                series[-1].append(float(val))
            elif key in ("bind", "init", "eval", "jac", "jacs"):
                self.status.setdefault(key, []).append(int(rest))
            elif key == "var":
                m = re.match(r"\d+ \[(.*)\] \[(.*)\] \[(.*)\]$", rest)
                if m:  # (a description with a newline spans lines: see text)
                    self.vars.append(m.groups())  # type: ignore[arg-type]
            elif key == "param":
                m = re.match(r"\d+ \[(.*)\] (\d+) \[(.*)\]$", rest)
                if m:
                    self.params.append((m.group(1), int(m.group(2)), m.group(3)))
            elif key == "report":
                self.reports.append(rest)


def build(model: CausalModel, tmp_path: Path, sanitize: bool = False,
          newton: bool = False) -> tuple[Path, dict[str, str]]:
    files = generate(model)
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    (tmp_path / "main.c").write_text(TEST_MAIN)
    # the model alone, exactly as the driver will compile it
    subprocess.run([GCC, *CFLAGS, "-O1", "-c", "model.c", "-I", str(INCLUDE), "-o", "model.o"],
                   cwd=tmp_path, check=True, capture_output=True, text=True)
    sources = ["model.c", "main.c"]
    if newton:
        sources.append(str(NEWTON_C))
    flags = ["-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"] if sanitize else []
    cmd = [GCC, "-std=c99", "-O1", *flags, *sources, "-I", str(INCLUDE), "-lm", "-o", "sim"]
    subprocess.run(cmd, cwd=tmp_path, check=True, capture_output=True, text=True)
    return tmp_path / "sim", files


def run(exe: Path, *args: str) -> Run:
    out = subprocess.run([str(exe), *args], check=True, capture_output=True, text=True,
                         timeout=60)
    return Run(out.stdout)


def need_newton() -> None:
    if not NEWTON_C.exists():
        pytest.skip("runtime/src/newton.c (mdlc_newton_solve) is not written yet")


def close(a: float, b: float, rtol: float = 1e-12, atol: float = 1e-14) -> bool:
    return a == b or abs(a - b) <= atol + rtol * abs(b)


# ---------------------------------------------------------------- models

def rc_model() -> CausalModel:
    """V - R - C: R.v = V - C.v; R.v = R.R*R.i; C.C*der(C.v) = R.i; tau = R.R*C.C."""
    cv, dcv, rv, ri = Var("C.v"), Var("C.v", 1), Var("R.v"), Var("R.i")
    R, C, V, tau, v0 = Var("R.R"), Var("C.C"), Var("V"), Var("tau"), Var("v0")
    params = [param("R.R", 1000.0, unit="Ohm"), param("C.C", 1e-3, unit="F"),
              param("V", 10.0), param("v0", 2.0),
              param("tau", 1.0, binding=mul(R, C))]
    outputs = [(cv, cont("C.v", "V", "capacitor voltage")), (dcv, cont("C.v", "V")),
               (rv, cont("R.v", "V")), (ri, cont("R.i", "A", "current"))]
    blocks = [
        explicit(rv, rv, sub(V, cv), sub(V, cv), 10),
        explicit(ri, rv, mul(R, ri), div(rv, R), 11),
        explicit(dcv, mul(C, dcv), ri, div(ri, C), 12),
    ]
    return CausalModel("RC", [State("C.v", v0, True)], outputs, params, blocks,
                       experiment=Experiment(0.0, 5.0, None, 1e-6),
                       source_files=["/home/someone/models/rc.mdl"])


def loop_model() -> CausalModel:
    """Two unknowns in a nonlinear loop, one state:

        a + b^3 = x          (line 20)
        a - exp(-b) = k      (line 21)
        der(x) = -a * b
    """
    x, dx, a, b, k = Var("x"), Var("x", 1), Var("a"), Var("b"), Var("k")
    params = [param("k", 0.5)]
    outputs = [(x, cont("x")), (dx, cont("x")), (a, cont("a", start=Num(1.0))),
               (b, cont("b", start=Num(0.5)))]
    loop = Block((a, b), (eq(add(a, BinOp("^", b, Num(3.0))), x, 20),
                          eq(sub(a, Call("exp", (Neg(b),))), k, 21)))
    blocks = [loop, explicit(dx, dx, Neg(mul(a, b)), Neg(mul(a, b)), 22)]
    return CausalModel("Loop", [State("x", Num(3.0), True)], outputs, params, blocks,
                       source_files=["loop.mdl"])


def solve_loop(x: float, k: float) -> tuple[float, float]:
    """a = k + exp(-b), g(b) = k + exp(-b) + b^3 - x = 0: bisection on b in [0, 5]
    (g(0) = k + 1 - x < 0 for the x used, g(5) > 0, one root: g is convex there)."""
    lo, hi = 0.0, 5.0
    g = lambda b: k + math.exp(-b) + b ** 3 - x  # noqa: E731
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(lo) * g(mid) <= 0:
            hi = mid
        else:
            lo = mid
    b = 0.5 * (lo + hi)
    return k + math.exp(-b), b


# ---------------------------------------------------------------- tests

def test_rc_values(tmp_path):
    exe, files = build(rc_model(), tmp_path)
    out = run(exe, "eval", "0.5", "4.0")
    assert out.status["bind"] == [0] and out.status["init"] == [0] and out.status["eval"] == [0]
    p = out.values["p"][0]
    assert p == [1000.0, 1e-3, 10.0, 2.0, 1.0]
    # initialize: C.v = v0 = 2, then every variable consistent
    assert out.values["x0"][0] == [2.0]
    v0 = out.values["v0"][0]
    assert v0[0] == 2.0 and v0[2] == 8.0 and close(v0[3], 8e-3) and close(v0[1], 8.0)
    v = out.values["v"][0]
    assert v[0] == 4.0 and v[2] == 6.0 and close(v[3], 6e-3) and close(v[1], 6.0)
    assert close(out.values["dx"][0][0], 6.0)
    # the state Jacobian: d(der(C.v))/dC.v = -1/(R*C)
    assert out.status["jac"] == [0]
    assert close(out.values["J"][0][0], -1.0)


def test_rc_tables(tmp_path):
    exe, files = build(rc_model(), tmp_path)
    out = run(exe)
    assert out.vars == [("C.v", "V", "capacitor voltage"), ("der(C.v)", "V/s", ""),
                        ("R.v", "V", ""), ("R.i", "A", "current")]
    assert [(n, k) for n, k, _ in out.params] == [
        ("R.R", 0), ("C.C", 0), ("V", 0), ("v0", 0), ("tau", 1)]
    assert out.params[4][2] == "R.R * C.C"
    assert "state 0 0 1" in out.lines
    assert "experiment 0 5 0.01 9.9999999999999995e-07" in out.lines
    assert "counts 1 4 5" in out.lines and "jacobian 1" in out.lines
    info = json.loads(files.info())
    assert [v["name"] for v in info["vars"]] == ["C.v", "der(C.v)", "R.v", "R.i"]
    assert info["params"][4]["kind"] == "MDLC_PARAM_COMPUTED"
    assert info["states"] == [{"name": "C.v", "var_index": 0, "der_var_index": 1}]
    assert re.fullmatch(r"guid \{[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}",
                        next(line for line in out.lines if line.startswith("guid ")))


def test_rc_computed_parameter_follows_override(tmp_path):
    exe, _ = build(rc_model(), tmp_path)
    out = run(exe, "p", "0=2000", "eval", "0", "4.0")
    assert out.values["p"][0][4] == 2.0  # tau = R.R * C.C recomputed
    assert close(out.values["dx"][0][0], 6.0 / 2.0)
    assert close(out.values["J"][0][0], -0.5)


def test_rc_comments_and_no_paths(tmp_path):
    files = generate(rc_model())
    c = files["model.c"]
    assert c.startswith("/* generated by mdlc — do not edit */\n")
    assert "/* block 2/3: R.i from R.v = R.R * R.i (rc.mdl:11) */" in c
    assert "/home/someone" not in c and "/home/someone" not in files.info()
    assert str(ROOT) not in c
    assert '#include "mdlc_model.h"' in c and "#include <math.h>" in c


def test_rc_sanitizers(tmp_path):
    exe, _ = build(rc_model(), tmp_path, sanitize=True)
    out = run(exe, "eval", "0.5", "4.0")
    assert out.status["eval"] == [0] and close(out.values["dx"][0][0], 6.0)


def test_generate_is_deterministic():
    first, second = generate(rc_model()), generate(rc_model())
    assert first == second and first.info() == second.info()


def test_model_info_is_made_only_when_asked_for():
    files = generate(rc_model())
    assert "model_info.json" not in files  # not compiled, hashed or written by a build
    info = json.loads(files.info())
    assert [r["name"] for r in info["vars"]][:1] and info["n_states"] == 1


def test_loop_block(tmp_path):
    need_newton()
    exe, files = build(loop_model(), tmp_path, newton=True)
    assert "mdlc_newton_solve" in files["model.c"]
    out = run(exe, "eval", "0", "3.0", "eval", "0", "5.0")
    assert out.status["init"] == [0] and out.status["eval"] == [0, 0]
    assert "jacobian 0" in out.lines  # a Newton block: no analytic state Jacobian
    for series, x in zip(out.values["v"], (3.0, 5.0)):
        a, b = solve_loop(x, 0.5)
        assert close(series[2], a, 1e-9) and close(series[3], b, 1e-9)
        assert close(series[1], -a * b, 1e-9)
    a, b = solve_loop(3.0, 0.5)
    assert close(out.values["v0"][0][2], a, 1e-9)


def test_loop_block_sanitizers(tmp_path):
    need_newton()
    exe, _ = build(loop_model(), tmp_path, sanitize=True, newton=True)
    out = run(exe, "eval", "0", "4.0")
    a, b = solve_loop(4.0, 0.5)
    assert out.status["eval"] == [0] and close(out.values["v"][0][2], a, 1e-9)


def test_loop_failure_reports_and_discards(tmp_path):
    need_newton()
    # a^2 + b^2 = x has no real solution for x < 0 (with a = b)
    x, dx, a, b = Var("x"), Var("x", 1), Var("a"), Var("b")
    outputs = [(x, cont("x")), (dx, cont("x")), (a, cont("a", start=Num(1.0))),
               (b, cont("b", start=Num(1.0)))]
    loop = Block((a, b), (eq(add(mul(a, a), mul(b, b)), x, 30), eq(a, b, 31)))
    model = CausalModel("Bad", [State("x", Num(1.0), True)], outputs, [],
                        [loop, explicit(dx, dx, Num(0.0), Num(0.0), 32)],
                        source_files=["bad.mdl"])
    exe, _ = build(model, tmp_path, newton=True)
    out = run(exe, "eval", "0.25", "-1.0")
    assert out.status["init"] == [0]
    assert out.status["eval"] == [2]  # MDLC_DISCARD
    assert any(r.startswith("2 algebraic loop {a, b} (rc.mdl:30) did not converge at t = 0.25: "
                            "max |residual| = ") for r in out.reports)
    # v keeps the last good values (the warm start for the retry)
    assert close(out.values["v"][0][2], math.sqrt(0.5), 1e-9)


def test_linear_block_solved_symbolically(tmp_path):
    # 2x2 linear loop: a + b = x, a - 2 b = k  ->  b = (x - k)/3, a = x - b
    x, dx, a, b, k = Var("x"), Var("x", 1), Var("a"), Var("b"), Var("k")
    outputs = [(x, cont("x")), (dx, cont("x")), (a, cont("a")), (b, cont("b"))]
    loop = Block((a, b), (eq(add(a, b), x, 40), eq(sub(a, mul(Num(2.0), b)), k, 41)),
                 linear=True)
    model = CausalModel("Lin", [State("x", Num(1.0), True)], outputs, [param("k", 0.5)],
                        [loop, explicit(dx, dx, Neg(mul(a, b)), Neg(mul(a, b)), 42)])
    exe, files = build(model, tmp_path)
    assert "mdlc_newton_solve" not in files["model.c"]
    assert "(linear, solved symbolically)" in files["model.c"]
    out = run(exe, "eval", "0", "2.0")
    bb = (2.0 - 0.5) / 3
    aa = 2.0 - bb
    v = out.values["v"][0]
    assert close(v[2], aa) and close(v[3], bb) and close(out.values["dx"][0][0], -aa * bb)
    # d/dx (-a b) = -(da/dx b + a db/dx) with da/dx = 2/3, db/dx = 1/3
    assert close(out.values["J"][0][0], -(2 / 3 * bb + aa / 3))


def initial_model() -> CausalModel:
    """der(x) = -x + u, u = k*time; initial equation der(x) = 0 (steady state), x free.

    Initial blocks: u := k*time, then x from 0 = -x + u (so x = u), then der(x) := -x + u.
    """
    x, dx, u, k = Var("x"), Var("x", 1), Var("u"), Var("k")
    outputs = [(x, cont("x")), (dx, cont("x")), (u, cont("u"))]
    ode = [explicit(u, u, mul(k, TIME), mul(k, TIME), 50),
           explicit(dx, dx, add(Neg(x), u), add(Neg(x), u), 51)]
    init = [explicit(u, u, mul(k, TIME), mul(k, TIME), 50),
            Block((x,), (eq(Num(0.0), add(Neg(x), u), 52),), solution=u),
            explicit(dx, dx, add(Neg(x), u), add(Neg(x), u), 51)]
    return CausalModel("Init", [State("x", Num(7.0), False)], outputs, [param("k", 3.0)], ode,
                       initial_blocks=init, initial_unknown_states=["x"],
                       experiment=Experiment(2.0, 4.0, 0.5, 1e-8))


def test_initial_blocks(tmp_path):
    exe, files = build(initial_model(), tmp_path)
    out = run(exe)
    # start time 2: u = 6, x = u (not its start value 7), der(x) = 0
    assert out.status["init"] == [0]
    assert out.values["x0"][0] == [6.0]
    assert out.values["v0"][0] == [6.0, 0.0, 6.0]
    assert "initial block 2/3: x from 0 = -x + u" in files["model.c"]


def test_initial_newton_block(tmp_path):
    need_newton()
    # initial equation x^3 + x = 10 (x = 2), solved by Newton from the start value
    x, dx = Var("x"), Var("x", 1)
    outputs = [(x, cont("x")), (dx, cont("x"))]
    ode = [explicit(dx, dx, Neg(x), Neg(x), 60)]
    init = [Block((x,), (eq(add(BinOp("^", x, Num(3.0)), x), Num(10.0), 61),)),
            explicit(dx, dx, Neg(x), Neg(x), 60)]
    model = CausalModel("InitNewton", [State("x", Num(1.0), False)], outputs, [], ode,
                        initial_blocks=init)
    exe, _ = build(model, tmp_path, newton=True)
    out = run(exe)
    assert out.status["init"] == [0]
    assert close(out.values["x0"][0][0], 2.0, 1e-10)
    assert close(out.values["v0"][0][1], -2.0, 1e-10)


def test_escaping_round_trip(tmp_path):
    nasty = 'ends */ here, "quoted", back\\slash\nnew line ??/ trigraph /* open — é'
    model = rc_model()
    var, fv = model.outputs[3]
    fv.description = nasty
    fv.unit = "A*/s"
    model.parameters[0].description = nasty
    exe, files = build(model, tmp_path)
    out = run(exe)
    # the main prints descriptions between [ ]; the newline splits the line
    text = out.text
    assert f"var 3 [R.i] [A*/s] [{nasty}]" in text
    c = files["model.c"]
    for line in c.splitlines():
        if "/*" in line and line != "/*":
            # a comment (other than the header block) opens and closes on its line, once
            assert line.count("/*") == 1 and line.count("*/") == 1, line
    assert "??/" not in c


def test_c_string_and_comment():
    assert c_string('a"b') == '"a\\"b"'
    assert c_string("a*/b") == '"a*" "/b"'
    assert c_string("??=") == '"?\\?="'
    assert c_string("\x01é") == '"\\001\\303\\251"'
    assert c_string("back\\n\n") == '"back\\\\n\\n"'
    assert c_comment("x */ y /* z ?? w\nv") == "x * / y / * z ? ? w v"
    assert "*/" not in c_comment("*/*/*/")


def test_c_identifier():
    ids = Identifiers("V_")
    assert ids.c_identifier("a.b[2].c") == "V_a_b_2_c"
    assert ids.c_identifier("a_b[2]_c") == "V_a_b_2_c_2"  # same sanitized form: suffixed
    assert ids.c_identifier("a.b[2].c") == "V_a_b_2_c"  # stable
    assert ids.c_identifier("der(x)") == "V_der_x"
    plain = Identifiers()
    assert plain.c_identifier("int") == "m_int"
    assert plain.c_identifier("2x") == "m2x"
    assert plain.c_identifier("sin") == "m_sin"
    assert plain.c_identifier("ä") == "anon"


def test_colliding_names_compile(tmp_path):
    # 'a.b' and 'a_b' sanitize alike; both must keep their own slot
    x, dx, ab1, ab2 = Var("x"), Var("x", 1), Var("a.b"), Var("a_b")
    outputs = [(x, cont("x")), (dx, cont("x")), (ab1, cont("a.b")), (ab2, cont("a_b"))]
    blocks = [explicit(ab1, ab1, mul(Num(2.0), x), mul(Num(2.0), x)),
              explicit(ab2, ab2, mul(Num(3.0), ab1), mul(Num(3.0), ab1)),
              explicit(dx, dx, sub(ab2, ab1), sub(ab2, ab1))]
    model = CausalModel("int", [State("x", Num(1.0), True)], outputs, [], blocks)
    exe, _ = build(model, tmp_path)
    out = run(exe, "eval", "0", "1.5")
    assert out.values["v"][0] == [1.5, 6.0, 3.0, 9.0]


def test_functions_and_conditionals(tmp_path):
    """Every Call, If and comparison, against Python's math at two states."""
    x, dx = Var("x"), Var("x", 1)
    y = Var("y")
    exprs = {
        "sin": Call("sin", (x,)), "cos": Call("cos", (x,)), "tan": Call("tan", (x,)),
        "asin": Call("asin", (mul(Num(0.1), x),)), "acos": Call("acos", (mul(Num(0.1), x),)),
        "atan": Call("atan", (x,)), "atan2": Call("atan2", (x, Num(-2.0))),
        "sinh": Call("sinh", (x,)), "cosh": Call("cosh", (x,)), "tanh": Call("tanh", (x,)),
        "exp": Call("exp", (x,)), "log": Call("log", (Call("abs", (x,)),)),
        "log10": Call("log10", (Call("abs", (x,)),)), "sqrt": Call("sqrt", (Call("abs", (x,)),)),
        "abs": Call("abs", (x,)), "sign": Call("sign", (x,)), "min": Call("min", (x, Num(1.0))),
        "max": Call("max", (x, Num(1.0))), "floor": Call("floor", (x,)),
        "ceil": Call("ceil", (x,)), "pow": BinOp("^", Call("abs", (x,)), Num(1.5)),
        "if": If(Compare(">", x, Num(0.0)), Call("sqrt", (x,)), mul(x, x)),
        "ifdiv": If(Compare("<>", x, Num(0.0)), div(Num(1.0), x), Num(0.0)),
        "cmp": add(Compare("<=", x, Num(1.0)), Compare("==", x, Num(-1.25))),
        "time": mul(TIME, x),
    }
    py = {
        "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": lambda v: math.asin(0.1 * v),
        "acos": lambda v: math.acos(0.1 * v), "atan": math.atan,
        "atan2": lambda v: math.atan2(v, -2.0), "sinh": math.sinh, "cosh": math.cosh,
        "tanh": math.tanh, "exp": math.exp, "log": lambda v: math.log(abs(v)) if v else -math.inf,
        "log10": lambda v: math.log10(abs(v)) if v else -math.inf, "sqrt": lambda v: math.sqrt(abs(v)), "abs": abs,
        "sign": lambda v: float((v > 0) - (v < 0)), "min": lambda v: min(v, 1.0),
        "max": lambda v: max(v, 1.0), "floor": math.floor, "ceil": math.ceil,
        "pow": lambda v: abs(v) ** 1.5, "if": lambda v: math.sqrt(v) if v > 0 else v * v,
        "ifdiv": lambda v: 1 / v if v != 0 else 0.0,
        "cmp": lambda v: float(v <= 1.0) + float(v == -1.25), "time": lambda v: 0.75 * v,
    }
    outputs = [(x, cont("x")), (dx, cont("x"))]
    blocks = []
    for name, e in exprs.items():
        var = Var(f"f.{name}")
        outputs.append((var, cont(var.name)))
        blocks.append(explicit(var, var, e, e))
    blocks.append(explicit(dx, dx, Num(0.0), Num(0.0)))
    model = CausalModel("Funcs", [State("x", Num(1.0), True)], outputs, [], blocks)
    exe, _ = build(model, tmp_path)
    points = (2.5, -1.25, 0.0)
    args = []
    for pt in points:
        args += ["eval", "0.75", repr(pt)]
    out = run(exe, *args)
    for series, pt in zip(out.values["v"], points):
        for k, name in enumerate(exprs):
            assert close(series[2 + k], py[name](pt), 1e-13), (name, pt, series[2 + k])


def test_deep_expression_and_chunks(tmp_path, monkeypatch):
    """A 3000-term sum (a deep tree, printed in segments) and a chain over 3 chunks."""
    monkeypatch.setattr(casadi_backend, "INLINE_MAX_NODES", 0)  # the chain stays 205 blocks
    x, dx = Var("x"), Var("x", 1)
    outputs = [(x, cont("x")), (dx, cont("x"))]
    deep = Num(0.0)
    for k in range(3000):
        deep = BinOp("+", deep, mul(Num(float(k % 7)), x))
    n_chain = casadi_backend.CHUNK_BLOCKS * 2 + 5
    blocks = [explicit(Var("s"), Var("s"), deep, deep)]
    outputs.append((Var("s"), cont("s")))
    prev = Var("s")
    for k in range(n_chain):
        var = Var(f"c[{k}]")
        outputs.append((var, cont(var.name)))
        e = add(mul(Num(0.5), prev), Num(1.0))
        blocks.append(explicit(var, var, e, e))
        prev = var
    blocks.append(explicit(dx, dx, Neg(prev), Neg(prev)))
    model = CausalModel("Deep", [State("x", Num(1.0), True)], outputs, [], blocks)
    exe, files = build(model, tmp_path)
    c = files["model.c"]
    assert len(re.findall(r"static void ode_chunk\d+\(", c)) == 3
    assert "static void ode_chunk0_part1(" in c  # the deep sum is split into segments
    out = run(exe, "eval", "0", "2.0")
    v = out.values["v"][0]
    s = sum(k % 7 for k in range(3000)) * 2.0
    assert close(v[2], s)
    c = s
    for k in range(n_chain):
        c = 0.5 * c + 1.0
    assert close(v[-1], c) and close(out.values["dx"][0][0], -c)
    # d c_last / dx = 0.5^n_chain * sum(k % 7); tiny but exact in the Jacobian
    assert close(out.values["J"][0][0], -(0.5 ** n_chain) * s / 2.0)


def test_no_states_no_params(tmp_path):
    y = Var("y")
    model = CausalModel("Empty", [], [(y, cont("y"))], [],
                        [explicit(y, y, Call("sin", (TIME,)), Call("sin", (TIME,)))])
    exe, _ = build(model, tmp_path)
    out = run(exe, "eval", "0.5")
    assert out.status["eval"] == [0] and close(out.values["v"][0][0], math.sin(0.5))
    assert "jacobian 0" in out.lines


def test_reading_an_uncomputed_variable_is_rejected():
    x, dx, y = Var("x"), Var("x", 1), Var("y")
    model = CausalModel("Bad", [State("x", Num(0.0), True)],
                        [(x, cont("x")), (dx, cont("x")), (y, cont("y"))], [],
                        [explicit(dx, dx, y, y), explicit(y, y, x, x)])
    with pytest.raises(Exception, match="reads y before"):
        generate(model)


def synthetic_chain(n: int, n_states: int = 10) -> CausalModel:
    """n explicit blocks: c[k] = 0.999*c[k-1] + sin(x[k % n_states]) * g, states feed back."""
    outputs = []
    states = []
    for s in range(n_states):
        outputs.append((Var(f"x[{s}]"), cont(f"x[{s}]")))
        states.append(State(f"x[{s}]", Num(float(s)), True))
    for s in range(n_states):
        outputs.append((Var(f"x[{s}]", 1), cont(f"x[{s}]")))
    g = Var("g")
    blocks = []
    prev = Num(0.0)
    for k in range(n):
        var = Var(f"chain[{k}].y")
        outputs.append((var, cont(var.name, "m", f"chain element {k}")))
        e = add(mul(Num(0.999), prev), mul(Call("sin", (Var(f"x[{k % n_states}]"),)), g))
        blocks.append(explicit(var, var, e, e, line=k + 1))
        prev = var
    for s in range(n_states):
        d = Var(f"x[{s}]", 1)
        e = sub(Var(f"chain[{n - 1 - s}].y"), Var(f"x[{s}]"))
        blocks.append(explicit(d, d, e, e))
    return CausalModel("Chain", states, outputs, [param("g", 0.01)], blocks)


def test_large_chain_generates_and_compiles_fast(tmp_path):
    """20 000 explicit blocks (10 states, so the analytic Jacobian is built too).

    Budgeted in CPU seconds (generation + gcc -O1), which a loaded machine
    does not inflate the way it does wall time.
    """
    n = 20000
    model = synthetic_chain(n)
    wall, cpu = time.perf_counter(), time.process_time()
    files = generate(model)
    t_gen, c_gen = time.perf_counter() - wall, time.process_time() - cpu
    (tmp_path / "model.c").write_text(files["model.c"])
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall = time.perf_counter()
    subprocess.run([GCC, *CFLAGS, "-O1", "-c", "model.c", "-I", str(INCLUDE)], cwd=tmp_path,
                   check=True, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    t_cc = time.perf_counter() - wall
    c_cc = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    print(f"\n{n} blocks, {len(files['model.c']) / 1e6:.1f} MB of C: generate {c_gen:.1f} s cpu "
          f"({t_gen:.1f} wall), gcc -O1 {c_cc:.1f} s cpu ({t_cc:.1f} wall)")
    assert "jacobian_kernel" in files["model.c"]
    assert c_gen + c_cc < 45


def test_empty_model(tmp_path):
    exe, _ = build(CausalModel("Nothing", [], [], [], []), tmp_path)
    out = run(exe, "eval", "0")
    assert out.status == {"bind": [0], "init": [0], "eval": [0]}
    assert "counts 0 0 0" in out.lines


def test_loop_above_stack_limit_uses_heap(tmp_path, monkeypatch):
    """A 70-unknown cyclic loop z[k] + 0.01 z[k+1]^3 = x (above the stack limit)."""
    need_newton()
    n = 70
    x, dx = Var("x"), Var("x", 1)
    zs = [Var(f"z[{k}]") for k in range(n)]
    outputs = [(x, cont("x")), (dx, cont("x"))] + [(z, cont(z.name)) for z in zs]
    eqs = tuple(eq(add(zs[k], mul(Num(0.01), BinOp("^", zs[(k + 1) % n], Num(3.0)))), x, 70)
                for k in range(n))
    blocks = [Block(tuple(zs), eqs), explicit(dx, dx, Neg(zs[0]), Neg(zs[0]), 71)]
    model = CausalModel("Big", [State("x", Num(2.0), True)], outputs, [], blocks)
    monkeypatch.setattr(casadi_backend, "TEARING", False)  # torn, it has one Newton unknown
    exe, files = build(model, tmp_path, sanitize=True, newton=True)
    assert "malloc" in files["model.c"]
    out = run(exe, "eval", "0", "3.0")
    # by symmetry every z solves z + 0.01 z^3 = 3
    lo, hi = 0.0, 3.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mid + 0.01 * mid ** 3 < 3.0 else (lo, mid)
    assert out.status["eval"] == [0]
    assert all(close(val, lo, 1e-9) for val in out.values["v"][0][2:])


def test_state_copies_follow_the_runs_of_consecutive_slots():
    # derivative_vars copies x into v, derivatives v into dx: one memcpy per run of
    # consecutive slots, an indexed loop when the slots are too scattered
    from mdlc.codegen.ctarget import MAX_COPY_RUNS, _copy_lines, _slot_runs
    slots = [7, 8, 9, 3, 4, 12]
    runs = _slot_runs(slots)
    assert runs == [(0, 7, 3), (3, 3, 2), (5, 12, 1)]
    rebuilt = [slot + i for _, slot, n in runs for i in range(n)]
    assert rebuilt == slots and [k for k, _, _ in runs] == [0, 3, 5]
    assert _copy_lines(slots, "state_var_index", True) == [
        "memcpy(v + 7, x + 0, 3 * sizeof(double));",
        "memcpy(v + 3, x + 3, 2 * sizeof(double));",
        "memcpy(v + 12, x + 5, 1 * sizeof(double));"]
    assert _copy_lines([5, 6], "der_var_index", False) == [
        "memcpy(dx + 0, v + 5, 2 * sizeof(double));"]
    scattered = list(range(0, 4 * (MAX_COPY_RUNS + 1), 4))
    assert _copy_lines(scattered, "der_var_index", False) == [
        "for (int k = 0; k < N_STATES; k++) {", "    dx[k] = v[der_var_index[k]];", "}"]


@pytest.mark.parametrize("max_runs", [8, 1])
def test_states_in_two_blocks_of_v_evaluate_right(tmp_path, monkeypatch, max_runs):
    # the slots of x, y are 0 and 2, of der(x), der(y) 3 and 5: two runs each, copied
    # by memcpy (max_runs 8) or through the index tables (max_runs 1)
    from mdlc.codegen import ctarget
    monkeypatch.setattr(ctarget, "MAX_COPY_RUNS", max_runs)
    x, y, dx, dy, b, c = Var("x"), Var("y"), Var("x", 1), Var("y", 1), Var("b"), Var("c")
    outputs = [(x, cont("x")), (b, cont("b")), (y, cont("y")), (dx, cont("x")),
               (c, cont("c")), (dy, cont("y"))]
    blocks = [explicit(b, b, mul(Num(2.0), x), mul(Num(2.0), x)),
              explicit(dx, dx, sub(y, b), sub(y, b)),
              explicit(c, c, mul(Num(3.0), y), mul(Num(3.0), y)),
              explicit(dy, dy, sub(b, c), sub(b, c))]
    model = CausalModel("two", [State("x", Num(1.0), True), State("y", Num(0.0), True)],
                        outputs, [], blocks)
    exe, files = build(model, tmp_path)
    assert ("memcpy(v + 2, x + 1, 1 * sizeof(double));" in files["model.c"]) == (max_runs == 8)
    out = run(exe, "eval", "0", "1.5", "4.0")
    assert out.values["v"][0] == [1.5, 3.0, 4.0, 1.0, 12.0, -9.0]
    assert out.values["dx"][0] == [1.0, -9.0]


def test_divisions_by_run_constant_values_become_multiplications(tmp_path):
    # der(x) = (a - b)/k and a = x/k on the derivative path: one reciprocal of k for
    # both (a v slot after the variables, set by initialize); b = a/x divides by a
    # state and y = x/k only computes an output: both keep their divisions; a / -k
    # becomes (-a) * (1/k)
    x, dx, a, b, y, k = Var("x"), Var("x", 1), Var("a"), Var("b"), Var("y"), Var("k")
    outputs = [(x, cont("x")), (dx, cont("x")), (a, cont("a")), (b, cont("b")),
               (y, cont("y"))]
    blocks = [explicit(a, a, div(x, k), div(x, k)),
              explicit(b, b, div(a, x), div(a, x)),
              explicit(dx, dx, div(sub(a, b), Neg(k)), div(sub(a, b), Neg(k))),
              explicit(y, y, div(x, k), div(x, k))]
    model = CausalModel("recip", [State("x", Num(2.0), True)], outputs, [param("k", 4.0)],
                        blocks)
    plan = casadi_backend.plan(model)
    assert [(r.var, r.slot, r.array, r.source) for r in plan.reciprocals] == \
        [(Var("1/k"), 5, "p", 0)]
    index = casadi_backend._Index(model)
    path, made = casadi_backend.hoist_reciprocals(model, index, list(enumerate(blocks, 1))[:3],
                                                  set())
    r = Var("1/k")
    assert path[0][1].solution == mul(x, r) and path[1][1] is blocks[1]
    assert path[2][1].solution == mul(Neg(sub(a, b)), r) and len(made) == 1
    exe, files = build(model, tmp_path)
    assert "v[to[r]] = 1.0 / p[from[r]];" in files["model.c"]
    assert "#define N_WORK 6" in files["model.c"]
    out = run(exe, "eval", "0", "3.0")
    av = 3.0 / 4.0
    bv = av / 3.0
    assert out.values["v"][0] == pytest.approx([3.0, -(av - bv) / 4.0, av, bv, 0.75],
                                               rel=1e-15)
    assert out.values["dx"][0][0] == pytest.approx(-(av - bv) / 4.0, rel=1e-15)
    assert out.values["Js"][0][0] == pytest.approx(-1.0 / 16.0, rel=1e-14)  # b = 1/k: -1/k^2
