"""Short class definitions keep their modifiers (MLS 4.5.1): `model B =
A(x = 3)` is A with x = 3, below the declaration's own modifiers."""
from __future__ import annotations

from helpers import compiled

PKG = """package P
  model A
    parameter Real x = 2.0;
    parameter Real w = 1.0;
  end A;
  model B = A(x = 3.0);
  model C = B(w = 5.0);
  record R
    parameter Real u = 1;
  end R;
  record R2 = R(u = 4);
  model M
    B b;
    B b2(x = 7);
    C c;
    R2 r;
  end M;
end P;
"""


def test_short_class_modifiers_reach_the_instance():
    f = compiled(PKG, "P.M", "flat").flat
    value = {n: v.value for n, v in f.variables.items()}
    assert value["b.x"] == 3.0 and value["b.w"] == 1.0
    assert value["b2.x"] == 7.0  # the declaration's modifier wins
    assert value["c.x"] == 3.0 and value["c.w"] == 5.0  # a short class of a short class
    assert value["r.u"] == 4.0
