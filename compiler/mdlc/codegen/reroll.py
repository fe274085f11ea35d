"""Loop rerolling: explicit blocks of one shape become one C loop over a table.

A model built from arrays of components (`Resistor R[1000]`) has, after
flattening, a thousand copies of each component equation that differ only in
which variables and parameters they name and in some constants. Printed one by
one they make megabytes of straight-line C that gcc needs seconds to compile.
Here such copies are found again and planned as a `Group`: one template (the
first copy with its leaves numbered) and a table with one row per copy (the v
slots and p slots it reads and writes, and its constants), which model.c runs
as `for (j ...) { const int *ix = table + j * width; ... }`.

    shape(R[2].v = C[1].v - C[2].v)  == shape(R[3].v = C[2].v - C[3].v)
        key  (('b', '-'), ('v', 0), ('v', 1)),  reads [C[1].v, C[2].v] / [C[2].v, C[3].v]

Which blocks may share a loop (`schedule`): blocks are given levels, level =
1 + the highest level among the blocks it reads from (states, parameters and
blocks outside the sequence are level 0), so blocks of one level never read
each other and any order among them is an evaluation order. Blocks of one
level and one shape, at least `MIN_REPEAT` of them, form a group; every other
block stays single, in its original order within its level. A chain of
blocks each reading the previous one (a drive train's speeds) has one block
per level and stays straight-line.

The shape of an expression is its tree in preorder: operators, and leaves
numbered in order of first appearance (a variable read twice is one leaf).
Constants are leaves too, so `v = k` start values or `R = 1/k` share a shape;
a constant exponent (`x^2`) stays in the key, since it decides how the power
and its derivative are computed. Shapes longer than `MAX_TOKENS` are not
rerolled (and an expression DAG with much sharing is not walked as a tree).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable

from ..ir.causal import Block
from ..ir.expr import BinOp, Call, Compare, Expr, If, Logic, Neg, Not, Num, Time, Var

MIN_REPEAT = 8  # fewer copies stay straight-line (small models read as before)
MAX_TOKENS = 200


@dataclass(frozen=True, slots=True)
class Shape:
    key: tuple  # the tree in preorder, leaves numbered
    reads: tuple[Var, ...]  # variables (v slots), by leaf number
    params: tuple[str, ...]  # parameters (p slots), by leaf number
    constants: tuple[float, ...]  # numbers, by leaf number


class _TooLarge(Exception):
    pass


def shape(e: Expr, is_param: Callable[[str], bool]) -> Shape | None:
    """The shape of e, or None when it is too large to be worth a loop."""
    tokens: list[tuple] = []
    reads: dict[Var, int] = {}
    params: dict[str, int] = {}
    constants: list[float] = []

    def visit(n: Expr, exponent: bool = False) -> None:
        if len(tokens) > MAX_TOKENS:
            raise _TooLarge
        t = type(n)
        if t is Var:
            if is_param(n.name):
                tokens.append(("0",) if n.der else ("p", params.setdefault(n.name, len(params))))
            else:
                tokens.append(("v", reads.setdefault(n, len(reads))))
        elif t is Num:
            if exponent:
                tokens.append(("n", float(n.value)))
            else:
                tokens.append(("c", len(constants)))
                constants.append(float(n.value))
        elif t is Time:
            tokens.append(("t",))
        elif t is BinOp:
            tokens.append(("b", n.op))
            visit(n.left)
            visit(n.right, n.op == "^")
        elif t is Neg:
            tokens.append(("-",))
            visit(n.operand)
        elif t is Call:
            tokens.append(("f", n.func, len(n.args)))
            for a in n.args:
                visit(a)
        elif t is Compare or t is Logic:
            tokens.append((t.__name__, n.op))
            visit(n.left)
            visit(n.right)
        elif t is Not:
            tokens.append(("!",))
            visit(n.operand)
        elif t is If:
            tokens.append(("?",))
            visit(n.cond)
            visit(n.then)
            visit(n.orelse)
        else:
            raise TypeError(f"not an expression: {n!r}")

    try:
        visit(e)
    except _TooLarge:
        return None
    return Shape(tuple(tokens), tuple(reads), tuple(params), tuple(constants))


def template(e: Expr, is_param: Callable[[str], bool], leaf: Callable[[str, int], object],
             node: Callable[[Expr, list], object], literal: Callable[[float], object]) -> object:
    """e rebuilt with its leaves replaced, walking in the order `shape` numbers them
    (is_param must be shape's):
    leaf(kind, number) for kind 'v' (variables), 'p' (parameters), 'c' (constants);
    node(e, converted children) for operators; literal(x) for exponents and
    parameter derivatives (0)."""
    reads: dict[Var, int] = {}
    params: dict[str, int] = {}
    n_constants = [0]

    def visit(n: Expr, exponent: bool = False):
        t = type(n)
        if t is Var:
            if is_param(n.name):
                return literal(0.0) if n.der else leaf("p", params.setdefault(n.name, len(params)))
            return leaf("v", reads.setdefault(n, len(reads)))
        if t is Num:
            if exponent:
                return literal(float(n.value))
            n_constants[0] += 1
            return leaf("c", n_constants[0] - 1)
        if t is BinOp:
            return node(n, [visit(n.left), visit(n.right, n.op == "^")])
        if t in (Neg, Not):
            return node(n, [visit(n.operand)])
        if t is Call:
            return node(n, [visit(a) for a in n.args])
        if t in (Compare, Logic):
            return node(n, [visit(n.left), visit(n.right)])
        if t is If:
            return node(n, [visit(n.cond), visit(n.then), visit(n.orelse)])
        return node(n, [])  # Time

    return visit(e)


@dataclass(slots=True)
class Group:
    """Blocks of one level and one shape: computed by one loop."""

    shape: Shape  # the first block's
    blocks: list[tuple[int, Block]]  # (block number, block), in table-row order
    shapes: list[Shape]  # each block's (same key)


Item = tuple[int, Block] | Group


def schedule(blocks: list[tuple[int, Block]], slot_of: Callable[[Var], int | None],
             reads_of: Callable[[Block], Iterable[Var]],
             shape_of: Callable[[Block], Shape | None]) -> list[Item]:
    """The blocks in an evaluation order with the groups formed: per level, the
    groups first, then the single blocks (original order). slot_of gives a
    variable's v slot (None for parameters); reads_of what a block reads;
    shape_of the shape of a block that may join a loop (None otherwise)."""
    producer: dict[int, int] = {}
    for pos, (_, block) in enumerate(blocks):
        for u in block.unknowns:
            slot = slot_of(u)
            if slot is not None:
                producer[slot] = pos
    level = [0] * len(blocks)
    for pos, (_, block) in enumerate(blocks):
        top = 0
        for var in reads_of(block):
            j = producer.get(slot_of(var))  # type: ignore[arg-type]
            if j is not None and j < pos and level[j] > top:
                top = level[j]
        level[pos] = top + 1
    by_level: dict[int, list[int]] = {}
    for pos, lv in enumerate(level):
        by_level.setdefault(lv, []).append(pos)
    items: list[Item] = []
    for lv in sorted(by_level):
        members = by_level[lv]
        keyed: dict[tuple, list[tuple[int, Shape]]] = {}
        shapes: dict[int, Shape] = {}
        for pos in members:
            s = shape_of(blocks[pos][1])
            if s is not None:
                shapes[pos] = s
                keyed.setdefault(s.key, []).append((pos, s))
        grouped: set[int] = set()
        for same in keyed.values():
            if len(same) >= MIN_REPEAT:
                items.append(Group(same[0][1], [blocks[pos] for pos, _ in same],
                                   [s for _, s in same]))
                grouped.update(pos for pos, _ in same)
        items.extend(blocks[pos] for pos in members if pos not in grouped)
    return items
