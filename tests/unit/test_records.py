"""Record construction (MLS 12.6): a record constructor's inputs are the
record's fields in declaration order, positional or named; a record bound to
another record takes its fields; a function returning a record is not a
constructor."""
from __future__ import annotations

import pytest

from mdlc.ir import expr as fx
from mdlc.ir.source import MdlcError

from helpers import compiled

PKG = """package Q
  record R
    Real a = 1;
    Real b = 2;
  end R;
  record Outer
    R part(b = 30);
    Real c = 3;
  end Outer;
  model M
    R r1 = R(5);
    R r2 = R(b = 7);
    R r3 = r1;
    parameter R p = R(3, 4);
    parameter Real k = 10;
    R r4 = R(k, b = 2*k);
    R r5(a = 9) = R(b = 8);
    Outer o = Outer(c = 6);
    Outer o2 = Outer(R(11, 12), 13);
  end M;
end Q;
"""


def bindings():
    """name -> what defines it: its binding, or the rhs of its equation `name = e`."""
    f = compiled(PKG, "Q.M", "flat").flat
    out = {n: v.binding for n, v in f.variables.items()}
    for eq in f.equations:
        if isinstance(eq.lhs, fx.Var) and out.get(eq.lhs.name) is None:
            out[eq.lhs.name] = eq.rhs
    return f, out


def test_positional_named_and_copied_record_bindings():
    f, b = bindings()
    assert (b["r1.a"], b["r1.b"]) == (fx.Num(5.0), fx.Num(2.0))  # b keeps its default
    assert (b["r2.a"], b["r2.b"]) == (fx.Num(1.0), fx.Num(7.0))
    assert (b["r3.a"], b["r3.b"]) == (fx.Var("r1.a"), fx.Var("r1.b"))
    assert (b["p.a"], b["p.b"]) == (fx.Num(3.0), fx.Num(4.0))
    assert b["r4.a"] == fx.Var("k") and b["r4.b"] == fx.BinOp("*", fx.Num(2.0), fx.Var("k"))
    assert (b["r5.a"], b["r5.b"]) == (fx.Num(9.0), fx.Num(8.0))


def test_nested_record_constructors():
    _, b = bindings()
    assert (b["o.part.a"], b["o.part.b"], b["o.c"]) == (fx.Num(1.0), fx.Num(30.0), fx.Num(6.0))
    assert (b["o2.part.a"], b["o2.part.b"], b["o2.c"]) == \
        (fx.Num(11.0), fx.Num(12.0), fx.Num(13.0))


def test_unknown_field_in_a_record_constructor_is_an_error():
    bad = PKG.replace("R r2 = R(b = 7);", "R r2 = R(q = 7);")
    with pytest.raises(MdlcError) as err:
        compiled(bad, "Q.M", "flat")
    assert "no field 'q'" in str(err.value) and err.value.diagnostics[0].span.line == 12
