"""Flat scalar expressions: what every stage after elaborate computes with.

Names are resolved flat variable names ('R1.v', 'R[3].i'); arrays are
expanded; parameters are referenced by name (their values live in the
FlatModel). `Var(name, der=k)` is the k-th time derivative of a variable, so
der(der(x)) is Var('x', 2) and index reduction can add orders freely.

Example: `der(C.v) = C.i / C.C` flattens to
    Equation(Var('C.v', 1), BinOp('/', Var('C.i'), Var('C.C')))
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterator, Union


@dataclass(frozen=True, slots=True)
class Num:
    value: float


@dataclass(frozen=True, slots=True)
class Var:
    name: str  # flat variable name
    der: int = 0  # derivative order


@dataclass(frozen=True, slots=True)
class Time:
    pass


@dataclass(frozen=True, slots=True)
class BinOp:
    op: str  # '+', '-', '*', '/', '^'
    left: "Expr"
    right: "Expr"


@dataclass(frozen=True, slots=True)
class Neg:
    operand: "Expr"


@dataclass(frozen=True, slots=True)
class Compare:
    op: str  # '<', '<=', '>', '>=', '==', '<>'
    left: "Expr"
    right: "Expr"


@dataclass(frozen=True, slots=True)
class Logic:
    op: str  # 'and', 'or'
    left: "Expr"
    right: "Expr"


@dataclass(frozen=True, slots=True)
class Not:
    operand: "Expr"


@dataclass(frozen=True, slots=True)
class Call:
    func: str  # one of FUNCTIONS
    args: tuple["Expr", ...]


@dataclass(frozen=True, slots=True)
class If:
    cond: "Expr"
    then: "Expr"
    orelse: "Expr"


Expr = Union[Num, Var, Time, BinOp, Neg, Compare, Logic, Not, Call, If]

TIME = Time()
ZERO = Num(0.0)
ONE = Num(1.0)

# name -> number of arguments
FUNCTIONS: dict[str, int] = {
    "sin": 1, "cos": 1, "tan": 1, "asin": 1, "acos": 1, "atan": 1, "atan2": 2,
    "sinh": 1, "cosh": 1, "tanh": 1, "exp": 1, "log": 1, "log10": 1, "sqrt": 1,
    "abs": 1, "sign": 1, "min": 2, "max": 2, "floor": 1, "ceil": 1,
}

# Event operators, kept as Call nodes from elaborate until the events stage
# replaces them by event memory (see ir/events.py): name -> number of arguments.
# pre(x) takes a Var; noEvent(e) marks e's relations as not generating events.
EVENT_OPERATORS: dict[str, int] = {"pre": 1, "sample": 2, "initial": 0, "terminal": 0,
                                   "noEvent": 1}

_PYFUNC: dict[str, Callable[..., float]] = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
    "atan": math.atan, "atan2": math.atan2, "sinh": math.sinh, "cosh": math.cosh,
    "tanh": math.tanh, "exp": math.exp, "log": math.log, "log10": math.log10,
    "sqrt": math.sqrt, "abs": abs, "sign": lambda a: float((a > 0) - (a < 0)),
    "min": min, "max": max, "floor": math.floor, "ceil": math.ceil,
    # compile-time values (parameter expressions): no event is in progress
    "noEvent": lambda a: a, "pre": lambda a: a, "initial": lambda: 0.0,
    "terminal": lambda: 0.0,
}


def children(e: Expr) -> tuple[Expr, ...]:
    if isinstance(e, (BinOp, Compare, Logic)):
        return (e.left, e.right)
    if isinstance(e, (Neg, Not)):
        return (e.operand,)
    if isinstance(e, Call):
        return e.args
    if isinstance(e, If):
        return (e.cond, e.then, e.orelse)
    return ()


def walk(e: Expr) -> Iterator[Expr]:
    """All nodes of e, iteratively (deep sums must not hit the recursion limit)."""
    stack = [e]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(children(node))


def variables(e: Expr) -> set[Var]:
    """The Vars in e (a hot path: type dispatch instead of children())."""
    out: set[Var] = set()
    stack = [e]
    pop, push = stack.pop, stack.append
    while stack:
        n = pop()
        t = type(n)
        if t is Var:
            out.add(n)  # type: ignore[arg-type]
        elif t is BinOp or t is Compare or t is Logic:
            push(n.left)  # type: ignore[union-attr]
            push(n.right)  # type: ignore[union-attr]
        elif t is Neg or t is Not:
            push(n.operand)  # type: ignore[union-attr]
        elif t is Call:
            stack.extend(n.args)  # type: ignore[union-attr]
        elif t is If:
            push(n.cond)  # type: ignore[union-attr]
            push(n.then)  # type: ignore[union-attr]
            push(n.orelse)  # type: ignore[union-attr]
    return out


def depends_on_time(e: Expr) -> bool:
    return any(isinstance(n, Time) for n in walk(e))


def rebuild(e: Expr, kids: tuple[Expr, ...]) -> Expr:
    if isinstance(e, BinOp):
        return BinOp(e.op, kids[0], kids[1])
    if isinstance(e, Compare):
        return Compare(e.op, kids[0], kids[1])
    if isinstance(e, Logic):
        return Logic(e.op, kids[0], kids[1])
    if isinstance(e, Neg):
        return Neg(kids[0])
    if isinstance(e, Not):
        return Not(kids[0])
    if isinstance(e, Call):
        return Call(e.func, kids)
    if isinstance(e, If):
        return If(kids[0], kids[1], kids[2])
    return e


def substitute(e: Expr, mapping: Callable[[Var], Expr | None]) -> Expr:
    """Replace every Var v for which mapping(v) is not None."""
    if isinstance(e, Var):
        r = mapping(e)
        return e if r is None else r
    kids = children(e)
    if not kids:
        return e
    new = tuple(substitute(k, mapping) for k in kids)
    return e if new == kids else rebuild(e, new)


def evaluate(e: Expr, lookup: Callable[[Var], float], time: float = 0.0,
             call: Callable[[str, list[float]], float] | None = None) -> float:
    """Numeric value of e (used for compile-time parameter evaluation); `call`
    evaluates calls of functions that are not builtins (user functions)."""
    if isinstance(e, Num):
        return e.value
    if isinstance(e, Var):
        return lookup(e)
    if isinstance(e, Time):
        return time
    if isinstance(e, Neg):
        return -evaluate(e.operand, lookup, time, call)
    if isinstance(e, Not):
        return float(not evaluate(e.operand, lookup, time, call))
    if isinstance(e, If):
        c = evaluate(e.cond, lookup, time, call)
        return evaluate(e.then if c else e.orelse, lookup, time, call)
    if isinstance(e, Call):
        values = [evaluate(a, lookup, time, call) for a in e.args]
        if e.func not in _PYFUNC and call is not None:
            return float(call(e.func, values))
        return float(_PYFUNC[e.func](*values))
    a = evaluate(e.left, lookup, time, call)  # type: ignore[union-attr]
    b = evaluate(e.right, lookup, time, call)  # type: ignore[union-attr]
    if isinstance(e, BinOp):
        if e.op == "+":
            return a + b
        if e.op == "-":
            return a - b
        if e.op == "*":
            return a * b
        if e.op == "/":
            return a / b
        return a ** b
    if isinstance(e, Logic):
        return float(bool(a) and bool(b)) if e.op == "and" else float(bool(a) or bool(b))
    return float({"<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b,
                  "==": a == b, "<>": a != b}[e.op])  # type: ignore[union-attr]


# ---------------------------------------------------------------- printing

_PREC = {"or": 1, "and": 2, "not": 3, "cmp": 4, "+": 5, "-": 5, "*": 6, "/": 6, "neg": 7, "^": 8}


def to_text(e: Expr) -> str:
    """Modelica-like text, for messages, comments and the --emit printers."""
    return _text(e, 0)


def _wrap(s: str, prec: int, outer: int) -> str:
    return f"({s})" if prec < outer else s


def _text(e: Expr, outer: int) -> str:
    # a hot path (comments of the generated code): exact type tests, most
    # frequent first
    t = type(e)
    if t is Var:
        s = e.name  # type: ignore[union-attr]
        for _ in range(e.der):  # type: ignore[union-attr]
            s = f"der({s})"
        return s
    if t is BinOp:
        op = e.op  # type: ignore[union-attr]
        p = _PREC[op]
        right_p = p + 1 if op in "-/^" else p
        left_p = p + 1 if op == "^" else p
        s = f"{_text(e.left, left_p)} {op} {_text(e.right, right_p)}"  # type: ignore[union-attr]
        return f"({s})" if p < outer else s
    if t is Num:
        v = e.value  # type: ignore[union-attr]
        return repr(int(v)) if abs(v) < 1e15 and v == int(v) else repr(v)  # inf, nan: repr
    if t is Time:
        return "time"
    if t is Neg:
        return _wrap("-" + _text(e.operand, _PREC["neg"] + 1), _PREC["neg"], outer)  # type: ignore[union-attr]
    if t is Not:
        return _wrap("not " + _text(e.operand, _PREC["not"] + 1), _PREC["not"], outer)  # type: ignore[union-attr]
    if t is Call:
        return f"{e.func}({', '.join(_text(a, 0) for a in e.args)})"  # type: ignore[union-attr]
    if t is If:
        return _wrap(f"if {_text(e.cond, 0)} then {_text(e.then, 0)} else {_text(e.orelse, 0)}",  # type: ignore[union-attr]
                     0, outer + 1 if outer else 0)
    if t is Compare:
        p = _PREC["cmp"]
        return _wrap(f"{_text(e.left, p + 1)} {e.op} {_text(e.right, p + 1)}", p, outer)  # type: ignore[union-attr]
    if t is Logic:
        p = _PREC[e.op]  # type: ignore[union-attr]
        return _wrap(f"{_text(e.left, p)} {e.op} {_text(e.right, p + 1)}", p, outer)  # type: ignore[union-attr]
    raise TypeError(e)


# ---------------------------------------------------------------- building helpers

def _is(e: Expr, value: float) -> bool:
    """e == Num(value), without the dataclass comparison (a hot path)."""
    return type(e) is Num and e.value == value  # type: ignore[union-attr]


# Two numbers fold exactly as IEEE 754 computes them (Python floats do, inf and
# NaN included); x + 0 -> x and 0 * x -> 0 are kept for expressions only, where
# they are the usual symbolic simplifications.

def add(a: Expr, b: Expr) -> Expr:
    if type(a) is Num and type(b) is Num:
        return Num(a.value + b.value)  # type: ignore[union-attr]
    if _is(a, 0.0):
        return b
    if _is(b, 0.0):
        return a
    if type(b) is Neg:
        return BinOp("-", a, b.operand)  # type: ignore[union-attr]
    return BinOp("+", a, b)


def sub(a: Expr, b: Expr) -> Expr:
    if type(a) is Num and type(b) is Num:
        return Num(a.value - b.value)  # type: ignore[union-attr]
    if _is(b, 0.0):
        return a
    if _is(a, 0.0):
        return neg(b)
    return BinOp("-", a, b)


def mul(a: Expr, b: Expr) -> Expr:
    if type(a) is Num and type(b) is Num:
        return Num(a.value * b.value)  # type: ignore[union-attr]  # 0 * inf is NaN
    if _is(a, 0.0) or _is(b, 0.0):
        return ZERO
    if _is(a, 1.0):
        return b
    if _is(b, 1.0):
        return a
    return BinOp("*", a, b)


def neg(a: Expr) -> Expr:
    if isinstance(a, Num):
        return Num(-a.value)
    if isinstance(a, Neg):
        return a.operand
    return Neg(a)


def signed_sum(terms: list[tuple[int, Expr]]) -> Expr:
    """sum(sign * term) with signs +1/-1, built left to right without recursion depth."""
    out: Expr = ZERO
    for sign, term in terms:
        out = add(out, term) if sign > 0 else sub(out, term)
    return out


def time_derivative(e: Expr) -> Expr:
    """d/dt of e, with d/dt Var(x, k) = Var(x, k+1) for every variable.

    Parameters must have been replaced or be treated as constants by the
    caller: pass `is_constant` through `time_derivative_with`.
    """
    return time_derivative_with(e, lambda v: False)


def time_derivative_with(e: Expr, is_constant: Callable[[Var], bool]) -> Expr:
    d = lambda x: time_derivative_with(x, is_constant)  # noqa: E731
    if isinstance(e, Num):
        return ZERO
    if isinstance(e, Var):
        return ZERO if is_constant(e) else Var(e.name, e.der + 1)
    if isinstance(e, Time):
        return ONE
    if isinstance(e, Neg):
        return neg(d(e.operand))
    if isinstance(e, (Compare, Logic, Not)):
        return ZERO  # piecewise constant between events
    if isinstance(e, If):
        return If(e.cond, d(e.then), d(e.orelse))
    if isinstance(e, BinOp):
        a, b = e.left, e.right
        if e.op == "+":
            return add(d(a), d(b))
        if e.op == "-":
            return sub(d(a), d(b))
        if e.op == "*":
            return add(mul(d(a), b), mul(a, d(b)))
        if e.op == "/":
            return BinOp("/", sub(mul(d(a), b), mul(a, d(b))), BinOp("^", b, Num(2.0)))
        # a^b = exp(b log a): d = a^b (b' log a + b a'/a); constant exponent is common
        db = d(b)
        if db == ZERO:
            return mul(mul(b, BinOp("^", a, sub(b, ONE))), d(a))
        return mul(e, add(mul(db, Call("log", (a,))), BinOp("/", mul(b, d(a)), a)))
    if isinstance(e, Call) and e.func in ("pre", "sample", "initial", "terminal"):
        return ZERO  # piecewise constant: changes only at events
    if isinstance(e, Call) and e.func == "noEvent":
        return Call("noEvent", (d(e.args[0]),))
    if isinstance(e, Call):
        f, args = e.func, e.args
        x = args[0]
        dx = d(x)
        table: dict[str, Callable[[], Expr]] = {
            "sin": lambda: mul(Call("cos", (x,)), dx),
            "cos": lambda: neg(mul(Call("sin", (x,)), dx)),
            "tan": lambda: BinOp("/", dx, BinOp("^", Call("cos", (x,)), Num(2.0))),
            "asin": lambda: BinOp("/", dx, Call("sqrt", (sub(ONE, BinOp("^", x, Num(2.0))),))),
            "acos": lambda: neg(BinOp("/", dx, Call("sqrt", (sub(ONE, BinOp("^", x, Num(2.0))),)))),
            "atan": lambda: BinOp("/", dx, add(ONE, BinOp("^", x, Num(2.0)))),
            "sinh": lambda: mul(Call("cosh", (x,)), dx),
            "cosh": lambda: mul(Call("sinh", (x,)), dx),
            "tanh": lambda: mul(sub(ONE, BinOp("^", Call("tanh", (x,)), Num(2.0))), dx),
            "exp": lambda: mul(e, dx),
            "log": lambda: BinOp("/", dx, x),
            "log10": lambda: BinOp("/", dx, mul(x, Num(math.log(10.0)))),
            "sqrt": lambda: BinOp("/", dx, mul(Num(2.0), e)),
            "abs": lambda: mul(Call("sign", (x,)), dx),
            "sign": lambda: ZERO, "floor": lambda: ZERO, "ceil": lambda: ZERO,
        }
        if f in table:
            return table[f]()
        if f == "atan2":
            y, xx = args
            return BinOp("/", sub(mul(xx, d(y)), mul(y, d(xx))),
                         add(BinOp("^", xx, Num(2.0)), BinOp("^", y, Num(2.0))))
        if f in ("min", "max"):
            a, b = args
            cond = Compare("<" if f == "min" else ">", a, b)
            return If(cond, d(a), d(b))
    raise TypeError(f"cannot differentiate {e!r}")
