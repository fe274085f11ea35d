"""The functions stage: inlined calls give the values the algorithm computes.

The truth is an interpreter of the statement IR written here, independent of
the symbolic execution in mdlc/functions.py: it runs the statements one by one
on numbers, the way the algorithm reads.
"""
from __future__ import annotations

import math
import random

import pytest

from mdlc.functions import Inliner, check_recursion, functions as functions_stage
from mdlc.ir.expr import BinOp, Call, Compare, If, Logic, Neg, Num, Var, evaluate, walk
from mdlc.ir.flat import FlatEquation, FlatModel, FlatVariable
from mdlc.ir.functions import (Assign, Break, CallStatement, External, FlatFunction, ForStatement,
                               IfStatement, Param, Return, WhileStatement)
from mdlc.ir.source import MdlcError, Span

SPAN = Span("f.mdl", 3, 5)


# ---------------------------------------------------------------- an interpreter (the truth)

class _Returned(Exception):
    pass


class _Broke(Exception):
    pass


def interpret(f: FlatFunction, args: list[float], functions: dict[str, FlatFunction]) -> float:
    env: dict[str, float] = {p.name: a for p, a in zip(f.inputs, args)}

    def ev(e) -> float:
        def lookup(v: Var) -> float:
            name = v.name
            for idx in ("i", "j"):  # subscripts in loop indices, 'a[i]'
                if f"[{idx}]" in name and idx in env:
                    name = name.replace(f"[{idx}]", f"[{int(env[idx])}]")
            return env[name]
        return evaluate(_calls_to_values(e, ev), lookup)

    def run(body) -> None:
        for s in body:
            if isinstance(s, Assign):
                target = s.target
                for idx in ("i", "j"):
                    if f"[{idx}]" in target and idx in env:
                        target = target.replace(f"[{idx}]", f"[{int(env[idx])}]")
                env[target] = ev(s.value)
            elif isinstance(s, IfStatement):
                for cond, branch in s.branches:
                    if ev(cond):
                        run(branch)
                        break
                else:
                    run(s.else_body)
            elif isinstance(s, ForStatement):
                value, step, stop = ev(s.start), ev(s.step), ev(s.stop)
                try:
                    while (value <= stop) if step > 0 else (value >= stop):
                        env[s.index] = value
                        run(s.body)
                        value += step
                except _Broke:
                    pass
            elif isinstance(s, WhileStatement):
                try:
                    while ev(s.condition):
                        run(s.body)
                except _Broke:
                    pass
            elif isinstance(s, Return):
                raise _Returned
            elif isinstance(s, Break):
                raise _Broke
            elif isinstance(s, CallStatement):
                pass

    for p in f.outputs + f.protected:
        if p.default is not None:
            env[p.name] = ev(p.default)
    try:
        run(f.body)
    except _Returned:
        pass
    return env[f.outputs[0].name]

    # nested calls: evaluated by the interpreter itself


def _calls_to_values(e, ev):
    """Replace user calls inside e by Num(their interpreted value)."""
    from mdlc.ir.expr import children, rebuild
    if isinstance(e, Call) and e.func in _FUNCS:
        return Num(interpret(_FUNCS[e.func], [ev(a) for a in e.args], _FUNCS))
    kids = children(e)
    if not kids:
        return e
    return rebuild(e, tuple(_calls_to_values(k, ev) for k in kids))


def V(n):
    return Var(n)


def N(x):
    return Num(float(x))


# sat(u, lim): if/elseif/else
SAT = FlatFunction("P.sat", (Param("u"), Param("lim")), (Param("y"),), body=(
    IfStatement(((Compare(">", V("u"), V("lim")), (Assign("y", V("lim")),)),
                 (Compare("<", V("u"), Neg(V("lim"))), (Assign("y", Neg(V("lim"))),))),
                (Assign("y", V("u")),)),))

# poly(x): Horner over coefficients a[1..4] in a for-loop with subscripts
POLY = FlatFunction("P.poly", (Param("x"),), (Param("y"),),
                    protected=(Param("a[1]", default=N(2)), Param("a[2]", default=N(-3)),
                               Param("a[3]", default=N(0.5)), Param("a[4]", default=N(1))),
                    body=(Assign("y", N(0)),
                          ForStatement("i", N(4), N(-1), N(1), (
                              Assign("y", BinOp("+", BinOp("*", V("y"), V("x")), V("a[i]"))),)),))

# early(u): return inside an if, code after it
EARLY = FlatFunction("P.early", (Param("u"),), (Param("y"),), body=(
    Assign("y", N(0)),
    IfStatement(((Compare("<", V("u"), N(0)), (Assign("y", N(-1)), Return())),), ()),
    Assign("y", BinOp("*", V("u"), N(2))),
    IfStatement(((Compare(">", V("y"), N(3)), (Return(),)),), ()),
    Assign("y", BinOp("+", V("y"), N(10))),
))

# first(u): for with a conditional break: the first k in 1..5 with k*k > u, else 99
FIRST = FlatFunction("P.first", (Param("u"),), (Param("y"),), body=(
    Assign("y", N(99)),
    ForStatement("i", N(1), N(1), N(5), (
        IfStatement(((Compare(">", BinOp("*", V("i"), V("i")), V("u")),
                      (Assign("y", V("i")), Break())),), ()),)),
))

# nested(u): calls sat and poly
NESTED = FlatFunction("P.nested", (Param("u"),), (Param("y"),), protected=(Param("w"),), body=(
    Assign("w", Call("P.sat", (BinOp("*", V("u"), N(3)), N(2)))),
    Assign("y", BinOp("+", Call("P.poly", (V("w"),)), Call("sin", (V("u"),)))),
))

# newton_sqrt(a): a while loop: opaque
NSQRT = FlatFunction("P.nsqrt", (Param("a"),), (Param("y"),), body=(
    Assign("y", BinOp("+", V("a"), N(1))),
    WhileStatement(Compare(">", Call("abs", (BinOp("-", BinOp("*", V("y"), V("y")), V("a")),)),
                           BinOp("*", N(1e-12), V("a"))),
                   (Assign("y", BinOp("*", N(0.5), BinOp("+", V("y"),
                                                         BinOp("/", V("a"), V("y"))))),)),
))

_FUNCS = {f.name: f for f in (SAT, POLY, EARLY, FIRST, NESTED, NSQRT)}


def _inline(f: FlatFunction, arg_names: list[str]):
    return Inliner(_FUNCS).call(f, tuple(Var(a) for a in arg_names))


@pytest.mark.parametrize("f", [SAT, POLY, EARLY, FIRST, NESTED], ids=lambda f: f.name)
def test_inlined_expression_matches_the_algorithm(f):
    names = [f"arg{k}" for k in range(len(f.inputs))]
    e = _inline(f, names)
    assert not any(isinstance(n, Call) and n.func in _FUNCS for n in walk(e)), "not inlined"
    rng = random.Random(7)
    points = [[rng.uniform(-5, 5) for _ in names] for _ in range(200)]
    points += [[x] + [2.0] * (len(names) - 1) for x in (-2, -1, 0, 1, 1.5, 2, 4, 9, 16, 25, 26)]
    for args in points:
        values = dict(zip(names, args))
        got = evaluate(e, lambda v: values[v.name])
        want = interpret(f, args, _FUNCS)
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12), (f.name, args)


def test_constant_conditions_pick_one_branch():
    e = Inliner(_FUNCS).call(SAT, (Num(5.0), Num(2.0)))
    assert e == Num(2.0)
    e = Inliner(_FUNCS).call(SAT, (Var("x"), Num(2.0)))
    assert isinstance(e, If)


def test_unrolled_loop_has_no_if():
    e = _inline(POLY, ["x"])
    assert not any(isinstance(n, If) for n in walk(e))


def test_while_loop_stays_a_call():
    e = _inline(NSQRT, ["a"])
    assert e == Call("P.nsqrt", (Var("a"),))


def test_loop_over_an_input_range_stays_a_call():
    f = FlatFunction("P.sumto", (Param("n", "Integer"),), (Param("y"),), body=(
        Assign("y", N(0)),
        ForStatement("i", N(1), N(1), V("n"), (Assign("y", BinOp("+", V("y"), V("i"))),)),))
    funcs = {"P.sumto": f}
    assert Inliner(funcs).call(f, (Var("k"),)) == Call("P.sumto", (Var("k"),))
    # with a literal argument the range is constant: 1 + 2 + 3 + 4
    assert evaluate(Inliner(funcs).call(f, (Num(4.0),)), lambda v: 0.0) == 10.0


def test_recursion_is_a_positioned_error():
    g = FlatFunction("P.g", (Param("u"),), (Param("y"),), body=(
        Assign("y", Call("P.h", (V("u"),))),), span=SPAN)
    h = FlatFunction("P.h", (Param("u"),), (Param("y"),), body=(
        Assign("y", Call("P.g", (V("u"),))),), span=Span("f.mdl", 9, 1))
    with pytest.raises(MdlcError) as err:
        check_recursion({"P.g": g, "P.h": h})
    assert "recursive" in str(err.value)
    assert err.value.diagnostics[0].span is not None


def test_unassigned_output_is_an_error():
    f = FlatFunction("P.bad", (Param("u"),), (Param("y"),), body=(
        IfStatement(((Compare(">", V("u"), N(0)), (Assign("y", N(1)),)),), ()),), span=SPAN)
    with pytest.raises(MdlcError) as err:
        Inliner({"P.bad": f}).call(f, (Var("x"),))
    assert "not assigned" in str(err.value)
    assert err.value.diagnostics[0].span == SPAN


def _model(equations, funcs) -> FlatModel:
    variables = {n: FlatVariable(n, "continuous", "local", "Real", SPAN)
                 for n in ("x", "y", "z")}
    return FlatModel("M", variables, [FlatEquation(l, r, "", SPAN, "user") for l, r in equations],
                     [], {}, [], [], [], functions=dict(funcs))


def test_stage_inlines_and_hides_opaque_calls():
    ext = FlatFunction("P.ctrl", (Param("u"),), (Param("y"),),
                       external=External("ctrl", ("u",), "y"))
    funcs = dict(_FUNCS, **{"P.ctrl": ext})
    m = _model([(Var("y"), Call("P.sat", (Var("x"), Num(1.0)))),
                (Var("z"), BinOp("+", Call("P.nsqrt", (Var("x"),)),
                                 Call("P.ctrl", (Call("P.nsqrt", (Var("x"),)),))))], funcs)
    out = functions_stage(m)
    hidden = [v for v in out.variables.values() if v.hidden]
    # nsqrt(x) is shared by both of its uses; ctrl gets its own
    assert sorted(v.name for v in hidden) == ["P.ctrl#1", "P.nsqrt#1"]
    eqs = {eq.lhs: eq.rhs for eq in out.equations}
    assert eqs[Var("P.nsqrt#1")] == Call("P.nsqrt", (Var("x"),))
    assert eqs[Var("P.ctrl#1")] == Call("P.ctrl", (Var("P.nsqrt#1"),))
    assert eqs[Var("z")] == BinOp("+", Var("P.nsqrt#1"), Var("P.ctrl#1"))
    assert not any(isinstance(n, Call) for n in walk(eqs[Var("y")]))
    # codegen gets only the functions still called
    assert sorted(out.functions) == ["P.ctrl", "P.nsqrt"]


def test_logic_and_nested_inline_values():
    # y := if u > 0 and u < 1 then nested(u) else -u, through a wrapper
    w = FlatFunction("P.w", (Param("u"),), (Param("y"),), body=(
        Assign("y", If(Logic("and", Compare(">", V("u"), N(0)), Compare("<", V("u"), N(1))),
                       Call("P.nested", (V("u"),)), Neg(V("u")))),))
    funcs = dict(_FUNCS, **{"P.w": w})
    e = Inliner(funcs).call(w, (BinOp("*", Var("x"), Num(0.5)),))
    for x in (-1.0, 0.3, 1.2, 1.9, 3.0):
        want = interpret(NESTED, [x * 0.5], _FUNCS) if 0 < x * 0.5 < 1 else -x * 0.5
        assert evaluate(e, lambda v: x) == pytest.approx(want, rel=1e-12)
    assert math.isfinite(evaluate(e, lambda v: 0.3))


# ---------------------------------------------------------------- C emission

# count(u): while with break and an assert, Integer output
COUNT = FlatFunction("P.count", (Param("u"),), (Param("n", "Integer"),), protected=(Param("s"),),
                     body=(
    CallStatement("assert", (Compare(">=", V("u"), N(0)),), "u must not be negative"),
    Assign("n", N(0)), Assign("s", N(0)),
    WhileStatement(Compare("<", V("s"), N(1e9)), (
        Assign("n", BinOp("+", V("n"), N(1))),
        Assign("s", BinOp("+", V("s"), V("n"))),
        IfStatement(((Compare(">", V("s"), V("u")), (Break(),)),), ()),)),
))


def test_emitted_c_builds_warning_free_and_computes_the_algorithm(tmp_path):
    import subprocess
    from mdlc.codegen.cfunctions import emit
    funcs = {f.name: f for f in (SAT, EARLY, FIRST, NSQRT, COUNT)}
    _FUNCS["P.count"] = COUNT  # the interpreter's function table
    code = emit(funcs)
    assert code.build_info == {}
    points = [-3.0, -1.0, -0.2, 0.0, 0.7, 1.0, 1.6, 2.5, 4.0, 9.0, 17.5, 30.0]
    cases = [("P.sat", (x, 1.5)) for x in points] + [("P.early", (x,)) for x in points] + \
        [("P.first", (x,)) for x in points] + [("P.nsqrt", (abs(x),)) for x in points] + \
        [("P.count", (abs(x),)) for x in points]
    calls = "\n".join(f'    printf("%.17g\\n", {code.c_names[name]}({", ".join(map(repr, args))}));'
                      for name, args in cases)
    src = tmp_path / "t.c"
    src.write_text("#include <math.h>\n#include <stdio.h>\n#include <stdarg.h>\n"
                   "enum { MDLC_WARNING = 1, MDLC_ERROR = 3 };\n"
                   "static void mdlc_report(int s, const char *fmt, ...) { (void)s; (void)fmt; }\n"
                   + code.text + "\nint main(void)\n{\n" + calls + "\n    return 0;\n}\n")
    exe = tmp_path / "t"
    proc = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic",
                           "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                           str(src), "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    for (name, args), text in zip(cases, out):
        want = interpret(funcs[name], list(args), _FUNCS)
        assert float(text) == pytest.approx(want, rel=1e-13, abs=1e-13), (name, args)


def test_external_wrapper_prototype_and_build_info():
    from mdlc.codegen.cfunctions import emit
    ext = FlatFunction("P.lim", (Param("u"), Param("k", "Integer")), (Param("y"),),
                       external=External("lim_c", ("u", "k", "y"), "", libraries=("m",),
                                         include_directories=("/x/inc",)))
    code = emit({"P.lim": ext})
    assert "void lim_c(double l_u, int l_k, double *l_y);" in code.text
    assert "lim_c(l_u, (int)l_k, &l_y_value);" in code.text
    externals = code.build_info.pop("externals")
    assert code.build_info == {"include_directories": ["/x/inc"], "libraries": ["m"]}
    # what build.py needs to name this declaration when gcc cannot find its parts
    assert externals == [{"function": "P.lim", "c_name": "lim_c", "include": "",
                          "libraries": ["m"], "include_directories": ["/x/inc"],
                          "library_directories": [], "span": None}]
    bad = FlatFunction("P.bad", (Param("u"),), (Param("y"),),
                       external=External("evaluate", ("u",), "y"), span=SPAN)
    with pytest.raises(MdlcError):
        emit({"P.bad": bad})
