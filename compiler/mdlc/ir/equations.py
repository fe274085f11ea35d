"""Equations: one equation set over one unknown set (normaltree -> structure).

Holds the terminal, cut-set, circuit, connector, signal and user equations,
the variables, and what the normal tree found: which stores give states
(`state_candidates`, in preference order) and the tree itself for reports.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .expr import Expr
from .flat import FlatModel, FlatVariable
from .source import Span


@dataclass(frozen=True, slots=True)
class Equation:
    lhs: Expr
    rhs: Expr
    # 'terminal' | 'cutset' | 'circuit' | 'connector' | 'signal' | 'user'; 'start': the
    # blocks codegen makes of start values (casadi_backend._start_steps)
    kind: str
    origin: str  # component path, or a description for graph equations
    span: Span | None


@dataclass(frozen=True, slots=True)
class TreeReport:
    """The normal tree, for `mdlc check` and --graph."""

    branches: tuple[int, ...]  # SystemGraph edge indices in the tree
    chords: tuple[int, ...]
    dependent_stores: tuple[str, ...]  # store variables forced to the other side


@dataclass(slots=True)
class Equations:
    flat: FlatModel
    variables: dict[str, FlatVariable]  # flat variables plus connector variables
    equations: list[Equation]
    initial_equations: list[Equation]
    # variables whose der() the normal tree wants as states, best first;
    # lower-priority derivative variables are made algebraic first when the
    # structure stage must reduce the index
    state_priority: dict[str, int] = field(default_factory=dict)
    tree: TreeReport | None = None
