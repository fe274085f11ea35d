"""AST: the parsed .mdl text, before any name lookup (syntax -> elaborate).

Every node keeps the `Span` of the text it came from. Nodes are named after
the grammar productions they come from. Nothing here is resolved: names are
as written, modifiers are as written, arrays are not expanded.

Example: `Resistor R1(R=10) "load";` becomes
    Component(name="R1", type_name=NameRef((NamePart("Resistor"),)),
              modification=Modification((ModArg(("R",), Modification((), Number(10))),)),
              description="load", ...)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

from .source import Span

# ---------------------------------------------------------------- expressions


@dataclass(frozen=True, slots=True)
class Number:
    value: float | int  # int when written without '.', 'e' (is_integer is True)
    is_integer: bool
    span: Span


@dataclass(frozen=True, slots=True)
class StringLit:
    value: str  # escapes already decoded
    span: Span


@dataclass(frozen=True, slots=True)
class BoolLit:
    value: bool
    span: Span


@dataclass(frozen=True, slots=True)
class NamePart:
    ident: str
    subscripts: tuple["Expr", ...] = ()  # a[1, 2] -> two subscripts; ':' is Colon


@dataclass(frozen=True, slots=True)
class NameRef:
    """A component reference `a.b[i].c`; `time` is NameRef(("time",))."""

    parts: tuple[NamePart, ...]
    span: Span
    is_global: bool = False  # written with a leading '.': looked up from the top (MLS 5.3.3)

    @property
    def dotted(self) -> str:  # the name without subscripts, 'a.b.c'
        return ".".join(p.ident for p in self.parts)


@dataclass(frozen=True, slots=True)
class Colon:  # ':' as a subscript (all elements)
    span: Span


@dataclass(frozen=True, slots=True)
class EndMarker:  # 'end' inside a subscript
    span: Span


@dataclass(frozen=True, slots=True)
class Unary:
    op: str  # '-', '+', 'not'
    operand: "Expr"
    span: Span


@dataclass(frozen=True, slots=True)
class Binary:
    # '+', '-', '*', '/', '^', '.+', '.-', '.*', './', '.^',
    # '<', '<=', '>', '>=', '==', '<>', 'and', 'or'
    op: str
    left: "Expr"
    right: "Expr"
    span: Span


@dataclass(frozen=True, slots=True)
class Call:
    """`f(a, b, name=c)`: der, sin, size, sum, ... (also `initial()`)."""

    func: NameRef
    args: tuple["Expr", ...]
    named_args: tuple[tuple[str, "Expr"], ...]
    span: Span


@dataclass(frozen=True, slots=True)
class ForIndex:
    name: str
    range: "Expr | None"  # None: range deduced from use (not supported by elaborate)
    span: Span


@dataclass(frozen=True, slots=True)
class ArrayLit:  # {1, 2, 3}
    elements: tuple["Expr", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class ArrayComp:  # {1/i for i in 1:N}
    element: "Expr"
    iterators: tuple[ForIndex, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class MatrixLit:  # [1, 2; 3, 4]: rows of expressions
    rows: tuple[tuple["Expr", ...], ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Range:  # start:stop or start:step:stop
    start: "Expr"
    step: "Expr | None"
    stop: "Expr"
    span: Span


@dataclass(frozen=True, slots=True)
class IfExpr:  # if c1 then e1 elseif c2 then e2 else e3
    branches: tuple[tuple["Expr", "Expr"], ...]  # (condition, value) pairs
    else_value: "Expr"
    span: Span


@dataclass(frozen=True, slots=True)
class FunctionPartial:  # `function f(k = 2)` passed as an argument (MLS 12.4.2.1)
    func: NameRef
    named_args: tuple[tuple[str, "Expr"], ...]
    span: Span


Expr = Union[Number, StringLit, BoolLit, NameRef, Colon, EndMarker, Unary, Binary, Call,
             ArrayLit, ArrayComp, MatrixLit, Range, IfExpr, FunctionPartial]

# ---------------------------------------------------------------- modifications


@dataclass(frozen=True, slots=True)
class Modification:
    """`(arg, arg, ...) = binding`; either part may be missing."""

    arguments: tuple["ModArg", ...]
    binding: Expr | None
    span: Span


@dataclass(frozen=True, slots=True)
class ModArg:
    """One argument `each final name.sub(mods) = value "descr"`."""

    name: tuple[str, ...]  # dotted path as written: ('R',) or ('v', 'start')
    modification: Modification | None  # None for a bare name (rare)
    each: bool
    final: bool
    span: Span
    # `redeclare Type name(mods)` or `redeclare model Name = Other`: the new
    # declaration; name is then (its name,) and modification its modification
    redeclare: "Component | ClassDef | None" = None


# ---------------------------------------------------------------- declarations


@dataclass(frozen=True, slots=True)
class Annotation:
    modification: Modification  # kept raw; elaborate reads experiment(...) only
    span: Span


@dataclass(frozen=True, slots=True)
class Component:
    """A component declaration; `Real a[3], b;` becomes two Components."""

    name: str
    type_name: NameRef
    variability: str | None  # 'parameter' | 'constant' | 'discrete' | None
    causality: str | None  # 'input' | 'output' | None
    flow: bool
    stream: bool
    dims: tuple[Expr, ...]  # type dims first, then name dims: Real[2] x[3] -> (2, 3)
    modification: Modification | None
    condition: Expr | None  # `if cond` of a conditional component
    description: str
    annotation: Annotation | None
    protected: bool
    final: bool
    inner_outer: str | None  # 'inner' | 'outer' | 'inner outer' | None
    span: Span
    replaceable: bool = False
    constrainedby: "Constraint | None" = None  # `constrainedby C(mods)` of a replaceable


@dataclass(frozen=True, slots=True)
class Constraint:
    """`constrainedby Base(mods)`: what any redeclaration must provide (MLS §7.3.2)."""

    base: NameRef
    modification: Modification | None
    span: Span


@dataclass(frozen=True, slots=True)
class Extends:
    base: NameRef
    modification: Modification | None
    span: Span


@dataclass(frozen=True, slots=True)
class Import:
    path: tuple[str, ...]  # import A.B.C; -> ('A', 'B', 'C')
    alias: str | None  # import X = A.B;
    wildcard: bool  # import A.B.*;
    span: Span


# ---------------------------------------------------------------- equations


@dataclass(frozen=True, slots=True)
class SimpleEquation:  # lhs = rhs
    lhs: Expr
    rhs: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class ConnectEquation:  # connect(a, b)
    a: NameRef
    b: NameRef
    span: Span


@dataclass(frozen=True, slots=True)
class ForEquation:  # for i in 1:N, j in 1:M loop ... end for
    indices: tuple[ForIndex, ...]
    body: tuple["Equation", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class IfEquation:  # if c then ... elseif c2 then ... else ... end if
    branches: tuple[tuple[Expr, tuple["Equation", ...]], ...]
    else_body: tuple["Equation", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class WhenEquation:  # when c then ... elsewhen c2 then ... end when
    branches: tuple[tuple[Expr, tuple["Equation", ...]], ...]
    span: Span


@dataclass(frozen=True, slots=True)
class TupleEquation:  # (a, , c) = f(x): the outputs of one call; an empty slot is None
    targets: tuple[Expr | None, ...]
    call: Call
    span: Span


@dataclass(frozen=True, slots=True)
class CallEquation:  # assert(...), reinit(...), terminate(...) as a statement
    call: Call
    span: Span


Equation = Union[SimpleEquation, ConnectEquation, ForEquation, IfEquation, WhenEquation,
                 CallEquation, TupleEquation]

# ---------------------------------------------------------------- statements (algorithm sections)


@dataclass(frozen=True, slots=True)
class AssignStatement:  # target := value
    target: NameRef
    value: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class TupleAssignStatement:  # (a, , b) := f(x); an empty slot is None
    targets: tuple[NameRef | None, ...]
    call: Call
    span: Span


@dataclass(frozen=True, slots=True)
class CallStatement:  # assert(...), terminate(...), reinit(...), f(x)
    call: Call
    span: Span


@dataclass(frozen=True, slots=True)
class IfStatement:  # if c then ... elseif c2 then ... else ... end if
    branches: tuple[tuple[Expr, tuple["Statement", ...]], ...]
    else_body: tuple["Statement", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class ForStatement:  # for i in 1:N loop ... end for
    indices: tuple[ForIndex, ...]
    body: tuple["Statement", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class WhileStatement:  # while c loop ... end while
    condition: Expr
    body: tuple["Statement", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class WhenStatement:  # when c then ... elsewhen c2 then ... end when
    branches: tuple[tuple[Expr, tuple["Statement", ...]], ...]
    span: Span


@dataclass(frozen=True, slots=True)
class BreakStatement:
    span: Span


@dataclass(frozen=True, slots=True)
class ReturnStatement:
    span: Span


Statement = Union[AssignStatement, TupleAssignStatement, CallStatement, IfStatement,
                  ForStatement, WhileStatement, WhenStatement, BreakStatement, ReturnStatement]


@dataclass(frozen=True, slots=True)
class Algorithm:
    """One `algorithm` section: its statements run in order, as one block."""

    statements: tuple[Statement, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class ExternalClause:
    """`external "C" y = c_name(u, k) annotation(Library = "m");` of a function.
    function is None when no call is written (then the defaults apply)."""

    language: str  # 'C' when not written
    output: NameRef | None
    function: NameRef | None
    args: tuple[Expr, ...]
    annotation: Annotation | None
    span: Span

# ---------------------------------------------------------------- terminal graph


@dataclass(frozen=True, slots=True)
class Branch:
    """One edge of a component's terminal graph, in a `branches` section:

        v, i : p -> n;           across v = p - n, through i from p through the element to n
        s, f : flange -> reference;   'reference' is the domain's datum node

    `across` and `through` name variables of the component; the terminals
    name connectors (or `reference`).
    """

    across: NameRef
    through: NameRef
    from_terminal: NameRef | None  # None means the domain's reference node
    to_terminal: NameRef | None
    span: Span


# ---------------------------------------------------------------- classes


@dataclass(frozen=True, slots=True)
class ShortClass:
    """`type Voltage = Real(unit="V")` or `connector PositivePin = Pin;`."""

    base: NameRef
    dims: tuple[Expr, ...]
    modification: Modification | None
    variability: str | None  # prefixes allowed in a short definition
    causality: str | None
    enumeration: "Enumeration | None" = None  # `type E = enumeration(a, b)`: base is 'enumeration'
    # `function df = der(f, x, y)`: base is f, derivative_of the inputs ('x', 'y')
    derivative_of: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class EnumLiteral:
    name: str
    description: str
    span: Span


@dataclass(frozen=True, slots=True)
class Enumeration:
    """The literals of `enumeration(a "doc", b)`; `enumeration(:)` is unspecified."""

    literals: tuple[EnumLiteral, ...]
    unspecified: bool
    span: Span


@dataclass(frozen=True, slots=True)
class ClassDef:
    name: str
    # 'model' | 'block' | 'connector' | 'package' | 'type' | 'record' | 'function' | 'class'
    # | 'operator'
    kind: str
    partial: bool
    encapsulated: bool
    description: str
    components: tuple[Component, ...]
    extends: tuple[Extends, ...]
    imports: tuple[Import, ...]
    classes: tuple["ClassDef", ...]  # nested class definitions
    equations: tuple[Equation, ...]
    initial_equations: tuple[Equation, ...]
    branches: tuple[Branch, ...]
    annotation: Annotation | None
    short: ShortClass | None  # set for short class definitions (then most fields are empty)
    span: Span
    end_name: str | None = None  # name after 'end'; syntax checks it matches
    # 'expandable' (kind 'connector') or 'operator' (kind 'record'); None otherwise
    kind_qualifier: str | None = None
    replaceable: bool = False  # `replaceable model W = Ideal constrainedby Partial`
    constrainedby: Constraint | None = None
    algorithms: tuple[Algorithm, ...] = ()
    initial_algorithms: tuple[Algorithm, ...] = ()
    external: ExternalClause | None = None  # functions only
    purity: str | None = None  # 'pure' | 'impure' (functions) as written
    # `model extends Base(mods) ... end Base` (MLS 7.3.4): extends[0] is the inherited Base
    class_extends: bool = False


@dataclass(frozen=True, slots=True)
class StoredDefinition:
    """One .mdl file."""

    path: str
    within: tuple[str, ...] | None  # `within A.B;` -> ('A', 'B')
    classes: tuple[ClassDef, ...]
    span: Span = field(default=None)  # type: ignore[assignment]
