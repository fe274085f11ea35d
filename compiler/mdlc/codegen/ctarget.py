"""The C target: CausalModel -> the records templates/c/model.c.j2 places.

Input: a CausalModel and its casadi `Plan` (casadi_backend). Output: the
template context, plus model_info.json. This module decides the C layout:

* v[] is CausalModel.outputs in order; p[] is CausalModel.parameters in
  order. Each slot gets an enumerator (`V_R1_i`, `P_R1_R`) made by
  `Identifiers.c_identifier`, and kernels index the arrays with them.
* Kernels (printed by cprinter) read and write v/p directly. The wrappers
  around them (evaluate, initialize, Newton callbacks) are in the template.
* Model text (names, units, descriptions, equations in comments, loop
  messages) is passed raw; the template escapes it with `c_string` /
  `c_comment`. Everything else handed to the template is C made here from
  identifiers and numbers only.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any, Callable

from ..ir.causal import Block, CausalModel
from ..ir.events import (INITIAL_MEMORY, TERMINAL_MEMORY, EventInfo, is_memory, pre_memory,
                         sample_instant_memory, when_memory)
from ..ir.equations import Equation
from ..ir.expr import Compare, Expr, Neg, Var, substitute, to_text, variables
from . import casadi_backend as cb
from . import cfunctions
from .cnames import Identifiers, c_string, truncate
from .cprinter import kernel_signature, print_kernel, c_double

LOOP_TOLERANCE = 1e-10
LOOP_MAX_ITERATIONS = 50
LOOP_STACK_MAX = 64  # larger Newton blocks take their work space from malloc

_PARAM_KIND = {"free": "MDLC_PARAM_FREE", "computed": "MDLC_PARAM_COMPUTED",
               "structural": "MDLC_PARAM_STRUCTURAL", "constant": "MDLC_PARAM_CONSTANT"}

# the C parameters of each kernel kind, as (declaration, name)
_CHUNK_PARAMS = [("double t", "t"), ("const double *p", "p"), ("double *v", "v")]
_LOOP_PARAMS = [("double t", "t"), ("const double *p", "p"), ("const double *v", "v"),
                ("const double *z", "z")]
_BIND_PARAMS = [("double *p", "p")]
_CALL_PARAMS = [("double t", "t"), ("const double *p", "p"), ("const double *v", "v"),
                ("double *a", "a")]
_TANGENT_PARAMS = [("double t", "t"), ("const double *p", "p"), ("const double *v", "v"),
                   ("double *dv", "dv")]
_JAC_PARAMS = [("double t", "t"), ("const double *p", "p"), ("const double *v", "v"),
               ("const double *x", "x"), ("double *J", "J")]
# event kernels: (t, p, v) -> one output array named after the kind
_EVENT_PARAMS = [("double t", "t"), ("const double *p", "p"), ("const double *v", "v")]
EVENT_MAX_ITERATIONS = 100  # passes of the event iteration before it is reported as a loop
INIT_RELATION_ROUNDS = 10  # initialization reruns until the relations settle


# a loop's row: ix = its v/p slots, cx = its constants
_TABLE_REFS = {"tv": "v[ix[{}]]", "tp": "p[ix[{}]]", "tc": "cx[{}]", "dtv": "dv[ix[{}]]"}
ROWS_SHOWN = 3  # blocks of a loop named in its comment


class _Names:
    """The C names of v and p slots. A variable or parameter gets its enumerator
    (V_..., P_...) when the code first names it, so a large rerolled model,
    whose loops read slots from tables, does not declare thousands of unused
    ones; event memory and opaque call results (M_..., H_...) always have one."""

    def __init__(self, var_texts: list[str], fixed_vars: dict[int, str],
                 param_texts: list[str]):
        # model names of the v slots 0 .. n_vars-1 (and of the reciprocals' slots)
        self._var_texts = var_texts
        self._param_texts = param_texts
        self._var_ids = Identifiers("V_")
        self._param_ids = Identifiers("P_")
        self.vars: dict[int, str] = {}  # the named v slots (outputs)
        self.params: dict[int, str] = {}
        self._fixed = fixed_vars  # memory and hidden slots

    def var(self, k: int) -> str:
        ident = self._fixed.get(k) or self.vars.get(k)
        if ident is None:
            ident = self.vars[k] = self._var_ids.c_identifier(self._var_texts[k])
        return ident

    def param(self, k: int) -> str:
        ident = self.params.get(k)
        if ident is None:
            ident = self.params[k] = self._param_ids.c_identifier(self._param_texts[k])
        return ident

    def ref(self, arg: cb.Arg, nz: int) -> str:
        if arg.array == "t":
            return "t"
        k = arg.index[nz]
        if arg.array in _TABLE_REFS:  # one row of a loop's table (RepeatedStep)
            return _TABLE_REFS[arg.array].format(k)
        if arg.array == "v":
            return f"v[{self.var(k)}]"
        if arg.array == "dv":  # a tangent (forward-mode Jacobian)
            return f"dv[{self.var(k)}]"
        if arg.array == "p":
            return f"p[{self.param(k)}]"
        return f"{arg.array}[{k}]"


def var_name(var: Var) -> str:
    return to_text(var)


def _safe_text(e: Expr, limit: int = 200) -> str:
    try:
        text = to_text(e)
    except RecursionError:
        return "<expression too deep to print>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _location(eq: Equation) -> str:
    span = eq.span
    if span is None or span.line <= 0:
        return ""
    return f" ({base_name(span.file)}:{span.line})"


def base_name(path: str) -> str:
    """The file name without directories (no Python-side paths in generated code)."""
    return path.replace("\\", "/").rsplit("/", 1)[-1]


def _equation_text(eq: Equation) -> str:
    return f"{_safe_text(eq.lhs)} = {_safe_text(eq.rhs)}{_location(eq)}"


def _unknowns_text(block: Block, limit: int = 8) -> str:
    names = [var_name(u) for u in block.unknowns]
    if len(names) > limit:
        names = names[:limit] + [f"... ({len(block.unknowns)} unknowns)"]
    return "{" + ", ".join(names) + "}"


def _block_comments(number: int, total: int, block: Block, kind: str, init: bool) -> list[str]:
    if block.equations and block.equations[0].kind == "start":  # casadi_backend._start_steps
        return [f"start value of {var_name(block.unknowns[0])}: "
                f"{_safe_text(block.equations[0].rhs)}"]
    label = f"{'initial ' if init else ''}block {number}/{total}"
    if kind == "explicit" and len(block.unknowns) == 1 and len(block.equations) == 1:
        return [f"{label}: {var_name(block.unknowns[0])} from {_equation_text(block.equations[0])}"]
    how = {"explicit": "explicit", "linear": "linear, solved symbolically",
           "torn linear": "linear, solved symbolically through its tearing",
           "loop": "solved by Newton iteration"}[kind]
    lines = [f"{label}: {_unknowns_text(block)} ({how}) from"]
    shown = block.equations[:8]
    lines += [f"  {_equation_text(eq)}" for eq in shown]
    if len(block.equations) > len(shown):
        lines.append(f"  ... ({len(block.equations)} equations)")
    return lines


def _first_location(block: Block) -> str:
    for eq in block.equations:
        loc = _location(eq)
        if loc:
            return loc
    return ""


def _kernel_record(kernel: cb.Kernel, name: str, params: list[tuple[str, str]],
                   names: _Names, comments: list[str]) -> dict[str, Any]:
    f = kernel.function
    helpers, body = print_kernel(
        f, name, params,
        input_ref=lambda i, nz: names.ref(kernel.inputs[i], nz),
        output_ref=lambda i, nz: names.ref(kernel.outputs[i], nz))
    return {"helpers": helpers, "signature": kernel_signature(name, params),
            "comments": comments, "body": body}


MIN_RUN = 4  # rows in arithmetic progression computed without a table


def _runs(rows: list[tuple[int, ...]]) -> tuple[list[tuple[int, int, list[int]]], list[int]]:
    """Split a loop's rows into runs of consecutive rows whose every column is an
    arithmetic progression, (first row, count, column strides), at least
    MIN_RUN long, and the other rows (a table); a component array's variables
    usually lie at a fixed stride in v, so most loops need no table at all."""
    runs: list[tuple[int, int, list[int]]] = []
    rest: list[int] = []
    j, n = 0, len(rows)
    while j < n:
        k = j + 1
        strides = [b - a for a, b in zip(rows[j], rows[k])] if k < n else []
        while k < n and all(rows[k][c] - rows[k - 1][c] == d for c, d in enumerate(strides)):
            k += 1
        if k - j >= MIN_RUN:
            runs.append((j, k - j, strides))
            j = k
        else:
            rest.append(j)
            j += 1
    return runs, rest


def _progression(a: int, d: int) -> str:
    """a + d*j as C."""
    step = "" if d == 0 else "j" if d == 1 else f"{d} * j"
    if not step:
        return str(a)
    return step if a == 0 else f"{a} + {step}"


def _repeated_record(step: cb.RepeatedStep, total: int, init: bool, names: _Names,
                     params: list[tuple[str, str]] = _CHUNK_PARAMS,
                     table: str | None = None) -> dict[str, Any]:
    """A loop over the rows: ix holds the row's slots (computed, for a run of rows
    at fixed strides, else read from the table {name}_ix), cx its constants.
    `table`: the name of a loop printed before whose tables this one reads."""
    name = step.kernel.function.name()
    n, width = len(step.rows), len(step.rows[0])
    owner = table or name
    _, body = print_kernel(step.kernel.function, name, params,
                           input_ref=lambda i, nz: names.ref(step.kernel.inputs[i], nz),
                           output_ref=lambda i, nz: names.ref(step.kernel.outputs[i], nz))
    runs, rest = _runs(step.rows)
    # rows in the order the loops take them: the runs, then the table's rows
    order = [r for first, count, _ in runs for r in range(first, first + count)] + rest
    n_const = len(step.constants[0])
    tables = []
    if rest:
        tables += [f"static const int {name}_ix[{len(rest) * width}] = {{"]
        tables += [f"    {', '.join(map(str, step.rows[r]))}," for r in rest]
        tables.append("};")
    if n_const:
        tables.append(f"static const double {name}_cx[{n * n_const}] = {{")
        tables += [f"    {', '.join(map(c_double, step.constants[r]))}," for r in order]
        tables.append("};")
    if table is not None:
        tables = []
    indent = "    "
    inner = "".join(f"{indent}{line}\n" for line in body.splitlines())
    text = f"{indent}int j;\n"
    offset = 0
    for first, count, strides in runs + ([(-1, len(rest), [])] if rest else []):
        text += f"{indent}for (j = 0; j < {count}; j++) {{\n"
        if first >= 0:
            slots = ", ".join(_progression(a, d) for a, d in zip(step.rows[first], strides))
            text += f"{indent * 2}const int ix[{width}] = {{{slots}}};\n"
        else:
            text += f"{indent * 2}const int *ix = {owner}_ix + {width} * j;\n"
        if n_const:
            text += f"{indent * 2}const double *cx = {owner}_cx + {n_const} * ({offset} + j);\n"
        text += inner + f"{indent}}}\n"
        offset += count
    where = f"{len(runs)} run{'s' if len(runs) != 1 else ''} at fixed strides" + \
        (f", {len(rest)} rows of {owner}_ix" if rest else "")
    comments = [f"{n} blocks of one shape ({where}; a row: the unknown's slot, the v slots "
                "read, the p slots read" + (f"; constants in {owner}_cx" if n_const else "")
                + "); the first:"]
    for number, block, kind in step.blocks[:ROWS_SHOWN]:
        comments += _block_comments(number, total, block, kind, init)
    if n > ROWS_SHOWN:
        comments.append(f"... ({n - ROWS_SHOWN} more)")
    return {"helpers": "\n".join(tables) + "\n\n" if tables else "",
            "signature": kernel_signature(name, params),
            "comments": comments, "body": text}


def _tangent_calls(steps: list[cb.Step], total: int, names: _Names,
                   kernels: list[dict[str, Any]]) -> list[str]:
    """The forward-mode derivative kernels of a rerolled model (cb.Plan.tangents)."""
    calls = []
    for step in steps:
        name = step.kernel.function.name()  # type: ignore[union-attr]
        if isinstance(step, cb.RepeatedStep):
            loop = name.removesuffix("_tangent")
            record = _repeated_record(step, total, False, names, _TANGENT_PARAMS, table=loop)
            record["comments"] = [f"the derivative of {loop}, over its table"]
            kernels.append(record)
        else:
            kernels.append(_kernel_record(step.kernel, name, _TANGENT_PARAMS, names,  # type: ignore[union-attr]
                                          ["the derivative of " + name.removesuffix("_tangent")]))
        calls.append(f"{name}(t, p, v, dv);")
    return calls


def _call_step(step: cb.CallStep, total: int, init: bool, names: _Names,
               kernels: list[dict[str, Any]], c_names: dict[str, str]) -> dict[str, Any]:
    """An opaque function call: its arguments by a kernel into a[], then the C call."""
    name = step.arguments.function.name()
    n = len(step.arguments.outputs)
    label = f"{'initial ' if init else ''}block {step.number}/{total}"
    result = f"v[{names.var(step.slot)}]"
    if n == 0:
        return {"comments": [f"{label}: call of {step.func}"],
                "lines": [f"{result} = {c_names[step.func]}();"]}
    kernels.append(_kernel_record(step.arguments, name, _CALL_PARAMS, names,
                                  _block_comments(step.number, total, step.block, "explicit",
                                                  init)
                                  + [f"the arguments of {step.func}"]))
    args = ", ".join(f"a[{k}]" for k in range(n))
    return {"comments": [f"{label}: call of {step.func}"],
            "lines": ["{", f"    double a[{n}];", f"    {name}(t, p, v, a);",
                      f"    {result} = {c_names[step.func]}({args});", "}"]}


def _steps(steps: list[cb.Step], total: int, init: bool, names: _Names,
           kernels: list[dict[str, Any]], loops: list[dict[str, Any]],
           c_names: dict[str, str] | None = None) -> list[dict[str, Any]]:
    """Kernels and loop records for one block sequence; returns the calls in order."""
    calls = []
    for step in steps:
        if isinstance(step, cb.CallStep):
            calls.append(_call_step(step, total, init, names, kernels, c_names or {}))
            continue
        if isinstance(step, cb.RepeatedStep):
            kernels.append(_repeated_record(step, total, init, names))
            name = step.kernel.function.name()
            calls.append({"comments": [f"{len(step.rows)} blocks of one shape, "
                                       f"first block {step.blocks[0][0]} of {total}"],
                          "lines": [f"{name}(t, p, v);"]})
            continue
        if isinstance(step, cb.ExplicitStep):
            name = step.kernel.function.name()
            comments = []
            for number, block, kind in step.blocks:
                comments += _block_comments(number, total, block, kind, init)
            kernels.append(_kernel_record(step.kernel, name, _CHUNK_PARAMS, names, comments))
            first, last = step.blocks[0][0], step.blocks[-1][0]
            what = f"block {first}" if first == last else f"blocks {first}-{last}"
            calls.append({"comments": [f"{what} of {total}"], "lines": [f"{name}(t, p, v);"]})
            continue
        n = len(step.slots)
        prefix = step.residual.function.name().rsplit("_", 1)[0]
        comments = _block_comments(step.number, total, step.block, "loop", init)
        kernels.append(_kernel_record(step.residual, prefix + "_residual_kernel",
                                      _LOOP_PARAMS + [("double *r", "r")], names, comments))
        kernels.append(_kernel_record(step.jacobian, prefix + "_jacobian_kernel",
                                      _LOOP_PARAMS + [("double *J", "J")], names, []))
        if step.update is not None:
            kernels.append(_kernel_record(step.update, prefix + "_update_kernel", _CHUNK_PARAMS,
                                          names, [f"the other {len(step.block.unknowns) - n} "
                                                  "unknowns from the tearing variables"]))
        where = "initial-equation" if init else "algebraic"
        text = truncate(f"{where} loop {_unknowns_text(step.block, 5)}"
                        f"{_first_location(step.block)}", 1000)
        status = "MDLC_ERROR" if init else "MDLC_DISCARD"
        loops.append({
            "name": prefix, "n": n, "n_squared": n * n,
            "slots": [names.var(s) for s in step.slots],
            "message": text.replace("%", "%%") + " did not converge at t = %.15g: "
                       "max |residual| = %g (%s)",
            "fail_status": status,
            "heap": n > LOOP_STACK_MAX,
        })
        label = f"{'initial ' if init else ''}block {step.number}/{total}"
        how = "by Newton iteration" if step.tearing is None else \
            f"by Newton iteration on {n} tearing variable{'s' if n > 1 else ''} " + \
            "{" + ", ".join(var_name(v) for v in step.tearing.tearing[:5]) + \
            (", ..." if n > 5 else "") + "}"
        lines = [f"status = {prefix}_solve(t, p, v);", "if (status != MDLC_OK) return status;"]
        if step.update is not None:
            lines.append(f"{prefix}_update_kernel(t, p, v);")
        calls.append({"comments": [f"{label}: {_unknowns_text(step.block)} {how}"],
                      "lines": lines})
    return calls


def _var_table(model: CausalModel) -> list[dict[str, str]]:
    rows = []
    for var, fv in model.outputs:
        unit, description = fv.unit, fv.description
        if var.der:  # the row of der(x) carries x's FlatVariable
            unit = "" if not fv.unit else f"{fv.unit}/s" if var.der == 1 else f"{fv.unit}/s{var.der}"
            description = ""
        rows.append({"name": var_name(var), "unit": unit, "description": truncate(description)})
    return rows


def _csv_same_as(model: CausalModel, index: dict[tuple[str, int], int]) -> list[int] | None:
    """mdlc_model.csv_same_as: for each CSV column, an earlier column it copies
    (j) or negates (-j-2) through blocks `x = y` / `x = -y`, followed to the
    first column of the chain; -1 for the others. None when there is none."""
    n = len(model.outputs)
    root: dict[int, tuple[int, bool]] = {}  # column -> (column it equals, negated)
    same = [-1] * n
    for block in model.blocks:
        sol = block.solution
        negated = isinstance(sol, Neg)
        if negated:
            sol = sol.operand  # type: ignore[union-attr]
        if not isinstance(sol, Var) or len(block.unknowns) != 1:
            continue
        dst = index.get((block.unknowns[0].name, block.unknowns[0].der))
        src = index.get((sol.name, sol.der))
        if dst is None or src is None:
            continue  # a parameter, event memory, ...
        first, neg = root.get(src, (src, False))
        neg ^= negated
        root[dst] = (first, neg)
        for j, j_neg in ((first, neg), (src, negated)):
            if j < dst:
                same[dst] = -j - 2 if j_neg else j
                break
    return same if any(j != -1 for j in same) else None


def _var_rows(rows: list[dict[str, str]], quote: Callable[[str], str]) -> str:
    return "".join(f"    {{{quote(r['name'])}, {quote(r['unit'])}, {quote(r['description'])}}},\n"
                   for r in rows)


def _param_rows(rows: list[dict[str, Any]], quote: Callable[[str], str]) -> str:
    return "".join(f"    {{{quote(r['name'])}, {quote(r['unit'])}, {quote(r['description'])}, "
                   f"{r['default']}, {r['kind']}, {quote(r['binding'])}}},\n" for r in rows)


# From this many table rows (variables + parameters) on, model.c also carries
# the tables packed into two string literals, for the split build (build.py,
# MDLC_PART 2): gcc parses one long literal about 7x faster than as many struct
# initializers (2.4 s -> 0.35 s for the 68 000 variables of N = 4000).
PACKED_TABLES_MIN = 2000
_PARAM_KIND_NUMBER = {"MDLC_PARAM_FREE": 0, "MDLC_PARAM_COMPUTED": 1,
                      "MDLC_PARAM_STRUCTURAL": 2, "MDLC_PARAM_CONSTANT": 3}


def _packed(fields_of_rows, quote: Callable[[str], str]) -> str:
    """Rows of text fields as C literal lines, every field ended by a NUL (written
    \\000 in its own literal: an octal escape never takes the next field's digits);
    an empty literal for no rows."""
    return "".join("    " + "".join(quote(f) + '"\\000"' for f in fields) + "\n"
                   for fields in fields_of_rows) or '    ""\n'


def _packed_vars(rows: list[dict[str, str]], quote: Callable[[str], str]) -> str:
    return _packed(((r["name"], r["unit"], r["description"]) for r in rows), quote)


def _packed_params(rows: list[dict[str, Any]], quote: Callable[[str], str]) -> str:
    return _packed(((r["name"], r["unit"], r["description"], r["default"],
                     str(_PARAM_KIND_NUMBER[r["kind"]]), r["binding"]) for r in rows), quote)


def _repeated_text_quoter() -> Callable[[str], str]:
    """c_string, remembering its results: units and descriptions repeat across a
    component array, and both forms of a packed table quote the same names."""
    done: dict[str, str] = {}

    def quote(text: str) -> str:
        q = done.get(text)
        if q is None:
            q = done[text] = c_string(text)
        return q
    return quote


def _param_table(model: CausalModel, kinds: list[str]) -> list[dict[str, str]]:
    rows = []
    for fv, kind in zip(model.parameters, kinds):
        binding = ""
        if kind == "computed" and fv.binding is not None:
            binding = truncate(_safe_text(fv.binding, 2000))
        value = float(fv.value) if fv.value is not None else 0.0
        rows.append({"name": fv.name, "unit": fv.unit, "description": truncate(fv.description),
                     "default": c_double(value), "value": value, "kind": _PARAM_KIND[kind],
                     "binding": binding})
    return rows


# at most this many runs of consecutive slots are copied run by run (memcpy);
# a more scattered mapping goes through its index table
MAX_COPY_RUNS = 8


def _slot_runs(slots: list[int]) -> list[tuple[int, int, int]]:
    """(first state, first slot, length) of each run of states whose v slots
    are consecutive, in state order."""
    runs: list[list[int]] = []
    for k, slot in enumerate(slots):
        if runs and slot == runs[-1][1] + runs[-1][2]:
            runs[-1][2] += 1
        else:
            runs.append([k, slot, 1])
    return [(k, slot, n) for k, slot, n in runs]


def _copy_lines(slots: list[int], table: str, into_v: bool) -> list[str]:
    """C statements between x-like (indexed by state) and v (through `table`):
    x into v when into_v (`x`), else v into `dx`. Where the slots form a few
    runs, one memcpy per run: the states' values and derivatives usually lie
    in one or two blocks of v, and an indexed loop costs a load and a
    dependent address per value on every model evaluation."""
    runs = _slot_runs(slots)
    if not slots or len(runs) > MAX_COPY_RUNS:
        body = f"v[{table}[k]] = x[k];" if into_v else f"dx[k] = v[{table}[k]];"
        return ["for (int k = 0; k < N_STATES; k++) {", f"    {body}", "}"]
    if into_v:
        return [f"memcpy(v + {slot}, x + {k}, {n} * sizeof(double));" for k, slot, n in runs]
    return [f"memcpy(dx + {k}, v + {slot}, {n} * sizeof(double));" for k, slot, n in runs]


def _reciprocal_lines(reciprocals: list[cb.Reciprocal]) -> list[str]:
    """initialize's C that sets the reciprocals (casadi_backend.hoist_reciprocals),
    after the parameter-only blocks: one table loop per source array."""
    lines: list[str] = []
    for array, what in (("p", "parameters"), ("v", "parameter-only variables")):
        rows = [r for r in reciprocals if r.array == array]
        if not rows:
            continue
        lines += ["{", f"    /* the reciprocals of the {what} the derivatives divide by */",
                  f"    static const int to[{len(rows)}] = {{",
                  *("        " + row for row in _number_rows([r.slot for r in rows])), "    };",
                  f"    static const int from[{len(rows)}] = {{",
                  *("        " + row for row in _number_rows([r.source for r in rows])), "    };",
                  "    int r;", f"    for (r = 0; r < {len(rows)}; r++) {{",
                  f"        v[to[r]] = 1.0 / {array}[from[r]];", "    }", "}"]
    return lines


def _number_rows(values: list, fmt=str, per_row: int = 16) -> list[str]:
    """Numbers as C initializer rows ("1, 2, 3,")."""
    return [", ".join(fmt(x) for x in values[k:k + per_row]) + ","
            for k in range(0, len(values), per_row)]


def _nominal(fv, der: int) -> float:
    """The state's `nominal` (absolute tolerance scale); 1 when none or not usable."""
    nom = fv.nominal if der == 0 else None
    return abs(float(nom)) if nom is not None and nom == nom and 0 < abs(nom) < float("inf") \
        else 1.0


# model.c names its guid before the guid is known: it is the hash of the text
# around it (`with_guid`), which holds the whole model (names, parameters,
# equations as kernels, events) and mdlc's way of compiling it
GUID_PLACEHOLDER = "{mdlc-guid-of-this-model}"


def with_guid(text: str) -> tuple[str, str]:
    """(text with its guid filled in, the guid): a stable hash of the text,
    formatted like a GUID."""
    d = hashlib.sha256(text.encode("utf-8")).hexdigest()
    guid = f"{{{d[:8]}-{d[8:12]}-{d[12:16]}-{d[16:20]}-{d[20:32]}}}"
    return text.replace(GUID_PLACEHOLDER, guid), guid


def context(model: CausalModel) -> dict[str, Any]:
    """Everything model.c.j2 needs, prepared."""
    the_plan = cb.plan(model)
    kinds = cb.param_kinds(model)
    memory_names = Identifiers("M_")
    hidden_names = Identifiers("H_")
    functions_c = cfunctions.emit(model.functions) if model.functions else None
    c_names = functions_c.c_names if functions_c is not None else {}
    n_outputs = len(model.outputs)
    memory_ids = [memory_names.c_identifier(m.lstrip("$")) for m in model.memory]
    hidden_ids = [hidden_names.c_identifier(var_name(v)) for v, _ in model.hidden]
    # the reciprocals the derivatives multiply by follow the hidden slots; like the
    # outputs, one gets an enumerator only where the code names it (not in loops)
    n_fixed = len(model.memory) + len(model.hidden)
    names = _Names([var_name(v) for v, _ in model.outputs] + [""] * n_fixed +
                   [var_name(r.var) for r in the_plan.reciprocals],
                   dict(enumerate(memory_ids + hidden_ids, n_outputs)),
                   [fv.name for fv in model.parameters])
    index = {(v.name, v.der): k for k, (v, _) in enumerate(model.outputs)}
    state_slots = [index[(s.name, s.der)] for s in model.states]
    der_slots = [index[(s.name, s.der + 1)] for s in model.states]

    kernels: list[dict[str, Any]] = []
    loops: list[dict[str, Any]] = []
    bind_calls: list[str] = []
    for step in the_plan.bind:
        name = step.kernel.function.name()  # type: ignore[union-attr]
        if isinstance(step, cb.RepeatedStep):
            record = _repeated_record(step, len(the_plan.computed_params), False, names,
                                      _BIND_PARAMS)
            record["comments"] = [f"{len(step.rows)} computed parameters of one shape, one per "
                                  f"row of {name}_ix (the parameter, the parameters read)"]
            kernels.append(record)
        else:
            kernels.append(_kernel_record(step.kernel, name, _BIND_PARAMS, names,  # type: ignore[union-attr]
                                          ["computed parameters, in binding order"]))
        bind_calls.append(f"{name}(p);")
    start_calls = [line for call in _steps(the_plan.start, len(the_plan.start), False, names,
                                           kernels, loops)
                   for line in call["lines"]]
    init_calls = _steps(the_plan.init_steps, len(model.initial_blocks), True, names, kernels, loops,
                        c_names)
    ode_calls = _steps(the_plan.ode_steps, len(model.blocks), False, names, kernels, loops,
                       c_names)
    param_calls = [line for call in _steps(the_plan.param_steps, len(model.blocks), False, names,
                                           kernels, loops, c_names)
                   for line in call["lines"]] + _reciprocal_lines(the_plan.reciprocals)
    # one call per step: the derivative steps come first (casadi_backend.plan)
    n_der = the_plan.n_derivative_steps
    if n_der is None:
        n_der = len(ode_calls)
    if the_plan.jacobian is not None:
        kernels.append(_kernel_record(the_plan.jacobian, "jacobian_kernel", _JAC_PARAMS, names,
                                      ["d(dx)/dx: the nonzeros, in the order of jac_rowind"]))
    tangent_calls = None
    if the_plan.tangents is not None:
        tangent_calls = _tangent_calls(the_plan.tangents, len(model.blocks), names, kernels)
    pattern = the_plan.jac_pattern
    has_jacobian = (the_plan.jacobian is not None or tangent_calls is not None) \
        and pattern is not None
    events = _events(model, names, index, kernels)
    n_states = len(model.states)
    dense_jacobian = has_jacobian and n_states <= cb.JACOBIAN_MAX_STATES

    exp = model.experiment
    interval = exp.interval if exp.interval is not None else (exp.stop_time - exp.start_time) / 500
    n_loops = sum(isinstance(s, cb.LoopStep) for s in the_plan.ode_steps)
    vars_ = _var_table(model)
    params = _param_table(model, kinds)
    summary = [
        f"model {model.name}",
        f"sources: {', '.join(base_name(f) for f in model.source_files) or '-'}",
        f"{len(model.states)} states, {len(model.outputs)} variables, "
        f"{len(model.parameters)} parameters",
        f"{len(model.blocks)} blocks ({n_loops} solved by Newton iteration), "
        f"{len(model.initial_blocks)} initial blocks",
        "state Jacobian: " + (
            f"analytic, {len(pattern[1])} nonzeros" + (
                f" (forward mode, {len(the_plan.colors or [])} sweeps)" if tangent_calls is not None
                else "") if has_jacobian and pattern
            else f"none ({the_plan.jacobian_note})" + (
                f"; sparsity pattern: {len(pattern[1])} nonzeros" if pattern else "")),
    ]
    if events is not None:
        summary.append(f"events: {events['n_relations']} zero crossings, {events['n_samples']} "
                       f"samples, {events['n_branches']} when-branches, "
                       f"{events['n_assertions']} assertions; {len(model.memory)} memory slots")
    return {
        "summary": summary,
        "model_name": model.name,
        "guid": GUID_PLACEHOLDER,  # filled in by with_guid after rendering
        "n_states": len(model.states),
        "n_vars": len(model.outputs),
        "n_params": len(model.parameters),
        "var_enum": [{"ident": names.vars[k], "index": k} for k in sorted(names.vars)],
        # opaque function calls (codegen/cfunctions.py): C text, result slots after the memory
        "functions_c": functions_c.text if functions_c is not None else "",
        "build_info": functions_c.build_info if functions_c is not None else {},
        "hidden_enum": [{"ident": i, "index": n_slot, "name": var_name(v)}
                        for n_slot, (i, (v, _)) in enumerate(zip(hidden_ids, model.hidden),
                                                             n_outputs + len(model.memory))],
        "work_end": n_outputs + n_fixed + len(the_plan.reciprocals)
        if the_plan.reciprocals else None,
        "memory_enum": [{"ident": i, "index": n_outputs + k, "name": m}
                        for k, (i, m) in enumerate(zip(memory_ids, model.memory))],
        "events": events,
        "param_enum": [{"ident": names.params[k], "index": k} for k in sorted(names.params)],
        # C forbids empty arrays: a placeholder row keeps the tables valid
        # the tables' rows, model text through c_string (tens of thousands of rows: joined
        # here, not looped over in the template); C forbids empty arrays: a placeholder row
        "var_rows": _var_rows(vars_ or [{"name": "", "unit": "", "description": ""}],
                              var_quote := _repeated_text_quoter()),
        "param_rows": _param_rows(params or [{"name": "", "unit": "", "description": "",
                                              "default": "0.0", "kind": "MDLC_PARAM_CONSTANT",
                                              "binding": ""}],
                                  param_quote := _repeated_text_quoter()),
        "packed_tables": (packed := len(vars_) + len(params) >= PACKED_TABLES_MIN),
        "var_packed": _packed_vars(vars_, var_quote) if packed else "",
        "param_packed": _packed_params(params, param_quote) if packed else "",
        "csv_same_as": _number_rows(same) if (same := _csv_same_as(model, index)) else None,
        "state_var_index": _number_rows(state_slots) or ["0,"],
        "states_into_v": _copy_lines(state_slots, "state_var_index", True),
        "ders_from_v": _copy_lines(der_slots, "der_var_index", False),
        "der_var_index": _number_rows(der_slots) or ["0,"],
        "start_time": c_double(exp.start_time),
        "stop_time": c_double(exp.stop_time),
        "interval": c_double(interval),
        "tolerance": c_double(exp.tolerance),
        "kernels": kernels,
        "has_loops": bool(loops),
        "stack_loops": [lp for lp in loops if not lp["heap"]],
        "heap_loops": [lp for lp in loops if lp["heap"]],
        "loop_tolerance": c_double(LOOP_TOLERANCE),
        "loop_max_iterations": LOOP_MAX_ITERATIONS,
        "bind_calls": bind_calls,
        "start_calls": start_calls,
        "param_calls": param_calls,
        "init_calls": init_calls,
        "derivative_calls": ode_calls[:n_der],
        "output_calls": ode_calls[n_der:],
        "has_jacobian": dense_jacobian,
        "has_sparse_jacobian": has_jacobian,
        "tangent_calls": tangent_calls,
        "jac_colors": [_number_rows(c) for c in the_plan.colors or []],
        "jac_color_sizes": [len(c) for c in the_plan.colors or []],
        "jac_nnz": len(pattern[1]) if pattern else 0,
        "jac_colptr": _number_rows(pattern[0]) if pattern else [],
        "jac_rowind": _number_rows(pattern[1]) if pattern else [],
        "state_nominal": _number_rows([_nominal(fv, s.der) for s in model.states
                                       for v, fv in [model.outputs[index[(s.name, s.der)]]]],
                                      c_double) or ["1.0"],
        "info": _info(model, vars_, params, state_slots, der_slots, the_plan, events),
    }


def _info(model: CausalModel, vars_: list[dict[str, str]], params: list[dict[str, Any]],
          state_slots: list[int], der_slots: list[int], the_plan: cb.Plan,
          events: dict[str, Any] | None = None) -> dict[str, Any]:
    """model_info.json: the tables of model.c for tools (names keep their dots)."""
    analytic = (the_plan.jacobian is not None or the_plan.tangents is not None) \
        and the_plan.jac_pattern is not None
    def number(x: float) -> float | None:
        return x if x == x and abs(x) != float("inf") else None

    return {
        "name": model.name,
        "n_states": len(model.states),
        "vars": [{"index": k, "name": r["name"], "unit": r["unit"],
                  "description": r["description"]} for k, r in enumerate(vars_)],
        "params": [{"index": k, "name": r["name"], "unit": r["unit"],
                    "description": r["description"], "default": number(r["value"]),
                    "kind": r["kind"], "binding": r["binding"]} for k, r in enumerate(params)],
        "states": [{"name": var_name(s.var), "var_index": vs, "der_var_index": vd}
                   for s, vs, vd in zip(model.states, state_slots, der_slots)],
        "jacobian": analytic and len(model.states) <= cb.JACOBIAN_MAX_STATES,
        "jacobian_sparse": analytic,
        "jacobian_nonzeros": len(the_plan.jac_pattern[1]) if the_plan.jac_pattern else None,
        # event memory follows the variables in v (n_work = n_vars + len(memory))
        "n_work": len(model.outputs) + len(model.memory),
        "memory": list(model.memory),
        "zero_crossings": list(events["zero_crossing_texts"]) if events else [],
    }


def info_json(ctx: dict[str, Any]) -> str:
    info = dict(ctx["info"])
    info["guid"] = ctx["guid"]  # the filled-in guid (codegen.generate)
    # compact: with indent= json falls back to its pure-Python encoder, which
    # took seconds on large models
    return json.dumps(info, ensure_ascii=False) + "\n"


def _events(model: CausalModel, names: _Names, index: dict[tuple[str, int], int],
            kernels: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The event functions' records (None: a model without events): the
    kernels go to `kernels`, the tables and per-branch actions are returned."""
    ev = cb.event_plan(model)
    info = model.events
    if ev is None or not isinstance(info, EventInfo):
        return None
    n_vars = len(model.outputs)
    slot = {name: n_vars + k for k, name in enumerate(model.memory)}

    def mem(name: str) -> str:
        return names.var(slot[name])

    def add(kernel: cb.Kernel | None, name: str, out: str, comment: str,
            params: list[tuple[str, str]] = _EVENT_PARAMS) -> str | None:
        if kernel is None:
            return None
        kernels.append(_kernel_record(kernel, name, params + [(f"double *{out}", out)],
                                      names, [comment]))
        return name
    add(ev.relations, "relations_kernel", "rel", "the live value (0/1) of every relation")
    add(ev.crossings, "zero_crossings_kernel", "g", "zero-crossing functions: left - right")
    add(ev.conditions, "when_conditions_kernel", "c",
        "is each when-branch active in this pass of the event iteration")
    add(ev.elements, "when_elements_kernel", "ce",
        "the value of every when-condition element (its memory for the next pass)")
    add(ev.assertions, "assertions_kernel", "ok", "the condition of every assert()")
    add(ev.samples, "samples_kernel", "s", "start and interval of every sample()",
        _EVENT_PARAMS[:2])  # parameters only: no v
    add(ev.instants, "instants_kernel", "ti", "the instant of every relation on time",
        _EVENT_PARAMS[:2])
    state_index = {s.name: k for k, s in enumerate(model.states) if s.der == 0}

    clauses = []
    branch_no = 0
    uses_terminal = False
    max_values = 1
    for clause in info.whens:
        branches = []
        for branch in clause.branches:
            k = branch_no
            branch_no += 1
            kernel = add(ev.actions[k], f"when{k}_actions_kernel", "a",
                         f"the values of when-branch {k}'s actions")
            actions = []
            value = 0
            for action in branch.actions:
                where = _span_text(action.span or branch.span or clause.span)
                rec: dict[str, Any] = {"kind": action.kind, "where": where}
                if action.value is not None:
                    rec["value"] = f"a[{value}]"
                    value += 1
                if action.kind == "assign":
                    rec["target"] = f"v[{names.var(index[(action.target, 0)])}]"
                elif action.kind == "reinit":
                    rec["target"] = f"x[{state_index[action.target]}]"
                elif action.kind == "assert":
                    rec["status"] = "MDLC_WARNING" if action.level == "warning" else "MDLC_ERROR"
                rec["message"] = truncate(action.message, 500)
                actions.append(rec)
            max_values = max(max_values, value)
            names_read = {v.name for v in variables(branch.condition)}
            uses_terminal = uses_terminal or TERMINAL_MEMORY in names_read
            texts = [_safe_text(_original_condition(e, info)) for e in branch.elements]
            branches.append({
                "index": k, "kernel": kernel, "actions": actions,
                "text": truncate(texts[0] if len(texts) == 1 else
                                 "{" + ", ".join(texts) + "}", 200),
            })
        clauses.append({"branches": branches})
    discrete = [n for n in info.pre_variables if (n, 0) in index
                and model.outputs[index[(n, 0)]][1].variability == "discrete"]
    pres = [{"memory": mem(pre_memory(n)), "var": names.var(index[(n, 0)])}
            for n in info.pre_variables if (n, 0) in index]
    on_time = {k for k, _ in ev.time_relations}  # met as time events: not watched
    return {
        "n_relations": len(info.relations),
        "n_samples": len(info.samples),
        # relations `time op c`: time events at c, with the value just after c
        "time_relations": [{"index": j, "relation": k, "after": c_double(after)}
                           for j, (k, after) in enumerate(ev.time_relations)],
        "has_time_events": bool(info.samples or ev.time_relations),
        "on_time": [int(k in on_time) for k in range(len(info.relations))],
        "n_branches": branch_no,
        "n_assertions": len(info.assertions),
        "max_values": max_values,
        "has_values": any(b["kernel"] for c in clauses for b in c["branches"]),
        "relation_slots": [mem(f"$rel[{k}]") for k in range(len(info.relations))],
        "sample_slots": [mem(f"$sample[{k}]") for k in range(len(info.samples))],
        "sample_at_slots": [mem(sample_instant_memory(k)) for k in range(len(info.samples))],
        "n_elements": len(info.when_elements),
        "when_slots": [mem(when_memory(k)) for k in range(len(info.when_elements))],
        "initial_slot": mem(INITIAL_MEMORY),
        "terminal_slot": mem(TERMINAL_MEMORY),
        # the terminal event does something only for a when-clause on terminal()
        "uses_terminal": uses_terminal,
        "pres": pres,
        "initial_pres": [p for p in pres if p["var"] in
                         {names.var(index[(n, 0)]) for n in model.initial_pre}],
        "discrete": [{"var": names.var(index[(n, 0)]),
                      "pre": mem(pre_memory(n)), "name": n} for n in discrete],
        "zero_crossing_texts": [truncate(f"{r.text} at {_span_text(r.span)}", 300)
                                for r in info.relations],
        "clauses": clauses,
        "assertions": [{"index": k, "message": truncate(a.message, 500),
                        "where": _span_text(a.span),
                        "status": "MDLC_WARNING" if a.level == "warning" else "MDLC_ERROR"}
                       for k, a in enumerate(info.assertions)],
        "max_iterations": EVENT_MAX_ITERATIONS,
        "init_rounds": INIT_RELATION_ROUNDS,
    }


def _original_condition(e: Expr, info: EventInfo) -> Expr:
    """A when-condition with relation memory shown as the relation (for comments)."""
    def back(v: Var) -> Expr | None:
        if v.name.startswith("$rel[") and is_memory(v.name):
            r = info.relations[int(v.name[5:-1])]
            return Compare(r.op, r.left, r.right)
        return None
    return substitute(e, back)


def _span_text(span) -> str:
    if span is None or span.line <= 0:
        return "<model>"
    return f"{base_name(span.file)}:{span.line}:{span.col}"
