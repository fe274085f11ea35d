"""End-to-end: translational mechanics against state-space truths (matrix exponential)."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import EXAMPLES, mdlc
from lti_truth import check_json, lti_response, peak_error, simulate_text

TRANS = EXAMPLES / "Translational"
M, C, D, F, T_STEP = 2.0, 50.0, 4.0, 10.0, 0.1  # MassSpringDamper's parameters


@pytest.fixture(scope="module")
def msd(tmp_path_factory):
    from mdlc.resultfile import read_csv
    out = tmp_path_factory.mktemp("msd") / "msd.csv"
    proc = mdlc("simulate", TRANS / "MassSpringDamper.mdl", "--tolerance", "1e-11", "--quiet",
                "--output", out)
    assert proc.returncode == 0, proc.stderr
    return read_csv(out)


def test_mass_spring_damper_matches_state_space(msd):
    """x = [s, v]: m v' = F step(t - 0.1) - c s - d v (the spring is unstretched at s = 0)."""
    x = lti_response([[0, 1], [-C / M, -D / M]], [0, 1 / M], [0, 0], msd.time,
                     [(0.0, 0.0), (T_STEP, F)])
    assert peak_error(msd["mass.s"], x[:, 0]) < 1e-6
    assert peak_error(msd["mass.v"], x[:, 1]) < 1e-6
    # sensors: flange_a is L/2 left of the centre; the force sensor passes the force on
    assert np.allclose(msd["position.s"], msd["mass.s"] - 0.1, atol=1e-12)
    assert np.allclose(msd["speed.v"], msd["mass.v"], atol=1e-9)
    # the step is a time event: the CSV has the row just before it and the row just after
    at_step = np.flatnonzero(msd.time == T_STEP)
    assert len(at_step) == 2
    after = (msd.time > T_STEP) | (np.arange(len(msd.time)) == at_step[1])
    assert np.allclose(msd["forceSensor.f"], np.where(after, F, 0), atol=1e-9)


def test_mass_spring_damper_energy_balance(msd):
    """Force power = damper loss + d/dt(kinetic + spring energy)."""
    r = msd
    s, v = r["mass.s"], r["mass.v"]
    p_in = r["forceSensor.f"] * v
    rest = r["damper.lossPower"] + M * v * r["der(mass.v)"] + C * s * v
    assert np.max(np.abs(p_in - rest)) / np.max(np.abs(p_in)) < 1e-6


def test_mass_spring_damper_states():
    s = check_json(TRANS / "MassSpringDamper.mdl")
    assert s["states"] == ["mass.s", "mass.v"]
    assert s["graph_components"] == {"Translational.Flange": 1}


RIGID = """model RigidMasses
  Translational.Mass m1(m = 1, L = 0.2, s(start = 0, fixed = true), v(start = 0, fixed = true));
  Translational.Mass m2(m = 3, L = 0.4);
  Translational.Spring spring(c = 16, s_rel0 = 1);
  Translational.Fixed wall(s0 = 1.5);
  Translational.ConstantForce push(f_constant = 2);
equation
  connect(push.flange, m1.flange_a);
  connect(m1.flange_b, m2.flange_a);
  connect(m2.flange_b, spring.flange_a);
  connect(spring.flange_b, wall.flange);
  annotation(experiment(StopTime = 3, Interval = 1e-3));
end RigidMasses;
"""


def test_rigidly_joined_masses_are_one_state_pair(tmp_path):
    """m1 and m2 touch (m1.flange_b = m2.flange_a): one body of mass 4 whose centre
    m1.s obeys 4 s'' = 2 - 16 s; m2's centre is 0.3 to the right of m1's."""
    path = tmp_path / "RigidMasses.mdl"
    path.write_text(RIGID)
    s = check_json(path)
    assert s["states"] == ["m1.s", "m1.v"]
    assert s["dependent_stores"] == ["m2.s"]
    res = simulate_text(tmp_path, RIGID, "--tolerance", "1e-11")
    x = lti_response([[0, 1], [-4, 0]], [0, 0.25], [0, 0], res.time, [(0.0, 2.0)])
    assert peak_error(res["m1.s"], x[:, 0]) < 1e-6
    assert peak_error(res["m1.v"], x[:, 1]) < 1e-6
    assert np.allclose(res["m2.s"], res["m1.s"] + 0.3, atol=1e-12)
    assert np.allclose(res["m2.v"], res["m1.v"], atol=1e-9)
    # the contact force accelerates m2: m2 a = force at its flange_a + the spring's
    assert np.allclose(3 * res["m2.a"], res["m2.flange_a.f"] + res["m2.flange_b.f"], atol=1e-9)
