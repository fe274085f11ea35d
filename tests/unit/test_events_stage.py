"""The events stage (relations, pre/sample/initial, noEvent -> event memory)
and how structure treats its products (discrete knowns, memory, reinit)."""
from __future__ import annotations

import pytest

from helpers import library_with
from mdlc.elaborate import elaborate
from mdlc.events import events
from mdlc.graph import build_graph
from mdlc.ir.events import WhenAction, WhenBranch, WhenClause
from mdlc.ir.expr import BinOp, Call, Compare, If, Logic, Neg, Not, Num, TIME, Var, walk
from mdlc.ir.source import MdlcError, Span
from mdlc.normaltree import normal_tree
from mdlc.structure.causalize import causalize


def flat_of(text: str, model: str, discrete: tuple[str, ...] = (), whens=()):
    """Elaborate `text`, mark `discrete` variables, add hand-made when-clauses."""
    flat = elaborate(library_with(text, "ev.mdl"), model)
    for name in discrete:
        flat.variables[name].variability = "discrete"
    flat.when_clauses.extend(whens)
    return flat


def causal_of(flat):
    return causalize(normal_tree(build_graph(events(flat))))


def when(cond, *actions, line: int = 20) -> WhenClause:
    sp = Span("ev.mdl", line, 3)
    return WhenClause((WhenBranch(cond, tuple(actions), sp),), "", sp)


def rhs_of(flat, lhs_name: str):
    return next(e.rhs for e in flat.equations if e.lhs == Var(lhs_name))


TWO_USES = """
model TwoUses
  Real x(start = 0, fixed = true);
  Real y;
  Real z;
equation
  der(x) = if x > 1 then -1 else 1;
  y = if x > 1 then 2 else 3;
  z = if noEvent(x < 2) then x else 0;
end TwoUses;
"""


def test_identical_relations_share_one_slot_and_noevent_stays_live():
    out = events(flat_of(TWO_USES, "TwoUses"))
    info = out.events
    assert [(r.op, r.left, r.right) for r in info.relations] == [(">", Var("x"), Num(1.0))]
    der_rhs = next(e.rhs for e in out.equations if e.lhs == Var("x", 1))
    assert der_rhs.cond == Var("$rel[0]")
    assert rhs_of(out, "y").cond == Var("$rel[0]")
    # noEvent: the relation stays a live Compare, the call itself is gone
    z = rhs_of(out, "z")
    assert z.cond == Compare("<", Var("x"), Num(2.0))
    assert not any(isinstance(n, Call) for n in walk(z))
    rel = info.relations[0]
    assert rel.text == "x > 1"
    assert rel.span is not None and rel.span.file == "ev.mdl" and rel.span.line == 7


PARAM_ONLY = """
model ParamOnly
  parameter Real k = 2;
  Real x(start = 1, fixed = true);
equation
  der(x) = if k > 1 then -x else x;
end ParamOnly;
"""


def test_parameter_relations_are_untouched():
    flat = flat_of(PARAM_ONLY, "ParamOnly")
    out = events(flat)
    assert out.events is None  # nothing event-related: the model is unchanged
    assert out.equations[0].rhs.cond == Compare(">", Var("k"), Num(1.0))


TIMED = """
model Timed
  Real x(start = 0, fixed = true);
equation
  der(x) = if time >= 0.5 then 1 else 0;
end Timed;
"""


def test_a_relation_on_time_is_watched():
    out = events(flat_of(TIMED, "Timed"))
    assert [(r.op, r.left, r.right) for r in out.events.relations] == [(">=", TIME, Num(0.5))]


BALL = """
model Ball
  parameter Real e = 0.8;
  parameter Real g = 9.81;
  parameter Real T = 0.1;
  Real h(start = 1, fixed = true);
  Real v(start = 0, fixed = true);
  Real n;
  Real hs;
equation
  der(h) = v;
  der(v) = -g;
end Ball;
"""


def ball_whens():
    bounce = when(Compare("<", Var("h"), Num(0.0)),
                  WhenAction("reinit", "v", Neg(BinOp("*", Var("e"), Call("pre", (Var("v"),))))),
                  WhenAction("assign", "n", BinOp("+", Call("pre", (Var("n"),)), Num(1.0))),
                  line=20)
    hold = when(Call("sample", (Num(0.0), Var("T"))), WhenAction("assign", "hs", Var("h")),
                line=21)
    once = when(Call("initial", ()), WhenAction("assign", "hs", Var("h")), line=22)
    return bounce, hold, once


def test_memory_names_for_pre_sample_initial():
    bounce, hold, _ = ball_whens()
    out = events(flat_of(BALL, "Ball", discrete=("n", "hs"), whens=(bounce, hold)))
    info = out.events
    assert len(info.relations) == 1 and len(info.samples) == 1
    assert info.samples[0].interval == Var("T")
    b0, b1 = info.whens[0].branches[0], info.whens[1].branches[0]
    assert b0.elements == (Var("$rel[0]"),) and b1.elements == (Var("$sample[0]"),)
    assert info.when_elements == [Var("$rel[0]"), Var("$sample[0]")]
    # active: the element became true since the last pass; only an element
    # initial() can become true at the initialization (MLS 8.6)
    assert b0.condition == Logic("and", Logic("and", Var("$rel[0]"), Not(Var("$when[0]"))),
                                 Not(Var("$initial")))
    assert b1.condition == Logic("and", Logic("and", Var("$sample[0]"), Not(Var("$when[1]"))),
                                 Not(Var("$initial")))
    # the reinit stays an action; the assignment became the model equation
    # n = if <active> then pre(n) + 1 else pre(n)
    assert [a.kind for a in b0.actions] == ["reinit"]
    assert b0.actions[0].value == Neg(BinOp("*", Var("e"), Var("$pre(v)")))
    when_eqs = [e for e in out.equations if e.kind.startswith("when")]
    assert [(e.lhs, e.rhs) for e in when_eqs] == [
        (Var("n"), If(b0.condition, BinOp("+", Var("$pre(n)"), Num(1.0)), Var("$pre(n)"))),
        (Var("hs"), If(b1.condition, Var("h"), Var("$pre(hs)")))]
    assert info.when_assigned == ["n", "hs"]
    # every discrete variable first (declaration order), then other pre() arguments
    assert info.pre_variables == ["n", "hs", "v"]
    init = events(flat_of(BALL, "Ball", discrete=("hs",), whens=(ball_whens()[2],)))
    assert init.events.whens[0].branches[0].condition == Logic("and", Var("$initial"),
                                                                 Not(Var("$when[0]")))


def test_sample_needs_parameter_arguments():
    bad = when(Call("sample", (Num(0.0), Var("h"))), WhenAction("assign", "hs", Var("h")),
               line=23)
    with pytest.raises(MdlcError) as err:
        events(flat_of(BALL, "Ball", discrete=("hs",), whens=(bad,)))
    d = err.value.diagnostics[0]
    assert "parameter expressions" in d.message and d.span.line == 23


def test_two_when_clauses_assigning_one_variable_is_an_error():
    _, hold, once = ball_whens()
    with pytest.raises(MdlcError) as err:
        events(flat_of(BALL, "Ball", discrete=("hs",), whens=(hold, once)))
    assert "two when-clauses" in str(err.value) and err.value.diagnostics[0].span.line == 22


# ---------------------------------------------------------------- structure

def test_when_assigned_variables_are_sorted_with_the_model_and_memory_follows():
    bounce, hold, _ = ball_whens()
    cm = causal_of(flat_of(BALL, "Ball", discrete=("n", "hs"), whens=(bounce, hold)))
    assert [s.name for s in cm.states] == ["h", "v"]
    names = [(v.name, v.der) for v, _ in cm.outputs]
    assert names == [("h", 0), ("v", 0), ("h", 1), ("v", 1), ("n", 0), ("hs", 0)]
    # the when-equations are blocks of the model like any other (MLS 8.3.5)
    assert {u.name for b in cm.blocks for u in b.unknowns} >= {"n", "hs"}
    assert cm.memory == ["$rel[0]", "$sample[0]", "$sample_at[0]", "$when[0]", "$when[1]", "$pre(n)",
                         "$pre(hs)", "$pre(v)", "$initial", "$terminal"]
    assert cm.events.when_assigned == ["n", "hs"]
    assert [p.name for p in cm.parameters] == ["e", "g", "T"]


DIODE = """
model Diode
  parameter Real Ron = 1e-5;
  parameter Real Goff = 1e-5;
  parameter Real R = 10;
  parameter Real C = 1e-3;
  Real uc(start = 1, fixed = true);
  Real s;
  Real vd;
  Real i;
  Boolean off;
equation
  off = s < 0;
  vd = s*(if off then 1 else Ron);
  i = s*(if off then Goff else 1);
  C*der(uc) = -i;
  uc = vd + R*i;
end Diode;
"""


def test_a_discrete_variable_defined_by_a_relation_is_an_unknown():
    cm = causal_of(flat_of(DIODE, "Diode", discrete=("off",)))
    off_blocks = [b for b in cm.blocks if Var("off") in b.unknowns]
    assert len(off_blocks) == 1 and off_blocks[0].solution == Var("$rel[0]")
    assert ("off", 0) in {(v.name, v.der) for v, _ in cm.outputs}
    assert cm.memory[0] == "$rel[0]" and "$pre(off)" in cm.memory
    # the relation is on the loop variable s: the loop itself reads the memory only
    assert cm.events.relations[0].left == Var("s")


INDEX2 = """
model Index2
  Real a(start = 1, fixed = true);
  Real b;
  Real u;
equation
  der(a) = -a + u;
  der(b) = -b;
  a = 2*b;
end Index2;
"""


def test_reinit_of_a_variable_that_is_not_a_state_is_a_positioned_error():
    plain = causal_of(flat_of(INDEX2, "Index2"))
    assert len(plain.states) == 1
    dependent = "b" if plain.states[0].name == "a" else "a"
    bad = when(Compare(">", TIME, Num(0.5)), WhenAction("reinit", dependent, Num(0.0),
                                                         span=Span("ev.mdl", 30, 5)))
    flat = flat_of(INDEX2, "Index2", whens=(bad,))
    with pytest.raises(MdlcError) as err:
        causal_of(flat)
    d = err.value.diagnostics[0]
    assert d.message.startswith(f"reinit({dependent}): ") and "is not a state here" in d.message
    assert d.span == Span("ev.mdl", 30, 5)


def test_reinit_of_an_alias_goes_to_its_representative():
    text = """
model Alias
  Real x(start = 1, fixed = true);
  Real y;
equation
  der(x) = -x;
  y = -x;
end Alias;
"""
    action = WhenAction("reinit", "y", Num(5.0))
    cm = causal_of(flat_of(text, "Alias", whens=(when(Compare(">", TIME, Num(1.0)), action),)))
    (state,) = cm.states
    target = cm.events.whens[0].branches[0].actions[0]
    assert target.target == state.name
    # reinit(y, 5) with y = -x is reinit(x, -5)
    assert target.value == (Num(-5.0) if state.name == "x" else Num(5.0))


def test_when_assigned_variable_also_defined_by_an_equation_is_over_determined():
    text = """
model Twice
  parameter Real k = 2;
  Real x(start = 1, fixed = true);
  Real d;
equation
  der(x) = -d*x;
  d = k;
end Twice;
"""
    w = when(Compare(">", TIME, Num(1.0)), WhenAction("assign", "d", Num(3.0)))
    with pytest.raises(MdlcError) as err:
        causal_of(flat_of(text, "Twice", discrete=("d",), whens=(w,)))
    d = err.value.diagnostics[0]
    assert "over-determined" in d.message and d.span.line == 8


def test_if_expression_derivatives_keep_the_memory_constant():
    # differentiating `y = if x > 1 then x else 2*x` for index reduction must
    # not differentiate the relation memory
    text = """
model Diff
  Real a(start = 1, fixed = true);
  Real b;
  Real u;
equation
  der(a) = u;
  der(b) = -b;
  b = if a > 0.5 then a else 2*a;
end Diff;
"""
    cm = causal_of(flat_of(text, "Diff"))
    for b in cm.blocks:
        for e in b.equations:
            for n in walk(BinOp("-", e.lhs, e.rhs)):
                assert not (isinstance(n, Var) and n.name.startswith("$") and n.der)
    differentiated = [e for b in cm.blocks for e in b.equations if e.origin.startswith("d/dt")]
    assert differentiated and any(isinstance(n, If) and n.cond == Var("$rel[0]")
                                  for e in differentiated for n in walk(e.rhs))
