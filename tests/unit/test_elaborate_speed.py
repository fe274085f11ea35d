"""The elaborator's shortcuts (shared type attributes, per-declaration type
lookup, cached references, the greedy matching before the exact one) give the
same results as the general path."""
from __future__ import annotations

import pytest

from mdlc.elaborate.connections import _matches_every_row
from mdlc.ir import expr as fx
from mdlc.ir.source import MdlcError

from helpers import compiled


def flat(text: str, model: str = "M"):
    return compiled(text, model, "flat").flat


def test_type_attributes_are_shared_but_own_modifiers_stay_own():
    f = flat("model M\n SI.Temperature a(start = 300, min = 10);\n SI.Temperature b;\n"
             " SI.Temperature c[2](each nominal = 5);\nequation\n der(a) = 1;\n der(b) = 1;\n"
             " der(c) = {1, 1};\nend M;")
    a, b, c1, c2 = (f.variables[n] for n in ("a", "b", "c[1]", "c[2]"))
    assert (a.start, a.min, a.nominal, a.unit) == (fx.Num(300.0), 10.0, 300.0, "K")
    assert (b.start, b.min, b.nominal, b.unit) == (None, 0.0, 300.0, "K")
    assert (c1.nominal, c2.nominal, c2.min) == (5.0, 5.0, 0.0)


def test_the_same_declaration_in_many_instances_and_classes():
    f = flat("model M\n Electrical.Resistor R[3](R = {1, 2, 3});\n Electrical.Capacitor C;\n"
             "end M;")
    assert [f.variables[f"R[{k}].R"].value for k in (1, 2, 3)] == [1.0, 2.0, 3.0]
    assert all(f.variables[n].unit == "V" for n in ("R[1].v", "R[3].p.v", "C.v"))
    assert [e.kind for e in f.edges] == [f.edges[0].kind] * 3 + [f.edges[3].kind]


def test_the_first_of_two_inherited_declarations_counts():
    f = flat("model A\n Real x(start = 1);\nend A;\nmodel B\n Real x(start = 2);\nend B;\n"
             "model M\n extends A;\n extends B;\nequation\n der(x) = 1;\nend M;")
    assert f.variables["x"].start == fx.Num(1.0)


def test_subscripts_by_literal_and_for_index():
    f = flat("model M\n Real x[3];\nequation\n x[1] = 1;\n for k in 2:3 loop\n"
             "  x[k] = x[k - 1] + 1;\n end for;\nend M;")
    assert [(e.lhs, e.rhs) for e in f.equations] == [
        (fx.Var("x[1]"), fx.ONE),
        (fx.Var("x[2]"), fx.BinOp("+", fx.Var("x[1]"), fx.ONE)),
        (fx.Var("x[3]"), fx.BinOp("+", fx.Var("x[2]"), fx.ONE))]
    with pytest.raises(MdlcError, match="index 4 is out of range 1:3 for 'x'"):
        flat("model M\n Real x[3];\nequation\n x[4] = 1;\nend M;")
    with pytest.raises(MdlcError, match="index 1.5 is out of range"):
        flat("model M\n Real x[3];\nequation\n x[1.5] = 1;\nend M;")


def test_a_component_whose_size_needs_itself_is_an_error():
    with pytest.raises(MdlcError, match="'x' depends on itself"):
        flat("model M\n Real x[size(x, 1)];\nend M;")


def test_matching_of_every_row():
    assert _matches_every_row([[0, 1], [1, 2]], 3)
    assert _matches_every_row([[0, 1], [0]], 2)  # the greedy pass gets stuck here
    assert not _matches_every_row([[0], [0]], 1)
    assert not _matches_every_row([[0, 1], []], 2)


def test_unmodified_declarations_still_give_separate_variables():
    f = flat("model P\n parameter Real k;\n SI.Voltage v;\nequation\n v = k;\nend P;\n"
             "model M\n P a;\n P b(k = 2);\n Electrical.Resistor R1;\n Electrical.Resistor R2;\n"
             "end M;")
    assert (f.variables["a.k"].value, f.variables["b.k"].value) == (0.0, 2.0)
    assert f.variables["a.v"] is not f.variables["b.v"]
    assert f.variables["a.v"].unit == f.variables["b.v"].unit == "V"
    assert f.variables["R2.p.v"].is_connector_across and f.variables["R2.n.i"].is_connector_through
    assert not f.variables["R2.v"].is_connector_across
