"""Generated event functions, run through the simulator: models are
elaborated from text and given hand-made when-clauses (ir.events), so this
tests the events stage, structure and codegen without the when-syntax.

Truths are analytic: impact times of a bouncing ball, sin() at the sample
instants, piecewise-linear and exponential solutions, the charge through an
ideal diode."""
from __future__ import annotations

import csv
import math
import os
import subprocess
from pathlib import Path

import pytest

from helpers import library_with
from mdlc import codegen
from mdlc.build import build_executable
from mdlc.elaborate import elaborate
from mdlc.events import events
from mdlc.graph import build_graph
from mdlc.ir.events import Assertion, WhenAction, WhenBranch, WhenClause
from mdlc.ir.expr import BinOp, Call, Compare, Neg, Num, TIME, Var
from mdlc.ir.source import Span
from mdlc.normaltree import normal_tree
from mdlc.structure.causalize import causalize

SAN = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=all",
       "-O1", "-g"]


def when(cond, *actions, line: int = 20) -> WhenClause:
    sp = Span("ev.mdl", line, 3)
    return WhenClause((WhenBranch(cond, tuple(actions), sp),), "", sp)


def sources(text: str, model: str, discrete=(), whens=(), assertions=()) -> dict[str, str]:
    flat = elaborate(library_with(text, "ev.mdl"), model)
    for name in discrete:
        flat.variables[name].variability = "discrete"
    flat.when_clauses.extend(whens)
    flat.assertions.extend(assertions)
    cm = causalize(normal_tree(build_graph(events(flat))))
    cm.source_files = ["ev.mdl"]
    return codegen.generate(cm)


class Sim:
    def __init__(self, exe: Path, tmp: Path):
        self.exe, self.tmp = exe, tmp

    def run(self, *args: str, ok: bool = True, env=None) -> tuple[subprocess.CompletedProcess,
                                                                   dict[str, list[float]]]:
        out = self.tmp / "out.csv"
        if out.exists():
            out.unlink()
        proc = subprocess.run([str(self.exe), "--quiet", "--output", str(out), *args],
                              capture_output=True, text=True, timeout=120, env=env)
        if ok:
            assert proc.returncode == 0, proc.stderr
        cols: dict[str, list[float]] = {}
        if out.exists():
            rows = list(csv.reader(out.open()))
            for k, name in enumerate(rows[0]):
                cols[name] = [float(r[k]) for r in rows[1:]]
        return proc, cols


def build(tmp_path: Path, files: dict[str, str], flags=None) -> Sim:
    # build_executable compiles with -std=c99 -Wall -Wextra -Werror -pedantic
    return Sim(build_executable(files, tmp_path / "sim", extra_flags=flags, cache=False), tmp_path)


def event_times(cols) -> list[float]:
    t = cols["time"]
    return [t[k] for k in range(1, len(t)) if t[k] == t[k - 1]]


BALL = """
model Ball
  parameter Real e = 0.8;
  parameter Real g = 9.81;
  Real h(start = 1, fixed = true);
  Real v(start = 0, fixed = true);
  Real n;
equation
  der(h) = v;
  der(v) = -g;
end Ball;
"""


def ball_files() -> dict[str, str]:
    bounce = when(Compare("<", Var("h"), Num(0.0)),
                  WhenAction("reinit", "v", Neg(BinOp("*", Var("e"), Call("pre", (Var("v"),))))),
                  WhenAction("assign", "n", BinOp("+", Call("pre", (Var("n"),)), Num(1.0))))
    return sources(BALL, "Ball", discrete=("n",), whens=(bounce,))


def ball_impacts(count: int, h0=1.0, g=9.81, e=0.8) -> list[float]:
    t = [math.sqrt(2 * h0 / g)]
    v = g * t[0]
    for k in range(1, count):
        t.append(t[-1] + 2 * e ** k * v / g)
    return t


def test_bouncing_ball_impact_times(tmp_path):
    sim = build(tmp_path, ball_files())
    _, cols = sim.run("--stop-time", "2.7")
    truth = ball_impacts(5)
    # the event rows with n increasing are the impacts (the others: h leaves 0 again)
    t, n, v = cols["time"], cols["n"], cols["v"]
    impacts = [t[k] for k in range(1, len(t)) if t[k] == t[k - 1] and n[k] == n[k - 1] + 1]
    assert len(impacts) == 5
    for got, want in zip(impacts, truth):
        assert abs(got - want) <= 1e-6
    # the velocity jumps from -u to e*u at each impact
    for k in range(1, len(t)):
        if t[k] == t[k - 1] and n[k] == n[k - 1] + 1:
            assert v[k - 1] < 0 and v[k] == pytest.approx(-0.8 * v[k - 1], rel=1e-12)
    assert n[-1] == 5


def test_generated_event_code_is_sanitizer_clean(tmp_path):
    sim = build(tmp_path, ball_files(), SAN)
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1", UBSAN_OPTIONS="halt_on_error=1")
    proc, cols = sim.run("--stop-time", "2", env=env)
    assert "runtime error" not in proc.stderr and "Sanitizer" not in proc.stderr
    assert cols["n"][-1] == sum(t < 2 for t in ball_impacts(6))


HOLD = """
model Hold
  parameter Real T = 0.1;
  Real x(start = 0, fixed = true);
  Real hs;
  Real once;
equation
  der(x) = 1;
end Hold;
"""


def test_sample_zero_order_hold_and_initial(tmp_path):
    hold = when(Call("sample", (Num(0.0), Var("T"))),
                WhenAction("assign", "hs", Call("sin", (TIME,))), line=21)
    first = when(Call("initial", ()),
                 WhenAction("assign", "once", BinOp("+", Call("pre", (Var("once"),)), Num(1.0))),
                 line=22)
    sim = build(tmp_path, sources(HOLD, "Hold", discrete=("hs", "once"), whens=(hold, first)))
    _, cols = sim.run("--stop-time", "1", "--interval", "0.025")
    t, hs = cols["time"], cols["hs"]
    # the value at every row is sin of the last sample instant at or before it
    for k, tk in enumerate(t):
        after = k + 1 < len(t) and t[k + 1] == tk  # the row before an event
        instant = math.floor(tk / 0.1 + 1e-9) * 0.1
        if after and abs(tk - round(tk / 0.1) * 0.1) < 1e-9:
            instant -= 0.1  # left limit: still the previous sample
        if k == 0:
            instant = 0.0
        assert hs[k] == pytest.approx(math.sin(instant), abs=1e-12), tk
    times = event_times(cols)
    assert [round(x, 9) for x in times] == [round(0.1 * k, 9) for k in range(1, 11)]
    assert set(cols["once"]) == {1.0}  # fired at the initialization event only


STEP = """
model Step
  Real x(start = 0, fixed = true);
equation
  der(x) = if x > 0.5 then 2 else 1;
end Step;
"""


def test_if_expression_on_a_state(tmp_path):
    sim = build(tmp_path, sources(STEP, "Step"))
    _, cols = sim.run("--stop-time", "1")
    for tk, xk in zip(cols["time"], cols["x"]):
        want = tk if tk <= 0.5 else 0.5 + 2 * (tk - 0.5)
        assert xk == pytest.approx(want, abs=1e-9)
    times = event_times(cols)
    assert len(times) == 1 and abs(times[0] - 0.5) < 1e-9


DIODE = """
model Rectifier
  parameter Real Ron = 1e-5;
  parameter Real Goff = 1e-5;
  parameter Real R = 10;
  Real q(start = 0, fixed = true);
  Real u;
  Real s;
  Real vd;
  Real i;
  Boolean off;
equation
  u = sin(2*3.141592653589793*time);
  off = s < 0;
  vd = s*(if off then 1 else Ron);
  i = s*(if off then Goff else 1);
  u = vd + R*i;
  der(q) = i;
end Rectifier;
"""


def test_ideal_diode_boolean_from_a_relation(tmp_path):
    sim = build(tmp_path, sources(DIODE, "Rectifier", discrete=("off",)))
    _, cols = sim.run("--stop-time", "1", "--tolerance", "1e-10")
    ron, goff, r = 1e-5, 1e-5, 10.0
    for tk, uk, ik, off in zip(cols["time"], cols["u"], cols["i"], cols["off"]):
        if abs(tk - 0.5) < 1e-6:
            continue  # the switching instant itself
        want_off = tk > 0.5
        assert off == float(want_off)
        want = goff * uk / (1 + r * goff) if want_off else uk / (r + ron)
        assert ik == pytest.approx(want, rel=1e-9, abs=1e-15)
    q_end = (1 / math.pi) / (r + ron) - (1 / math.pi) * goff / (1 + r * goff)
    assert cols["q"][-1] == pytest.approx(q_end, rel=1e-6)
    # (s starts at 0: an event right at the start changes nothing)
    times = [x for x in event_times(cols) if x > 1e-6]
    assert len(times) == 1 and abs(times[0] - 0.5) < 1e-9


DECAY = """
model Decay
  Real x(start = 1, fixed = true);
equation
  der(x) = -x;
end Decay;
"""


def test_terminate_stops_cleanly(tmp_path):
    stop = when(Compare("<", Var("x"), Num(0.5)), WhenAction("terminate", message="half gone"))
    sim = build(tmp_path, sources(DECAY, "Decay", whens=(stop,)))
    proc, cols = sim.run("--stop-time", "5")
    assert cols["time"][-1] == pytest.approx(math.log(2), abs=1e-8)
    assert "half gone" in proc.stderr


def test_failed_assert_stops_with_its_message(tmp_path):
    check = Assertion(Compare(">", Var("x"), Num(0.25)), "x fell below 0.25", "error", "",
                      Span("ev.mdl", 9, 3))
    sim = build(tmp_path, sources(DECAY, "Decay", assertions=(check,)))
    proc, cols = sim.run("--stop-time", "5", ok=False)
    assert proc.returncode != 0
    assert "x fell below 0.25" in proc.stderr and "ev.mdl:9:3" in proc.stderr
    assert cols["time"][-1] == pytest.approx(math.log(4), abs=1e-6)


def test_an_event_iteration_that_never_settles_names_the_variable(tmp_path):
    text = """
model Flip
  Real x(start = 0, fixed = true);
  Real b;
equation
  der(x) = 1;
  b = 1 - pre(b);
end Flip;
"""
    sim = build(tmp_path, sources(text, "Flip", discrete=("b",)))
    proc, _ = sim.run(ok=False)
    assert proc.returncode != 0
    assert "did not settle" in proc.stderr and "b" in proc.stderr.split("still changing:")[1]


TSTEP = """
model TStep
  parameter Real t0 = 0.1;
  Real x(start = 0, fixed = true);
  Real u;
  Real w;
equation
  u = if time < t0 then 0 else 2;
  w = if 2*t0 < time then 1 else 0;
  der(x) = u + w;
end TStep;
"""


def test_relations_on_time_are_exact_time_events(tmp_path):
    sim = build(tmp_path, sources(TSTEP, "TStep"))
    _, cols = sim.run("--stop-time", "0.5", "--interval", "0.05", "--param", "t0=0.13")
    # the switching instants are hit exactly, and both relations take their value
    # just after the instant there (also `2*t0 < time`, false at the instant itself)
    assert event_times(cols) == [0.13, 0.26]
    t, u, w, x = cols["time"], cols["u"], cols["w"], cols["x"]
    for k, tk in enumerate(t):
        left = k + 1 < len(t) and t[k + 1] == tk
        assert u[k] == (0 if tk < 0.13 or (left and tk == 0.13) else 2)
        assert w[k] == (1 if tk > 0.26 or (tk == 0.26 and not left) else 0)
        want = 2 * max(tk - 0.13, 0) + max(tk - 0.26, 0)
        assert x[k] == pytest.approx(want, abs=1e-12)
