"""User functions: `function` classes -> ir.functions.FlatFunction.

Part of the elaborate stage. A call `f(a, b = 2)` is bound to the function's
inputs (positional, then named, then the declared defaults in dependency
order) and becomes `Call('<qualified name>', inputs in order)`; the function
itself is elaborated once, on its first call, into a FlatFunction:

* inputs, outputs and protected variables as scalar Params (arrays are split
  into elements 'a[1]', 'a[2]', ...), bindings of outputs and protected
  variables as leading assignments;
* the algorithm as ir.functions statements: for-loops over ranges known at
  compile time (and without break) are unrolled, other loops stay loops;
* or an `external "C"` declaration with its Include/Library annotations
  (directories resolved against the .mdl file or a modelica:// URI).

What a call means at run time (inlined or called in C) is decided later by the
functions stage. When a parameter's value needs a call, `_run_function`
interprets the FlatFunction at compile time. A recursive function is an error.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

from ..ir import ast
from ..ir import expr as fx
from ..ir import functions as ff
from ..ir.source import MdlcError, Span
from ..library import BUILTIN_TYPES, ClassNode
from .instances import Ctx
from .values import Value, _did_you_mean, _flat_list, _is_parametric, _pairs


class UserFunctions:
    """The function part of Elaborator (a mixin of it): uses its library, class
    expansion, flatten() and the `functions`/`signatures` tables."""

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

    def _tuple_call(self, call: ast.Call, n_targets: int, ctx: Ctx) -> list[fx.Expr]:
        """`(a, b, c) = f(x)`: the value of each of f's first n_targets outputs, as calls
        of f (its first output) and of variants of f that return output k instead
        (named 'f/k': the same algorithm with its outputs reordered)."""
        cls = self.lib.find(call.func.dotted, self._scope(call.func, ctx.lexical))
        if cls is None or cls.ast.kind != "function":
            raise MdlcError(f"'{call.func.dotted}' is not a function; `(a, b) = f(x)` needs a "
                            "function with several outputs", call.func.span)
        first = self._user_call(cls, call, ctx)
        assert isinstance(first, fx.Call)
        sig, fn = self.signatures[cls.qualified], self.functions[cls.qualified]
        if n_targets > len(sig.outputs):
            raise MdlcError(f"function '{cls.qualified}' has {len(sig.outputs)} output(s), not "
                            f"{n_targets}", call.span)
        if any(g.dims for g in sig.outputs[:n_targets]):
            raise MdlcError(f"function '{cls.qualified}' returns an array; array outputs are "
                            "not supported", call.span)
        values = [first]
        for k in range(1, n_targets):
            name = f"{cls.qualified}/{k + 1}"
            if name not in self.functions:
                if fn.external is not None:
                    raise MdlcError(f"external function '{cls.qualified}': only its first "
                                    "output can be used", call.span)
                outputs = (fn.outputs[k],) + fn.outputs[:k] + fn.outputs[k + 1:]
                self.functions[name] = dataclasses.replace(fn, name=name, outputs=outputs)
            values.append(fx.Call(name, first.args))
        return values

    def _function(self, cls: ClassNode, span: Span) -> "_Signature":
        q = cls.qualified
        if q in self.signatures:
            return self.signatures[q]
        if q in self.functions_pending:
            raise MdlcError(f"function '{q}' calls itself; recursive functions are not "
                            "supported", span)
        self.functions_pending.add(q)
        checks, self.divisor_checks = self.divisor_checks, None  # not in a function body
        try:
            sig, fn = self._build_function(cls)
        finally:
            self.functions_pending.discard(q)
            self.divisor_checks = checks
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
                self._expand_checked(self.lib.lookup(tname, self._scope(decl.type_name, scope),
                                                     decl.type_name.span),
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
            out = []
            values = self._tuple_call(st.call, len(st.targets), ctx)
            for target, v in zip(st.targets, values):
                if target is not None:
                    out += self._fstatement(ast.AssignStatement(target, _Computed(v), st.span),
                                            ctx, fs)
            return out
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

    # ------------------------------------------------------------ compile-time evaluation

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


@dataclass(frozen=True, slots=True)
class _Computed:
    """An expression already flattened (an output of a tuple call) where an AST
    expression is expected: flatten() returns its value."""

    value: fx.Expr
    span: Span | None = None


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
