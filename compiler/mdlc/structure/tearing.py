"""Tearing of algebraic loops: fewer Newton unknowns for a block.

A block that is not solved symbolically (an algebraic loop, or a
nonlinear scalar) is solved by Newton iteration at run time. Tearing picks
*tearing variables* T among its unknowns and *residual equations* R among
its equations such that, once T is known, every other unknown follows from
one remaining equation, in order, each solved symbolically for its unknown
(the equation is linear in it). Newton then iterates on T only, with the
residual R(T) (the other unknowns substituted), and its Jacobian is the
analytic derivative of that composition.

Greedy heuristic (in the spirit of Steward 1965 and of the tearing used in
Modelica tools): repeatedly assign every equation with exactly one unknown
not yet known, when it is solvable for it; when none is, the unknown that
occurs in the most unused equations becomes a tearing variable (it then
unlocks the most equations). The unused equations are the residuals; there
are exactly as many as tearing variables.

    t = tear(block)
    t.tearing   (Var, ...)               Newton unknowns
    t.assigned  ((Var, Expr), ...)       in evaluation order, each in knowns only
    t.residuals (Equation, ...)          lhs - rhs = 0, in the tearing variables
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass

from ..ir import expr as fx
from ..ir.causal import Block
from ..ir.equations import Equation

MAX_TEARING_BLOCK = 2000  # larger blocks are left whole


@dataclass(frozen=True, slots=True)
class Tearing:
    tearing: tuple[fx.Var, ...]
    assigned: tuple[tuple[fx.Var, fx.Expr], ...]
    residuals: tuple[Equation, ...]


def tear(block: Block) -> Tearing | None:
    """The tearing of a Newton block, or None when it would not make the
    Newton system smaller (or the block is too big to bother)."""
    from .causalize import solve_linear  # (causalize imports nothing from here)

    unknowns = list(block.unknowns)
    n = len(unknowns)
    if n < 2 or n > MAX_TEARING_BLOCK or len(block.equations) != n:
        return None
    in_block = set(unknowns)
    residual_exprs = [fx.sub(eq.lhs, eq.rhs) for eq in block.equations]
    incidence = [{v for v in fx.variables(r) if v in in_block} for r in residual_exprs]
    eqs_with: dict[fx.Var, list[int]] = {v: [] for v in unknowns}
    for e, vs in enumerate(incidence):
        for v in vs:
            eqs_with[v].append(e)
    # kept up to date instead of recounted: the unknowns of each equation not yet
    # known, and the unused equations each unknown occurs in
    n_unknown = [len(vs) for vs in incidence]
    n_unused = {v: len(eqs_with[v]) for v in unknowns}
    known: set[fx.Var] = set()
    used = [False] * n
    unsolvable = [False] * n  # not solvable for its last unknown
    assigned: list[tuple[fx.Var, fx.Expr]] = []
    tearing: list[fx.Var] = []
    # The greedy pass sweeps the equations in order, again and again, assigning each
    # one left with a single unknown. The two heaps replay those sweeps: `sweep` holds
    # the candidates after the sweep's position, `next_sweep` those before it.
    sweep = [e for e in range(n) if n_unknown[e] == 1]
    next_sweep: list[int] = []
    position = -1

    def make_known(v: fx.Var) -> None:
        known.add(v)
        for e in eqs_with[v]:
            n_unknown[e] -= 1
            if n_unknown[e] == 1 and not used[e]:
                heapq.heappush(sweep if e > position else next_sweep, e)

    while len(known) < n:
        while sweep or next_sweep:
            if not sweep:
                sweep, next_sweep, position = next_sweep, [], -1
            e = heapq.heappop(sweep)
            position = e
            if used[e] or unsolvable[e] or n_unknown[e] != 1:
                continue
            (v,) = incidence[e] - known
            sol = solve_linear(residual_exprs[e], v)
            if sol is None:
                unsolvable[e] = True
                continue
            assigned.append((v, sol))
            used[e] = True
            for u in incidence[e]:
                n_unused[u] -= 1
            make_known(v)
        if len(known) == n:
            break
        # the unknown in the most unused equations (first in block order on ties)
        best = max((v for v in unknowns if v not in known), key=n_unused.__getitem__)
        tearing.append(best)
        position = -1  # a new sweep from the first equation
        make_known(best)
    residuals = tuple(block.equations[e] for e in range(n) if not used[e])
    if len(tearing) >= n or len(residuals) != len(tearing):
        return None
    return Tearing(tuple(tearing), tuple(assigned), residuals)
