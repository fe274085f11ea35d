"""When-clauses as the MLS defines them (8.3.5, 8.6): the equations of an
active when-clause are solved with the rest of the model at the event, so a
value computed in a clause is seen by the other clauses and by reinit at the
same instant; a vector condition fires on each element that becomes true;
initial() is true during the initialization. Each case is checked against
the value the MLS defines, by hand or analytically."""
from __future__ import annotations

import math

import numpy as np

from conftest import mdlc


def write(tmp_path, name: str, text: str):
    path = tmp_path / f"{name}.mdl"
    path.write_text(text)
    return path


def after(r, name: str, t: float) -> float:
    """The value of `name` in the last row at or before t."""
    k = int(np.searchsorted(r.time, t, side="right")) - 1
    return float(r[name][k])


REINIT = """
model ReinitSameInstant
  Real x(start = 0, fixed = true);
  discrete Real a(start = 0);
equation
  der(x) = 0;
  when time > 0.5 then
    a = 1;
    reinit(x, a);
  end when;
end ReinitSameInstant;
"""


def test_reinit_takes_the_value_computed_at_the_same_instant(tmp_path, simulate):
    r = simulate(write(tmp_path, "ReinitSameInstant", REINIT), "--stop-time", "1")
    assert after(r, "x", 0.49) == 0.0 and after(r, "a", 0.49) == 0.0
    assert after(r, "x", 1.0) == 1.0 and after(r, "a", 1.0) == 1.0


EDGE = """
model EdgeInClause
  Boolean impact = time > 0.3;
  discrete Real a;
  Boolean up;
equation
  when impact then
    a = if edge(impact) then 2 else 0;
    up = a > 1;
  end when;
end EdgeInClause;
"""


def test_a_clause_sees_its_own_values_of_this_instant(tmp_path, simulate):
    r = simulate(write(tmp_path, "EdgeInClause", EDGE), "--stop-time", "1")
    assert after(r, "a", 0.29) == 0.0 and after(r, "up", 0.29) == 0.0
    # edge(impact) is true at the instant, so a = 2 and up = (a > 1) = true
    assert after(r, "a", 1.0) == 2.0 and after(r, "up", 1.0) == 1.0


BALL = """
model TextbookBall
  parameter Real e = 0.8;
  parameter Real g = 9.81;
  Real h(start = 1, fixed = true);
  Real v(start = 0, fixed = true);
  Boolean flying(start = true);
  Boolean impact;
  Real v_new;
equation
  impact = h <= 0.0;
  der(h) = v;
  der(v) = if flying then -g else 0;
  when {h <= 0.0 and v <= 0.0, impact} then
    v_new = if edge(impact) then -e*pre(v) else 0;
    flying = v_new > 0;
    reinit(v, v_new);
  end when;
end TextbookBall;
"""


def test_textbook_bouncing_ball_against_the_analytic_bounces(tmp_path, simulate):
    r = simulate(write(tmp_path, "TextbookBall", BALL), "--stop-time", "2.7")
    g, e, h0 = 9.81, 0.8, 1.0
    v0 = math.sqrt(2 * g * h0)  # speed at the first impact
    times = [math.sqrt(2 * h0 / g)]
    for k in range(1, 5):
        times.append(times[-1] + 2 * e ** k * v0 / g)
    t, v = r.time, r["v"]
    jumps = [k for k in range(1, len(t)) if t[k] == t[k - 1] and v[k] - v[k - 1] > 0.1]
    assert len(jumps) == 5
    assert np.max(np.abs(t[jumps] - np.array(times))) < 1e-6
    # rebound speed e^k * v0 (k = 1 at the first impact), and the ball keeps flying
    assert np.allclose(v[jumps], [e ** (k + 1) * v0 for k in range(5)], rtol=1e-6)
    assert np.all(r["flying"] == 1.0)
    assert after(r, "v_new", 2.7) == float(v[jumps[-1]])


LOOP = """
model WhenLoop
  discrete Real a;
  discrete Real b;
  discrete Real c;
  discrete Real d;
  Real y;
equation
  y = 2*c;
  when time > 0.5 then
    a = 2*b - 1;
    b = a/3 + 1;
  end when;
  when time > 0.5 then
    c = 1;
  end when;
  when time > 0.5 then
    d = y + a;
  end when;
end WhenLoop;
"""


def test_when_equations_forming_an_algebraic_loop(tmp_path, simulate):
    r = simulate(write(tmp_path, "WhenLoop", LOOP), "--stop-time", "1")
    assert after(r, "a", 0.4) == 0.0 and after(r, "d", 0.4) == 0.0
    # a = 2b - 1, b = a/3 + 1  ->  a = 3, b = 2; d sees y = 2c of the same instant
    assert math.isclose(after(r, "a", 1.0), 3.0, abs_tol=1e-9)
    assert math.isclose(after(r, "b", 1.0), 2.0, abs_tol=1e-9)
    assert math.isclose(after(r, "d", 1.0), 2.0 + 3.0, abs_tol=1e-9)


VECTOR = """
model WhenVector
  Real x = time*2.0;
  Integer n(start = 0, fixed = true);
equation
  when {x > 0.1, time > 0.2, x > 0.3} then
    n = pre(n) + 1;
  end when;
end WhenVector;
"""


def test_vector_condition_fires_on_every_element(tmp_path, simulate):
    r = simulate(write(tmp_path, "WhenVector", VECTOR), "--stop-time", "1")
    # x > 0.1 at t = 0.05, x > 0.3 at 0.15, time > 0.2 at 0.2
    assert [after(r, "n", t) for t in (0.04, 0.1, 0.18, 0.3)] == [0, 1, 2, 3]


INITIAL = """
model InitialPhase
  Real y(start = 3, fixed = true);
  discrete Real once(start = 0);
  discrete Real later(start = 0);
  discrete Real fromInit;
  Boolean close(start = false, fixed = true);
initial equation
  fromInit = 4;
equation
  der(y) = 0;
  when initial() then
    once = pre(once) + 1;
    reinit(y, 7);
  end when;
  when not initial() then
    later = once + 10;
  end when;
  when time > 0.5 then
    fromInit = pre(fromInit) + 1;
  end when;
  when later >= 5 then
    close = true;
  elsewhen later >= 4 then
    close = false;
  end when;
end InitialPhase;
"""


def test_initial_is_true_during_initialization_and_falls_after(tmp_path, simulate):
    r = simulate(write(tmp_path, "InitialPhase", INITIAL), "--stop-time", "1")
    # when initial(): active in the initialization, once; its reinit acts there
    assert r["once"][0] == 1.0 and np.all(r["once"] == 1.0)
    assert np.all(r["y"] == 7.0)
    # when not initial(): fires when initial() falls, at the start time
    assert after(r, "later", 0.0) == 11.0
    # both conditions become true at once: the first branch wins (MLS 8.3.5)
    assert after(r, "close", 0.0) == 1.0
    # an initial equation sets a when-assigned variable (and its pre value)
    assert after(r, "fromInit", 0.4) == 4.0 and after(r, "fromInit", 1.0) == 5.0


def test_when_loop_that_cannot_be_solved_is_reported(tmp_path):
    model = write(tmp_path, "Twice", "model Twice\n  discrete Real a;\nequation\n  a = 1;\n"
                  "  when time > 0.5 then\n    a = 2;\n  end when;\nend Twice;\n")
    proc = mdlc("check", model)
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert "Twice.mdl:" in proc.stderr
