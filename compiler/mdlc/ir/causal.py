"""CausalModel: states, ordered blocks and parameters (structure -> codegen).

Every continuous variable is computed by exactly one block; blocks are in
evaluation order (a block reads only states, parameters, time and variables
of earlier blocks). Expressions use `Var(name, der)`; a state's derivative
is `Var(state, 1)` and is computed by some block like any other unknown.

Example (RC circuit): states ['C.v']; blocks
    Block(unknowns=(Var('R.i'),), equations=(R.v = R.R*R.i,), ...)   explicit
    Block(unknowns=(Var('C.v', 1),), equations=(C.i = C.C*der(C.v),)) explicit
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .equations import Equation
from .expr import Expr, Var
from .flat import Experiment, FlatVariable


@dataclass(frozen=True, slots=True)
class Block:
    unknowns: tuple[Var, ...]
    equations: tuple[Equation, ...]  # residual form: lhs - rhs = 0
    # for a scalar block solved symbolically: the unknown's expression
    solution: Expr | None = None
    linear: bool = False  # the block's equations are linear in its unknowns


@dataclass(frozen=True, slots=True)
class State:
    name: str  # the variable; the state is Var(name, der), its derivative Var(name, der + 1)
    start: Expr  # in parameters (Num(0) when no start value was given)
    fixed: bool
    # 0 for a state x; 1 when der(x) itself is a state (a second-order model
    # whose index reduction keeps both x and der(x)): then Var(name, 1) is this
    # state and also the derivative of the state x
    der: int = 0

    @property
    def var(self) -> Var:
        return Var(self.name, self.der)


@dataclass(slots=True)
class CausalModel:
    name: str
    states: list[State]
    # the variables written to the CSV, in column order: states first, then
    # their derivatives, then every other continuous variable. Each is a Var
    # (der > 0 for derivatives) with the FlatVariable it belongs to.
    outputs: list[tuple[Var, FlatVariable]]
    parameters: list[FlatVariable]  # in binding-evaluation order (dependencies first)
    blocks: list[Block]  # the ODE: from (t, x, p) to every output
    # initialization: blocks computing the states that are not fixed (and
    # every other variable) at the start time from initial equations; empty
    # when every state simply takes its start value
    initial_blocks: list[Block] = field(default_factory=list)
    initial_unknown_states: list[str] = field(default_factory=list)
    # when-assigned variables an initial equation determines: their pre() values
    # are the initialization's solution, not the start values (MLS 8.6)
    initial_pre: list[str] = field(default_factory=list)
    # parameters with fixed = false, and the parameters bound to them: unknowns of
    # the initialization problem, constant afterwards. They are outputs (in v, after
    # the continuous unknowns) that the ODE reads and no ODE block computes.
    initial_parameters: list[str] = field(default_factory=list)
    experiment: Experiment = field(default_factory=Experiment)
    source_files: list[str] = field(default_factory=list)
    # ir.source.Diagnostic warnings of the structure stage (e.g. a fixed start
    # value that would over-determine the initial state and is not used)
    warnings: list = field(default_factory=list)
    # ir.events.EventInfo (None: a purely continuous model); its memory slots
    # follow the outputs in v, in the order `memory` lists them
    events: object | None = None
    memory: list[str] = field(default_factory=list)
    functions: dict = field(default_factory=dict)  # ir.functions.FlatFunction by name
    # values the compiler introduced (FlatVariable.hidden: opaque function call
    # results, see functions.py): computed by blocks like outputs, but no CSV
    # columns; their slots follow the memory in v (n_vars + len(memory) + k)
    hidden: list[tuple[Var, FlatVariable]] = field(default_factory=list)
