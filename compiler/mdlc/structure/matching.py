"""Maximum bipartite matching of equations to variables, and the
Dulmage-Mendelsohn over/under-determined report.

The bipartite graph has equations 0..n_eqs-1 on one side and variables
0..n_vars-1 on the other; `eq_to_vars[eq]` lists the variables occurring in
equation eq (duplicates are harmless). Results:

  eq_to_var[eq] is the variable matched to equation eq, or -1 (unmatched);
  var_to_eq[var] is the equation matched to variable var, or -1 (unmatched);
  var_to_eqs[var] (from `transpose`) lists the equations containing var.

`maximum_matching`: a greedy start, then augmenting-path phases in the style
of Hopcroft & Karp (1973), "An n^(5/2) algorithm for maximum matchings in
bipartite graphs", SIAM J. Comput. 2(4): every phase searches from all free
equations at once and visits each variable at most once, so a phase is O(E).
The search inside a phase is a DFS with look-ahead and alternating scan
direction rather than HK's BFS layering: Pothen & Fan (1990), "Computing the
block triangular form of a sparse matrix", ACM TOMS 16(4) ("PF+"), measured
2x faster here. Worst case O(V E); in practice a few dozen phases. Iterative.

`preferred_matching` is the greedy algorithm on the transversal matroid
(Edmonds & Fulkerson 1965, "Transversals and matroid partition"), run one cost
level at a time; its matched variable set is optimal for the costs. It is used
where a preference must be exact (dummy derivatives).

`unmatched_report` uses the Dulmage & Mendelsohn (1958) decomposition: an
equation is left unmatched by SOME maximum matching iff it is reachable by an
alternating path from an unmatched equation (edge eq->var, then matching
var->eq); symmetrically for variables. These sets are the over-determined and
under-determined parts of the system.
"""
from __future__ import annotations


def _check_incidence(eq_to_vars: list[list[int]], n_vars: int) -> None:
    for eq, vs in enumerate(eq_to_vars):
        for var in vs:
            if var < 0 or var >= n_vars:
                raise ValueError(f"equation {eq} references variable {var}, outside 0..{n_vars - 1}")


def transpose(eq_to_vars: list[list[int]], n_vars: int) -> list[list[int]]:
    """var_to_eqs[var]: the equations containing var, ascending (each once per occurrence)."""
    var_to_eqs: list[list[int]] = [[] for _ in range(n_vars)]
    for eq, vs in enumerate(eq_to_vars):
        for var in vs:
            var_to_eqs[var].append(eq)
    return var_to_eqs


def _augment_to_maximum(adj: list[list[int]], eq_to_var: list[int], var_to_eq: list[int]) -> None:
    """Complete a matching (in place) to a maximum one by Pothen-Fan phases.

    One phase runs an iterative DFS from every free equation; a variable
    visited in the phase is not visited again in it (so a phase is O(E)), and
    every equation keeps a look-ahead position that only moves forward
    (variables before it are matched for good). Each equation's variables are
    scanned forwards in even phases and backwards in odd ones ("fairness"). A
    phase without augmentation proves the matching maximum: the searches that
    failed saw an unchanged matching, so nothing they skipped leads to a free
    variable.
    """
    n_eqs = len(adj)
    look = [0] * n_eqs
    ptr = [0] * n_eqs
    eq_phase = [-1] * n_eqs
    var_phase = [-1] * len(var_to_eq)
    phase = 0
    while True:
        augmented = False
        backward = phase & 1
        for root in range(n_eqs):
            if eq_to_var[root] != -1:
                continue
            eq_stack = [root]
            var_stack: list[int] = []  # var_stack[k] leads from eq_stack[k] to eq_stack[k+1]
            eq = root
            while True:
                vs = adj[eq]
                n = len(vs)
                i = look[eq]
                while i < n and var_to_eq[vs[i]] != -1:
                    i += 1
                look[eq] = i
                if i < n:  # a free variable: augment along the stack
                    var_stack.append(vs[i])
                    for k in range(len(eq_stack)):
                        e, v = eq_stack[k], var_stack[k]
                        eq_to_var[e] = v
                        var_to_eq[v] = e
                    augmented = True
                    break
                if eq_phase[eq] != phase:
                    eq_phase[eq] = phase
                    ptr[eq] = 0
                j = ptr[eq]
                nxt = -1
                while j < n:
                    var = vs[n - 1 - j] if backward else vs[j]
                    j += 1
                    if var_phase[var] != phase:
                        var_phase[var] = phase
                        nxt = var
                        break
                ptr[eq] = j
                if nxt != -1:  # all variables of eq are matched here
                    var_stack.append(nxt)
                    eq = var_to_eq[nxt]
                    eq_stack.append(eq)
                    continue
                eq_stack.pop()
                if not eq_stack:
                    break
                var_stack.pop()
                eq = eq_stack[-1]
        phase += 1
        if not augmented:
            return


def _greedy_min_degree(adj: list[list[int]], eq_to_var: list[int], var_to_eq: list[int]) -> None:
    """Cheap start: equations by ascending degree take their free variable of
    smallest remaining degree (ties: first listed)."""
    var_degree = [0] * len(var_to_eq)
    for vs in adj:
        for var in vs:
            var_degree[var] += 1
    eq_degree = [len(vs) for vs in adj]
    for eq in sorted(range(len(adj)), key=eq_degree.__getitem__):
        vs = adj[eq]
        best = -1
        best_degree = 0
        for var in vs:
            if var_to_eq[var] == -1 and (best == -1 or var_degree[var] < best_degree):
                best = var
                best_degree = var_degree[var]
        if best != -1:
            eq_to_var[eq] = best
            var_to_eq[best] = eq
        for var in vs:
            var_degree[var] -= 1


def _greedy_by_cost(
    vars_in_order: list[int], var_to_eqs: list[list[int]], eq_degree: list[int],
    eq_to_var: list[int], var_to_eq: list[int],
) -> None:
    """Cheap start: variables in the given order take their free equation of
    smallest degree (ties: lowest index)."""
    for var in vars_in_order:
        if var_to_eq[var] != -1:
            continue
        best = -1
        for eq in var_to_eqs[var]:
            if eq_to_var[eq] == -1 and (best == -1 or eq_degree[eq] < eq_degree[best]):
                best = eq
        if best != -1:
            eq_to_var[best] = var
            var_to_eq[var] = best


def maximum_matching(
    eq_to_vars: list[list[int]], n_vars: int, var_cost: list[int] | None = None
) -> tuple[list[int], list[int]]:
    """A maximum matching `(eq_to_var, var_to_eq)`; -1 marks unmatched.

    Without var_cost: a min-degree greedy start completed by augmenting-path
    phases. With var_cost (one int per variable, lower = preferred): the
    greedy start takes the variables in ascending (cost, index) order, and
    the augmenting searches scan each equation's variables in cost order. This
    is a preference, not a guarantee; `preferred_matching` is exact.
    Deterministic. Raises ValueError for a variable index outside 0..n_vars-1.
    """
    _check_incidence(eq_to_vars, n_vars)
    n_eqs = len(eq_to_vars)
    eq_to_var = [-1] * n_eqs
    var_to_eq = [-1] * n_vars
    if var_cost is None:
        _greedy_min_degree(eq_to_vars, eq_to_var, var_to_eq)
        _augment_to_maximum(eq_to_vars, eq_to_var, var_to_eq)
        return eq_to_var, var_to_eq
    if len(var_cost) != n_vars:
        raise ValueError(f"var_cost has {len(var_cost)} entries, expected {n_vars}")
    key = var_cost.__getitem__
    adj = [sorted(vs, key=key) for vs in eq_to_vars]
    _greedy_by_cost(
        sorted(range(n_vars), key=key), transpose(eq_to_vars, n_vars),
        [len(vs) for vs in eq_to_vars], eq_to_var, var_to_eq,
    )
    _augment_to_maximum(adj, eq_to_var, var_to_eq)
    return eq_to_var, var_to_eq


def preferred_matching(
    eq_to_vars: list[list[int]], n_vars: int, var_cost: list[int]
) -> tuple[list[int], list[int]]:
    """A maximum matching `(eq_to_var, var_to_eq)` whose matched variables are
    optimal for var_cost (lower = preferred): for EVERY threshold c, as many
    variables of cost <= c are matched as any matching allows.

    This is the greedy algorithm on the transversal matroid, one cost level at
    a time: the matching is made maximum on the variables of cost <= c for
    each distinct c in ascending order; augmenting never unmatches a
    variable, so earlier levels stay matched. Within a level, a greedy start
    in variable-index order. Cost O(levels * E * phases): meant for a few
    distinct costs (priorities), not for arbitrary real weights.
    """
    _check_incidence(eq_to_vars, n_vars)
    if len(var_cost) != n_vars:
        raise ValueError(f"var_cost has {len(var_cost)} entries, expected {n_vars}")
    n_eqs = len(eq_to_vars)
    eq_to_var = [-1] * n_eqs
    var_to_eq = [-1] * n_vars
    key = var_cost.__getitem__
    adj = [sorted(vs, key=key) for vs in eq_to_vars]
    var_to_eqs = transpose(eq_to_vars, n_vars)
    eq_degree = [len(vs) for vs in eq_to_vars]
    ordered = sorted(range(n_vars), key=key)
    ends = [0] * n_eqs  # adj[eq][:ends[eq]] are the variables of the levels so far
    start = 0
    while start < n_vars:
        cost = var_cost[ordered[start]]
        stop = start
        while stop < n_vars and var_cost[ordered[stop]] == cost:
            stop += 1
        level = ordered[start:stop]
        start = stop
        touched = False
        for var in level:
            for eq in var_to_eqs[var]:
                touched = True
                vs = adj[eq]
                e = ends[eq]
                while e < len(vs) and var_cost[vs[e]] <= cost:
                    e += 1
                ends[eq] = e
        if not touched:
            continue
        _greedy_by_cost(level, var_to_eqs, eq_degree, eq_to_var, var_to_eq)
        if -1 in eq_to_var:
            _augment_to_maximum([adj[eq][: ends[eq]] for eq in range(n_eqs)], eq_to_var, var_to_eq)
    return eq_to_var, var_to_eq


def unmatched_report(
    eq_to_vars: list[list[int]], eq_to_var: list[int], var_to_eq: list[int]
) -> tuple[list[int], list[int]]:
    """`(over_eqs, under_vars)` for a MAXIMUM matching, both ascending.

    over_eqs: the equations some maximum matching leaves unmatched
    (alternating-path reachable from the unmatched equations); they, and the
    variables they contain, form the over-determined part.
    under_vars: the variables some maximum matching leaves unmatched
    (reachable from the unmatched variables, including variables that occur in
    no equation); the under-determined part. Both are empty iff the matching
    is perfect. Raises ValueError if the matching is not maximum (an
    augmenting path exists) or inconsistent.
    """
    n_eqs = len(eq_to_vars)
    n_vars = len(var_to_eq)
    if len(eq_to_var) != n_eqs:
        raise ValueError("eq_to_var and eq_to_vars differ in length")
    _check_incidence(eq_to_vars, n_vars)
    for eq, var in enumerate(eq_to_var):
        if var != -1 and (var < 0 or var >= n_vars or var_to_eq[var] != eq):
            raise ValueError(f"eq_to_var[{eq}] = {var} disagrees with var_to_eq")
    for var, eq in enumerate(var_to_eq):
        if eq != -1 and (eq < 0 or eq >= n_eqs or eq_to_var[eq] != var):
            raise ValueError(f"var_to_eq[{var}] = {eq} disagrees with eq_to_var")

    reach_eq = [False] * n_eqs
    stack = [eq for eq in range(n_eqs) if eq_to_var[eq] == -1]
    for eq in stack:
        reach_eq[eq] = True
    while stack:
        eq = stack.pop()
        for var in eq_to_vars[eq]:
            eq2 = var_to_eq[var]
            if eq2 == -1:
                raise ValueError(f"matching is not maximum: unmatched equation reaches free variable {var}")
            if not reach_eq[eq2]:
                reach_eq[eq2] = True
                stack.append(eq2)

    var_to_eqs = transpose(eq_to_vars, n_vars)
    reach_var = [False] * n_vars
    vstack = [var for var in range(n_vars) if var_to_eq[var] == -1]
    for var in vstack:
        reach_var[var] = True
    while vstack:
        var = vstack.pop()
        for eq in var_to_eqs[var]:
            var2 = eq_to_var[eq]
            if var2 == -1:
                raise ValueError(f"matching is not maximum: unmatched variable reaches free equation {eq}")
            if not reach_var[var2]:
                reach_var[var2] = True
                vstack.append(var2)
    return (
        [eq for eq in range(n_eqs) if reach_eq[eq]],
        [var for var in range(n_vars) if reach_var[var]],
    )
