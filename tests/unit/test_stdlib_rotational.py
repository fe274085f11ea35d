"""Rotational stdlib: every class's terminal equations and sign conventions, checked
numerically on one simulated test bench (a gear with a moving support among them)."""
from __future__ import annotations

import numpy as np
import pytest

from stdlib_bench import close, integrates, run_bench

BENCH = """model RotationalBench
  Rotational.TorqueStep step(stepTorque = 2, offsetTorque = 0.5, startTime = 0.5);
  Rotational.Inertia J1(J = 0.5, phi(start = 0, fixed = true), w(start = 0, fixed = true));
  Rotational.IdealGear gear(ratio = 3, useSupport = true);
  Rotational.Inertia J2(J = 2);
  Rotational.Inertia housing(J = 4, phi(start = 0, fixed = true), w(start = 0, fixed = true));
  Rotational.SpringDamper mount(c = 50, d = 2, phi_rel0 = 0.1);
  Rotational.Fixed ground(phi0 = 0.1);
  Rotational.Spring spring(c = 30, phi_rel0 = 0.2);
  Rotational.Damper damper(d = 0.8);
  Rotational.Inertia J3(J = 1, phi(start = 0.2, fixed = true), w(start = 0, fixed = true));
  Rotational.ConstantTorque brake(tau_constant = -0.3);
  Blocks.Sine sine(amplitude = 1, f = 2);
  Rotational.Torque torque(useSupport = true);
  Rotational.Inertia J4(J = 0.25, phi(start = 0, fixed = true), w(start = 0, fixed = true));
  Rotational.AngleSensor angle;
  Rotational.SpeedSensor speed;
  Rotational.TorqueSensor torqueSensor;
equation
  connect(step.flange, J1.flange_a);
  connect(J1.flange_b, gear.flange_a);
  connect(gear.flange_b, J2.flange_a);
  connect(gear.support, housing.flange_a);
  connect(housing.flange_b, mount.flange_a);
  connect(mount.flange_b, ground.flange);
  connect(J2.flange_b, torqueSensor.flange_a);
  connect(torqueSensor.flange_b, spring.flange_a);
  connect(spring.flange_b, J3.flange_a);
  connect(J2.flange_b, damper.flange_a);
  connect(damper.flange_b, J3.flange_a);
  connect(J3.flange_b, brake.flange);
  connect(sine.y, torque.tau);
  connect(torque.flange, J4.flange_a);
  connect(torque.support, J3.flange_b);
  connect(J4.flange_b, angle.flange);
  connect(J3.flange_b, speed.flange);
  annotation(experiment(StopTime = 2, Interval = 1e-3));
end RotationalBench;
"""


@pytest.fixture(scope="module")
def r(tmp_path_factory):
    return run_bench(tmp_path_factory.mktemp("rotational"), BENCH)


@pytest.mark.parametrize("j, inertia", [("J1", 0.5), ("J2", 2), ("housing", 4), ("J3", 1),
                                        ("J4", 0.25)])
def test_inertia(r, j, inertia):
    assert close(r[f"{j}.flange_a.phi"], r[f"{j}.phi"])
    assert close(r[f"{j}.flange_b.phi"], r[f"{j}.phi"])
    assert close(inertia * r[f"{j}.a"], r[f"{j}.flange_a.tau"] + r[f"{j}.flange_b.tau"])
    assert integrates(r, f"{j}.phi", f"{j}.w")
    assert integrates(r, f"{j}.w", f"{j}.a", breaks=(0.5,))  # the torque step


def _compliant(r, name):
    assert close(r[f"{name}.phi_rel"], r[f"{name}.flange_b.phi"] - r[f"{name}.flange_a.phi"])
    assert close(r[f"{name}.flange_b.tau"], r[f"{name}.tau"])
    assert close(r[f"{name}.flange_a.tau"], -r[f"{name}.tau"])


def test_spring(r):
    _compliant(r, "spring")
    assert close(r["spring.tau"], 30 * (r["spring.phi_rel"] - 0.2))
    assert np.ptp(r["spring.tau"]) > 0.1


def test_damper(r):
    _compliant(r, "damper")
    assert integrates(r, "damper.phi_rel", "damper.w_rel")
    assert close(r["damper.tau"], 0.8 * r["damper.w_rel"])


def test_spring_damper(r):
    _compliant(r, "mount")
    assert close(r["mount.tau"], 50 * (r["mount.phi_rel"] - 0.1) + 2 * r["mount.w_rel"])


def test_fixed(r):
    assert close(r["ground.flange.phi"], 0.1 * np.ones_like(r.time))


def test_ideal_gear_with_moving_support(r):
    """phi_a = ratio*phi_b relative to the support; 0 = ratio*tau_a + tau_b; the support
    takes the rest: support.tau = -(flange_a.tau + flange_b.tau)."""
    rel_a = r["gear.flange_a.phi"] - r["gear.support.phi"]
    rel_b = r["gear.flange_b.phi"] - r["gear.support.phi"]
    assert close(rel_a, 3 * rel_b)
    assert close(3 * r["gear.flange_a.tau"] + r["gear.flange_b.tau"], 0 * r.time)
    assert close(r["gear.support.tau"], -(r["gear.flange_a.tau"] + r["gear.flange_b.tau"]))
    assert np.ptp(r["housing.phi"]) > 1e-3  # the housing really turns
    # no power is lost in the gear (its support moves, so count it too)
    power = (r["gear.flange_a.tau"] * r["J1.w"] + r["gear.flange_b.tau"] * r["J2.w"]
             + r["gear.support.tau"] * r["housing.w"])
    assert close(power, 0 * r.time, 1e-8)


def test_torque_step(r):
    # the step at 0.5 is an event (two CSV rows within the root-finding tolerance)
    keep = np.abs(r.time - 0.5) > 1e-9
    tau = np.where(r.time[keep] < 0.5, 0.5, 2.5)
    assert close(r["step.flange.tau"][keep], -tau)


def test_constant_torque(r):
    assert close(r["brake.flange.tau"], 0.3 * np.ones_like(r.time))


def test_torque_with_support(r):
    assert close(r["torque.flange.tau"], -r["sine.y"])
    assert close(r["torque.support.tau"], r["sine.y"])


def test_angle_sensor(r):
    assert close(r["angle.phi"], r["J4.phi"])
    assert close(r["angle.flange.tau"], 0 * r.time)


def test_speed_sensor(r):
    assert close(r["speed.w"], r["J3.w"], 1e-8)


def test_torque_sensor(r):
    assert close(r["torqueSensor.tau"], r["torqueSensor.flange_a.tau"])
    assert close(r["torqueSensor.flange_b.tau"], -r["torqueSensor.tau"])
    # in series before the spring it passes the torque on into the spring's flange_a
    assert close(r["torqueSensor.tau"], r["spring.flange_a.tau"])
