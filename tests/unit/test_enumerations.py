"""Enumeration types (MLS 4.9.5): literals are the ordinals 1..n of the flat
model, the conversions Integer(e) and E(i), arrays and for-loops over an
enumeration, the builtin StateSelect and AssertionLevel, and the type errors
the MLS asks for."""
from __future__ import annotations

import pytest

from mdlc.ir import expr as fx
from mdlc.ir.source import MdlcError

from helpers import compiled

ENUM = "  type Size = enumeration(small \"S\", medium, large, xlarge) \"t-shirts\";\n"


def flat(body: str):
    return compiled(f"model M\n{ENUM}{body}\nend M;\n", "M", "flat").flat


def value(f, name: str) -> float:
    return f.variables[name].value


def test_literals_are_their_ordinals_and_convert_both_ways():
    f = flat("  parameter Size s = Size.large;\n"
             "  parameter Integer i = Integer(s);\n"
             "  parameter Integer last = Integer(Size.xlarge);\n"
             "  parameter Size back = Size(2);\n"
             "  parameter Integer j = Integer(Size(Integer(Size.small) + 3));")
    # MLS 4.9.5.2: Integer(E.e1) = 1 ... Integer(E.en) = n; E(Integer(e)) = e
    assert (value(f, "s"), value(f, "i"), value(f, "last")) == (3.0, 3.0, 4.0)
    assert (value(f, "back"), value(f, "j")) == (2.0, 4.0)
    assert f.variables["s"].type == "Integer"  # stored as its ordinal


def test_comparisons_follow_the_order_of_declaration():
    f = flat("  parameter Boolean a = Size.small < Size.medium;\n"
             "  parameter Boolean b = Size.xlarge <= Size.large;\n"
             "  parameter Size s = Size.medium;\n"
             "  parameter Boolean c = s == Size.medium and s <> Size.large;\n"
             "  parameter Real r = if s > Size.small then 10 else 20;")
    assert (value(f, "a"), value(f, "b"), value(f, "c"), value(f, "r")) == (1.0, 0.0, 1.0, 10.0)


def test_arrays_indexed_and_loops_ranging_over_an_enumeration():
    f = flat("  parameter Real w[Size] = {1, 2, 3, 4};\n"
             "  parameter Real total = sum(w[e] * Integer(e) for e in Size);\n"
             "  parameter Real m = w[Size.large];\n"
             "  Real y[Size];\n"
             "  Real z[Size];\n"
             "equation\n"
             "  for e in Size loop\n    y[e] = w[e];\n  end for;\n"
             "  for e loop\n    z[e] = 2 * y[e];\n  end for;")
    assert [n for n in f.variables if n.startswith("w[")] == [f"w[{k}]" for k in range(1, 5)]
    assert value(f, "total") == 1 + 4 + 9 + 16 and value(f, "m") == 3.0
    assert len([e for e in f.equations if fx.to_text(e.lhs).startswith("z[")]) == 4


def test_a_short_class_of_an_enumeration_is_the_same_type():
    f = flat("  type Alias = Size;\n"
             "  parameter Alias a = Size.medium;\n"
             "  parameter Size b = Alias.large;\n"
             "  parameter Boolean same = a < b;")
    assert (value(f, "a"), value(f, "b"), value(f, "same")) == (2.0, 3.0, 1.0)


def test_builtin_state_select_and_assertion_level():
    f = flat("  parameter Integer p = Integer(StateSelect.prefer);\n"
             "  parameter Integer w = Integer(AssertionLevel.warning);\n"
             "  Real x(start = 1, fixed = true, stateSelect = StateSelect.always);\n"
             "equation\n"
             "  der(x) = -x;\n"
             "  assert(x > 0, \"positive\", AssertionLevel.warning);")
    # MLS: StateSelect = enumeration(never, avoid, default, prefer, always),
    # AssertionLevel = enumeration(error, warning)
    assert (value(f, "p"), value(f, "w")) == (4.0, 2.0)
    assert f.assertions[0].level == "warning"


def test_an_enumeration_parameter_selects_a_branch_at_compile_time():
    f = flat("  parameter Size s = Size.medium;\n  Real y;\n"
             "equation\n"
             "  if s == Size.small then\n    y = 1;\n"
             "  elseif s == Size.medium then\n    y = 2;\n"
             "  else\n    y = 3;\n  end if;")
    (eq,) = [e for e in f.equations if e.lhs == fx.Var("y")]
    assert eq.rhs == fx.Num(2.0)


@pytest.mark.parametrize("body, line, message", [
    ("  type E = enumeration(a, b, a);\n  E e = E.b;", 3, "'a' is given twice"),
    ("  type E = enumeration(low, max);\n  E e = E.low;", 3, "'max' is an attribute"),
    ("  parameter Size s = Size.huge;", 3, "has no literal 'huge'"),
    ("  parameter Size s = 2;", 3, "is of type 'M.Size'"),
    ("  type Other = enumeration(small, big);\n  parameter Size s = Other.small;", 4,
     "the value is of type 'M.Other'"),
    ("  parameter Integer i = Size.large;", 3, "convert it with Integer"),
    ("  parameter Boolean b = Size.large > 2;", 3, "compares a value of 'M.Size' with a number"),
    ("  parameter Size s = Size(5);", 3, "the values 1 to 4"),
    ("  parameter Size s = small;", 3, "unknown name 'small'"),
])
def test_type_errors_of_the_mls(body, line, message):
    with pytest.raises(MdlcError) as info:
        flat(body)
    d = info.value.diagnostics[0]
    assert d.span.file == "test.mdl" and d.span.line == line
    assert message in d.message
