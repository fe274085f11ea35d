"""Connections and terminal graphs: what the graph stage needs from elaborate.

Part of the elaborate stage.

* connect(a, b) of physical connectors (one across, one flow variable) is
  kept as an ir.flat.Connection between terminals; Kirchhoff's laws are left
  to graph/normaltree. MultiBody frames are kept as frame connections for the
  multibody stage. Signal connectors become equations `a = b`, member by
  member, here.
* Signal causality (MLS §9.3): each connection set has exactly one source
  and every input of a part gets a value.
* Each component's `branch` declarations become terminal-graph Edges, each
  classified (store, driver, dissipator; transformer partners) from the
  component's own equations by a structural matching.
"""
from __future__ import annotations

from ..ir import ast
from ..ir import expr as fx
from ..ir.flat import (REFERENCE, Connection, Edge, ElementKind, FlatEquation, FlatVariable,
                       Terminal)
from ..ir.source import MdlcError, Span
from ..library import ClassNode
from ..structure.matching import maximum_matching
from .instances import _NOT_AN_INSTANCE, Ctx, Expanded, Inst, _flat_insts
from .values import _PARAMETRIC


class Connections:
    """The connection part of Elaborator (a mixin of it): uses its resolve(),
    child(), flatten() and the `terminals`, `variables` and connection lists."""

    # ------------------------------------------------------------ connect-equations

    def _connect(self, eq: ast.ConnectEquation, ctx: Ctx, out: list[FlatEquation]) -> None:
        if self._in_disabled_component(eq.a, ctx) or self._in_disabled_component(eq.b, ctx):
            return  # a connector of a disabled conditional component (MLS §4.4.5)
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

    def _in_disabled_component(self, ref: ast.NameRef, ctx: Ctx) -> bool:
        """Does ref name a connector inside a disabled conditional component
        (`addD.u1` of `Add addD if with_D`)?"""
        for k in range(1, len(ref.parts)):
            if self.resolve(ast.NameRef(ref.parts[:k], ref.span, ref.is_global), ctx) is None:
                return True
        return False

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
                      out: list[FlatEquation], scope: str) -> None:
        if x.path in self.terminals or y.path in self.terminals:
            tx, ty = self.terminals.get(x.path), self.terminals.get(y.path)
            if tx is None or ty is None or tx.domain != ty.domain:
                raise MdlcError(f"cannot connect '{x.path}' ({_kind(tx)}) to '{y.path}' "
                                f"({_kind(ty)})", eq.span)
            for t in (tx, ty):
                self.connected.add(t.name)
                if t.component == scope:
                    self.outside_connected.add(t.name)
            self.connections.append(Connection(x.path, y.path, eq.span))
            return
        if x.path in self.mls_connectors or y.path in self.mls_connectors:
            mx = [(n, flow) for n, _, flow in self._connector_members(x)]
            my = [(n, flow) for n, _, flow in self._connector_members(y)]
            if mx != my:
                raise MdlcError(f"cannot connect '{x.path}' and '{y.path}': their connector "
                                f"types do not match", eq.span)
            self.mls_links.append((x.path, y.path, scope, eq.span))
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

    def _connector_members(self, inst: Inst) -> list[tuple[str, str, bool]]:
        """The scalar variables of a connector: (name inside it, flat name, is a flow)."""
        if inst.builtin is not None:
            return [("", inst.path, bool(inst.prefixes[2]))]
        out = []
        for comp, _ in inst.expanded.components:  # type: ignore[union-attr]
            if comp.variability is not None:
                continue  # parameters and constants take no part in a connection
            for sub in _flat_insts(self.child(inst, comp.name, None)):
                if sub is not None:
                    out += [(f"{comp.name}{n and '.' + n}", path, flow or comp.flow)
                            for n, path, flow in self._connector_members(sub)]
        return out

    def _mls_connection_equations(self) -> None:
        """MLS 9.2 for the connectors that define no energy domain (several potentials or
        flows, arrays, records): the connects form connection sets of (connector, side),
        a connector being *inside* in a connect of an enclosing component and *outside*
        in its own component's connect. In each set the potentials are equal and the
        flows sum to zero, inside ones with +, outside ones with -; an inside connector
        in no connect is a set of its own, so its flows are zero."""
        parent: dict[tuple[str, bool], tuple[str, bool]] = {}

        def find(n: tuple[str, bool]) -> tuple[str, bool]:
            while parent.setdefault(n, n) != n:
                n = parent[n]
            return n
        spans: dict[tuple[str, bool], Span] = {}
        for a, b, scope, span in self.mls_links:
            ends = []
            for path in (a, b):
                owner = path.rsplit(".", 1)[0] if "." in path else ""
                end = (path, owner != scope)  # (connector, is inside)
                spans.setdefault(end, span)
                ends.append(end)
            ra, rb = find(ends[0]), find(ends[1])
            if ra != rb:
                parent[ra] = rb
        for path, inst in self.mls_connectors.items():
            if path.rsplit(".", 1)[0] if "." in path else "":
                find((path, True))  # a connector of a part: inside at its parent's level
        sets: dict[tuple[str, bool], list[tuple[str, bool]]] = {}
        for end in parent:
            sets.setdefault(find(end), []).append(end)
        for members in sets.values():
            span = next((spans[m] for m in members if m in spans),
                        self.component_spans.get(members[0][0].rsplit(".", 1)[0]))
            scalars = [(inside, self._connector_members(self.mls_connectors[path]))
                       for path, inside in members]
            first = scalars[0][1]
            for k, (_, var, flow) in enumerate(first):
                if flow:
                    terms = [(+1 if inside else -1, fx.Var(ms[k][1])) for inside, ms in scalars]
                    self.equations.append(FlatEquation(fx.ZERO, fx.signed_sum(terms),
                                                       "connect", span, "connect"))
                else:
                    for _, ms in scalars[1:]:
                        self.equations.append(FlatEquation(fx.Var(var), fx.Var(ms[k][1]),
                                                           "connect", span, "connect"))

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
            for name in _names(eq):
                o = owner(name)
                if o and eq.origin != o and not eq.origin.startswith(o + "."):
                    external.add(name)  # an equation of an enclosing model sets it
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
        edges: list[tuple] = []  # (domain, from, to, across, through, span) of each branch
        for br, scope in exp.branches:
            ctx = self._ctx(inst, scope)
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
            edges.append((domains.pop(), ends[0], ends[1], across, through, br.span))
        self._add_edges(inst.path, edges, [_names(e) for e in own_equations], False)

    def _add_edges(self, path: str, edges: list[tuple], incid: list[dict[str, bool]],
                   follow_aliases: bool) -> None:
        """Classify a component's edges (domain, from, to, across, through, span) from its
        own equations (`incid`, one _names() each) and add them to the terminal graph."""
        # the classes depend only on the shape of the component's equations (names
        # relative to the component, derivative flags, the variables' kinds): the
        # instances of one class mostly share it, so it is classified once
        prefix = path + "." if path else ""
        shape = (follow_aliases, _edge_shape(prefix, edges, incid, self.variables))
        classes = self.edge_classes.get(shape)
        if classes is None:
            unclassified = [Edge(path, *e[:5], ElementKind.DISSIPATOR, e[5]) for e in edges]
            partners = _transformer_partners(unclassified, incid, self.variables)
            found = []
            for edge in unclassified:
                kind, state = _classify(edge, unclassified, incid, self.variables,
                                        follow_aliases)
                found.append((kind, _relative(prefix, partners.get(edge.across, "")),
                              _relative(prefix, state)))
            classes = self.edge_classes[shape] = tuple(found)
        for (domain, start, end, across, through, span), (kind, partner, state) in \
                zip(edges, classes):
            self.edges.append(Edge(path, domain, start, end, across, through, kind, span,
                                   _absolute(prefix, partner), _absolute(prefix, state)))

    def _terminal_edges(self, inst: Inst, start: int) -> None:
        """The terminal graph of a component without `branches` (an MSL-style component
        that writes its connector variables into plain equations).

        Two terminals a, b of one domain whose equations are those of a two-terminal
        element - `u = a.e - b.e` and two equations implying `a.f = w` and
        `b.f = -w` (`0 = a.f + b.f; w = a.f`, or `b.f = -w; w = a.f`, either side
        of `=`, any signs that mean the same) for component variables u, w - become
        one edge a -> b with across u and through w, exactly what `branches u, w :
        a -> b;` would give, and those three equations are dropped (the graph's
        equations and the connector equations replace them). Every other terminal
        becomes a terminal edge from its node to the domain's reference node with the
        connector's potential as across and its flow as through: its tree equation is
        the MLS connection equation (equal potentials, flows summing to zero, zero
        flow at an unconnected connector)."""
        path = inst.path
        terms = [t for t in self.terminals_of.get(path, ()) if t not in self.outside_connected]
        if not terms:
            return
        own = self.equations[start:]
        n_unbalanced = len(self.imbalanced)
        self._check_local_balance(inst, len(own) + sum(
            len(self.binding_equations.get(t, ())) for t in self.terminals_of[path]))
        balanced = len(self.imbalanced) == n_unbalanced
        pairs, used = _two_terminal_elements(own, terms, self.terminals, self.variables,
                                             path + ".")
        if used:
            own = [e for k, e in enumerate(own) if k not in used]
            self.equations[start:] = own
        incid = [_names(e) for e in own]
        for t in terms:  # `Real T = ...` modifiers on a connector's variables count too
            incid += [_names(e) for e in self.binding_equations.get(t, ())]
        edges = list(pairs)
        paired = {e[1] for e in pairs} | {e[2] for e in pairs}
        for t in terms:
            if t in paired:
                continue
            domain = self.terminals[t].domain
            across, through = f"{t}.{domain.across}", f"{t}.{domain.through}"
            if not any(across in s or through in s for s in incid) and \
                    not (balanced and t in self.connected):
                # a connector its (balanced) component leaves to the connections is fine:
                # MLS 9.2 gives its potential and flow (the compliance suite's
                # SimpleEquations); in an unbalanced component it is the likely mistake
                raise MdlcError(f"component '{path}' has no equations for its connector "
                                f"'{t}': neither '{across}' nor '{through}' appears in them, "
                                f"and it is not connected inside the component",
                                self.component_spans.get(path) or self.terminals[t].span)
            edges.append((domain, t, REFERENCE, across, through, self.terminals[t].span))
        self._add_edges(path, edges, incid, True)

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


    def _check_local_balance(self, inst: Inst, n_equations: int) -> None:
        """MLS 4.7 local balance of a leaf component: its equations must number its
        unknowns less its connectors' flows (which the connections determine). Only
        counted for components of plain continuous variables and terminals."""
        exp = inst.expanded
        if exp is None or exp.algorithms:
            return
        unknowns = flows = 0
        for comp, _ in exp.components:
            for node in _flat_insts(self.child(inst, comp.name, None)):
                if node is None:
                    continue
                if node.builtin is not None:
                    var = self.variables.get(node.path)
                    if var is None or var.variability in _PARAMETRIC:
                        continue
                    if var.variability != "continuous":
                        return  # discrete variables: their equations are in when-clauses
                    unknowns += var.causality != "input"
                elif node.path in self.terminals:
                    unknowns, flows = unknowns + 2, flows + 1
                else:
                    return  # a part, a record, another kind of connector
        if n_equations != unknowns - flows:
            where = self.component_spans.get(inst.path)
            self.imbalanced.append(
                f"{where}: component '{inst.path}' ({inst.cls.qualified if inst.cls else ''}) "
                f"has {n_equations} equations, a balanced one {unknowns - flows} (its "
                f"{unknowns} unknowns less the {flows} flows its connections determine)")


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


def _kind(t: Terminal | None) -> str:
    return f"domain {t.domain.name}" if t else "a signal connector"


# ============================================================ edge classification

def _names(eq: FlatEquation) -> dict[str, bool]:
    """The names of the variables in eq, each with whether eq has its derivative
    der(name). A hot path: one walk by type, and no sets of Vars (their hash is a
    Python function)."""
    names: dict[str, bool] = {}
    stack = [eq.lhs, eq.rhs]
    while stack:
        n = stack.pop()
        t = type(n)
        if t is fx.Var:
            names[n.name] = names.get(n.name, False) or n.der == 1
        elif t is fx.BinOp or t is fx.Compare or t is fx.Logic:
            stack += (n.left, n.right)
        elif t is fx.Neg or t is fx.Not:
            stack.append(n.operand)
        elif t is fx.Call:
            stack += n.args
        elif t is fx.If:
            stack += (n.cond, n.then, n.orelse)
    return names


def _relative(prefix: str, name: str) -> str:
    """A name relative to the component with that prefix; '\0' marks one outside it."""
    return name[len(prefix):] if name.startswith(prefix) else "\0" + name


def _absolute(prefix: str, rel: str) -> str:
    return rel[1:] if rel.startswith("\0") else prefix + rel


def _edge_shape(prefix: str, edges: list[tuple], incid: list[dict[str, bool]],
                variables: dict[str, FlatVariable]) -> tuple:
    """What _classify and _transformer_partners read, with the component's names
    made relative: equal shapes give equal edge classes (a hot path: no calls)."""
    n = len(prefix)
    get = variables.get
    shape: list = []
    for _, _, _, across, through, _ in edges:
        for name in (across, through):
            var = get(name)
            shape.append(name[n:] if name.startswith(prefix) else "\0" + name)
            shape.append(None if var is None else (var.variability, var.causality))
    for s in incid:
        shape.append(len(s))
        for name, der in s.items():
            var = get(name)
            shape.append(name[n:] if name.startswith(prefix) else "\0" + name)
            shape.append(der)
            shape.append(None if var is None else (var.variability, var.causality))
    return (len(edges), *shape)


def _classify(edge: Edge, edges: list[Edge], incid: list[dict[str, bool]],
              variables: dict[str, FlatVariable], follow_aliases: bool = False
              ) -> tuple[ElementKind, str]:
    """The element class of an edge, from the variables of its component's own
    equations (`incid`, one _names() per equation).

    A store is an edge whose across (or through) variable is differentiated.
    Otherwise: if the equations can be solved for the other unknowns when the
    through variable is given, but not when the across is given, the element
    fixes its across (an across driver: source, short); the reverse is a
    through driver (current source, open circuit); both is a dissipator.

    With follow_aliases (a terminal edge, whose across and through are connector
    variables) the differentiated variable may be an alias of the edge's
    variable (`T = port.T; C*der(T) = port.Q_flow`); it is returned with the
    class as the store's state ('' when it is the edge's own variable).
    """
    if variables[edge.across].causality == "input":
        return ElementKind.ACROSS_DRIVER, ""  # e.g. a signal-controlled voltage source
    if variables[edge.through].causality == "input":
        return ElementKind.THROUGH_DRIVER, ""
    other_edges = {n for e in edges if e is not edge for n in (e.across, e.through)}
    for own, other, kind in ((edge.across, edge.through, ElementKind.ACROSS_STORE),
                             (edge.through, edge.across, ElementKind.THROUGH_STORE)):
        names = _aliases(own, incid, other_edges | {other}, variables) if follow_aliases \
            else [own]
        for name in names:
            if _relates(name, other, incid, other_edges, variables):
                return kind, "" if name == own else name
    prefix = edge.component + "." if edge.component else ""
    unknowns = sorted({name for s in incid for name in s if name.startswith(prefix)
                       and variables.get(name) is not None
                       and variables[name].variability == "continuous"
                       and variables[name].causality != "input"})

    def solvable(known: str) -> bool:
        cols = {name: k for k, name in enumerate(n for n in unknowns if n != known)}
        rows = [[cols[name] for name in s if name in cols] for s in incid]
        return _matches_every_row(rows, len(cols))

    across_given, through_given = solvable(edge.across), solvable(edge.through)
    if through_given and not across_given:
        return ElementKind.ACROSS_DRIVER, ""
    if across_given and not through_given:
        return ElementKind.THROUGH_DRIVER, ""
    return ElementKind.DISSIPATOR, ""


def _aliases(name: str, incid: list[dict[str, bool]], blocked: set[str],
             variables: dict[str, FlatVariable]) -> list[str]:
    """name and the variables tied to it by equations of just two continuous
    variables (`T = port.T`, `phi = flange_a.phi`, `flange_a.s = s - L/2`),
    nearest first."""
    def unknown(n: str) -> bool:
        var = variables.get(n)
        return var is not None and var.variability == "continuous" and var.causality != "input"
    ties = [names for names in ([n for n in s if unknown(n)] for s in incid) if len(names) == 2]
    out, k = [name], 0
    while k < len(out):
        for names in ties:
            if out[k] in names:
                other = names[1] if names[0] == out[k] else names[0]
                if other not in out and other not in blocked:
                    out.append(other)
        k += 1
    return out


def _matches_every_row(rows: list[list[int]], n_cols: int) -> bool:
    """Can each row get its own column? A greedy pass usually shows it; only if it
    gets stuck is a maximum matching needed."""
    used: set[int] = set()
    for row in rows:
        free = next((col for col in row if col not in used), -1)
        if free < 0:
            eq_to_var, _ = maximum_matching(rows, n_cols)
            return all(m >= 0 for m in eq_to_var)
        used.add(free)
    return True


def _relates(differentiated: str, target: str, incid: list[dict[str, bool]],
             blocked: set[str], variables: dict[str, FlatVariable]) -> bool:
    """Does der(differentiated) enter an equation with `target`, directly or through
    the component's internal variables? That is a store: i = C*der(v), or
    v = der(s), m*der(v) = f. A derivative that only feeds an output (a speed
    sensor's w = der(phi)) or another edge (a pump's q = D*der(phi)) is not."""
    todo = [k for k, s in enumerate(incid) if s.get(differentiated)]
    seen_eqs, seen_vars = set(todo), {differentiated}
    while todo:
        k = todo.pop()
        names = incid[k].keys()
        if target in names:
            return True
        for name in names - seen_vars:
            seen_vars.add(name)
            var = variables.get(name)
            if name in blocked or var is None or var.variability != "continuous" or \
                    var.causality == "input":
                continue
            for j, s in enumerate(incid):
                if j not in seen_eqs and name in s:
                    seen_eqs.add(j)
                    todo.append(j)
    return False


def _transformer_partners(edges: list[Edge], incid: list[dict[str, bool]],
                          variables: dict[str, FlatVariable]) -> dict[str, str]:
    """A component with two edges is a transformer-type two-port (ideal gear,
    ideal transformer) when one of its equations relates just the two across
    variables and another just the two through variables: across variable ->
    the other edge's across variable, for both edges; else {}."""
    if len(edges) != 2:
        return {}
    a, b = edges

    sets = [{name for name in s if name in variables
             and variables[name].variability == "continuous"} for s in incid]
    if {a.across, b.across} in sets and {a.through, b.through} in sets:
        return {a.across: b.across, b.across: a.across}
    return {}


# ============================================================ two-terminal elements

def _linear_form(e: fx.Expr, sign: int, out: dict[str, int]) -> bool:
    """Adds sign * e to out when e is a sum of plain variables (+, -, 0)."""
    t = type(e)
    if t is fx.Var and not e.der:
        out[e.name] = out.get(e.name, 0) + sign
        return True
    if t is fx.Num:
        return e.value == 0
    if t is fx.Neg:
        return _linear_form(e.operand, -sign, out)
    if t is fx.BinOp and e.op in "+-":
        return _linear_form(e.left, sign, out) and \
            _linear_form(e.right, sign if e.op == "+" else -sign, out)
    return False


def _two_terminal_elements(own: list[FlatEquation], terms: list[str],
                           terminals: dict[str, Terminal], variables: dict[str, FlatVariable],
                           prefix: str) -> tuple[list[tuple], set[int]]:
    """The two-terminal elements among a component's equations (see
    Connections._terminal_edges): their edges (domain, from, to, across, through,
    span) and the indices of the equations they replace."""
    role: dict[str, tuple[str, str]] = {}  # connector variable -> (terminal, 'e' | 'f')
    for t in terms:
        d = terminals[t].domain
        role[f"{t}.{d.across}"], role[f"{t}.{d.through}"] = (t, "e"), (t, "f")

    def local(name: str) -> bool:
        var = variables.get(name)
        return name.startswith(prefix) and name not in role and var is not None and \
            var.variability == "continuous"  # an input is a driven element's u or w
    forms: list[tuple[int, dict[str, int]]] = []
    for k, eq in enumerate(own):
        form: dict[str, int] = {}
        if _linear_form(eq.lhs, 1, form) and _linear_form(eq.rhs, -1, form):
            form = {n: c for n, c in form.items() if c}
            if 2 <= len(form) <= 3 and all(abs(c) == 1 for c in form.values()) and \
                    all(n in role or local(n) for n in form):
                forms.append((k, form))
    edges, used = [], set()
    for k, form in forms:
        # u = from.e - to.e: c_u*u + c_from*from.e + c_to*to.e = 0, c_from = -c_u = -c_to
        us = [n for n in form if n not in role]
        ends = [n for n in form if n in role and role[n][1] == "e"]
        if len(us) != 1 or len(ends) != 2 or k in used:
            continue
        u, cu = us[0], form[us[0]]
        start = next(role[n][0] for n in ends if form[n] == -cu)
        end = next((role[n][0] for n in ends if form[n] == cu), None)
        domain = terminals[start].domain
        if end is None or start == end or terminals[end].domain != domain or \
                {start, end} & ({e[1] for e in edges} | {e[2] for e in edges}):
            continue
        f_from, f_to = f"{start}.{domain.through}", f"{end}.{domain.through}"
        found = _flow_pair(forms, used | {k}, f_from, f_to, u, role.keys())
        if found is None:
            continue
        w, flow_eqs = found
        used |= {k, *flow_eqs}
        edges.append((domain, start, end, u, w, own[k].span))
    return edges, used


def _flow_pair(forms: list[tuple[int, dict[str, int]]], used: set[int], f_from: str,
               f_to: str, u: str, connector_vars) -> tuple[str, tuple[int, int]] | None:
    """Two equations that together say f_from = w, f_to = -w for one component
    variable w: each x*f_from + y*f_to + z*w = 0 with z = y - x (what those two
    imply), the two not multiples of each other."""
    candidates: dict[str | None, list[tuple[int, tuple[int, int, int]]]] = {}
    for k, form in forms:
        if k in used or not ({f_from, f_to} & form.keys()):
            continue
        rest = [n for n in form if n not in (f_from, f_to)]
        if len(rest) > 1 or (rest and (rest[0] == u or rest[0] in connector_vars)):
            continue
        w = rest[0] if rest else None
        x, y, z = form.get(f_from, 0), form.get(f_to, 0), form.get(w, 0) if w else 0
        if z == y - x:
            candidates.setdefault(w, []).append((k, (x, y, z)))
    plain = candidates.pop(None, [])
    for w, with_w in candidates.items():
        options = with_w + plain
        for i, (k1, v1) in enumerate(options):
            for k2, v2 in options[i + 1:]:
                cross = (v1[0] * v2[1] - v1[1] * v2[0], v1[0] * v2[2] - v1[2] * v2[0],
                         v1[1] * v2[2] - v1[2] * v2[1])
                if any(cross):
                    return w, (k1, k2)
    return None
