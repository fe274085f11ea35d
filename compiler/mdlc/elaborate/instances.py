"""The elaborator's working data: merged modifications, the instance tree and
evaluation contexts.

* Mod: a modification tree (`R(v(start = 1), each n = 2)`), merged so that
  the outer modifier wins (MLS §7.2.4); Redeclare: `redeclare T name`.
* Inst / ArrayInst: one instantiated component or an array of them; None
  stands for a disabled conditional component.
* Expanded: a class with its extends clauses resolved.
* Ctx: where an expression is evaluated (instance, lexical class, for-loop
  indices, a function's local variables).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

from ..ir import ast
from ..ir import expr as fx
from ..ir.source import Span
from ..library import ClassNode
from .values import Value

# ============================================================ modifications

@dataclass(slots=True)
class Mod:
    """A merged modification tree. `binding` is an AST expression evaluated in
    `ctx`, or an already flattened value (array modifiers split per element)."""

    binding: ast.Expr | None = None
    ctx: "Ctx | None" = None
    flat: Value | None = None
    each: bool = False
    span: Span | None = None
    sub: dict[str, "Mod"] = field(default_factory=dict)
    redeclare: "Redeclare | None" = None

    @property
    def has_binding(self) -> bool:
        return self.binding is not None or self.flat is not None


@dataclass(frozen=True)
class Redeclare:
    """`redeclare T name(...)` / `redeclare model Name = T(...)`: the element
    `name` (a replaceable component or local class) now means class T, looked
    up where the redeclaration was written (MLS §7.3)."""

    type_name: str
    lexical: ClassNode
    span: Span
    class_mod: ast.Modification | None = None  # the short class's modifiers


_NO_MOD = Mod()  # the modifier of an unmodified element: shared, so never mutated


def _mod_from_ast(m: ast.Modification | None, ctx: "Ctx") -> Mod:
    if m is None:
        return _NO_MOD
    out = Mod()
    if m.binding is not None:
        out.binding, out.ctx, out.span = m.binding, ctx, m.binding.span
    for arg in m.arguments:
        node = out
        for part in arg.name[:-1]:
            node = node.sub.setdefault(part, Mod(span=arg.span))
        inner = Mod() if arg.modification is None else _mod_from_ast(arg.modification, ctx)
        inner.each = arg.each
        inner.span = arg.span
        if isinstance(arg.redeclare, ast.Component):
            inner.redeclare = Redeclare(arg.redeclare.type_name.dotted, ctx.lexical, arg.span)
        elif isinstance(arg.redeclare, ast.ClassDef) and arg.redeclare.short is not None:
            sh = arg.redeclare.short
            inner.redeclare = Redeclare(sh.base.dotted, ctx.lexical, arg.span, sh.modification)
        last = arg.name[-1]
        node.sub[last] = _merge(node.sub[last], inner) if last in node.sub else inner
    return out


def _is_empty(m: Mod) -> bool:
    return m.binding is None and m.flat is None and not m.sub and m.redeclare is None


def _merge(outer: Mod, inner: Mod) -> Mod:
    """outer overrides inner (MLS §7.2.4)."""
    if inner is _NO_MOD or _is_empty(inner):  # `is`: the frequent case, without a call
        return outer
    if outer is _NO_MOD or _is_empty(outer):
        return inner
    res = Mod(sub=dict(inner.sub), each=outer.each or inner.each, span=outer.span or inner.span,
              redeclare=outer.redeclare or inner.redeclare)
    src = outer if outer.has_binding else inner
    res.binding, res.ctx, res.flat = src.binding, src.ctx, src.flat
    for k, m in outer.sub.items():
        res.sub[k] = _merge(m, res.sub[k]) if k in res.sub else m
    return res


# ============================================================ instances

@dataclass(eq=False, slots=True)
class Inst:
    """One instantiated component (or the top model)."""

    path: str  # flat name, '' for the top model
    cls: ClassNode | None  # None for a builtin scalar
    mod: Mod
    decl: ast.Component | None
    lexical: ClassNode | None  # scope the declaration was written in
    builtin: str | None = None  # 'Real' ... for scalar variables
    attrs: Mod | None = None  # builtin attributes (from short types and modifiers)
    prefixes: tuple = (None, None, False)  # (variability, causality, flow)
    children: "dict[str, Node] | None" = None  # by name; a dict from _init_inst on
    expanded: "Expanded | None" = None
    var: fx.Var | None = None  # a scalar variable's reference, made once on first use
    scope_ctx: "Ctx | None" = None  # the last Ctx(self, scope) made (see Elaborator._ctx)
    parent: "Inst | None" = None  # the instance this one is a component of


@dataclass(slots=True)
class ArrayInst:
    path: str
    elements: list["Node"]


Node = Union[Inst, ArrayInst, None]  # None: a disabled conditional component


@dataclass
class Expanded:
    """A class with its extends clauses resolved (cached per class)."""

    components: list[tuple[ast.Component, ClassNode]]  # declaration, its lexical scope
    equations: list[tuple[ast.Equation, ClassNode]]
    initial_equations: list[tuple[ast.Equation, ClassNode]]
    branches: list[tuple[ast.Branch, ClassNode]]
    extends_mods: list[tuple[ast.Modification, ClassNode]]  # applied in the instance's scope
    kind: str
    builtin: str | None  # a short class chain ending in Real etc.
    short_mods: list[tuple[ast.Modification, ClassNode]]  # modifiers of short definitions
    short_prefixes: tuple[str | None, str | None]  # variability, causality from short defs
    dims: list[tuple[ast.Expr, ClassNode]]
    algorithms: list[tuple[ast.Algorithm, ClassNode]] = field(default_factory=list)
    initial_algorithms: list[tuple[ast.Algorithm, ClassNode]] = field(default_factory=list)
    # component name -> (declaration, its lexical scope): the first one of `components`
    by_name: dict[str, tuple[ast.Component, ClassNode]] = field(default_factory=dict)
    # the short definitions' modifiers merged (`type Voltage = Real(unit = "V")`): they
    # are evaluated without an instance, so every variable of the type shares them
    type_attributes: Mod | None = None
    # an enumeration type (builtin 'Integer'): its literals, the class that defines them
    enumeration: tuple[str, ...] | None = None
    enum_class: ClassNode | None = None
    enum_unspecified: bool = False  # enumeration(:)

    def index_by_name(self) -> None:
        for decl, scope in self.components:
            self.by_name.setdefault(decl.name, (decl, scope))


@dataclass(slots=True)
class Ctx:
    """Where an expression is evaluated: the instance whose components it names,
    the class it was written in (for class/constant lookup) and loop indices."""

    inst: Inst | None
    lexical: ClassNode
    loop: dict[str, float] = field(default_factory=dict)
    locals: dict[str, Value] | None = None  # inside a function: its variables

    def with_loop(self, name: str, value: float) -> "Ctx":
        return Ctx(self.inst, self.lexical, {**self.loop, name: value}, self.locals)


_NOT_AN_INSTANCE = object()  # a name that is not a component (a class constant, ...)


def _flat_insts(node) -> list:
    if isinstance(node, list):
        return [x for n in node for x in _flat_insts(n)]
    if isinstance(node, ArrayInst):
        return [x for n in node.elements for x in _flat_insts(n)]
    return [node]


def _containers(nodes: list) -> list:
    """The component instances and arrays among nodes: what can have components and
    equations of its own (a variable has neither, a disabled component is None)."""
    return [n for n in nodes if isinstance(n, ArrayInst) or (n is not None and
                                                             n.expanded is not None)]
