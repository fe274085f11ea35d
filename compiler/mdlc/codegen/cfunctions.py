"""User functions that stay calls (functions.py: the opaque ones) -> C.

    code = emit(causal.functions)      # code.text goes before the kernels of model.c
    code.c_names['Pkg.f']              # 'fn_Pkg_f': double fn_Pkg_f(double, ...)

Every function becomes one `static double fn_<name>(double ...)` taking its
inputs in declaration order and returning its first output (Integer and
Boolean values are doubles in model.c, as in v[]):

* an algorithm function: its statements printed from the statement IR
  (assignments, if, for, while, return, break; a failed assert reports a
  warning; a call running more than LOOP_LIMIT loop iterations reports an error
  and returns NaN, which stops the run), expressions by `c_expression`. Locals
  are mangled (`l_<name>`), never raw model text.
* an `external "C"` function: a wrapper that converts the arguments (Integer
  and Boolean -> int) and calls the C function; a void C function gets its
  outputs by pointer. Without an Include annotation the wrapper is preceded
  by a prototype made from the declaration (`double ctrl(double u, int k);`).

The Include annotation's text is placed verbatim before the model code: it is
the user's C code (typically `#include "ctrl.h"`, or `#include "ctrl.c"`
with IncludeDirectory pointing at the .c file's folder, which needs no other
build step). Its directories, libraries and sources go to `build_info`
(codegen writes it as model_build.json for build.py and fmu.py).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

from ..ir import expr as fx
from ..ir.expr import Expr
from ..ir.functions import (Assign, Break, CallStatement, FlatFunction, ForStatement,
                            IfStatement, Param, Return, Statement, WhileStatement)
from ..ir.source import MdlcError
from .cnames import Identifiers, c_comment, c_string, truncate
from .cprinter import c_double

_C_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
# names model.c defines itself (templates/c/model.c.j2 and the kernels): an external
# function of one of these names would clash
_MODEL_C_NAMES = re.compile(
    r"^(bind_parameters|evaluate|evaluate_vars|initialize|jacobian|jacobian_sparse|all_finite|"
    r"solve_loop|loop_context|vars|params|state_var_index|der_var_index|state_nominal|"
    r"jac_colptr|jac_rowind|main|(ode|init|bind|start|event|when|zc|call|fn|l)_\w*|"
    r"[A-Z]_\w*|mdlc_\w*|MDLC_\w*)$")

_MATH = {"abs": "fabs", "min": "fmin", "max": "fmax"}

# loop iterations (every while and for body, nested ones included) one call of a
# user function may run before it is stopped: far more than a real function
# needs, and about a second of the simplest loop
LOOP_LIMIT = 100_000_000

BUILD_KEYS = ("include_directories", "library_directories", "libraries", "sources")


@dataclass(slots=True)
class FunctionsC:
    text: str  # C: Include texts, prototypes, the static functions (callees first)
    c_names: dict[str, str]  # qualified function name -> the static function's name
    # external build needs, by BUILD_KEYS (absolute paths; names for -l); empty keys left out
    # and "externals": one dict per external function (name, C name, Include text,
    # libraries, directories, span as [file, line, col, end_line, end_col])
    build_info: dict[str, list] = field(default_factory=dict)


def _c_type(p: Param) -> str:
    return "int" if p.type in ("Integer", "Boolean") else "double"


def c_expression(e: Expr, local: dict[str, str], c_names: dict[str, str], where: str) -> str:
    """e as a C double expression; names through `local`, user calls through `c_names`."""
    if isinstance(e, fx.Num):
        return c_double(e.value)
    if isinstance(e, fx.Var):
        if e.der or e.name not in local:
            raise MdlcError(f"{where}: '{fx.to_text(e)}' is not a variable of the function")
        return local[e.name]
    if isinstance(e, fx.Time):
        raise MdlcError(f"{where}: 'time' cannot be used inside a function")
    r = lambda x: c_expression(x, local, c_names, where)  # noqa: E731
    if isinstance(e, fx.Neg):
        return f"(-{r(e.operand)})"
    if isinstance(e, fx.Not):
        return f"(double)(!({r(e.operand)}))"
    if isinstance(e, fx.BinOp):
        if e.op == "^":
            return f"pow({r(e.left)}, {r(e.right)})"
        return f"({r(e.left)} {e.op} {r(e.right)})"
    if isinstance(e, fx.Compare):
        op = {"==": "==", "<>": "!="}.get(e.op, e.op)
        return f"(double)({r(e.left)} {op} {r(e.right)})"
    if isinstance(e, fx.Logic):
        return f"(double)({r(e.left)} {'&&' if e.op == 'and' else '||'} {r(e.right)})"
    if isinstance(e, fx.If):
        return f"({r(e.cond)} ? {r(e.then)} : {r(e.orelse)})"
    if isinstance(e, fx.Call):
        args = ", ".join(r(a) for a in e.args)
        if e.func in c_names:
            return f"{c_names[e.func]}({args})"
        if e.func == "sign":
            x = r(e.args[0])
            return f"(double)(({x} > 0.0) - ({x} < 0.0))"
        if e.func in fx.FUNCTIONS:
            return f"{_MATH.get(e.func, e.func)}({args})"
        raise MdlcError(f"{where}: {e.func}() cannot be used inside a function")
    raise TypeError(e)


class _Body:
    def __init__(self, f: FlatFunction, c_names: dict[str, str]):
        self.f = f
        self.c_names = c_names
        self.where = f"function '{f.name}'"
        self._ids = Identifiers("l_")
        self.local = {p.name: self._ids.c_identifier(p.name)
                      for p in f.inputs + f.outputs + f.protected}
        self.indices: list[str] = []
        self.lines: list[str] = []
        self.counts_loops = False  # a loop was printed: the body needs mdlc_iterations

    def expr(self, e: Expr) -> str:
        return c_expression(e, self.local, self.c_names, self.where)

    def statements(self, body: tuple[Statement, ...], depth: int) -> None:
        pad = "    " * depth
        for s in body:
            if isinstance(s, Assign):
                if s.target not in self.local:
                    raise MdlcError(f"{self.where}: cannot assign '{s.target}' in C (not a "
                                    "scalar variable of the function)", s.span)
                self.lines.append(f"{pad}{self.local[s.target]} = {self.expr(s.value)};")
            elif isinstance(s, IfStatement):
                for k, (cond, branch) in enumerate(s.branches):
                    head = "if" if k == 0 else "} else if"
                    self.lines.append(f"{pad}{head} ({self.expr(cond)}) {{")
                    self.statements(branch, depth + 1)
                if s.else_body:
                    self.lines.append(f"{pad}}} else {{")
                    self.statements(s.else_body, depth + 1)
                self.lines.append(f"{pad}}}")
            elif isinstance(s, ForStatement):
                self._for(s, depth)
            elif isinstance(s, WhileStatement):
                self.lines.append(f"{pad}while ({self.expr(s.condition)}) {{")
                self._count_iteration(depth + 1)
                self.statements(s.body, depth + 1)
                self.lines.append(f"{pad}}}")
            elif isinstance(s, Return):
                self.lines.append(f"{pad}return {self.local[self.f.outputs[0].name]};")
            elif isinstance(s, Break):
                self.lines.append(f"{pad}break;")
            elif isinstance(s, CallStatement) and s.func == "assert" and s.args:
                message = truncate(f"assertion failed in function {self.f.name}: {s.message}",
                                   1000).replace("%", "%%")
                self.lines.append(f"{pad}if (!({self.expr(s.args[0])})) {{")
                self.lines.append(f"{pad}    mdlc_report(MDLC_WARNING, {c_string(message)});")
                self.lines.append(f"{pad}}}")
            else:
                raise MdlcError(f"{self.where}: this statement cannot be compiled to C",
                                getattr(s, "span", None))

    def _for(self, s: ForStatement, depth: int) -> None:
        pad = "    " * depth
        if s.index in self.local:
            raise MdlcError(f"{self.where}: the loop index '{s.index}' hides a variable", s.span)
        n = len(self.indices)
        index = self._ids.c_identifier(f"{s.index}_{n}")
        self.indices.append(index)
        # the range is evaluated once, before the loop, as Modelica's range expression
        self.lines.append(f"{pad}{{")
        self.lines.append(f"{pad}    const double stop_{n} = {self.expr(s.stop)};")
        self.lines.append(f"{pad}    const double step_{n} = {self.expr(s.step)};")
        start = self.expr(s.start)
        self.local[s.index] = index
        self.lines.append(f"{pad}    for ({index} = {start}; step_{n} > 0.0 ? "
                          f"{index} <= stop_{n} : {index} >= stop_{n}; {index} += step_{n}) {{")
        self._count_iteration(depth + 2)
        self.statements(s.body, depth + 2)
        self.lines.append(f"{pad}    }}")
        self.lines.append(f"{pad}}}")
        del self.local[s.index]

    def _count_iteration(self, depth: int) -> None:
        """Every loop body counts the call's iterations: past LOOP_LIMIT the call
        reports an error naming the function and returns NaN, which stops the
        run (the simulator refuses a NaN value), instead of never returning."""
        pad = "    " * depth
        self.counts_loops = True
        message = (f"function {self.f.name}{_location(self.f)}: more than {LOOP_LIMIT} loop "
                   "iterations in one call (an endless while loop?); stopped")
        self.lines.append(f"{pad}if (++mdlc_iterations > {LOOP_LIMIT}LL) {{")
        self.lines.append(f"{pad}    mdlc_stopped = 1;")
        self.lines.append(f"{pad}    mdlc_report(MDLC_ERROR, "
                          f"{c_string(truncate(message, 1000).replace('%', '%%'))});")
        self.lines.append(f"{pad}    return NAN;")
        self.lines.append(f"{pad}}}")


def _signature(f: FlatFunction, c_name: str, local: dict[str, str]) -> str:
    params = ", ".join(f"double {local[p.name]}" for p in f.inputs) or "void"
    return f"static double {c_name}({params})"


def _location(f: FlatFunction) -> str:
    if f.span is None or f.span.line <= 0:
        return ""
    return f" ({f.span.file.replace(chr(92), '/').rsplit('/', 1)[-1]}:{f.span.line})"


def _algorithm_function(f: FlatFunction, c_name: str, c_names: dict[str, str]) -> str:
    body = _Body(f, c_names)
    body.statements(f.body, 1)
    decls = []
    for p in f.outputs + f.protected:
        init = body.expr(p.default) if p.default is not None else "0.0"
        decls.append(f"    double {body.local[p.name]} = {init};")
    decls += [f"    double {i};" for i in body.indices]
    if body.counts_loops:
        # once stopped, later calls (the event search, Newton) fail at once
        decls.append("    static int mdlc_stopped = 0;")
        decls.append("    long long mdlc_iterations = 0;")
        decls.append("    if (mdlc_stopped)")
        decls.append("        return NAN;")
    # not every input, output or protected variable need be read
    decls += [f"    (void){body.local[p.name]};" for p in f.inputs + f.outputs + f.protected]
    lines = [f"/* function {c_comment(f.name)}{c_comment(_location(f))} */",
             _signature(f, c_name, body.local), "{", *decls, *body.lines,
             f"    return {body.local[f.outputs[0].name]};", "}", ""]
    return "\n".join(lines)


def _external_function(f: FlatFunction, c_name: str) -> tuple[str, str]:
    """(prototype or '', wrapper)."""
    ext = f.external
    assert ext is not None
    if not _C_NAME.match(ext.c_name) or _MODEL_C_NAMES.match(ext.c_name):
        raise MdlcError(f"function '{f.name}': the external C name '{ext.c_name}' is not usable "
                        "(not a C identifier, or a name the generated model.c uses itself)",
                        ext.span or f.span)
    ids = Identifiers("l_")
    params = {p.name: p for p in f.inputs + f.outputs}
    local = {name: ids.c_identifier(name) for name in params}
    outputs = {p.name for p in f.outputs}
    proto_args, call_args = [], []
    for name in ext.args:
        if name not in params:
            raise MdlcError(f"function '{f.name}': the external call passes '{name}', which is "
                            "not an input or output", ext.span or f.span)
        p = params[name]
        if name in outputs:  # passed by pointer: the C function writes it
            proto_args.append(f"{_c_type(p)} *{local[name]}")
            call_args.append(f"&{local[name]}_value")
        else:
            proto_args.append(f"{_c_type(p)} {local[name]}")
            call_args.append(f"({_c_type(p)}){local[name]}" if _c_type(p) == "int"
                             else local[name])
    result = next((p for p in f.outputs if p.name == ext.output), None)
    if ext.output and result is None:
        raise MdlcError(f"function '{f.name}': the external call returns '{ext.output}', which "
                        "is not an output", ext.span or f.span)
    ret_type = _c_type(result) if result is not None else "void"
    prototype = "" if ext.include else \
        f"{ret_type} {ext.c_name}({', '.join(proto_args) or 'void'});\n"
    lines = [f"/* function {c_comment(f.name)}{c_comment(_location(f))}: external \"C\" "
             f"{ext.c_name} */", _signature(f, c_name, local), "{"]
    first = f.outputs[0].name
    for p in f.outputs:
        if p.name in ext.args or p.name == ext.output or p.name == first:
            lines.append(f"    {_c_type(p)} {local[p.name]}_value = 0;")
    lines += [f"    (void){local[p.name]};" for p in f.inputs if p.name not in ext.args]
    call = f"{ext.c_name}({', '.join(call_args)})"
    lines.append(f"    {local[result.name]}_value = {call};" if result is not None
                 else f"    {call};")
    lines.append(f"    return (double){local[first]}_value;")
    lines += ["}", ""]
    return prototype, "\n".join(lines)


def _exprs(f: FlatFunction):
    """Every expression of f's body and defaults."""
    for p in f.inputs + f.outputs + f.protected:
        if p.default is not None:
            yield p.default
    stack: list[Statement] = list(f.body)
    while stack:
        s = stack.pop()
        if isinstance(s, Assign):
            yield s.value
        elif isinstance(s, IfStatement):
            for cond, branch in s.branches:
                yield cond
                stack.extend(branch)
            stack.extend(s.else_body)
        elif isinstance(s, ForStatement):
            yield from (s.start, s.step, s.stop)
            stack.extend(s.body)
        elif isinstance(s, WhileStatement):
            yield s.condition
            stack.extend(s.body)
        elif isinstance(s, CallStatement):
            yield from s.args


def _order(functions: dict[str, FlatFunction]) -> list[str]:
    """Callees before callers (functions.py has rejected recursion)."""
    out: list[str] = []
    seen: set[str] = set()

    def visit(name: str) -> None:
        if name in seen:
            return
        seen.add(name)
        for e in _exprs(functions[name]):
            for node in fx.walk(e):
                if isinstance(node, fx.Call) and node.func in functions:
                    visit(node.func)
        out.append(name)

    for name in functions:
        visit(name)
    return out


def emit(functions: dict[str, FlatFunction]) -> FunctionsC:
    ids = Identifiers("fn_")
    c_names = {name: ids.c_identifier(name) for name in functions}
    includes: list[str] = []
    prototypes: list[str] = []
    bodies: list[str] = []
    info: dict[str, list[str]] = {key: [] for key in BUILD_KEYS}
    for name in _order(functions):
        f = functions[name]
        if not f.outputs:
            raise MdlcError(f"function '{f.name}' has no output", f.span)
        if f.external is None:
            bodies.append(_algorithm_function(f, c_names[name], c_names))
            continue
        ext = f.external
        if ext.include and ext.include not in includes:
            includes.append(ext.include)
        proto, wrapper = _external_function(f, c_names[name])
        if proto and proto not in prototypes:
            prototypes.append(proto)
        bodies.append(wrapper)
        # where each external function is declared: build.py names it when gcc
        # cannot find its Include file or library, or the symbol it calls
        span = ext.span or f.span
        info.setdefault("externals", []).append({
            "function": f.name, "c_name": ext.c_name, "include": ext.include,
            "libraries": list(ext.libraries), "include_directories": list(ext.include_directories),
            "library_directories": list(ext.library_directories),
            "span": [span.file, span.line, span.col, span.end_line, span.end_col]
            if span is not None else None})
        for key, values in zip(BUILD_KEYS, (ext.include_directories, ext.library_directories,
                                            ext.libraries, ext.sources)):
            for value in values:
                if value not in info[key]:
                    info[key].append(value)
    parts = []
    for text in includes:
        parts.append("/* the Include annotation of an external function: the user's C code, "
                     "placed verbatim */\n" + text.rstrip("\n") + "\n")
    if prototypes:
        parts.append("/* external functions, declared from their Modelica declarations */\n"
                     + "".join(prototypes))
    parts.extend(bodies)
    return FunctionsC("\n".join(parts), c_names, {k: v for k, v in info.items() if v})
