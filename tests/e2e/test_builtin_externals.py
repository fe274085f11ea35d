"""Functions declared `external "builtin" y = sin(u)` (how the MSL declares
Modelica.Math.sin, asin, atan2, ...) are the builtins: called directly, with
named arguments, and from another function."""
from __future__ import annotations

import math
from pathlib import Path

MODEL = Path(__file__).parent / "models" / "BuiltinExternals.mdl"


def test_builtin_externals_are_the_builtins(simulate):
    res = simulate(MODEL, "--model", "BuiltinExternals")
    for t, x, y, z in zip(res["time"], res["x"], res["y"], res["z"]):
        assert abs(x - (1 - math.cos(t))) < 1e-5  # der(x) = sin(time)
        assert abs(y - math.atan2(x, 1)) < 1e-12  # P.a2(u2 = 1, u1 = x)
        assert abs(z - 2 * math.sin(x)) < 1e-12  # 2*s(x) inside a function


def test_builtin_enumeration_types_and_types_extending_builtins(simulate, tmp_path):
    """`parameter StateSelect ss = StateSelect.prefer` (the MSL's Inertia) and
    `type Name extends String; end Name;`, `type Len extends Real(unit = "m")`."""
    from conftest import mdlc
    model = Path(__file__).parent / "models" / "TypeForms.mdl"
    proc = mdlc("check", model, "--model", "TypeForms")
    assert proc.returncode == 0 and "warning" not in proc.stderr, proc.stderr
    res = simulate(model, "--model", "TypeForms")
    for t, x in zip(res["time"], res["x"]):
        assert abs(x - math.exp(-t)) < 1e-5


def test_initial_algorithm_sets_the_initial_values(simulate):
    """x := a; x := x + 1 (so x(0) = 3, x = 3 exp(-t)); count := integer((time + 1)/period)
    = 3 and T_start := count*period = 0.9 at the start, then the when-clause at 0.7."""
    res = simulate(Path(__file__).parent / "models" / "InitialAlgorithm.mdl")
    rows = list(zip(res["time"], res["x"], res["count"], res["T_start"]))
    for t, x, count, t_start in rows:
        assert abs(x - 3 * math.exp(-t)) < 1e-5
    assert rows[0][2:] == (3, 0.9) and rows[-1][2:] == (4, 0.7)
