"""codegen/reroll.py: blocks of one shape computed by one loop, and the
forward-mode state Jacobian of a rerolled model.

Truths: the analytic derivatives and Jacobian of a chain of nonlinear cells
(der(x_k) = -a_k x_k^3 + sin(u_k), u_k = x_{k-1}^2), and the same model built
without rerolling (straight-line kernels, the composed Jacobian), whose C is
independent of the loops: both must give the same numbers. A simulation of
the RC ladder (bench/RCCircuit.mdl) through the runtime's implicit solver
(which uses the Jacobian) agrees with the straight-line build.
"""
from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mdlc.build import build_executable
from mdlc.codegen import casadi_backend as cb
from mdlc.codegen import generate, reroll
from mdlc.ir.expr import BinOp, Call, Num, Var
from mdlc.resultfile import read_csv

from helpers import compiled
from test_codegen import Run, TEST_MAIN

ROOT = Path(__file__).resolve().parents[2]
INCLUDE = ROOT / "runtime" / "include"
GCC = shutil.which("gcc")
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

N = 12
CHAIN = f"""
model Cell
  parameter Real a = 1;
  parameter Real b = 2 * a "computed: a loop in bind_parameters";
  input Real u;
  Real x(start = 1, fixed = true);
  Real y;
equation
  der(x) = -0.5 * b * x^3 + sin(u);
  y = x^2;
end Cell;

model Chain
  parameter Integer N = {N};
  Cell c[N](a = {{k for k in 1:N}}, x(start = {{0.1 * k for k in 1:N}}));
equation
  c[1].u = 0.5 * time;
  for k in 2:N loop
    c[k].u = c[k - 1].y;
  end for;
  annotation(experiment(StopTime = 1));
end Chain;
"""


# ---------------------------------------------------------------- shapes

def is_param(name: str) -> bool:
    return name.startswith("p")


def test_copies_of_one_equation_share_a_shape():
    a = reroll.shape(BinOp("-", Var("x1"), BinOp("*", Var("p1"), Var("x2"))), is_param)
    b = reroll.shape(BinOp("-", Var("x7"), BinOp("*", Var("p3"), Var("x9"))), is_param)
    assert a is not None and b is not None and a.key == b.key
    assert b.reads == (Var("x7"), Var("x9")) and b.params == ("p3",)


def test_a_variable_read_twice_is_one_leaf():
    twice = reroll.shape(BinOp("*", Var("x1"), Var("x1")), is_param)
    two = reroll.shape(BinOp("*", Var("x1"), Var("x2")), is_param)
    assert twice is not None and two is not None
    assert twice.key != two.key and twice.reads == (Var("x1"),)


def test_constants_are_leaves_but_exponents_are_not():
    a = reroll.shape(BinOp("*", Num(2.0), Var("x1")), is_param)
    b = reroll.shape(BinOp("*", Num(3.0), Var("x2")), is_param)
    assert a is not None and b is not None and a.key == b.key and b.constants == (3.0,)
    sq = reroll.shape(BinOp("^", Var("x1"), Num(2.0)), is_param)
    cube = reroll.shape(BinOp("^", Var("x1"), Num(3.0)), is_param)
    assert sq is not None and cube is not None and sq.key != cube.key


def test_other_operators_give_other_shapes():
    a = reroll.shape(Call("sin", (Var("x1"),)), is_param)
    b = reroll.shape(Call("cos", (Var("x1"),)), is_param)
    assert a is not None and b is not None and a.key != b.key


def test_a_long_expression_is_not_rerolled():
    e = Var("x0")
    for k in range(1, reroll.MAX_TOKENS):
        e = BinOp("+", e, Var(f"x{k}"))
    assert reroll.shape(e, is_param) is None


# ---------------------------------------------------------------- the chain

def chain_truth(x: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.arange(1, N + 1, dtype=float)
    u = np.concatenate(([0.5 * t], x[:-1] ** 2))
    dx = -a * x ** 3 + np.sin(u)
    J = np.diag(-3 * a * x ** 2)
    for k in range(1, N):
        J[k, k - 1] = math.cos(u[k]) * 2 * x[k - 1]
    return dx, J


def build_chain(tmp_path: Path) -> tuple[Run, str, dict]:
    c = compiled(CHAIN, "Chain", until="codegen")
    files = generate(c.causal)
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    (tmp_path / "main.c").write_text(TEST_MAIN)
    subprocess.run([GCC, *CFLAGS, "-O1", "-c", "model.c", "-I", str(INCLUDE), "-o", "model.o"],
                   cwd=tmp_path, check=True, capture_output=True, text=True)
    subprocess.run([GCC, "-std=c99", "-O1", "-g", "-fsanitize=address,undefined",
                    "-fno-sanitize-recover=all", "model.c", "main.c", "-I", str(INCLUDE),
                    "-lm", "-o", "sim"], cwd=tmp_path, check=True, capture_output=True, text=True)
    x = [0.3 + 0.05 * k for k in range(N)]
    out = subprocess.run([str(tmp_path / "sim"), "eval", "0.7", *map(repr, x)], check=True,
                         capture_output=True, text=True, timeout=60)
    return Run(out.stdout), files["model.c"], json.loads(files.info())


@pytest.mark.skipif(GCC is None, reason="gcc not found")
def test_the_rerolled_chain_has_loops_and_exact_derivatives(tmp_path):
    run, text, info = build_chain(tmp_path)
    assert "for (j = 0; j < 12; j++)" in text and "ode_loop" in text
    assert "forward mode" in text and "jacobian_kernel(" not in text
    assert "bind_loop" in text and "start_loop" in text
    p = run.values["p"][0]
    position = {r["name"]: r["index"] for r in info["params"]}
    assert [p[position[f"c[{k}].b"]] for k in range(1, N + 1)] == [2.0 * k for k in range(1, N + 1)]
    assert run.values["x0"][0] == [0.1 * k for k in range(1, N + 1)]
    x = np.array([0.3 + 0.05 * k for k in range(N)])
    dx, J = chain_truth(x, 0.7)
    assert run.status["eval"] == [0] and run.status["jac"] == [0]
    assert np.allclose(run.values["dx"][0], dx, rtol=1e-13, atol=1e-15)
    assert np.allclose(np.array(run.values["J"][0]).reshape(N, N), J, rtol=1e-13, atol=1e-15)
    # the sparse entry point (what bdf calls) evaluates only the derivative path first
    assert run.status["jacs"] == [0]
    assert np.allclose(np.array(run.values["Js"][0]).reshape(N, N), J, rtol=1e-13, atol=1e-15)


@pytest.mark.skipif(GCC is None, reason="gcc not found")
def test_the_straight_line_build_gives_the_same_numbers(tmp_path, monkeypatch):
    (tmp_path / "looped").mkdir()
    (tmp_path / "straight").mkdir()
    looped, _, _ = build_chain(tmp_path / "looped")
    monkeypatch.setattr(reroll, "MIN_REPEAT", 10**9)
    straight, text, _ = build_chain(tmp_path / "straight")
    assert "ode_loop" not in text and "bind_loop" not in text and "jacobian_kernel(" in text
    for key in ("p", "x0", "v", "dx", "J"):
        assert np.allclose(looped.values[key][0], straight.values[key][0],
                           rtol=1e-14, atol=1e-16), key


def test_a_chain_of_dependent_blocks_stays_straight_line():
    # each speed reads the previous one: one block per level, nothing to group
    text = """
model Drive
  parameter Integer N = 20;
  Real w[N];
  Real x(start = 1, fixed = true);
equation
  der(x) = -x;
  w[1] = x;
  for k in 2:N loop
    w[k] = 0.5 * w[k - 1];
  end for;
end Drive;
"""
    c = compiled(text, "Drive", until="codegen")
    the_plan = cb.plan(c.causal)
    assert not any(isinstance(s, cb.RepeatedStep) for s in the_plan.ode_steps)


# ---------------------------------------------------------------- a simulation

@pytest.mark.skipif(GCC is None, reason="gcc not found")
@pytest.mark.parametrize("solver", ["bdf", "dopri5"])
def test_the_rc_ladder_simulates_like_the_straight_line_build(tmp_path, monkeypatch, solver):
    text = (ROOT / "bench" / "RCCircuit.mdl").read_text().replace("N = 10 ", "N = 30 ")
    results = []
    for label, min_repeat in (("looped", reroll.MIN_REPEAT), ("straight", 10**9)):
        monkeypatch.setattr(reroll, "MIN_REPEAT", min_repeat)
        c = compiled(text, "RCCircuit", until="codegen")
        assert ("ode_loop" in c.sources["model.c"]) == (label == "looped")
        exe = build_executable(c.sources, tmp_path / label, cache=False)
        csv = tmp_path / f"{label}.csv"
        subprocess.run([str(exe), "--quiet", "--solver", solver, "--stop-time", "0.3",
                        "--output", str(csv)], check=True, capture_output=True, text=True)
        results.append(read_csv(csv))
    looped, straight = results
    assert looped.names == straight.names
    assert np.array_equal(looped.time, straight.time)
    for name in looped.names:
        assert np.allclose(looped.columns[name], straight.columns[name],
                           rtol=1e-9, atol=1e-12), name


@pytest.mark.skipif(GCC is None, reason="gcc not found")
def test_a_large_model_compiled_as_two_halves_runs_like_one(tmp_path, monkeypatch):
    # build.py compiles a large model.c as MDLC_PART 1 and 2 at once; forced
    # here on a small model, the simulator must write the same bytes
    text = (ROOT / "bench" / "RCCircuit.mdl").read_text().replace("N = 10 ", "N = 12 ")
    c = compiled(text, "RCCircuit", until="codegen")
    outputs = one_and_halves(c.sources, tmp_path, monkeypatch, "0.2")
    assert outputs[0] == outputs[1] and "variable\tC[12].v\tV" in outputs[0][0]


def one_and_halves(sources: dict, tmp_path: Path, monkeypatch, stop: str) -> list[tuple]:
    """(--list-vars text, CSV bytes) of the model built as one translation unit
    and as two halves (build.SPLIT_BYTES forced)."""
    from mdlc import build
    outputs = []
    for label, split in (("one", 10**12), ("halves", 0)):
        monkeypatch.setattr(build, "SPLIT_BYTES", split)
        exe = build_executable(sources, tmp_path / label, cache=False)
        csv = tmp_path / f"{label}.csv"
        listed = subprocess.run([str(exe), "--list-vars"], check=True, capture_output=True,
                                text=True).stdout
        subprocess.run([str(exe), "--quiet", "--stop-time", stop, "--output", str(csv)],
                       check=True, capture_output=True, text=True)
        outputs.append((listed, csv.read_bytes()))
    return outputs


def test_rows_at_fixed_strides_need_no_table():
    from mdlc.codegen.ctarget import MIN_RUN, _runs
    rows = [(10 + 5 * j, j, 100) for j in range(10)]
    assert _runs(rows) == ([(0, 10, [5, 1, 0])], [])
    broken = rows[:6] + [(999, 6, 100)] + rows[7:]  # one row off the progression
    runs, rest = _runs(broken)
    covered = sorted([r for first, count, _ in runs for r in range(first, first + count)] + rest)
    assert covered == list(range(10)) and runs[0] == (0, 6, [5, 1, 0])
    assert all(count >= MIN_RUN for _, count, _ in runs)
    for first, count, strides in runs:  # every row of a run is on its progression
        for j in range(count):
            assert broken[first + j] == tuple(a + d * j for a, d in zip(broken[first], strides))
    assert _runs(rows[:MIN_RUN - 1]) == ([], list(range(MIN_RUN - 1)))


PACKED_TEXT = """
model Packed
  parameter Integer N = 150;
  parameter Real third = 1/3 "a \\"quoted\\" text: \u00fc, */ and ??=";
  parameter Real tiny = 1e-300;
  parameter Real big = 1/3 * 1e300;
  Real x[N](each start = 1, each fixed = true) "states \u00fc";
equation
  for i in 1:N loop
    der(x[i]) = -third * i * x[i] + tiny + big * 1e-300;
  end for;
end Packed;
"""


@pytest.mark.skipif(GCC is None, reason="gcc not found")
def test_packed_tables_unpack_to_the_same_names_and_values(tmp_path, monkeypatch):
    # the split build takes the tables packed into string literals (ctarget,
    # PACKED_TABLES_MIN, forced here): names, units, descriptions and the exact
    # parameter defaults (the results depend on them) must come out as from the
    # struct initializers of the single translation unit
    from mdlc.codegen import ctarget
    monkeypatch.setattr(ctarget, "PACKED_TABLES_MIN", 0)
    c = compiled(PACKED_TEXT, "Packed", until="codegen")
    assert "static const char var_text[]" in c.sources["model.c"]
    outputs = one_and_halves(c.sources, tmp_path, monkeypatch, "0.5")
    assert outputs[0] == outputs[1]
    assert "parameter\tthird\t0.333333333333333\t" in outputs[0][0]
    assert 'a "quoted" text: \u00fc, */ and ??=' in outputs[0][0]
    assert "variable\tx[150]\t\tstates \u00fc" in outputs[0][0]
    # no parameters at all: an empty packed parameter table
    bare = compiled("model Bare\n  Real x[20](each start = 1, each fixed = true);\nequation\n"
                    "  der(x) = -x;\nend Bare;\n", "Bare", until="codegen")
    outputs = one_and_halves(bare.sources, tmp_path, monkeypatch, "0.5")
    assert outputs[0] == outputs[1] and "variable\tder(x[20])" in outputs[0][0]


# ---------------------------------------------------------------- inlining

def derivative_kernel_calls(model_c: str) -> int:
    """How many kernels derivative_vars calls (loops and chunks)."""
    body = model_c.split("static int derivative_vars(", 1)[1].split("\n}\n", 1)[0]
    return len(re.findall(r"ode_(?:loop|chunk)\d+\(t, p, v\);", body))


@pytest.mark.skipif(GCC is None, reason="gcc not found")
def test_inlined_intermediates_change_no_number(tmp_path, monkeypatch):
    # y_k = x_k^2 and u_k = y_{k-1} have one reader each: inlined into der(x_k)
    (tmp_path / "inlined").mkdir()
    (tmp_path / "stored").mkdir()
    inlined, text, _ = build_chain(tmp_path / "inlined")
    monkeypatch.setattr(cb, "INLINE_MAX_NODES", 0)
    stored, stored_text, _ = build_chain(tmp_path / "stored")
    assert derivative_kernel_calls(text) < derivative_kernel_calls(stored_text)
    for key in ("v", "dx", "J"):  # v: the inlined variables are still computed
        assert np.allclose(inlined.values[key][0], stored.values[key][0],
                           rtol=1e-15, atol=1e-300), key


@pytest.mark.skipif(GCC is None, reason="gcc not found")
def test_the_rc_ladder_with_inlining_simulates_like_without(tmp_path, monkeypatch):
    text = (ROOT / "bench" / "RCCircuit.mdl").read_text().replace("N = 10 ", "N = 30 ")
    results, calls = [], []
    for label, limit in (("inlined", cb.INLINE_MAX_NODES), ("stored", 0)):
        monkeypatch.setattr(cb, "INLINE_MAX_NODES", limit)
        c = compiled(text, "RCCircuit", until="codegen")
        calls.append(derivative_kernel_calls(c.sources["model.c"]))
        exe = build_executable(c.sources, tmp_path / label, cache=False)
        csv = tmp_path / f"{label}.csv"
        subprocess.run([str(exe), "--quiet", "--solver", "bdf", "--stop-time", "0.3",
                        "--output", str(csv)], check=True, capture_output=True, text=True)
        results.append(read_csv(csv))
    assert calls[0] <= calls[1] - 2  # v_R and i_C: two loops fewer
    inlined, stored = results
    assert inlined.names == stored.names and np.array_equal(inlined.time, stored.time)
    for name in inlined.names:  # R[k].v and C[k].i included
        assert np.allclose(inlined.columns[name], stored.columns[name],
                           rtol=1e-9, atol=1e-12), name


EVENT_READS_INTERMEDIATE = """
model Shrink
  Real x(start = 1, fixed = true);
  Real y "read by the when-condition and by z alone";
  Real z;
equation
  y = 2 * x;
  z = y + 1;
  der(x) = -z;
  when y < 0.5 then
    terminate("y is small");
  end when;
end Shrink;
"""


@pytest.mark.skipif(GCC is None, reason="gcc not found")
def test_what_an_event_reads_is_not_inlined(tmp_path):
    # x = 1.5 exp(-2t) - 0.5, so y = 2x falls to 0.5 at t = ln(2)/2
    c = compiled(EVENT_READS_INTERMEDIATE, "Shrink", until="codegen")
    exe = build_executable(c.sources, tmp_path / "shrink", cache=False)
    csv = tmp_path / "shrink.csv"
    subprocess.run([str(exe), "--quiet", "--stop-time", "2", "--tolerance", "1e-10",
                    "--output", str(csv)], check=True, capture_output=True, text=True)
    result = read_csv(csv)
    assert abs(result.time[-1] - math.log(2) / 2) < 1e-8
    assert abs(result.columns["y"][-1] - 0.5) < 1e-7
