"""functions: calls of user functions in a FlatModel (elaborate -> functions -> events).

    flat = functions(flat)

Two kinds of function, decided per call:

* Inlinable: the body is assignments, if/elseif/else, for-loops whose ranges
  are constant once the arguments are known, return and break. The body is
  executed symbolically on the call's argument expressions, so each call
  becomes a plain ir.expr expression: an if-statement becomes If nodes that
  merge its branches, a for-loop is unrolled. The rest of the pipeline (BLT,
  casadi, the analytic Jacobian) then sees ordinary expressions. Relations in
  an inlined body behave like relations written in the equation.

      function sat  input Real u; output Real y;
      algorithm y := u; if u > 1 then y := 1; end if; end sat;
      x = sat(2*z)   ->   x = if 2*z > 1 then 1 else 2*z

* Opaque: an `external "C"` function, a while loop, or a loop over a range
  that depends on an input that is not a constant. Its calls stay ir.expr.Call
  nodes and codegen emits the function in C (codegen/cfunctions.py). Each
  distinct opaque call in an equation, an initial equation, a when-action or
  an assertion gets a hidden variable `h` (FlatVariable.hidden, named
  '<function>#<k>') with the explicit equation `h = f(args)`, and the call is
  replaced by Var(h): the structure stage solves it like any explicit
  equation, and codegen gives it a step of its own (arguments by a kernel,
  then the C call). The hidden variables are no CSV columns.

`assert` statements inside an inlined function are dropped (the C version of
an opaque function checks them); a recursive function is an error at the
function's declaration.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, replace

from .ir import expr as fx
from .ir.expr import Call, Expr, If, Num, Var
from .ir.causal import Block, CausalModel
from .ir.flat import FlatEquation, FlatModel, FlatVariable
from .ir.functions import (Assign, Break, CallStatement, ForStatement, FlatFunction,
                           IfStatement, Return, Statement, WhileStatement)
from .ir.source import MdlcError, Span

# statements executed symbolically per call before the function is left opaque
MAX_INLINE_STEPS = 100_000
HIDDEN_SEPARATOR = "#"  # '<function>#<k>': no model name contains '#'


def hidden_name(func: str, k: int) -> str:
    return f"{func}{HIDDEN_SEPARATOR}{k}"


class _Opaque(Exception):
    """The body cannot be executed symbolically; the call stays a call."""


@dataclass(frozen=True, slots=True)
class _LoopEnd:
    """Marker after an unrolled loop: `break` skips to it."""

    index: str
    outer: Expr | None  # the index's value outside the loop (None: unset)


@dataclass(frozen=True, slots=True)
class _SetIndex:
    index: str
    value: float


_Item = Statement | _LoopEnd | _SetIndex
_UNSET = None  # env value of a variable that may not be assigned on some path


# ---------------------------------------------------------------- recursion

def _calls_in(e: Expr, functions: dict[str, FlatFunction]) -> set[str]:
    return {n.func for n in fx.walk(e) if isinstance(n, Call) and n.func in functions}


def _statement_exprs(body: tuple[Statement, ...]):
    for s in body:
        if isinstance(s, Assign):
            yield s.value
        elif isinstance(s, IfStatement):
            for cond, branch in s.branches:
                yield cond
                yield from _statement_exprs(branch)
            yield from _statement_exprs(s.else_body)
        elif isinstance(s, ForStatement):
            yield from (s.start, s.step, s.stop)
            yield from _statement_exprs(s.body)
        elif isinstance(s, WhileStatement):
            yield s.condition
            yield from _statement_exprs(s.body)
        elif isinstance(s, CallStatement):
            yield from s.args


def callees(f: FlatFunction, functions: dict[str, FlatFunction]) -> set[str]:
    """The user functions f's body and defaults call directly."""
    out: set[str] = set()
    for e in _statement_exprs(f.body):
        out |= _calls_in(e, functions)
    for p in f.inputs + f.outputs + f.protected:
        if p.default is not None:
            out |= _calls_in(p.default, functions)
    return out


def check_recursion(functions: dict[str, FlatFunction]) -> None:
    """A positioned error for the first function that calls itself (directly or not)."""
    graph = {name: callees(f, functions) for name, f in functions.items()}
    state: dict[str, int] = {}  # 1 on the stack, 2 done

    def visit(name: str, path: list[str]) -> None:
        state[name] = 1
        path.append(name)
        for callee in sorted(graph[name]):
            if state.get(callee) == 1:
                cycle = path[path.index(callee):] + [callee]
                f = functions[callee]
                raise MdlcError(f"function '{callee}' is recursive ("
                                + " -> ".join(cycle) + "); mdlc supports no recursion",
                                f.span)
            if callee not in state:
                visit(callee, path)
        path.pop()
        state[name] = 2

    for name in functions:
        if name not in state:
            visit(name, [])


# ---------------------------------------------------------------- symbolic execution

def _constant(e: Expr) -> float | None:
    """e's value when it has no variables, time or non-numeric calls."""
    for n in fx.walk(e):
        if isinstance(n, (Var, fx.Time)) or (isinstance(n, Call) and n.func not in fx.FUNCTIONS):
            return None
    try:
        return fx.evaluate(e, lambda v: 0.0)
    except (ArithmeticError, ValueError):
        return None


def _fold(e: Expr) -> Expr:
    value = _constant(e)
    return e if value is None or isinstance(e, Num) else Num(float(value))


def _if(cond: Expr, then: Expr, orelse: Expr) -> Expr:
    return then if then == orelse else If(cond, then, orelse)


_SUBSCRIPT = re.compile(r"\[([^\[\]]*)\]")
_INDEX_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$|^\d+$|^[-+*() 0-9A-Za-z_]*$")


def _has_return_or_break(body: tuple[Statement, ...], loop_level: bool = True) -> bool:
    """A Return anywhere, or a Break not inside a nested loop."""
    for s in body:
        if isinstance(s, Return) or (isinstance(s, Break) and loop_level):
            return True
        if isinstance(s, IfStatement):
            if any(_has_return_or_break(b, loop_level) for _, b in s.branches) \
                    or _has_return_or_break(s.else_body, loop_level):
                return True
        elif isinstance(s, (ForStatement, WhileStatement)):
            if _has_return_or_break(s.body, False):
                return True
    return False


class _Execution:
    """One symbolic run of a function body."""

    def __init__(self, f: FlatFunction, inliner: "Inliner"):
        self.f = f
        self.inliner = inliner
        self.steps = 0
        self.indices: set[str] = set()

    # names in bodies may carry subscripts in loop indices: 'a[i]', 'a[i+1]'
    def name(self, name: str, env: dict[str, Expr | None]) -> str:
        if "[" not in name or not self.indices:
            return name

        def sub(m: re.Match) -> str:
            parts = []
            for part in m.group(1).split(","):
                text = part.strip()
                if not _INDEX_TOKEN.match(text):
                    return m.group(0)
                value = self._index_value(text, env)
                if value is None:
                    return m.group(0)
                parts.append(str(value))
            return "[" + ",".join(parts) + "]"
        return _SUBSCRIPT.sub(sub, name)

    def _index_value(self, text: str, env: dict[str, Expr | None]) -> int | None:
        if text.isdigit():
            return int(text)
        names = {}
        for ident in re.findall(r"[A-Za-z_][A-Za-z0-9_]*", text):
            value = env.get(ident)
            if ident not in self.indices or not isinstance(value, Num):
                return None
            names[ident] = int(value.value)
        try:
            return int(eval(text, {"__builtins__": {}}, names))  # noqa: S307 (digits, + - * ( ) and loop indices only)
        except (ArithmeticError, SyntaxError, NameError, TypeError):
            return None

    def value(self, e: Expr, env: dict[str, Expr | None]) -> Expr:
        """e in the caller's terms: the body's names replaced by their current values."""
        def lookup(v: Var) -> Expr:
            name = self.name(v.name, env)
            if name not in env:
                raise MdlcError(f"function '{self.f.name}': '{name}' is not an input, output "
                                "or protected variable of the function", self.f.span)
            value = env[name]
            if value is _UNSET:
                raise MdlcError(f"function '{self.f.name}': '{name}' may be used before it is "
                                "assigned", self.f.span)
            if v.der:
                raise MdlcError(f"function '{self.f.name}': der() inside a function", self.f.span)
            return value
        return fx.substitute(self.inliner.expression(e), lookup)

    def run(self, items: list[_Item], env: dict[str, Expr | None]) -> dict[str, Expr | None]:
        k = 0
        while k < len(items):
            s = items[k]
            self.steps += 1
            if self.steps > MAX_INLINE_STEPS:
                raise _Opaque("too large to inline")
            k += 1
            if isinstance(s, Assign):
                env[self.name(s.target, env)] = self.value(s.value, env)
            elif isinstance(s, _SetIndex):
                env[s.index] = Num(s.value)
            elif isinstance(s, _LoopEnd):
                self._leave_loop(s, env)
            elif isinstance(s, Return):
                return env
            elif isinstance(s, Break):
                while k < len(items) and not isinstance(items[k], _LoopEnd):
                    k += 1
                if k == len(items):
                    raise MdlcError(f"function '{self.f.name}': break outside a loop", s.span)
            elif isinstance(s, ForStatement):
                items = self._unroll(s, env) + items[k:]
                k = 0
            elif isinstance(s, IfStatement):
                rest = items[k:]
                bodies = [stmt for _, body in s.branches for stmt in body]
                if _has_return_or_break(tuple(bodies) + s.else_body):
                    # the code after the if runs only on paths that did not leave:
                    # each branch continues with it, and the paths merge at the end
                    return self._branch(s, env, rest)
                env = self._branch(s, env, [])
            elif isinstance(s, CallStatement):
                if s.func == "assert":
                    continue  # dropped when inlined (see the module docstring)
                raise MdlcError(f"function '{self.f.name}': {s.func}() inside a function is "
                                "not supported", s.span)
            elif isinstance(s, WhileStatement):
                raise _Opaque("while loop")
            else:
                raise TypeError(s)
        return env

    def _leave_loop(self, end: _LoopEnd, env: dict[str, Expr | None]) -> None:
        self.indices.discard(end.index)
        if end.outer is None:
            env.pop(end.index, None)
        else:
            env[end.index] = end.outer

    def _unroll(self, s: ForStatement, env: dict[str, Expr | None]) -> list[_Item]:
        start, step, stop = (_constant(self.value(e, env)) for e in (s.start, s.step, s.stop))
        if start is None or step is None or stop is None:
            raise _Opaque("loop range depends on the arguments")
        if step == 0:
            raise MdlcError(f"function '{self.f.name}': a for-loop with step 0", s.span)
        count = int((stop - start) // step + 1e-9) + 1 if (stop - start) * step >= 0 else 0
        if count * max(1, len(s.body)) > MAX_INLINE_STEPS:
            raise _Opaque("loop too long to unroll")
        self.indices.add(s.index)
        items: list[_Item] = []
        for n in range(count):
            items.append(_SetIndex(s.index, start + n * step))
            items.extend(s.body)
        outer = env.get(s.index) if s.index in env else None
        items.append(_LoopEnd(s.index, outer))
        return items

    def _branch(self, s: IfStatement, env: dict[str, Expr | None],
                rest: list[_Item]) -> dict[str, Expr | None]:
        """Execute the taken branch (constant conditions) or every branch, merged."""
        arms: list[tuple[Expr, tuple[Statement, ...]]] = []
        for cond, body in s.branches:
            c = _fold(self.value(cond, env))
            if isinstance(c, Num):
                if c.value:
                    return self.run(list(body) + rest, env)
                continue
            arms.append((c, body))
        if not arms:
            return self.run(list(s.else_body) + rest, env)
        # every path starts from the same loop indices (a path's loop end removes one)
        saved = set(self.indices)
        results = []
        for _, body in arms:
            self.indices = set(saved)
            results.append(self.run(list(body) + rest, dict(env)))
        self.indices = set(saved)
        out = self.run(list(s.else_body) + rest, dict(env))
        for (cond, _), branch_env in zip(reversed(arms), reversed(results)):
            merged: dict[str, Expr | None] = {}
            for name in set(branch_env) | set(out):
                a, b = branch_env.get(name, _UNSET), out.get(name, _UNSET)
                merged[name] = _UNSET if a is _UNSET or b is _UNSET else _if(cond, a, b)
            out = merged
        return out


class Inliner:
    """Replaces calls of inlinable user functions in expressions."""

    def __init__(self, functions: dict[str, FlatFunction]):
        self.functions = functions
        self.opaque: dict[str, str] = {}  # function -> why it cannot be inlined (when known)

    def expression(self, e: Expr) -> Expr:
        if not any(isinstance(n, Call) and n.func in self.functions for n in fx.walk(e)):
            return e
        return self._rewrite(e)

    def _rewrite(self, e: Expr) -> Expr:
        kids = fx.children(e)
        new = tuple(self._rewrite(k) for k in kids) if kids else kids
        if isinstance(e, Call) and e.func in self.functions:
            return self.call(self.functions[e.func], new)
        return e if new == kids else fx.rebuild(e, new)

    def call(self, f: FlatFunction, args: tuple[Expr, ...]) -> Expr:
        """The value of f(args): its first output as an expression, or the call itself."""
        if not f.outputs:
            raise MdlcError(f"function '{f.name}' has no output and cannot be used in an "
                            "expression", f.span)
        if len(args) != len(f.inputs):
            raise MdlcError(f"function '{f.name}' takes {len(f.inputs)} arguments, "
                            f"{len(args)} given", f.span)
        if f.external is not None or f.name in self.opaque:
            return Call(f.name, args)
        try:
            return self._execute(f, args)
        except _Opaque as why:
            self.opaque[f.name] = str(why)
            return Call(f.name, args)

    def _execute(self, f: FlatFunction, args: tuple[Expr, ...]) -> Expr:
        env: dict[str, Expr | None] = {}
        for p, a in zip(f.inputs, args):
            env[p.name] = a
        run = _Execution(f, self)
        for p in f.outputs + f.protected:
            env[p.name] = run.value(p.default, env) if p.default is not None else _UNSET
        env = run.run(list(f.body), env)
        out = f.outputs[0]
        value = env.get(out.name, _UNSET)
        if value is _UNSET:
            raise MdlcError(f"function '{f.name}': output '{out.name}' is not assigned on "
                            "every path", out.span or f.span)
        return value


# ---------------------------------------------------------------- opaque calls

class _Hider:
    """Gives every distinct opaque call its hidden variable and equation."""

    def __init__(self, model: FlatModel):
        self.model = model
        self.by_call: dict[Call, str] = {}
        self.equations: list[FlatEquation] = []
        self.counter: dict[str, int] = {}

    def expression(self, e: Expr, span: Span | None, origin: str) -> Expr:
        functions = self.model.functions
        if not any(isinstance(n, Call) and n.func in functions for n in fx.walk(e)):
            return e
        kids = fx.children(e)
        new = tuple(self.expression(k, span, origin) for k in kids) if kids else kids
        if isinstance(e, Call) and e.func in functions:
            return Var(self._hidden(Call(e.func, new), span, origin))
        return e if new == kids else fx.rebuild(e, new)

    def _hidden(self, call: Call, span: Span | None, origin: str) -> str:
        known = self.by_call.get(call)
        if known is not None:
            return known
        f = self.model.functions[call.func]
        k = self.counter.get(call.func, 0) + 1
        self.counter[call.func] = k
        name = hidden_name(call.func, k)
        where = span or f.span
        out = f.outputs[0]
        self.model.variables[name] = FlatVariable(
            name, "continuous", "local", out.type, where,
            description=f"result of the call {fx.to_text(call)}"[:200], hidden=True)
        self.equations.append(FlatEquation(Var(name), call, origin, where, "user"))
        self.by_call[call] = name
        return name


# ---------------------------------------------------------------- the stage

def functions(model: FlatModel) -> FlatModel:
    """Inline the inlinable calls; give each opaque call a hidden variable."""
    if not model.functions:
        return model
    check_recursion(model.functions)
    inliner = Inliner(model.functions)
    hider = _Hider(model)

    def rewrite(e: Expr | None, span: Span | None, origin: str) -> Expr | None:
        if e is None:
            return None
        return hider.expression(inliner.expression(e), span, origin)

    model.equations = [_equation(eq, rewrite) for eq in model.equations]
    model.initial_equations = [_equation(eq, rewrite) for eq in model.initial_equations]
    model.when_clauses = [_when(w, rewrite) for w in model.when_clauses]
    model.assertions = [replace(a, condition=rewrite(a.condition, a.span, a.origin))
                        for a in model.assertions]
    for fv in list(model.variables.values()):
        if fv.binding is not None or fv.start is not None:
            # parameters' bindings and start values must stay in parameters: inline only
            fv.binding = inliner.expression(fv.binding) if fv.binding is not None else None
            fv.start = inliner.expression(fv.start) if fv.start is not None else None
            for e in (fv.binding, fv.start):
                if e is not None and _calls_in(e, model.functions):
                    raise MdlcError(f"'{fv.name}': a binding or start value calls a function "
                                    "that cannot be inlined", fv.span)
    model.equations += hider.equations
    used = set()
    for eq in hider.equations:
        used |= _used_functions(eq.rhs, model.functions)
    # codegen needs exactly the functions that are still called, and what they call
    model.functions = {name: f for name, f in model.functions.items() if name in used}
    return model


def _used_functions(e: Expr, functions: dict[str, FlatFunction]) -> set[str]:
    todo = list(_calls_in(e, functions))
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo.extend(callees(functions[name], functions))
    return seen


def _equation(eq: FlatEquation, rewrite) -> FlatEquation:
    lhs = rewrite(eq.lhs, eq.span, eq.origin)
    rhs = rewrite(eq.rhs, eq.span, eq.origin)
    return eq if lhs is eq.lhs and rhs is eq.rhs else replace(eq, lhs=lhs, rhs=rhs)


def _when(w, rewrite):
    branches = []
    for b in w.branches:
        actions = tuple(replace(a, value=rewrite(a.value, a.span or b.span, w.origin))
                        for a in b.actions)
        branches.append(replace(b, condition=rewrite(b.condition, b.span, w.origin),
                                elements=tuple(rewrite(e, b.span, w.origin)
                                               for e in b.elements),
                                actions=actions))
    return replace(w, branches=tuple(branches))


def attach_functions(causal: CausalModel, flat: FlatModel) -> None:
    """After structure: codegen gets the opaque functions, and the hidden variables
    leave the CSV columns (CausalModel.hidden)."""
    causal.functions = dict(flat.functions)
    if not causal.functions:
        return
    for block in causal.blocks + causal.initial_blocks:
        _check_call_block(block, causal.functions)
    if not any(fv.hidden for _, fv in causal.outputs):
        return
    causal.hidden += [(v, fv) for v, fv in causal.outputs if fv.hidden]  # after structure's
    causal.outputs = [(v, fv) for v, fv in causal.outputs if not fv.hidden]


def _check_call_block(block: Block, functions: dict[str, FlatFunction]) -> None:
    """An opaque call can only be computed explicitly: its block must be `h = f(args)`
    solved for h (codegen then calls f); anything else is a positioned error."""
    sol = block.solution
    if isinstance(sol, Call) and sol.func in functions and len(block.unknowns) == 1 \
            and not any(_calls_in(a, functions) for a in sol.args):
        return
    exprs = [sol] if sol is not None else [e for eq in block.equations for e in (eq.lhs, eq.rhs)]
    for e in exprs:
        called = sorted(_calls_in(e, functions))
        if called:
            span = next((eq.span for eq in block.equations if eq.span is not None), None)
            unknowns = ", ".join(fx.to_text(u) for u in block.unknowns[:5])
            raise MdlcError(f"the function '{called[0]}' cannot be inlined (it has a while loop "
                            "or is external) and its call is part of an algebraic loop or must be "
                            f"solved for one of its arguments (unknowns: {unknowns}); mdlc calls "
                            "such functions only to compute their result explicitly", span)
