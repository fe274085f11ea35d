"""FlatModel: the instantiated component tree, flattened (elaborate -> graph).

Everything is scalar and named by its dotted model name. Physical
connections are kept as terminal-graph data (edges, terminals, connections):
the graph stage turns them into cut-set and circuit equations. Signal
connections (RealInput/RealOutput) are already plain equations here.

What it deliberately does not contain: Kirchhoff's laws, node potentials,
any causal information.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

from .expr import Expr
from .source import Span


class ElementKind(IntEnum):
    """Edge classes of the linear-graph method, in normal-tree weight order."""

    ACROSS_DRIVER = 0  # voltage source, ground, short (current sensor)
    ACROSS_STORE = 1  # capacitor, mass, inertia, heat capacity
    DISSIPATOR = 2  # resistor, damper, conductor
    THROUGH_STORE = 3  # inductor, spring
    THROUGH_DRIVER = 4  # current source, open circuit (voltage sensor)


@dataclass(slots=True)
class FlatVariable:
    name: str  # 'R1.v', 'R[3].i'
    # 'constant' | 'parameter' | 'discrete' (changes only at events: declared
    # `discrete`, an Integer or Boolean variable, or assigned in a when-clause) | 'continuous'
    variability: str
    causality: str  # 'input' | 'output' | 'local'
    type: str  # 'Real' | 'Integer' | 'Boolean'
    span: Span
    unit: str = ""
    description: str = ""
    binding: Expr | None = None  # parameters/constants: value expression in other parameters
    value: float | None = None  # parameters/constants: value at compile time
    structural: bool = False  # parameter whose value was needed at compile time
    start: Expr | None = None  # in parameters
    fixed: bool | None = None  # None: Modelica default (false for variables)
    nominal: float | None = None
    min: float | None = None
    max: float | None = None
    is_connector_across: bool = False  # p.v of a physical terminal
    is_connector_through: bool = False  # p.i of a physical terminal
    # a value the compiler introduced (the result of an opaque function call, see
    # functions.py): solved like any variable, but not a CSV column or FMU variable
    hidden: bool = False


@dataclass(frozen=True, slots=True)
class Domain:
    """An energy domain, defined by a connector's across/flow variable pair."""

    name: str  # the connector class's qualified name, e.g. 'Electrical.Pin'
    across: str  # member name of the across variable ('v')
    through: str  # member name of the flow variable ('i')


@dataclass(frozen=True, slots=True)
class Terminal:
    name: str  # 'R1.p'
    domain: Domain
    component: str  # 'R1'
    span: Span


REFERENCE = "<reference>"  # Edge endpoint meaning the domain's datum node


@dataclass(frozen=True, slots=True)
class Edge:
    """One edge of a component's terminal graph."""

    component: str  # 'R1'
    domain: Domain
    from_terminal: str  # terminal name or REFERENCE
    to_terminal: str
    across: str  # flat variable: across = from - to
    through: str  # flat variable: flows from `from` through the element to `to`
    kind: ElementKind
    span: Span
    # for one side of a transformer-type two-port (ideal gear, ideal transformer:
    # across_1 = n*across_2, through_2 = -n*through_1), the across variable of the
    # other side: the normal tree puts exactly one side of such a pair in the tree
    partner: str = ""
    # for a store whose across (or through) is an alias of the differentiated variable (a
    # heat capacitor's `T = port.T; C*der(T) = port.Q_flow`), that variable: the state
    state: str = ""


@dataclass(frozen=True, slots=True)
class Connection:
    a: str  # terminal names
    b: str
    span: Span


@dataclass(frozen=True, slots=True)
class FlatEquation:
    lhs: Expr
    rhs: Expr
    origin: str  # 'R1' (component path) or '' for the top model
    span: Span
    kind: str = "terminal"  # 'terminal' | 'user' | 'signal' | 'initial' | 'when' | 'when initial'


@dataclass(frozen=True, slots=True)
class Experiment:
    start_time: float = 0.0
    stop_time: float = 1.0
    interval: float | None = None  # None: (stop - start) / 500
    tolerance: float = 1e-6


@dataclass(frozen=True, slots=True)
class ReplaceableChoice:
    """Which class a replaceable component (or a component of a replaceable
    class) was given: its default, or a redeclaration."""

    path: str  # the component, 'motor.winding'
    default: str  # qualified class name of the declaration
    chosen: str  # qualified class name used
    redeclared: bool
    span: Span


@dataclass(slots=True)
class FlatModel:
    name: str
    variables: dict[str, FlatVariable]  # in declaration order
    equations: list[FlatEquation]
    initial_equations: list[FlatEquation]
    terminals: dict[str, Terminal]
    edges: list[Edge]
    connections: list[Connection]
    components: list[str]  # every instantiated component path, in order
    experiment: Experiment = field(default_factory=Experiment)
    span: Span | None = None
    replaceables: list[ReplaceableChoice] = field(default_factory=list)
    # MultiBody (read by the multibody stage): (component path, class marker such as
    # 'Body', 'Revolute'), frame-to-frame connections, and the stage's report data
    # (an ir.multibody.MultiBodyInfo, None when the model has no MultiBody parts)
    multibody_parts: list[tuple[str, str]] = field(default_factory=list)
    frame_connections: list[Connection] = field(default_factory=list)
    multibody: object | None = None
    # discontinuities and discrete time (ir.events): when-clauses and asserts as
    # elaborated; the events stage fills `events` (relations, samples, memory)
    when_clauses: list = field(default_factory=list)  # ir.events.WhenClause
    assertions: list = field(default_factory=list)  # ir.events.Assertion
    events: object | None = None  # ir.events.EventInfo, set by the events stage
    # user functions called in expressions (ir.functions.FlatFunction), by qualified name
    functions: dict = field(default_factory=dict)
    # components without `branches` whose equation count breaks the MLS local balance
    # (4.7: equations = unknowns - flows of their connectors): a note for the under-
    # or over-determined error, which by itself cannot tell which component it is
    imbalanced: list[str] = field(default_factory=list)
