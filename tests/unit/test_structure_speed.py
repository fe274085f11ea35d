"""The structure stage's shortcuts give the results of the plain definitions.

Each shortcut (the shape test for linear loops, the incremental tearing
sweeps) is checked against the straightforward algorithm it replaces, on
seeded random expressions and blocks, and on a resistive ladder: one large
linear loop whose cut-set and circuit equations are long sums.
"""
from __future__ import annotations

import random

from mdlc.ir import expr as fx
from mdlc.ir.causal import Block
from mdlc.ir.equations import Equation
from mdlc.structure.causalize import _linear_by_shape, _linear_in, solve_linear
from mdlc.structure.tearing import tear

from helpers import compiled

VARS = [fx.Var("x"), fx.Var("y"), fx.Var("x", 1), fx.Var("p")]
NUMS = [fx.Num(0.0), fx.Num(1.0), fx.Num(-1.0), fx.Num(2.5)]


def _random_expr(rng: random.Random, depth: int) -> fx.Expr:
    r = rng.random()
    if depth == 0 or r < 0.25:
        return rng.choice(VARS) if rng.random() < 0.6 else rng.choice(NUMS)
    if r < 0.35:
        return fx.Neg(_random_expr(rng, depth - 1))
    if r < 0.9:
        return fx.BinOp(rng.choice("+-*/^"), _random_expr(rng, depth - 1),
                        _random_expr(rng, depth - 1))
    return fx.Call("sin", (_random_expr(rng, depth - 1),))


def test_linear_by_shape_implies_linear_in_every_unknown():
    rng = random.Random(1)
    for _ in range(3000):
        e = _random_expr(rng, rng.randint(0, 5))
        unknowns = set(rng.sample(VARS[:3], rng.randint(1, 3)))
        has, linear = _linear_by_shape(e, unknowns)
        assert has == bool(fx.variables(e) & unknowns)
        if linear:
            assert all(_linear_in(e, u, unknowns) for u in unknowns)


def _plain_tear(block: Block):
    """The greedy tearing by its definition: sweep all equations again and again."""
    unknowns = list(block.unknowns)
    n = len(unknowns)
    residual_exprs = [fx.sub(eq.lhs, eq.rhs) for eq in block.equations]
    incidence = [fx.variables(r) & set(unknowns) for r in residual_exprs]
    known: set = set()
    used = [False] * n
    assigned, tearing, unsolvable = [], [], set()
    while len(known) < n:
        progress = True
        while progress:
            progress = False
            for e in range(n):
                left = incidence[e] - known
                if used[e] or len(left) != 1 or (e, next(iter(left))) in unsolvable:
                    continue
                (v,) = left
                sol = solve_linear(residual_exprs[e], v)
                if sol is None:
                    unsolvable.add((e, v))
                    continue
                assigned.append((v, sol))
                known.add(v)
                used[e] = progress = True
        if len(known) == n:
            break
        counts = {v: sum(1 for e in range(n) if not used[e] and v in incidence[e])
                  for v in unknowns if v not in known}
        best = max(counts, key=lambda v: counts[v])
        tearing.append(best)
        known.add(best)
    residuals = tuple(block.equations[e] for e in range(n) if not used[e])
    if len(tearing) >= n or len(residuals) != len(tearing):
        return None
    return tearing, assigned, residuals


def test_tearing_equals_the_plain_greedy_sweeps():
    rng = random.Random(2)
    names = [fx.Var(f"v{k}") for k in range(10)]

    def term() -> fx.Expr:
        v, r = rng.choice(names), rng.random()
        if r < 0.5:
            return v
        if r < 0.7:
            return fx.BinOp("*", fx.Num(2.0), v)
        return fx.BinOp("*", v, rng.choice(names)) if r < 0.85 else fx.Call("sin", (v,))
    for _ in range(2000):
        k = rng.randint(2, 8)
        equations = []
        for _ in range(k):
            e = term()
            for _ in range(rng.randint(0, 3)):
                e = fx.BinOp(rng.choice("+-"), e, term())
            equations.append(Equation(e, fx.Num(1.0), "user", "", None))
        block = Block(tuple(names[:k]), tuple(equations))
        torn, plain = tear(block), _plain_tear(block)
        if plain is None:
            assert torn is None
        else:
            assert torn is not None
            assert (list(torn.tearing), list(torn.assigned), torn.residuals) == plain


LADDER = """model Ladder
  parameter Integer N = 40;
  Electrical.StepVoltage source(V = 10);
  Electrical.Resistor Rs[N](each R = 1);
  Electrical.Resistor Rp[N](each R = 2);
  Electrical.Capacitor C(C = 0.01, v(start = 0, fixed = true));
  Electrical.Ground ground;
equation
  connect(source.p, Rs[1].p);
  connect(source.n, ground.p);
  for k in 1:N loop
    connect(Rs[k].n, Rp[k].p);
    connect(Rp[k].n, ground.p);
  end for;
  for k in 1:N - 1 loop
    connect(Rs[k].n, Rs[k + 1].p);
  end for;
  connect(Rs[N].n, C.p);
  connect(C.n, ground.p);
end Ladder;
"""


def test_a_resistive_ladder_is_one_linear_loop_that_tears():
    cm = compiled(LADDER, "Ladder").causal
    loops = [b for b in cm.blocks if len(b.unknowns) > 1]
    assert len(loops) == 1 and len(loops[0].unknowns) >= 80 and loops[0].linear
    torn = tear(loops[0])
    assert torn is not None and 0 < len(torn.tearing) < len(loops[0].unknowns)
    assert (list(torn.tearing), list(torn.assigned), torn.residuals) == _plain_tear(loops[0])
