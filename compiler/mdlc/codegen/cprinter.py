"""casadi Function -> C99 statements, printed from the function's algorithm.

casadi's own C generator is not used: its output does not build under
-Wall -Wextra -Werror -pedantic, and its calling convention (arg/res/iw/w
arrays) would hide which model variable each value is. Instead we walk the
SX algorithm (`n_instructions`, `instruction_id/input/output/constant`)
and print one C statement per instruction. Where inputs come from and
where outputs go is the caller's choice, given as two callbacks, so a
kernel reads `v[V_R1_i]` and writes `v[V_R1_v]` directly:

    f = Function('f', [x], [sin(x) * 2])            # x: 1 element
    params = [('const double *v', 'v'), ('double *out', 'out')]
    helpers, body = print_kernel(f, 'k', params, input_ref=lambda i, nz: 'v[3]',
                                 output_ref=lambda i, nz: 'out[0]')
    kernel_signature('k', params) + '{' + body + '}' ->
        static void k(const double *v, double *out)
        {
            double w0;
            w0 = v[3];
            w0 = sin(w0);
            w0 = 2.0 * w0;
            out[0] = w0;
        }

Work values are local doubles `w0..w{sz_w-1}`. A function with more than
`segment_size` instructions is split into static helper functions (so no
single C function is big enough to make gcc slow); the kernel calls them in
order, and they hand the work values on through an array `double w[sz_w]`:
each segment loads the values it reads before writing from w[] and stores
the ones it wrote back, so inside a segment every value is a local.

Every operation is table driven (`_UNARY`, `_BINARY`); an operation without
a row raises `UnsupportedOperation` naming it. Constants print exactly
(`repr`, which round-trips), with INFINITY and NAN from math.h.
"""
from __future__ import annotations

import math
import re
from typing import Callable, Sequence

import casadi as ca

# one C function holds at most this many instructions before it is split
SEGMENT_SIZE = 5000

_OP_NAMES = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}

# operations with one work-value operand: C expression templates over {a}
_UNARY: dict[int, str] = {
    ca.OP_ASSIGN: "{a}",
    ca.OP_NEG: "-{a}",
    ca.OP_SQ: "{a} * {a}",
    ca.OP_TWICE: "2.0 * {a}",
    ca.OP_INV: "1.0 / {a}",
    ca.OP_SQRT: "sqrt({a})",
    ca.OP_EXP: "exp({a})",
    ca.OP_LOG: "log({a})",
    ca.OP_SIN: "sin({a})",
    ca.OP_COS: "cos({a})",
    ca.OP_TAN: "tan({a})",
    ca.OP_ASIN: "asin({a})",
    ca.OP_ACOS: "acos({a})",
    ca.OP_ATAN: "atan({a})",
    ca.OP_SINH: "sinh({a})",
    ca.OP_COSH: "cosh({a})",
    ca.OP_TANH: "tanh({a})",
    ca.OP_ASINH: "asinh({a})",
    ca.OP_ACOSH: "acosh({a})",
    ca.OP_ATANH: "atanh({a})",
    ca.OP_EXPM1: "expm1({a})",
    ca.OP_LOG1P: "log1p({a})",
    ca.OP_ERF: "erf({a})",
    ca.OP_FABS: "fabs({a})",
    # casadi's sign: -1, 1, or the argument itself (keeps 0, -0 and NaN)
    ca.OP_SIGN: "{a} < 0.0 ? -1.0 : ({a} > 0.0 ? 1.0 : {a})",
    ca.OP_FLOOR: "floor({a})",
    ca.OP_CEIL: "ceil({a})",
    ca.OP_NOT: "!{a}",
}

# operations with two work-value operands: templates over {a} and {b}
_BINARY: dict[int, str] = {
    ca.OP_ADD: "{a} + {b}",
    ca.OP_SUB: "{a} - {b}",
    ca.OP_MUL: "{a} * {b}",
    ca.OP_DIV: "{a} / {b}",
    ca.OP_POW: "pow({a}, {b})",
    ca.OP_CONSTPOW: "pow({a}, {b})",
    ca.OP_ATAN2: "atan2({a}, {b})",
    ca.OP_FMIN: "fmin({a}, {b})",
    ca.OP_FMAX: "fmax({a}, {b})",
    ca.OP_FMOD: "fmod({a}, {b})",
    ca.OP_REMAINDER: "remainder({a}, {b})",
    ca.OP_COPYSIGN: "copysign({a}, {b})",
    ca.OP_HYPOT: "hypot({a}, {b})",
    ca.OP_LT: "{a} < {b}",
    ca.OP_LE: "{a} <= {b}",
    ca.OP_EQ: "{a} == {b}",
    ca.OP_NE: "{a} != {b}",
    ca.OP_AND: "{a} && {b}",
    ca.OP_OR: "{a} || {b}",
    # not a multiplication: the discarded branch may be inf or NaN
    ca.OP_IF_ELSE_ZERO: "{a} ? {b} : 0.0",
}

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class UnsupportedOperation(NotImplementedError):
    """A casadi operation the printer has no C translation for."""


def op_name(op: int) -> str:
    return _OP_NAMES.get(op, f"operation {op}")


def c_double(value: float) -> str:
    """An exact C double literal (repr round-trips); INFINITY and NAN for the rest."""
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    text = repr(float(value))
    if "e" not in text and "." not in text:
        text += ".0"
    return text


InputRef = Callable[[int, int], str]  # (input index, nonzero) -> C expression
OutputRef = Callable[[int, int], str]  # (output index, nonzero) -> C lvalue


# the templates with positional fields, for a quick str.format(*operands)
_UNARY_POS = {op: t.replace("{a}", "{0}") for op, t in _UNARY.items()}
_BINARY_POS = {op: t.replace("{a}", "{0}").replace("{b}", "{1}") for op, t in _BINARY.items()}


class _Algorithm:
    """f's instructions as C assignments, with what each reads and writes.

    kinds: 'in' (dst = model array element), 'out' (model array element =
    work value), 'op' (dst = expression of work values).
    """

    def __init__(self, f: ca.Function, input_ref: InputRef, output_ref: OutputRef):
        self.kind: list[str] = []
        self.dst: list[int] = []  # work value written (-1 for 'out')
        self.reads: list[tuple[int, ...]] = []  # work values read
        # 'op': right-hand side over {0}, {1} (the work values read); 'in'/'out': the C ref
        self.text: list[str] = []
        # a hot loop (one pass per casadi instruction): locals only
        kind, dst, reads, text = self.kind, self.dst, self.reads, self.text
        ident = f.instruction_id
        ins = f.instruction_input
        outs = f.instruction_output
        binary, unary = _BINARY_POS, _UNARY_POS
        op_input, op_output, op_const = ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST
        for k in range(f.n_instructions()):
            op = ident(k)
            if op == op_input:
                src = ins(k)
                kind.append("in")
                dst.append(outs(k)[0])
                reads.append(())
                text.append(input_ref(src[0], src[1]))
            elif op == op_output:
                out = outs(k)
                kind.append("out")
                dst.append(-1)
                reads.append((ins(k)[0],))
                text.append(output_ref(out[0], out[1]))
            elif op == op_const:
                kind.append("op")
                dst.append(outs(k)[0])
                reads.append(())
                text.append(c_double(f.instruction_constant(k)))
            elif op in binary:
                a, b = ins(k)[:2]
                kind.append("op")
                dst.append(outs(k)[0])
                reads.append((a, b))
                text.append(binary[op])
            elif op in unary:
                kind.append("op")
                dst.append(outs(k)[0])
                reads.append((ins(k)[0],))
                text.append(unary[op])
            else:
                raise UnsupportedOperation(
                    f"cprinter: casadi {op_name(op)} (id {op}) in function {f.name()!r} "
                    "has no C translation")

    def __len__(self) -> int:
        return len(self.kind)


def _print_segment(alg: _Algorithm, start: int, stop: int,
                   shared: bool) -> tuple[list[str], list[str]]:
    """Declarations and statements for instructions [start, stop).

    Loads and stores of model arrays stay where casadi put them (hoisting
    them to the ends made gcc's register allocation slower than the alias
    walks it saved). With `shared` the work values enter from and leave
    through the array `w` (a segment of a long function).
    """
    written: set[int] = set()
    read: set[int] = set()
    live_in: list[int] = []
    body: list[str] = []
    emit = body.append
    kinds, dsts, all_reads, texts = alg.kind, alg.dst, alg.reads, alg.text
    for k in range(start, stop):
        kind, dst, reads, text = kinds[k], dsts[k], all_reads[k], texts[k]
        for w in reads:
            if w not in read and w not in written:
                live_in.append(w)
            read.add(w)
        if kind == "in":
            emit(f"w{dst} = {text};")
        elif kind == "out":
            emit(f"{text} = w{reads[0]};")
        elif reads:
            emit(f"w{dst} = " + text.format(*[f"w{w}" for w in reads]) + ";")
        else:
            emit(f"w{dst} = {text};")
        if dst >= 0:
            written.add(dst)
    decls: list[str] = []
    work = sorted(written | read)
    for chunk in range(0, len(work), 16):
        decls.append("double " + ", ".join(f"w{w}" for w in work[chunk:chunk + 16]) + ";")
    if shared:
        decls += [f"w{w} = w[{w}];" for w in live_in]
        tail = [f"w[{w}] = w{w};" for w in sorted(written)]
    else:
        if live_in:
            raise AssertionError("cprinter: a work value is read before it is written")
        # set but never read (-Wunused-but-set-variable)
        tail = [f"(void)w{w};" for w in sorted(written - read)]
    return decls, body + tail


def print_kernel(f: ca.Function, name: str, params: Sequence[tuple[str, str]],
                 input_ref: InputRef, output_ref: OutputRef, *,
                 segment_size: int = SEGMENT_SIZE, indent: str = "    ") -> tuple[str, str]:
    """f as `static void name(params)`: returns (helper functions, kernel body).

    `params` are (declaration, name) pairs, e.g. ('const double *p', 'p').
    The body is the text between the kernel's braces; the caller prints the
    signature (`kernel_signature`) so it can put comments at the top of the
    body. Helpers (segments of a long function) come before the kernel.
    """
    alg = _Algorithm(f, input_ref, output_ref)
    if len(alg) <= segment_size:
        decls, body = _print_segment(alg, 0, len(alg), False)
        lines = decls + _void_unused(params, decls + body) + body
        return "", "".join(f"{indent}{line}\n" for line in lines)

    # long function: segments pass the work values on through an array
    seg_params = list(params) + [("double *w", "w")]
    call_args = ", ".join(p_name for _, p_name in seg_params)
    helpers: list[str] = []
    body = f"{indent}double w[{max(f.sz_w(), 1)}];\n"
    for seg, start in enumerate(range(0, len(alg), segment_size)):
        decls, stmts = _print_segment(alg, start, min(start + segment_size, len(alg)), True)
        lines = decls + _void_unused(seg_params, decls + stmts) + stmts
        part_name = f"{name}_part{seg}"
        helpers.append(kernel_signature(part_name, seg_params) + "\n{\n"
                       + "".join(f"{indent}{line}\n" for line in lines) + "}\n\n")
        body += f"{indent}{part_name}({call_args});\n"
    return "".join(helpers), body


def kernel_signature(name: str, params: Sequence[tuple[str, str]]) -> str:
    return f"static void {name}({', '.join(decl for decl, _ in params) or 'void'})"


def _void_unused(params: Sequence[tuple[str, str]], lines: list[str]) -> list[str]:
    used = set(_IDENT.findall("\n".join(lines)))
    return [f"(void){p_name};" for _, p_name in params if p_name not in used]
