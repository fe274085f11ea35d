"""Blocks stdlib: every block's equation, checked numerically on a simulated diagram with
inputs whose responses are known in closed form."""
from __future__ import annotations

import numpy as np
import pytest

from stdlib_bench import close, integrates, run_bench

BENCH = """model BlocksBench
  Blocks.Constant const(k = 2.5);
  Blocks.Step step(height = 3, offset = 1, startTime = 0.5);
  Blocks.Sine sine(amplitude = 2, f = 1.5, phase = 0.3, offset = 0.5, startTime = 0.2);
  Blocks.Ramp ramp(height = 4, duration = 1, offset = -1, startTime = 0.5);
  Blocks.Gain gain(k = -2);
  Blocks.Add add(k1 = 2, k2 = -3);
  Blocks.Feedback feedback;
  Blocks.Product product;
  Blocks.Integrator integrator(k = 2, y_start = 1);
  Blocks.FirstOrder firstOrder(k = 3, T = 0.4, y_start = 0.5);
  Blocks.PI pi(k = 2, T = 0.25);
  Blocks.PID pid(k = 1.5, Ti = 0.5, Td = 0.2, Nd = 5);
  Blocks.TransferFunction tf(b = {2}, a = {0.5, 1});
equation
  connect(sine.y, gain.u);
  connect(step.y, add.u1);
  connect(ramp.y, add.u2);
  connect(step.y, feedback.u1);
  connect(const.y, feedback.u2);
  connect(sine.y, product.u1);
  connect(ramp.y, product.u2);
  connect(step.y, integrator.u);
  connect(step.y, firstOrder.u);
  connect(step.y, pi.u);
  connect(step.y, pid.u);
  connect(step.y, tf.u);
  annotation(experiment(StopTime = 2, Interval = 1e-3));
end BlocksBench;
"""


@pytest.fixture(scope="module")
def r(tmp_path_factory):
    return run_bench(tmp_path_factory.mktemp("blocks"), BENCH)


def _after(t, t0):
    return np.where(t < t0, 0.0, t - t0)


def test_sources(r):
    # the switching instants are events (two CSV rows, just before and after,
    # within the root-finding tolerance): compare the other rows
    keep = (np.abs(r.time - 0.5) > 1e-9) & (np.abs(r.time - 0.2) > 1e-9)
    t = r.time[keep]
    assert close(r["const.y"][keep], 2.5 + 0 * t)
    assert close(r["step.y"][keep], np.where(t < 0.5, 1, 4))
    assert close(r["sine.y"][keep], 0.5 + np.where(t < 0.2, 0, 2 * np.sin(
        2 * np.pi * 1.5 * (t - 0.2) + 0.3)))
    assert close(r["ramp.y"][keep], -1 + 4 * np.clip((t - 0.5) / 1, 0, 1))


def test_math_blocks(r):
    assert close(r["gain.y"], -2 * r["sine.y"])
    assert close(r["add.y"], 2 * r["step.y"] - 3 * r["ramp.y"])
    assert close(r["feedback.y"], r["step.y"] - 2.5)
    assert close(r["product.y"], r["sine.y"] * r["ramp.y"])


def test_integrator(r):
    t = r.time
    assert close(r["integrator.y"], 1 + 2 * (1 * t + 3 * _after(t, 0.5)), 1e-8)


def test_first_order(r):
    """3 step responses: from y_start towards k*u with time constant T."""
    t = r.time
    y1 = 3 + (0.5 - 3) * np.exp(-t / 0.4)  # u = 1 until 0.5
    y05 = 3 + (0.5 - 3) * np.exp(-0.5 / 0.4)
    y2 = 12 + (y05 - 12) * np.exp(-_after(t, 0.5) / 0.4)
    assert close(r["firstOrder.y"], np.where(t < 0.5, y1, y2), 1e-7)


def test_pi(r):
    t = r.time
    x = (t + 3 * _after(t, 0.5)) / 0.25
    assert close(r["pi.x"], x, 1e-8)
    assert close(r["pi.y"], 2 * (x + r["step.y"]))


def test_pid(r):
    """y = k (u + x_I + Nd (u - x_D)) with der(x_I) = u/Ti, der(x_D) = (u - x_D) Nd/Td."""
    t, u = r.time, r["step.y"]
    xi = (t + 3 * _after(t, 0.5)) / 0.5
    a = 5 / 0.2
    xd05 = 1 - np.exp(-a * 0.5)
    xd = np.where(t < 0.5, 1 - np.exp(-a * t), 4 + (xd05 - 4) * np.exp(-a * _after(t, 0.5)))
    assert close(r["pid.x_I"], xi, 1e-8)
    assert close(r["pid.x_D"], xd, 1e-7)
    assert close(r["pid.y"], 1.5 * (u + xi + 5 * (u - xd)), 1e-7)


def test_transfer_function_first_order(r):
    """2/(0.5 s + 1): the same as a FirstOrder with k = 2, T = 0.5, y(0) = 0."""
    t = r.time
    y05 = 2 * (1 - np.exp(-0.5 / 0.5))
    y = np.where(t < 0.5, 2 * (1 - np.exp(-t / 0.5)),
                 8 + (y05 - 8) * np.exp(-_after(t, 0.5) / 0.5))
    assert close(r["tf.y"], y, 1e-7)
    assert close(0.5 * r["der(tf.x[1])"] + r["tf.x[1]"], r["step.y"])
