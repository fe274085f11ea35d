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
