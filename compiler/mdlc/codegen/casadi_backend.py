"""CausalModel blocks -> casadi SX Functions with named inputs and outputs.

This is the symbolic half of the C target; `cprinter` prints the functions
and `cmodel` arranges them in model.c. Nothing here knows C.

Every casadi Function built here is a `Kernel`: its inputs and outputs are
described by `Arg`s that say which model array each element lives in
(`v[12]`, `p[3]`, `x[0]`, the time `t`, the loop unknowns `z[1]`, ...), so
the printer can read and write the model's arrays directly.

How blocks become kernels (`plan`):

* Explicit blocks (`Block.solution` set) and small linear blocks (see
  below) are grouped, in order, into chunks of at most `CHUNK_BLOCKS`
  blocks. Inside a chunk a later block uses the earlier blocks' SX
  expressions directly (symbolic substitution, so casadi shares the common
  subexpressions); across chunks values go through v. A chunk kernel
  reads (t, the v slots it needs, the p slots it needs) and writes its
  unknowns into v. Keeping each C function to a few hundred blocks keeps gcc
  fast on 50 000-variable models.
* Linear blocks (`Block.linear`) of at most `SYMBOLIC_LINEAR_MAX`
  unknowns are solved symbolically: z = A^-1 (-b) with A = d residual/dz
  and b = residual(z=0), via casadi's SX `solve` (a QR factorization after
  a block-triangular permutation, so it needs no pivoting and a zero
  pivot of the numeric matrix is harmless). They join chunks like explicit
  blocks. If A turns out to depend on z, or is structurally singular, the
  block is treated as nonlinear (Newton then reports the failure with the
  block's location). A numerically singular A gives inf/NaN values, which
  the runtime rejects like any NaN derivative.
  A larger linear block whose tearing (structure/tearing.py) leaves at most
  `SYMBOLIC_LINEAR_MAX` tearing variables is solved the same way on the
  torn system: A and b of the residual equations with the other unknowns
  substituted, then those unknowns from the solved tearing variables (a
  drive train's inertias tied by a gear: 11 unknowns, 1 tearing variable).
* Every other block (algebraic loops, scalar nonlinear equations) becomes a
  `LoopStep`: a residual kernel r(z) = lhs - rhs and its analytic Jacobian
  kernel dr/dz (casadi `jacobian`, written row-major), solved by
  mdlc_newton_solve at run time, warm-started from v. A block of two or more
  unknowns is torn first (structure/tearing.py): z is then only the tearing
  variables, the other unknowns are substituted from the equations solved
  for them, and an update kernel writes them into v after convergence.

Rerolling (codegen/reroll.py): in the ODE and the start values, explicit
blocks of one level and one shape, at least reroll.MIN_REPEAT of them, become
a `RepeatedStep`: one template kernel over the leaves of the shape, and a row
of v slots, p slots and constants per block; model.c loops over the rows.
The other blocks are planned as above, in level order.

Derivatives only (`plan`, `derivative_blocks`): the ODE steps are the blocks
the state derivatives (and the zero-crossing functions and assertions, which
the event search checks at every accepted step) depend on, in BLT order, then
the output-only blocks;
`Plan.n_derivative_steps` says where the first group ends (the model's
`derivatives` callback runs it alone). Chunks never span the two groups.

The state Jacobian d(dx)/dx of a rerolled model is by forward mode
(`_tangent_jacobian`: tangent kernels (t, p, v, dv) -> dv of every derivative
step, swept once per color of the structural pattern). Otherwise it is built
when every derivative block is explicit or symbolic: it is the casadi `jacobian` of the whole ODE, composed from the
states through every chunk kernel, as one kernel writing its nonzeros in
compressed-sparse-column order (`Plan.jac_pattern`). model.c offers it as
`jacobian_sparse` up to `SPARSE_JACOBIAN_MAX_STATES` states and, up to
`JACOBIAN_MAX_STATES`, also as the dense `jacobian`. It is dropped when its algorithm exceeds
`JACOBIAN_MAX_INSTRUCTIONS`, to bound the generated code size; the pattern
stays. With a Newton block among the derivative blocks (which would need the
implicit-function theorem at run time) there is no analytic Jacobian, but the pattern is still
derived structurally (`structural_pattern`: which states each block's
unknowns depend on, through every block), so the runtime's finite
differences perturb groups of independent states together.

Events (ir.events): the event memory follows the outputs in v
(CausalModel.memory); memory slots and the when-assigned discrete variables
are known inputs of every ODE kernel (and constants of the state Jacobian).
`event_plan` builds the kernels of the event iteration: live relation values,
zero-crossing functions (left - right), when-conditions, each branch's action
values, assertion conditions and the samples' start/interval.

Expressions are converted with an explicit stack and a memo keyed by node
identity, so deep expressions (a 10 000-term sum) neither hit Python's
recursion limit nor get converted twice.
"""
from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Callable, Iterator

import casadi as ca

from ..ir.causal import Block, CausalModel
from ..ir.equations import Equation
from ..ir.events import EventInfo, Sample
from ..ir.expr import (BinOp, Call, Compare, Expr, If, Logic, Neg, Not, Num, Time, Var,
                       children, depends_on_time, rebuild, substitute, to_text, variables,
                       walk)
from ..ir.source import MdlcError
from ..structure.tearing import Tearing, tear
from . import reroll

CHUNK_BLOCKS = 100
TEARING = True  # Newton blocks iterate on tearing variables only (structure/tearing.py)
SYMBOLIC_LINEAR_MAX = 4
INLINE_MAX_NODES = 16  # larger single-use expressions keep their own v slot (see inline_single_use)
JACOBIAN_MAX_STATES = 500  # the dense `jacobian` callback
# the analytic sparse Jacobian; above, only its (structural) pattern: the runtime's
# column-colored finite differences need few evaluations, and composing the
# whole ODE symbolically costs compile time (about 2 s at 5000 states)
SPARSE_JACOBIAN_MAX_STATES = 20_000
JACOBIAN_MAX_INSTRUCTIONS = 400_000


# ---------------------------------------------------------------- kernels

@dataclass(frozen=True, slots=True)
class Arg:
    """Where the elements of one casadi input or output live.

    array: 't' (time, one element), 'p', 'v', 'x', 'z' (loop unknowns),
    'r' (residuals) or 'J' (a row-major matrix); index[k] is the position of
    element (nonzero) k in that array.
    """

    array: str
    index: tuple[int, ...] = ()


@dataclass(slots=True)
class Kernel:
    function: ca.Function
    inputs: list[Arg]
    outputs: list[Arg]


@dataclass(slots=True)
class ExplicitStep:
    """A chunk of consecutive explicit (or symbolically solved) blocks."""

    kernel: Kernel
    blocks: list[tuple[int, Block, str]]  # (block number, block, 'explicit' | 'linear')


@dataclass(slots=True)
class LoopStep:
    """One block solved by Newton at run time."""

    number: int
    block: Block
    slots: list[int]  # v slot of each Newton unknown (the tearing variables), in z order
    residual: Kernel  # (t, z, v reads, p reads) -> r
    jacobian: Kernel  # same inputs -> J (row-major n x n, nonzeros only)
    # a torn block: the other unknowns from the converged tearing variables
    # (t, v reads, p reads) -> v; None when Newton iterates on every unknown
    update: Kernel | None = None
    tearing: Tearing | None = None


@dataclass(slots=True)
class CallStep:
    """A block `h = f(args)` with f a user function that stays a call
    (functions.py): `arguments` writes the argument values into a[], then the C
    code calls f (codegen/cfunctions.py) and stores the result in v[slot]."""

    number: int
    block: Block
    func: str
    slot: int
    arguments: Kernel  # (t, v reads, p reads) -> a


@dataclass(slots=True)
class RepeatedStep:
    """Explicit blocks of one shape (codegen/reroll.py) computed by one loop over
    `rows`. The kernel is one row's computation: it reads Arg('tv' | 'tp', columns),
    v and p at the slots in those columns of the row, and Arg('tc', k), the row's
    k-th entry of `constants`; it writes Arg('tv', (0,)), the row's unknown."""

    kernel: Kernel
    blocks: list[tuple[int, Block, str]]  # (block number, block, 'explicit'), one per row
    rows: list[tuple[int, ...]]  # the unknown's v slot, the v slots read, the p slots read
    constants: list[tuple[float, ...]]  # the constants that differ between rows


Step = ExplicitStep | LoopStep | CallStep | RepeatedStep


@dataclass(slots=True)
class Plan:
    bind: list[Step]  # computed parameters: chunks and loops (ExplicitStep, RepeatedStep)
    start: list[Step]  # start values (states) and guesses (others) into v
    init_steps: list[Step]
    ode_steps: list[Step]
    jacobian: Kernel | None  # the nonzeros of d(dx)/dx in jac_pattern order
    jacobian_note: str  # why there is no Jacobian ('' when there is one)
    computed_params: list[int] = field(default_factory=list)
    # the CSC sparsity of d(dx)/dx: (colptr, rowind), or None when unknown
    jac_pattern: tuple[list[int], list[int]] | None = None
    # ode_steps[:n_derivative_steps] compute every variable the state derivatives,
    # zero crossings and assertions depend on (the model's `derivatives`); the
    # rest only outputs. None: all steps
    n_derivative_steps: int | None = None
    # a rerolled model's Jacobian (instead of `jacobian`): the forward-mode
    # derivatives of the derivative steps, (t, p, v, dv) -> dv, run once per
    # color (columns of jac_pattern sharing no row: colors[c] lists them)
    tangents: list[Step] | None = None
    colors: list[list[int]] | None = None
    # the ODE blocks of parameters alone (parameter_only_blocks): run by initialize
    param_steps: list[Step] = field(default_factory=list)
    # the reciprocals the derivative path multiplies by (hoist_reciprocals): made by
    # initialize after the parameter-only blocks, in v slots after the hidden ones
    reciprocals: list["Reciprocal"] = field(default_factory=list)


@dataclass(frozen=True, slots=True)
class Reciprocal:
    """v[slot] = 1 / p[source] or 1 / v[source], set once at initialization."""

    var: Var  # the value's name in the blocks that read it ("1/C[3].C")
    slot: int
    array: str  # 'p' (a parameter) | 'v' (a parameter-only block's unknown)
    source: int


# ---------------------------------------------------------------- Expr -> SX

# casadi's elementwise constructors (SX.unary / SX.binary) with their
# simplifications; about 8x faster from Python than the operator overloads
_UN = ca.SX.unary
_BIN = ca.SX.binary

_UNARY_CALLS: dict[str, int] = {
    "sin": ca.OP_SIN, "cos": ca.OP_COS, "tan": ca.OP_TAN, "asin": ca.OP_ASIN,
    "acos": ca.OP_ACOS, "atan": ca.OP_ATAN, "sinh": ca.OP_SINH, "cosh": ca.OP_COSH,
    "tanh": ca.OP_TANH, "exp": ca.OP_EXP, "log": ca.OP_LOG, "sqrt": ca.OP_SQRT,
    "abs": ca.OP_FABS, "sign": ca.OP_SIGN, "floor": ca.OP_FLOOR, "ceil": ca.OP_CEIL,
}
_BINARY_CALLS: dict[str, int] = {"atan2": ca.OP_ATAN2, "min": ca.OP_FMIN, "max": ca.OP_FMAX}
_INV_LN10 = ca.SX(1.0 / math.log(10.0))

_BINOPS: dict[str, int] = {"+": ca.OP_ADD, "-": ca.OP_SUB, "*": ca.OP_MUL, "/": ca.OP_DIV}

# a > b is b < a, as casadi itself writes it
_COMPARES: dict[str, tuple[int, bool]] = {
    "<": (ca.OP_LT, False), "<=": (ca.OP_LE, False), ">": (ca.OP_LT, True),
    ">=": (ca.OP_LE, True), "==": (ca.OP_EQ, False), "<>": (ca.OP_NE, False),
}


def _call(func: str, args: list[ca.SX]) -> ca.SX:
    if func in _UNARY_CALLS:
        return _UN(_UNARY_CALLS[func], args[0])
    if func in _BINARY_CALLS:
        return _BIN(_BINARY_CALLS[func], args[0], args[1])
    if func == "log10":
        return _BIN(ca.OP_MUL, _UN(ca.OP_LOG, args[0]), _INV_LN10)
    raise MdlcError(f"code generation: function {func}() is not supported")


def _if_else(cond: ca.SX, then: ca.SX, orelse: ca.SX) -> ca.SX:
    # what casadi.if_else builds (not short-circuiting): the unused branch is
    # computed and discarded by `?:`, never multiplied, so inf/NaN there is harmless
    return _BIN(ca.OP_ADD, _BIN(ca.OP_IF_ELSE_ZERO, cond, then),
                _BIN(ca.OP_IF_ELSE_ZERO, _UN(ca.OP_NOT, cond), orelse))


class ConstantFault(MdlcError):
    """A division by zero or a non-finite constant that casadi's folding made of
    `expr`; codegen.generate positions it at the equation holding expr."""

    def __init__(self, message: str, expr: Expr):
        super().__init__(message)
        self.expr = expr

    def where(self, model: CausalModel):
        for block in model.blocks + model.initial_blocks:
            for eq in block.equations:
                for side in (eq.lhs, eq.rhs):
                    if any(n == self.expr for n in walk(side)):
                        return eq.span
        return None


def _finite(value: ca.SX, e: Expr) -> ca.SX:
    """value, unless casadi folded it to an inf or NaN constant (exp(1000), 2^2000):
    its simplifications are not IEEE-exact with those (0 * inf -> 0, inf - inf -> 0),
    so a non-finite constant is an error, as in elaborate."""
    if value.is_constant() and not math.isfinite(float(value)):
        raise ConstantFault(f"'{to_text(e)}' is {float(value)} whatever the values of the "
                            "variables (an overflow, or outside the function's domain)", e)
    return value


class SXConverter:
    """Expr -> SX, given how to resolve variables; memoized on node identity."""

    def __init__(self, resolve: Callable[[Var], ca.SX], time: ca.SX):
        self._resolve = resolve
        self._time = time
        self._memo: dict[int, ca.SX] = {}
        self._alive: list[Expr] = []  # keeps memo keys (ids) valid

    def convert(self, root: Expr) -> ca.SX:
        # Var leaves are resolved every time, never memoized: what a name means
        # changes as blocks are solved (a v read, then an expression, or z)
        if isinstance(root, Var):
            return self._resolve(root)
        memo = self._memo
        stack = [root]
        while stack:
            node = stack[-1]
            if id(node) in memo:
                stack.pop()
                continue
            kids = children(node)
            pending = [k for k in kids if not isinstance(k, Var) and id(k) not in memo]
            if pending:
                stack.extend(pending)
                continue
            stack.pop()
            args = [self._resolve(k) if isinstance(k, Var) else memo[id(k)] for k in kids]
            memo[id(node)] = self.node(node, args)
            self._alive.append(node)
        return memo[id(root)]

    def node(self, e: Expr, args: list[ca.SX]) -> ca.SX:
        """One operator node over its converted children."""
        if isinstance(e, BinOp):
            if e.op == "^":
                # a constant exponent keeps the derivative free of log(a)
                op = ca.OP_CONSTPOW if args[1].is_constant() else ca.OP_POW
                return _finite(_BIN(op, args[0], args[1]), e)
            if e.op == "/":
                if args[1].is_zero():
                    # casadi would fold x/0 to +inf whatever x (and 0/0 too); elaborate
                    # refuses a constant zero divisor, this one became zero here
                    raise ConstantFault(f"division by zero in '{to_text(e)}': the divisor "
                                        "is zero whatever the values of the variables", e)
                return _finite(_BIN(ca.OP_DIV, args[0], args[1]), e)
            return _BIN(_BINOPS[e.op], args[0], args[1])
        if isinstance(e, Num):
            return ca.SX(float(e.value))
        if isinstance(e, Var):
            return self._resolve(e)
        if isinstance(e, Time):
            return self._time
        if isinstance(e, Neg):
            return _UN(ca.OP_NEG, args[0])
        if isinstance(e, Call):
            return _finite(_call(e.func, args), e)
        if isinstance(e, Compare):
            op, swap = _COMPARES[e.op]
            return _BIN(op, args[1], args[0]) if swap else _BIN(op, args[0], args[1])
        if isinstance(e, Logic):
            return _BIN(ca.OP_AND if e.op == "and" else ca.OP_OR, args[0], args[1])
        if isinstance(e, Not):
            return _UN(ca.OP_NOT, args[0])
        if isinstance(e, If):
            return _if_else(args[0], args[1], args[2])
        raise TypeError(f"not an expression: {e!r}")


# ---------------------------------------------------------------- scopes

class _Index:
    """Positions of variables in v and p."""

    def __init__(self, model: CausalModel):
        self.var: dict[tuple[str, int], int] = {
            (var.name, var.der): k for k, (var, _) in enumerate(model.outputs)}
        self.param: dict[str, int] = {fv.name: k for k, fv in enumerate(model.parameters)}
        n_vars = len(model.outputs)
        for k, name in enumerate(model.memory):  # event memory follows the outputs
            self.var[(name, 0)] = n_vars + k
        for k, (var, _) in enumerate(model.hidden):  # opaque call results follow the memory
            self.var[(var.name, var.der)] = n_vars + len(model.memory) + k
        self.state_slots = [self.slot(Var(s.name, s.der)) for s in model.states]
        self.der_slots = [self.slot(Var(s.name, s.der + 1)) for s in model.states]
        # what only events change: read by the ODE, computed by no block
        self.known_slots = [n_vars + k for k in range(len(model.memory))] + \
            [self.slot(Var(n)) for n in model.initial_parameters]  # computed at initialization

    def slot(self, var: Var) -> int:
        try:
            return self.var[(var.name, var.der)]
        except KeyError:
            raise MdlcError(f"code generation: variable {_var_text(var)} is neither an output "
                            "nor a parameter of the causal model") from None


class _Scope:
    """Symbols for what one kernel reads; expressions for what it has computed."""

    def __init__(self, index: _Index, check: Callable[[int, Var], None] | None = None):
        self.index = index
        self.t = ca.SX.sym("t")
        self.v_reads: dict[int, ca.SX] = {}
        self.p_reads: dict[int, ca.SX] = {}
        self.v_bound: dict[int, ca.SX] = {}  # v slot -> expression computed in this kernel
        self.p_bound: dict[int, ca.SX] = {}  # p slot -> expression (computed parameters)
        self._check = check
        self.converter = SXConverter(self.resolve, self.t)

    def resolve(self, var: Var) -> ca.SX:
        p_slot = self.index.param.get(var.name)
        if p_slot is not None:
            if var.der > 0:
                return ca.SX(0.0)  # parameters are constant in time
            if p_slot in self.p_bound:
                return self.p_bound[p_slot]
            if p_slot not in self.p_reads:
                self.p_reads[p_slot] = ca.SX.sym(f"p{p_slot}")
            return self.p_reads[p_slot]
        slot = self.index.slot(var)
        if slot in self.v_bound:
            return self.v_bound[slot]
        if slot not in self.v_reads:
            if self._check is not None:
                self._check(slot, var)
            self.v_reads[slot] = ca.SX.sym(f"v{slot}")
        return self.v_reads[slot]

    def convert(self, e: Expr) -> ca.SX:
        return self.converter.convert(e)

    def kernel(self, name: str, extra_inputs: list[tuple[ca.SX, Arg]],
               outputs: list[tuple[ca.SX, Arg]]) -> Kernel:
        """Function of (t, extra inputs, v reads, p reads) -> outputs."""
        ins: list[tuple[ca.SX, Arg]] = [(self.t, Arg("t"))] + extra_inputs
        v_slots = sorted(self.v_reads)
        p_slots = sorted(self.p_reads)
        if v_slots:
            ins.append((ca.vertcat(*(self.v_reads[s] for s in v_slots)), Arg("v", tuple(v_slots))))
        if p_slots:
            ins.append((ca.vertcat(*(self.p_reads[s] for s in p_slots)), Arg("p", tuple(p_slots))))
        f = ca.Function(name, [sx for sx, _ in ins], [sx for sx, _ in outputs])
        return Kernel(f, [a for _, a in ins], [a for _, a in outputs])


def _dense(sx: ca.SX) -> ca.SX:
    """sx with structural zeros made explicit (every output element gets written)."""
    return sx if sx.nnz() == sx.numel() else ca.densify(sx)


def _var_text(var: Var) -> str:
    s = var.name
    for _ in range(var.der):
        s = f"der({s})"
    return s


def _residuals(scope: _Scope, block: Block) -> ca.SX:
    """lhs - rhs of each equation of the block."""
    return ca.vertcat(*(_BIN(ca.OP_SUB, scope.convert(eq.lhs), scope.convert(eq.rhs))
                        for eq in block.equations))


@contextmanager
def _private_view(scope: _Scope, slots: list[int]) -> Iterator[None]:
    """The scope for one block's symbolic solve: what it binds to `slots` is
    undone afterwards, and its converter (whose memo will hold nodes of the
    block's own unknowns) is thrown away."""
    saved = {s: scope.v_bound.get(s) for s in slots}
    main_converter = scope.converter
    scope.converter = SXConverter(scope.resolve, scope.t)
    try:
        yield
    finally:
        scope.converter = main_converter
        for s, old in saved.items():
            if old is None:
                scope.v_bound.pop(s, None)
            else:
                scope.v_bound[s] = old


def _linear_solution(r: ca.SX, z: ca.SX) -> ca.SX | None:
    """z with r(z) = 0, or None when r is not linear in z or is structurally
    singular (Newton then reports the block at run time)."""
    a = ca.jacobian(r, z)
    if ca.depends_on(a, z) or ca.sprank(a.sparsity()) < z.numel():
        return None
    return ca.solve(a, -ca.substitute(r, z, ca.DM.zeros(z.numel())))


def _symbolic_linear(scope: _Scope, block: Block, slots: list[int]) -> list[ca.SX] | None:
    """The unknowns of a small linear block as expressions, or None if not linear."""
    z = ca.SX.sym("z", len(slots))
    with _private_view(scope, slots):
        for k, s in enumerate(slots):
            scope.v_bound[s] = z[k]
        r = _residuals(scope, block)
    sol = _linear_solution(r, z)
    return None if sol is None else [sol[k] for k in range(len(slots))]


def _torn_symbolic_linear(scope: _Scope, block: Block, slots: list[int],
                          torn: Tearing) -> list[ca.SX] | None:
    """The unknowns of a linear block through its tearing, as expressions (in
    `slots` order): the tearing variables from the residual equations with the
    other unknowns substituted, then those from the tearing variables; None if
    that torn system is not linear (or structurally singular)."""
    index = scope.index
    tear_slots = [index.slot(v) for v in torn.tearing]
    z = ca.SX.sym("z", len(tear_slots))
    assigned: list[tuple[int, ca.SX]] = []
    with _private_view(scope, slots):
        for k, s in enumerate(tear_slots):
            scope.v_bound[s] = z[k]
        for var, e in torn.assigned:
            slot = index.slot(var)
            scope.v_bound[slot] = scope.convert(e)
            assigned.append((slot, scope.v_bound[slot]))
        r = ca.vertcat(*(_BIN(ca.OP_SUB, scope.convert(eq.lhs), scope.convert(eq.rhs))
                         for eq in torn.residuals))
    sol = _linear_solution(r, z)
    if sol is None:
        return None
    value = {s: sol[k] for k, s in enumerate(tear_slots)}
    if assigned:
        others = ca.substitute([sx for _, sx in assigned], [z], [sol])
        value.update((slot, sx) for (slot, _), sx in zip(assigned, others))
    return [value[s] for s in slots]


# ---------------------------------------------------------------- planning


def _opaque_call(block: Block, functions: dict) -> Call | None:
    """The call when the block is `h = f(args)` solved for h with f a user function;
    a positioned error when a user function is called in any other kind of block."""
    if not functions:
        return None
    sol = block.solution
    if sol is not None and isinstance(sol, Call) and sol.func in functions \
            and len(block.unknowns) == 1 \
            and not any(isinstance(n, Call) and n.func in functions
                        for a in sol.args for n in walk(a)):
        return sol
    exprs = [sol] if sol is not None else [e for eq in block.equations for e in (eq.lhs, eq.rhs)]
    for e in exprs:
        for n in walk(e):
            if isinstance(n, Call) and n.func in functions:
                span = next((eq.span for eq in block.equations if eq.span is not None), None)
                raise MdlcError(f"the function '{n.func}' cannot be inlined (a while loop or "
                                "external C) and its call is part of an algebraic loop or must "
                                "be solved for one of its arguments; mdlc calls such functions "
                                "only to compute their result explicitly", span)
    return None


def _block_kind(block: Block) -> str:
    if block.solution is not None:
        return "explicit"
    if block.linear and len(block.unknowns) <= SYMBOLIC_LINEAR_MAX:
        return "linear"
    if block.linear and TEARING:
        return "torn linear"  # symbolic when its tearing is small (_explicit_values)
    return "loop"


def _repeated_step(group: reroll.Group, name: str, index: _Index,
                   unknown_slot: Callable[[Var], int], out_array: str) -> RepeatedStep:
    """The loop of a group: the template from the first block, a row per block
    (the unknown's slot, by unknown_slot, in out_array 'tv' (v) or 'tp' (p))."""
    first = group.shape
    rows: list[tuple[int, ...]] = []
    for (_, block), s in zip(group.blocks, group.shapes):
        rows.append((unknown_slot(block.unknowns[0]), *(index.slot(var) for var in s.reads),
                     *(index.param[n] for n in s.params)))
    consts = [s.constants for s in group.shapes]
    # a constant equal in every row stays a literal (casadi folds it)
    varying = [k for k in range(len(first.constants))
               if any(repr(c[k]) != repr(consts[0][k]) for c in consts)]
    column = {k: j for j, k in enumerate(varying)}
    nv, np_ = len(first.reads), len(first.params)
    t = ca.SX.sym("t")
    v_sym, p_sym, c_sym = ca.SX.sym("v", nv), ca.SX.sym("p", np_), ca.SX.sym("c", len(varying))

    def leaf(kind: str, k: int) -> ca.SX:
        if kind == "v":
            return v_sym[k]
        if kind == "p":
            return p_sym[k]
        return c_sym[column[k]] if k in column else ca.SX(consts[0][k])

    converter = SXConverter(lambda var: ca.SX(0.0), t)
    solution = group.blocks[0][1].solution
    assert solution is not None
    sx = reroll.template(solution, is_param=index.param.__contains__, leaf=leaf,
                         node=converter.node, literal=ca.SX)
    ins: list[tuple[ca.SX, Arg]] = [(t, Arg("t"))]
    if nv:
        ins.append((v_sym, Arg("tv", tuple(range(1, 1 + nv)))))
    if np_:
        ins.append((p_sym, Arg("tp", tuple(range(1 + nv, 1 + nv + np_)))))
    if varying:
        ins.append((c_sym, Arg("tc", tuple(range(len(varying))))))
    f = ca.Function(name, [a for a, _ in ins], [_dense(sx)])
    return RepeatedStep(Kernel(f, [a for _, a in ins], [Arg(out_array, (0,))]),
                        [(number, block, "explicit") for number, block in group.blocks],
                        rows, [tuple(c[k] for k in varying) for c in consts])


class _Planner:
    def __init__(self, model: CausalModel, index: _Index, prefix: str, strict: bool,
                 reads: Callable[[Block], set[Var]] | None = None):
        self.model = model
        self.reads = reads or _block_reads  # what a block reads (memoized over one plan)
        self.index = index
        self.prefix = prefix  # 'ode' | 'init'
        self.strict = strict  # ODE: reading a not-yet-computed variable is a bug upstream
        self.defined: set[int] = set(index.state_slots) | set(index.known_slots)
        self.steps: list[Step] = []
        self._scope: _Scope | None = None
        self._chunk: list[tuple[int, Block, str]] = []
        self._chunk_outputs: list[tuple[ca.SX, int]] = []

    def _check(self, slot: int, var: Var) -> None:
        if self.strict and slot not in self.defined:
            raise MdlcError(f"code generation: a block reads {_var_text(var)} before any "
                            "block computes it")

    def run(self, blocks: list[Block]) -> list[Step]:
        return self.run_numbered(list(enumerate(blocks, 1)))

    def run_numbered(self, blocks: list[tuple[int, Block]]) -> list[Step]:
        """Steps for (block number, block) pairs, appended to the steps planned so
        far (a chunk never spans two calls); returns all steps."""
        for number, block in blocks:
            self._add(number, block)
        self._flush()
        return self.steps

    def run_rerolled(self, blocks: list[tuple[int, Block]]) -> list[Step]:
        """Like run_numbered, with blocks of one shape computed by loops
        (codegen/reroll.py): the blocks are reordered by level."""
        index = self.index
        is_param = index.param.__contains__

        def slot_of(var: Var) -> int | None:
            return index.var.get((var.name, var.der))

        def shape_of(block: Block) -> reroll.Shape | None:
            if block.solution is None or len(block.unknowns) != 1 or \
                    _opaque_call(block, self.model.functions) is not None:
                return None
            return reroll.shape(block.solution, is_param)

        for item in reroll.schedule(blocks, slot_of, self.reads, shape_of):
            if isinstance(item, reroll.Group):
                self._flush()
                self.steps.append(self._repeated(item))
                continue
            self._add(*item)
        self._flush()
        return self.steps

    def _add(self, number: int, block: Block) -> None:
        slots = [self.index.slot(u) for u in block.unknowns]
        call = _opaque_call(block, self.model.functions)
        if call is not None:
            self._flush()
            self.steps.append(self._call(number, block, call, slots[0]))
            self.defined.update(slots)
            return
        kind = _block_kind(block)
        if kind != "loop":
            if self._scope is not None and any(s in self._scope.v_reads for s in slots):
                # the chunk read this slot's old value (a guess, in initialization):
                # the new value must not be written in the same kernel
                self._flush()
            if self._scope is None:
                self._scope = _Scope(self.index, self._check)
            values = self._explicit_values(self._scope, block, slots, kind)
            if values is not None:
                for s, sx in zip(slots, values):
                    self._scope.v_bound[s] = sx
                    self._chunk_outputs.append((sx, s))
                self._chunk.append((number, block, kind))
                self.defined.update(slots)
                if len(self._chunk) >= CHUNK_BLOCKS:
                    self._flush()
                return
        self._flush()
        self.steps.append(self._loop(number, block, slots))
        self.defined.update(slots)

    def _repeated(self, group: reroll.Group) -> RepeatedStep:
        """One loop for a group: the template from the first block, a row per block."""
        index = self.index
        for s in group.shapes:
            for var in s.reads:
                self._check(index.slot(var), var)
        step = _repeated_step(group, f"{self.prefix}_loop{len(self.steps)}", index,
                              index.slot, "tv")
        self.defined.update(row[0] for row in step.rows)
        return step

    def _call(self, number: int, block: Block, call: Call, slot: int) -> CallStep:
        scope = _Scope(self.index, self._check)
        outputs = [(_dense(scope.convert(a)), Arg("a", (k,))) for k, a in enumerate(call.args)]
        kernel = scope.kernel(f"{self.prefix}_call{number}_arguments", [], outputs)
        return CallStep(number, block, call.func, slot, kernel)

    @staticmethod
    def _explicit_values(scope: _Scope, block: Block, slots: list[int],
                         kind: str) -> list[ca.SX] | None:
        if kind == "explicit":
            assert block.solution is not None
            return [scope.convert(block.solution)]
        if kind == "torn linear":
            torn = tear(block)
            if torn is None or len(torn.tearing) > SYMBOLIC_LINEAR_MAX:
                return None
            return _torn_symbolic_linear(scope, block, slots, torn)
        return _symbolic_linear(scope, block, slots)

    def _flush(self) -> None:
        if not self._chunk:
            return
        scope = self._scope
        assert scope is not None
        name = f"{self.prefix}_chunk{len(self.steps)}"
        outputs = [(_dense(sx), Arg("v", (slot,))) for sx, slot in self._chunk_outputs]
        self.steps.append(ExplicitStep(scope.kernel(name, [], outputs), self._chunk))
        self._scope = None
        self._chunk = []
        self._chunk_outputs = []

    def _loop(self, number: int, block: Block, slots: list[int]) -> LoopStep:
        n = len(slots)
        if len(block.equations) != n:
            raise MdlcError(f"code generation: block {number} has {len(block.equations)} "
                            f"equations for {n} unknowns")
        torn = tear(block) if TEARING else None
        if torn is not None:
            return self._torn_loop(number, block, torn)
        scope = _Scope(self.index, self._check)
        z = ca.SX.sym("z", n)
        for k, s in enumerate(slots):
            scope.v_bound[s] = z[k]
        r = _residuals(scope, block)
        jac = ca.jacobian(r, z)
        sp = jac.sparsity()
        rows, cols = sp.row(), sp.get_col()
        flat = tuple(row * n + col for row, col in zip(rows, cols))
        z_in = [(z, Arg("z", tuple(range(n))))]
        name = f"{self.prefix}_block{number}"
        residual = scope.kernel(name + "_residual", z_in, [(_dense(r), Arg("r", tuple(range(n))))])
        jacobian = scope.kernel(name + "_jacobian", z_in, [(jac, Arg("J", flat))])
        return LoopStep(number, block, slots, residual, jacobian)

    def _torn_loop(self, number: int, block: Block, torn: Tearing) -> LoopStep:
        """Newton on the tearing variables: r(z) is the residual equations with the
        other unknowns substituted from their assignments; its Jacobian is the
        analytic derivative of that composition. The update kernel recomputes the
        assigned unknowns from the converged tearing variables in v."""
        index = self.index
        tear_slots = [index.slot(v) for v in torn.tearing]
        n = len(tear_slots)
        scope = _Scope(index, self._check)
        z = ca.SX.sym("z", n)
        for k, s in enumerate(tear_slots):
            scope.v_bound[s] = z[k]
        for var, e in torn.assigned:
            scope.v_bound[index.slot(var)] = scope.convert(e)
        r = ca.vertcat(*(_BIN(ca.OP_SUB, scope.convert(eq.lhs), scope.convert(eq.rhs))
                         for eq in torn.residuals))
        jac = ca.jacobian(r, z)
        sp = jac.sparsity()
        flat = tuple(row * n + col for row, col in zip(sp.row(), sp.get_col()))
        z_in = [(z, Arg("z", tuple(range(n))))]
        name = f"{self.prefix}_block{number}"
        residual = scope.kernel(name + "_residual", z_in, [(_dense(r), Arg("r", tuple(range(n))))])
        jacobian = scope.kernel(name + "_jacobian", z_in, [(jac, Arg("J", flat))])
        tear_set = set(tear_slots)

        def check(slot: int, var: Var) -> None:
            if slot not in tear_set:
                self._check(slot, var)
        up = _Scope(index, check)
        outputs = []
        for var, e in torn.assigned:
            slot = index.slot(var)
            sx = up.convert(e)
            up.v_bound[slot] = sx
            outputs.append((_dense(sx), Arg("v", (slot,))))
        update = up.kernel(name + "_update", [], outputs)
        return LoopStep(number, block, tear_slots, residual, jacobian, update, torn)


def param_kinds(model: CausalModel) -> list[str]:
    """'constant' | 'structural' | 'computed' | 'free' for each parameter."""
    kinds = []
    for fv in model.parameters:
        if fv.variability == "constant":
            kinds.append("constant")
        elif fv.structural:
            kinds.append("structural")
        elif fv.binding is not None and variables(fv.binding):
            kinds.append("computed")
        else:
            kinds.append("free")
    return kinds


def _parameters_only(slot: int, var: Var) -> None:
    """The check for bindings and start values: they may read parameters only."""
    raise MdlcError(f"code generation: a parameter binding or start value reads the "
                    f"variable {_var_text(var)}")


IO_CHUNK = 2000  # bindings per bind kernel: keeps casadi Functions and C functions small


def _bind_steps(model: CausalModel, index: _Index, kinds: list[str]) -> tuple[list[Step], list[int]]:
    """The computed parameters, in binding order: chunks of at most IO_CHUNK
    bindings (a later binding in a chunk uses an earlier one's expression), and
    loops for the bindings of one shape and level (a component array's)."""
    computed = [k for k, kind in enumerate(kinds) if kind == "computed"]
    blocks: list[tuple[int, Block]] = []
    for k in computed:
        fv = model.parameters[k]
        assert fv.binding is not None
        if depends_on_time(fv.binding):
            raise MdlcError(f"code generation: the binding of parameter {fv.name} depends "
                            "on time", fv.span)
        blocks.append((len(blocks) + 1, Block((Var(fv.name),), (), solution=fv.binding)))

    def slot_of(var: Var) -> int | None:
        return index.param.get(var.name)

    def shape_of(block: Block) -> reroll.Shape | None:
        assert block.solution is not None
        s = reroll.shape(block.solution, index.param.__contains__)
        return s if s is not None and not s.reads else None  # (a variable: the error below)

    steps: list[Step] = []
    scope: _Scope | None = None
    outputs: list[tuple[ca.SX, Arg]] = []

    def flush() -> None:
        nonlocal scope, outputs
        if scope is not None:
            steps.append(ExplicitStep(scope.kernel(f"bind_kernel{len(steps)}", [], outputs), []))
        scope, outputs = None, []

    for item in reroll.schedule(blocks, slot_of, lambda b: variables(b.solution), shape_of):
        if isinstance(item, reroll.Group):
            flush()
            steps.append(_repeated_step(item, f"bind_loop{len(steps)}", index,
                                        lambda var: index.param[var.name], "tp"))
            continue
        _, block = item
        k = index.param[block.unknowns[0].name]
        if scope is None:
            scope = _Scope(index, _parameters_only)
        sx = scope.convert(block.solution)  # type: ignore[arg-type]
        scope.p_bound[k] = sx  # later bindings in this chunk read this expression
        outputs.append((_dense(sx), Arg("p", (k,))))
        if len(outputs) >= IO_CHUNK:
            flush()
    flush()
    return steps, computed


def _start_steps(model: CausalModel, index: _Index) -> list[Step]:
    """Start values of the states; start values of other variables as Newton
    guesses: each a block `x = start` (kind 'start'), planned like the ODE's
    explicit blocks, so the start values of component arrays become loops."""
    blocks: list[tuple[int, Block]] = []
    state_names = set()
    for state in model.states:
        for var in variables(state.start):
            if var.name not in index.param:
                _parameters_only(0, var)
        blocks.append((len(blocks) + 1, _start_block(state.var, state.start)))
        state_names.add(state.name)
    for var, fv in model.outputs:
        if var.der or var.name in state_names or fv.start is None:
            continue
        if any(u.name not in index.param for u in variables(fv.start)):
            continue  # a guess that is not in parameters only: keep 0
        if isinstance(fv.start, Num) and fv.start.value == 0:
            continue  # v starts at 0
        blocks.append((len(blocks) + 1, _start_block(var, fv.start)))
    return _Planner(model, index, "start", strict=False).run_rerolled(blocks)


def _start_block(var: Var, start: Expr) -> Block:
    return Block((var,), (Equation(var, start, "start", "start value", None),), solution=start)


def _jacobian_kernel(model: CausalModel, index: _Index, ode_steps: list[Step]
                     ) -> tuple[Kernel | None, str, tuple[list[int], list[int]] | None]:
    """d(dx)/dx by composing the chunk kernels symbolically from the states:
    (kernel writing the nonzeros in CSC order, note, pattern).

    Calling an SX Function on SX arguments inlines its graph (in C++), so the
    whole ODE becomes one expression in x without converting any Expr again.
    """
    n = len(model.states)
    if n == 0:
        return None, "the model has no states", None
    if any(isinstance(step, CallStep) for step in ode_steps):
        return None, "an ODE block calls an opaque function", structural_pattern(model, index)
    if any(isinstance(step, LoopStep) for step in ode_steps):
        return None, "an ODE block is solved by Newton iteration", structural_pattern(model, index)
    if n > SPARSE_JACOBIAN_MAX_STATES:
        return None, f"more than {SPARSE_JACOBIAN_MAX_STATES} states", \
            structural_pattern(model, index)
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", n)
    values: dict[int, ca.SX] = {slot: x[k] for k, slot in enumerate(index.state_slots)}
    # event memory and when-assigned variables: constant between events
    v_syms: dict[int, ca.SX] = {slot: ca.SX.sym(f"v{slot}") for slot in index.known_slots}
    values.update(v_syms)
    p_syms: dict[int, ca.SX] = {}
    for step in ode_steps:
        if isinstance(step, RepeatedStep):
            if not _compose_rows(step, t, values, p_syms):
                return None, "the derivatives read variables no block computes", None
            continue
        assert isinstance(step, ExplicitStep)
        kernel = step.kernel
        args = []
        for arg in kernel.inputs:
            if arg.array == "t":
                args.append(t)
            elif arg.array == "v":
                if any(s not in values for s in arg.index):
                    return None, "the derivatives read variables no block computes", None
                args.append(ca.vertcat(*(values[s] for s in arg.index)))
            else:
                assert arg.array == "p"
                for s in arg.index:
                    if s not in p_syms:
                        p_syms[s] = ca.SX.sym(f"p{s}")
                args.append(ca.vertcat(*(p_syms[s] for s in arg.index)))
        for out, arg in zip(kernel.function.call(args), kernel.outputs):
            for nz, slot in enumerate(arg.index):
                values[slot] = out[nz]
    if any(s not in values for s in index.der_slots):
        return None, "a derivative is computed by no block", None
    dx = ca.vertcat(*(values[s] for s in index.der_slots))
    jac = ca.jacobian(dx, x)
    sp = jac.sparsity()
    pattern = (list(sp.colind()), list(sp.row()))
    if sp.nnz() == 0:
        return None, "d(dx)/dx is zero", None
    p_slots = sorted(p_syms)
    ins = [(t, Arg("t")), (x, Arg("x", tuple(range(n))))]
    v_slots = [s for s in sorted(v_syms) if ca.depends_on(jac, v_syms[s])]
    if v_slots:
        ins.append((ca.vertcat(*(v_syms[s] for s in v_slots)), Arg("v", tuple(v_slots))))
    if p_slots:
        ins.append((ca.vertcat(*(p_syms[s] for s in p_slots)), Arg("p", tuple(p_slots))))
    f = ca.Function("jacobian_kernel", [sx for sx, _ in ins], [jac])
    if f.n_instructions() > JACOBIAN_MAX_INSTRUCTIONS:
        return None, f"its algorithm exceeds {JACOBIAN_MAX_INSTRUCTIONS} instructions", pattern
    return Kernel(f, [a for _, a in ins], [Arg("J", tuple(range(sp.nnz())))]), "", pattern


def _tangent_jacobian(model: CausalModel, index: _Index, steps: list[Step],
                      reads: Callable[[Block], set[Var]]
                      ) -> tuple[list[Step] | None, list[list[int]] | None, str,
                                 tuple[list[int], list[int]] | None]:
    """The Jacobian of a rerolled model as forward-mode derivatives: (tangent
    steps, colors, note, pattern). Composing the whole ODE into one expression
    (`_jacobian_kernel`) would undo the rerolling: its C grows with the model.
    Here every derivative step gets its derivative in the same form (a chunk
    stays a chunk, a loop a loop), and model.c sweeps them once per color with
    the seeds dv[x_j] = 1 for the columns j of the color; the values are exact,
    like the composed kernel's."""
    pattern = structural_pattern(model, index, reads)
    if any(isinstance(step, (LoopStep, CallStep)) for step in steps):
        why = "an ODE block calls an opaque function" if any(
            isinstance(step, CallStep) for step in steps) else \
            "an ODE block is solved by Newton iteration"
        return None, None, why, pattern
    if pattern is None:
        return None, None, "d(dx)/dx is zero", None
    tangents = [t for step in steps if (t := _tangent(step)) is not None]
    return tangents, _colors(*pattern, len(model.states)), "", pattern


def _tangent(step: Step) -> Step | None:
    """d(outputs) = sum over the v inputs of d(outputs)/d(input) * d(input); None
    when the step reads no variable (its outputs' derivatives stay 0)."""
    kernel = step.kernel  # type: ignore[union-attr]
    syms = [ca.SX.sym(f"i{k}", max(len(arg.index), 1)) for k, arg in enumerate(kernel.inputs)]
    outs = kernel.function.call(syms)
    varying = [(k, arg) for k, arg in enumerate(kernel.inputs) if arg.array in ("v", "tv")]
    if not varying:
        return None
    seeds = [ca.SX.sym(f"d{k}", len(arg.index)) for k, arg in varying]
    d_outs = []
    for out in outs:
        d = ca.SX.zeros(out.shape)
        for (k, _), seed in zip(varying, seeds):
            d = d + ca.jtimes(out, syms[k], seed)
        d_outs.append(_dense(d))
    name = kernel.function.name() + "_tangent"
    f = ca.Function(name, syms + seeds, d_outs)
    ins = list(kernel.inputs) + [Arg("d" + arg.array, arg.index) for _, arg in varying]
    outs_args = [Arg("d" + arg.array, arg.index) for arg in kernel.outputs]
    tangent = Kernel(f, ins, outs_args)
    if isinstance(step, RepeatedStep):
        return RepeatedStep(tangent, step.blocks, step.rows, step.constants)
    assert isinstance(step, ExplicitStep)
    return ExplicitStep(tangent, step.blocks)


def _colors(colptr: list[int], rowind: list[int], n: int) -> list[list[int]]:
    """Columns grouped so that no two in a group share a row (greedy, in column order)."""
    columns_of_row: dict[int, list[int]] = {}
    for j in range(n):
        for k in range(colptr[j], colptr[j + 1]):
            columns_of_row.setdefault(rowind[k], []).append(j)
    color = [-1] * n
    groups: list[list[int]] = []
    for j in range(n):
        taken = {color[i] for k in range(colptr[j], colptr[j + 1])
                 for i in columns_of_row[rowind[k]] if color[i] >= 0}
        c = next(c for c in range(len(groups) + 1) if c not in taken)
        if c == len(groups):
            groups.append([])
        groups[c].append(j)
        color[j] = c
    return groups


def _compose_rows(step: RepeatedStep, t: ca.SX, values: dict[int, ca.SX],
                  p_syms: dict[int, ca.SX]) -> bool:
    """values[unknown] for every row of a loop, from the template called on the
    row's inputs (False when a row reads a value nothing has computed)."""
    f = step.kernel.function
    for row, consts in zip(step.rows, step.constants):
        args = []
        for arg in step.kernel.inputs:
            if arg.array == "t":
                args.append(t)
            elif arg.array == "tv":
                if any(row[c] not in values for c in arg.index):
                    return False
                args.append(ca.vertcat(*(values[row[c]] for c in arg.index)))
            elif arg.array == "tp":
                for c in arg.index:
                    if row[c] not in p_syms:
                        p_syms[row[c]] = ca.SX.sym(f"p{row[c]}")
                args.append(ca.vertcat(*(p_syms[row[c]] for c in arg.index)))
            else:
                args.append(ca.DM(list(consts)))
        values[row[0]] = f.call(args)[0][0]
    return True


def structural_pattern(model: CausalModel, index: _Index,
                       reads: Callable[[Block], set[Var]] | None = None
                       ) -> tuple[list[int], list[int]] | None:
    """The CSC pattern of d(dx)/dx from the block structure alone: a block's
    unknowns depend on every state that any variable in its equations depends
    on (a superset of the true pattern). Sets of states are Python ints used
    as bit sets."""
    n = len(model.states)
    if n == 0:
        return None
    reads = reads or _reads_memo()
    deps: dict[int, int] = {slot: 1 << k for k, slot in enumerate(index.state_slots)}
    for block in model.blocks:
        slots = {index.var.get((u.name, u.der)) for u in block.unknowns}
        mask = 0
        for v in reads(block):
            slot = index.var.get((v.name, v.der))
            if slot is not None and slot not in slots:
                mask |= deps.get(slot, 0)
        for slot in slots:
            if slot is not None:
                deps[slot] = mask
    rows_of_col: list[list[int]] = [[] for _ in range(n)]
    for i, slot in enumerate(index.der_slots):
        mask = deps.get(slot, 0)
        while mask:
            low = mask & -mask
            rows_of_col[low.bit_length() - 1].append(i)
            mask ^= low
    colptr = [0]
    rowind: list[int] = []
    for rows in rows_of_col:
        rowind.extend(rows)
        colptr.append(len(rowind))
    return (colptr, rowind) if rowind else None


def _reads_memo() -> Callable[[Block], set[Var]]:
    """_block_reads, remembered per block: the planner, the derivative set and the
    sparsity pattern all ask, and walking every expression is the cost."""
    memo: dict[int, set[Var]] = {}

    def reads(block: Block) -> set[Var]:
        r = memo.get(id(block))
        if r is None:
            r = memo[id(block)] = _block_reads(block)
        return r
    return reads


def _block_reads(block: Block) -> set[Var]:
    """The variables a block's kernel reads: its solution, else its equations
    (which also name its unknowns; those are skipped by the caller)."""
    if block.solution is not None:
        return variables(block.solution)
    out: set[Var] = set()
    for eq in block.equations:
        out |= variables(eq.lhs)
        out |= variables(eq.rhs)
    return out


def derivative_blocks(model: CausalModel, index: _Index,
                      reads: Callable[[Block], set[Var]] | None = None) -> set[int]:
    """Positions in model.blocks of the blocks the state derivatives, the
    zero-crossing functions and the assertions depend on: backward
    reachability from those through what each block reads. The others
    compute outputs only (sensors, powers nobody reads); they are left out of
    `derivatives`, which the integrators call at every stage and the event
    search at every accepted step."""
    producer: dict[int, int] = {}
    for k, block in enumerate(model.blocks):
        for u in block.unknowns:
            slot = index.var.get((u.name, u.der))
            if slot is not None:
                producer[slot] = k
    seeds = list(index.der_slots)
    info = model.events
    if isinstance(info, EventInfo):
        watched = [e for r in info.relations for e in (r.left, r.right)] + \
            [a.condition for a in info.assertions]
        seeds += [slot for e in watched for var in variables(e)
                  if (slot := index.var.get((var.name, var.der))) is not None]
    stack = [producer[s] for s in seeds if s in producer]
    needed: set[int] = set()
    while stack:
        k = stack.pop()
        if k in needed:
            continue
        needed.add(k)
        for var in (reads or _block_reads)(model.blocks[k]):
            j = producer.get(index.var.get((var.name, var.der), -1))
            if j is not None and j not in needed:
                stack.append(j)
    return needed


def plan(model: CausalModel) -> Plan:
    """All kernels of a model, in the order model.c calls them. The ODE steps
    are the derivative blocks (BLT order), then the output-only blocks: an
    output-only block reads nothing computed after it, and no derivative block
    reads an output-only one (the planner's strict check would say so)."""
    index = _Index(model)
    kinds = param_kinds(model)
    bind, computed = _bind_steps(model, index, kinds)
    start = _start_steps(model, index)
    init_steps = _Planner(model, index, "init", strict=False).run(model.initial_blocks)
    reads = _reads_memo()
    numbered = list(enumerate(model.blocks, 1))
    constant = parameter_only_blocks(model, index, reads)
    param_steps = _Planner(model, index, "param", strict=True, reads=reads).run_rerolled(
        [nb for nb in numbered if nb[0] - 1 in constant])
    # their values are known to the ODE kernels (and constants of its Jacobian)
    index.known_slots += [index.slot(model.blocks[k].unknowns[0]) for k in sorted(constant)]
    needed = derivative_blocks(model, index, reads) - constant
    derivative_path, inlined = inline_single_use(model, index, sorted(needed), reads)
    derivative_path, reciprocals = hoist_reciprocals(model, index, derivative_path, constant)
    planner = _Planner(model, index, "ode", strict=True, reads=reads)
    planner.run_rerolled(derivative_path)
    n_derivative_steps = len(planner.steps)
    # the inlined blocks still fill their slots, for the outputs
    ode_steps = planner.run_rerolled([nb for nb in numbered if nb[0] - 1 in inlined or
                                      (nb[0] - 1 not in needed and nb[0] - 1 not in constant)])
    derivative_steps = ode_steps[:n_derivative_steps]
    if any(isinstance(step, RepeatedStep) for step in derivative_steps):
        tangents, colors, note, pattern = _tangent_jacobian(model, index, derivative_steps,
                                                            reads)
        return Plan(bind, start, init_steps, ode_steps, None, note, computed, pattern,
                    n_derivative_steps, tangents, colors, param_steps, reciprocals)
    jacobian, note, pattern = _jacobian_kernel(model, index, derivative_steps)
    return Plan(bind, start, init_steps, ode_steps, jacobian, note, computed, pattern,
                n_derivative_steps, param_steps=param_steps, reciprocals=reciprocals)


def hoist_reciprocals(model: CausalModel, index: _Index, path: list[tuple[int, Block]],
                      constant: set[int]) -> tuple[list[tuple[int, Block]], list[Reciprocal]]:
    """The derivative path with its divisions by run-constant values made
    multiplications. Causalization solves `a*x = b` with a parameter coefficient
    as x = b/a (a capacitor's der(v) = i/C, a resistor's i = v/R, a mass's F/m),
    and a division costs several multiplications' time: an RC ladder's
    derivatives were bound by their two divisions per section. A division by a
    parameter (not one of the initial problem's) or by the unknown of a
    parameter-only block (`constant`, positions in model.blocks) becomes a
    multiplication by its reciprocal, one v slot per denominator (after the
    hidden slots, known to the ODE kernels and the Jacobian as constants), which
    initialize fills after the parameter-only blocks. b * (1/a) differs from b/a
    by at most an ulp. The output-only blocks, which run only at output times,
    keep their divisions."""
    initial = set(model.initial_parameters)  # (solved at initialization: outputs in v)
    params = {name: k for name, k in index.param.items() if name not in initial}
    constant_slots = {index.slot(model.blocks[k].unknowns[0]) for k in constant}
    base = len(model.outputs) + len(model.memory) + len(model.hidden)
    made: dict[tuple[str, int], Reciprocal] = {}

    def source(d: Expr) -> tuple[str, int] | None:
        if type(d) is Neg:  # a / -d (causalization leaves x = -b / -a)
            d = d.operand  # type: ignore[union-attr]
        if type(d) is not Var:
            return None
        if d.der == 0 and d.name in params:
            return "p", params[d.name]
        slot = index.var.get((d.name, d.der))
        return ("v", slot) if slot in constant_slots else None

    def hoisted(e: Expr) -> bool:
        return type(e) is BinOp and e.op == "/" and source(e.right) is not None  # type: ignore

    def reciprocal_of(d: Var) -> Var:
        """(d a Var, the operand of a Neg taken by _with_reciprocals)"""
        r = made.get((d.name, d.der))
        if r is None:
            array, k = source(d)  # type: ignore[misc]
            var = Var(f"1/{_var_text(d)}")
            r = made[(d.name, d.der)] = Reciprocal(var, base + len(made), array, k)
            index.var[(var.name, 0)] = r.slot
            index.known_slots.append(r.slot)
        return r.var

    out: list[tuple[int, Block]] = []
    for number, block in path:
        sol = block.solution
        if sol is not None and any(map(hoisted, walk(sol))):
            block = replace(block, solution=_with_reciprocals(sol, hoisted, reciprocal_of))
        out.append((number, block))
    return out, list(made.values())


def _with_reciprocals(e: Expr, hoisted: Callable[[Expr], bool],
                      reciprocal_of: Callable[[Var], Var]) -> Expr:
    """e with every a / d for which hoisted holds made a * reciprocal_of(d) (and
    a / -d made (-a) * reciprocal_of(d)); iterative (deep sums must not hit the
    recursion limit)."""
    stack: list[tuple[Expr, bool]] = [(e, False)]
    done: list[Expr] = []
    while stack:
        node, visited = stack.pop()
        if visited:
            if hoisted(node):
                left, d = done.pop(), node.right  # type: ignore[union-attr]
                if type(d) is Neg:  # a / -d = (-a) * (1/d), and --a = a
                    d = d.operand  # type: ignore[union-attr]
                    left = left.operand if type(left) is Neg else Neg(left)  # type: ignore
                done.append(BinOp("*", left, reciprocal_of(d)))  # type: ignore[arg-type]
                continue
            kids = children(node)
            new = tuple(done[len(done) - len(kids):])
            del done[len(done) - len(kids):]
            done.append(node if all(a is b for a, b in zip(new, kids)) else rebuild(node, new))
        elif hoisted(node):
            stack.append((node, True))
            stack.append((node.left, False))  # type: ignore[union-attr]
        elif children(node):
            stack.append((node, True))
            stack.extend((k, False) for k in reversed(children(node)))
        else:
            done.append(node)
    return done[0]


def inline_single_use(model: CausalModel, index: _Index, positions: list[int],
                      reads: Callable[[Block], set[Var]]
                      ) -> tuple[list[tuple[int, Block]], set[int]]:
    """The derivative path with single-use intermediates inlined: an explicit
    block (at most INLINE_MAX_NODES nodes) whose unknown exactly one other
    explicit block of the path reads is substituted into that block. The
    derivatives then need fewer loops and v stores (an RC section: v_R and
    i_C fold into i_R and der(v_C), four loops become two). Derivatives and
    what the event functions read keep their slots, since the runtime reads
    those after `derivatives`; the inlined blocks are computed with the
    outputs. Returns the path's (number, block) pairs, rewritten where
    something was inlined, and the positions of the inlined blocks."""
    blocks = model.blocks
    explicit = {k for k in positions if _inlinable_shape(blocks[k], model.functions)}
    readers: dict[Var, int] = {}
    for k in positions:
        for var in reads(blocks[k]):
            readers[var] = readers.get(var, 0) + (1 if k in explicit else 2)
    kept = set(index.der_slots) | _event_read_slots(model, index)
    values: dict[Var, Expr] = {}  # inlined unknown -> its expression (already inlined itself)
    inlined: set[int] = set()
    path: list[tuple[int, Block]] = []
    for k in positions:
        block = blocks[k]
        if k in explicit and values and any(var in values for var in reads(block)):
            assert block.solution is not None
            block = replace(block, solution=substitute(block.solution, values.get))
        unknown = block.unknowns[0]
        if k in explicit and readers.get(unknown) == 1 and \
                index.var.get((unknown.name, unknown.der)) not in kept and \
                _node_count(block.solution, INLINE_MAX_NODES) <= INLINE_MAX_NODES:
            values[unknown] = block.solution  # type: ignore[assignment]
            inlined.add(k)
            continue
        path.append((k + 1, block))
    return path, inlined


def _inlinable_shape(block: Block, functions: dict) -> bool:
    """An explicit scalar block without calls of user functions (those are
    kernels of their own, _opaque_call)."""
    if block.solution is None or len(block.unknowns) != 1:
        return False
    return not functions or not any(isinstance(n, Call) and n.func in functions
                                    for n in walk(block.solution))


def _node_count(e: Expr | None, limit: int) -> int:
    """Nodes of e, counting stops past limit."""
    count = 0
    for _ in walk(e):  # type: ignore[arg-type]
        count += 1
        if count > limit:
            break
    return count


def _event_read_slots(model: CausalModel, index: _Index) -> set[int]:
    """v slots of what the event functions read (relations, when-clauses,
    assertions, samples, pre() memory)."""
    info = model.events
    if not isinstance(info, EventInfo) or info.empty and not info.pre_variables:
        return set()
    exprs: list[Expr] = [e for r in info.relations for e in (r.left, r.right)]
    exprs += [a.condition for a in info.assertions]
    exprs += [e for smp in info.samples for e in (smp.start, smp.interval)]
    exprs += info.when_elements
    for when in info.whens:
        for branch in when.branches:
            exprs.append(branch.condition)
            exprs += [a.value for a in branch.actions if a.value is not None]
    slots = {index.var.get((var.name, var.der)) for e in exprs for var in variables(e)}
    names = set(info.pre_variables) | set(info.when_assigned)
    slots |= {slot for (name, _), slot in index.var.items() if name in names}
    slots.discard(None)
    return slots  # type: ignore[return-value]


def parameter_only_blocks(model: CausalModel, index: _Index,
                          reads: Callable[[Block], set[Var]]) -> set[int]:
    """Positions of the explicit blocks whose value follows from the parameters
    alone (directly or through other such blocks; not time, states or event
    memory): a resistor's R_actual at a fixed temperature, a gear's inertia
    seen at the motor. They are computed once, at initialization, not at
    every evaluation."""
    constant: set[int] = set()
    slots: set[int] = set()
    for k, block in enumerate(model.blocks):
        sol = block.solution
        if sol is None or len(block.unknowns) != 1:
            continue
        # the reads first: they are remembered for the planner, and most blocks
        # read a state (walking for time only then would cost a second walk)
        if all(var.name in index.param or index.var.get((var.name, var.der)) in slots
               for var in reads(block)) and not depends_on_time(sol) and \
                _opaque_call(block, model.functions) is None:
            constant.add(k)
            slots.add(index.slot(block.unknowns[0]))
    return constant


# ---------------------------------------------------------------- events

@dataclass(slots=True)
class EventPlan:
    """The kernels of the event functions; each reads (t, v, p), v consistent.
    None where the model has nothing of that kind."""

    relations: Kernel | None  # -> rel[k]: the live value (0/1) of relation k
    crossings: Kernel | None  # -> g[k]: left - right of relation k
    conditions: Kernel | None  # -> c[b]: when-branch b is active in this pass
    elements: Kernel | None  # -> ce[k]: the value of when-condition element k
    actions: list[Kernel | None]  # per branch: -> a[i], the values of its actions in order
    assertions: Kernel | None  # -> ok[k]: the condition of assertion k
    samples: Kernel | None  # -> s[2k], s[2k+1]: start and interval of sample k
    # relations of time with a parameter expression (`time >= t0`): they switch at a
    # known instant, so they are time events, hit exactly. (relation index, its value
    # just after the instant); `instants` -> ti[j]: the instant of time_relations[j]
    time_relations: list[tuple[int, int]] = field(default_factory=list)
    instants: Kernel | None = None


def _values_kernel(index: _Index, name: str, exprs: list[Expr], array: str,
                   check: Callable[[int, Var], None] | None = None) -> Kernel | None:
    if not exprs:
        return None
    scope = _Scope(index, check)
    out = _dense(ca.vertcat(*(scope.convert(e) for e in exprs)))
    return scope.kernel(name, [], [(out, Arg(array, tuple(range(len(exprs)))))])


def _sample_exprs(samples: list[Sample]) -> list[Expr]:
    out: list[Expr] = []
    for smp in samples:
        for part in (smp.start, smp.interval):
            if depends_on_time(part):
                raise MdlcError("sample(): start and interval must not depend on time", smp.span)
            out.append(part)
    return out


def _time_relation(rel, params: dict[str, int]) -> tuple[Expr, int] | None:
    """(instant, value just after it) of `time op c` or `c op time` with c in
    parameters; None for any other relation."""
    def constant(e: Expr) -> bool:
        return not depends_on_time(e) and all(v.name in params for v in variables(e))
    if rel.op in ("==", "<>"):
        return None
    if isinstance(rel.left, Time) and constant(rel.right):
        return rel.right, int(rel.op in (">", ">="))
    if isinstance(rel.right, Time) and constant(rel.left):
        return rel.left, int(rel.op in ("<", "<="))
    return None


def event_plan(model: CausalModel) -> EventPlan | None:
    info = model.events
    if not isinstance(info, EventInfo):
        return None
    index = _Index(model)
    rel = info.relations
    branches = [b for w in info.whens for b in w.branches]
    timed = [(k, tr) for k, r in enumerate(rel)
             if (tr := _time_relation(r, index.param)) is not None]
    actions = [_values_kernel(index, f"when{k}_actions_kernel",
                              [a.value for a in b.actions if a.value is not None], "a")
               for k, b in enumerate(branches)]
    return EventPlan(
        relations=_values_kernel(index, "relations_kernel",
                                 [Compare(r.op, r.left, r.right) for r in rel], "rel"),
        crossings=_values_kernel(index, "zero_crossings_kernel",
                                 [BinOp("-", r.left, r.right) for r in rel], "g"),
        conditions=_values_kernel(index, "when_conditions_kernel",
                                  [b.condition for b in branches], "c"),
        elements=_values_kernel(index, "when_elements_kernel", list(info.when_elements), "ce"),
        actions=actions,
        assertions=_values_kernel(index, "assertions_kernel",
                                  [a.condition for a in info.assertions], "ok"),
        samples=_values_kernel(index, "samples_kernel", _sample_exprs(info.samples), "s",
                               _parameters_only),
        time_relations=[(k, after) for k, (_, after) in timed],
        instants=_values_kernel(index, "instants_kernel", [c for _, (c, _) in timed], "ti",
                                _parameters_only))
