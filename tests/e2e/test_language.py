"""Language features whose effect shows only in a simulation: enumeration
variables in the result file, loops over an enumeration, global names."""
from __future__ import annotations

import numpy as np

from lti_truth import simulate_text

PHASES = """model Phases
  type Phase = enumeration(idle "waiting", run, stop);
  Real x[Phase](each start = 1, each fixed = true);
  discrete Phase p(start = Phase.idle, fixed = true);
  Integer k = Integer(p);
equation
  for e in Phase loop
    der(x[e]) = -Integer(e) * x[e];
  end for;
  when time >= 0.25 then
    p = Phase.run;
  elsewhen time >= 0.75 then
    p = .Phases.Phase.stop;
  end when;
  annotation(experiment(StopTime = 1));
end Phases;
"""


def test_enumeration_states_and_a_discrete_enumeration_variable(tmp_path):
    r = simulate_text(tmp_path, PHASES)
    t = r.time
    for k in (1, 2, 3):  # x[e](t) = exp(-Integer(e) t)
        assert np.max(np.abs(r[f"x[{k}]"] - np.exp(-k * t))) < 1e-4
    # the result shows an enumeration value by its ordinal
    expected = np.where(t < 0.25, 1, np.where(t < 0.75, 2, 3))
    inside = (np.abs(t - 0.25) > 1e-6) & (np.abs(t - 0.75) > 1e-6)
    assert np.array_equal(r["p"][inside], expected[inside])
    assert np.array_equal(r["k"], r["p"])


POLAR = """function polar "the polar form of (x, y) and the squared radius"
  input Real x;
  input Real y;
  output Real r;
  output Real phi;
  output Real r2;
algorithm
  r2 := x^2 + y^2;
  r := sqrt(r2);
  phi := atan2(y, x);
end polar;

function swapped "(phi, r) of (x, y), through a tuple assignment"
  input Real x;
  input Real y;
  output Real phi;
  output Real r;
algorithm
  (r, phi) := polar(x, y);
end swapped;

model Tuples
  Real r, phi, r2, a, b, p, q;
  discrete Real latched(start = 0, fixed = true);
equation
  (r, phi, r2) = polar(cos(time), 2 * sin(time));
  (a, , b) = polar(time, 1);
  (p, q) = swapped(1 + time, time);
  when time >= 0.5 then
    (, latched) = polar(1, time);
  end when;
  annotation(experiment(StopTime = 1));
end Tuples;
"""


def test_tuple_equations_and_assignments_give_every_output(tmp_path):
    r = simulate_text(tmp_path, POLAR)
    t = r.time
    x, y = np.cos(t), 2 * np.sin(t)
    assert np.allclose(r["r"], np.hypot(x, y), atol=1e-9)
    assert np.allclose(r["phi"], np.arctan2(y, x), atol=1e-9)
    assert np.allclose(r["r2"], x**2 + y**2, atol=1e-9)
    assert np.allclose(r["a"], np.hypot(t, 1), atol=1e-9)
    assert np.allclose(r["b"], t**2 + 1, atol=1e-9)
    assert np.allclose(r["p"], np.arctan2(t, 1 + t), atol=1e-9)
    assert np.allclose(r["q"], np.hypot(1 + t, t), atol=1e-9)
    after = t > 0.5 + 1e-6
    assert np.allclose(r["latched"][after], np.arctan2(0.5, 1), atol=1e-6)
    assert np.all(r["latched"][t < 0.5 - 1e-6] == 0)
