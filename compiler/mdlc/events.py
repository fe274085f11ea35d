"""events: FlatModel -> FlatModel with `.events` (an ir.events.EventInfo).

Modelica semantics (MLS ch. 8): between events every relation keeps the
value it had at the last event, so the continuous part stays smooth and the
runtime can integrate it; at an event the relations take their live values.
This stage makes that explicit in the expressions: every relation that can
change in time is replaced by a hidden memory variable the generated event
iteration updates, and the event operators by their memory slots:

    x > 0                    ->  $rel[k]        (identical relations share k)
    sample(s, i)             ->  $sample[k]
    pre(x)                   ->  $pre(x)
    initial(), terminal()    ->  $initial, $terminal
    noEvent(e)               ->  e              (its relations stay live)

It is applied to the equations, initial equations, when-clauses (conditions
and actions) and assertions. A relation on parameters only stays as it is
(it cannot change during a run). Relations are numbered in order of
appearance: equations, initial equations, when-clauses, assertions.

Example: `der(v) = if v > 0 then -1 else 1` becomes
`der(v) = if $rel[0] then -1 else 1` with relations = [v > 0].

What it leaves to later stages: which variables are states (a reinit target
must be one: checked by structure), the memory layout in v (structure lists
it in CausalModel.memory), the event iteration itself (codegen).
"""
from __future__ import annotations

from dataclasses import replace

from .ir import expr as fx
from .ir.events import (INITIAL_MEMORY, TERMINAL_MEMORY, Assertion, EventInfo, Relation, Sample,
                        WhenAction, WhenBranch, WhenClause, pre_memory, relation_memory,
                        sample_memory, when_memory)
from .ir.flat import FlatEquation, FlatModel
from .ir.source import MdlcError, Span

_EVENT_CALLS = frozenset({"pre", "sample", "initial", "terminal", "noEvent"})


def events(flat: FlatModel) -> FlatModel:
    """The model with its event parts made explicit; flat.events is None for
    a model without relations, event operators, when-clauses or asserts."""
    known = {n for n, v in flat.variables.items() if v.variability in ("parameter", "constant")}
    rw = _Rewriter(flat, known)
    equations = [rw.equation(e) for e in flat.equations]
    initial = [rw.equation(e) for e in flat.initial_equations]
    whens = [rw.when_clause(w) for w in flat.when_clauses]
    assertions = [rw.assertion(a) for a in flat.assertions]
    info = rw.info
    info.assertions = assertions
    info.when_assigned = _when_assigned(flat, whens)
    info.whens, info.when_elements, when_equations = _when_equations(whens)
    discrete = [n for n, v in flat.variables.items() if v.variability == "discrete"]
    info.pre_variables = discrete + [n for n in rw.pre_seen if n not in set(discrete)]
    info.pre_variables += [n for n in info.when_assigned if n not in set(info.pre_variables)]
    if info.empty and not info.pre_variables:
        return flat
    return replace(flat, equations=equations + when_equations, initial_equations=initial,
                   events=info)


def _when_equations(whens: list[WhenClause]) -> tuple[list[WhenClause], list[fx.Expr],
                                                      list[FlatEquation]]:
    """The when-clauses as the event iteration evaluates them (MLS 8.3.5, 8.6).

    A branch is active in a pass of the event iteration when one element of its
    condition became true (is true now, was false in the previous pass: memory
    $when[k]) and no earlier branch of its clause is active. At the initialization
    only an element `initial()` can become true; any other element's value there
    is its value before the first event.

    Each assigned variable gets the model equation
    `d = if active_1 then value_1 elseif ... else pre(d)`, so the when-equations
    are sorted and solved with the continuous ones in every pass: a value computed
    in one clause is seen by the others, and by reinit, at the same event instant.
    Returned: the clauses with each condition replaced by its activity and the
    assign actions removed, every element (in $when order), the equations (kind
    'when initial' for a variable a branch may assign at the initialization,
    else 'when': then it is d = pre(d) there)."""
    elements: list[fx.Expr] = []
    clauses = []
    equations = []
    for clause in whens:
        earlier: fx.Expr | None = None  # some earlier branch of this clause is active
        branches = []
        values: dict[str, list[tuple[fx.Expr, fx.Expr, Span | None]]] = {}
        at_initialization: set[str] = set()  # targets of a branch that may fire there
        for branch in clause.branches:
            parts = branch.elements or (branch.condition,)
            rising: fx.Expr | None = None
            for part in parts:
                memory = fx.Var(when_memory(len(elements)))
                elements.append(part)
                term: fx.Expr = fx.Logic("and", part, fx.Not(memory))
                if not _fires_at_initialization(part):
                    term = fx.Logic("and", term, fx.Not(fx.Var(INITIAL_MEMORY)))
                rising = term if rising is None else fx.Logic("or", rising, term)
            assert rising is not None
            active = rising if earlier is None else fx.Logic("and", rising, fx.Not(earlier))
            earlier = rising if earlier is None else fx.Logic("or", earlier, rising)
            may_fire = any(_fires_at_initialization(p) for p in parts)
            for action in branch.actions:
                if action.kind == "assign":
                    assert action.value is not None
                    if may_fire:
                        at_initialization.add(action.target)
                    values.setdefault(action.target, []).append(
                        (active, action.value, action.span or branch.span or clause.span))
            kept = tuple(a for a in branch.actions if a.kind != "assign")
            branches.append(WhenBranch(active, kept, branch.span, tuple(parts)))
        clauses.append(WhenClause(tuple(branches), clause.origin, clause.span))
        for target, cases in values.items():
            value: fx.Expr = fx.Var(pre_memory(target))
            for active, case, _ in reversed(cases):
                value = fx.If(active, case, value)
            span = cases[0][2] or clause.span
            kind = "when initial" if target in at_initialization else "when"
            equations.append(FlatEquation(fx.Var(target), value, clause.origin, span, kind))
    return clauses, elements, equations


def _fires_at_initialization(element: fx.Expr) -> bool:
    """Only `initial()` itself (MLS 8.6: `when initial()`, `when {..., initial(),
    ...}`; not foo(initial()) or `initial() and c`) can become true at the
    initialization. (A sample() instant at the start time fires right after it,
    at the same instant.)"""
    return element == fx.Var(INITIAL_MEMORY)


def _when_assigned(flat: FlatModel, whens: list[WhenClause]) -> list[str]:
    """Targets of 'assign' actions, in order; one when-clause per variable."""
    owner: dict[str, WhenClause] = {}
    for clause in whens:
        for branch in clause.branches:
            for action in branch.actions:
                span = action.span or branch.span or clause.span
                if action.kind in ("assign", "reinit"):
                    var = flat.variables.get(action.target)
                    if var is None:
                        raise MdlcError(f"'{action.target}' is not a variable of the model", span)
                    if var.variability in ("parameter", "constant"):
                        raise MdlcError(f"{var.variability} {action.target} cannot be assigned "
                                        "in a when-clause", span)
                if action.kind == "reinit" and flat.variables[action.target].variability != \
                        "continuous":
                    raise MdlcError(f"reinit({action.target}): only a continuous state can be "
                                    "reinitialized", span)
                if action.kind != "assign":
                    continue
                first = owner.setdefault(action.target, clause)
                if first is not clause:
                    where = f" (first at {first.span})" if first.span else ""
                    raise MdlcError(f"{action.target} is assigned in two when-clauses{where}; "
                                    "a variable may be assigned by one when-clause only", span)
    return list(owner)


def _has_event_parts(e: fx.Expr) -> bool:
    """Does e contain a relation or an event operator? One walk by type (a hot
    path: every equation of the model)."""
    stack = [e]
    pop, push = stack.pop, stack.append
    while stack:
        n = pop()
        t = type(n)
        if t is fx.Var or t is fx.Num:
            continue
        if t is fx.BinOp:
            push(n.left)  # type: ignore[union-attr]
            push(n.right)  # type: ignore[union-attr]
        elif t is fx.Neg:
            push(n.operand)  # type: ignore[union-attr]
        elif t is fx.Compare:
            return True
        elif t is fx.Call:
            if n.func in _EVENT_CALLS:  # type: ignore[union-attr]
                return True
            stack.extend(n.args)  # type: ignore[union-attr]
        else:
            stack.extend(fx.children(n))
    return False


class _Rewriter:
    def __init__(self, flat: FlatModel, known: set[str]):
        self.flat = flat
        self.known = known  # parameter and constant names
        self.info = EventInfo()
        self._relations: dict[tuple[str, fx.Expr, fx.Expr], int] = {}
        self._samples: dict[tuple[fx.Expr, fx.Expr], int] = {}
        self.pre_seen: list[str] = []

    # ---- the model's parts

    def equation(self, eq: FlatEquation) -> FlatEquation:
        lhs, rhs = self.expr(eq.lhs, eq.span), self.expr(eq.rhs, eq.span)
        return eq if (lhs is eq.lhs and rhs is eq.rhs) else replace(eq, lhs=lhs, rhs=rhs)

    def when_clause(self, clause: WhenClause) -> WhenClause:
        branches = []
        for branch in clause.branches:
            span = branch.span or clause.span
            condition = self.expr(branch.condition, span)
            elements = tuple(self.expr(e, span) for e in branch.elements)
            actions = tuple(self._action(a, a.span or span) for a in branch.actions)
            branches.append(WhenBranch(condition, actions, branch.span, elements))
        return WhenClause(tuple(branches), clause.origin, clause.span)

    def _action(self, action: WhenAction, span: Span | None) -> WhenAction:
        if action.value is None:
            return action
        return replace(action, value=self.expr(action.value, span))

    def assertion(self, a: Assertion) -> Assertion:
        return replace(a, condition=self.expr(a.condition, a.span))

    # ---- expressions

    def expr(self, e: fx.Expr, span: Span | None) -> fx.Expr:
        if not _has_event_parts(e):
            return e  # the common case: nothing to rewrite, keep the very same object
        return self._rewrite(e, span, False)

    def _rewrite(self, e: fx.Expr, span: Span | None, no_event: bool) -> fx.Expr:
        if isinstance(e, fx.Call) and e.func in _EVENT_CALLS:
            return self._event_call(e, span, no_event)
        kids = fx.children(e)
        if not kids:
            return e
        new = tuple(self._rewrite(k, span, no_event) for k in kids)
        out = e if new == kids else fx.rebuild(e, new)
        if isinstance(e, fx.Compare) and not no_event and self._varies(out):
            assert isinstance(out, fx.Compare)
            return fx.Var(relation_memory(self._relation(out, e, span)))
        return out

    def _event_call(self, e: fx.Call, span: Span | None, no_event: bool) -> fx.Expr:
        if e.func == "noEvent":
            return self._rewrite(e.args[0], span, True)
        if e.func == "initial":
            return fx.Var(INITIAL_MEMORY)
        if e.func == "terminal":
            return fx.Var(TERMINAL_MEMORY)
        if e.func == "pre":
            arg = e.args[0] if len(e.args) == 1 else None
            if not isinstance(arg, fx.Var) or arg.der or arg.name not in self.flat.variables:
                raise MdlcError("pre() takes one variable of the model", span)
            if arg.name in self.known:
                return arg  # pre of a parameter is the parameter
            if arg.name not in self.pre_seen:
                self.pre_seen.append(arg.name)
            return fx.Var(pre_memory(arg.name))
        # sample(start, interval): both in parameters
        if len(e.args) != 2:
            raise MdlcError("sample() takes two arguments: sample(start, interval)", span)
        start, interval = e.args
        for part in (start, interval):
            if fx.depends_on_time(part) or any(v.name not in self.known
                                               for v in fx.variables(part)):
                raise MdlcError(f"sample({fx.to_text(start)}, {fx.to_text(interval)}): start and "
                                "interval must be parameter expressions", span)
        key = (start, interval)
        if key not in self._samples:
            self._samples[key] = len(self.info.samples)
            self.info.samples.append(Sample(start, interval, span))
        return fx.Var(sample_memory(self._samples[key]))

    def _varies(self, e: fx.Expr) -> bool:
        """e can change during a run: it reads time or a non-parameter."""
        return fx.depends_on_time(e) or any(v.name not in self.known for v in fx.variables(e))

    def _relation(self, rel: fx.Compare, original: fx.Compare, span: Span | None) -> int:
        key = (rel.op, rel.left, rel.right)
        k = self._relations.get(key)
        if k is None:
            k = self._relations[key] = len(self.info.relations)
            self.info.relations.append(Relation(rel.op, rel.left, rel.right, span,
                                                fx.to_text(original)))
        return k
