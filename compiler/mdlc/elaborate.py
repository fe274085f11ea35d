"""elaborate: ir.ast (in a Library) -> ir.flat.FlatModel.

Responsible for: instantiating the component tree of one model (MLS §5, §7):
name lookup, extends with modifiers, modifier merging (outer wins), short
type classes, component arrays and array modifiers (`each`), conditional
components, for-loops and parameter-conditioned if-equations, evaluation of
structural parameters, and flattening every expression to scalar ir.expr
with dotted names ('R[3].i'). Physical connections and each component's
terminal-graph edges are recorded for the graph stage; signal connections
become equations here.

Left to later stages: Kirchhoff's laws (graph/normaltree), causality
(structure), everything numeric at run time.

Instances are created lazily on first reference, so declarations may be
used before they appear (a modifier naming a parameter declared later).
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from typing import Union

from .ir import ast
from .ir import expr as fx
from .ir import functions as ff
from .ir.events import Assertion, WhenAction, WhenBranch, WhenClause
from .ir.flat import (REFERENCE, Connection, Domain, Edge, ElementKind, Experiment,
                      FlatEquation, FlatModel, FlatVariable, ReplaceableChoice,
                      Terminal)
from .ir.source import MdlcError, Span
from .library import BUILTIN_TYPES, ClassNode, Library
from .structure.matching import maximum_matching

Value = Union[fx.Expr, list]  # a scalar expression or a (nested) list of them

_PARAMETRIC = ("parameter", "constant")

ATTRIBUTES = {"start", "fixed", "unit", "min", "max", "nominal", "quantity", "displayUnit",
              "stateSelect", "unbounded"}


# ============================================================ modifications

@dataclass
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


def _mod_from_ast(m: ast.Modification | None, ctx: "Ctx") -> Mod:
    out = Mod()
    if m is None:
        return out
    if m.binding is not None:
        out.binding, out.ctx, out.span = m.binding, ctx, m.binding.span
    for arg in m.arguments:
        node = out
        for part in arg.name[:-1]:
            node = node.sub.setdefault(part, Mod(span=arg.span))
        inner = _mod_from_ast(arg.modification, ctx)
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


def _merge(outer: Mod, inner: Mod) -> Mod:
    """outer overrides inner (MLS §7.2.4)."""
    if not inner.has_binding and not inner.sub and inner.redeclare is None:
        return outer
    if not outer.has_binding and not outer.sub and outer.redeclare is None:
        return inner
    res = Mod(sub=dict(inner.sub), each=outer.each or inner.each, span=outer.span or inner.span,
              redeclare=outer.redeclare or inner.redeclare)
    src = outer if outer.has_binding else inner
    res.binding, res.ctx, res.flat = src.binding, src.ctx, src.flat
    for k, m in outer.sub.items():
        res.sub[k] = _merge(m, res.sub[k]) if k in res.sub else m
    return res


# ============================================================ instances

@dataclass(eq=False)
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
    children: dict[str, "Node"] = field(default_factory=dict)
    expanded: "Expanded | None" = None
    pending: set[str] = field(default_factory=set)  # children being instantiated (cycles)


@dataclass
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


@dataclass
class Ctx:
    """Where an expression is evaluated: the instance whose components it names,
    the class it was written in (for class/constant lookup) and loop indices."""

    inst: Inst | None
    lexical: ClassNode
    loop: dict[str, float] = field(default_factory=dict)
    locals: dict[str, Value] | None = None  # inside a function: its variables

    def with_loop(self, name: str, value: float) -> "Ctx":
        return Ctx(self.inst, self.lexical, {**self.loop, name: value}, self.locals)


# ============================================================ the elaborator

def elaborate(library: Library, model_name: str, span: Span | None = None,
              redeclare: dict[str, str] | None = None) -> FlatModel:
    """`redeclare` maps element paths ('motor.winding') to class names, as if
    the top model were modified with `motor(redeclare Class winding)`."""
    return _Elaborator(library).run(model_name, span, redeclare or {})


class _Elaborator:
    def __init__(self, library: Library) -> None:
        self.lib = library
        self.expanded: dict[int, Expanded] = {}
        self.variables: dict[str, FlatVariable] = {}
        self.terminals: dict[str, Terminal] = {}
        self.edges: list[Edge] = []
        self.connections: list[Connection] = []
        self.equations: list[FlatEquation] = []
        self.initial_equations: list[FlatEquation] = []
        self.components: list[str] = []
        self.values: dict[str, float] = {}  # evaluated parameters
        self.evaluating: set[str] = set()
        self.domains: dict[str, Domain] = {}
        self.binding_equations: dict[str, list[FlatEquation]] = {}
        self.connector_domain: dict[int, Domain | None] = {}
        self.choices: list[ReplaceableChoice] = []
        # signal connections for the causality check: (var a, var b, scope, span), where
        # scope is the path of the component whose equation section has the connect
        self.signal_links: list[tuple[str, str, str, Span]] = []
        self.component_spans: dict[str, Span] = {}
        # MultiBody: (component path, marker) of classes annotated __mdlc_multibody, and
        # connections of frame connectors (no energy domain: read by the multibody stage)
        self.multibody_parts: list[tuple[str, str]] = []
        self.frame_connections: list[Connection] = []
        # events (ir.events) and user functions (ir.functions)
        self.when_clauses: list[WhenClause] = []
        self.assertions: list[Assertion] = []
        self.functions: dict[str, ff.FlatFunction] = {}
        self.functions_pending: set[str] = set()  # being elaborated (recursion check)
        self.signatures: dict[str, _Signature] = {}

    # ------------------------------------------------------------ driver

    def run(self, model_name: str, span: Span | None, redeclare: dict[str, str]) -> FlatModel:
        cls = self.lib.lookup(model_name, self.lib.root, span)
        if cls.ast.kind == "package":
            raise MdlcError(f"'{cls.qualified}' is a package, not a model", cls.ast.span)
        if cls.ast.partial:
            raise MdlcError(f"'{cls.qualified}' is partial and cannot be simulated", cls.ast.span)
        top_mod = Mod()
        for path, class_name in redeclare.items():
            node = top_mod
            for part in path.split("."):
                node = node.sub.setdefault(part, Mod())
            node.redeclare = Redeclare(class_name, cls, Span("<command line>", 0, 0))
        top = Inst("", cls, top_mod, None, cls.parent)
        self._init_inst(top)
        self._instantiate_all(top)
        self._equations_of(top)
        self._check_signals()
        self._mark_when_assigned()
        for name, var in self.variables.items():
            if var.variability in _PARAMETRIC:
                self.param_value(name, var.span)  # every parameter's value at compile time
        experiment = self._experiment(cls)
        return FlatModel(name=cls.qualified, variables=self.variables, equations=self.equations,
                         initial_equations=self.initial_equations, terminals=self.terminals,
                         edges=self.edges, connections=self.connections,
                         components=self.components, experiment=experiment, span=cls.ast.span,
                         replaceables=self.choices, multibody_parts=self.multibody_parts,
                         frame_connections=self.frame_connections,
                         when_clauses=self.when_clauses, assertions=self.assertions,
                         functions=self.functions)

    def _mark_when_assigned(self) -> None:
        """A variable assigned in a when-clause changes only at events: discrete."""
        for clause in self.when_clauses:
            for branch in clause.branches:
                for action in branch.actions:
                    if action.kind != "assign":
                        continue
                    var = self.variables[action.target]
                    if var.variability == "continuous":
                        var.variability = "discrete"
                        if var.start is None:
                            var.start = fx.ZERO

    # ------------------------------------------------------------ classes

    def expand(self, cls: ClassNode) -> Expanded:
        key = id(cls)
        if key in self.expanded:
            return self.expanded[key]
        self.expanded[key] = None  # type: ignore[assignment]  # cycle marker
        cd = cls.ast
        exp = Expanded([], [], [], [], [], cd.kind, None, [], (None, None), [])
        if cd.short is not None:
            sh = cd.short
            if sh.base.dotted in BUILTIN_TYPES:
                exp.builtin = sh.base.dotted
            else:
                base = self.lib.lookup(sh.base.dotted, cls.parent or self.lib.root, sh.base.span)
                b = self._expand_checked(base, sh.base.span)
                exp.components, exp.equations = list(b.components), list(b.equations)
                exp.initial_equations, exp.branches = list(b.initial_equations), list(b.branches)
                exp.algorithms = list(b.algorithms)
                exp.initial_algorithms = list(b.initial_algorithms)
                exp.extends_mods, exp.builtin = list(b.extends_mods), b.builtin
                exp.short_mods, exp.short_prefixes = list(b.short_mods), b.short_prefixes
                exp.dims = list(b.dims)
            if sh.modification is not None:
                exp.short_mods.append((sh.modification, cls.parent or self.lib.root))
            exp.short_prefixes = (sh.variability or exp.short_prefixes[0],
                                  sh.causality or exp.short_prefixes[1])
            exp.dims = [(d, cls.parent or self.lib.root) for d in sh.dims] + exp.dims
            self.expanded[key] = exp
            return exp
        for defn in cls.defs:
            for ext in defn.extends:
                base = self.lib.lookup(ext.base.dotted, cls.parent or self.lib.root, ext.base.span)
                if base is cls:
                    raise MdlcError(f"class '{cls.qualified}' extends itself", ext.span)
                b = self._expand_checked(base, ext.span)
                if b.builtin is not None:
                    raise MdlcError("extending a builtin type is not supported here; use a "
                                    "short class definition `type T = Real(...)`", ext.span)
                exp.components += b.components
                exp.equations += b.equations
                exp.initial_equations += b.initial_equations
                exp.branches += b.branches
                exp.algorithms += b.algorithms
                exp.initial_algorithms += b.initial_algorithms
                exp.extends_mods += b.extends_mods
                if ext.modification is not None:
                    exp.extends_mods.append((ext.modification, cls))
        for defn in cls.defs:
            names = {c.name for c, _ in exp.components}
            for comp in defn.components:
                if comp.name in names:
                    raise MdlcError(f"'{comp.name}' is declared twice in '{cls.qualified}'",
                                    comp.span)
                exp.components.append((comp, cls))
            exp.equations += [(e, cls) for e in defn.equations]
            exp.initial_equations += [(e, cls) for e in defn.initial_equations]
            exp.branches += [(b, cls) for b in defn.branches]
            exp.algorithms += [(a, cls) for a in defn.algorithms]
            exp.initial_algorithms += [(a, cls) for a in defn.initial_algorithms]
        self.expanded[key] = exp
        return exp

    def _expand_checked(self, cls: ClassNode, span: Span) -> Expanded:
        exp = self.expand(cls)
        if exp is None:
            raise MdlcError(f"class '{cls.qualified}' inherits from itself", span)
        return exp

    # ------------------------------------------------------------ instances

    def _init_inst(self, inst: Inst) -> None:
        """Set up an instance of a class (not a builtin): its merged modifier."""
        assert inst.cls is not None
        exp = self.expand(inst.cls)
        inst.expanded = exp
        mod = inst.mod
        for m, scope in reversed(exp.extends_mods):
            mod = _merge(mod, _mod_from_ast(m, Ctx(inst, scope)))
        inst.mod = mod
        declared = {c.name for c, _ in exp.components}
        for name, sub in mod.sub.items():
            if name not in declared and not (sub.redeclare and
                                             self.lib.find(name, inst.cls) is not None):
                raise MdlcError(f"modifier '{name}' does not name an element of "
                                f"'{inst.cls.qualified}'", sub.span,
                                notes=_did_you_mean(name, declared))

    def _instantiate_all(self, inst: Inst) -> None:
        """Instantiate every component below inst (depth first, iteratively)."""
        stack: list[Node] = [inst]
        while stack:
            node = stack.pop()
            if node is None:
                continue
            if isinstance(node, ArrayInst):
                stack.extend(reversed(node.elements))
                continue
            if node.cls is None or node.expanded is None or node.builtin:
                continue
            kids = [self.child(node, comp.name, comp.span) for comp, _ in node.expanded.components]
            stack.extend(reversed(kids))

    def child(self, inst: Inst, name: str, span: Span | None) -> Node:
        if name in inst.children:
            return inst.children[name]
        assert inst.expanded is not None
        decl, scope = next(((c, s) for c, s in inst.expanded.components if c.name == name),
                           (None, None))
        if decl is None or scope is None:
            raise KeyError(name)
        if name in inst.pending:
            raise MdlcError(f"'{_join(inst.path, name)}' depends on itself", span or decl.span)
        inst.pending.add(name)
        try:
            node = self._declare(inst, decl, scope)
        finally:
            inst.pending.discard(name)
        inst.children[name] = node
        return node

    def _declare(self, parent: Inst, decl: ast.Component, scope: ClassNode) -> Node:
        pctx = Ctx(parent, scope)
        if decl.condition is not None:
            if not self._structural_bool(decl.condition, pctx):
                return None
        path = _join(parent.path, decl.name)
        outer = parent.mod.sub.get(decl.name, Mod())
        tname = decl.type_name.dotted
        cls, mod = self._replaceable(parent, decl, scope, outer, pctx, path)
        if cls is None and tname not in BUILTIN_TYPES:
            cls = self.lib.lookup(tname, scope, decl.type_name.span)
        exp = self._expand_checked(cls, decl.type_name.span) if cls is not None else None
        dims = [self._structural_int(d, pctx) if not isinstance(d, ast.Colon) else -1
                for d in decl.dims]
        if -1 in dims:
            dims = self._sizes_from_binding(dims, mod, decl, parent)
        if exp is not None and exp.dims:
            dims = [self._structural_int(d, Ctx(None, s)) for d, s in exp.dims] + dims
        builtin = tname if cls is None else (exp.builtin if exp else None)
        variability = decl.variability or (exp.short_prefixes[0] if exp else None)
        causality = decl.causality or (exp.short_prefixes[1] if exp else None)
        prefixes = (variability, causality, decl.flow)
        return self._make(path, dims, mod, decl, scope, cls, exp, builtin, prefixes, parent)

    def _sizes_from_binding(self, dims: list[int], mod: Mod, decl: ast.Component,
                            parent: Inst) -> list[int]:
        """`Real b[:] = {1, 2}`: a size written ':' is the size of the bound value."""
        if not mod.has_binding:
            raise MdlcError(f"'{_join(parent.path, decl.name)}' is declared with size ':', so it "
                            "needs a value that gives the size", decl.span)
        shape = _shape(self._mod_value(mod))
        if len(shape) < len(dims):
            raise MdlcError(f"the value of '{_join(parent.path, decl.name)}' has {len(shape)} "
                            f"dimension(s), the declaration {len(dims)}", decl.span)
        out = []
        for d, n in zip(dims, shape):
            if d >= 0 and d != n:
                raise MdlcError(f"the value of '{_join(parent.path, decl.name)}' has size {n} "
                                f"where the declaration says {d}", decl.span)
            out.append(n)
        return out

    def _replaceable(self, parent: Inst, decl: ast.Component, scope: ClassNode, outer: Mod,
                     pctx: Ctx, path: str) -> tuple[ClassNode | None, Mod]:
        """The class and merged modifier of a declaration, with redeclarations
        applied: of the component itself, or of the local class it is typed by."""
        own = _mod_from_ast(decl.modification, pctx)
        first = decl.type_name.parts[0].ident
        class_redecl = parent.mod.sub.get(first)
        if outer.redeclare is not None:
            if not decl.replaceable:
                raise MdlcError(f"'{path}' is not replaceable (declare it 'replaceable' to "
                                "allow a redeclaration)", outer.redeclare.span,
                                notes=(f"declared at {decl.span}",))
            default = self.lib.lookup(decl.type_name.dotted, scope, decl.type_name.span)
            new = self._redeclared_class(outer.redeclare, decl, scope, pctx, default, path)
            # MLS §7.3.2: the constraining clause's modifiers are kept, the
            # original declaration's own modifiers are not
            kept = _mod_from_ast(decl.constrainedby.modification, pctx) \
                if decl.constrainedby is not None else Mod()
            self.choices.append(ReplaceableChoice(path, default.qualified, new.qualified, True,
                                                  outer.redeclare.span))
            return new, _merge(outer, kept)
        if class_redecl is not None and class_redecl.redeclare is not None and \
                decl.type_name.parts[0].ident not in BUILTIN_TYPES:
            local = self.lib.find(first, parent.cls) if parent.cls else None
            if local is not None and local.ast.replaceable and len(decl.type_name.parts) == 1:
                new = self._redeclared_class(class_redecl.redeclare, decl, scope, pctx, local,
                                             path, local.ast.constrainedby)
                extra = _mod_from_ast(class_redecl.redeclare.class_mod,
                                      Ctx(None, class_redecl.redeclare.lexical))
                self.choices.append(ReplaceableChoice(path, local.qualified, new.qualified, True,
                                                      class_redecl.redeclare.span))
                return new, _merge(outer, _merge(own, extra))
            if local is not None and not local.ast.replaceable:
                raise MdlcError(f"class '{local.qualified}' is not replaceable",
                                class_redecl.redeclare.span)
        if decl.replaceable:
            default = self.lib.lookup(decl.type_name.dotted, scope, decl.type_name.span)
            self.choices.append(ReplaceableChoice(path, default.qualified, default.qualified,
                                                  False, decl.span))
            if decl.constrainedby is not None:
                # the constraining clause's modifiers apply to the default too
                kept = _mod_from_ast(decl.constrainedby.modification, pctx)
                return None, _merge(outer, _merge(kept, own))
        return None, _merge(outer, own)

    def _redeclared_class(self, red: "Redeclare", decl: ast.Component, scope: ClassNode,
                          pctx: Ctx, default: ClassNode, path: str,
                          class_constraint: ast.Constraint | None = None) -> ClassNode:
        new = self.lib.lookup(red.type_name, red.lexical, red.span)
        constraint = class_constraint or decl.constrainedby
        if constraint is not None:
            base = self.lib.lookup(constraint.base.dotted, default.parent or scope,
                                   constraint.base.span)
        else:
            base = default  # without constrainedby the declared type constrains
        self._check_fits(new, base, red.span, path)
        return new

    def _check_fits(self, new: ClassNode, base: ClassNode, span: Span, path: str) -> None:
        """A redeclared class must have every element of its constraint, with
        connectors of the same type (MLS §7.3.2 plug-compatibility, simplified)."""
        have = {c.name: c for c, _ in self._expand_checked(new, span).components}
        for comp, comp_scope in self._expand_checked(base, span).components:
            if comp.protected:
                continue
            mine = have.get(comp.name)
            if mine is None:
                raise MdlcError(f"'{new.qualified}' cannot replace '{path}': it has no element "
                                f"'{comp.name}' required by '{base.qualified}'", span,
                                notes=(f"'{comp.name}' is declared at {comp.span}",))
            kinds = (comp.variability or "", comp.causality or "", comp.flow)
            if kinds != (mine.variability or "", mine.causality or "", mine.flow):
                raise MdlcError(f"'{new.qualified}' cannot replace '{path}': its element "
                                f"'{comp.name}' has other prefixes than in '{base.qualified}'",
                                span)

    def _make(self, path: str, dims: list[int], mod: Mod, decl: ast.Component,
              scope: ClassNode, cls: ClassNode | None, exp: Expanded | None,
              builtin: str | None, prefixes: tuple, parent: Inst) -> Node:
        if dims:
            n, rest = dims[0], dims[1:]
            elems = []
            for k in range(1, n + 1):
                sub = _split_mod(self, mod, k, n, path)
                elem_path = _add_index(path, k) if path.endswith("]") else f"{path}[{k}]"
                elems.append(self._make(elem_path, rest, sub, decl, scope, cls, exp, builtin,
                                        prefixes, parent))
            return ArrayInst(path, elems)
        inst = Inst(path, cls, mod, decl, scope, builtin=builtin, prefixes=prefixes)
        if builtin is not None:
            attrs = Mod()
            if exp is not None:
                for m, s in reversed(exp.short_mods):
                    attrs = _merge(attrs, _mod_from_ast(m, Ctx(None, s)))
            attrs = _merge(mod, attrs)
            for name, sub in attrs.sub.items():
                if name not in ATTRIBUTES:
                    raise MdlcError(f"'{name}' is not an attribute of {builtin} "
                                    f"(known: {', '.join(sorted(ATTRIBUTES))})", sub.span)
            inst.attrs = attrs
            self._variable(inst, decl)
        else:
            self._init_inst(inst)
            self._terminal(inst)
            self.component_spans[path] = decl.span
            if exp is not None and exp.kind not in ("package", "function", "connector"):
                self.components.append(path)
                marker = multibody_marker(inst.cls)
                if marker:
                    self.multibody_parts.append((path, marker))
        return inst

    def _variable(self, inst: Inst, decl: ast.Component) -> None:
        variability, causality, flow = inst.prefixes
        attrs = inst.attrs or Mod()
        kind = inst.builtin or "Real"
        if kind == "String":
            return  # strings only appear in annotations and messages
        if variability in _PARAMETRIC:
            var_kind = variability
        elif variability == "discrete" or kind in ("Integer", "Boolean"):
            var_kind = "discrete"  # changes only at events
        else:
            var_kind = "continuous"
        var = FlatVariable(
            name=inst.path, variability=var_kind,
            causality=causality or "local", type=kind, span=decl.span,
            description=decl.description)
        if attrs.has_binding:
            var.binding = self._scalar(self._mod_value(attrs), attrs.span or decl.span)
        for name in ("start", "nominal", "min", "max", "fixed", "unit"):
            sub = attrs.sub.get(name)
            if sub is None or not sub.has_binding:
                continue
            if name == "unit":
                if sub.binding is not None and isinstance(sub.binding, ast.StringLit):
                    var.unit = sub.binding.value
                continue
            val = self._scalar(self._mod_value(sub), sub.span or decl.span)
            if name == "start":
                var.start = val
            elif name == "fixed":
                var.fixed = bool(self.eval_number(val, sub.span))
            else:
                setattr(var, name, self.eval_number(val, sub.span))
        if var.variability in ("parameter", "constant") and var.binding is None:
            if var.start is not None:
                var.binding = var.start  # Modelica: a parameter without binding takes its start
            elif var.variability == "constant":
                raise MdlcError(f"constant '{inst.path}' has no value", decl.span)
            else:
                var.binding = fx.ZERO  # Modelica's default start value
        if var.variability == "discrete" and var.start is None:
            var.start = fx.ZERO  # Modelica's default start: 0, false
        if var.variability in ("continuous", "discrete") and var.binding is not None:
            # `Real y = expr;` is an equation of the component that declares y
            owner = inst.path.rsplit(".", 1)[0] if "." in inst.path else ""
            self.binding_equations.setdefault(owner, []).append(
                FlatEquation(fx.Var(inst.path), var.binding, owner, decl.span))
            var.binding = None
        self.variables[inst.path] = var

    def _terminal(self, inst: Inst) -> None:
        """A physical connector instance (one across, one flow variable) is a terminal."""
        exp = inst.expanded
        if exp is None or exp.kind != "connector":
            return
        domain = self._domain(inst.cls)  # type: ignore[arg-type]
        if domain is None:
            return
        component = inst.path.rsplit(".", 1)[0] if "." in inst.path else ""
        self.terminals[inst.path] = Terminal(inst.path, domain, component, inst.decl.span
                                             if inst.decl else Span("", 0, 0))
        across = self.child(inst, domain.across, None)
        through = self.child(inst, domain.through, None)
        if isinstance(across, Inst) and across.path in self.variables:
            self.variables[across.path].is_connector_across = True
        if isinstance(through, Inst) and through.path in self.variables:
            self.variables[through.path].is_connector_through = True

    def _domain(self, cls: ClassNode) -> Domain | None:
        key = id(cls)
        if key not in self.connector_domain:
            self.connector_domain[key] = self._find_domain(cls)
        return self.connector_domain[key]

    def _find_domain(self, cls: ClassNode) -> Domain | None:
        exp = self.expand(cls)
        flows = [c for c, _ in exp.components if c.flow]
        others = [c for c, _ in exp.components if not c.flow and c.variability is None]
        if not flows:
            return None
        if len(flows) != 1 or len(others) != 1 or flows[0].dims or others[0].dims:
            raise MdlcError(f"connector '{cls.qualified}' must have exactly one across and one "
                            f"flow variable to define an energy domain", cls.ast.span)
        key = f"{others[0].name}/{flows[0].name}/{others[0].type_name.dotted}/" \
              f"{flows[0].type_name.dotted}"
        while cls.ast.short is not None:  # `PositivePin = Pin` belongs to Pin's domain
            cls = self.lib.lookup(cls.ast.short.base.dotted, cls.parent or self.lib.root,
                                  cls.ast.span)
        if key not in self.domains:
            self.domains[key] = Domain(cls.qualified, others[0].name, flows[0].name)
        return self.domains[key]

    # ------------------------------------------------------------ parameters

    def _mod_value(self, mod: Mod) -> Value:
        if mod.flat is not None:
            return mod.flat
        assert mod.binding is not None and mod.ctx is not None
        mod.flat = self.flatten(mod.binding, mod.ctx)
        return mod.flat

    def param_value(self, name: str, span: Span | None) -> float:
        if name in self.values:
            return self.values[name]
        var = self.variables[name]
        if var.variability not in _PARAMETRIC:
            raise MdlcError(f"'{name}' is not a parameter, but its value is needed when the "
                            f"model is compiled", span)
        if var.binding is None:
            raise MdlcError(f"parameter '{name}' has no value", var.span)
        if name in self.evaluating:
            raise MdlcError(f"the value of parameter '{name}' depends on itself", var.span)
        self.evaluating.add(name)
        try:
            value = self.eval_number(var.binding, span or var.span)
        finally:
            self.evaluating.discard(name)
        var.value = value
        self.values[name] = value
        return value

    def eval_number(self, e: fx.Expr, span: Span | None) -> float:
        def lookup(v: fx.Var) -> float:
            if v.der:
                raise MdlcError("der() in a parameter expression", span)
            if v.name not in self.variables:
                raise MdlcError(f"unknown variable '{v.name}'", span)
            return self.param_value(v.name, span)
        if fx.depends_on_time(e):
            raise MdlcError("this value must be known when the model is compiled, but it "
                            "depends on time", span)
        try:
            return fx.evaluate(e, lookup, 0.0, lambda f, a: self._run_function(f, a, span))
        except (ZeroDivisionError, ValueError, OverflowError, TypeError) as err:
            raise MdlcError(f"cannot evaluate {fx.to_text(e)}: {err}", span) from None

    def _run_function(self, name: str, args: list[float], span: Span | None) -> float:
        """A user function's first output, computed when the model is compiled."""
        fn = self.functions.get(name)
        if fn is None or name in fx.EVENT_OPERATORS:
            raise MdlcError(f"{name}() cannot be evaluated when the model is compiled", span)
        if fn.external is not None:
            raise MdlcError(f"external function '{name}' cannot be evaluated when the model is "
                            "compiled (a parameter's value)", span)
        env: dict[str, float] = {p.name: a for p, a in zip(fn.inputs, args)}
        for p in fn.outputs + fn.protected:
            env[p.name] = 0.0
        call = lambda f, a: self._run_function(f, a, span)  # noqa: E731

        def value(e: fx.Expr) -> float:
            return fx.evaluate(e, lambda v: env[v.name], 0.0, call)
        budget = [1_000_000]  # statements, against endless while-loops

        def run(body) -> None:
            for st in body:
                budget[0] -= 1
                if budget[0] < 0:
                    raise MdlcError(f"function '{name}' did not finish (an endless loop?)", span)
                if isinstance(st, ff.Assign):
                    env[st.target] = value(st.value)
                elif isinstance(st, ff.IfStatement):
                    for cond, sub in st.branches:
                        if value(cond):
                            run(sub)
                            break
                    else:
                        run(st.else_body)
                elif isinstance(st, ff.ForStatement):
                    start, step, stop = value(st.start), value(st.step), value(st.stop)
                    if step == 0:
                        raise MdlcError("range step is zero", st.span)
                    n = int(math.floor((stop - start) / step + 1e-9)) + 1
                    try:
                        for k in range(max(n, 0)):
                            env[st.index] = start + k * step
                            run(st.body)
                    except _BreakLoop:
                        pass
                elif isinstance(st, ff.WhileStatement):
                    try:
                        while value(st.condition):
                            run(st.body)
                    except _BreakLoop:
                        pass
                elif isinstance(st, ff.Break):
                    raise _BreakLoop()
                elif isinstance(st, ff.Return):
                    raise _ReturnFromFunction()
                elif isinstance(st, ff.CallStatement):
                    if st.func == "terminate" or not value(st.args[0]):
                        raise MdlcError(f"in function '{name}': {st.message}", st.span)
        try:
            run(fn.body)
        except _ReturnFromFunction:
            pass
        return env[fn.outputs[0].name]

    def _mark_structural(self, e: fx.Expr) -> None:
        for v in fx.variables(e):
            var = self.variables.get(v.name)
            if var is not None and not var.structural:
                var.structural = True
                if var.binding is not None:
                    self._mark_structural(var.binding)

    def _structural_number(self, node: ast.Expr, ctx: Ctx) -> float:
        e = self._scalar(self.flatten(node, ctx), node.span)
        value = self.eval_number(e, node.span)
        self._mark_structural(e)
        return value

    def _structural_int(self, node: ast.Expr, ctx: Ctx) -> int:
        value = self._structural_number(node, ctx)
        if value != int(value) or value < 0:
            raise MdlcError(f"an array size must be a non-negative integer, got {value:g}",
                            node.span)
        return int(value)

    def _structural_bool(self, node: ast.Expr, ctx: Ctx) -> bool:
        return bool(self._structural_number(node, ctx))

    # ------------------------------------------------------------ expressions

    def flatten(self, node: ast.Expr, ctx: Ctx) -> Value:
        f = lambda n: self.flatten(n, ctx)  # noqa: E731
        if isinstance(node, ast.Number):
            return fx.Num(float(node.value))
        if isinstance(node, ast.BoolLit):
            return fx.Num(1.0 if node.value else 0.0)
        if isinstance(node, ast.NameRef):
            return self._name(node, ctx)
        if isinstance(node, ast.Unary):
            val = f(node.operand)
            if node.op == "-":
                return _map1(fx.neg, val)
            if node.op == "not":
                return _map1(fx.Not, val)
            return val
        if isinstance(node, ast.Binary):
            return self._binary(node, f(node.left), f(node.right))
        if isinstance(node, ast.IfExpr):
            out = f(node.else_value)
            for cond, value in reversed(node.branches):
                c = self._scalar(f(cond), cond.span)
                out = _map2(lambda a, b, c=c: fx.If(c, a, b), f(value), out, node.span)
            return out
        if isinstance(node, ast.ArrayLit):
            return [f(e) for e in node.elements]
        if isinstance(node, ast.MatrixLit):
            return [[self._scalar(f(e), e.span) for e in row] for row in node.rows]
        if isinstance(node, ast.ArrayComp):
            return self._comprehension(node, ctx)
        if isinstance(node, ast.Range):
            return [fx.Num(v) for v in self._range(node, ctx)]
        if isinstance(node, ast.Call):
            return self._call(node, ctx)
        if isinstance(node, ast.StringLit):
            raise MdlcError("a string cannot be used in an equation", node.span)
        raise MdlcError("this expression is not supported here", node.span)

    def _comprehension(self, node: ast.ArrayComp, ctx: Ctx) -> Value:
        def build(k: int, c: Ctx) -> Value:
            if k == len(node.iterators):
                return self.flatten(node.element, c)
            it = node.iterators[k]
            values = self._iter_values(it, c)
            return [build(k + 1, c.with_loop(it.name, v)) for v in values]
        return build(0, ctx)

    def _iter_values(self, it: ast.ForIndex, ctx: Ctx) -> list[float]:
        if it.range is None:
            raise MdlcError(f"for-index '{it.name}' needs a range ('in 1:N')", it.span)
        if isinstance(it.range, ast.Range):
            return self._range(it.range, ctx)
        val = self.flatten(it.range, ctx)
        return [self._structural_value(e, it.span) for e in _flat_list(val)]

    def _structural_value(self, e: fx.Expr, span: Span) -> float:
        value = self.eval_number(e, span)
        self._mark_structural(e)
        return value

    def _range(self, node: ast.Range, ctx: Ctx) -> list[float]:
        start = self._structural_number(node.start, ctx)
        stop = self._structural_number(node.stop, ctx)
        step = self._structural_number(node.step, ctx) if node.step is not None else 1.0
        if step == 0:
            raise MdlcError("range step is zero", node.span)
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        return [start + k * step for k in range(max(n, 0))]

    def _binary(self, node: ast.Binary, a: Value, b: Value) -> Value:
        op = node.op
        if op in ("+", "-", ".+", ".-"):
            o = op[-1]
            return _map2(lambda x, y: fx.add(x, y) if o == "+" else fx.sub(x, y), a, b, node.span)
        if op in (".*", "./", ".^") or (op in ("/", "^") and not isinstance(b, list)):
            o = op[-1]
            return _map2(lambda x, y: _arith(o, x, y), a, b, node.span)
        if op == "*":
            if isinstance(a, list) and isinstance(b, list):
                return _matmul(a, b, node.span)
            return _map2(lambda x, y: _arith("*", x, y), a, b, node.span)
        if op in ("<", "<=", ">", ">=", "==", "<>"):
            return fx.Compare(op, self._scalar(a, node.span), self._scalar(b, node.span))
        if op in ("and", "or"):
            return _map2(lambda x, y: fx.Logic(op, x, y), a, b, node.span)
        raise MdlcError(f"operator '{op}' is not supported on these operands", node.span)

    def _call(self, node: ast.Call, ctx: Ctx) -> Value:
        name = node.func.dotted
        args = node.args
        f = lambda n: self.flatten(n, ctx)  # noqa: E731
        if name == "der":
            self._nargs(node, 1)
            return _map1(_der, f(args[0]))
        if name in ("smooth", "homotopy"):
            return f(args[-1] if name == "smooth" else args[0])
        if name in _EVENT_CALLS:
            return self._event_call(node, ctx)
        if name == "size":
            arr = f(args[0])
            dims = _shape(arr)
            if len(args) == 1:
                return [fx.Num(float(d)) for d in dims]
            k = int(self._structural_number(args[1], ctx))
            if not 1 <= k <= len(dims):
                raise MdlcError(f"size(..., {k}): the array has {len(dims)} dimension(s)",
                                node.span)
            return fx.Num(float(dims[k - 1]))
        if name in ("sum", "product"):
            self._nargs(node, 1)
            items = _flat_list(f(args[0]))
            out: fx.Expr = fx.Num(0.0 if name == "sum" else 1.0)
            for e in items:
                out = fx.add(out, e) if name == "sum" else _arith("*", out, e)
            return out
        if name in ("min", "max") and len(args) == 1:
            items = _flat_list(f(args[0]))
            out = items[0]
            for e in items[1:]:
                out = fx.Call(name, (out, e))
            return out
        if name in ("zeros", "ones", "fill"):
            value = fx.Num(0.0 if name == "zeros" else 1.0)
            dims_args = args
            if name == "fill":
                value, dims_args = self._scalar(f(args[0]), args[0].span), args[1:]
            dims = [self._structural_int(d, ctx) for d in dims_args]
            return _filled(value, dims)
        if name in ("integer", "Integer"):
            self._nargs(node, 1)
            return _map1(lambda e: fx.Call("floor", (e,)), f(args[0]))
        if name in ("div", "mod", "rem"):
            self._nargs(node, 2)
            return _map2(_INTEGER_DIVISION[name], f(args[0]), f(args[1]), node.span)
        if name == "abs" and len(args) == 1:
            return _map1(lambda e: fx.Call("abs", (e,)), f(args[0]))
        if name in fx.FUNCTIONS:
            self._nargs(node, fx.FUNCTIONS[name])
            vals = [f(a) for a in args]
            if len(vals) == 1:
                return _map1(lambda e: fx.Call(name, (e,)), vals[0])
            return _map2(lambda x, y: fx.Call(name, (x, y)), vals[0], vals[1], node.span)
        cls = self.lib.find(name, ctx.lexical)
        if cls is not None and cls.ast.kind == "function":
            return self._user_call(cls, node, ctx)
        raise MdlcError(f"unknown function '{name}'", node.func.span)

    def _event_call(self, node: ast.Call, ctx: Ctx) -> Value:
        """pre, edge, change, sample, initial, terminal, noEvent (MLS §3.7.3)."""
        name = node.func.dotted
        args = node.args
        if name in ("initial", "terminal"):
            self._nargs(node, 0)
            return fx.Call(name, ())
        if name == "sample":
            self._nargs(node, 2)
            start, interval = (self._scalar(self.flatten(a, ctx), a.span) for a in args)
            return fx.Call("sample", (start, interval))
        self._nargs(node, 1)
        val = self.flatten(args[0], ctx)
        if name == "noEvent":
            return _map1(lambda e: fx.Call("noEvent", (e,)), val)

        def pre(e: fx.Expr) -> fx.Expr:
            if not isinstance(e, fx.Var) or e.der:
                raise MdlcError(f"{name}() needs a variable as its argument", args[0].span)
            var = self.variables.get(e.name)
            if var is not None and var.variability in _PARAMETRIC:
                return e  # a parameter never changes: pre(p) = p
            return fx.Call("pre", (e,))
        if name == "pre":
            return _map1(pre, val)
        if name == "edge":
            return _map1(lambda e: fx.Logic("and", e, fx.Not(pre(e))), val)
        return _map1(lambda e: fx.Compare("<>", e, pre(e)), val)  # change

    def _nargs(self, node: ast.Call, n: int) -> None:
        if len(node.args) != n or node.named_args:
            raise MdlcError(f"{node.func.dotted}() takes {n} argument(s), got {len(node.args)}",
                            node.span)

    def _scalar(self, v: Value, span: Span | None) -> fx.Expr:
        if isinstance(v, list):
            raise MdlcError("expected a scalar here, got an array", span)
        return v

    # ------------------------------------------------------------ names

    def _name(self, ref: ast.NameRef, ctx: Ctx) -> Value:
        first = ref.parts[0]
        if first.ident in ctx.loop and len(ref.parts) == 1:
            if first.subscripts:
                raise MdlcError(f"for-index '{first.ident}' cannot be subscripted", ref.span)
            return fx.Num(ctx.loop[first.ident])
        if ctx.locals is not None and first.ident in ctx.locals:
            if len(ref.parts) != 1:
                raise MdlcError(f"'{first.ident}' is a variable of the function, it has no "
                                "elements", ref.span)
            value = ctx.locals[first.ident]
            if first.subscripts:
                value = self._subscript(value, first.subscripts, ctx, ref)
            return value
        if first.ident == "time" and len(ref.parts) == 1:
            if ctx.locals is not None:
                raise MdlcError("'time' cannot be used in a function; pass it as an input",
                                ref.span)
            return fx.TIME
        node = self.resolve(ref, ctx)
        if node is not _NOT_AN_INSTANCE:
            return self._node_value(node, ref)
        return self._class_constant(ref, ctx)

    def resolve(self, ref: ast.NameRef, ctx: Ctx) -> Node | object:
        """The instance(s) a component reference names, or _NOT_AN_INSTANCE."""
        if ctx.inst is None or ctx.inst.expanded is None:
            return _NOT_AN_INSTANCE
        node: Node | list = ctx.inst
        for k, part in enumerate(ref.parts):
            node = self._select_child(node, part.ident, ref, k == 0)
            if node is _NOT_AN_INSTANCE:
                return node
            if part.subscripts:
                node = self._subscript(node, part.subscripts, ctx, ref)
        return node

    def _select_child(self, node, ident: str, ref: ast.NameRef, first: bool):
        if isinstance(node, list):
            return [self._select_child(n, ident, ref, first) for n in node]
        if isinstance(node, ArrayInst):
            return [self._select_child(n, ident, ref, first) for n in node.elements]
        if node is None:
            raise MdlcError(f"'{ref.dotted}' refers to a disabled conditional component",
                            ref.span)
        if node.expanded is None:
            raise MdlcError(f"'{node.path}' has no element '{ident}'", ref.span)
        try:
            return self.child(node, ident, ref.span)
        except KeyError:
            if first:
                return _NOT_AN_INSTANCE
            names = {c.name for c, _ in node.expanded.components}
            raise MdlcError(f"'{node.path or node.cls.qualified}' has no element '{ident}'",
                            ref.span, notes=_did_you_mean(ident, names)) from None

    def _subscript(self, node, subs: tuple, ctx: Ctx, ref: ast.NameRef):
        for sub in subs:
            node = self._index_one(node, sub, ctx, ref)
        return node

    def _index_one(self, node, sub, ctx: Ctx, ref: ast.NameRef):
        elements = node.elements if isinstance(node, ArrayInst) else node
        if not isinstance(elements, list):
            raise MdlcError(f"'{ref.dotted}' is not an array", ref.span)
        if isinstance(sub, ast.Colon):
            return list(elements)
        val = self.flatten(sub, ctx)
        indices = _flat_list(val) if isinstance(val, list) else [val]
        picked = []
        for e in indices:
            k = self._structural_value(e, sub.span)
            if k != int(k) or not 1 <= k <= len(elements):
                raise MdlcError(f"index {k:g} is out of range 1:{len(elements)} for "
                                f"'{ref.dotted}'", sub.span)
            picked.append(elements[int(k) - 1])
        return picked if isinstance(val, list) else picked[0]

    def _node_value(self, node, ref: ast.NameRef) -> Value:
        if isinstance(node, list):
            return [self._node_value(n, ref) for n in node]
        if isinstance(node, ArrayInst):
            return [self._node_value(n, ref) for n in node.elements]
        if node is None:
            raise MdlcError(f"'{ref.dotted}' refers to a disabled conditional component",
                            ref.span)
        if node.builtin is None:
            raise MdlcError(f"'{ref.dotted}' is a component, not a variable", ref.span)
        if node.path not in self.variables:
            raise MdlcError(f"'{ref.dotted}' cannot be used in an expression", ref.span)
        return fx.Var(node.path)

    def _class_constant(self, ref: ast.NameRef, ctx: Ctx) -> Value:
        """A reference such as `Constants.pi`: a constant declared in a class."""
        parts = [p.ident for p in ref.parts]
        for split in range(len(parts) - 1, 0, -1):
            cls = self.lib.find(".".join(parts[:split]), ctx.lexical)
            if cls is None:
                continue
            if len(parts) - split != 1:
                break
            exp = self.expand(cls)
            decl = next((c for c, _ in exp.components if c.name == parts[split]), None)
            if decl is None or decl.variability != "constant" or decl.modification is None \
                    or decl.modification.binding is None:
                break
            return self.flatten(decl.modification.binding, Ctx(None, cls))
        names = {c.name for c, _ in ctx.inst.expanded.components} if ctx.inst and \
            ctx.inst.expanded else set()
        raise MdlcError(f"unknown name '{ref.dotted}'", ref.span,
                        notes=_did_you_mean(parts[0], names | set(ctx.loop)))

    # ------------------------------------------------------------ equations

    def _equations_of(self, top: Inst) -> None:
        stack: list[Node] = [top]
        while stack:
            node = stack.pop()
            if node is None:
                continue
            if isinstance(node, ArrayInst):
                stack.extend(reversed(node.elements))
                continue
            if node.expanded is None or node.builtin is not None:
                continue
            exp = node.expanded
            start = len(self.equations)
            kind = "user" if node.path == "" else "terminal"
            for beq in self.binding_equations.get(node.path, []):
                self.equations.append(FlatEquation(beq.lhs, beq.rhs, beq.origin, beq.span, kind))
            for eq, scope in exp.equations:
                self._equation(eq, Ctx(node, scope), node.path, self.equations, kind)
            for eq, scope in exp.initial_equations:
                self._equation(eq, Ctx(node, scope), node.path, self.initial_equations,
                               "initial")
            for alg, scope in exp.algorithms:
                self._algorithm(alg, Ctx(node, scope), node.path, self.equations, kind)
            for alg, _ in exp.initial_algorithms:
                raise MdlcError("initial algorithm sections are not supported; write initial "
                                "equations instead", alg.span)
            if exp.branches:
                self._branches(node, exp, self.equations[start:])
            stack.extend(reversed([node.children[c.name] for c, _ in exp.components
                                   if c.name in node.children]))

    def _equation(self, eq: ast.Equation, ctx: Ctx, origin: str,
                  out: list[FlatEquation], kind: str) -> None:
        if isinstance(eq, ast.SimpleEquation):
            lhs = self.flatten(eq.lhs, ctx)
            rhs = self.flatten(eq.rhs, ctx)
            for l, r in _pairs(lhs, rhs, eq.span):
                out.append(FlatEquation(l, r, origin, eq.span, kind))
        elif isinstance(eq, ast.ConnectEquation):
            self._connect(eq, ctx, out)
        elif isinstance(eq, ast.ForEquation):
            self._for(eq, 0, ctx, origin, out, kind)
        elif isinstance(eq, ast.IfEquation):
            self._if_equation(eq, ctx, origin, out, kind)
        elif isinstance(eq, ast.CallEquation):
            name = eq.call.func.dotted
            if name == "assert":
                cond, message, level = self._assert_args(eq.call, ctx)
                self.assertions.append(Assertion(cond, message, level, origin, eq.span))
                return
            if name in ("reinit", "terminate"):
                raise MdlcError(f"{name}() may only be used inside a when-clause", eq.span)
            raise MdlcError(f"'{name}(...)' is not supported as an equation", eq.span)
        elif isinstance(eq, ast.WhenEquation):
            if kind == "initial":
                raise MdlcError("a when-clause cannot be an initial equation; use "
                                "`when initial() then` in an equation section", eq.span)
            self.when_clauses.append(self._when_clause(eq.branches, ctx, origin, eq.span,
                                                       "when-equation"))
        else:
            raise MdlcError("unsupported equation", getattr(eq, "span", None))

    def _for(self, eq: ast.ForEquation, k: int, ctx: Ctx, origin: str,
             out: list[FlatEquation], kind: str) -> None:
        if k == len(eq.indices):
            for body in eq.body:
                self._equation(body, ctx, origin, out, kind)
            return
        it = eq.indices[k]
        for value in self._iter_values(it, ctx):
            self._for(eq, k + 1, ctx.with_loop(it.name, value), origin, out, kind)

    def _if_equation(self, eq: ast.IfEquation, ctx: Ctx, origin: str,
                     out: list[FlatEquation], kind: str) -> None:
        conds = [self._scalar(self.flatten(c, ctx), c.span) for c, _ in eq.branches]
        if all(_is_parametric(c, self.variables) for c in conds):
            for (c_ast, body), c in zip(eq.branches, conds):
                if self._structural_value(c, c_ast.span):
                    for e in body:
                        self._equation(e, ctx, origin, out, kind)
                    return
            for e in eq.else_body:
                self._equation(e, ctx, origin, out, kind)
            return
        # conditions that change during simulation: equal equation counts per branch
        bodies = []
        not_before: fx.Expr | None = None  # none of the earlier conditions holds
        for k, body in enumerate([b for _, b in eq.branches] + [eq.else_body]):
            part: list[FlatEquation] = []
            n_when, n_assert = len(self.when_clauses), len(self.assertions)
            for e in body:
                self._equation(e, ctx, origin, part, kind)
            if len(self.when_clauses) != n_when:
                raise MdlcError("a when-clause cannot be inside an if-equation whose condition "
                                "changes during simulation", self.when_clauses[n_when].span)
            here = conds[k] if k < len(conds) else None
            guard = _and(not_before, here)
            if guard is not None:  # the assertion holds only where its branch is active
                for j in range(n_assert, len(self.assertions)):
                    a = self.assertions[j]
                    self.assertions[j] = Assertion(fx.Logic("or", fx.Not(guard), a.condition),
                                                   a.message, a.level, a.origin, a.span)
            if here is not None:
                not_before = _and(not_before, fx.Not(here))
            bodies.append(part)
        counts = {len(b) for b in bodies}
        if len(counts) != 1:
            raise MdlcError("the branches of this if-equation have different numbers of "
                            f"equations ({', '.join(str(len(b)) for b in bodies)}); with a "
                            "condition that changes during simulation they must be equal",
                            eq.span)
        for k in range(counts.pop()):
            residual = fx.sub(bodies[-1][k].lhs, bodies[-1][k].rhs)
            for c, body in reversed(list(zip(conds, bodies[:-1]))):
                residual = fx.If(c, fx.sub(body[k].lhs, body[k].rhs), residual)
            out.append(FlatEquation(fx.ZERO, residual, origin, eq.span, kind))

    # ------------------------------------------------------------ user functions

    def _user_call(self, cls: ClassNode, node: ast.Call, ctx: Ctx) -> Value:
        """f(args) of a `function` class -> Call('<qualified name>', inputs in order);
        a function with several outputs gives its first one in an expression."""
        sig = self._function(cls, node.func.span)
        fn = self.functions[cls.qualified]
        groups = sig.inputs
        if len(node.args) > len(groups):
            raise MdlcError(f"function '{cls.qualified}' takes {len(groups)} input(s), got "
                            f"{len(node.args)} arguments", node.span)
        given: dict[str, ast.Expr] = {g.name: a for g, a in zip(groups, node.args)}
        known = {g.name for g in groups}
        for key, value in node.named_args:
            if key not in known:
                raise MdlcError(f"function '{cls.qualified}' has no input '{key}'", value.span,
                                notes=_did_you_mean(key, known))
            if key in given:
                raise MdlcError(f"input '{key}' of '{cls.qualified}' is given twice",
                                value.span)
            given[key] = value
        values: dict[str, fx.Expr] = {}
        defaulted: list[ff.Param] = []
        params = iter(fn.inputs)
        for g in groups:
            members = [next(params) for _ in g.elements]
            if g.name in given:
                arg = given[g.name]
                val = self.flatten(arg, ctx)
                items = _flat_list(val)
                if (isinstance(val, list) != bool(g.dims)) or len(items) != len(members):
                    raise MdlcError(f"input '{g.name}' of '{cls.qualified}' needs "
                                    f"{_describe_dims(g.dims)}", arg.span)
                for p, e in zip(members, items):
                    values[p.name] = e
                continue
            for p in members:
                if p.default is None:
                    raise MdlcError(f"the call of '{cls.qualified}' gives no value for input "
                                    f"'{g.name}' (it has no default)", node.span)
                defaulted.append(p)
        # a default may use any other input: fill them in dependency order
        while defaulted:
            ready = [p for p in defaulted if all(v.name in values or v.name not in
                                                 {q.name for q in defaulted}
                                                 for v in fx.variables(p.default))]
            if not ready:
                raise MdlcError(f"the defaults of inputs {', '.join(p.name for p in defaulted)} "
                                f"of '{cls.qualified}' depend on each other", node.span)
            for p in ready:
                values[p.name] = fx.substitute(p.default, lambda v: values.get(v.name))
                defaulted.remove(p)
        if not fn.outputs:
            raise MdlcError(f"function '{cls.qualified}' has no output, so it has no value",
                            node.span)
        if sig.outputs[0].dims:
            raise MdlcError(f"function '{cls.qualified}' returns an array; array outputs are "
                            "not supported", node.span)
        return fx.Call(cls.qualified, tuple(values[p.name] for p in fn.inputs))

    def _function(self, cls: ClassNode, span: Span) -> "_Signature":
        q = cls.qualified
        if q in self.signatures:
            return self.signatures[q]
        if q in self.functions_pending:
            raise MdlcError(f"function '{q}' calls itself; recursive functions are not "
                            "supported", span)
        self.functions_pending.add(q)
        try:
            sig, fn = self._build_function(cls)
        finally:
            self.functions_pending.discard(q)
        self.signatures[q] = sig
        self.functions[q] = fn
        return sig

    def _build_function(self, cls: ClassNode) -> tuple["_Signature", ff.FlatFunction]:
        exp = self.expand(cls)
        local: dict[str, Value] = {}
        fctx = Ctx(None, cls, locals=local)
        groups: dict[str, list[_Group]] = {"input": [], "output": [], "protected": []}
        decls = []
        for decl, scope in exp.components:
            tname = decl.type_name.dotted
            builtin = tname if tname in BUILTIN_TYPES else \
                self._expand_checked(self.lib.lookup(tname, scope, decl.type_name.span),
                                     decl.type_name.span).builtin
            if builtin not in ("Real", "Integer", "Boolean"):
                raise MdlcError(f"'{decl.name}': the variables of a function must be Real, "
                                "Integer or Boolean (or arrays of them)", decl.span)
            if any(isinstance(d, ast.Colon) for d in decl.dims):
                raise MdlcError(f"'{decl.name}': arrays of unknown size (':') are not "
                                "supported in functions", decl.span)
            dims = [self._structural_int(d, Ctx(None, scope)) for d in decl.dims]
            names = _element_names(decl.name, dims)
            local[decl.name] = _nest([fx.Var(n) for n in names], dims) if dims else \
                fx.Var(decl.name)
            role = "protected" if decl.protected or decl.causality is None else \
                decl.causality
            if decl.protected and decl.causality is not None:
                raise MdlcError(f"'{decl.name}': a protected variable cannot be an "
                                f"{decl.causality}", decl.span)
            groups[role].append(_Group(decl.name, tuple(dims), tuple(names), decl.span))
            decls.append((decl, builtin, role, names))
        params: dict[str, list[ff.Param]] = {"input": [], "output": [], "protected": []}
        prologue: list[ff.Statement] = []  # bindings of outputs and protected variables
        for decl, builtin, role, names in decls:
            binding = decl.modification.binding if decl.modification is not None else None
            values: list[fx.Expr | None] = [None] * len(names)
            if binding is not None:
                val = self.flatten(binding, fctx)
                items = _flat_list(val)
                if len(items) != len(names):
                    raise MdlcError(f"the value of '{decl.name}' has {len(items)} element(s), "
                                    f"the variable {len(names)}", binding.span)
                values = list(items)
            for n, v in zip(names, values):
                if role == "input":
                    params[role].append(ff.Param(n, builtin, v, decl.span))
                else:
                    params[role].append(ff.Param(n, builtin, None, decl.span))
                    if v is not None:
                        prologue.append(ff.Assign(n, v, binding.span if binding else decl.span))
        writable = {n for g in groups["output"] + groups["protected"] for n in g.elements}
        inputs = {n for g in groups["input"] for n in g.elements}
        fs = _FunctionScope(cls.qualified, writable, inputs)
        body: list[ff.Statement] = list(prologue)
        for alg, scope in exp.algorithms:
            body += self._fstatements(alg.statements, Ctx(None, scope, locals=local), fs)
        external = None
        ext = next((d.external for d in cls.defs if d.external is not None), None)
        if ext is not None:
            if exp.algorithms:
                raise MdlcError(f"function '{cls.qualified}' has both an algorithm section and "
                                "an external declaration", ext.span)
            external = self._external(cls, ext, groups, fctx)
        else:
            assigned = set(fs.assigned) | {p.target for p in prologue
                                           if isinstance(p, ff.Assign)}
            for g in groups["output"]:
                if not set(g.elements) <= assigned:
                    raise MdlcError(f"output '{g.name}' of function '{cls.qualified}' is never "
                                    "assigned", g.span)
        fn = ff.FlatFunction(cls.qualified, tuple(params["input"]), tuple(params["output"]),
                             tuple(params["protected"]), tuple(body), external, cls.ast.span)
        return _Signature(tuple(groups["input"]), tuple(groups["output"])), fn

    def _fstatements(self, items, ctx: Ctx, fs: "_FunctionScope") -> list[ff.Statement]:
        out: list[ff.Statement] = []
        for st in items:
            out += self._fstatement(st, ctx, fs)
        return out

    def _fstatement(self, st, ctx: Ctx, fs: "_FunctionScope") -> list[ff.Statement]:
        f = lambda n: self.flatten(n, ctx)  # noqa: E731
        if isinstance(st, ast.AssignStatement):
            out: list[ff.Statement] = []
            for t, v in _pairs(f(st.target), f(st.value), st.span):
                if not isinstance(t, fx.Var) or t.der:
                    raise MdlcError("the left side of ':=' must be a variable", st.target.span)
                if t.name in fs.inputs:
                    raise MdlcError(f"'{t.name}' is an input of function '{fs.name}' and "
                                    "cannot be assigned", st.target.span)
                if t.name not in fs.writable:
                    raise MdlcError(f"'{t.name}' is not an output or protected variable of "
                                    f"function '{fs.name}'", st.target.span)
                fs.assigned.add(t.name)
                out.append(ff.Assign(t.name, v, st.span))
            return out
        if isinstance(st, ast.IfStatement):
            branches = tuple((self._scalar(f(c), c.span), tuple(self._fstatements(b, ctx, fs)))
                             for c, b in st.branches)
            return [ff.IfStatement(branches, tuple(self._fstatements(st.else_body, ctx, fs)),
                                   st.span)]
        if isinstance(st, ast.ForStatement):
            return self._ffor(st, 0, ctx, fs)
        if isinstance(st, ast.WhileStatement):
            return [ff.WhileStatement(self._scalar(f(st.condition), st.condition.span),
                                      tuple(self._fstatements(st.body, ctx, fs)), st.span)]
        if isinstance(st, ast.BreakStatement):
            return [ff.Break(st.span)]
        if isinstance(st, ast.ReturnStatement):
            return [ff.Return(st.span)]
        if isinstance(st, ast.CallStatement):
            name = st.call.func.dotted
            if name == "assert":
                cond, message, level = self._assert_args(st.call, ctx)
                return [ff.CallStatement("assert", (cond,), message, st.span)]
            if name == "terminate":
                if len(st.call.args) != 1:
                    raise MdlcError("terminate() takes 1 argument", st.span)
                return [ff.CallStatement("terminate", (), self._message(st.call.args[0]),
                                         st.span)]
            raise MdlcError(f"'{name}(...)' cannot be used as a statement in a function",
                            st.span)
        if isinstance(st, ast.WhenStatement):
            raise MdlcError("a when-statement cannot be used in a function", st.span)
        if isinstance(st, ast.TupleAssignStatement):
            raise MdlcError("`(a, b) := f(x)` is not supported yet; call the function once per "
                            "output", st.span)
        raise MdlcError("this statement is not supported in a function",
                        getattr(st, "span", None))

    def _ffor(self, st: ast.ForStatement, k: int, ctx: Ctx,
              fs: "_FunctionScope") -> list[ff.Statement]:
        """A for-loop over a range known at compile time (and without break) is
        unrolled, so `a[i]` names array elements; others stay loops."""
        if k == len(st.indices):
            return self._fstatements(st.body, ctx, fs)
        it = st.indices[k]
        rng = it.range
        if not isinstance(rng, ast.Range):
            raise MdlcError(f"for-index '{it.name}' needs a range 'start:stop' in a function",
                            it.span)
        parts = [self._scalar(self.flatten(x, ctx), x.span)
                 for x in (rng.start, rng.step or ast.Number(1, True, rng.span), rng.stop)]
        if all(_is_parametric(p, self.variables) for p in parts) and \
                not _has_break(st.body):
            out: list[ff.Statement] = []
            for value in self._range(rng, ctx):
                out += self._ffor(st, k + 1, ctx.with_loop(it.name, value), fs)
            return out
        inner = Ctx(ctx.inst, ctx.lexical, dict(ctx.loop),
                    {**(ctx.locals or {}), it.name: fx.Var(it.name)})
        body = tuple(self._ffor(st, k + 1, inner, fs))
        return [ff.ForStatement(it.name, parts[0], parts[1], parts[2], body, st.span)]

    def _external(self, cls: ClassNode, ext: ast.ExternalClause, groups, fctx: Ctx) -> ff.External:
        if ext.language != "C":
            raise MdlcError(f"external \"{ext.language}\" is not supported; use external \"C\"",
                            ext.span)
        for g in groups["input"] + groups["output"]:
            if g.dims:
                raise MdlcError(f"'{g.name}': external functions take scalar inputs and "
                                "outputs only", g.span)
        if ext.function is None:  # the default: y = name(inputs...)
            if len(groups["output"]) > 1:
                raise MdlcError("an external function with several outputs needs an explicit "
                                "call `external \"C\" f(u, y1, y2)`", ext.span)
            c_name = cls.name
            args = tuple(g.name for g in groups["input"])
            output = groups["output"][0].name if groups["output"] else ""
        else:
            if len(ext.function.parts) != 1 or ext.function.parts[0].subscripts:
                raise MdlcError("the external function must be a C name", ext.function.span)
            c_name = ext.function.dotted
            names = {g.name for g in groups["input"] + groups["output"]}
            arg_names = []
            for a in ext.args:
                if not isinstance(a, ast.NameRef) or a.dotted not in names:
                    raise MdlcError("an argument of an external function must be an input or "
                                    "output of the function", a.span)
                arg_names.append(a.dotted)
            args = tuple(arg_names)
            output = ""
            if ext.output is not None:
                if ext.output.dotted not in {g.name for g in groups["output"]}:
                    raise MdlcError(f"'{ext.output.dotted}' is not an output of function "
                                    f"'{cls.qualified}'", ext.output.span)
                output = ext.output.dotted
        ann = _annotation_values(ext.annotation)
        base = cls.ast.span.file

        def strings(key: str) -> tuple[tuple[str, Span], ...]:
            if key not in ann:
                return ()
            node = ann[key]
            items = node.elements if isinstance(node, ast.ArrayLit) else (node,)
            for x in items:
                if not isinstance(x, ast.StringLit):
                    raise MdlcError(f"annotation {key} must be a string (or an array of "
                                    "strings)", x.span)
            return tuple((x.value, x.span) for x in items)  # type: ignore[union-attr]
        include = "\n".join(v for v, _ in strings("Include"))
        return ff.External(
            c_name, args, output, include=include,
            include_directories=tuple(self._resource_dir(v, sp, base)
                                      for v, sp in strings("IncludeDirectory")),
            libraries=tuple(v for v, _ in strings("Library")),
            library_directories=tuple(self._resource_dir(v, sp, base)
                                      for v, sp in strings("LibraryDirectory")),
            span=ext.span)

    def _resource_dir(self, text: str, span: Span, base_file: str) -> str:
        """A directory of an annotation: `modelica://Pkg.Sub/path` is relative to
        the directory that holds class Pkg.Sub; another path to the .mdl file's."""
        from pathlib import Path
        if text.startswith("modelica://"):
            rest = text[len("modelica://"):]
            cls_name, _, sub = rest.partition("/")
            node = self.lib.find(cls_name, self.lib.root)
            if node is None:
                raise MdlcError(f"unknown class '{cls_name}' in the URI '{text}'", span)
            root = Path(node.ast.span.file).resolve().parent
            return str((root / sub).resolve())
        if "://" in text:
            raise MdlcError(f"unsupported URI '{text}' (use modelica:// or a path)", span)
        path = Path(text)
        if not path.is_absolute():
            path = Path(base_file).resolve().parent / path
        return str(path.resolve())

    # ------------------------------------------------------------ when-clauses and algorithms

    def _when_clause(self, branches, ctx: Ctx, origin: str, span: Span,
                     mode: str) -> WhenClause:
        """when/elsewhen (equations, or statements with mode 'when-statement')."""
        out = []
        for cond_ast, body in branches:
            cond = self.flatten(cond_ast, ctx)
            items = _flat_list(cond)  # a vector condition: any element (as an 'or')
            c = items[0]
            for e in items[1:]:
                c = fx.Logic("or", c, e)
            run = _Run(mode, origin, _RunOut())
            self._run_body(body, ctx, run)
            out.append(WhenBranch(c, self._when_actions(run, span), cond_ast.span))
        return WhenClause(tuple(out), origin, span)

    def _when_actions(self, run: "_Run", span: Span) -> tuple[WhenAction, ...]:
        env = run.env
        if run.mode == "when-equation":
            env = _resolve_equations(env, run.out.spans, span)
        actions = []
        for item in run.out.order:
            if isinstance(item, str):
                actions.append(WhenAction("assign", item, env[item], span=run.out.spans[item]))
            else:
                actions.append(item)
        return tuple(actions)

    def _algorithm(self, alg: ast.Algorithm, ctx: Ctx, origin: str,
                   out: list[FlatEquation], kind: str) -> None:
        """Symbolic execution: one equation `v = value` per variable the algorithm
        assigns (outside its when-statements). A variable read before the
        algorithm assigns it has its start value (continuous) or pre value
        (discrete), as at the start of every algorithm run (MLS §11.1.2)."""
        n_when = len(self.when_clauses)
        run = _Run("algorithm", origin, _RunOut())
        self._run_body(alg.statements, ctx, run)
        assigned = set(run.env)
        for clause in self.when_clauses[n_when:]:
            for branch in clause.branches:
                for action in branch.actions:
                    if action.kind == "assign" and action.target in assigned:
                        raise MdlcError(f"'{action.target}' is assigned both inside and outside "
                                        "a when-statement of this algorithm", action.span,
                                        notes=(f"also at {run.out.spans[action.target]}",))

        def initial(e: fx.Expr) -> fx.Expr:
            name = e.name  # type: ignore[union-attr]
            if name not in assigned:
                return e
            var = self.variables[name]
            if var.variability == "discrete":
                return fx.Call("pre", (e,))
            return var.start if var.start is not None else fx.ZERO
        for name in run.out.order:
            if isinstance(name, str):
                value = _replace_unassigned(run.env[name], initial)
                out.append(FlatEquation(fx.Var(name), value, origin, run.out.spans[name], kind))
        for a in run.out.assertions:
            self.assertions.append(Assertion(_replace_unassigned(a.condition, initial),
                                             a.message, a.level, a.origin, a.span))

    def _run_body(self, items, ctx: Ctx, run: "_Run") -> None:
        for item in items:
            self._run_item(item, ctx, run)

    def _run_item(self, item, ctx: Ctx, run: "_Run") -> None:
        if isinstance(item, ast.SimpleEquation):
            self._run_assign(item.lhs, item.rhs, ctx, run, item.span)
        elif isinstance(item, ast.AssignStatement):
            self._run_assign(item.target, item.value, ctx, run, item.span)
        elif isinstance(item, (ast.CallEquation, ast.CallStatement)):
            self._run_call(item.call, ctx, run, item.span)
        elif isinstance(item, (ast.ForEquation, ast.ForStatement)):
            self._run_for(item, 0, ctx, run)
        elif isinstance(item, (ast.IfEquation, ast.IfStatement)):
            self._run_if(item, ctx, run)
        elif isinstance(item, (ast.WhenEquation, ast.WhenStatement)):
            if run.mode != "algorithm":
                raise MdlcError("a when-clause cannot be nested inside another when-clause",
                                item.span)
            if run.guard is not None or run.in_loop:
                raise MdlcError("a when-statement cannot be inside an if- or for-statement "
                                "here; write it at the top level of the algorithm", item.span)
            self.when_clauses.append(self._when_clause(item.branches, ctx, run.origin,
                                                       item.span, "when-statement"))
        elif isinstance(item, ast.WhileStatement):
            raise MdlcError("while-loops are only supported in functions, not in the "
                            "algorithm sections of models", item.span)
        elif isinstance(item, (ast.BreakStatement, ast.ReturnStatement)):
            word = "break" if isinstance(item, ast.BreakStatement) else "return"
            raise MdlcError(f"'{word}' is only supported in functions", item.span)
        elif isinstance(item, ast.TupleAssignStatement):
            raise MdlcError("assigning several outputs of a function `(a, b) := f(x)` is "
                            "only supported in functions", item.span)
        elif isinstance(item, ast.ConnectEquation):
            raise MdlcError("connect() cannot be used inside a when-clause", item.span)
        else:
            raise MdlcError("this is not supported here", getattr(item, "span", None))

    def _read(self, e: fx.Expr, run: "_Run") -> fx.Expr:
        """e with the values assigned so far (statements: sequential execution)."""
        if run.mode == "when-equation":
            return e  # equations: resolved together at the end of the branch
        env = run.env
        marker = run.mode == "algorithm"

        variables = self.variables

        def value(v: fx.Var) -> fx.Expr | None:
            if v.der:
                return None
            if v.name in env:
                return env[v.name]
            var = variables.get(v.name)
            if not marker or var is None or var.variability in _PARAMETRIC:
                return None  # parameters, loop indices: never assigned here
            return fx.Call(_UNASSIGNED, (v,))
        return _substitute_reads(e, value)

    def _current(self, name: str, run: "_Run") -> fx.Expr:
        if name in run.env:
            return run.env[name]
        v = fx.Var(name)
        return fx.Call(_UNASSIGNED, (v,)) if run.mode == "algorithm" else v

    def _run_assign(self, lhs: ast.Expr, rhs: ast.Expr, ctx: Ctx, run: "_Run",
                    span: Span) -> None:
        target = self.flatten(lhs, ctx)
        value = self.flatten(rhs, ctx)
        for t, v in _pairs(target, value, span):
            if not isinstance(t, fx.Var) or t.der or t.name not in self.variables:
                where = "a when-clause" if run.mode.startswith("when") else "an algorithm"
                raise MdlcError(f"the left side of an assignment in {where} must be a "
                                f"variable", lhs.span)
            if self.variables[t.name].variability in _PARAMETRIC:
                raise MdlcError(f"'{t.name}' is a {self.variables[t.name].variability} and "
                                f"cannot be assigned", lhs.span)
            if t.name in run.env and run.mode == "when-equation" and run.guard is None:
                raise MdlcError(f"'{t.name}' is assigned twice in this when-clause",
                                span, notes=(f"first at {run.out.spans[t.name]}",))
            if t.name not in run.out.spans:
                run.out.order.append(t.name)
                run.out.spans[t.name] = span
            run.env[t.name] = self._read(v, run)

    def _run_for(self, item, k: int, ctx: Ctx, run: "_Run") -> None:
        if k == len(item.indices):
            outer = run.in_loop
            run.in_loop = True
            self._run_body(item.body, ctx, run)
            run.in_loop = outer
            return
        it = item.indices[k]
        for value in self._iter_values(it, ctx):
            self._run_for(item, k + 1, ctx.with_loop(it.name, value), run)

    def _run_if(self, item, ctx: Ctx, run: "_Run") -> None:
        conds = [self._read(self._scalar(self.flatten(c, ctx), c.span), run)
                 for c, _ in item.branches]
        if all(_is_parametric(c, self.variables) for c in conds):
            for (c_ast, body), c in zip(item.branches, conds):
                if self._structural_value(c, c_ast.span):
                    self._run_body(body, ctx, run)
                    return
            self._run_body(item.else_body, ctx, run)
            return
        before = dict(run.env)
        envs = []
        not_before: fx.Expr | None = None  # none of the earlier conditions holds
        bodies = [b for _, b in item.branches] + [item.else_body]
        for k, body in enumerate(bodies):
            here = conds[k] if k < len(conds) else None
            guard = _and(_and(run.guard, not_before), here)
            branch = _Run(run.mode, run.origin, run.out, dict(before), guard, run.in_loop)
            self._run_body(body, ctx, branch)
            envs.append(branch.env)
            if here is not None:
                not_before = _and(not_before, fx.Not(here))
        for name in [n for n in run.out.order if isinstance(n, str)]:
            if all(env.get(name) is before.get(name) for env in envs):
                continue
            old = self._current(name, _Run(run.mode, run.origin, run.out, before))
            value = envs[-1].get(name, old)
            for c, env in reversed(list(zip(conds, envs[:-1]))):
                value = fx.If(c, env.get(name, old), value)
            run.env[name] = value

    def _run_call(self, call: ast.Call, ctx: Ctx, run: "_Run", span: Span) -> None:
        name = call.func.dotted
        in_when = run.mode.startswith("when")
        if name == "assert":
            cond, message, level = self._assert_args(call, ctx)
            cond = self._read(cond, run)
            if run.guard is not None:
                cond = fx.Logic("or", fx.Not(run.guard), cond)
            if in_when:
                run.out.order.append(WhenAction("assert", value=cond, message=message,
                                                level=level, span=span))
            else:
                run.out.assertions.append(Assertion(cond, message, level, run.origin, span))
            return
        if name in ("reinit", "terminate") and not in_when:
            raise MdlcError(f"{name}() may only be used inside a when-clause", span)
        if name == "reinit":
            if len(call.args) != 2 or call.named_args:
                raise MdlcError("reinit() takes 2 arguments: reinit(x, value)", span)
            target = self.flatten(call.args[0], ctx)
            value = self.flatten(call.args[1], ctx)
            for t, v in _pairs(target, value, span):
                if not isinstance(t, fx.Var) or t.der or t.name not in self.variables or \
                        self.variables[t.name].variability != "continuous":
                    raise MdlcError("the first argument of reinit() must be a continuous "
                                    "variable (a state)", call.args[0].span)
                v = self._read(v, run)
                if run.guard is not None:
                    v = fx.If(run.guard, v, t)
                run.out.order.append(WhenAction("reinit", t.name, v, span=span))
            return
        if name == "terminate":
            if run.guard is not None:
                raise MdlcError("terminate() inside an if with a changing condition is not "
                                "supported; use the condition in the when-clause", span)
            if len(call.args) != 1 or call.named_args:
                raise MdlcError("terminate() takes 1 argument: terminate(\"message\")", span)
            run.out.order.append(WhenAction("terminate", message=self._message(call.args[0]),
                                            span=span))
            return
        raise MdlcError(f"'{name}(...)' is not supported as an equation or statement", span)

    def _assert_args(self, call: ast.Call, ctx: Ctx) -> tuple[fx.Expr, str, str]:
        """assert(condition, message[, level]): level 'error' or 'warning'."""
        names = ("condition", "message", "level")
        given: dict[str, ast.Expr] = dict(zip(names, call.args))
        for key, value in call.named_args:
            if key not in names or key in given:
                raise MdlcError(f"assert() has no argument '{key}' (or it is given twice)",
                                value.span)
            given[key] = value
        if len(call.args) > 3 or "condition" not in given or "message" not in given:
            raise MdlcError("assert() takes 2 or 3 arguments: assert(condition, \"message\""
                            "[, level])", call.span)
        items = _flat_list(self.flatten(given["condition"], ctx))
        cond = items[0]
        for e in items[1:]:
            cond = fx.Logic("and", cond, e)
        level = "error"
        if "level" in given:
            lv = given["level"]
            text = lv.dotted if isinstance(lv, ast.NameRef) else ""
            if text not in ("AssertionLevel.error", "AssertionLevel.warning"):
                raise MdlcError("the level of assert() must be AssertionLevel.error or "
                                "AssertionLevel.warning", lv.span)
            level = text.split(".")[1]
        return cond, self._message(given["message"]), level

    def _message(self, node: ast.Expr) -> str:
        """The text of a message argument: string literals (joined with +) as they
        are; any other part as its model text (messages are fixed at compile time)."""
        if isinstance(node, ast.StringLit):
            return node.value
        if isinstance(node, ast.Binary) and node.op == "+":
            return self._message(node.left) + self._message(node.right)
        from .ir.ast_print import format_expr
        return format_expr(node)


    def _connect(self, eq: ast.ConnectEquation, ctx: Ctx, out: list[FlatEquation]) -> None:
        a = self._connector(eq.a, ctx)
        b = self._connector(eq.b, ctx)
        if a is None or b is None:
            return  # a disabled conditional connector: the connect is dropped (MLS §4.4.5)
        pa, pb = _flat_insts(a), _flat_insts(b)
        if len(pa) != len(pb):
            raise MdlcError(f"connect of arrays of different sizes ({len(pa)} and {len(pb)})",
                            eq.span)
        for x, y in zip(pa, pb):
            if x is None or y is None:
                continue
            self._connect_pair(x, y, eq, out, ctx.inst.path if ctx.inst else "")

    def _connector(self, ref: ast.NameRef, ctx: Ctx):
        node = self.resolve(ref, ctx)
        if node is _NOT_AN_INSTANCE:
            raise MdlcError(f"unknown connector '{ref.dotted}'", ref.span)
        for inst in _flat_insts(node):
            if inst is not None and (inst.expanded is None or inst.expanded.kind != "connector") \
                    and not (inst.builtin and inst.prefixes[1] in ("input", "output")):
                raise MdlcError(f"'{ref.dotted}' is not a connector", ref.span)
        return node

    def _connect_pair(self, x: Inst, y: Inst, eq: ast.ConnectEquation,
                      out: list[FlatEquation], scope: str = "") -> None:
        if x.path in self.terminals or y.path in self.terminals:
            tx, ty = self.terminals.get(x.path), self.terminals.get(y.path)
            if tx is None or ty is None or tx.domain != ty.domain:
                raise MdlcError(f"cannot connect '{x.path}' ({_kind(tx)}) to '{y.path}' "
                                f"({_kind(ty)})", eq.span)
            self.connections.append(Connection(x.path, y.path, eq.span))
            return
        fx_, fy_ = multibody_marker(x.cls) == "Frame", multibody_marker(y.cls) == "Frame"
        if fx_ or fy_:  # MultiBody frames: kept as connections for the multibody stage
            if not (fx_ and fy_):
                raise MdlcError(f"cannot connect '{x.path}' and '{y.path}': only a MultiBody "
                                f"frame connects to a frame", eq.span)
            self.frame_connections.append(Connection(x.path, y.path, eq.span))
            return
        # signal connectors: equal values, member by member
        xs, ys = self._signal_vars(x), self._signal_vars(y)
        if [n for n, _ in xs] != [n for n, _ in ys]:
            raise MdlcError(f"cannot connect '{x.path}' and '{y.path}': their connector "
                            f"types do not match", eq.span)
        for (_, vx), (_, vy) in zip(xs, ys):
            out.append(FlatEquation(fx.Var(vx), fx.Var(vy), "connect", eq.span, "signal"))
            self.signal_links.append((vx, vy, scope, eq.span))

    def _signal_vars(self, inst: Inst) -> list[tuple[str, str]]:
        if inst.builtin is not None:
            return [("", inst.path)]
        out = []
        for comp, _ in inst.expanded.components:  # type: ignore[union-attr]
            for sub in _flat_insts(self.child(inst, comp.name, None)):
                if sub is not None:
                    out += [(comp.name + n, p) for n, p in self._signal_vars(sub)]
        return out

    # ------------------------------------------------------------ signal causality

    def _check_signals(self) -> None:
        """Directed signals (MLS §9.3): in each set of connected signal variables
        exactly one is a source - an output of a part, or an input of the component
        whose connect it is (an input seen from inside) - and every input of a part
        gets its value from a source, a binding or an equation of an enclosing model."""
        variables = self.variables

        def owner(name: str) -> str:
            return name.rsplit(".", 1)[0] if "." in name else ""

        def role(name: str, scope: str) -> str:
            causality = variables[name].causality if name in variables else "local"
            inside = owner(name) != scope
            if causality == "output":
                return "source" if inside else "sink"
            if causality == "input":
                return "sink" if inside else "source"
            return ""
        parent: dict[str, str] = {}

        def find(n: str) -> str:
            while parent.get(n, n) != n:
                parent[n] = parent.get(parent[n], parent[n])
                n = parent[n]
            return n
        roles: dict[str, dict[str, str]] = {}  # variable -> scope -> role
        spans: dict[str, Span] = {}
        for a, b, scope, span in self.signal_links:
            for n in (a, b):
                parent.setdefault(n, n)
                roles.setdefault(n, {})[scope] = role(n, scope)
                spans.setdefault(n, span)
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[ra] = rb
        sets: dict[str, list[str]] = {}
        for n in parent:
            sets.setdefault(find(n), []).append(n)
        bound = {eq.lhs.name for eqs in self.binding_equations.values() for eq in eqs
                 if isinstance(eq.lhs, fx.Var)}
        external: set[str] = set()
        for eq in self.equations:
            if eq.kind == "signal":
                continue
            for v in fx.variables(fx.sub(eq.lhs, eq.rhs)):
                o = owner(v.name)
                if o and eq.origin != o and not eq.origin.startswith(o + "."):
                    external.add(v.name)  # an equation of an enclosing model sets it
        given = bound | external
        fed: set[str] = set()  # inputs of parts that receive a value through a connect
        for members in sets.values():
            # the set's source: a source in some connect and a sink in none (an input of a
            # composite block is a sink seen from outside, so it passes the value on)
            sources = [n for n in members if "source" in roles[n].values()
                       and "sink" not in roles[n].values()]
            if len(sources) > 1:
                kinds = ", ".join(f"'{n}' ({variables[n].causality})" for n in sources[:4])
                raise MdlcError(f"two signal sources are connected together: {kinds}; an output "
                                "can drive several inputs, but each connection set needs exactly "
                                "one output", spans[sources[1]])
            if any(n in given for n in members):
                fed.update(members)
            elif sources:
                fed.update(n for n in members if n != sources[0])
        for name, var in variables.items():
            if var.causality != "input" or var.variability in _PARAMETRIC:
                continue
            o = owner(name)
            if not o or name in fed or name in given:
                continue
            where = self.component_spans.get(o) or var.span
            if name in parent and "sink" in roles[name].values():
                others = [n for n in sets[find(name)] if n != name]
                raise MdlcError(f"input '{name}' is connected only to other inputs "
                                f"({', '.join(others[:4])}), not to any output", spans[name])
            raise MdlcError(f"input '{name}' is not connected: connect it to an output (or give "
                            "it a value with an equation)", where)

    # ------------------------------------------------------------ terminal graphs

    def _branches(self, inst: Inst, exp: Expanded, own_equations: list[FlatEquation]) -> None:
        edges = []
        for br, scope in exp.branches:
            ctx = Ctx(inst, scope)
            across = self._branch_var(br.across, ctx)
            through = self._branch_var(br.through, ctx)
            ends = [self._branch_end(t, ctx, br) for t in (br.from_terminal, br.to_terminal)]
            if None in ends:
                # a disabled conditional connector is the domain's reference (a disabled
                # `support` is the fixed housing); a branch left with both ends at the
                # reference (a disabled `heatPort -> reference`) is dropped
                ends = [REFERENCE if t is None else t for t in ends]
                if ends[0] == ends[1]:
                    continue
            domains = {self.terminals[t].domain for t in ends if t != REFERENCE}
            if len(domains) != 1:
                raise MdlcError("a branch must join terminals of one energy domain", br.span)
            domain = domains.pop()
            edges.append(Edge(inst.path, domain, ends[0], ends[1], across, through,
                              ElementKind.DISSIPATOR, br.span))
        partners = _transformer_partners(edges, own_equations, self.variables)
        for edge in edges:
            kind = _classify(edge, edges, own_equations, self.variables)
            self.edges.append(Edge(edge.component, edge.domain, edge.from_terminal,
                                   edge.to_terminal, edge.across, edge.through, kind, edge.span,
                                   partners.get(edge.across, "")))

    def _branch_var(self, ref: ast.NameRef, ctx: Ctx) -> str:
        v = self.flatten(ref, ctx)
        if not isinstance(v, fx.Var) or v.der or \
                self.variables[v.name].variability != "continuous":
            raise MdlcError(f"'{ref.dotted}' must name a scalar variable of the component",
                            ref.span)
        return v.name

    def _branch_end(self, ref: ast.NameRef | None, ctx: Ctx, br: ast.Branch) -> str | None:
        if ref is None:
            return REFERENCE
        node = self.resolve(ref, ctx)
        if node is None:
            return None
        if not isinstance(node, Inst) or node.path not in self.terminals:
            raise MdlcError(f"'{ref.dotted}' is not a physical connector of this component",
                            ref.span)
        return node.path

    # ------------------------------------------------------------ annotation

    def _experiment(self, cls: ClassNode) -> Experiment:
        ann = cls.ast.annotation
        values: dict[str, float] = {}
        if ann is not None:
            for arg in ann.modification.arguments:
                if arg.name == ("experiment",) and arg.modification is not None:
                    for sub in arg.modification.arguments:
                        m = sub.modification
                        if m is not None and m.binding is not None:
                            e = self._scalar(self.flatten(m.binding, Ctx(None, cls)), sub.span)
                            values[sub.name[0]] = self.eval_number(e, sub.span)
        start = values.get("StartTime", 0.0)
        stop = values.get("StopTime", 1.0)
        if stop <= start:
            raise MdlcError(f"experiment StopTime ({stop:g}) must be after StartTime "
                            f"({start:g})", ann.span if ann else None)
        return Experiment(start, stop, values.get("Interval"), values.get("Tolerance", 1e-6))


_NOT_AN_INSTANCE = object()


def multibody_marker(cls: ClassNode | None) -> str:
    """The value of a class's `annotation(__mdlc_multibody = "Body")` (MultiBody
    components and the Frame connector, read by the multibody stage), else ''."""
    ann = cls.ast.annotation if cls is not None else None
    if ann is None:
        return ""
    for arg in ann.modification.arguments:
        m = arg.modification
        if arg.name == ("__mdlc_multibody",) and m is not None and \
                isinstance(m.binding, ast.StringLit):
            return m.binding.value
    return ""


# ============================================================ functions


class _BreakLoop(Exception):
    pass


class _ReturnFromFunction(Exception):
    pass


@dataclass(frozen=True)
class _Group:
    """One declared input/output of a function: its scalar elements."""

    name: str
    dims: tuple[int, ...]
    elements: tuple[str, ...]  # 'a' or 'a[1]', 'a[2]', ...
    span: Span


@dataclass(frozen=True)
class _Signature:
    inputs: tuple[_Group, ...]
    outputs: tuple[_Group, ...]


@dataclass
class _FunctionScope:
    name: str
    writable: set[str]  # outputs and protected variables
    inputs: set[str]
    assigned: set[str] = field(default_factory=set)


def _element_names(name: str, dims: list[int]) -> list[str]:
    if not dims:
        return [name]
    out = [name]
    for k, n in enumerate(dims):
        out = [f"{p}[{i}]" if k == 0 else f"{p[:-1]},{i}]" for p in out for i in range(1, n + 1)]
    return out


def _nest(items: list, dims: list[int]) -> Value:
    if len(dims) <= 1:
        return list(items)
    size = len(items) // dims[0]
    return [_nest(items[k * size:(k + 1) * size], dims[1:]) for k in range(dims[0])]


def _describe_dims(dims: tuple[int, ...]) -> str:
    return "a scalar" if not dims else f"an array of size {'x'.join(map(str, dims))}"


def _has_break(items) -> bool:
    for st in items:
        if isinstance(st, ast.BreakStatement):
            return True
        if isinstance(st, ast.IfStatement) and (
                any(_has_break(b) for _, b in st.branches) or _has_break(st.else_body)):
            return True
    return False


def _annotation_values(ann: ast.Annotation | None) -> dict[str, ast.Expr]:
    out: dict[str, ast.Expr] = {}
    if ann is not None:
        for arg in ann.modification.arguments:
            if arg.modification is not None and arg.modification.binding is not None:
                out[".".join(arg.name)] = arg.modification.binding
    return out


# ============================================================ symbolic execution

_UNASSIGNED = "$unassigned"  # marks a read of a variable the algorithm has not yet assigned


@dataclass
class _RunOut:
    """What a when-branch or algorithm produced, shared by its if-branches:
    assigned variable names and other when-actions, in source order."""

    order: list = field(default_factory=list)  # str (an assigned variable) | WhenAction
    assertions: list = field(default_factory=list)  # asserts of an algorithm (not in a when)
    spans: dict[str, Span] = field(default_factory=dict)  # where each variable is first set


@dataclass
class _Run:
    """The state of executing a body: 'when-equation' (equations of a when-clause,
    solved together), 'when-statement' or 'algorithm' (statements, in order)."""

    mode: str
    origin: str
    out: _RunOut
    env: dict[str, fx.Expr] = field(default_factory=dict)  # variable -> value so far
    guard: fx.Expr | None = None  # the if-conditions this code runs under
    in_loop: bool = False


def _and(a: fx.Expr | None, b: fx.Expr | None) -> fx.Expr | None:
    if a is None:
        return b
    if b is None:
        return a
    return fx.Logic("and", a, b)


def _substitute_reads(e: fx.Expr, value) -> fx.Expr:
    """Replace variable reads, except inside pre() (the value before the event)."""
    if isinstance(e, fx.Var):
        r = value(e)
        return e if r is None else r
    if isinstance(e, fx.Call) and e.func in ("pre", _UNASSIGNED):
        return e
    kids = fx.children(e)
    if not kids:
        return e
    new = tuple(_substitute_reads(k, value) for k in kids)
    return e if new == kids else fx.rebuild(e, new)


def _replace_unassigned(e: fx.Expr, initial) -> fx.Expr:
    if isinstance(e, fx.Call) and e.func == _UNASSIGNED:
        return initial(e.args[0])
    kids = fx.children(e)
    if not kids:
        return e
    new = tuple(_replace_unassigned(k, initial) for k in kids)
    return e if new == kids else fx.rebuild(e, new)


def _resolve_equations(env: dict[str, fx.Expr], spans: dict[str, Span],
                       span: Span) -> dict[str, fx.Expr]:
    """The equations `v = value` of one when-branch hold together: substitute the
    branch's own targets into the values (`y = 2*x; x = pre(x) + 1`)."""
    out = dict(env)
    for _ in range(len(out) + 1):
        changed = False
        for name, value in out.items():
            new = _substitute_reads(value, lambda v: out.get(v.name) if not v.der and
                                    v.name != name else None)
            if new != value:
                out[name] = new
                changed = True
        if not changed:
            return out
    cyclic = sorted(n for n, v in out.items() if any(x.name in out for x in fx.variables(v)))
    raise MdlcError("the equations of this when-clause depend on each other in a cycle: "
                    + ", ".join(cyclic[:4]), spans.get(cyclic[0], span) if cyclic else span)


# ============================================================ edge classification

def _classify(edge: Edge, edges: list[Edge], equations: list[FlatEquation],
              variables: dict[str, FlatVariable]) -> ElementKind:
    """The element class of an edge, from its component's own equations.

    A store is an edge whose across (or through) variable is differentiated.
    Otherwise: if the equations can be solved for the other unknowns when the
    through variable is given, but not when the across is given, the element
    fixes its across (an across driver: source, short); the reverse is a
    through driver (current source, open circuit); both is a dissipator.
    """
    if variables[edge.across].causality == "input":
        return ElementKind.ACROSS_DRIVER  # e.g. a signal-controlled voltage source
    if variables[edge.through].causality == "input":
        return ElementKind.THROUGH_DRIVER
    incid: list[set[fx.Var]] = [fx.variables(fx.sub(e.lhs, e.rhs)) for e in equations]
    other_edges = {n for e in edges if e is not edge for n in (e.across, e.through)}
    if _relates(edge.across, edge.through, incid, other_edges, variables):
        return ElementKind.ACROSS_STORE
    if _relates(edge.through, edge.across, incid, other_edges, variables):
        return ElementKind.THROUGH_STORE
    prefix = edge.component + "." if edge.component else ""
    unknowns = sorted({v.name for s in incid for v in s if v.name.startswith(prefix)
                       and variables.get(v.name) is not None
                       and variables[v.name].variability == "continuous"
                       and variables[v.name].causality != "input"})

    def solvable(known: str) -> bool:
        cols = {name: k for k, name in enumerate(n for n in unknowns if n != known)}
        rows = [[cols[v.name] for v in s if v.name in cols] for s in incid]
        eq_to_var, _ = maximum_matching(rows, len(cols))
        return all(m >= 0 for m in eq_to_var)

    across_given, through_given = solvable(edge.across), solvable(edge.through)
    if through_given and not across_given:
        return ElementKind.ACROSS_DRIVER
    if across_given and not through_given:
        return ElementKind.THROUGH_DRIVER
    return ElementKind.DISSIPATOR


def _relates(differentiated: str, target: str, incid: list[set[fx.Var]], blocked: set[str],
             variables: dict[str, FlatVariable]) -> bool:
    """Does der(differentiated) enter an equation with `target`, directly or through
    the component's internal variables? That is a store: i = C*der(v), or
    v = der(s), m*der(v) = f. A derivative that only feeds an output (a speed
    sensor's w = der(phi)) or another edge (a pump's q = D*der(phi)) is not."""
    start = fx.Var(differentiated, 1)
    todo = [k for k, s in enumerate(incid) if start in s]
    seen_eqs, seen_vars = set(todo), {differentiated}
    while todo:
        k = todo.pop()
        names = {v.name for v in incid[k]}
        if target in names:
            return True
        for name in names - seen_vars:
            seen_vars.add(name)
            var = variables.get(name)
            if name in blocked or var is None or var.variability != "continuous" or \
                    var.causality == "input":
                continue
            for j, s in enumerate(incid):
                if j not in seen_eqs and any(v.name == name for v in s):
                    seen_eqs.add(j)
                    todo.append(j)
    return False


def _transformer_partners(edges: list[Edge], equations: list[FlatEquation],
                          variables: dict[str, FlatVariable]) -> dict[str, str]:
    """A component with two edges is a transformer-type two-port (ideal gear,
    ideal transformer) when one of its equations relates just the two across
    variables and another just the two through variables: across variable ->
    the other edge's across variable, for both edges; else {}."""
    if len(edges) != 2:
        return {}
    a, b = edges

    def unknowns(e: FlatEquation) -> set[str]:
        return {v.name for v in fx.variables(fx.sub(e.lhs, e.rhs))
                if v.name in variables and variables[v.name].variability == "continuous"}
    sets = [unknowns(e) for e in equations]
    if {a.across, b.across} in sets and {a.through, b.through} in sets:
        return {a.across: b.across, b.across: a.across}
    return {}


# ============================================================ value helpers

def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _add_index(path: str, k: int) -> str:
    """'x[2]' + 3 -> 'x[2,3]' for the elements of a multi-dimensional array."""
    return f"{path[:-1]},{k}]"


def _kind(t: Terminal | None) -> str:
    return f"domain {t.domain.name}" if t else "a signal connector"


def _did_you_mean(name: str, candidates) -> tuple[str, ...]:
    close = difflib.get_close_matches(name, sorted(candidates), n=3, cutoff=0.6)
    return tuple(f"did you mean '{c}'?" for c in close)


_EVENT_CALLS = ("pre", "edge", "change", "sample", "initial", "terminal", "noEvent")


def _div(a: fx.Expr, b: fx.Expr) -> fx.Expr:
    """div(a, b): the quotient with its fractional part discarded (towards zero)."""
    q = _arith("/", a, b)
    if isinstance(q, fx.Num):
        return fx.Num(float(math.trunc(q.value)))
    return fx.If(fx.Compare(">=", q, fx.ZERO), fx.Call("floor", (q,)), fx.Call("ceil", (q,)))


_INTEGER_DIVISION = {
    "div": _div,
    # mod(a, b) = a - floor(a/b)*b;  rem(a, b) = a - div(a, b)*b
    "mod": lambda a, b: fx.sub(a, _arith("*", fx.Call("floor", (_arith("/", a, b),)), b)),
    "rem": lambda a, b: fx.sub(a, _arith("*", _div(a, b), b)),
}


def _is_parametric(e: fx.Expr, variables: dict[str, FlatVariable]) -> bool:
    """Is e known when the model is compiled (parameters and literals only)?"""
    for n in fx.walk(e):
        if isinstance(n, fx.Time):
            return False
        if isinstance(n, fx.Call) and n.func in fx.EVENT_OPERATORS:
            return False
        if isinstance(n, fx.Var):
            var = variables.get(n.name)
            if var is None or var.variability not in _PARAMETRIC or n.der:
                return False
    return True


def _der(e: fx.Expr) -> fx.Expr:
    if isinstance(e, fx.Var):
        return fx.Var(e.name, e.der + 1)
    d = fx.time_derivative(e)
    return d


def _arith(op: str, a: fx.Expr, b: fx.Expr) -> fx.Expr:
    if isinstance(a, fx.Num) and isinstance(b, fx.Num):
        try:
            return fx.Num(fx.evaluate(fx.BinOp(op, a, b), lambda v: 0.0))
        except (ZeroDivisionError, OverflowError, ValueError):
            pass
    if op == "*":
        return fx.mul(a, b)
    if op == "/" and b == fx.ONE:
        return a
    return fx.BinOp(op, a, b)


def _map1(fn, v: Value) -> Value:
    if isinstance(v, list):
        return [_map1(fn, x) for x in v]
    return fn(v)


def _map2(fn, a: Value, b: Value, span: Span | None) -> Value:
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            raise MdlcError(f"array sizes do not match ({len(a)} and {len(b)})", span)
        return [_map2(fn, x, y, span) for x, y in zip(a, b)]
    if isinstance(a, list):
        return [_map2(fn, x, b, span) for x in a]
    if isinstance(b, list):
        return [_map2(fn, a, y, span) for y in b]
    return fn(a, b)


def _shape(v: Value) -> list[int]:
    dims = []
    while isinstance(v, list):
        dims.append(len(v))
        v = v[0] if v else fx.ZERO
    return dims


def _flat_list(v: Value) -> list[fx.Expr]:
    if not isinstance(v, list):
        return [v]
    out: list[fx.Expr] = []
    for x in v:
        out += _flat_list(x)
    return out


def _filled(value: fx.Expr, dims: list[int]) -> Value:
    if not dims:
        return value
    return [_filled(value, dims[1:]) for _ in range(dims[0])]


def _matmul(a: list, b: list, span: Span) -> Value:
    da, db = _shape(a), _shape(b)
    if len(da) == 1 and len(db) == 1:
        if da != db:
            raise MdlcError(f"vector sizes do not match ({da[0]} and {db[0]})", span)
        return fx.signed_sum([(1, _arith("*", x, y)) for x, y in zip(a, b)])
    if len(da) == 2 and len(db) == 1:
        return [_matmul(row, b, span) for row in a]
    if len(da) == 2 and len(db) == 2:
        cols = [[row[j] for row in b] for j in range(db[1])]
        return [[_matmul(row, col, span) for col in cols] for row in a]
    if len(da) == 1 and len(db) == 2:
        cols = [[row[j] for row in b] for j in range(db[1])]
        return [_matmul(a, col, span) for col in cols]
    raise MdlcError("unsupported array product", span)


def _pairs(lhs: Value, rhs: Value, span: Span) -> list[tuple[fx.Expr, fx.Expr]]:
    if isinstance(lhs, list) or isinstance(rhs, list):
        # an array may equal an array of its size, or the scalar 0 (broadcast)
        if isinstance(lhs, list) != isinstance(rhs, list) and fx.ZERO not in (lhs, rhs):
            raise MdlcError("an equation between an array and a scalar", span)
        ls, rs = _flat_list(lhs), _flat_list(rhs)
        if len(ls) == 1 and len(rs) > 1:
            ls = ls * len(rs)
        if len(rs) == 1 and len(ls) > 1:
            rs = rs * len(ls)
        if len(ls) != len(rs):
            raise MdlcError(f"the two sides have different sizes ({len(ls)} and {len(rs)})",
                            span)
        return list(zip(ls, rs))
    return [(lhs, rhs)]


def _flat_insts(node) -> list:
    if isinstance(node, list):
        return [x for n in node for x in _flat_insts(n)]
    if isinstance(node, ArrayInst):
        return [x for n in node.elements for x in _flat_insts(n)]
    return [node]


def _split_mod(el: _Elaborator, mod: Mod, k: int, n: int, path: str) -> Mod:
    """The modifier of element k (1-based) of an array of n: array values are
    split, `each` values are copied (MLS §7.2.5)."""
    out = Mod(each=mod.each, span=mod.span)
    if mod.has_binding:
        if mod.each:
            out.binding, out.ctx, out.flat = mod.binding, mod.ctx, mod.flat
        else:
            val = el._mod_value(mod)
            if not isinstance(val, list):
                raise MdlcError(f"the modifier of array '{path}' needs {n} values (an array) "
                                f"or 'each'", mod.span)
            if len(val) != n:
                raise MdlcError(f"the modifier of array '{path}' has {len(val)} values for "
                                f"{n} elements", mod.span)
            out.flat = val[k - 1]
    for name, sub in mod.sub.items():
        out.sub[name] = _split_mod(el, sub, k, n, path)
    return out
