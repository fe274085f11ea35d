"""When-clauses and algorithm sections, by symbolic execution.

Part of the elaborate stage. A body of statements (or of when-equations) is
run on expressions instead of numbers: each assignment updates an environment
variable -> value, a read is replaced by the value assigned so far, an
if-statement with a changing condition merges its branches' environments into
If nodes, a for-loop is unrolled.

    algorithm  y := x; if x > 1 then y := 1; end if;
    ->  y = if x > 1 then 1 else x

* An algorithm section gives one equation `v = value` per assigned variable;
  a variable read before it is assigned has its start value (continuous) or
  pre value (discrete), as at the start of every run (MLS §11.1.2).
* when / elsewhen (equations or statements) give ir.events.WhenClause with
  their assignments, reinit, assert and terminate in source order; the
  equations of a when-equation branch are solved together.
* assert(...) outside when-clauses gives ir.events.Assertion.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..ir import ast
from ..ir import expr as fx
from ..ir.ast_print import format_expr
from ..ir.events import Assertion, WhenAction, WhenBranch, WhenClause
from ..ir.flat import FlatEquation
from ..ir.source import MdlcError, Span
from .instances import Ctx
from .user_functions import _Computed
from .values import _PARAMETRIC, _and, _flat_list, _is_parametric, _pairs


class Algorithms:
    """The when/algorithm part of Elaborator (a mixin of it): uses its
    flatten(), `variables`, `when_clauses` and `assertions`."""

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
            out.append(WhenBranch(c, self._when_actions(run, span), cond_ast.span,
                                  tuple(items) if len(items) > 1 else ()))
        return WhenClause(tuple(out), origin, span)

    def _when_actions(self, run: "_Run", span: Span) -> tuple[WhenAction, ...]:
        # the equations of a when-equation stay equations: the events stage makes
        # them model equations, sorted (and solved together) with the others. In a
        # when-statement a target read before the branch assigns it has its value
        # from before the event (MLS 11.1.2): pre(target)
        env = run.env
        if run.mode == "when-statement":
            targets = {t for t in run.out.order if isinstance(t, str)}
            before = lambda v: (fx.Call("pre", (fx.Var(v.name),))  # noqa: E731
                                if v.name in targets and not v.der else None)
            env = {t: _substitute_reads(value, before) for t, value in env.items()}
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
        elif isinstance(item, (ast.TupleAssignStatement, ast.TupleEquation)):
            values = self._tuple_call(item.call, len(item.targets), ctx)
            for target, value in zip(item.targets, values):
                if target is not None:
                    self._run_assign(target, _Computed(value), ctx, run, item.span)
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
        for value in self._iter_values(it, ctx, item.body):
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
        return format_expr(node)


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
