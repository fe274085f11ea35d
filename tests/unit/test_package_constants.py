"""Constants looked up through a package (MLS 7.3, 4.5.1): a redeclared
package and a short package definition's modifiers reach `Medium.y`."""
from __future__ import annotations

from helpers import compiled

PKG = """package W
  package Base
    constant Real y = 1;
    constant Real z = 2;
  end Base;
  package Other
    constant Real y = 5;
    constant Real z = 6;
  end Other;
  package Changed = Base(y = 7);
  model User
    replaceable package Medium = Base;
    parameter Real k = Medium.y;
    parameter Real j = Medium.z;
  end User;
  model M
    User u1;
    User u2(redeclare package Medium = Other);
    User u3(redeclare package Medium = Other(y = 9));
    User u4(redeclare package Medium = Changed);
    parameter Real c = Changed.y;
  end M;
end W;
"""


def test_redeclared_and_modified_packages_reach_constant_lookups():
    f = compiled(PKG, "W.M", "flat").flat
    value = {n: v.value for n, v in f.variables.items()}
    assert (value["u1.k"], value["u1.j"]) == (1.0, 2.0)  # the default package
    assert (value["u2.k"], value["u2.j"]) == (5.0, 6.0)  # the redeclared one
    assert (value["u3.k"], value["u3.j"]) == (9.0, 6.0)  # with the redeclaration's modifier
    assert (value["u4.k"], value["u4.j"]) == (7.0, 2.0)  # a short package with a modifier
    assert value["c"] == 7.0
