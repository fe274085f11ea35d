"""Exact rank of a linear block's constant coefficients (structure stage).

A BLT block that is linear in its unknowns with coefficients that are all
numbers (`x + y = 1; 2*x + 2*y = 2`) is singular or not whatever the
parameters are: when its coefficient matrix A (A[i][j] = d residual_i / d
unknown_j) has rank below its size, no value of the unknowns satisfies the
block at run time, or infinitely many do, and the simulator would only
report a variable turned inf or NaN. Since the determinant of a block
triangular matrix is the product of its diagonal blocks', one singular block
makes the whole system singular, whichever matching chose the blocks.

The rank is exact: every double is a fraction, and Gaussian elimination runs
on `fractions.Fraction`s, so no pivot threshold decides (a coefficient
1e-300 is not zero, 1 - 1 is). The rows are sparse dicts; blocks of more
than `MAX_UNKNOWNS` unknowns are not checked (elimination with fill-in is
cubic in the worst case), nor blocks with any non-numeric coefficient (a
parameter can make it regular or singular at run time).
"""
from __future__ import annotations

from fractions import Fraction

from ..ir import expr as fx
from ..ir.equations import Equation

MAX_UNKNOWNS = 2000


def constant_rank(equations: tuple[Equation, ...], unknowns: tuple[fx.Var, ...],
                  coefficients) -> int | None:
    """The rank of the block's coefficient matrix, or None when some coefficient
    is not a number (or the block is too large to check). `coefficients(e, u)`
    gives (a, b) with e == a*u + b, or None (causalize.linear_coefficients)."""
    if len(unknowns) > MAX_UNKNOWNS:
        return None
    names = {(u.name, u.der) for u in unknowns}
    rows: list[dict[int, Fraction]] = []
    for eq in equations:
        residual = fx.sub(eq.lhs, eq.rhs)
        present = {(v.name, v.der) for v in fx.variables(residual)} & names
        row: dict[int, Fraction] = {}
        for j, u in enumerate(unknowns):
            if (u.name, u.der) not in present:
                continue
            c = coefficients(residual, u)
            if c is None or type(c[0]) is not fx.Num or c[0].value != c[0].value \
                    or abs(c[0].value) == float("inf"):
                return None
            if c[0].value != 0.0:
                row[j] = Fraction(c[0].value)
        rows.append(row)
    return _rank(rows)


def _rank(rows: list[dict[int, Fraction]]) -> int:
    rank = 0
    remaining = [r for r in rows if r]
    while remaining:
        # pivot on the shortest row's first column: little fill-in on sparse blocks
        pivot = min(remaining, key=len)
        remaining.remove(pivot)
        col = min(pivot)
        rank += 1
        out = []
        for r in remaining:
            if col in r:
                f = r[col] / pivot[col]
                for j, a in pivot.items():
                    value = r.get(j, Fraction(0)) - f * a
                    if value:
                        r[j] = value
                    else:
                        r.pop(j, None)
            if r:
                out.append(r)
        remaining = out
    return rank
