"""structure: ir.equations.Equations -> ir.causal.CausalModel.

Steps, each on integer incidence lists (the helpers beside this module):
  1. alias elimination: `a = b` and `a = -b` between unknowns are removed and
     the alias is computed from its representative at the end;
  2. index reduction: Pantelides (1988) differentiates the equations that
     constrain differentiated variables (a dependent store's circuit
     equation, for instance), then dummy derivatives (Mattsson & Söderlind
     1993) pick which derivatives become algebraic, preferring the stores
     the normal tree marked as dependent;
  3. matching of equations to unknowns, Tarjan's SCC -> BLT blocks;
  4. scalar blocks linear in their unknown are solved symbolically; the rest
     (nonlinear scalars, algebraic loops) are left to Newton in codegen.
The initialization problem (initial equations, fixed start values) is sorted
the same way, with the non-fixed states as extra unknowns.

Events (ir.events, from the events stage): the event memory ($rel[k],
$pre(x), ...) is a known input of the continuous part, like a parameter for
incidence and for differentiation (d/dt = 0), but it lives in v:
CausalModel.memory lists the memory slots that follow the outputs. A
discrete variable is an ordinary unknown, whether an ordinary equation
(`off = s < 0`) or a when-clause (`d = if <active> then e else pre(d)`, made
by the events stage) defines it: the when-equations are sorted with the rest.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..ir import expr as fx
from ..ir.causal import Block, CausalModel, State
from ..ir.equations import Equation, Equations
from ..ir.events import (INITIAL_MEMORY, TERMINAL_MEMORY, EventInfo, WhenAction, WhenBranch,
                         WhenClause, is_memory, pre_memory, relation_memory,
                         sample_instant_memory, sample_memory, when_memory)
from ..ir.flat import FlatVariable
from ..ir.source import Diagnostic, MdlcError
from .blt import block_lower_triangular
from .matching import maximum_matching, preferred_matching, unmatched_report
from .pantelides import StructuralSingularity, dummy_derivatives, pantelides
from .singular import constant_rank

DEFAULT_PRIORITY = 5  # between the normal tree's natural (0) and dependent (10) stores
HIGHER_DERIVATIVE_PRIORITY = 100  # der(der(x)) and above: always the first dummies


@dataclass
class _Indexed:
    keys: list[tuple[str, int]]  # var index -> (name, derivative order)
    index: dict[tuple[str, int], int]

    def of(self, name: str, der: int) -> int:
        key = (name, der)
        if key not in self.index:
            self.index[key] = len(self.keys)
            self.keys.append(key)
        return self.index[key]


def causalize(eqs: Equations) -> CausalModel:
    variables = eqs.variables
    info = eqs.flat.events if isinstance(eqs.flat.events, EventInfo) else None
    memory = event_memory(info) if info is not None else []
    when_assigned = list(info.when_assigned) if info is not None else []
    # parameters, and what only events change: known to the continuous part
    params = {n for n, v in variables.items() if v.variability in ("parameter", "constant")}
    params |= set(memory)
    # parameters with fixed = false (and those bound to them) stay known to the
    # continuous part; the initialization problem computes them
    parameter_order = _parameter_order(variables)
    init_params = _initial_parameters(parameter_order)
    if info is not None and init_params:
        _check_samples(info, set(init_params))
    _check_when_assigned(eqs.equations, when_assigned, params | set(when_assigned))
    # every step below reads the variables of each equation: eq_keys[e], one walk
    # of each equation (alias elimination and index reduction add theirs)
    equations, eq_keys, aliases = _eliminate_aliases(eqs.equations, variables, params,
                                                     eqs.state_priority)
    _check_unknown_names(equations, eq_keys, variables)

    # ---- index reduction
    ix = _Indexed([], {})
    eq_to_vars = [_incidence(keys, ix, params) for keys in eq_keys]
    for name, der in list(ix.keys):
        for k in range(der):
            ix.of(name, k)  # every lower order exists as a variable
    var_to_der = [ix.index.get((name, der + 1), -1) for name, der in ix.keys]
    try:
        pres = pantelides(eq_to_vars, var_to_der)
    except StructuralSingularity as err:
        raise _structural_error(equations, err.eqs, "these equations cannot all be satisfied "
                                "(over-determined or structurally singular)") from None
    keys = list(ix.keys)
    for j in range(len(keys), len(pres.var_to_der)):
        keys.append(None)  # type: ignore[arg-type]
    for i, j in enumerate(pres.var_to_der):
        if j >= 0 and keys[j] is None:
            name, der = keys[i]
            keys[j] = (name, der + 1)
    all_eqs = list(equations)
    all_keys = list(eq_keys)
    for e in range(len(equations), len(pres.eq_to_vars)):
        derived = _differentiate(all_eqs[pres.differentiated_from[e]], params)
        all_eqs.append(derived)
        all_keys.append(_variable_keys(derived))
    # a second (or higher) derivative is always the preferred dummy: a model written in
    # first-order form (w = der(phi), J*der(w) = tau) then keeps w, not der(phi), as
    # the state when a constraint on phi is differentiated twice (inertias joined by
    # a gear, masses joined rigidly); the final system stays index 1 with states = the
    # variables whose first derivative is not a dummy
    constraints = [e for e in range(len(equations)) if pres.eq_to_der[e] != -1]
    state_priority = _selection_priorities(equations, constraints, eqs.state_priority, variables,
                                           params)
    priority = [HIGHER_DERIVATIVE_PRIORITY + state_priority.get(name, DEFAULT_PRIORITY)
                if der >= 2 else state_priority.get(name, DEFAULT_PRIORITY)
                for name, der in keys]
    dummies = set(dummy_derivatives(pres, len(equations), priority))

    # ---- states and unknowns
    present = {key for keys in all_keys for key in keys if key[0] not in params}
    # every continuous variable is an unknown, even one no equation mentions (and
    # so is a discrete one that no when-clause assigns)
    present |= {(n, 0) for n, v in variables.items()
                if v.variability in ("continuous", "discrete") and n not in aliases
                and n not in params}
    for name, der in list(present):
        for k in range(der):
            present.add((name, k))
    dummy_keys = {keys[j] for j in dummies}
    pos = {n: k for k, n in enumerate(variables)}
    order = lambda key: (pos.get(key[0], len(pos)), key[1])  # noqa: E731  declaration order
    # a state is every (name, der) whose derivative is present and not a dummy: der(x)
    # itself is a state when der(der(x)) is (a second-order model whose constraint
    # was differentiated twice keeps x and der(x), see ir.causal.State.der)
    state_keys = sorted(((n, d) for n, d in present if (n, d + 1) in present
                         and (n, d + 1) not in dummy_keys), key=order)
    states = {n for n, _ in state_keys}
    state_set = set(state_keys)
    unknowns = sorted((k for k in present if k not in state_set), key=order)
    blocks = _sort(all_eqs, all_keys, unknowns, "the model")

    # ---- outputs: states, their derivatives, then everything else; aliases last
    outputs: list[tuple[fx.Var, FlatVariable]] = []
    seen = set()
    for key in (state_keys + [(n, d + 1) for n, d in state_keys] + unknowns
                + [(n, 0) for n in init_params]):
        if key not in seen:
            seen.add(key)
            outputs.append((fx.Var(*key), variables[key[0]]))
    for alias, (sign, rep) in aliases.items():
        value = fx.Var(rep) if sign > 0 else fx.Neg(fx.Var(rep))
        target = fx.Var(alias)
        if (alias, 0) not in seen:
            seen.add((alias, 0))
            outputs.append((target, variables[alias]))
        blocks.append(Block((target,), (Equation(target, value, "alias", "alias", None),),
                            value, True))

    state_list = [State(name, _start(variables[name]), bool(variables[name].fixed)) if der == 0
                  else State(name, fx.ZERO, False, der)  # der(x) has no start attribute
                  for name, der in state_keys]
    computed_at_init = set(init_params)
    model = CausalModel(name=eqs.flat.name, states=state_list, outputs=outputs,
                        parameters=[fv for fv in parameter_order
                                    if fv.name not in computed_at_init],
                        blocks=blocks, experiment=eqs.flat.experiment)
    model.initial_parameters = init_params
    if info is not None:
        model.events = _reinit_states(info, aliases, state_set, blocks, eqs)
        model.memory = memory
    # every variable with fixed = true that is not a state gets `x = start` (MLS §8.6):
    # a dependent store, but also an algebraic one (spring.phi_rel(fixed = true) when
    # the inertias' angles are the states)
    dependent = sorted({n for n, d in present if d == 0 and (n, 0) not in state_set
                        and n in variables and ((n, 1) in present or variables[n].fixed)},
                       key=lambda n: pos.get(n, len(pos)))
    _initialization(model, eqs, all_eqs, all_keys, unknowns, dependent, params, variables,
                    aliases, init_params)
    return model


# ============================================================ events

def event_memory(info: EventInfo) -> list[str]:
    """The memory slots in v order: relations, samples (flags, then the last
    instants handled), when-branches, pre() values, initial(), terminal()."""
    return ([relation_memory(k) for k in range(len(info.relations))]
            + [sample_memory(k) for k in range(len(info.samples))]
            + [sample_instant_memory(k) for k in range(len(info.samples))]
            + [when_memory(k) for k in range(len(info.when_elements))]
            + [pre_memory(n) for n in info.pre_variables]
            + [INITIAL_MEMORY, TERMINAL_MEMORY])


def _check_when_assigned(equations: list[Equation], when_assigned: list[str],
                         known: set[str]) -> None:
    """A variable a when-clause assigns must not also be defined by an equation:
    an equation whose every variable is known (`d = 2*k` with d when-assigned)
    has no unknown left to determine, the model is over-determined."""
    assigned = set(when_assigned)
    if not assigned:
        return
    for eq in equations:
        if eq.kind.startswith("when"):
            continue  # the when-clause's own equation
        keys = _variable_keys(eq)
        mine = sorted(name for name, _ in keys if name in assigned)
        if not mine:
            continue
        derivative = next((name for name, der in keys if name in assigned and der), None)
        if derivative is not None:
            raise MdlcError(f"der({derivative}): {derivative} is a discrete variable (assigned "
                            "in a when-clause), it has no derivative", eq.span)
        if all(name in known for name, _ in keys):
            raise MdlcError(f"{mine[0]} is assigned in a when-clause and also defined by this "
                            "equation: the model is over-determined", eq.span,
                            notes=(_describe(eq),))


def _reinit_states(info: EventInfo, aliases: dict[str, tuple[int, str]],
                   state_set: set[tuple[str, int]], blocks: list[Block],
                   eqs: Equations) -> EventInfo:
    """info with reinit targets mapped through alias elimination; every target
    must be a state of the causal model."""
    whens = []
    for clause in info.whens:
        branches = []
        for branch in clause.branches:
            actions = []
            for action in branch.actions:
                if action.kind == "reinit":
                    action = _reinit_target(action, aliases, state_set, blocks, eqs,
                                            action.span or branch.span or clause.span)
                actions.append(action)
            branches.append(dataclasses.replace(branch, actions=tuple(actions)))
        whens.append(WhenClause(tuple(branches), clause.origin, clause.span))
    return dataclasses.replace(info, whens=whens, relations=list(info.relations),
                               samples=list(info.samples), assertions=list(info.assertions))


def _reinit_target(action: WhenAction, aliases: dict[str, tuple[int, str]],
                   state_set: set[tuple[str, int]], blocks: list[Block], eqs: Equations,
                   span) -> WhenAction:
    name, value = action.target, action.value
    assert value is not None
    if name in aliases:  # reinit(a, e) with a = sign*rep: rep jumps to sign*e
        sign, name = aliases[name]
        value = value if sign > 0 else fx.neg(value)
    if (name, 0) in state_set:
        return WhenAction("reinit", name, value, action.message, action.level, action.span)
    how = "no equation gives its derivative"
    for block in blocks:
        if fx.Var(name) in block.unknowns:
            how = "it is computed from " + "; ".join(
                f"{fx.to_text(e.lhs)} = {fx.to_text(e.rhs)}" for e in block.equations[:3])
            break
    dependent = eqs.tree is not None and name in eqs.tree.dependent_stores
    why = "the normal tree made it a dependent store" if dependent else \
        "index reduction made it an algebraic variable"
    target = action.target if action.target == name else f"{action.target} (= {name})"
    raise MdlcError(f"reinit({action.target}): {target} is not a state here: {why}, {how}",
                    span, notes=("reinit() can only change a state; reinitialize the state "
                                 "it depends on instead",))


def _selection_priorities(equations: list[Equation], constraints: list[int],
                          priority: dict[str, int], variables: dict[str, FlatVariable],
                          params: set[str]) -> dict[str, int]:
    """Dummy-derivative priorities (high = preferred algebraic) per variable.

    The normal tree's priorities come first. A variable it says nothing about
    gets, in this order:
      * from each constraint Pantelides differentiated (x^2 + y^2 = L^2): the
        variable with the largest |d constraint / d v| at the start values
        becomes the preferred algebraic one (DEFAULT + 2), the others the
        preferred states (DEFAULT - 1): solving the constraint for the best
        pivot keeps its Newton iteration well conditioned (a pendulum hanging
        down solves y from x, not x from y, which is singular at the bottom);
      * along `v = der(s)`, the priority of s (velocities follow positions);
      * a fixed = true start value: DEFAULT - 1 (it is an initial condition,
        so a natural state);
      * along `v = der(s)` again.
    Ties keep the structural order of dummy_derivatives."""
    out = dict(priority)
    values: dict[str, float] = {}

    def value(v: fx.Var) -> float:
        if v.der:
            return 0.0
        if v.name in values:
            return values[v.name]
        fv = variables.get(v.name)
        val = 0.0
        if fv is not None:
            if fv.variability in ("parameter", "constant"):
                val = float(fv.value) if fv.value is not None else 0.0
            elif fv.start is not None:
                try:
                    val = float(fx.evaluate(fv.start, value))
                except (ArithmeticError, ValueError, KeyError, TypeError, RecursionError):
                    val = 0.0
        values[v.name] = val
        return val

    for e in constraints:
        eq = equations[e]
        r = fx.sub(eq.lhs, eq.rhs)
        names = sorted({v.name for v in fx.variables(r) if v.der == 0 and v.name not in params
                        and v.name in variables and v.name not in priority})
        if len(names) < 2:
            continue
        slopes = {}
        for name in names:
            x0 = value(fx.Var(name))
            h = 1e-6 * max(1.0, abs(x0))

            def at(x: float, name: str = name) -> float:
                return fx.evaluate(r, lambda v: x if v.name == name and v.der == 0 else value(v))
            try:
                slopes[name] = abs(at(x0 + h) - at(x0 - h)) / (2 * h)
            except (ArithmeticError, ValueError, KeyError, TypeError, RecursionError):
                slopes[name] = 0.0
        best = max(names, key=lambda n: slopes[n])
        if not slopes[best] > 0 or sum(slopes[n] == slopes[best] for n in names) > 1:
            continue  # no numeric preference
        for name in names:
            if name not in out:
                out[name] = DEFAULT_PRIORITY + 2 if name == best else DEFAULT_PRIORITY - 1
    pairs = _derivative_pairs(equations)
    out = _derivative_priorities(pairs, out)
    for name, fv in variables.items():
        if name not in out and fv.variability == "continuous" and fv.fixed:
            out[name] = DEFAULT_PRIORITY - 1
    return _derivative_priorities(pairs, out)


def _derivative_pairs(equations: list[Equation]) -> list[tuple[str, str]]:
    """(v, s) for every equation `v = der(s)` (either way round)."""
    pairs = []
    for e in equations:
        lhs, rhs = e.lhs, e.rhs
        if type(lhs) is not fx.Var or type(rhs) is not fx.Var:
            continue
        if lhs.der == 1:
            lhs, rhs = rhs, lhs
        if lhs.der == 0 and rhs.der == 1 and lhs.name != rhs.name:
            pairs.append((lhs.name, rhs.name))
    return pairs


def _derivative_priorities(pairs: list[tuple[str, str]],
                           priority: dict[str, int]) -> dict[str, int]:
    """The normal tree's state priorities, extended along `v = der(s)` equations
    (`pairs`): v (a velocity, an angular velocity) is a state exactly when s is,
    so it gets s's priority unless it has its own."""
    out = dict(priority)
    changed = True
    while changed:  # chains: a = der(v), v = der(s)
        changed = False
        for v, s in pairs:
            if v not in out and s in out:
                out[v] = out[s]
                changed = True
    return out


# ============================================================ alias elimination

def _eliminate_aliases(equations: list[Equation], variables: dict[str, FlatVariable],
                       params: set[str], priority: dict[str, int]
                       ) -> tuple[list[Equation], list[set[tuple[str, int]]],
                                  dict[str, tuple[int, str]]]:
    """The equations without the aliases `a = b`, `a = -b` (each alias replaced by
    sign * its representative), their variable keys, and alias -> (sign, rep)."""
    parent: dict[str, tuple[int, str]] = {}  # name -> (sign, parent name)

    def find(name: str) -> tuple[int, str]:
        sign = 1
        path = []
        while name in parent:
            s, p = parent[name]
            path.append((name, sign))
            sign *= s
            name = p
        for n, s_before in path:  # path compression
            parent[n] = (sign * s_before, name)
        return sign, name

    def rank(name: str) -> tuple:
        v = variables[name]
        return (priority.get(name, DEFAULT_PRIORITY), v.is_connector_across or
                v.is_connector_through, v.fixed is not True, len(name), name)

    kept = []
    for eq in equations:
        pair = _alias_pair(eq, params, variables)
        if pair is None:
            kept.append(eq)
            continue
        sign, a, b = pair
        sa, ra = find(a)
        sb, rb = find(b)
        if ra == rb:
            kept.append(eq)  # a cycle of aliases: keep the equation (it may be a constraint)
            continue
        # a = sign*b  ->  sa*ra = sign*sb*rb  ->  ra = sa*sign*sb * rb
        s = sa * sign * sb
        if rank(ra) < rank(rb):
            ra, rb = rb, ra
        parent[ra] = (s, rb)
        # carry start values over to the representative
        va, vb = variables[ra], variables[rb]
        if vb.start is None and va.start is not None:
            vb.start = va.start if s > 0 else fx.neg(va.start)
            vb.fixed = va.fixed if vb.fixed is None else vb.fixed
        elif va.fixed and not vb.fixed and va.start is not None:
            vb.start, vb.fixed = (va.start if s > 0 else fx.neg(va.start)), True
    aliases = {name: find(name) for name in parent}

    def replace(v: fx.Var) -> fx.Expr | None:
        if v.name not in aliases:
            return None
        s, rep = aliases[v.name]
        new = fx.Var(rep, v.der)
        return new if s > 0 else fx.Neg(new)
    out, out_keys = [], []
    for e in kept:
        keys = _variable_keys(e)
        for name, _ in keys:
            if name in aliases:  # substitute: the variables of e are its keys renamed
                e = Equation(fx.substitute(e.lhs, replace), fx.substitute(e.rhs, replace),
                             e.kind, e.origin, e.span)
                keys = {(aliases[n][1], der) if n in aliases else (n, der) for n, der in keys}
                break
        out.append(e)
        out_keys.append(keys)
    return out, out_keys, aliases


def _alias_pair(eq: Equation, params: set[str], variables) -> tuple[int, str, str] | None:
    lhs, rhs = eq.lhs, eq.rhs
    if type(lhs) is fx.Num and lhs.value == 0.0 and type(rhs) is fx.BinOp and rhs.op in "+-":
        lhs, rhs = rhs.left, (rhs.right if rhs.op == "-" else fx.Neg(rhs.right))
    sign = 1
    if type(rhs) is fx.Neg:
        sign, rhs = -1, rhs.operand
    if type(lhs) is fx.Neg:
        sign, lhs = -sign, lhs.operand
    if type(lhs) is not fx.Var or type(rhs) is not fx.Var:
        return None
    if lhs.der or rhs.der or lhs.name == rhs.name or lhs.name in params or rhs.name in params:
        return None
    if lhs.name not in variables or rhs.name not in variables:
        return None
    return sign, lhs.name, rhs.name


# ============================================================ sorting

def _variable_keys(eq: Equation) -> set[tuple[str, int]]:
    """(name, der) of every variable of eq (of lhs - rhs), in one walk. Tuples,
    not Vars: they hash in C, the Var dataclass's __hash__ is Python code."""
    out = set()
    stack = [eq.lhs, eq.rhs]
    pop, push, add = stack.pop, stack.append, out.add
    while stack:
        n = pop()
        t = type(n)
        if t is fx.Var:
            add((n.name, n.der))  # type: ignore[union-attr]
        elif t is fx.BinOp:
            push(n.left)  # type: ignore[union-attr]
            push(n.right)  # type: ignore[union-attr]
        elif t is fx.Neg:
            push(n.operand)  # type: ignore[union-attr]
        elif t is not fx.Num:
            stack.extend(fx.children(n))
    return out


def _incidence(keys: set[tuple[str, int]], ix: _Indexed, params: set[str]) -> list[int]:
    # variables are numbered in a fixed order (not a set's hash order), so that the
    # tie-breaks of index reduction, and so the chosen states, are the same every run
    index = ix.index
    out = []
    for key in sorted(keys):
        if key[0] in params:
            continue
        var = index.get(key)
        if var is None:
            var = index[key] = len(ix.keys)
            ix.keys.append(key)
        out.append(var)
    out.sort()
    return out


def _sort(equations: list[Equation], eq_keys: list[set[tuple[str, int]]],
          unknowns: list[tuple[str, int]], what: str) -> list[Block]:
    col = {k: j for j, k in enumerate(unknowns)}
    eq_to_vars = [sorted([j for j in map(col.get, keys) if j is not None]) for keys in eq_keys]
    eq_to_var, var_to_eq = maximum_matching(eq_to_vars, len(unknowns))
    if len(equations) != len(unknowns) or min(eq_to_var, default=0) < 0:
        bad_eqs, bad_vars = unmatched_report(eq_to_vars, eq_to_var, var_to_eq)
        raise _matching_error(equations, unknowns, bad_eqs, bad_vars, what)
    blocks = []
    for members in block_lower_triangular(eq_to_vars, eq_to_var):
        if len(members) == 1:  # most blocks: one equation, one unknown
            eq = equations[members[0]]
            unknown = fx.Var(*unknowns[eq_to_var[members[0]]])
            sol = solve_linear(fx.sub(eq.lhs, eq.rhs), unknown)
            if sol is None:
                _check_constant_rank((eq,), (unknown,), what)
            blocks.append(Block((unknown,), (eq,), sol, sol is not None))
        else:
            beqs = tuple(equations[e] for e in members)
            bvars = tuple(fx.Var(*unknowns[eq_to_var[e]]) for e in members)
            linear = _block_is_linear(beqs, [eq_keys[e] for e in members], bvars)
            if linear:
                _check_constant_rank(beqs, bvars, what)
            blocks.append(Block(bvars, beqs, None, linear))
    return blocks


def _check_constant_rank(equations: tuple[Equation, ...], unknowns: tuple[fx.Var, ...],
                         what: str) -> None:
    """A linear block whose coefficients are numbers and singular is an error
    here, not a variable turned inf at run time (structure/singular.py)."""
    rank = constant_rank(equations, unknowns, linear_coefficients)
    if rank is None or rank == len(unknowns):
        return
    n = len(unknowns)
    names = ", ".join(fx.to_text(u) for u in unknowns[:20]) + (", ..." if n > 20 else "")
    where = what.replace("the ", "", 1)
    head = (f"a singular equation in the {where}: the coefficient of {names} is 0, so it "
            f"does not determine {names}"
            if n == 1 else
            f"{n} singular linear equations in the {where}: their constant coefficients "
            f"have rank {rank}, not {n}, so they do not determine {names}")
    notes = tuple("  " + _describe(eq) for eq in equations[:12])
    raise MdlcError([Diagnostic(equations[0].span, head, notes=notes)])


def _block_is_linear(equations: tuple[Equation, ...], eq_keys: list[set[tuple[str, int]]],
                     unknowns: tuple[fx.Var, ...]) -> bool:
    """Every equation is linear in every unknown, with coefficients free of the
    unknowns (_linear_in). An equation is trivially linear in the unknowns it
    does not contain, and most are linear by their shape: a k-unknown loop costs
    about one walk of each equation, not k."""
    unknown_set = set(unknowns)
    unknown_of = {(u.name, u.der): u for u in unknowns}
    for eq, keys in zip(equations, eq_keys):
        residual = fx.sub(eq.lhs, eq.rhs)
        if _linear_by_shape(residual, unknown_set)[1]:
            continue
        for key in keys:
            u = unknown_of.get(key)
            if u is not None and not _linear_in(residual, u, unknown_set):
                return False
    return True


def _linear_by_shape(e: fx.Expr, unknowns: set[fx.Var]) -> tuple[bool, bool]:
    """(e contains an unknown, e is linear in each unknown with coefficients free
    of them by its shape alone: sums of unknown-free terms, unknowns, and their
    products with, or quotients by, unknown-free factors). When the second is
    True, _linear_in(e, u, unknowns) holds for every u; when False, it may
    still hold (0*u*u): the caller asks _linear_in."""
    t = type(e)
    if t is fx.Var:
        return e in unknowns, True
    if t is fx.Num or t is fx.Time:
        return False, True
    if t is fx.Neg:
        return _linear_by_shape(e.operand, unknowns)  # type: ignore[union-attr]
    if t is fx.BinOp and e.op in "+-*/":  # type: ignore[union-attr]
        has_left, left = _linear_by_shape(e.left, unknowns)  # type: ignore[union-attr]
        has_right, right = _linear_by_shape(e.right, unknowns)  # type: ignore[union-attr]
        op = e.op  # type: ignore[union-attr]
        if op in "+-":
            linear = left and right
        elif op == "*":
            linear = (left and not has_right) or (right and not has_left)
        else:
            linear = left and not has_right
        return has_left or has_right, linear
    has = not unknowns.isdisjoint(fx.variables(e))
    return has, not has


# ============================================================ symbolic solving

def linear_coefficients(e: fx.Expr, u: fx.Var) -> tuple[fx.Expr, fx.Expr] | None:
    """(a, b) with e == a*u + b when e is linear in u, else None."""
    # a hot path (every scalar block): type tests and _is_zero instead of the
    # dataclasses' __eq__, which are Python calls
    t = type(e)
    if t is fx.Var:
        if e.name == u.name and e.der == u.der:  # type: ignore[union-attr]
            return fx.ONE, fx.ZERO
        return fx.ZERO, e
    if t is fx.Num or t is fx.Time:
        return fx.ZERO, e
    if t is fx.Neg:
        r = linear_coefficients(e.operand, u)  # type: ignore[union-attr]
        return None if r is None else (fx.neg(r[0]), fx.neg(r[1]))
    if t is fx.BinOp and e.op in "+-*/":  # type: ignore[union-attr]
        left = linear_coefficients(e.left, u)  # type: ignore[union-attr]
        if left is None:
            return None
        right = linear_coefficients(e.right, u)  # type: ignore[union-attr]
        if right is None:
            return None
        (a1, b1), (a2, b2) = left, right
        op = e.op  # type: ignore[union-attr]
        if op == "+":
            return fx.add(a1, a2), fx.add(b1, b2)
        if op == "-":
            return fx.sub(a1, a2), fx.sub(b1, b2)
        if op == "*":
            if _is_zero(a1):
                return fx.mul(b1, a2), fx.mul(b1, b2)
            if _is_zero(a2):
                return fx.mul(a1, b2), fx.mul(b1, b2)
            return None
        if _is_zero(a2):
            return (fx.ZERO if _is_zero(a1) else fx.BinOp("/", a1, b2)), fx.BinOp("/", b1, b2)
        return None
    return (fx.ZERO, e) if u not in fx.variables(e) else None


def _is_zero(e: fx.Expr) -> bool:
    """e == ZERO (also Num(-0.0)), without the dataclass comparison."""
    return type(e) is fx.Num and e.value == 0.0  # type: ignore[union-attr]


def solve_linear(e: fx.Expr, u: fx.Var) -> fx.Expr | None:
    """u from e(u) = 0 when e is linear in u with a coefficient that cannot be
    structurally zero, else None (Newton then solves it)."""
    coeffs = linear_coefficients(e, u)
    if coeffs is None:
        return None
    a, b = coeffs
    if type(a) is fx.Num:
        if a.value == 0.0:  # type: ignore[union-attr]
            return None
        if a.value == 1.0:  # type: ignore[union-attr]
            return fx.neg(b)
        if a.value == -1.0:  # type: ignore[union-attr]
            return b
    return fx.BinOp("/", fx.neg(b), a)


def _linear_in(e: fx.Expr, u: fx.Var, unknowns: set[fx.Var]) -> bool:
    """e is linear in u with a coefficient free of every unknown of the block."""
    c = linear_coefficients(e, u)
    return c is not None and not (fx.variables(c[0]) & unknowns)


def _differentiate(eq: Equation, params: set[str]) -> Equation:
    const = lambda v: v.name in params  # noqa: E731
    return Equation(fx.time_derivative_with(eq.lhs, const), fx.time_derivative_with(eq.rhs, const),
                    eq.kind, f"d/dt of {eq.origin}" if eq.origin else "d/dt", eq.span)


# ============================================================ initialization

def _initialization(model: CausalModel, eqs: Equations, ode_eqs: list[Equation],
                    ode_keys: list[set[tuple[str, int]]], unknowns: list[tuple[str, int]],
                    dependent: list[str], params: set[str],
                    variables: dict[str, FlatVariable], aliases,
                    init_params: list[str]) -> None:
    """The initial problem at the start time: the ODE's equations, the initial
    equations, and `x = start` for every dependent state x with fixed = true
    (a variable whose derivative occurs but which index reduction made
    algebraic, like x of a pendulum whose states are y and der(y)). Its
    unknowns are the ODE's unknowns plus the states that are not fixed.

    * An initial equation (or an ODE equation) that no unknown is left for
      makes the initial system over-determined: an error naming them.
    * A fixed start value of a dependent state that would over-determine it
      (a capacitor's fixed voltage when a source sets it) is dropped with a
      warning, as other Modelica tools do.
    * A state no equation determines keeps its start value (the Modelica
      default), unless it has an explicit fixed = false: then the system is
      under-determined, an error naming the state.
    * der(v) in an initial equation, with v algebraic (not a state): the
      block of the ODE that computes v is differentiated (and, in turn, the
      blocks computing the variables whose derivatives that needs), so der(v)
      is expressed through the state derivatives; the derivatives are extra
      unknowns of the initial problem only (CausalModel.hidden).
    * A parameter with fixed = false is an unknown here (its start value the
      Newton guess), and so is a parameter bound to one: `q = binding` joins
      the initial equations. Both must be determined. A state whose start
      value reads such a parameter starts from an initial equation
      `x = start` (fixed = true) or from the parameters' guesses.
    """
    def replace(v: fx.Var) -> fx.Expr | None:
        if v.name not in aliases:
            return None
        s, rep = aliases[v.name]
        return fx.Var(rep, v.der) if s > 0 else fx.Neg(fx.Var(rep, v.der))
    init = [Equation(fx.substitute(e.lhs, replace), fx.substitute(e.rhs, replace), e.kind,
                     e.origin, e.span) for e in eqs.initial_equations]
    extra = []
    for name in dependent:
        fv = variables[name]
        if fv.fixed and fv.start is not None:
            extra.append(Equation(fx.Var(name), fv.start, "initial",
                                  f"start value of {name} (fixed = true)", fv.span))
    init += _initial_parameter_equations(model, init_params, variables)
    free = [s for s in model.states if not s.fixed]
    if not init and not extra:
        _check_determined(free, set(), variables)
        _check_parameters_determined(init_params, set(), variables)
        return
    # a when-assigned variable an initial equation determines: its when-equation
    # (`d = pre(d)` while initializing, no branch can fire there) gives way, so the
    # initial equation sets d (and pre(d) with it, MLS 8.6)
    in_init = {name for e in init for name, _ in _variable_keys(e)}
    kept = [k for k, e in enumerate(ode_eqs) if not (e.kind == "when" and isinstance(e.lhs, fx.Var)
                                                     and e.lhs.name in in_init)]
    if len(kept) < len(ode_eqs):
        model.initial_pre = [e.lhs.name for e in ode_eqs if e.kind == "when"  # type: ignore
                             and isinstance(e.lhs, fx.Var) and e.lhs.name in in_init]
        ode_eqs = [ode_eqs[k] for k in kept]
        ode_keys = [ode_keys[k] for k in kept]
    candidates = [(s.name, s.der) for s in free]
    param_keys = [(n, 0) for n in init_params]
    known = set(unknowns) | {(s.name, s.der) for s in model.states} | set(param_keys)
    derived, derived_keys = _initial_derivatives(init, model.blocks, known, params, variables)
    init += derived
    # the derivatives only the initial problem needs: v slots that are no CSV columns
    model.hidden += [(fx.Var(n, d), dataclasses.replace(variables[n], hidden=True))
                     for n, d in derived_keys]
    all_eqs = ode_eqs + init + extra
    all_keys = ode_keys + [_variable_keys(e) for e in init + extra]
    cols = unknowns + param_keys + derived_keys + candidates
    col = {k: j for j, k in enumerate(cols)}
    eq_to_vars = [sorted([j for j in map(col.get, keys) if j is not None]) for keys in all_keys]
    n_hard = len(ode_eqs) + len(init)
    if extra:
        # keep every ODE and initial equation; drop the fixed start values that do not fit
        var_to_eqs: list[list[int]] = [[] for _ in cols]
        for e, vs in enumerate(eq_to_vars):
            for v in vs:
                var_to_eqs[v].append(e)
        _, eq_to_var_t = preferred_matching(var_to_eqs, len(all_eqs),
                                            [0] * n_hard + [1] * len(extra))
        hard_unmatched = [e for e in range(n_hard) if eq_to_var_t[e] < 0]
        if hard_unmatched:
            raise _structural_error(all_eqs, hard_unmatched,
                                    "the initial equations over-determine the initial state "
                                    "(or are structurally singular)")
        dropped = [e for e in range(n_hard, len(all_eqs)) if eq_to_var_t[e] < 0]
        for e in dropped:
            eq = all_eqs[e]
            name = eq.lhs.name if isinstance(eq.lhs, fx.Var) else "?"
            model.warnings.append(Diagnostic(
                eq.span, f"the start value of {name} is not used as an initial condition: "
                "fixed = true would over-determine the initial state (it is not a state, and "
                "the model's equations already determine it)", severity="warning"))
        if dropped:
            keep = [e for e in range(len(all_eqs)) if e not in set(dropped)]
            all_eqs = [all_eqs[e] for e in keep]
            all_keys = [all_keys[e] for e in keep]
            eq_to_vars = [eq_to_vars[e] for e in keep]
        if len(all_eqs) == len(ode_eqs):
            return
    # prefer matching the ODE unknowns; the free states take what is left
    eq_to_var, _ = preferred_matching(eq_to_vars, len(cols),
                                      [0] * (len(unknowns) + len(param_keys) + len(derived_keys))
                                      + [1] * len(candidates))
    unmatched_eqs = [k for k, v in enumerate(eq_to_var) if v < 0]
    if unmatched_eqs:
        raise _structural_error(all_eqs, unmatched_eqs,
                                "the initial equations over-determine the initial state "
                                "(or are structurally singular)")
    matched = {cols[v] for v in eq_to_var if v >= 0}
    chosen = [k for k in candidates if k in matched]
    _check_determined(free, matched, variables)
    _check_parameters_determined(init_params, matched, variables)
    model.initial_unknown_states = [_name(k) for k in chosen]
    model.initial_blocks = _sort(all_eqs, all_keys, unknowns + param_keys + derived_keys + chosen,
                                 "the initialization problem")


def _initial_derivatives(init: list[Equation], blocks: list[Block],
                         known: set[tuple[str, int]], params: set[str],
                         variables: dict[str, FlatVariable]
                         ) -> tuple[list[Equation], list[tuple[str, int]]]:
    """The equations and unknowns that give every derivative the initial
    equations use but the ODE does not compute: for der(v), the time
    derivative of the ODE block computing v (k equations, linear in the k
    derivatives of the block's unknowns), recursively for what those need."""
    computed_by = {(u.name, u.der): b for b in blocks for u in b.unknowns}
    have = set(known)
    new_eqs: list[Equation] = []
    new_keys: list[tuple[str, int]] = []

    def need(key: tuple[str, int], eq: Equation) -> None:
        name, der = key
        if key in have or der == 0 or name in params or name not in variables:
            return  # known, or not a derivative (the matching reports what is missing)
        need((name, der - 1), eq)
        block = computed_by.get((name, der - 1))
        what = fx.to_text(fx.Var(name, der))
        if block is None:
            raise MdlcError(f"{what} in this initial equation: {fx.to_text(fx.Var(name, der - 1))}"
                            " is computed by no equation of the model that could be "
                            "differentiated", eq.span, notes=(_describe(eq),))
        keys = [(u.name, u.der + 1) for u in block.unknowns]
        taken = [k for k in keys if k in have]
        if taken:
            raise MdlcError(f"{what} in this initial equation: it needs the time derivative of "
                            f"the equations computing {name}, but {_name(taken[0])} is already "
                            "computed otherwise (index reduction); write the initial equation "
                            "in terms of the states", eq.span, notes=(_describe(eq),))
        try:
            derived = [_differentiate(e, params) for e in block.equations]
        except TypeError:
            raise MdlcError(f"{what} in this initial equation: the equations computing {name} "
                            "cannot be differentiated (a function without a known derivative)",
                            eq.span, notes=tuple(_describe(e) for e in block.equations[:3])) \
                from None
        derived = [Equation(d.lhs, d.rhs, "initial", d.origin, d.span) for d in derived]
        have.update(keys)
        new_keys.extend(keys)
        new_eqs.extend(derived)
        derived_block = Block(tuple(fx.Var(*k) for k in keys), tuple(derived))
        for k in keys:
            computed_by[k] = derived_block
        for d in derived:
            for v in sorted(fx.variables(fx.sub(d.lhs, d.rhs)), key=lambda v: (v.name, v.der)):
                need((v.name, v.der), eq)

    for eq in init:
        for v in sorted(fx.variables(fx.sub(eq.lhs, eq.rhs)), key=lambda v: (v.name, v.der)):
            need((v.name, v.der), eq)
    return new_eqs, new_keys


def _initial_parameters(parameter_order: list[FlatVariable]) -> list[str]:
    """The parameters with fixed = false and the parameters whose bindings read
    them (directly or through others), in binding order; none may be structural
    (its value was needed at compile time, where only its start value exists)."""
    computed: list[str] = []
    found: set[str] = set()
    for fv in parameter_order:
        if fv.variability != "parameter":
            continue
        reads = next((v.name for v in fx.variables(fv.binding) if v.name in found), None) \
            if found and fv.binding is not None and fv.fixed is not False else None
        if fv.fixed is not False and reads is None:
            continue
        if fv.structural:
            why = "it has fixed = false" if reads is None else \
                f"it is bound to {reads}, a parameter computed at initialization"
            raise MdlcError(f"parameter {fv.name} is computed at initialization ({why}), but "
                            "its value is needed when the model is compiled (an array size, "
                            "a condition that selects equations)", fv.span)
        computed.append(fv.name)
        found.add(fv.name)
    return computed


def _check_samples(info: EventInfo, init_params: set[str]) -> None:
    """The sample instants are set up before initialization: in parameters only."""
    for smp in info.samples:
        found = sorted(v.name for part in (smp.start, smp.interval) for v in fx.variables(part)
                       if v.name in init_params)
        if found:
            raise MdlcError(f"sample(): {found[0]} is a parameter computed at initialization "
                            "(fixed = false, or bound to one), but the start and interval of a "
                            "sample must be known before it", smp.span)


def _initial_parameter_equations(model: CausalModel, init_params: list[str],
                                 variables: dict[str, FlatVariable]) -> list[Equation]:
    """`q = binding` for each parameter bound to one computed at initialization,
    and `x = start` for each fixed state whose start value reads such a
    parameter; every state whose start reads one becomes an unknown of the
    initial problem (its guess: the start value at the parameters' guesses)."""
    found = set(init_params)
    out = []
    for name in init_params:
        fv = variables[name]
        if fv.fixed is not False and fv.binding is not None:
            out.append(Equation(fx.Var(name), fv.binding, "initial",
                                f"binding of parameter {name}", fv.span))

    def guess(v: fx.Var) -> fx.Expr | None:
        if v.name not in found:
            return None
        value = variables[v.name].value
        return fx.Num(float(value) if value is not None else 0.0)
    for k, state in enumerate(model.states):
        if not any(v.name in found for v in fx.variables(state.start)):
            continue
        if state.fixed:
            out.append(Equation(fx.Var(state.name, state.der), state.start, "initial",
                                f"start value of {state.name} (fixed = true)",
                                variables[state.name].span))
        # the start value as a guess in parameters only (what the start kernel reads)
        model.states[k] = State(state.name, fx.substitute(state.start, guess), False, state.der)
    return out


def _check_parameters_determined(init_params: list[str], matched: set,
                                 variables: dict[str, FlatVariable]) -> None:
    undetermined = [n for n in init_params if (n, 0) not in matched]
    if undetermined:
        names = ", ".join(undetermined)
        raise MdlcError([Diagnostic(
            variables[undetermined[0]].span,
            f"the initial state is under-determined: parameter {names} "
            f"{'has' if len(undetermined) == 1 else 'have'} fixed = false (computed at "
            "initialization), but no initial equation determines "
            f"{'it' if len(undetermined) == 1 else 'them'}", notes=(
                "add an initial equation for it, or give it a value (fixed = true)",))])


def _check_determined(free: list[State], matched: set, variables: dict[str, FlatVariable]) -> None:
    """A state with an explicit fixed = false must be determined by the initial problem."""
    undetermined = [s for s in free if (s.name, s.der) not in matched and s.der == 0
                    and variables[s.name].fixed is False]
    if undetermined:
        names = ", ".join(s.name for s in undetermined)
        raise MdlcError([Diagnostic(
            variables[undetermined[0].name].span,
            f"the initial state is under-determined: {names} "
            f"{'has' if len(undetermined) == 1 else 'have'} fixed = false, but no initial "
            "equation determines it", notes=(
                "add an initial equation for it, or drop fixed = false to start from the "
                "start value",))])


def _start(var: FlatVariable) -> fx.Expr:
    return var.start if var.start is not None else fx.ZERO


def _parameter_order(variables: dict[str, FlatVariable]) -> list[FlatVariable]:
    """Parameters with dependencies first (bindings are evaluated in this order)."""
    params = {n: v for n, v in variables.items() if v.variability in ("parameter", "constant")}
    order: list[FlatVariable] = []
    done: set[str] = set()
    for name in params:
        stack = [(name, False)]
        while stack:
            n, expanded = stack.pop()
            if n in done:
                continue
            if expanded:
                done.add(n)
                order.append(params[n])
                continue
            stack.append((n, True))
            binding = params[n].binding
            if binding is not None:
                for v in fx.variables(binding):
                    if v.name in params and v.name not in done:
                        stack.append((v.name, False))
    return order


# ============================================================ diagnostics

def _check_unknown_names(equations: list[Equation], eq_keys: list[set[tuple[str, int]]],
                         variables: dict[str, FlatVariable]) -> None:
    for e, keys in zip(equations, eq_keys):
        for name, _ in keys:
            if name not in variables and not is_memory(name):
                raise MdlcError(f"'{name}' is not a variable of the model", e.span)


def _describe(eq: Equation) -> str:
    where = f"{eq.span}: " if eq.span and eq.span.line else ""
    return f"{where}{fx.to_text(eq.lhs)} = {fx.to_text(eq.rhs)}  [{eq.kind}, {eq.origin or 'model'}]"


def _name(key: tuple[str, int]) -> str:
    return fx.to_text(fx.Var(*key))


def _matching_error(equations, unknowns, bad_eqs, bad_vars, what: str) -> MdlcError:
    n_e, n_u = len(equations), len(unknowns)
    notes = []
    if bad_eqs:
        notes.append(f"{len(bad_eqs)} equation(s) with no unknown left to determine "
                     "(over-determined part):")
        notes += ["  " + _describe(equations[e]) for e in bad_eqs[:12]]
    if bad_vars:
        notes.append(f"{len(bad_vars)} variable(s) no equation determines (under-determined "
                     "part): " + ", ".join(_name(unknowns[v]) for v in bad_vars[:20]))
    kind = "over-determined" if n_e > n_u else "under-determined" if n_e < n_u else \
        "structurally singular"
    span = equations[bad_eqs[0]].span if bad_eqs else None
    return MdlcError([Diagnostic(span, f"{what} is {kind}: {n_e} equations for {n_u} unknowns",
                                 notes=tuple(notes))])


def _structural_error(equations, eq_ids, message: str) -> MdlcError:
    notes = tuple("  " + _describe(equations[e]) for e in eq_ids[:12] if e < len(equations))
    span = equations[eq_ids[0]].span if eq_ids and eq_ids[0] < len(equations) else None
    return MdlcError([Diagnostic(span, message, notes=notes)])
