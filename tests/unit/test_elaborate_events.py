"""elaborate: when-clauses, assertions, event operators, if with changing
conditions, user functions and algorithm sections -> FlatModel (ir.events, ir.functions)."""
from __future__ import annotations

import math

import pytest

from mdlc.elaborate import elaborate
from mdlc.ir import expr as fx
from mdlc.ir import functions as ff
from mdlc.ir.events import WhenAction
from mdlc.ir.expr import Call, Compare, If, Logic, Not, Num, Var
from mdlc.ir.source import MdlcError

from helpers import library_with


def flat(text: str, model: str = "M"):
    return elaborate(library_with(text), model)


def err(text: str, model: str = "M") -> tuple[int, int, str]:
    with pytest.raises(MdlcError) as info:
        flat(text, model)
    d = info.value.diagnostics[0]
    assert d.span is not None and d.span.file == "test.mdl", d
    return d.span.line, d.span.col, d.message


def pre(name: str) -> Call:
    return Call("pre", (Var(name),))


def actions(f, clause: int = 0, branch: int = 0):
    return [(a.kind, a.target, a.value, a.message, a.level)
            for a in f.when_clauses[clause].branches[branch].actions]


BALL = """model M
  parameter Real e = 0.8;
  Real h(start = 1, fixed = true);
  Real v(start = 0, fixed = true);
  Integer n;
  Boolean resting(start = true);
  discrete Real t_last;
equation
  der(h) = v;
  der(v) = if resting then 0 else -9.81;
  when h < 0 then
    n = pre(n) + 1;
    t_last = time;
    reinit(v, -e*pre(v));
  elsewhen edge(resting) then
    terminate("at rest");
  end when;
  assert(h < 10, "too high", level = AssertionLevel.warning);
end M;
"""


def test_when_clause_actions_and_discrete_variables():
    f = flat(BALL)
    (clause,) = f.when_clauses
    assert clause.origin == "" and clause.span.line == 11
    b0, b1 = clause.branches
    assert b0.condition == Compare("<", Var("h"), Num(0.0))
    assert actions(f) == [
        ("assign", "n", fx.BinOp("+", pre("n"), Num(1.0)), "", "error"),
        ("assign", "t_last", fx.TIME, "", "error"),
        ("reinit", "v", fx.Neg(fx.BinOp("*", Var("e"), pre("v"))), "", "error")]
    assert b1.condition == Logic("and", Var("resting"), Not(pre("resting")))
    assert actions(f, 0, 1) == [("terminate", "", None, "at rest", "error")]
    kinds = {n: v.variability for n, v in f.variables.items()}
    assert kinds == {"e": "parameter", "h": "continuous", "v": "continuous", "n": "discrete",
                     "resting": "discrete", "t_last": "discrete"}
    assert f.variables["n"].start == Num(0.0) and f.variables["resting"].start == Num(1.0)
    assert f.variables["n"].type == "Integer"
    (a,) = f.assertions
    assert (a.condition, a.message, a.level, a.span.line) == \
        (Compare("<", Var("h"), Num(10.0)), "too high", "warning", 18)
    # the if-expression with a changing condition stays an If
    assert f.equations[1].rhs == If(Var("resting"), Num(0.0), Num(-9.81))


def test_real_assigned_in_when_becomes_discrete_with_start_zero():
    f = flat("model M\n  Real x(start = 1, fixed = true);\n  Real y;\nequation\n  der(x) = -x;\n"
             "  when x < 0.5 then\n    y = 2*x;\n  end when;\nend M;")
    assert f.variables["y"].variability == "discrete"
    assert f.variables["y"].start == Num(0.0)
    assert f.variables["x"].variability == "continuous"


def test_event_operators_are_calls():
    f = flat("model M\n  parameter Real T = 0.1;\n  Real x;\n  Real y;\n  Boolean b;\n"
             "equation\n  x = if noEvent(time > 1) then sample(0, T) + 0 else 1;\n"
             "  b = change(x) or initial() or terminal();\n  y = div(7, 2) + mod(-7, 2) + rem(-7, 2)"
             " + integer(2.5);\nend M;")
    x_eq, b_eq, y_eq = f.equations
    assert x_eq.rhs == If(Call("noEvent", (Compare(">", fx.TIME, Num(1.0)),)),
                          Call("sample", (Num(0.0), Var("T"))), Num(1.0))
    assert b_eq.rhs == Logic("or", Logic("or", Compare("<>", Var("x"), pre("x")),
                                         Call("initial", ())), Call("terminal", ()))
    # Modelica: div(7,2) = 3, mod(-7,2) = 1, rem(-7,2) = -1, integer(2.5) = 2
    value = fx.evaluate(y_eq.rhs, lambda v: 0.0)
    assert value == 3 + 1 - 1 + 2


def test_integer_division_with_variables_matches_python():
    f = flat("model M\n  Real a;\n  Real b;\n  Real q;\n  Real m;\n  Real r;\nequation\n"
             "  a = time;\n  b = 2;\n  q = div(a, b);\n  m = mod(a, b);\n  r = rem(a, b);\nend M;")
    eqs = {e.lhs.name: e.rhs for e in f.equations}
    for a, b in [(7.5, 2.0), (-7.5, 2.0), (7.5, -2.0), (-7.5, -2.0), (6.0, 3.0)]:
        env = {"a": a, "b": b}
        look = lambda v: env[v.name]  # noqa: E731
        assert fx.evaluate(eqs["q"], look) == math.trunc(a / b)
        assert fx.evaluate(eqs["m"], look) == pytest.approx(a - math.floor(a / b) * b)
        assert fx.evaluate(eqs["r"], look) == pytest.approx(math.fmod(a, b))


def test_if_equation_with_changing_condition_is_a_residual():
    f = flat("model M\n  Real x;\n  Real y;\nequation\n  if time < 1 then\n    x = 1;\n    y = 2;\n"
             "  elseif time < 2 then\n    x = 3;\n    y = x;\n  else\n    x = 5;\n    y = 6;\n"
             "    assert(x > 0, \"positive\");\n  end if;\nend M;")
    c1, c2 = Compare("<", fx.TIME, Num(1.0)), Compare("<", fx.TIME, Num(2.0))
    assert [(e.lhs, e.rhs) for e in f.equations] == [
        (Num(0.0), If(c1, fx.sub(Var("x"), Num(1.0)), If(c2, fx.sub(Var("x"), Num(3.0)),
                                                         fx.sub(Var("x"), Num(5.0))))),
        (Num(0.0), If(c1, fx.sub(Var("y"), Num(2.0)), If(c2, fx.sub(Var("y"), Var("x")),
                                                         fx.sub(Var("y"), Num(6.0)))))]
    (a,) = f.assertions  # only checked where the else-branch is active
    assert a.condition == Logic("or", Not(Logic("and", Not(c1), Not(c2))),
                                Compare(">", Var("x"), Num(0.0)))


def test_if_equation_with_discrete_condition_is_not_resolved_at_compile_time():
    f = flat("model M\n  Boolean on(start = true);\n  Real x;\nequation\n  if on then\n    x = 1;\n"
             "  else\n    x = 2;\n  end if;\n  when time > 1 then\n    on = false;\n  end when;\n"
             "end M;")
    assert f.equations[0].rhs == If(Var("on"), fx.sub(Var("x"), Num(1.0)),
                                    fx.sub(Var("x"), Num(2.0)))


def test_when_with_for_loop_arrays_and_if():
    f = flat("model M\n  parameter Integer N = 2;\n  Real x(start = 1, fixed = true);\n"
             "  discrete Real d[N];\n  Integer k;\nequation\n  der(x) = -x;\n"
             "  when {x < 0.5, x < 0.2} then\n    for i in 1:N loop\n      d[i] = i*x;\n"
             "    end for;\n    if x < 0.3 then\n      k = 1;\n    else\n      k = pre(k);\n"
             "    end if;\n  end when;\nend M;")
    (clause,) = f.when_clauses
    assert clause.branches[0].condition == Logic("or", Compare("<", Var("x"), Num(0.5)),
                                                 Compare("<", Var("x"), Num(0.2)))
    assert actions(f) == [
        ("assign", "d[1]", Var("x"), "", "error"),
        ("assign", "d[2]", fx.BinOp("*", Num(2.0), Var("x")), "", "error"),
        ("assign", "k", If(Compare("<", Var("x"), Num(0.3)), Num(1.0), pre("k")), "", "error")]


def test_when_equations_stay_equations():
    # the equations of a when-equation hold together (MLS 8.3.5): they are not
    # evaluated in order but sorted with the model (structure stage)
    f = flat("model M\n  Real x(start = 1, fixed = true);\n  discrete Real a;\n  discrete Real b;\n"
             "equation\n  der(x) = -x;\n  when x < 0.5 then\n    b = 2*a;\n    a = pre(a) + 1;\n"
             "  end when;\nend M;")
    assert actions(f) == [
        ("assign", "b", fx.BinOp("*", Num(2.0), fx.Var("a")), "", "error"),
        ("assign", "a", fx.BinOp("+", pre("a"), Num(1.0)), "", "error")]


def test_when_statement_reads_a_target_before_it_assigns_it_as_pre():
    f = flat("model M\n  Real x(start = 1, fixed = true);\n  discrete Real a;\n  discrete Real b;\n"
             "equation\n  der(x) = -x;\nalgorithm\n  when x < 0.5 then\n    b := 2*a;\n"
             "    a := a + 1;\n    b := b + a;\n  end when;\nend M;")
    two_pre_a = fx.BinOp("*", Num(2.0), pre("a"))
    a_new = fx.BinOp("+", pre("a"), Num(1.0))
    assert actions(f) == [
        ("assign", "b", fx.BinOp("+", two_pre_a, a_new), "", "error"),
        ("assign", "a", a_new, "", "error")]


FUNCS = """package P
  function sat
    input Real u;
    input Real limit = 2*lo;
    input Real lo = 1;
    output Real y;
    output Real clipped;
  protected
    Real a = abs(u);
  algorithm
    y := u;
    clipped := 0;
    if a > limit then
      y := sign(u)*limit;
      clipped := 1;
    end if;
  end sat;
  function poly
    input Real c[3];
    input Real x;
    input Integer n;
    output Real y = 0;
  algorithm
    for i in 1:3 loop
      y := y*x + c[i];
    end for;
    for j in 1:n loop
      y := y + j;
    end for;
    while y > 100 loop
      y := y / 2;
    end while;
  end poly;
  function csin
    input Real u;
    output Real y;
  external "C" y = sin(u) annotation(Library = "m", Include = "#include <math.h>",
    IncludeDirectory = "modelica://P/include", LibraryDirectory = "lib");
  end csin;
  model M
    Real x;
    Real y;
    Real z;
  equation
    x = sat(time, lo = 3);
    y = poly({1, 2, 3}, x, 2);
    z = csin(y);
  end M;
end P;
"""


def test_user_functions():
    f = flat(FUNCS, "P.M")
    x_eq, y_eq, z_eq = f.equations
    # defaults in input order, evaluated from earlier inputs at the call
    assert x_eq.rhs == Call("P.sat", (fx.TIME, fx.BinOp("*", Num(2.0), Num(3.0)), Num(3.0)))
    assert y_eq.rhs == Call("P.poly", (Num(1.0), Num(2.0), Num(3.0), Var("x"), Num(2.0)))
    assert z_eq.rhs == Call("P.csin", (Var("y"),))
    sat = f.functions["P.sat"]
    assert [(p.name, p.type, p.default) for p in sat.inputs] == [
        ("u", "Real", None), ("limit", "Real", fx.BinOp("*", Num(2.0), Var("lo"))),
        ("lo", "Real", Num(1.0))]
    assert [p.name for p in sat.outputs] == ["y", "clipped"]
    assert [p.name for p in sat.protected] == ["a"]
    assert [type(s) for s in sat.body] == [ff.Assign, ff.Assign, ff.Assign, ff.IfStatement]
    assert sat.body[0] == ff.Assign("a", Call("abs", (Var("u"),)), sat.body[0].span)
    (cond, then), = sat.body[3].branches
    assert cond == Compare(">", Var("a"), Var("limit"))
    assert [s.target for s in then] == ["y", "clipped"]
    poly = f.functions["P.poly"]
    assert [p.name for p in poly.inputs] == ["c[1]", "c[2]", "c[3]", "x", "n"]
    assert poly.inputs[4].type == "Integer"
    # the constant range is unrolled (c[i] are elements), 1:n stays a loop, as does while
    assigns = [s for s in poly.body if isinstance(s, ff.Assign)]
    assert [fx.to_text(s.value) for s in assigns] == \
        ["0", "y * x + c[1]", "y * x + c[2]", "y * x + c[3]"]
    loop, wloop = poly.body[-2:]
    assert isinstance(loop, ff.ForStatement) and (loop.index, loop.start, loop.stop) == \
        ("j", Num(1.0), Var("n"))
    assert loop.body == (ff.Assign("y", fx.add(Var("y"), Var("j")), loop.body[0].span),)
    assert isinstance(wloop, ff.WhileStatement)
    ext = f.functions["P.csin"].external
    assert (ext.c_name, ext.args, ext.output, ext.libraries, ext.include) == \
        ("sin", ("u",), "y", ("m",), "#include <math.h>")
    import os
    here = os.path.dirname(os.path.abspath("test.mdl"))
    assert ext.include_directories == (os.path.join(here, "include"),)
    assert ext.library_directories == (os.path.join(here, "lib"),)


@pytest.mark.parametrize("call, pos, message", [
    ("sat(1, 2, 3, 4)", (45, 9), "takes 3 input(s), got 4"),
    ("sat(1, limt = 2)", (45, 23), "has no input 'limt'"),
    ("sat(lo = 2)", (45, 9), "gives no value for input 'u'"),
    ("sat(1, u = 2)", (45, 20), "input 'u' of 'P.sat' is given twice"),
    ("nofunc(1)", (45, 9), "unknown function 'nofunc'"),
])
def test_function_call_errors(call, pos, message):
    line, col, msg = err(FUNCS.replace("x = sat(time, lo = 3);", f"x = {call};"), "P.M")
    assert message in msg and (line, col) == pos, (line, col, msg)


@pytest.mark.parametrize("body, pos, message", [
    ("  input Real u;\n  output Real y;\nalgorithm\n  u := 1;\n  y := 2;\n", (5, 3),
     "'u' is an input of function 'f' and cannot be assigned"),
    ("  input Real u;\n  output Real y;\n  output Real z;\nalgorithm\n  y := u;\n", (4, 15),
     "output 'z' of function 'f' is never assigned"),
    ("  input Real u;\n  output Real y;\nalgorithm\n  y := f(u);\n", (5, 8), "recursive"),
    ("  input Real u;\n  output Real y;\nalgorithm\n  when u > 1 then\n    y := 1;\n"
     "  end when;\n", (5, 3), "when-statement cannot be used in a function"),
])
def test_function_definition_errors(body, pos, message):
    text = f"function f\n{body}end f;\nmodel M\n  Real x = f(time);\nend M;\n"
    line, col, msg = err(text)
    assert message in msg and (line, col) == pos, (line, col, msg)


def test_model_algorithm_becomes_equations_and_when_clauses():
    f = flat("model M\n  parameter Integer N = 3;\n  Real x(start = 1, fixed = true);\n  Real y;\n"
             "  Real s(start = 5);\n  Integer n;\nequation\n  der(x) = -x;\nalgorithm\n  y := 0;\n"
             "  if x > 0.5 then\n    y := x;\n  end if;\n  for i in 1:N loop\n    y := y + i;\n"
             "  end for;\n  s := s + y;\n  assert(s > 0, \"s\");\n  when x < 0.5 then\n"
             "    n := pre(n) + 1;\n    n := n * 2;\n    reinit(x, n);\n  end when;\nend M;")
    c = Compare(">", Var("x"), Num(0.5))
    y_val = fx.add(fx.add(fx.add(If(c, Var("x"), Num(0.0)), Num(1.0)), Num(2.0)), Num(3.0))
    eqs = [(e.lhs, e.rhs) for e in f.equations[1:]]
    # s is read before it is assigned: a continuous variable starts from its start value
    assert eqs == [(Var("y"), y_val), (Var("s"), fx.add(Num(5.0), y_val))]
    (a,) = f.assertions
    assert a.condition == Compare(">", fx.add(Num(5.0), y_val), Num(0.0))
    n_val = fx.BinOp("*", fx.BinOp("+", pre("n"), Num(1.0)), Num(2.0))
    assert actions(f) == [("assign", "n", n_val, "", "error"), ("reinit", "x", n_val, "", "error")]


def test_discrete_variable_read_before_assignment_takes_pre():
    f = flat("model M\n  Integer k;\n  Real u = time;\nalgorithm\n  if u > 1 then\n    k := k + 1;\n"
             "  end if;\nend M;")
    (eq,) = [e for e in f.equations if e.lhs == Var("k")]
    assert eq.rhs == If(Compare(">", Var("u"), Num(1.0)), fx.add(pre("k"), Num(1.0)), pre("k"))


@pytest.mark.parametrize("text, pos, message", [
    ("model M\n  Real x;\nequation\n  reinit(x, 1);\nend M;", (4, 3),
     "reinit() may only be used inside a when-clause"),
    ("model M\n  Real x;\nequation\n  x = 1;\n  when x > 1 then\n    x + 1 = 2;\n  end when;\nend M;",
     (6, 5), "must be a variable"),
    ("model M\n  Real x;\n  Real y;\nequation\n  der(x) = 1;\n  when x > 1 then\n"
     "    reinit(y, 1);\n  end when;\n  y = 2;\nend M;", None, None),
    ("model M\n  parameter Real p = 1;\nequation\n  when time > 1 then\n    p = 2;\n  end when;\n"
     "end M;", (5, 5), "'p' is a parameter and cannot be assigned"),
    ("model M\n  Real x;\nequation\n  when time > 1 then\n    x = 1;\n    x = 2;\n  end when;\n"
     "end M;", (6, 5), "'x' is assigned twice"),
    ("model M\n  Real x;\nequation\n  when time > 1 then\n    when time > 2 then\n      x = 1;\n"
     "    end when;\n  end when;\nend M;", (5, 5), "cannot be nested"),
    ("model M\n  Real x;\nalgorithm\n  while x < 1 loop\n    x := 1;\n  end while;\nend M;",
     (4, 3), "while-loops are only supported in functions"),
    ("model M\n  Real x;\ninitial algorithm\n  when time > 1 then\n    x := 1;\n  end when;\n"
     "end M;", (3, 1), "an initial algorithm cannot contain a when-statement"),
    ("model M\n  Real x;\nequation\n  x = pre(2*x);\nend M;", (4, 11),
     "pre() needs a variable"),
    ("model M\n  Real x;\nequation\n  x = time;\n  assert(x > 0, \"m\", level = 3);\nend M;",
     (5, 30), "the level of assert()"),
    ("model M\n  Real x;\nequation\n  if x > 0 then\n    x = 1;\n  else\n    x = 2;\n    x = 3;\n"
     "  end if;\nend M;", (4, 3), "different numbers of equations"),
])
def test_positioned_errors(text, pos, message):
    if pos is None:  # reinit of a non-state is the events stage's to report
        f = flat(text)
        assert actions(f) == [("reinit", "y", Num(1.0), "", "error")]
        return
    line, col, msg = err(text)
    assert message in msg and (line, col) == pos, (line, col, msg)


def test_when_action_span_is_the_equation():
    f = flat(BALL)
    a = f.when_clauses[0].branches[0].actions[2]
    assert isinstance(a, WhenAction) and (a.span.line, a.span.col) == (14, 5)


def test_function_in_a_parameter_is_evaluated_at_compile_time():
    f = flat(FUNCS.replace("    Real x;\n    Real y;\n    Real z;\n",
                           "    parameter Real p = poly({1, 2, 3}, 2, 3);\n"
                           "    parameter Real q = sat(-5, lo = 1.5);\n"
                           "    Real x;\n    Real y;\n    Real z;\n"), "P.M")
    # poly: Horner 1*2^2 + 2*2 + 3 = 11, plus 1 + 2 + 3 = 17; sat(-5, limit 3) = -3
    assert f.variables["p"].value == 17.0
    assert f.variables["q"].value == -3.0


def test_external_function_in_a_parameter_is_a_clear_error():
    line, col, msg = err(FUNCS.replace("    Real x;\n", "    parameter Real p = csin(1);\n"
                                       "    Real x;\n"), "P.M")
    assert "external function 'P.csin' cannot be evaluated" in msg and line == 41
