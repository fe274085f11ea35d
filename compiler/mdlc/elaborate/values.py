"""Values while flattening: a scalar ir.expr expression, or a nested list of
them for an array (`{1, 2}` -> [Num(1), Num(2)]).

The element-wise operations the elaborator builds expressions with: unary and
binary maps with scalar broadcasting, shape and flattening of nested lists,
matrix products, integer division (div/mod/rem), der() of an expression, and
pairing the two sides of an array equation. Also whether an expression is
known when the model is compiled (parameters and literals only), and the
"did you mean" notes of name errors.
"""
from __future__ import annotations

import difflib
import math
from typing import Union

from ..ir import expr as fx
from ..ir.flat import FlatVariable
from ..ir.source import MdlcError, Span

Value = Union[fx.Expr, list]  # a scalar expression or a (nested) list of them

_PARAMETRIC = ("parameter", "constant")


def _did_you_mean(name: str, candidates) -> tuple[str, ...]:
    close = difflib.get_close_matches(name, sorted(candidates), n=3, cutoff=0.6)
    return tuple(f"did you mean '{c}'?" for c in close)


def _div(a: fx.Expr, b: fx.Expr) -> fx.Expr:
    """div(a, b): the quotient with its fractional part discarded (towards zero)."""
    q = _arith("/", a, b)
    if isinstance(q, fx.Num):
        return fx.Num(float(math.trunc(q.value)))
    return fx.If(fx.Compare(">=", q, fx.ZERO), fx.Call("floor", (q,)), fx.Call("ceil", (q,)))


_INTEGER_DIVISION = {
    "div": _div,
    # mod(a, b) = a - floor(a/b)*b;  rem(a, b) = a - div(a, b)*b
    "mod": lambda a, b: fx.sub(a, _arith("*", fx.Call("floor", (_arith("/", a, b),)), b)),
    "rem": lambda a, b: fx.sub(a, _arith("*", _div(a, b), b)),
}


def _is_parametric(e: fx.Expr, variables: dict[str, FlatVariable]) -> bool:
    """Is e known when the model is compiled (parameters and literals only)?"""
    for n in fx.walk(e):
        if isinstance(n, fx.Time):
            return False
        if isinstance(n, fx.Call) and n.func in fx.EVENT_OPERATORS:
            return False
        if isinstance(n, fx.Var):
            var = variables.get(n.name)
            if var is None or var.variability not in _PARAMETRIC or n.der:
                return False
    return True


def _der(e: fx.Expr) -> fx.Expr:
    if isinstance(e, fx.Var):
        return fx.Var(e.name, e.der + 1)
    return fx.time_derivative(e)


class DivisionByZero(ArithmeticError):
    """A division whose divisor is the constant zero (the caller knows where)."""


def _arith(op: str, a: fx.Expr, b: fx.Expr) -> fx.Expr:
    if op == "/" and type(b) is fx.Num and b.value == 0.0:
        # an error at compile time, as Modelica tools report a constant divisor
        # of zero, never a folded inf or NaN (docs/robustness-compiler.md)
        raise DivisionByZero()
    if type(a) is fx.Num and type(b) is fx.Num:
        x, y = a.value, b.value
        try:  # exactly as IEEE 754 (and fx.evaluate) computes a BinOp
            return fx.Num(x + y if op == "+" else x - y if op == "-" else x * y if op == "*"
                          else x / y if op == "/" else math.pow(x, y))
        except (OverflowError, ValueError):
            pass  # pow's overflow or a complex result: left to run time, as C's pow does
    if op == "*":
        return fx.mul(a, b)
    if op == "/" and isinstance(b, fx.Num) and b.value == 1.0:
        return a
    return fx.BinOp(op, a, b)


def _map1(fn, v: Value) -> Value:
    if isinstance(v, list):
        return [_map1(fn, x) for x in v]
    return fn(v)


def _map2(fn, a: Value, b: Value, span: Span | None) -> Value:
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            raise MdlcError(f"array sizes do not match ({len(a)} and {len(b)})", span)
        return [_map2(fn, x, y, span) for x, y in zip(a, b)]
    if isinstance(a, list):
        return [_map2(fn, x, b, span) for x in a]
    if isinstance(b, list):
        return [_map2(fn, a, y, span) for y in b]
    return fn(a, b)


def _shape(v: Value) -> list[int]:
    dims = []
    while isinstance(v, list):
        dims.append(len(v))
        v = v[0] if v else fx.ZERO
    return dims


def _flat_list(v: Value) -> list[fx.Expr]:
    if not isinstance(v, list):
        return [v]
    out: list[fx.Expr] = []
    for x in v:
        out += _flat_list(x)
    return out


def _filled(value: Value, dims: list[int]) -> Value:
    if not dims:
        return _map1(lambda e: e, value) if isinstance(value, list) else value  # a copy
    return [_filled(value, dims[1:]) for _ in range(dims[0])]


def _matmul(a: list, b: list, span: Span) -> Value:
    da, db = _shape(a), _shape(b)
    if len(da) == 1 and len(db) == 1:
        if da != db:
            raise MdlcError(f"vector sizes do not match ({da[0]} and {db[0]})", span)
        return fx.signed_sum([(1, _arith("*", x, y)) for x, y in zip(a, b)])
    if len(da) == 2 and len(db) == 1:
        return [_matmul(row, b, span) for row in a]
    if len(da) == 2 and len(db) == 2:
        cols = [[row[j] for row in b] for j in range(db[1])]
        return [[_matmul(row, col, span) for col in cols] for row in a]
    if len(da) == 1 and len(db) == 2:
        cols = [[row[j] for row in b] for j in range(db[1])]
        return [_matmul(a, col, span) for col in cols]
    raise MdlcError("unsupported array product", span)


def _pairs(lhs: Value, rhs: Value, span: Span) -> list[tuple[fx.Expr, fx.Expr]]:
    if isinstance(lhs, list) or isinstance(rhs, list):
        # an array may equal an array of its size, or the scalar 0 (broadcast)
        if isinstance(lhs, list) != isinstance(rhs, list) and fx.ZERO not in (lhs, rhs):
            raise MdlcError("an equation between an array and a scalar", span)
        ls, rs = _flat_list(lhs), _flat_list(rhs)
        if len(ls) == 1 and len(rs) > 1:
            ls = ls * len(rs)
        if len(rs) == 1 and len(ls) > 1:
            rs = rs * len(ls)
        if len(ls) != len(rs):
            raise MdlcError(f"the two sides have different sizes ({len(ls)} and {len(rs)})",
                            span)
        return list(zip(ls, rs))
    return [(lhs, rhs)]


def _and(a: fx.Expr | None, b: fx.Expr | None) -> fx.Expr | None:
    if a is None:
        return b
    if b is None:
        return a
    return fx.Logic("and", a, b)
