"""normaltree: ir.sysgraph.SystemGraph -> ir.equations.Equations.

The linear-graph method (Diaz-Calderon, Paredis, Khosla 1999, after Trent
and Koenig): a minimum-cost spanning forest with edge weights by element
class (across driver < across store < dissipator < through store < through
driver) is the normal tree. For e edges, v nodes and p components it gives

  v - p cut-set equations:  through(branch) = sum(sign * through(chord))
  e - v + p circuit equations: across(chord) = sum(sign * across(branch))

which with one terminal equation per edge determine all 2e edge variables;
no node potentials, no redundant equations. Across stores in the tree and
through stores in the cotree are the natural states; a store forced to the
other side (a capacitor loop, an inductor cut-set) is a dependent store: it
gets a low state priority so that index reduction (in structure) makes it
algebraic.

Connector variables (`R1.p.v`, `R1.p.i`) are defined here too, so users can
read and use them: a terminal's potential is the signed sum of tree-branch
acrosses from the datum node (only where its component of the graph has a
reference node), and its flow is the sum of its component's edge throughs at it.
"""
from __future__ import annotations

from .ir import expr as fx
from .ir.equations import Equation, Equations, TreeReport
from .ir.flat import REFERENCE, ElementKind
from .ir.source import MdlcError
from .ir.sysgraph import SystemGraph
from .structure.spanning import (fundamental_circuits, fundamental_cutsets,
                                 minimum_spanning_forest)
from .structure.unionfind import UnionFind

STATE_PREFERRED, STATE_DEPENDENT = 0, 10
# a side of a transformer-type two-port (ideal gear, ideal transformer) goes into the tree
# right after the across drivers, and then keeps its partner side out of it
TRANSFORMER_WEIGHT = 0.5
# among across stores, one at the datum node (a mass, an inertia, a grounded capacitor)
# goes first: its absolute across is the state rather than a damper's relative one
GROUNDED_STORE_WEIGHT = 0.9


def _weight(g: SystemGraph, ge) -> float:
    if ge.edge.partner:
        return TRANSFORMER_WEIGHT
    if ge.edge.kind == ElementKind.ACROSS_STORE and (g.nodes[ge.from_node].is_reference or
                                                     g.nodes[ge.to_node].is_reference):
        return GROUNDED_STORE_WEIGHT
    return float(ge.edge.kind)


def normal_tree(g: SystemGraph) -> Equations:
    flat = g.flat
    pairs = [(ge.from_node, ge.to_node) for ge in g.edges]
    weights = [_weight(g, ge) for ge in g.edges]
    if any(ge.edge.partner for ge in g.edges):
        in_tree = _tree_with_transformers(g, pairs, weights)
    else:
        in_tree = minimum_spanning_forest(len(g.nodes), pairs, weights)
    circuits = fundamental_circuits(len(g.nodes), pairs, in_tree)
    cutsets = fundamental_cutsets(len(g.edges), in_tree, circuits)

    equations: list[Equation] = []
    for k, ge in enumerate(g.edges):
        e = ge.edge
        if in_tree[k]:
            rhs = fx.signed_sum([(s, fx.Var(g.edges[c].edge.through)) for c, s in cutsets[k]])
            equations.append(Equation(fx.Var(e.through), rhs, "cutset",
                                      f"cut-set of {e.component}", e.span))
        else:
            rhs = fx.signed_sum([(s, fx.Var(g.edges[b].edge.across)) for b, s in circuits[k]])
            equations.append(Equation(fx.Var(e.across), rhs, "circuit",
                                      f"circuit of {e.component}", e.span))
    for fe in flat.equations:
        equations.append(Equation(fe.lhs, fe.rhs, fe.kind, fe.origin, fe.span))

    variables = dict(flat.variables)
    equations += _connector_equations(g, in_tree, variables)

    priority: dict[str, int] = {}
    dependent = []
    for k, ge in enumerate(g.edges):
        e = ge.edge
        if e.kind == ElementKind.ACROSS_STORE:
            store, natural = e.state or e.across, in_tree[k]
        elif e.kind == ElementKind.THROUGH_STORE:
            store, natural = e.state or e.through, not in_tree[k]
        else:
            continue
        # a store with several edges (an MSL-style inertia: one terminal edge per flange,
        # both with the state phi) is dependent as soon as one of them is forced over
        if natural:
            priority.setdefault(store, STATE_PREFERRED)
        else:
            priority[store] = STATE_DEPENDENT
            if store not in dependent:
                dependent.append(store)

    report = TreeReport(tuple(k for k in range(len(g.edges)) if in_tree[k]),
                        tuple(k for k in range(len(g.edges)) if not in_tree[k]),
                        tuple(dependent))
    initial = [Equation(fe.lhs, fe.rhs, "initial", fe.origin, fe.span)
               for fe in flat.initial_equations]
    return Equations(flat, variables, equations, initial, priority, report)


def _tree_with_transformers(g: SystemGraph, pairs: list[tuple[int, int]],
                            weights: list[float]) -> list[bool]:
    """Kruskal with the transformer rule of the linear-graph method: of the two sides
    of an ideal gear or transformer (across_1 = n*across_2), at most one is a tree
    branch, so the across stores the pair makes dependent (two inertias joined by a
    gear, a capacitor on each side of a transformer) are forced into the cotree.
    A side skipped for its partner is added back when the forest needs it to span."""
    index = {ge.edge.across: k for k, ge in enumerate(g.edges)}
    uf = UnionFind(len(g.nodes))
    in_tree = [False] * len(pairs)
    skipped = []
    for k in sorted(range(len(pairs)), key=weights.__getitem__):
        u, v = pairs[k]
        partner = index.get(g.edges[k].edge.partner, -1)
        if partner >= 0 and in_tree[partner]:
            skipped.append(k)
            continue
        if u != v and uf.union(u, v):
            in_tree[k] = True
    for k in skipped:
        u, v = pairs[k]
        if u != v and uf.union(u, v):
            in_tree[k] = True
    return in_tree


def _connector_equations(g: SystemGraph, in_tree: list[bool],
                         variables: dict) -> list[Equation]:
    flat = g.flat
    out: list[Equation] = []
    # potentials: walk each tree from its reference node
    potential: dict[int, fx.Expr] = {}
    adjacency: dict[int, list[tuple[int, int, int]]] = {}
    for k, ge in enumerate(g.edges):
        if in_tree[k]:
            adjacency.setdefault(ge.from_node, []).append((ge.to_node, k, -1))
            adjacency.setdefault(ge.to_node, []).append((ge.from_node, k, +1))
    for ref in g.reference_node.values():
        potential[ref] = fx.ZERO
        stack = [ref]
        while stack:
            node = stack.pop()
            for other, k, sign in adjacency.get(node, ()):
                if other in potential:
                    continue
                # across = pot(from) - pot(to)
                across = fx.Var(g.edges[k].edge.across)
                potential[other] = fx.add(potential[node], across) if sign > 0 else \
                    fx.sub(potential[node], across)
                stack.append(other)

    referenced: set[str] | None = None  # the names the model's equations use, when needed
    own_edges: dict[str, list[int]] = {}  # component -> its edges
    edges_at: dict[int, list[int]] = {}  # node -> edges (for composite components' ports)
    for k, ge in enumerate(g.edges):
        own_edges.setdefault(ge.edge.component, []).append(k)
        edges_at.setdefault(ge.from_node, []).append(k)
        edges_at.setdefault(ge.to_node, []).append(k)

    # a terminal edge (a connector of a component without branches, see
    # elaborate.connections) has the connector's own variables as across and through:
    # the tree's equations already define them
    direct = {ge.edge.from_terminal for ge in g.edges if ge.edge.to_terminal == REFERENCE
              and ge.edge.through == f"{ge.edge.from_terminal}.{ge.edge.domain.through}"}
    for name, term in flat.terminals.items():
        if name in direct:
            continue
        node = g.terminal_to_node[name]
        across = f"{name}.{term.domain.across}"
        through = f"{name}.{term.domain.through}"
        rep = g.nodes[node].terminals[0]
        if node in potential:
            value = potential[node] if rep == name else fx.Var(f"{rep}.{term.domain.across}")
            out.append(Equation(fx.Var(across), value, "connector", name, term.span))
        else:
            if referenced is None:
                referenced = {v.name for eq in flat.equations
                              for v in fx.variables(fx.sub(eq.lhs, eq.rhs))}
            if across in referenced:
                raise MdlcError(f"'{across}' is used, but the potential of its node is undefined: "
                                f"nothing connects it to the {term.domain.name} reference "
                                f"(add a ground/fixed element)", term.span)
            variables.pop(across, None)
        # flow into the component at this terminal: its own edges at the terminal, or for
        # a composite component, the edges of its parts at the merged node
        terms: list[tuple[int, fx.Expr]] = []
        if term.component in own_edges:
            for k in own_edges[term.component]:
                e = g.edges[k].edge
                if e.from_terminal == name:
                    terms.append((+1, fx.Var(e.through)))
                if e.to_terminal == name:
                    terms.append((-1, fx.Var(e.through)))
        else:
            inside = term.component + "."
            for k in edges_at.get(node, ()):
                ge = g.edges[k]
                if ge.edge.component.startswith(inside):
                    if ge.from_node == node:
                        terms.append((+1, fx.Var(ge.edge.through)))
                    if ge.to_node == node:
                        terms.append((-1, fx.Var(ge.edge.through)))
        out.append(Equation(fx.Var(through), fx.signed_sum(terms), "connector", name,
                            term.span))
    return out
