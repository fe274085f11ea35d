"""End-to-end: the event examples (examples/Events) and small event models, against
independent truths (tests/golden/hybrid.py: closed forms between events, event times
by formula or root finding) and the event semantics of MLS chapter 8.

What must hold:
* BouncingBall: the first five impact times to 1e-6 s; the run ends at StopTime with
  the ball at rest (a modelled stop); without the rest threshold the event storm is
  stopped with a message naming the zero crossing (no hang);
* HalfWaveRectifier: the capacitor voltage to 1e-5 relative, over the whole run and
  after the initial charge;
* SampledDCMotor and SampledDCMotorC (the controller as a Modelica function and as an
  external C function): identical trajectories to 1e-12; the controller output changes
  only at the 1 ms sample instants; both match the exact sampled-data solution;
* the event corner cases: simultaneous events, an event at the start time, an event at
  an output point, a `when initial()` that fires once, reinit of a dependent state.
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import EXAMPLES, mdlc
from golden import hybrid
from lti_truth import simulate_text

EVENTS = EXAMPLES / "Events"


def event_rows(res) -> np.ndarray:
    """Indices j where rows j and j+1 share their time (the two rows of an event)."""
    return np.nonzero(np.diff(res.time) == 0)[0]


# --------------------------------------------------------------------------- bouncing ball

@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    from mdlc.resultfile import read_csv
    out = tmp_path_factory.mktemp("ball") / "ball.csv"
    proc = mdlc("simulate", EVENTS / "BouncingBall.mdl", "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    return read_csv(out)


def test_bouncing_ball_impact_times(ball):
    exact = hybrid.bouncing_ball_impacts(h0=1.0, e=0.8, g=9.81, v_rest=0.01)
    rows = [j for j in event_rows(ball) if ball["impacts"][j + 1] == ball["impacts"][j] + 1]
    times = ball.time[rows]
    assert len(times) == len(exact) == 29
    errors = np.abs(times[:5] - [i.time for i in exact[:5]])
    assert np.max(errors) < 1e-6, errors
    # the rebound: v jumps from v_before to -e*v_before at each impact
    j = rows[0]
    assert ball["v"][j] == pytest.approx(exact[0].v_before, rel=1e-7)
    assert ball["v"][j + 1] == pytest.approx(exact[0].v_after, rel=1e-7)


def test_bouncing_ball_comes_to_rest(ball):
    exact = hybrid.bouncing_ball_impacts()
    assert ball.time[-1] == pytest.approx(5.0)  # the run is not cut short
    rest = ball.time > exact[-1].time + 1e-6
    assert np.all(ball["resting"][rest] == 1)
    assert np.all(ball["v"][rest] == 0)
    assert np.max(np.abs(ball["h"][rest])) < 1e-9
    assert np.all(ball["impacts"][rest] == len(exact))


def test_bouncing_ball_trajectory(ball):
    """h and v against the parabolas, away from the impacts (where a shift of the
    event by the integration error is a jump in v)."""
    t = ball.time
    impacts = np.array([i.time for i in hybrid.bouncing_ball_impacts()])
    far = np.min(np.abs(t[:, None] - impacts[None, :]), axis=1) > 1e-6
    tt, ref = hybrid.bouncing_ball_exact(t[far])
    grid = ~np.isin(tt, impacts)  # drop the truth's own event rows
    assert np.array_equal(tt[grid], t[far])
    assert np.max(np.abs(ball["h"][far] - ref["h"][grid])) < 1e-7
    assert np.max(np.abs(ball["v"][far] - ref["v"][grid])) < 1e-6


def test_bouncing_ball_without_rest_stops_the_event_storm(tmp_path):
    """With vRest = 0 the ideal ball bounces infinitely often before t = 4.06 s: the
    simulator must stop with a message naming the zero crossing, not hang."""
    out = tmp_path / "zeno.csv"
    proc = mdlc("simulate", EVENTS / "BouncingBall.mdl", "--quiet", "--param", "vRest=0",
                "--output", out)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "h < 0" in proc.stderr
    from mdlc.resultfile import read_csv
    res = read_csv(out)  # the rows up to the storm are kept
    # ideally the bounces accumulate at t = t1 (1 + e)/(1 - e) = 4.0567 s; once the
    # rebounds are as small as the integration error (~1e-8 m/s) the numerical ball
    # drifts from that by a few ms
    t_inf = hybrid.bouncing_ball_impacts()[0].time * 1.8 / 0.2
    assert res["impacts"][-1] > 40
    assert t_inf - 0.05 < res.time[-1] < t_inf + 0.02


# --------------------------------------------------------------------------- rectifier

@pytest.fixture(scope="module")
def rectifier(tmp_path_factory):
    from mdlc.resultfile import read_csv
    out = tmp_path_factory.mktemp("rect") / "rect.csv"
    proc = mdlc("simulate", EVENTS / "HalfWaveRectifier.mdl", "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    return read_csv(out)


def _at_result_times(fn, res, window: float = 1e-9):
    """The truth at the result's rows, one value per row. At a result event (two rows
    at one time) the first row takes the truth's left limit, the second its right
    limit, of a truth event within `window` (the CSV's 15 digits may round a sample
    instant by an ulp)."""
    times, ref = fn(res.time)
    first = np.concatenate([np.diff(res.time) == 0, [False]])
    second = np.concatenate([[False], np.diff(res.time) == 0])
    idx = np.searchsorted(times, res.time, side="left")
    idx = np.where(first, np.searchsorted(times, res.time - window, side="left"), idx)
    idx = np.where(second, np.searchsorted(times, res.time + window, side="right") - 1, idx)
    return {k: v[idx] for k, v in ref.items()}


def test_rectifier_capacitor_voltage(rectifier):
    ref = _at_result_times(hybrid.half_wave_rectifier_exact, rectifier)
    vc, exact = rectifier["C.v"], ref["C.v"]
    scale = np.max(np.abs(exact))
    whole = np.max(np.abs(vc - exact)) / scale
    settled = rectifier.time > 0.02  # after the first charge through the diode
    late = np.max(np.abs(vc[settled] - exact[settled])) / scale
    assert whole < 1e-5, whole
    assert late < 1e-5, late
    # the currents: the diode current is continuous through the switchings (s form)
    i_err = np.max(np.abs(rectifier["D.i"] - ref["D.i"])) / np.max(np.abs(ref["D.i"]))
    assert i_err < 1e-4, i_err


def test_rectifier_switching_times(rectifier):
    """The diode switches (the rows of an event) where the closed form says."""
    segs = hybrid.Rectifier().segments(0.1)
    exact = np.array([s[0] for s in segs[1:]])
    rows = event_rows(rectifier)
    switched = [j for j in rows if rectifier["D.off"][j] != rectifier["D.off"][j + 1]]
    times = rectifier.time[switched]
    assert len(times) == len(exact)
    assert np.max(np.abs(times - exact)) < 1e-7


# --------------------------------------------------------------------------- sampled DC motor

@pytest.fixture(scope="module")
def motors(tmp_path_factory):
    from mdlc.resultfile import read_csv
    tmp = tmp_path_factory.mktemp("motor")
    out = {}
    for name in ("SampledDCMotor", "SampledDCMotorC"):
        path = tmp / f"{name}.csv"
        proc = mdlc("simulate", EVENTS / f"{name}.mdl", "--quiet", "--output", path)
        assert proc.returncode == 0, proc.stderr
        out[name] = read_csv(path)
    return out


def test_sampled_motor_variants_identical(motors):
    a, b = motors["SampledDCMotor"], motors["SampledDCMotorC"]
    assert np.array_equal(a.time, b.time)
    common = [n for n in a.names if n in b.names]
    assert {"J.phi", "J.w", "L.i", "controller.y"} <= set(common)
    for name in common:
        scale = max(np.max(np.abs(a[name])), 1e-300)
        assert np.max(np.abs(a[name] - b[name])) <= 1e-12 * max(scale, 1.0), name


def test_sampled_motor_controller_changes_only_at_sample_instants(motors):
    res = motors["SampledDCMotor"]
    y = res["controller.y"]
    changed = np.nonzero(np.diff(y) != 0)[0]
    assert changed.size > 100  # it does act
    # every change is between the two rows of an event at a multiple of 1 ms
    assert np.all(res.time[changed] == res.time[changed + 1])
    n = res.time[changed] / 1e-3
    assert np.max(np.abs(n - np.round(n))) < 1e-9
    # the output points coincide with the samples: one row at an instant where nothing
    # changed, two (before, after) where the output jumped, never a third grid row
    counts = np.array([np.count_nonzero(np.abs(res.time - k * 1e-3) < 1e-12)
                       for k in range(1, 501)])
    assert np.all((counts == 1) | (counts == 2))
    jumped = np.round(res.time[changed] / 1e-3).astype(int)
    assert np.all(counts[jumped - 1] == 2)


def test_sampled_motor_matches_exact_sampled_solution(motors):
    """The truth: the plant's matrix exponential between samples, the PD law in Python.
    Tolerance: the simulator runs at tolerance 1e-10 per step (and restarts at every
    sample); the controller feeds the sampled position back with gains kp = 20 and
    kd/Ts = 500 V/rad, which amplify a state error by up to a few hundred in the
    output, so 1e-8 of each signal's range (measured: 2e-11)."""
    for name, res in motors.items():
        ref = _at_result_times(hybrid.sampled_dc_motor_exact, res)
        for sig in ("J.phi", "J.w", "L.i", "controller.y", "limiter.y"):
            err = np.max(np.abs(res[sig] - ref[sig])) / np.max(np.abs(ref[sig]))
            assert err < 1e-8, (name, sig, err)


# --------------------------------------------------------------------------- corner cases

SIMULTANEOUS = """model Simultaneous
  Real x(start = -0.5, fixed = true) "crosses 0 at t = 0.5";
  Integer a(start = 0) "time event at 0.5";
  Integer b(start = 0) "samples at 0.25, 0.5, 0.75";
  Integer c(start = 0) "state event at 0.5";
  Real z(start = 1, fixed = true) "reinit at 0.5";
equation
  der(x) = 1;
  der(z) = -z;
  when time >= 0.5 then
    a = pre(a) + 1;
  end when;
  when sample(0.25, 0.25) then
    b = pre(b) + 1;
  end when;
  when x > 0 then
    c = pre(c) + 1;
    reinit(z, 10);
  end when;
  annotation(experiment(StopTime = 0.9, Interval = 0.1, Tolerance = 1e-10));
end Simultaneous;
"""


def test_simultaneous_events(tmp_path):
    res = simulate_text(tmp_path, SIMULTANEOUS)
    assert res["a"][-1] == 1 and res["b"][-1] == 3 and res["c"][-1] == 1
    t = res.time
    for name in ("a", "c"):
        j = np.nonzero(np.diff(res[name]) != 0)[0]
        assert j.size == 1 and t[j[0]] == t[j[0] + 1]
        assert abs(t[j[0]] - 0.5) < 1e-9
    # the jumps of b: at its three instants, the one at 0.5 in the same event as a's
    jb = np.nonzero(np.diff(res["b"]) != 0)[0]
    assert np.allclose(t[jb], [0.25, 0.5, 0.75], atol=1e-12)
    # z = e^-t until the reinit, then 10 e^-(t - 0.5)
    after = t > 0.5 + 1e-9
    assert np.allclose(res["z"][~after & (t < 0.5 - 1e-9)], np.exp(-t[~after & (t < 0.5 - 1e-9)]),
                       rtol=1e-8)
    assert np.allclose(res["z"][after], 10 * np.exp(-(t[after] - 0.5)), rtol=1e-7)


AT_START = """model AtStart
  Blocks.Step step(height = 2, startTime = 0) "steps at the start time";
  Integer fired(start = 0) "a sample at the start, or initial()";
  Integer both(start = 0) "initial() and a sample at the start, as a vector";
  Integer notFired(start = 0) "a condition true from the start never becomes true";
  Integer crossed(start = 0) "a state event leaving 0 at the start";
  Real x(start = 0, fixed = true);
equation
  der(x) = 1;
  when sample(0, 0.5) or initial() then
    fired = pre(fired) + 1;
  end when;
  when {initial(), sample(0, 0.5)} then
    both = pre(both) + 1;
  end when;
  when time >= 0 then
    notFired = pre(notFired) + 1;
  end when;
  when x > 0 then
    crossed = pre(crossed) + 1;
  end when;
  annotation(experiment(StopTime = 0.7, Interval = 0.1));
end AtStart;
"""


def test_event_at_start_time(tmp_path):
    res = simulate_text(tmp_path, AT_START)
    assert res.time[0] == 0
    assert np.all(res["step.y"] == 2)  # the step is already taken at t = 0
    # MLS 8.6: only `when initial()` or `when {..., initial(), ...}` is active during
    # the initialization. `sample(0, 0.5) or initial()` is not, and it is true there
    # (initial()), so it does not become true at the start: only the sample at 0.5
    before = np.nonzero(res.time < 0.5)[0][-1]
    assert res["fired"][before] == 0 and res["fired"][-1] == 1
    # the vector form: initial() during the initialization, then the sample at the
    # start time becomes true right after it, then the one at 0.5
    assert res["both"][0] == 2 and res["both"][before] == 2 and res["both"][-1] == 3
    # MLS 8.6: a when-condition already true at the start does not fire
    assert np.all(res["notFired"] == 0)
    # x > 0 becomes true right after the start: it fires once
    assert res["crossed"][-1] == 1
    j = np.nonzero(np.diff(res["crossed"]) != 0)[0]
    assert res.time[j[0]] < 1e-6


AT_OUTPUT = """model AtOutput
  Real y(start = 0, fixed = true);
  discrete Real u(start = 1) "set by a time event at 0.5";
  Real z(start = 0, fixed = true);
  discrete Real w(start = 1) "set by a state event (a relation on time) at 0.3";
equation
  der(y) = u;
  der(z) = w;
  when sample(0.5, 10) then
    u = -1;
  end when;
  when time >= 0.3 then
    w = -1;
  end when;
  annotation(experiment(StopTime = 1, Interval = 0.1, Tolerance = 1e-10));
end AtOutput;
"""


def test_event_exactly_at_output_point(tmp_path):
    res = simulate_text(tmp_path, AT_OUTPUT)
    # the time event is hit exactly: two rows at 0.5 (before, after), no third grid row
    at = np.nonzero(res.time == 0.5)[0]
    assert at.size == 2
    assert res["u"][at[0]] == 1 and res["u"][at[1]] == -1
    assert res["y"][at[0]] == pytest.approx(0.5, abs=1e-12)
    assert res["y"][-1] == pytest.approx(0.0, abs=1e-9)
    # the state event is located to 1e-12 s; the grid row at 0.3 is the left limit
    near = np.nonzero(np.abs(res.time - 0.3) <= 1e-12)[0]
    assert 2 <= near.size <= 3
    assert res["w"][near[0]] == 1 and res["w"][near[-1]] == -1
    assert res["z"][-1] == pytest.approx(0.3 - 0.7, abs=1e-9)
    # the grid itself is kept
    grid = np.round(np.arange(11) * 0.1, 12)
    assert set(grid) <= set(np.round(res.time, 12))


WHEN_INITIAL = """model WhenInitial
  Real x(start = 3, fixed = true);
  Integer count(start = 0);
  discrete Real x0(start = 0) "x at the start";
equation
  der(x) = -x;
  when initial() then
    count = pre(count) + 1;
    x0 = x;
  end when;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end WhenInitial;
"""


def test_when_initial_fires_once(tmp_path):
    res = simulate_text(tmp_path, WHEN_INITIAL)
    assert np.all(res["count"] == 1)
    assert np.all(res["x0"] == 3)
    assert event_rows(res).size == 0  # no event after the start


REINIT_DEPENDENT = """model ReinitDependent
  Electrical.Capacitor C1(C = 1, v(start = 1, fixed = true));
  Electrical.Capacitor C2(C = 1);
  Electrical.Resistor R(R = 1);
  Electrical.Ground ground;
equation
  connect(C1.p, C2.p);
  connect(C1.p, R.p);
  connect(C1.n, ground.p);
  connect(C2.n, ground.p);
  connect(R.n, ground.p);
  when time >= 0.5 then
    reinit(C2.v, 0.2);
  end when;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end ReinitDependent;
"""


def test_reinit_of_a_dependent_state(tmp_path):
    """The parallel capacitors share one state; whichever voltage the normal tree made
    dependent, a reinit of it is either a positioned error naming it or handled (both
    voltages jump to 0.2 and decay with tau = R (C1 + C2))."""
    model = tmp_path / "ReinitDependent.mdl"
    model.write_text(REINIT_DEPENDENT)
    out = tmp_path / "r.csv"
    proc = mdlc("simulate", model, "--quiet", "--output", out)
    if proc.returncode != 0:
        assert proc.returncode == 1
        assert "Traceback" not in proc.stderr
        assert "C2.v" in proc.stderr
        assert re.search(r"ReinitDependent\.mdl:\d+:\d+", proc.stderr), proc.stderr
        return
    from mdlc.resultfile import read_csv
    res = read_csv(out)
    t = res.time
    after = t > 0.5 + 1e-9
    assert np.allclose(res["C1.v"], res["C2.v"], atol=1e-9)
    assert np.allclose(res["C2.v"][after], 0.2 * np.exp(-(t[after] - 0.5) / 2), rtol=1e-5)


# --------------------------------------------------------------------------- stdlib classes

SWITCHES = """model Switches
  Blocks.BooleanStep closeAt(startTime = 0.2) "false, then true from 0.2 s on";
  Electrical.ConstantVoltage source(V = 10);
  Electrical.IdealClosingSwitch closing;
  Electrical.Resistor R1(R = 100);
  Electrical.Capacitor C1(C = 1e-3, v(start = 0, fixed = true));
  Electrical.IdealOpeningSwitch opening;
  Electrical.Resistor R2(R = 100);
  Electrical.Capacitor C2(C = 1e-3, v(start = 0, fixed = true));
  Electrical.Ground ground;
  Blocks.Sine sine(amplitude = 2, f = 1);
  Blocks.Limiter limiter(uMax = 1.5, uMin = -0.5);
  Blocks.Integrator integrator;
equation
  connect(closeAt.y, closing.control);
  connect(closeAt.y, opening.control);
  connect(source.p, closing.p);
  connect(closing.n, R1.p);
  connect(R1.n, C1.p);
  connect(C1.n, ground.p);
  connect(source.p, opening.p);
  connect(opening.n, R2.p);
  connect(R2.n, C2.p);
  connect(C2.n, ground.p);
  connect(source.n, ground.p);
  connect(sine.y, limiter.u);
  connect(limiter.y, integrator.u);
  annotation(experiment(StopTime = 1, Interval = 1e-3, Tolerance = 1e-10));
end Switches;
"""


def _rc_switched(t, t_switch, tau_before, tau_after, V=10.0):
    """An RC charge from 0 whose time constant changes at t_switch."""
    t = np.asarray(t, float)
    v_switch = V * (1 - np.exp(-t_switch / tau_before))
    return np.where(t <= t_switch, V * (1 - np.exp(-t / tau_before)),
                    V - (V - v_switch) * np.exp(-(t - t_switch) / tau_after))


@pytest.fixture(scope="module")
def switches(tmp_path_factory):
    return simulate_text(tmp_path_factory.mktemp("switches"), SWITCHES)


def test_ideal_switches(switches):
    """Closed: Ron = 1e-5 in series with R; open: the conductance Goff = 1e-5 in
    series with R (the MSL's defaults), so tau = (R + Ron) C or (R + 1/Goff) C."""
    r = switches
    tau_on, tau_off = (100 + 1e-5) * 1e-3, (100 + 1e5) * 1e-3
    assert np.max(np.abs(r["C1.v"] - _rc_switched(r.time, 0.2, tau_off, tau_on))) < 1e-6
    assert np.max(np.abs(r["C2.v"] - _rc_switched(r.time, 0.2, tau_on, tau_off))) < 1e-6
    assert np.all(r["closing.off"][r.time < 0.2] == 1)
    assert np.all(r["opening.off"][r.time > 0.2 + 1e-9] == 1)


def test_limiter(switches):
    """integrator.y = the integral of clip(2 sin(2 pi t), -0.5, 1.5), by quadrature
    between the four crossing times (known in closed form)."""
    from scipy.integrate import quad
    r = switches
    a, b = np.arcsin(0.75) / (2 * np.pi), np.arcsin(0.25) / (2 * np.pi)
    kinks = [a, 0.5 - a, 0.5 + b, 1 - b]

    def clipped(s):
        return min(max(2 * np.sin(2 * np.pi * s), -0.5), 1.5)
    t = np.unique(r.time)
    pieces = [quad(clipped, t0, t1, points=[k for k in kinks if t0 < k < t1] or None,
                   epsabs=1e-14, epsrel=1e-13)[0] for t0, t1 in zip(t[:-1], t[1:])]
    exact = np.concatenate([[0.0], np.cumsum(pieces)])
    y = np.interp(t, r.time, r["integrator.y"])
    assert np.max(np.abs(y - exact)) < 1e-8
    # (the left limit at an event may overshoot by the location error of 1e-12 s)
    assert abs(np.max(r["limiter.y"]) - 1.5) < 1e-9 and abs(np.min(r["limiter.y"]) + 0.5) < 1e-9
    # four limiter events: the kinks, located to 1e-9 s
    ev = r.time[event_rows(r)]
    for k in kinks:
        assert np.min(np.abs(ev - k)) < 1e-9


DIODE = """model DiodeCircuit
  Electrical.SineVoltage source(V = 2, f = 50);
  Electrical.Resistor R(R = 100);
  Electrical.Diode D(Maxexp = 5) "linear continuation above 5 Vt = 0.2 V";
  Electrical.Ground ground;
equation
  connect(source.p, R.p);
  connect(R.n, D.p);
  connect(D.n, ground.p);
  connect(source.n, ground.p);
  annotation(experiment(StopTime = 0.04, Interval = 1e-4));
end DiodeCircuit;
"""


def test_diode_characteristic(tmp_path):
    """At every row the diode voltage solves vs = R i(vD) + vD (brentq on the MSL's
    characteristic with the linear continuation above Maxexp)."""
    from scipy.optimize import brentq
    r = simulate_text(tmp_path, DIODE)
    ids, vt, maxexp, rp = 1e-6, 0.04, 5.0, 1e8

    def current(v):
        if v / vt > maxexp:
            return ids * (np.exp(maxexp) * (1 + v / vt - maxexp) - 1) + v / rp
        return ids * (np.exp(v / vt) - 1) + v / rp
    vs = 2 * np.sin(2 * np.pi * 50 * r.time)
    exact = np.array([brentq(lambda v: s - 100 * current(v) - v, -3, 3, xtol=1e-15) for s in vs])
    assert np.max(np.abs(r["D.v"] - exact)) < 1e-9
    assert np.max(r["D.v"]) > 0.2  # the linear continuation is used
    assert np.max(np.abs(r["D.i"] - [current(v) for v in exact])) < 1e-9


SAMPLED = """model Sampled
  Blocks.Sine sine(amplitude = 2, f = 1);
  Blocks.ZeroOrderHold hold(samplePeriod = 0.05);
  Blocks.SampledPI pi(k = 2, T = 0.5, samplePeriod = 0.05, startTime = 0.1);
equation
  connect(sine.y, hold.u);
  connect(sine.y, pi.u);
  annotation(experiment(StopTime = 1, Interval = 0.01));
end Sampled;
"""


def _sample_index(res, Ts, start=0.0):
    """For each row, the index of the last sample at or before it (the first row of an
    event pair still sees the previous sample); -1 before the first sample."""
    n = np.maximum(np.floor((res.time - start) / Ts + 1e-9).astype(int), -1)
    at_sample = (n >= 0) & (np.abs(res.time - (start + n * Ts)) < 1e-9)
    first = np.concatenate([np.diff(res.time) == 0, [False]])
    return n - (first & at_sample)


def test_zero_order_hold_and_sampled_pi(tmp_path):
    r = simulate_text(tmp_path, SAMPLED)
    Ts = 0.05
    # the hold: u at the last sample k*Ts (fired at the start by initial())
    k = _sample_index(r, Ts)
    assert np.max(np.abs(r["hold.y"] - 2 * np.sin(2 * np.pi * k * Ts))) < 1e-12
    # the PI: at t = 0 (initial()) and at 0.1 + n*Ts: x += u Ts/T, y = k (u + x)
    instants = [0.0] + [0.1 + n * Ts for n in range(int(0.9 / Ts) + 1) if 0.1 + n * Ts <= 1 + 1e-12]
    x, ys = 0.0, []
    for t in instants:
        u = 2 * np.sin(2 * np.pi * t)
        x += u * Ts / 0.5
        ys.append(2 * (u + x))
    n = _sample_index(r, Ts, start=0.1)  # -1 before 0.1: the value from t = 0
    expected = np.array(ys)[n + 1]
    assert np.max(np.abs(r["pi.y"] - expected)) < 1e-12


# --------------------------------------------------------------------------- end stop

def test_mass_on_end_stop(tmp_path):
    """MassOnEndStop against the gap law integrated by SciPy piece by piece: the same
    27 contact changes (to 1e-6 s), the trajectory to 1e-5 of its range, and the
    final rest against the stop at the static deflection F/c (exact)."""
    from mdlc.resultfile import read_csv
    out = tmp_path / "stop.csv"
    proc = mdlc("simulate", EVENTS / "MassOnEndStop.mdl", "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    r = read_csv(out)
    p = hybrid.EndStop()
    _, contacts = hybrid.end_stop_run(8.0, p)
    rows = [j for j in event_rows(r) if r["stop.contact"][j] != r["stop.contact"][j + 1]]
    assert len(rows) == len(contacts) == 27
    assert np.max(np.abs(r.time[rows] - [c[0] for c in contacts])) < 1e-6
    assert [bool(r["stop.contact"][j + 1]) for j in rows] == [c[1] for c in contacts]
    ref = _at_result_times(hybrid.mass_on_end_stop_exact, r)
    for sig in ("mass.s", "mass.v", "stop.f"):
        err = np.max(np.abs(r[sig] - ref[sig])) / np.max(np.abs(ref[sig]))
        assert err < 1e-5, (sig, err)
    assert r["mass.s"][-1] == pytest.approx(p.s_stop + p.F / p.c, abs=1e-9)
    assert r["mass.v"][-1] == pytest.approx(0.0, abs=1e-8)
    # the stop never pulls
    assert np.max(r["stop.f"]) <= 1e-12


# --------------------------------------------------------------------------- sanitizers

@pytest.mark.parametrize("name", ["BouncingBall", "HalfWaveRectifier", "SampledDCMotorC",
                                  "MassOnEndStop"])
def test_event_examples_are_sanitizer_clean(name, tmp_path):
    """The generated event code (zero crossings, event iteration, time events, an
    external C function) runs clean under AddressSanitizer and UBSan."""
    import os
    import subprocess
    from mdlc.build import build_executable
    from mdlc.driver import compile_model, load
    san = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer",
           "-fno-sanitize-recover=all", "-O1", "-g"]
    c = compile_model(load(str(EVENTS / f"{name}.mdl")))
    exe = build_executable(c.sources, tmp_path / "sim", extra_flags=san)
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    out = tmp_path / "out.csv"
    proc = subprocess.run([str(exe), "--quiet", "--output", str(out)],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "runtime error" not in proc.stderr and "Sanitizer" not in proc.stderr
    assert out.stat().st_size > 0


KNEE = """model Knee
  Electrical.ConstantVoltage forward(V = 5);
  Electrical.Resistor R1(R = 100);
  Electrical.IdealDiode D1(Vknee = 0.7);
  Electrical.ConstantVoltage reverse(V = -5);
  Electrical.Resistor R2(R = 100);
  Electrical.IdealDiode D2(Vknee = 0.7);
  Electrical.Ground ground;
equation
  connect(forward.p, R1.p);
  connect(R1.n, D1.p);
  connect(D1.n, ground.p);
  connect(forward.n, ground.p);
  connect(reverse.p, R2.p);
  connect(R2.n, D2.p);
  connect(D2.n, ground.p);
  connect(reverse.n, ground.p);
  annotation(experiment(StopTime = 0.1, Interval = 0.01));
end Knee;
"""


def test_ideal_diode_knee_voltage(tmp_path):
    """Conducting: v = Vknee + Ron (i - Goff Vknee); blocking: i = Goff v. With the
    series resistor both are linear equations, solved here by hand."""
    r = simulate_text(tmp_path, KNEE)
    ron, goff, vk, R = 1e-5, 1e-5, 0.7, 100.0
    # forward: 5 = R i + v, v = vk + ron (i - goff vk)
    i1 = (5 - vk + ron * goff * vk) / (R + ron)
    assert np.allclose(r["D1.i"], i1, rtol=1e-12) and np.all(r["D1.off"] == 0)
    assert np.allclose(r["D1.v"], 5 - R * i1, rtol=1e-12)
    # reverse: -5 = R i + v, i = goff v
    v2 = -5 / (1 + R * goff)
    assert np.allclose(r["D2.v"], v2, rtol=1e-12) and np.all(r["D2.off"] == 1)
    assert np.allclose(r["D2.i"], goff * v2, rtol=1e-12)
