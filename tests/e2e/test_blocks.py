"""End-to-end: block diagrams (directed signals), transfer functions, PID, algebraic
loops through blocks, and the causality errors of signal connections."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as sg

from conftest import mdlc
from lti_truth import check_json, lti_response, peak_error, simulate_text

BLOCKS = """model BlockDiagram
  Blocks.Step step(height = 2, startTime = 0.1);
  Blocks.TransferFunction tf(b = {1, 3}, a = {1, 2, 5});
  Blocks.TransferFunction proper(b = {0.5, 1, 4}, a = {1, 2, 5});
  Blocks.TransferFunction static(b = {4}, a = {2});
  Blocks.PID pid(k = 2, Ti = 0.5, Td = 0.1, Nd = 10);
equation
  connect(step.y, tf.u);
  connect(step.y, proper.u);
  connect(step.y, static.u);
  connect(step.y, pid.u);
  annotation(experiment(StopTime = 3, Interval = 1e-3));
end BlockDiagram;
"""


@pytest.fixture(scope="module")
def diagram(tmp_path_factory):
    return simulate_text(tmp_path_factory.mktemp("blocks"), BLOCKS, "--tolerance", "1e-11")


def _step_response(num, den, t, t0=0.1, height=2.0):
    """Exact response to height*step(t - t0) of num(s)/den(s), from its own state space."""
    # the step is an event: two CSV rows at t0, the first is the left limit
    t = np.where(np.r_[t[1:] == t[:-1], False], t - 1e-12, t)
    A, B, C, D = sg.tf2ss(num, den)
    x = lti_response(A, B[:, 0], np.zeros(A.shape[0]), t, [(0.0, 0.0), (t0, height)])
    u = np.where(t < t0, 0.0, height)
    return x @ C[0] + D[0, 0] * u


def test_transfer_function_states_and_response(diagram):
    r = diagram
    assert peak_error(r["tf.y"], _step_response([1, 3], [1, 2, 5], r.time)) < 1e-6
    assert peak_error(r["proper.y"], _step_response([0.5, 1, 4], [1, 2, 5], r.time)) < 1e-6
    # controllable canonical form: x[2] = z with a(s) z = u, x[1] = der(x[2])
    assert np.allclose(r["tf.x[1]"], r["der(tf.x[2])"], atol=1e-9)
    assert np.allclose(r["tf.y"], r["tf.x[1]"] + 3 * r["tf.x[2]"], atol=1e-9)
    # no states: y = (b/a) u
    assert np.allclose(r["static.y"], 2 * r["step.y"], atol=1e-12)


def test_pid_step_response(diagram):
    """PID = k (1 + 1/(Ti s) + Td s/(Td/Nd s + 1))."""
    k, ti, td, nd = 2, 0.5, 0.1, 10
    num = k * np.polyadd(np.polyadd(np.polymul([ti, 0], [td / nd, 1]), [td / nd, 1]),
                         [ti * td, 0, 0])
    den = np.polymul([ti, 0], [td / nd, 1])
    exact = _step_response(num, den, diagram.time)
    assert peak_error(diagram["pid.y"], exact) < 1e-6


def test_transfer_function_states_in_check():
    from pathlib import Path
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "BlockDiagram.mdl"
        p.write_text(BLOCKS)
        s = check_json(p)
    assert s["states"] == ["tf.x[1]", "tf.x[2]", "proper.x[1]", "proper.x[2]", "pid.x_I",
                           "pid.x_D"]


LOOP = """model SignalLoop
  Blocks.Sine source(amplitude = 3, f = 2);
  Blocks.Feedback feedback;
  Blocks.Gain gain(k = 4);
  Blocks.Product square;
  Blocks.Add sum(k1 = 1, k2 = -0.1);
  Blocks.Integrator integrator(k = 1);
equation
  connect(source.y, feedback.u1);
  connect(feedback.y, gain.u);
  connect(gain.y, sum.u1);
  connect(sum.y, feedback.u2);
  connect(gain.y, square.u1);
  connect(gain.y, square.u2);
  connect(square.y, sum.u2);
  connect(sum.y, integrator.u);
  annotation(experiment(StopTime = 1, Interval = 1e-3));
end SignalLoop;
"""


def test_algebraic_loop_through_blocks_is_a_newton_block(tmp_path):
    """y = sum.y closes the loop without dynamics: e = u - y, g = 4 e, y = g - 0.1 g^2,
    a nonlinear algebraic loop solved by Newton at every step."""
    path = tmp_path / "SignalLoop.mdl"
    path.write_text(LOOP)
    s = check_json(path)
    assert s["states"] == ["integrator.y"]
    assert len(s["algebraic_loops"]) == 1 and s["algebraic_loops"][0] >= 2
    r = simulate_text(tmp_path, LOOP, "--tolerance", "1e-10")
    u, y, g = r["source.y"], r["sum.y"], r["gain.y"]
    assert np.max(np.abs(g - 4 * (u - y))) < 1e-9
    assert np.max(np.abs(y - (g - 0.1 * g * g))) < 1e-9
    # Newton stays on the branch through y = 0 at u = 0: the smaller root of
    # 1.6 e^2 - 5 e + u = 0 for e = u - y
    e = (5 - np.sqrt(25 - 6.4 * u)) / 3.2
    assert np.max(np.abs((u - y) - e)) < 1e-9


def test_one_output_drives_several_inputs(diagram):
    for name in ("tf.u", "proper.u", "static.u", "pid.u"):
        assert np.array_equal(diagram[name], diagram["step.y"])


@pytest.mark.parametrize("text, message", [
    ("model E\n Blocks.Constant c1;\n Blocks.Constant c2;\n Blocks.Gain g;\nequation\n"
     " connect(c1.y, g.u);\n connect(c2.y, g.u);\nend E;",
     "two signal sources are connected together: 'c1.y' (output), 'c2.y' (output)"),
    ("model E\n Blocks.Gain g1;\n Blocks.Gain g2;\n Blocks.Constant c;\nequation\n"
     " connect(c.y, g1.u);\n connect(g1.y, g2.y);\nend E;",
     "two signal sources are connected together"),
    ("model E\n Blocks.Constant c;\n Blocks.Gain g;\n Blocks.Gain unused;\nequation\n"
     " connect(c.y, g.u);\nend E;",
     "input 'unused.u' is not connected"),
    ("model E\n Blocks.Gain g1;\n Blocks.Gain g2;\nequation\n connect(g1.u, g2.u);\nend E;",
     "connected only to other inputs"),
    ("model E\n Translational.Force force;\n Translational.Mass m;\nequation\n"
     " connect(force.flange, m.flange_a);\nend E;",
     "input 'force.f' is not connected"),
])
def test_signal_connection_errors(tmp_path, text, message):
    path = tmp_path / "E.mdl"
    path.write_text(text)
    proc = mdlc("check", path)
    assert proc.returncode == 1
    assert message in proc.stderr
    assert "E.mdl:" in proc.stderr  # with a position


def test_an_equation_may_give_an_input_its_value(tmp_path):
    path = tmp_path / "E.mdl"
    path.write_text("model E\n Blocks.Gain g(k = 3);\n Real y;\nequation\n g.u = time;\n"
                    " y = g.y;\nend E;")
    assert mdlc("check", path).returncode == 0


def test_composite_block_passes_its_input_inside(tmp_path):
    """Inside a composite block its own input is a source and its own output a sink."""
    text = ("block Twice\n Blocks.RealInput u;\n Blocks.RealOutput y;\n Blocks.Gain g1(k = 2);\n"
            " Blocks.Gain g2(k = 3);\nequation\n connect(u, g1.u);\n connect(g1.y, g2.u);\n"
            " connect(g2.y, y);\nend Twice;\n"
            "model Outer\n Blocks.Ramp ramp(height = 1, duration = 1);\n Twice twice;\n"
            " Blocks.Gain last(k = 1);\nequation\n connect(ramp.y, twice.u);\n"
            " connect(twice.y, last.u);\n annotation(experiment(StopTime = 1));\nend Outer;\n")
    path = tmp_path / "Outer.mdl"
    path.write_text(text)
    proc = mdlc("check", path, "--model", "Outer")
    assert proc.returncode == 0, proc.stderr
