"""The elaborator: instantiation of the component tree and flattening of its
equations (MLS §5, §7, §8).

Name lookup, extends with modifiers, modifier merging, short type classes,
redeclarations, component arrays and array modifiers (`each`), conditional
components, declared variables and their attributes, compile-time parameter
values, expressions flattened to scalar ir.expr with dotted names ('R[3].i'),
for-loops, if-equations (parameter conditions select a branch; changing
conditions give If residuals) and the experiment annotation.

Function classes (user_functions.py), when-clauses and algorithm sections
(algorithms.py) and connections with terminal-graph edges (connections.py)
are the other parts of the same Elaborator class, as mixins.
"""
from __future__ import annotations

import dataclasses
import math

from ..ir import ast
from ..ir import expr as fx
from ..ir import functions as ff
from ..ir.ast_print import format_expr
from ..ir.events import Assertion, WhenClause
from ..ir.flat import (Connection, Domain, Edge, Experiment, FlatEquation, FlatModel,
                       FlatVariable, ReplaceableChoice, Terminal)
from ..ir.source import MdlcError, Span
from ..library import BUILTIN_TYPES, ClassNode, Library
from .algorithms import Algorithms
from .builtins import _NOT_SUPPORTED, ARRAY_BUILTINS, Builtins, matrix_literal
from .connections import Connections, multibody_marker
from .enumerations import _RELATIONAL, Enumerations
from .instances import (_NO_MOD, _NOT_AN_INSTANCE, ArrayInst, Ctx, Expanded, Inst, Mod, Node,
                        Redeclare, _containers, _merge, _mod_from_ast)
from .user_functions import UserFunctions, _Computed, _Signature
from .values import (_INTEGER_DIVISION, _PARAMETRIC, DivisionByZero, Value, _and, _arith, _der,
                     _did_you_mean, _filled, _flat_list, _is_parametric, _map1, _map2, _matmul,
                     _pairs, _shape)

ATTRIBUTES = {"start", "fixed", "unit", "min", "max", "nominal", "quantity", "displayUnit",
              "stateSelect", "unbounded"}

_EVENT_CALLS = ("pre", "edge", "change", "sample", "initial", "terminal", "noEvent")

_VARIABLE_FIELDS = tuple(f.name for f in dataclasses.fields(FlatVariable))[1:]  # after name


class Elaborator(UserFunctions, Algorithms, Connections, Enumerations, Builtins):
    """ir.ast classes of a Library -> one FlatModel; run() is called once."""

    def __init__(self, library: Library) -> None:
        self.lib = library
        self.expanded: dict[int, Expanded] = {}
        self.declared_types: dict[tuple[int, int], tuple] = {}  # see _declared_type
        self.unmodified_variables: dict[tuple[int, int], tuple] = {}  # see _variable
        self.plain_variables: dict[int, tuple] = {}  # see child
        self.variables: dict[str, FlatVariable] = {}
        self.terminals: dict[str, Terminal] = {}
        self.edges: list[Edge] = []
        self.connections: list[Connection] = []
        self.equations: list[FlatEquation] = []
        self.initial_equations: list[FlatEquation] = []
        self.components: list[str] = []
        self.values: dict[str, float] = {}  # evaluated parameters
        self.evaluating: set[str] = set()
        self.declaring: set[str] = set()  # paths of components being declared (cycles)
        self.domains: dict[tuple, Domain] = {}  # (potential, unit, flow, unit) -> domain
        self.terminals_of: dict[str, list[str]] = {}  # component path -> its terminals
        # terminals connected from inside their own component (the ports of a composite
        # model): they join its parts' nodes and get no terminal edge of their own
        self.outside_connected: set[str] = set()
        self.connected: set[str] = set()  # terminals named by some connect
        # connectors with flows that define no domain (MLS equations): path -> instance,
        # and their connects (a, b, path of the component whose connect it is, span)
        self.mls_connectors: dict[str, Inst] = {}
        self.mls_links: list[tuple[str, str, str, Span]] = []
        self.imbalanced: list[str] = []  # see Connections._check_local_balance
        self.binding_equations: dict[str, list[FlatEquation]] = {}
        self.connector_domain: dict[int, Domain | None] = {}
        self.edge_classes: dict[tuple, tuple] = {}  # see Connections._add_edges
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
        # the origin of the equation being flattened while a div/mod/rem by a value
        # known only at run time gets an assertion naming the call as written; None
        # where the expression is not evaluated all the time (functions, when-clauses,
        # algorithms, initial equations)
        self.divisor_checks: str | None = None
        self.functions: dict[str, ff.FlatFunction] = {}
        self.functions_pending: set[str] = set()  # being elaborated (recursion check)
        self.signatures: dict[str, _Signature] = {}
        self.builtin_enums: dict[str, ClassNode] = {}  # StateSelect, AssertionLevel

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
        self._mls_connection_equations()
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
                         functions=self.functions, imbalanced=self.imbalanced)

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
            if sh.enumeration is not None:
                self._expand_enumeration(exp, sh.enumeration, cls)
            elif sh.base.dotted in BUILTIN_TYPES:
                exp.builtin = sh.base.dotted
            else:
                if sh.derivative_of:
                    raise MdlcError("derivative functions `der(f, x)` (MLS 12.7.2) are not "
                                    "supported", sh.base.span)
                base = self.lib.lookup(sh.base.dotted, self._scope(sh.base, cls.parent),
                                       sh.base.span)
                b = self._expand_checked(base, sh.base.span)
                exp.components, exp.equations = list(b.components), list(b.equations)
                exp.initial_equations, exp.branches = list(b.initial_equations), list(b.branches)
                exp.algorithms = list(b.algorithms)
                exp.initial_algorithms = list(b.initial_algorithms)
                exp.extends_mods, exp.builtin = list(b.extends_mods), b.builtin
                exp.short_mods, exp.short_prefixes = list(b.short_mods), b.short_prefixes
                exp.dims = list(b.dims)
                exp.enumeration, exp.enum_class = b.enumeration, b.enum_class
                exp.enum_unspecified = b.enum_unspecified
            if sh.modification is not None:
                exp.short_mods.append((sh.modification, cls.parent or self.lib.root))
            exp.short_prefixes = (sh.variability or exp.short_prefixes[0],
                                  sh.causality or exp.short_prefixes[1])
            exp.dims = [(d, cls.parent or self.lib.root) for d in sh.dims] + exp.dims
            exp.index_by_name()
            self.expanded[key] = exp
            return exp
        for defn in cls.defs:
            if defn.class_extends:
                raise MdlcError(f"'{defn.kind} extends {defn.name}' (MLS 7.3.4) is not supported",
                                defn.span)
            for ext in defn.extends:
                if ext.base.dotted in BUILTIN_TYPES and not defn.components and \
                        len(defn.extends) == 1:
                    # `type Length extends Real(unit = "m");` (the MSL's icon types):
                    # the same as the short definition `type Length = Real(unit = "m")`
                    exp.builtin = ext.base.dotted
                    if ext.modification is not None:
                        exp.short_mods.append((ext.modification, cls.parent or self.lib.root))
                    continue
                base = self.lib.lookup(ext.base.dotted, self._scope(ext.base, cls.parent),
                                       ext.base.span)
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
        exp.index_by_name()
        self.expanded[key] = exp
        return exp

    def _scope(self, ref: ast.NameRef, scope: ClassNode | None) -> ClassNode:
        """Where a class name is looked up: a global name `.A.B` from the top."""
        return self.lib.root if ref.is_global or scope is None else scope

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
        inst.children = {}  # a variable has none: it gets no dict
        mod = inst.mod
        # `model B = A(x = 3)`: B's modifiers, below the declaration's, above A's own
        for m, scope in reversed(exp.short_mods):
            mod = _merge(mod, _mod_from_ast(m, self._ctx(inst, scope)))
        for m, scope in reversed(exp.extends_mods):
            mod = _merge(mod, _mod_from_ast(m, self._ctx(inst, scope)))
        if exp.kind == "record" and mod.binding is not None:
            mod = self._record_binding(mod, exp)
        inst.mod = mod
        declared = exp.by_name
        for name, sub in mod.sub.items():
            if name not in declared and not (sub.redeclare and
                                             self.lib.find(name, inst.cls) is not None):
                raise MdlcError(f"modifier '{name}' does not name an element of "
                                f"'{inst.cls.qualified}'", sub.span,
                                notes=_did_you_mean(name, declared))

    def _record_binding(self, mod: Mod, exp: Expanded) -> Mod:
        """`R r = R(5, b = 7)` or `R r = other`: the binding of a record becomes
        one binding per field (MLS 12.6: the record constructor's inputs are the
        fields in declaration order), below the field modifiers written out."""
        from_binding = self._record_fields(mod.binding, mod.ctx, exp, mod.span)
        if from_binding is None:
            return mod  # a function returning a record, an if-expression, ...
        outer = Mod(None, None, mod.flat, mod.each, mod.span, dict(mod.sub), mod.redeclare)
        return _merge(outer, from_binding)

    def _record_fields(self, b, ctx: Ctx | None, exp: Expanded, span: Span | None) -> Mod | None:
        """The modifier `(field = value, ...)` a record value means, or None when
        it is neither a record constructor call nor a record reference. A field
        that is a record itself is split the same way, so the values given here
        stay above the modifiers of the field's declaration."""
        fields = [decl.name for decl, _ in exp.components if decl.variability != "constant"]
        per_field: dict[str, ast.Expr] = {}
        if isinstance(b, ast.Call) and ctx is not None and \
                self._record_class(b.func.dotted, ctx) is not None:
            if len(b.args) > len(fields):
                raise MdlcError(f"the record constructor takes at most {len(fields)} "
                                f"arguments, got {len(b.args)}", b.span)
            per_field.update(zip(fields, b.args))
            for name, arg in b.named_args:
                if name not in fields:
                    raise MdlcError(f"the record has no field '{name}'", arg.span,
                                    notes=_did_you_mean(name, fields))
                per_field[name] = arg
        elif isinstance(b, ast.NameRef):
            per_field = {name: ast.NameRef(b.parts + (ast.NamePart(name),), b.span)
                         for name in fields}
        else:
            return None
        out = Mod(span=span)
        for name, arg in per_field.items():
            decl, scope = exp.by_name[name]
            inner = self._record_class(decl.type_name.dotted, Ctx(None, scope))
            split = self._record_fields(arg, ctx, inner, arg.span) \
                if inner is not None and not decl.dims else None
            out.sub[name] = split if split is not None else Mod(binding=arg, ctx=ctx,
                                                                 span=arg.span)
        return out

    def _record_class(self, name: str, ctx: Ctx) -> Expanded | None:
        """The expanded record class `name` names where ctx looks it up (its
        constructor), None for anything else (a function returning a record)."""
        cls = self.lib.find(name, ctx.lexical)
        exp = self.expand(cls) if cls is not None else None
        return exp if exp is not None and exp.kind == "record" else None

    def _ctx(self, inst: Inst, scope: ClassNode) -> Ctx:
        """Ctx(inst, scope); consecutive uses mostly have the same scope, and a Ctx
        is never changed, so the last one is kept on the instance and shared."""
        ctx = inst.scope_ctx
        if ctx is None or ctx.lexical is not scope:
            ctx = inst.scope_ctx = Ctx(inst, scope)
        return ctx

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
            stack.extend(reversed(_containers(kids)))

    def child(self, inst: Inst, name: str, span: Span | None) -> Node:
        if name in inst.children:
            return inst.children[name]
        assert inst.expanded is not None
        decl, scope = inst.expanded.by_name[name]  # KeyError: no such element
        path = f"{inst.path}.{name}" if inst.path else name
        plain = self.plain_variables.get(id(decl))
        if plain is not None and plain[0] is scope and not _modified(inst.mod, decl):
            # a scalar variable without modifiers: the same in every instance of the class
            _, cls, builtin, prefixes, attrs = plain
            node = Inst(path, cls, _NO_MOD, decl, scope, builtin, attrs, prefixes)
            self._variable(node, decl)
            inst.children[name] = node
            return node
        if path in self.declaring:
            raise MdlcError(f"'{path}' depends on itself", span or decl.span)
        self.declaring.add(path)
        try:
            node = self._declare(inst, decl, scope, path)
        finally:
            self.declaring.discard(path)
        inst.children[name] = node
        if type(node) is Inst and node.builtin is not None and node.mod is _NO_MOD and \
                decl.condition is None and decl.modification is None and not decl.replaceable \
                and decl.inner_outer is None and not _modified(inst.mod, decl):
            self.plain_variables[id(decl)] = (scope, node.cls, node.builtin, node.prefixes,
                                              node.attrs)
        return node

    def _declare(self, parent: Inst, decl: ast.Component, scope: ClassNode, path: str) -> Node:
        pctx = self._ctx(parent, scope)
        if decl.condition is not None:
            if not self._structural_bool(decl.condition, pctx):
                return None
        if decl.inner_outer == "outer":  # ('inner outer' is declared as an inner)
            inner = self._inner_of(parent, decl)
            if inner is _NOT_AN_INSTANCE:
                raise MdlcError(f"outer '{path}' has no inner declaration of '{decl.name}' in "
                                "an enclosing instance (MLS 5.4)", decl.span)
            return inner  # the same instance: its variables keep the inner's names
        if decl.stream:
            raise MdlcError("stream variables (MLS chapter 15) are not supported", decl.span)
        outer = parent.mod.sub.get(decl.name, _NO_MOD)
        cls, mod = self._replaceable(parent, decl, scope, outer, pctx, path)
        if cls is None:
            cls, exp, builtin = self._declared_type(decl, scope)
        else:
            exp = self._expand_checked(cls, decl.type_name.span)
            builtin = exp.builtin
        if cls is not None and cls.ast.kind_qualifier == "expandable":
            raise MdlcError("expandable connectors (MLS 9.1.3) are not supported",
                            decl.span)
        dims = []
        if decl.dims:
            dims = [self._structural_int(d, pctx) if not isinstance(d, ast.Colon) else -1
                    for d in decl.dims]
            if -1 in dims:
                dims = self._sizes_from_binding(dims, mod, decl, parent)
        if exp is not None and exp.dims:
            dims = [self._structural_int(d, Ctx(None, s)) for d, s in exp.dims] + dims
        variability = decl.variability or (exp.short_prefixes[0] if exp else None)
        causality = decl.causality or (exp.short_prefixes[1] if exp else None)
        prefixes = (variability, causality, decl.flow)
        return self._make(path, dims, mod, decl, scope, cls, exp, builtin, prefixes, parent)

    def _inner_of(self, parent: Inst, decl: ast.Component) -> Node | object:
        """The instance an outer declaration stands for: the element of that name
        declared inner in the closest enclosing instance (MLS 5.4)."""
        p = parent.parent
        while p is not None:
            entry = p.expanded.by_name.get(decl.name) if p.expanded is not None else None
            if entry is not None and entry[0].inner_outer in ("inner", "inner outer"):
                if decl.modification is not None:
                    raise MdlcError(f"outer '{decl.name}' cannot have modifiers: the inner "
                                    "declaration gives its values", decl.modification.span)
                return self.child(p, decl.name, decl.span)
            p = p.parent
        return _NOT_AN_INSTANCE

    def _declared_type(self, decl: ast.Component, scope: ClassNode
                       ) -> tuple[ClassNode | None, Expanded | None, str | None]:
        """The class (None for Real etc.), its expansion and builtin type name of a
        declaration's own type: the same for every instance, so looked up once."""
        key = (id(decl), id(scope))
        if key not in self.declared_types:
            tname = decl.type_name.dotted
            if tname in BUILTIN_TYPES:
                self.declared_types[key] = (None, None, tname)
            else:
                lexical = self._scope(decl.type_name, scope)
                # a builtin enumeration (StateSelect) when the library has no such class
                cls = self._find_class(tname, lexical) or \
                    self.lib.lookup(tname, lexical, decl.type_name.span)
                exp = self._expand_checked(cls, decl.type_name.span)
                self.declared_types[key] = (cls, exp, exp.builtin)
        return self.declared_types[key]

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
            default = self.lib.lookup(decl.type_name.dotted, self._scope(decl.type_name, scope),
                                      decl.type_name.span)
            new = self._redeclared_class(outer.redeclare, decl, scope, pctx, default, path)
            # MLS §7.3.2: the constraining clause's modifiers are kept, the original
            # declaration's own modifiers are not; without a constraining clause the
            # declaration itself constrains, so its modifiers are kept (the MSL's
            # `replaceable SignalSource signalSource(final startTime = startTime)`
            # redeclared as a Step in every step source)
            kept = _mod_from_ast(decl.constrainedby.modification, pctx) \
                if decl.constrainedby is not None else own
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
            default = self.lib.lookup(decl.type_name.dotted, self._scope(decl.type_name, scope),
                                      decl.type_name.span)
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
        inst = Inst(path, cls, mod, decl, scope, builtin=builtin, prefixes=prefixes,
                    parent=parent)
        if builtin is None:
            p: Inst | None = parent
            while p is not None:  # `model M  M m; end M;` would never end
                if p.cls is cls:
                    raise MdlcError(f"'{path}' is an instance of '{cls.qualified}', which "
                                    f"contains it: a class cannot contain itself", decl.span)
                p = p.parent
        if builtin is not None:
            attrs = _merge(mod, self._type_attributes(exp)) if exp is not None else mod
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

    def _type_attributes(self, exp: Expanded) -> Mod:
        """The attributes a variable of this type has before its own modifiers."""
        if exp.type_attributes is None:
            attrs = Mod()
            for m, s in reversed(exp.short_mods):
                attrs = _merge(attrs, _mod_from_ast(m, Ctx(None, s)))
            exp.type_attributes = attrs
        return exp.type_attributes

    def _variable(self, inst: Inst, decl: ast.Component) -> None:
        # without modifiers a declaration gives the same variable in every instance
        # (its attributes come from its type alone): worked out once, then copied
        key = (id(decl), id(inst.cls)) if inst.mod is _NO_MOD else None
        if key in self.unmodified_variables:
            self.variables[inst.path] = FlatVariable(inst.path, *self.unmodified_variables[key])
            return
        shared = key is not None  # false once this variable adds equations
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
            if attrs.binding is not None and attrs.ctx is not None:
                self._check_binding_type(inst, attrs.binding, attrs.ctx)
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
        if var.variability == "parameter" and var.fixed is False and var.binding is not None:
            # MLS 8.6: a parameter with fixed = false is an unknown of the initialization
            # problem (structure computes it there); its binding is an initial equation
            owner = inst.path.rsplit(".", 1)[0] if "." in inst.path else ""
            self.initial_equations.append(FlatEquation(fx.Var(inst.path), var.binding, owner,
                                                       decl.span, "initial"))
            var.binding = None
            shared = False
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
            shared = False
        self.variables[inst.path] = var
        if shared:
            self.unmodified_variables[key] = tuple(getattr(var, f) for f in _VARIABLE_FIELDS)

    def _terminal(self, inst: Inst) -> None:
        """A physical connector instance (one across, one flow variable) is a terminal;
        a connector with flows of another shape is kept for the MLS connection equations."""
        exp = inst.expanded
        if exp is None or exp.kind != "connector":
            return
        domain = self._domain(inst.cls)  # type: ignore[arg-type]
        if domain is None:
            if any(c.flow for c, _ in exp.components):
                self.mls_connectors[inst.path] = inst
            return
        component = inst.path.rsplit(".", 1)[0] if "." in inst.path else ""
        self.terminals[inst.path] = Terminal(inst.path, domain, component, inst.decl.span
                                             if inst.decl else Span("", 0, 0))
        self.terminals_of.setdefault(component, []).append(inst.path)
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
        """The energy domain of a connector with one scalar potential and one scalar flow
        variable, identified by structure - (potential name, unit, flow name, unit) - so
        that connectors of two libraries with the same variables are one domain (a
        `SI.Voltage v` and a `Modelica.Units.SI.ElectricPotential v` are both "V").
        None for a signal connector and for other connectors with flows (several
        potentials or flows, arrays, records: connected by the MLS equations)."""
        exp = self.expand(cls)
        for c, _ in exp.components:
            if c.stream:
                raise MdlcError("stream connectors are not supported (stream variables, MLS "
                                f"chapter 15: '{c.name}' of '{cls.qualified}')", c.span)
        flows = [(c, s) for c, s in exp.components if c.flow]
        others = [(c, s) for c, s in exp.components if not c.flow and c.variability is None]
        if not flows:
            return None
        if len(flows) != 1 or len(others) != 1 or flows[0][0].dims or others[0][0].dims or \
                not self._is_real_scalar(*flows[0]) or not self._is_real_scalar(*others[0]):
            return None
        (pot, pot_scope), (flow, flow_scope) = others[0], flows[0]
        key = (pot.name, self._declared_unit(pot, pot_scope), flow.name,
               self._declared_unit(flow, flow_scope))
        if key not in self.domains:
            # named after the base connector: `PositivePin = Pin` and `connector Flange_a
            # extends Flange; end Flange_a;` are Pin's and Flange's domains
            while True:
                d = cls.ast
                if d.short is not None:
                    base = d.short.base
                elif len(d.extends) == 1 and not d.components:
                    base = d.extends[0].base
                else:
                    break
                cls = self.lib.lookup(base.dotted, cls.parent or self.lib.root, d.span)
            self.domains[key] = Domain(cls.qualified, pot.name, flow.name)
        return self.domains[key]

    def _is_real_scalar(self, decl: ast.Component, scope: ClassNode) -> bool:
        _, exp, builtin = self._declared_type(decl, scope)
        return builtin == "Real" and not (exp is not None and exp.dims)

    def _declared_unit(self, decl: ast.Component, scope: ClassNode) -> str:
        """The unit of a declaration: its own `unit = ...` modifier, else its type's."""
        mod = decl.modification
        for arg in (mod.arguments if mod is not None else ()):
            m = arg.modification
            if arg.name == ("unit",) and m is not None and isinstance(m.binding, ast.StringLit):
                return m.binding.value
        _, exp, _ = self._declared_type(decl, scope)
        if exp is None:
            return ""
        unit = self._type_attributes(exp).sub.get("unit")
        if unit is not None and isinstance(unit.binding, ast.StringLit):
            return unit.binding.value
        return ""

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
        if type(e) is fx.Num:
            return e.value  # the most frequent cases: a literal, a parameter
        if type(e) is fx.Var and not e.der and e.name in self.variables:
            return self.param_value(e.name, span)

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
        except ZeroDivisionError:
            # name the divisor, not the desugared text (div(a, b) is built of floor(a / b))
            divisor = self._zero_divisor(e, lookup)
            said = f": '{fx.to_text(divisor)}' is 0" if divisor is not None else ""
            raise MdlcError(f"division by zero in this expression{said}", span) from None
        except (ValueError, OverflowError, TypeError) as err:
            raise MdlcError(f"cannot evaluate {fx.to_text(e)}: {err}", span) from None

    def _zero_divisor(self, e: fx.Expr, lookup) -> fx.Expr | None:
        """The first divisor in e that is 0 (e's evaluation divided by zero)."""
        for n in fx.walk(e):
            if type(n) is fx.BinOp and n.op == "/":
                try:
                    if fx.evaluate(n.right, lookup) == 0.0:
                        return n.right
                except (ArithmeticError, ValueError, TypeError, MdlcError):
                    pass
        return None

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
        if isinstance(node, ast.NameRef):
            size = self._type_size(node, ctx)  # `Real x[E]`: E's literals index it
            if size is not None:
                return size
        value = self._structural_number(node, ctx)
        if value != int(value) or value < 0:
            raise MdlcError(f"an array size must be a non-negative integer, got {value:g}",
                            node.span)
        return int(value)

    def _structural_bool(self, node: ast.Expr, ctx: Ctx) -> bool:
        return bool(self._structural_number(node, ctx))

    # ------------------------------------------------------------ expressions

    def flatten(self, node: ast.Expr, ctx: Ctx) -> Value:
        # the most frequent nodes first
        if isinstance(node, ast.NameRef):
            return self._name(node, ctx)
        if isinstance(node, ast.Binary):
            if node.op in _RELATIONAL:
                self._check_comparison(node, ctx)
            left, right = self.flatten(node.left, ctx), self.flatten(node.right, ctx)
            try:
                out = self._binary(node, left, right)
            except DivisionByZero:
                raise MdlcError(f"division by zero in '{format_expr(node)}'", node.span) from None
            if type(out) is fx.Num and not math.isfinite(out.value):
                # only an overflow makes a non-finite number of finite ones
                raise MdlcError(f"'{format_expr(node)}' overflows: its value "
                                f"{out.value} is not a finite number", node.span)
            return out
        if isinstance(node, ast.Number):
            value = float(node.value)
            if not math.isfinite(value):
                raise MdlcError("this number is too large for a Real "
                                "(at most about 1.8e308)", node.span)
            return fx.Num(value)
        if isinstance(node, ast.Call):
            return self._call(node, ctx)
        if isinstance(node, ast.Unary):
            val = self.flatten(node.operand, ctx)
            if node.op == "-":
                return _map1(fx.neg, val)
            if node.op == "not":
                return _map1(fx.Not, val)
            return val
        if isinstance(node, ast.BoolLit):
            return fx.Num(1.0 if node.value else 0.0)
        f = lambda n: self.flatten(n, ctx)  # noqa: E731
        if isinstance(node, ast.IfExpr):
            # a constant condition selects its branch before the others are
            # flattened: `if n > 0 then x/n else 0` with the constant n = 0 is no
            # division by zero
            conds = [self._scalar(f(cond), cond.span) for cond, _ in node.branches]
            for c, (_, value) in zip(conds, node.branches):
                known = _literal_value(c)
                if known is None:
                    break
                if known:
                    return f(value)
            else:
                return f(node.else_value)
            # assertions made in a branch (a division's check) hold where it is taken
            n_assert = len(self.assertions)
            out = f(node.else_value)
            self._guard_assertions(n_assert, fx.Not(_any(conds)))
            for k in reversed(range(len(conds))):
                n_assert = len(self.assertions)
                value = f(node.branches[k][1])
                earlier = conds[:k]
                taken = conds[k] if not earlier else fx.Logic("and", fx.Not(_any(earlier)),
                                                              conds[k])
                self._guard_assertions(n_assert, taken)
                out = _map2(lambda a, b, c=conds[k]: fx.If(c, a, b), value, out, node.span)
            return out
        if isinstance(node, ast.ArrayLit):
            return [f(e) for e in node.elements]
        if isinstance(node, ast.MatrixLit):
            rows = [[f(e) for e in row] for row in node.rows]
            if any(isinstance(v, list) for row in rows for v in row):
                return matrix_literal(rows, node)  # [A, B; C, D] of arrays
            if len({len(row) for row in rows}) > 1:
                raise MdlcError("the rows of this matrix have different lengths", node.span)
            return rows
        if isinstance(node, ast.ArrayComp):
            return self._comprehension(node, ctx)
        if isinstance(node, ast.Range):
            return [fx.Num(v) for v in self._range(node, ctx)]
        if isinstance(node, _Computed):
            return node.value
        if isinstance(node, ast.StringLit):
            raise MdlcError("a string cannot be used in an equation", node.span)
        if isinstance(node, ast.EndMarker):
            if _END not in ctx.loop:
                raise MdlcError("'end' is only meaningful inside a subscript", node.span)
            return fx.Num(float(ctx.loop[_END]))
        if isinstance(node, ast.FunctionPartial):
            raise MdlcError("functions as arguments (`function f(...)`, MLS 12.4.2) are not "
                            "supported", node.span)
        raise MdlcError("this expression is not supported here", node.span)

    def _guard_assertions(self, first: int, guard: fx.Expr) -> None:
        for j in range(first, len(self.assertions)):
            a = self.assertions[j]
            self.assertions[j] = Assertion(fx.Logic("or", fx.Not(guard), a.condition),
                                           a.message, a.level, a.origin, a.span)

    def _comprehension(self, node: ast.ArrayComp, ctx: Ctx) -> Value:
        def build(k: int, c: Ctx) -> Value:
            if k == len(node.iterators):
                return self.flatten(node.element, c)
            it = node.iterators[k]
            values = self._iter_values(it, c, node.element)
            return [build(k + 1, c.with_loop(it.name, v)) for v in values]
        return build(0, ctx)

    def _iter_values(self, it: ast.ForIndex, ctx: Ctx, body=None) -> list[float]:
        """The values of a for-index; `body` (what the loop covers) gives the
        range of `for i loop` from the subscripts that i indexes (MLS 11.1.2.1)."""
        if it.range is None:
            if body is None:
                raise MdlcError(f"for-index '{it.name}' needs a range ('in 1:N')", it.span)
            return [float(k) for k in range(1, self._implicit_range(it, body, ctx) + 1)]
        if isinstance(it.range, ast.Range):
            return self._range(it.range, ctx)
        if isinstance(it.range, ast.NameRef):
            if it.range.dotted == "Boolean" and self._type_size(it.range, ctx) == 2:
                return [0.0, 1.0]  # false, true
            size = self._type_size(it.range, ctx)  # `for e in E`: E's literals in order
            if size is not None:
                return [float(k) for k in range(1, size + 1)]
        val = self.flatten(it.range, ctx)
        return [self._structural_value(e, it.span) for e in _flat_list(val)]

    def _implicit_range(self, it: ast.ForIndex, body, ctx: Ctx) -> int:
        """The size of every array dimension that `it` subscripts in body; they must agree."""
        sizes: list[tuple[int, ast.NameRef]] = []
        for ref, part, k in _subscript_uses(body, it.name):
            # x[a, i].y -> x[:, :]: the dimension i indexes is the shape's entry `k`
            parts = list(ref.parts[:part + 1])
            before = sum(len(p.subscripts) for p in parts[:-1]) + k
            parts = [ast.NamePart(p.ident, tuple(ast.Colon(ref.span) for _ in p.subscripts))
                     for p in parts]
            shape = _shape(self.flatten(ast.NameRef(tuple(parts), ref.span, ref.is_global),
                                        ctx))
            sizes.append((shape[before], ref))
        if not sizes:
            raise MdlcError(f"for-index '{it.name}' has no range and indexes no array, so its "
                            "range cannot be deduced ('in 1:N')", it.span)
        for n, ref in sizes[1:]:
            if n != sizes[0][0]:
                raise MdlcError(f"for-index '{it.name}' has no range and indexes arrays of "
                                f"different sizes ({sizes[0][1].dotted}: {sizes[0][0]}, "
                                f"{ref.dotted}: {n})", it.span)
        return sizes[0][0]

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
        if not isinstance(a, list) and not isinstance(b, list):  # scalars: the common case
            if op in ("+", ".+"):
                return fx.add(a, b)
            if op in ("-", ".-"):
                return fx.sub(a, b)
            if op in ("*", "/", "^", ".*", "./", ".^"):
                return _arith(op[-1], a, b)
        if op in ("+", "-", ".+", ".-"):
            o = op[-1]
            return _map2(lambda x, y: fx.add(x, y) if o == "+" else fx.sub(x, y), a, b, node.span)
        if op == "^" and isinstance(a, list):
            return self._matrix_power(a, b, node)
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

    def _matrix_power(self, a: list, b: Value, node: ast.Binary) -> Value:
        """A^n of a square matrix (MLS 10.6.4): the product A*A*...*A, the identity
        for n = 0; '.^' is the element-wise power."""
        shape = _shape(a)
        if len(shape) != 2 or shape[0] != shape[1]:
            raise MdlcError(f"'^' of an array needs a square matrix (this one is "
                            f"{'x'.join(map(str, shape))}); use '.^' for the element-wise power",
                            node.span)
        n = self._structural_value(self._scalar(b, node.span), node.span) \
            if not isinstance(b, list) else -1
        if n != int(n) or n < 0:
            raise MdlcError("the exponent of a matrix power must be an Integer >= 0 known at "
                            "compile time", node.span)
        if n == 0:
            return [[fx.ONE if i == j else fx.ZERO for j in range(shape[0])]
                    for i in range(shape[0])]
        result: Value = a
        for _ in range(int(n) - 1):
            result = _matmul(result, a, node.span)  # type: ignore[arg-type]
        return result

    def _call(self, node: ast.Call, ctx: Ctx) -> Value:
        name = node.func.dotted
        args = node.args
        f = lambda n: self.flatten(n, ctx)  # noqa: E731
        if name == "der":
            self._nargs(node, 1)
            return _map1(_der, f(args[0]))
        if name == "smooth":  # smooth(p, e) is e, with a promise of p continuous derivatives
            self._nargs(node, 2)
            return f(args[1])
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
            if name == "fill":  # fill(s, n1, n2, ...): s may be an array
                value, dims_args = f(args[0]), args[1:]
            dims = [self._structural_int(d, ctx) for d in dims_args]
            return _filled(value, dims)
        if name in ("integer", "Integer"):
            self._nargs(node, 1)
            return _map1(lambda e: fx.Call("floor", (e,)), f(args[0]))
        if name in ("div", "mod", "rem"):
            self._nargs(node, 2)
            a, b = f(args[0]), f(args[1])
            try:
                out = _map2(_INTEGER_DIVISION[name], a, b, node.span)
            except DivisionByZero:
                raise MdlcError(f"division by zero in '{format_expr(node)}'", node.span) from None
            if self.divisor_checks is not None:
                # at run time, a divisor that is zero stops the run naming the call as
                # written (its desugared form would only give an inf or NaN variable)
                for d in _flat_list(b):
                    if type(d) is not fx.Num:
                        cond = fx.Call("noEvent", (fx.Compare("<>", d, fx.ZERO),))
                        self.assertions.append(Assertion(
                            cond, f"division by zero in '{format_expr(node)}'", "error",
                            self.divisor_checks, node.span))
            return out
        if name == "abs" and len(args) == 1:
            return _map1(lambda e: fx.Call("abs", (e,)), f(args[0]))
        if name in fx.FUNCTIONS:
            self._nargs(node, fx.FUNCTIONS[name])
            vals = [f(a) for a in args]
            if len(vals) == 1:
                return _map1(lambda e: fx.Call(name, (e,)), vals[0])
            return _map2(lambda x, y: fx.Call(name, (x, y)), vals[0], vals[1], node.span)
        if name in ARRAY_BUILTINS and not node.func.is_global:
            return self._array_builtin(node, ctx)
        cls = self._find_class(name, self._scope(node.func, ctx.lexical))
        if cls is not None and cls.ast.kind == "function":
            builtin = _builtin_external(cls)
            if builtin is not None:
                return self._call(self._as_builtin_call(cls, builtin, node), ctx)
            return self._user_call(cls, node, ctx)
        if name in _NOT_SUPPORTED:
            self._unsupported_builtin(node)
        enum = self._enumeration(cls)
        if enum is not None:  # E(i)
            return self._enum_conversion(enum, node, f(args[0]) if args else fx.ZERO)
        raise MdlcError(f"unknown function '{name}'", node.func.span)

    def _as_builtin_call(self, cls: ClassNode, builtin: str, node: ast.Call) -> ast.Call:
        """A call of a function declared `external "builtin" y = sin(u)` (the MSL's
        Modelica.Math.sin) as the call of the builtin, arguments in its input order."""
        inputs = [c.name for c, _ in self.expand(cls).components if c.causality == "input"]
        args = list(node.args)
        for arg_name, value in node.named_args:
            if arg_name not in inputs:
                raise MdlcError(f"function '{cls.qualified}' has no input '{arg_name}'",
                                node.span)
            k = inputs.index(arg_name)
            args += [None] * (k + 1 - len(args))
            if args[k] is not None:
                raise MdlcError(f"input '{arg_name}' of '{cls.qualified}' is given twice",
                                node.span)
            args[k] = value
        if None in args or len(args) != fx.FUNCTIONS[builtin]:
            raise MdlcError(f"'{cls.qualified}' takes {fx.FUNCTIONS[builtin]} argument(s)",
                            node.span)
        func = ast.NameRef((ast.NamePart(builtin, ()),), node.func.span)
        return ast.Call(func, tuple(args), (), node.span)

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
        if ref.is_global:  # `.A.b`: a constant of a class, never a component
            return self._class_constant(ref, Ctx(None, self.lib.root))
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
            if isinstance(node, Inst) and node.expanded is not None and \
                    part.ident in node.children:
                node = node.children[part.ident]  # already instantiated: the common case
            else:
                node = self._select_child(node, part.ident, ref, k == 0)
                if node is _NOT_AN_INSTANCE:
                    return node
            if part.subscripts:
                node = self._subscript(node, part.subscripts, ctx, ref)
        return node

    def _select_child(self, node, ident: str, ref: ast.NameRef, first: bool):
        if isinstance(node, Inst) and node.expanded is not None:
            try:
                return self.child(node, ident, ref.span)
            except KeyError:
                if first:
                    return _NOT_AN_INSTANCE
                names = {c.name for c, _ in node.expanded.components}
                raise MdlcError(f"'{node.path or node.cls.qualified}' has no element '{ident}'",
                                ref.span, notes=_did_you_mean(ident, names)) from None
        if isinstance(node, list):
            return [self._select_child(n, ident, ref, first) for n in node]
        if isinstance(node, ArrayInst):
            return [self._select_child(n, ident, ref, first) for n in node.elements]
        if node is None:
            raise MdlcError(f"'{ref.dotted}' refers to a disabled conditional component",
                            ref.span)
        raise MdlcError(f"'{node.path}' has no element '{ident}'", ref.span)

    def _subscript(self, node, subs: tuple, ctx: Ctx, ref: ast.NameRef):
        """x[s1, s2, ...]: s1 selects along the first dimension, s2 along the
        second of every element s1 selected, and so on (x[:, j] is column j)."""
        if not subs:
            return node
        picked, many = self._index_one(node, subs[0], ctx, ref)
        if len(subs) == 1:
            return picked
        if many:
            return [self._subscript(n, subs[1:], ctx, ref) for n in picked]
        return self._subscript(picked, subs[1:], ctx, ref)

    def _index_one(self, node, sub, ctx: Ctx, ref: ast.NameRef):
        """(what sub selects of node's first dimension, whether it is a list of
        selected elements (':' or a vector of indices) rather than one)."""
        elements = node.elements if isinstance(node, ArrayInst) else node
        if not isinstance(elements, list):
            raise MdlcError(f"'{ref.dotted}' is not an array", ref.span)
        if isinstance(sub, ast.Colon):
            return list(elements), True
        if not isinstance(sub, (ast.Number, ast.NameRef)) and _has_end(sub):
            ctx = ctx.with_loop(_END, float(len(elements)))  # `end`: this dimension's size
        val = self.flatten(sub, ctx)
        if isinstance(val, fx.Num) and 1 <= val.value <= len(elements) \
                and val.value == int(val.value):
            return elements[int(val.value) - 1], False  # a literal or for-index: the common case
        indices = _flat_list(val) if isinstance(val, list) else [val]
        picked = []
        for e in indices:
            k = self._structural_value(e, sub.span)
            if k != int(k) or not 1 <= k <= len(elements):
                raise MdlcError(f"index {k:g} is out of range 1:{len(elements)} for "
                                f"'{ref.dotted}'", sub.span)
            picked.append(elements[int(k) - 1])
        return (picked, True) if isinstance(val, list) else (picked[0], False)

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
        if node.var is None:  # made once: a variable is usually referenced several times
            node.var = fx.Var(node.path)
        return node.var

    def _class_constant(self, ref: ast.NameRef, ctx: Ctx) -> Value:
        """A reference such as `Constants.pi`: a constant declared in a class, or
        `pi` after `import Modelica.Constants.pi` (or `.*`)."""
        parts = [p.ident for p in ref.parts]
        for split in range(len(parts) - 1, 0, -1):
            cls, mods = self._package_of(parts[:split], ctx)
            if cls is None:
                continue
            if len(parts) - split != 1:
                break
            enum = self._enumeration(cls)
            if enum is not None:
                return self._enum_literal(enum, parts[split], ref.span)
            value = self._constant_of(cls, parts[split], mods)
            if value is None:
                break
            return value
        if len(parts) == 1:
            value = self._imported_constant(parts[0], ctx.lexical)
            if value is not None:
                return value
        names = {c.name for c, _ in ctx.inst.expanded.components} if ctx.inst and \
            ctx.inst.expanded else set()
        raise MdlcError(f"unknown name '{ref.dotted}'", ref.span,
                        notes=_did_you_mean(parts[0], names | set(ctx.loop)))

    def _constant_of(self, cls: ClassNode, name: str,
                     mods: list[tuple[ast.Modification, ClassNode]] = ()) -> Value | None:
        """The value of constant `name` of class cls: the package's modifiers
        (`package M = Base(y = 7)`, a redeclaration's `redeclare package Medium =
        Other(y = 7)`) before the declared binding."""
        exp = self.expand(cls)
        decl, _ = exp.by_name.get(name, (None, None))
        if decl is None or decl.variability != "constant":
            return None
        for m, scope in list(mods) + list(reversed(exp.short_mods)):
            value = _mod_from_ast(m, Ctx(None, scope)).sub.get(name)
            if value is not None and value.binding is not None:
                return self.flatten(value.binding, Ctx(None, scope))
        if decl.modification is None or decl.modification.binding is None:
            return None
        return self.flatten(decl.modification.binding, Ctx(None, cls))

    def _imported_constant(self, name: str, scope: ClassNode | None) -> Value | None:
        """`name` imported as a constant by an import clause of scope or an enclosing
        class. MLS 13.2.1: a protected element cannot be imported (an unqualified
        import brings only public ones), and a name that two unqualified imports
        of one scope provide is ambiguous."""
        while scope is not None:
            found: list[tuple[ast.Import, Value]] = []
            for imp in scope.imports:
                if imp.wildcard:
                    cls, const = self.lib.find(".".join(imp.path), self.lib.root), name
                elif (imp.alias or imp.path[-1]) == name and len(imp.path) > 1:
                    cls = self.lib.find(".".join(imp.path[:-1]), self.lib.root)
                    const = imp.path[-1]
                else:
                    continue
                if cls is None:
                    continue
                decl, _ = self.expand(cls).by_name.get(const, (None, None))
                if decl is not None and decl.protected and decl.variability == "constant":
                    if imp.wildcard:
                        continue  # `import P.*` brings only P's public elements
                    raise MdlcError(f"'{cls.qualified}.{const}' is protected and cannot be "
                                    "imported", imp.span)
                value = self._constant_of(cls, const)
                if value is None:
                    continue
                if not imp.wildcard:
                    return value  # a qualified import names it: no ambiguity
                found.append((imp, value))
            if len(found) > 1:
                raise MdlcError(f"'{name}' is ambiguous: the unqualified imports of "
                                f"{', '.join('.'.join(i.path) for i, _ in found)} all provide "
                                "it", found[1][0].span)
            if found:
                return found[0][1]
            scope = scope.parent
        return None

    def _package_of(self, parts: list[str], ctx: Ctx
                    ) -> tuple[ClassNode | None, list[tuple[ast.Modification, ClassNode]]]:
        """The class `a.b` names where ctx looks it up, with the modifiers of a
        redeclaration: `Medium` in an instance given `redeclare package Medium =
        Other(...)` is Other (MLS 7.3), not the declared default."""
        sub = ctx.inst.mod.sub.get(parts[0]) if ctx.inst is not None else None
        red = sub.redeclare if sub is not None else None
        if red is None or ctx.inst is None or ctx.inst.cls is None or \
                self.lib.find(parts[0], ctx.inst.cls) is None:
            return self._find_class(".".join(parts), ctx.lexical), []
        cls = self.lib.lookup(red.type_name, red.lexical, red.span)
        mods = [(red.class_mod, red.lexical)] if red.class_mod is not None else []
        if len(parts) > 1:
            return self.lib.find(".".join(parts[1:]), cls), []
        return cls, mods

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
                self._equation(eq, self._ctx(node, scope), node.path, self.equations, kind)
            for eq, scope in exp.initial_equations:
                self._equation(eq, self._ctx(node, scope), node.path, self.initial_equations,
                               "initial")
            for alg, scope in exp.algorithms:
                self._algorithm(alg, self._ctx(node, scope), node.path, self.equations, kind)
            for alg, scope in exp.initial_algorithms:
                # symbolic execution as for an algorithm: one initial equation per
                # variable it assigns (MLS 11.1: it runs once, at the initialization)
                n_when = len(self.when_clauses)
                self._algorithm(alg, self._ctx(node, scope), node.path,
                                self.initial_equations, "initial")
                if len(self.when_clauses) != n_when:
                    raise MdlcError("an initial algorithm cannot contain a when-statement",
                                    alg.span)
            if exp.branches:
                self._branches(node, exp, self.equations[start:])
            elif node.path:
                self._terminal_edges(node, start)
            kids = [node.children.get(c.name) for c, _ in exp.components
                    if c.inner_outer != "outer" or _owned(node.children.get(c.name), node)]
            # (an outer component's equations are its inner's, made there)
            stack.extend(reversed(_containers(kids)))

    def _equation(self, eq: ast.Equation, ctx: Ctx, origin: str,
                  out: list[FlatEquation], kind: str) -> None:
        if isinstance(eq, ast.SimpleEquation):
            checks = self.divisor_checks
            self.divisor_checks = origin if kind != "initial" else None
            try:
                lhs = self.flatten(eq.lhs, ctx)
                rhs = self.flatten(eq.rhs, ctx)
            finally:
                self.divisor_checks = checks
            if not isinstance(lhs, list) and not isinstance(rhs, list):
                out.append(FlatEquation(lhs, rhs, origin, eq.span, kind))
                return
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
        elif isinstance(eq, ast.TupleEquation):  # (a, , c) = f(x): one equation per output
            values = self._tuple_call(eq.call, len(eq.targets), ctx)
            for target, value in zip(eq.targets, values):
                if target is not None:
                    lhs = self._scalar(self.flatten(target, ctx), target.span)
                    out.append(FlatEquation(lhs, value, origin, eq.span, kind))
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
        for value in self._iter_values(it, ctx, eq.body):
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

    # ------------------------------------------------------------ annotation

    def _experiment(self, cls: ClassNode) -> Experiment:
        """experiment(StartTime, StopTime, Interval, Tolerance), each value checked
        where it is written: the simulator would refuse it without a position."""
        ann = cls.ast.annotation
        values: dict[str, float] = {}
        spans: dict[str, Span] = {}
        if ann is not None:
            for arg in ann.modification.arguments:
                if arg.name == ("experiment",) and arg.modification is not None:
                    for sub in arg.modification.arguments:
                        m = sub.modification
                        if m is not None and m.binding is not None:
                            e = self._scalar(self.flatten(m.binding, Ctx(None, cls)), sub.span)
                            values[sub.name[0]] = self.eval_number(e, sub.span)
                            spans[sub.name[0]] = sub.span
        for name, value in values.items():
            if not math.isfinite(value):
                raise MdlcError(f"experiment {name} must be a finite number, got {value}",
                                spans[name])
        start = values.get("StartTime", 0.0)
        stop = values.get("StopTime", 1.0)
        if stop <= start:
            raise MdlcError(f"experiment StopTime ({stop:g}) must be after StartTime "
                            f"({start:g})", spans.get("StopTime", spans.get("StartTime")))
        interval = values.get("Interval")
        if interval is not None and interval <= 0:
            raise MdlcError(f"experiment Interval must be positive, got {interval:g}",
                            spans["Interval"])
        tolerance = values.get("Tolerance", 1e-6)
        if not 0 < tolerance < 1:
            raise MdlcError(f"experiment Tolerance must lie between 0 and 1 (a relative "
                            f"error), got {tolerance:g}", spans["Tolerance"])
        return Experiment(start, stop, interval, tolerance)


def _any(conds: list[fx.Expr]) -> fx.Expr:
    out = conds[0]
    for c in conds[1:]:
        out = fx.Logic("or", out, c)
    return out


def _literal_value(e: fx.Expr) -> float | None:
    """e's value when it is made of numbers alone (`1 > 2`), else None."""
    if type(e) is fx.Num:
        return e.value
    if any(type(n) in (fx.Var, fx.Time, fx.Call) for n in fx.walk(e)):
        return None
    try:
        return fx.evaluate(e, lambda v: 0.0)
    except (ArithmeticError, ValueError):
        return None


def _owned(node, parent: Inst) -> bool:
    """Is node (a component of parent's) parent's own, not an outer's inner instance?"""
    while isinstance(node, ArrayInst):
        if not node.elements:
            return True
        node = node.elements[0]
    return not isinstance(node, Inst) or node.parent is parent


_END = "\0end"  # the key of `end`'s value among the loop indices of a Ctx


def _has_end(node) -> bool:
    """Does a subscript use `end` (of its own array: not inside a nested subscript)?"""
    if isinstance(node, ast.EndMarker):
        return True
    if isinstance(node, ast.NameRef):
        return False
    if isinstance(node, tuple):
        return any(_has_end(x) for x in node)
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        return any(_has_end(getattr(node, f.name)) for f in dataclasses.fields(node)
                   if f.name != "span")
    return False


def _subscript_uses(node, name: str):
    """(reference, part index, subscript index) of every `x[.., name, ..]` in node
    (an AST node or a tuple of them), where a subscript is the bare name."""
    if isinstance(node, tuple):
        for x in node:
            yield from _subscript_uses(x, name)
        return
    if isinstance(node, ast.NameRef):
        for p, part in enumerate(node.parts):
            for k, sub in enumerate(part.subscripts):
                if isinstance(sub, ast.NameRef) and len(sub.parts) == 1 and \
                        sub.parts[0].ident == name and not sub.parts[0].subscripts:
                    yield node, p, k
                else:
                    yield from _subscript_uses(sub, name)
        return
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        for f in dataclasses.fields(node):
            if f.name != "span":
                yield from _subscript_uses(getattr(node, f.name), name)


def _builtin_external(cls: ClassNode) -> str | None:
    """The builtin a function stands for when it is declared `external "builtin"`
    (with the call `y = name(u)` or none: its own name), if mdlc has that builtin."""
    ext = cls.ast.external
    if ext is None or ext.language != "builtin":
        return None
    name = ext.function.dotted if ext.function is not None else cls.name
    return name if name in fx.FUNCTIONS else None


def _modified(parent_mod: Mod, decl: ast.Component) -> bool:
    """Does the parent's modifier reach the declaration: modify it, or redeclare the
    class its type name starts with?"""
    sub = parent_mod.sub
    if not sub:
        return False
    if decl.name in sub:
        return True
    first = sub.get(decl.type_name.parts[0].ident)
    return first is not None and first.redeclare is not None


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _add_index(path: str, k: int) -> str:
    """'x[2]' + 3 -> 'x[2,3]' for the elements of a multi-dimensional array."""
    return f"{path[:-1]},{k}]"


def _split_mod(el: Elaborator, mod: Mod, k: int, n: int, path: str) -> Mod:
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
