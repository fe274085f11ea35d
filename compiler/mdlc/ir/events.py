"""Discrete-time and event parts of a model (elaborate -> events -> structure -> codegen).

A model's continuous part stays what it was: equations over continuous
unknowns. What changes only at events lives here.

Between events every relation keeps the value it had at the last event, so
the continuous part is smooth; the runtime watches each relation's
zero-crossing function and stops at its root. Values that only an event can
change are kept in *event memory*: hidden slots after the reported variables
in the model's v array, named by the functions below (their names start with
'$' so no model name can clash):

    relation_memory(k)  the value of relation k (0/1) since the last event
    sample_memory(k)    1 while the event at an instant of sample k is handled
    sample_instant_memory(k)  the last instant of sample k handled (fires once)
    when_memory(k)      when-condition element k's value at the last event
                        iteration pass (edge detection; a vector condition
                        `when {c1, c2}` has one element per entry)
    pre_memory(name)    pre(name): the value before the event (discrete
                        variables: before this event iteration)
    INITIAL_MEMORY      1 during the initialization event (initial())
    TERMINAL_MEMORY     1 while the final values are computed (terminal())

How the expressions look (all ir.expr):

* in FlatModel (from elaborate): `pre(x)` is Call('pre', (Var('x'),)),
  `sample(s, i)` Call('sample', (s, i)), `initial()` Call('initial', ()),
  `terminal()` Call('terminal', ()), `noEvent(e)` Call('noEvent', (e,));
  edge(b) and change(v) are already `b and not pre(b)`, `v <> pre(v)`.
  Relations are ir.expr.Compare.
* after the events stage: every Compare outside noEvent that depends on a
  continuous variable or on time is Var(relation_memory(k)); sample, pre,
  initial and terminal are Vars of their memory; noEvent(e) is e.

Example: `when h < 0 then reinit(v, -e*pre(v)); end when;` becomes
    relations = [Relation('<', Var('h'), Num(0))]
    whens = [WhenClause((WhenBranch($rel[0] and not $when[0] and not $initial,
             (WhenAction('reinit', 'v', -e*Var('$pre(v)')),), elements=($rel[0],)),), span)]
    when_elements = [Var('$rel[0]')]
and `when c then y = f(x); end when;` becomes the model equation
`y = if <activity> then f(x) else $pre(y)`, sorted with the others (MLS 8.3.5).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .expr import Expr
from .source import Span

INITIAL_MEMORY = "$initial"
TERMINAL_MEMORY = "$terminal"


def relation_memory(k: int) -> str:
    return f"$rel[{k}]"


def sample_memory(k: int) -> str:
    return f"$sample[{k}]"


def sample_instant_memory(k: int) -> str:
    """The last instant of sample k that an event handled (so two events
    within the time tolerance of one instant, e.g. a time event and a state
    event, fire a sample's when-clauses once)."""
    return f"$sample_at[{k}]"


def when_memory(k: int) -> str:
    return f"$when[{k}]"


def pre_memory(name: str) -> str:
    return f"$pre({name})"


def is_memory(name: str) -> bool:
    return name.startswith("$")


@dataclass(frozen=True, slots=True)
class WhenAction:
    """One equation or statement of a when-branch, done when the branch fires.

    kind 'assign':    target := value (a discrete variable)
    kind 'reinit':    the state target jumps to value
    kind 'assert':    value is the condition; message is shown when it is false
                      (level 'error' stops the run, 'warning' only reports)
    kind 'terminate': stop the run cleanly after this event (message says why)
    """

    kind: str
    target: str = ""
    value: Expr | None = None
    message: str = ""
    level: str = "error"
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class WhenBranch:
    """One branch. From elaborate: `condition` is the 'or' of the condition's
    elements, `elements` the entries of a vector condition (empty: condition
    is the only one). After the events stage: `condition` is the branch's
    activity in an event iteration pass (an element became true, no earlier
    branch of the clause is active), over event memory; `elements` lists the
    rewritten elements, whose values EventInfo.when_elements keeps."""

    condition: Expr
    actions: tuple[WhenAction, ...]
    span: Span | None = None
    elements: tuple[Expr, ...] = ()


@dataclass(frozen=True, slots=True)
class WhenClause:
    """`when c1 then ... elsewhen c2 then ... end when`: at an event the first
    branch whose condition became true fires; the others do not."""

    branches: tuple[WhenBranch, ...]
    origin: str  # component path, '' for the top model
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class Assertion:
    """`assert(condition, message, level)` outside when-clauses: checked at
    every accepted step and at events."""

    condition: Expr
    message: str
    level: str  # 'error' | 'warning'
    origin: str
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class Relation:
    """A relation watched for zero crossings: left op right, crossing function
    left - right (for == and <> as well)."""

    op: str  # '<', '<=', '>', '>=', '==', '<>'
    left: Expr
    right: Expr
    span: Span | None = None  # where it is written (for event messages)
    text: str = ""  # the relation as model text


@dataclass(frozen=True, slots=True)
class Sample:
    """sample(start, interval): time events at start + k*interval, k = 0, 1, ..."""

    start: Expr  # in parameters
    interval: Expr
    span: Span | None = None


@dataclass(slots=True)
class EventInfo:
    """What the events stage found (FlatModel.events, CausalModel.events)."""

    relations: list[Relation] = field(default_factory=list)
    samples: list[Sample] = field(default_factory=list)
    # when-clauses with their conditions and values rewritten to event memory;
    # their equations (assign actions) have become model equations (events stage)
    whens: list[WhenClause] = field(default_factory=list)
    assertions: list[Assertion] = field(default_factory=list)
    # discrete variables assigned by when-clauses (known to the continuous part)
    when_assigned: list[str] = field(default_factory=list)
    # variables with a pre_memory slot (every discrete variable, and any variable in pre())
    pre_variables: list[str] = field(default_factory=list)
    # every when-condition element, clause by clause; element k has when_memory(k)
    when_elements: list[Expr] = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return not (self.relations or self.samples or self.whens or self.assertions)
