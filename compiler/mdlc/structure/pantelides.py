"""Structural index reduction: Pantelides' algorithm and dummy-derivative
selection, on integer incidence graphs.

Arrays (every derivative order of a variable is its own variable index):
  eq_to_vars[eq]   the variables occurring in equation eq;
  var_to_der[var]  the variable that is d/dt of var, or -1 when der(var) does
                   not occur; var is "highest" iff var_to_der[var] == -1;
  var_to_antider[var] (see `var_to_antider`) the var whose derivative var is,
                   or -1 when var is not a derivative;
  eq_to_der[eq]    the equation that is d/dt of eq, or -1; eq is "highest"
                   iff eq_to_der[eq] == -1;
  differentiated_from[eq]  the equation eq is d/dt of, or -1 for an original
                   equation (inverse of eq_to_der);
  eq_to_var[eq]    for a highest equation, the highest variable it is matched
                   to; -1 for an equation that has been differentiated.

pantelides(): Pantelides (1988), "The consistent initialization of
differential-algebraic systems", SIAM J. Sci. Stat. Comput. 9(2). The unknowns
are the highest variables (lower orders are states, known from integration).
For each original equation it searches an augmenting path (the paper's
AUGMENTPATH, with its look-ahead for a free variable) among highest
variables; when none exists, every colored equation is differentiated, every
colored variable gets a derivative, the colored matching is lifted to the
derivatives, and the search restarts from the derivative of the equation.
d/dt of equation e has incidence vars(e) + der(v) for every v in vars(e)
(der(v) created, appended, when missing) - the chain-rule pattern.
Before the first differentiation, the system is checked for structural
nonsingularity with every variable and all its derivatives lumped into one
"family" node: a matching of all equations to families must exist (the
termination condition discussed by Pantelides 1988; a finite transversal of the
signature matrix in Pryce 2001, "A simple structural analysis method for DAEs",
BIT 41(2)). Otherwise the over-determined equations are raised as
StructuralSingularity. (A system that needs no differentiation has a matching
to highest variables, so to families: the check is skipped.) A bound on the
passes per equation (n_eqs + n_vars + 1) is kept as a safety net; it never
fired in 20 000 random systems that pass the family check. Iterative.

dummy_derivatives(): Mattsson & Soederlind (1993), "Index reduction in
differential-algebraic equations using dummy derivatives", SIAM J. Sci.
Comput. 14(3), structural version (see its docstring for the pendulum).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .matching import maximum_matching, preferred_matching, unmatched_report


class StructuralSingularity(ValueError):
    """The system is structurally singular; `eqs` are the equations involved
    (the over-determined part, original equation indices)."""

    def __init__(self, eqs: list[int], message: str | None = None) -> None:
        self.eqs: list[int] = list(eqs)
        super().__init__(message or f"structurally singular equation set: {self.eqs}")


@dataclass
class PantelidesResult:
    """Output of `pantelides`; all lists cover the original and the new
    equations/variables (new ones appended after the originals)."""

    eq_to_vars: list[list[int]]
    var_to_der: list[int]
    eq_to_der: list[int]
    eq_to_var: list[int]
    differentiated_from: list[int]


def var_to_antider(var_to_der: list[int]) -> list[int]:
    """Inverse of var_to_der: var_to_antider[d] = v iff var_to_der[v] = d, else -1.
    Raises ValueError if var_to_der is out of range, not injective or cyclic."""
    n_vars = len(var_to_der)
    antider = [-1] * n_vars
    for var, der in enumerate(var_to_der):
        if der == -1:
            continue
        if der < 0 or der >= n_vars or der == var:
            raise ValueError(f"var_to_der[{var}] = {der} is out of range")
        if antider[der] != -1:
            raise ValueError(f"variable {der} is the derivative of both {antider[der]} and {var}")
        antider[der] = var
    reached = 0
    for var in range(n_vars):
        if antider[var] == -1:
            v = var
            while v != -1:
                reached += 1
                v = var_to_der[v]
    if reached != n_vars:
        raise ValueError("var_to_der contains a cycle")
    return antider


def _var_to_family(var_to_der: list[int], antider: list[int]) -> list[int]:
    """The undifferentiated ancestor of every variable."""
    family = [-1] * len(var_to_der)
    for var in range(len(var_to_der)):
        if antider[var] == -1:
            v = var
            while v != -1:
                family[v] = var
                v = var_to_der[v]
    return family


def _original(eqs: list[int], differentiated_from: list[int]) -> list[int]:
    out = set()
    for eq in eqs:
        while differentiated_from[eq] != -1:
            eq = differentiated_from[eq]
        out.add(eq)
    return sorted(out)


class _Pantelides:
    """Mutable state of one run; arrays grow as equations/variables are added."""

    def __init__(self, eq_to_vars: list[list[int]], var_to_der: list[int]) -> None:
        n_eqs = len(eq_to_vars)
        n_vars = len(var_to_der)
        self.eq_to_vars = [list(vs) for vs in eq_to_vars]
        self.var_to_der = list(var_to_der)
        self.eq_to_der = [-1] * n_eqs
        self.differentiated_from = [-1] * n_eqs
        self.eq_to_var = [-1] * n_eqs
        self.var_to_eq = [-1] * n_vars
        self.look = [0] * n_eqs  # look-ahead position; earlier vars are unavailable for good
        self.dfs_ptr = [0] * n_eqs
        self.eq_mark = [0] * n_eqs
        self.var_mark = [0] * n_vars
        self.stamp = 0

    def der(self, var: int) -> int:
        d = self.var_to_der[var]
        if d == -1:
            d = len(self.var_to_der)
            self.var_to_der.append(-1)
            self.var_to_eq.append(-1)
            self.var_mark.append(0)
            self.var_to_der[var] = d
        return d

    def differentiate(self, eq: int) -> int:
        vs = self.eq_to_vars[eq]
        new = list(vs)
        seen = set(vs)
        for var in vs:
            d = self.der(var)
            if d not in seen:
                seen.add(d)
                new.append(d)
        deq = len(self.eq_to_vars)
        self.eq_to_vars.append(new)
        self.eq_to_der.append(-1)
        self.differentiated_from.append(eq)
        self.eq_to_var.append(-1)
        self.look.append(0)
        self.dfs_ptr.append(0)
        self.eq_mark.append(0)
        self.eq_to_der[eq] = deq
        return deq

    def free_var(self, eq: int) -> int:
        """A highest, unmatched variable of eq, or -1 (the paper's look-ahead)."""
        vs = self.eq_to_vars[eq]
        var_to_der, var_to_eq = self.var_to_der, self.var_to_eq
        i = self.look[eq]
        while i < len(vs):
            var = vs[i]
            if var_to_der[var] == -1 and var_to_eq[var] == -1:
                self.look[eq] = i
                return var
            i += 1
        self.look[eq] = i
        return -1

    def augment(self, root: int) -> tuple[bool, list[int], list[int]]:
        """AUGMENTPATH from root: (found, colored equations, colored variables)."""
        free = self.free_var(root)
        if free != -1:  # the usual case: root has a free variable itself
            self.eq_to_var[root] = free
            self.var_to_eq[free] = root
            return True, [root], []
        self.stamp += 1
        stamp = self.stamp
        eq_to_vars, var_to_der = self.eq_to_vars, self.var_to_der
        var_to_eq, eq_to_var = self.var_to_eq, self.eq_to_var
        eq_mark, var_mark, dfs_ptr = self.eq_mark, self.var_mark, self.dfs_ptr
        eq_mark[root] = stamp
        dfs_ptr[root] = 0
        colored_eqs = [root]
        colored_vars: list[int] = []
        eq_stack = [root]
        var_stack: list[int] = []  # var_stack[k] leads from eq_stack[k] to eq_stack[k+1]
        while free == -1 and eq_stack:
            eq = eq_stack[-1]
            vs = eq_to_vars[eq]
            i = dfs_ptr[eq]
            pushed = False
            while i < len(vs):
                var = vs[i]
                i += 1
                if var_to_der[var] != -1 or var_mark[var] == stamp:
                    continue
                var_mark[var] = stamp
                eq2 = var_to_eq[var]
                if eq2 == -1:  # free after all (look-ahead makes this unreachable)
                    free = var
                    pushed = True
                    break
                colored_vars.append(var)
                if eq_mark[eq2] == stamp:  # cannot happen for a matching; guard only
                    continue
                eq_mark[eq2] = stamp
                dfs_ptr[eq2] = 0
                colored_eqs.append(eq2)
                var_stack.append(var)
                eq_stack.append(eq2)
                pushed = True
                free = self.free_var(eq2)
                break
            dfs_ptr[eq] = i
            if not pushed:
                eq_stack.pop()
                if var_stack:
                    var_stack.pop()
        if free == -1:
            return False, colored_eqs, colored_vars
        var_stack.append(free)
        for k in range(len(eq_stack)):
            eq, var = eq_stack[k], var_stack[k]
            eq_to_var[eq] = var
            var_to_eq[var] = eq
        return True, colored_eqs, colored_vars

    def run(self, check_families: Callable[[], None]) -> None:
        """check_families() raises StructuralSingularity; it is called before the
        first differentiation."""
        n_eqs0 = len(self.eq_to_vars)
        bound = n_eqs0 + len(self.var_to_der) + 1
        checked = False
        for k in range(n_eqs0):
            eq = k
            passes = 0
            while True:
                found, colored_eqs, colored_vars = self.augment(eq)
                if found:
                    break
                if not checked:
                    check_families()
                    checked = True
                passes += 1
                if passes > bound:
                    raise StructuralSingularity(_original(colored_eqs, self.differentiated_from))
                for var in colored_vars:
                    self.der(var)
                for ceq in colored_eqs:
                    self.differentiate(ceq)
                for var in colored_vars:  # lift the colored matching to the derivatives
                    ceq = self.var_to_eq[var]
                    dvar, deq = self.var_to_der[var], self.eq_to_der[ceq]
                    self.var_to_eq[dvar] = deq
                    self.eq_to_var[deq] = dvar
                    self.var_to_eq[var] = -1
                    self.eq_to_var[ceq] = -1
                eq = self.eq_to_der[eq]


def pantelides(eq_to_vars: list[list[int]], var_to_der: list[int]) -> PantelidesResult:
    """Pantelides index reduction (see the module docstring). The inputs are
    not modified. Raises StructuralSingularity (with the over-determined
    original equations) when the system can never be matched, and ValueError
    for malformed input. Under-determined systems are not an error here:
    unmatched highest variables simply stay unmatched (check with
    matching.unmatched_report)."""
    n_vars = len(var_to_der)
    for eq, vs in enumerate(eq_to_vars):
        for var in vs:
            if var < 0 or var >= n_vars:
                raise ValueError(f"equation {eq} references variable {var}, outside 0..{n_vars - 1}")
    antider = var_to_antider(var_to_der)

    def check_families() -> None:
        family = _var_to_family(var_to_der, antider)
        fam_eq_to_vars = [[family[var] for var in vs] for vs in eq_to_vars]
        f_eq_to_var, f_var_to_eq = maximum_matching(fam_eq_to_vars, n_vars)
        if -1 in f_eq_to_var:
            over, _ = unmatched_report(fam_eq_to_vars, f_eq_to_var, f_var_to_eq)
            raise StructuralSingularity(over)
    state = _Pantelides(eq_to_vars, var_to_der)
    state.run(check_families)
    return PantelidesResult(
        eq_to_vars=state.eq_to_vars,
        var_to_der=state.var_to_der,
        eq_to_der=state.eq_to_der,
        eq_to_var=state.eq_to_var,
        differentiated_from=state.differentiated_from,
    )


def dummy_derivatives(res: PantelidesResult, n_original_eqs: int, var_priority: list[int]) -> list[int]:
    """Mattsson-Soederlind dummy derivatives: the variables (ascending) to be
    treated as algebraic unknowns instead of derivatives.

    Levels, from the top: g_1 = the highest equations that are derivatives
    (differentiated_from != -1); z_1 = the highest variables they contain (all
    of them are derivatives). At level i choose z_i-columns that match all of
    g_i (structurally nonsingular square block) -> these are dummies. Then
    g_{i+1} = {differentiated_from[e] : e in g_i} minus the original equations,
    and z_{i+1} = the antiderivatives of the variables chosen at level i (M&S:
    "z-bar with one differentiation removed"). Stop when g_i is empty.
    Exactly one dummy is produced per non-original equation, so the final
    system (all equations; unknowns = all variables except the states, where
    var is a state iff der(var) exists and is not a dummy) is square.

    Choice: the chosen set is optimal for var_priority: for every threshold,
    as many dummies as possible have priority >= it (exact; see
    matching.preferred_matching, a transversal-matroid greedy). Inside one
    priority a greedy start prefers higher derivative order (x'' before x'),
    then lower index (a preference only). So HIGH priority = preferred dummy,
    LOW priority = preferred state. Cost per level O(distinct priorities * E).
    Give derivatives the priority of the variable whose state-ness you mean;
    var_priority may be shorter than res.var_to_der: a missing entry copies
    the entry of the variable it is the derivative of.

    Cartesian pendulum: vars x y vx vy F (0-4) and x' y' vx' vy' (5-8);
    e0: x' = vx, e1: y' = vy, e2: m vx' = -F x/L, e3: m vy' = -F y/L - m g,
    e4: x^2 + y^2 = L^2. Pantelides differentiates e4 twice (e5 = e4',
    e6 = e4''), e0 and e1 once (e7, e8), adding x'' y'' (9, 10); the final
    matching is e2-F, e3-vy', e6-x'', e7-vx', e8-y''. Level 1: g_1 = {e6, e7,
    e8} over {x'', y'', vx', vy'}; with equal priorities the second
    derivatives go first, so {x'', y'', vx'} are dummies. Level 2: g_2 = {e5}
    over {x', y', vx} -> x' (lower index). Dummies x' vx' x'' y''; states y
    and vy (x and vx are then given by the constraints).
    """
    eq_to_vars, var_to_der = res.eq_to_vars, res.var_to_der
    eq_to_der, frm = res.eq_to_der, res.differentiated_from
    n_eqs, n_vars = len(eq_to_vars), len(var_to_der)
    if not (len(eq_to_der) == len(frm) == len(res.eq_to_var) == n_eqs):
        raise ValueError("PantelidesResult arrays differ in length")
    for eq in range(n_eqs):
        if (frm[eq] == -1) != (eq < n_original_eqs):
            raise ValueError(f"equation {eq}: differentiated_from disagrees with n_original_eqs")
    antider = var_to_antider(var_to_der)
    priority = list(var_priority)
    for var in range(len(priority), n_vars):
        src = antider[var]
        if src == -1 or src >= var:
            raise ValueError(f"no var_priority for variable {var}, and it is not a later derivative")
        priority.append(priority[src])
    order = [0] * n_vars
    for var in range(n_vars):
        if antider[var] == -1:
            v, k = var, 0
            while v != -1:
                order[v] = k
                k += 1
                v = var_to_der[v]

    dummies: list[int] = []
    level_eqs = [eq for eq in range(n_eqs) if eq_to_der[eq] == -1 and frm[eq] != -1]
    candidates: set[int] | None = None  # z_i; None = z_1, all highest variables
    while level_eqs:
        local_set = set()
        for eq in level_eqs:
            for var in eq_to_vars[eq]:
                if (var_to_der[var] == -1) if candidates is None else (var in candidates):
                    local_set.add(var)
        # local index order = tie-break order: priority, then higher derivative order
        local_vars = sorted(local_set, key=lambda v: (-priority[v], -order[v], v))
        var_to_local = {var: i for i, var in enumerate(local_vars)}
        local_eq_to_vars = [
            [var_to_local[var] for var in eq_to_vars[eq] if var in var_to_local] for eq in level_eqs
        ]
        local_cost = [-priority[var] for var in local_vars]
        l_eq_to_var, _ = preferred_matching(local_eq_to_vars, len(local_vars), local_cost)
        missing = [level_eqs[i] for i, lv in enumerate(l_eq_to_var) if lv == -1]
        if missing:
            raise StructuralSingularity(_original(missing, frm))
        chosen = [local_vars[lv] for lv in l_eq_to_var]
        dummies.extend(chosen)
        candidates = {antider[var] for var in chosen if antider[var] != -1}
        level_eqs = [frm[eq] for eq in level_eqs if frm[frm[eq]] != -1]
    dummies.sort()
    return dummies
