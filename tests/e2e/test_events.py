"""Events end to end: .mdl text with when-clauses, pre(), sample(), initial(),
if-expressions and Boolean relations, simulated through the CLI and checked
against analytic truths."""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import mdlc


def write(tmp_path, name: str, text: str):
    path = tmp_path / f"{name}.mdl"
    path.write_text(text)
    return path


def event_times(r) -> list[float]:
    t = r.time
    return [float(t[k]) for k in range(1, len(t)) if t[k] == t[k - 1]]


BALL = """
model BouncingBall
  parameter Real e = 0.8 "coefficient of restitution";
  parameter Real g = 9.81;
  Real h(start = 1, fixed = true);
  Real v(start = 0, fixed = true);
  Integer n(start = 0) "impacts";
equation
  der(h) = v;
  der(v) = -g;
  when h < 0 then
    reinit(v, -e*pre(v));
    n = pre(n) + 1;
  end when;
end BouncingBall;
"""


def test_bouncing_ball_first_five_impacts(tmp_path, simulate):
    r = simulate(write(tmp_path, "BouncingBall", BALL), "--stop-time", "2.7")
    g, e = 9.81, 0.8
    truth = [math.sqrt(2 / g)]
    for k in range(1, 5):
        truth.append(truth[-1] + 2 * e ** k * math.sqrt(2 * g) / g)
    n, t = r["n"], r.time
    impacts = [float(t[k]) for k in range(1, len(t)) if t[k] == t[k - 1] and n[k] == n[k - 1] + 1]
    assert len(impacts) == 5
    assert np.max(np.abs(np.array(impacts) - truth)) < 1e-6
    # between impacts the ball flies freely: energy is conserved within tolerance
    energy = g * r["h"] + 0.5 * r["v"] ** 2
    first = t < truth[0] - 1e-6
    assert np.allclose(energy[first], g * 1.0, rtol=1e-6)


HOLD = """
model Hold
  parameter Real T = 0.1;
  discrete Real y(start = -1);
  Integer inits(start = 0);
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
  when sample(0, T) then
    y = sin(time);
  end when;
  when initial() then
    inits = pre(inits) + 1;
  end when;
end Hold;
"""


def test_zero_order_hold_and_initial(tmp_path, simulate):
    r = simulate(write(tmp_path, "Hold", HOLD), "--stop-time", "1", "--interval", "0.025")
    t, y = r.time, r["y"]
    for k in range(len(t)):
        left = k + 1 < len(t) and t[k + 1] == t[k]  # the row just before an event
        n = math.floor(t[k] / 0.1 + 1e-9)
        if left and n > 0:
            n -= 1
        assert y[k] == pytest.approx(math.sin(0.1 * n), abs=1e-12), t[k]
    assert np.allclose(event_times(r), 0.1 * np.arange(1, 11), atol=1e-12)
    assert set(r["inits"]) == {1.0}


STEP = """
model Step
  Real x(start = 0, fixed = true);
equation
  der(x) = if x > 0.5 then 2 else 1;
end Step;
"""


def test_if_expression_on_a_state(tmp_path, simulate):
    r = simulate(write(tmp_path, "Step", STEP), "--stop-time", "1")
    t = r.time
    assert np.allclose(r["x"], np.where(t <= 0.5, t, 0.5 + 2 * (t - 0.5)), atol=1e-9)
    times = event_times(r)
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


def test_ideal_diode_boolean_from_a_relation(tmp_path, simulate):
    r = simulate(write(tmp_path, "Rectifier", DIODE), "--stop-time", "2", "--tolerance", "1e-10")
    ron, goff, res = 1e-5, 1e-5, 10.0
    t = r.time
    keep = np.min(np.abs(t[:, None] - np.array([0.5, 1.0, 1.5, 2.0])[None, :]), axis=1) > 1e-6
    off = (np.floor(2 * t) % 2 == 1)
    want = np.where(off, goff * r["u"] / (1 + res * goff), r["u"] / (res + ron))
    assert np.array_equal(r["off"][keep], off[keep].astype(float))
    assert np.allclose(r["i"][keep], want[keep], rtol=1e-9, atol=1e-15)
    period = (1 / math.pi) / (res + ron) - (1 / math.pi) * goff / (1 + res * goff)
    assert r["q"][-1] == pytest.approx(2 * period, rel=1e-6)
    switching = [x for x in event_times(r) if x > 1e-6]
    assert np.allclose(switching, [0.5, 1.0, 1.5], atol=1e-9)


def test_reinit_of_a_non_state_is_a_positioned_error(tmp_path):
    text = """
model Bad
  Real x(start = 1, fixed = true);
  Real y;
equation
  der(x) = -x;
  y = 2*x + 1;
  when x < 0.5 then
    reinit(y, 0);
  end when;
end Bad;
"""
    proc = mdlc("check", write(tmp_path, "Bad", text))
    assert proc.returncode == 1
    assert "Bad.mdl:9:" in proc.stderr and "reinit(y): y is not a state here" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_check_reports_events_in_json(tmp_path):
    import json
    proc = mdlc("check", "--json", write(tmp_path, "Hold", HOLD))
    assert proc.returncode == 0, proc.stderr
    stats = json.loads(proc.stdout)
    assert stats["time_events"] == 1 and stats["when_clauses"] == 2
    assert stats["zero_crossings"] == 0 and sorted(stats["discrete"]) == ["inits", "y"]


THERMOSTAT = """
model Thermostat
  Real T(start = 20, fixed = true);
  Boolean heat(start = true);
  Integer switches(start = 0);
equation
  der(T) = if heat then 1 else -1;
  when T > 22 then
    heat = false;
    switches = pre(switches) + 1;
  elsewhen T < 18 then
    heat = true;
    switches = pre(switches) + 1;
  end when;
end Thermostat;
"""


def test_elsewhen_hysteresis(tmp_path, simulate):
    r = simulate(write(tmp_path, "Thermostat", THERMOSTAT), "--stop-time", "15")
    t = r.time
    # a triangle wave between 18 and 22: up 20 -> 22 in 2 s, then 4 s per leg
    phase = np.where(t < 2, -1.0, (t - 2) % 8)
    want = np.where(t < 2, 20 + t, np.where(phase < 4, 22 - phase, 18 + (phase - 4)))
    assert np.allclose(r["T"], want, atol=1e-8)
    switch_times = [float(t[k]) for k in range(1, len(t))
                    if t[k] == t[k - 1] and r["switches"][k] == r["switches"][k - 1] + 1]
    assert np.allclose(switch_times, [2, 6, 10, 14], atol=1e-9)
    assert r["switches"][-1] == 4


STOPS = """
model Stops
  parameter Real limit = 0.25;
  parameter Real stop = 0.5;
  Real x(start = 1, fixed = true);
equation
  der(x) = -x;
  assert(x > limit, "x fell below the limit");
  when x < stop then
    terminate("half gone");
  end when;
end Stops;
"""


def test_terminate_and_assert(tmp_path):
    from mdlc.resultfile import read_csv
    model = write(tmp_path, "Stops", STOPS)
    out = tmp_path / "out.csv"
    proc = mdlc("simulate", model, "--stop-time", "5", "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    assert "half gone" in proc.stderr
    assert read_csv(out).time[-1] == pytest.approx(math.log(2), abs=1e-8)
    # the assert trips first when terminate comes later: a failed run, rows kept
    proc = mdlc("simulate", model, "--stop-time", "5", "--quiet", "--output", out,
                "--param", "stop=0.1")
    assert proc.returncode != 0
    assert "x fell below the limit" in proc.stderr and "Stops.mdl:8:" in proc.stderr
    assert read_csv(out).time[-1] == pytest.approx(math.log(4), abs=1e-6)


TERMINAL = """
model Term
  Real x(start = 1, fixed = true);
  Integer n(start = 0) "times terminal() fired";
  Real xEnd(start = -1) "x when the run ends";
equation
  der(x) = -x;
  when terminal() then
    n = pre(n) + 1;
    xEnd = x;
  end when;
  annotation(experiment(StopTime = 1, Interval = 0.25));
end Term;
"""


def test_terminal_fires_once_at_the_end(tmp_path, simulate):
    r = simulate(write(tmp_path, "Term", TERMINAL), "--tolerance", "1e-10")
    t, n = r.time, r["n"]
    assert np.array_equal(t, [0, 0.25, 0.5, 0.75, 1, 1])  # the row after the terminal event
    assert np.array_equal(n, [0, 0, 0, 0, 0, 1])
    assert np.array_equal(r["xEnd"][:-1], [-1] * 5)
    assert r["xEnd"][-1] == pytest.approx(math.exp(-1), rel=1e-8)


TERMINAL_ASSERT = """
model TermAssert
  Real x(start = 1, fixed = true);
  Real y(start = 0) "set only by the terminal event";
equation
  der(x) = -x;
  when terminal() then
    y = 5;
  end when;
  assert(y < 3, "y passed its limit");
  annotation(experiment(StopTime = 1, Interval = 0.25));
end TermAssert;
"""


def test_an_assertion_broken_by_the_terminal_event_fails_the_run(tmp_path):
    # the terminal event is not followed by integration, but its values are still checked
    from mdlc.resultfile import read_csv
    out = tmp_path / "term.csv"
    proc = mdlc("simulate", write(tmp_path, "TermAssert", TERMINAL_ASSERT), "--quiet",
                "--output", out)
    assert proc.returncode == 2, proc.stderr  # a run that failed while running
    assert "assertion failed at t = 1: y passed its limit" in proc.stderr
    assert read_csv(out).time[-1] == 1.0  # the rows up to the end are kept


SWITCH_ON = """
model SwitchOn
  parameter Real t0 = 0.3;
  Real x(start = 1, fixed = true);
equation
  der(x) = if time >= t0 then -x else 0;
end SwitchOn;
"""


def test_a_relation_on_time_alone_is_a_time_event(tmp_path):
    # x = 1 until t0, then exp(-(t - t0)); the switch is met as a time event, so the
    # runtime need not watch its zero crossing step by step
    path = write(tmp_path, "SwitchOn", SWITCH_ON)
    out = tmp_path / "switch.csv"
    proc = mdlc("simulate", path, "--stop-time", "1", "--tolerance", "1e-10", "--stats",
                "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    assert "time events           1" in proc.stderr, proc.stderr
    assert "state events          0" in proc.stderr, proc.stderr
    from mdlc.resultfile import read_csv
    r = read_csv(out)
    assert [t for t in event_times(r)] == [0.3]
    after = r.time >= 0.3
    assert np.allclose(r["x"][after][1:], np.exp(-(r.time[after][1:] - 0.3)), rtol=1e-8)
    assert np.all(r["x"][r.time < 0.3] == 1.0)
