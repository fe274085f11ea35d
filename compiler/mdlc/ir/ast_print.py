"""Print an AST back to .mdl text.

`format_stored_definition(sd)` writes a whole file; `format_expr`,
`format_equation` and `format_modification` are there for diagnostics and
debugging. The output is deterministic (two-space indentation, one
declaration per line) and parses back to the same AST, spans aside:
`parse(format_stored_definition(parse(x))) == parse(x)`.

Parentheses are written only where the grammar needs them; precedence levels
(lowest first) follow Modelica: if-expression, range, or, and, not,
relational, additive (and a leading sign), multiplicative, power, primary.
A sign applies to a whole term (`-a*b` is `-(a*b)`) and may only start an
arithmetic expression, so `a + (-b)` and `a * (-b)` keep their parentheses.
"""
from __future__ import annotations

from . import ast

__all__ = ["format_stored_definition", "format_class", "format_expr", "format_equation",
           "format_statement", "format_modification", "format_name"]

_INDENT = "  "

# precedence levels
_IF, _RANGE, _OR, _AND, _NOT, _REL, _ADD, _MUL, _POW, _PRIMARY = range(10)

_BINARY_LEVEL = {
    "or": _OR, "and": _AND,
    "<": _REL, "<=": _REL, ">": _REL, ">=": _REL, "==": _REL, "<>": _REL,
    "+": _ADD, "-": _ADD, ".+": _ADD, ".-": _ADD,
    "*": _MUL, "/": _MUL, ".*": _MUL, "./": _MUL,
    "^": _POW, ".^": _POW,
}
# minimum level of (left, right) operands, from the grammar's productions
_OPERAND_LEVELS = {
    _OR: (_OR, _AND),         # logical_expression "or" logical_term
    _AND: (_AND, _NOT),       # logical_term "and" logical_factor
    _REL: (_ADD, _ADD),       # arithmetic_expression rel_op arithmetic_expression
    _ADD: (_ADD, _MUL),       # arithmetic_expression add_op term
    _MUL: (_MUL, _POW),       # term mul_op factor
    _POW: (_PRIMARY, _PRIMARY),  # primary ^ primary
}

_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", "\r": "\\r", "\a": "\\a",
            "\b": "\\b", "\f": "\\f", "\v": "\\v"}


# ---------------------------------------------------------------- expressions


def _level(e: ast.Expr) -> int:
    if isinstance(e, ast.Binary):
        return _BINARY_LEVEL[e.op]
    if isinstance(e, ast.Unary):
        return _NOT if e.op == "not" else _ADD
    if isinstance(e, ast.IfExpr):
        return _IF
    if isinstance(e, ast.Range):
        return _RANGE
    if isinstance(e, ast.Number) and e.value < 0:
        return _ADD
    return _PRIMARY


def format_string(s: str) -> str:
    return '"' + "".join(_ESCAPES.get(ch, ch) for ch in s) + '"'


def format_name(n: ast.NameRef) -> str:
    out = []
    for p in n.parts:
        if p.subscripts:
            out.append(f"{p.ident}[{', '.join(format_expr(s) for s in p.subscripts)}]")
        else:
            out.append(p.ident)
    return ("." if n.is_global else "") + ".".join(out)


def _number(n: ast.Number) -> str:
    if n.is_integer and isinstance(n.value, int):
        return str(n.value)
    text = repr(float(n.value))
    if text in ("inf", "-inf"):  # the literal was too big for a float
        return text.replace("inf", "1e999")
    return text


def format_expr(e: ast.Expr, min_level: int = _IF) -> str:
    """The text of `e`, parenthesized when it binds looser than `min_level`."""
    text = _expr(e)
    return f"({text})" if _level(e) < min_level else text


def _expr(e: ast.Expr) -> str:
    if isinstance(e, ast.NameRef):
        return format_name(e)
    if isinstance(e, ast.Number):
        return _number(e)
    if isinstance(e, ast.Binary):
        level = _BINARY_LEVEL[e.op]
        left_min, right_min = _OPERAND_LEVELS[level]
        # walk a left-associative chain `a - b + c ...` without recursing on its spine
        chain = []
        node: ast.Expr = e
        while isinstance(node, ast.Binary) and _BINARY_LEVEL[node.op] == level:
            chain.append(node)
            node = node.left
            if level in (_REL, _POW):  # these do not associate: one step only
                break
        parts = [format_expr(node, left_min)]
        for b in reversed(chain):
            parts.append(f"{b.op} {format_expr(b.right, right_min)}")
        return " ".join(parts)
    if isinstance(e, ast.Unary):
        if e.op == "not":
            return f"not {format_expr(e.operand, _REL)}"
        return f"{e.op}{format_expr(e.operand, _MUL)}"
    if isinstance(e, ast.Call):
        return format_name(e.func) + _call_args(e)
    if isinstance(e, ast.StringLit):
        return format_string(e.value)
    if isinstance(e, ast.BoolLit):
        return "true" if e.value else "false"
    if isinstance(e, ast.Colon):
        return ":"
    if isinstance(e, ast.EndMarker):
        return "end"
    if isinstance(e, ast.ArrayLit):
        return "{" + ", ".join(format_expr(x) for x in e.elements) + "}"
    if isinstance(e, ast.ArrayComp):
        return "{" + f"{format_expr(e.element)} for {_indices(e.iterators)}" + "}"
    if isinstance(e, ast.MatrixLit):
        return "[" + "; ".join(", ".join(format_expr(x) for x in row) for row in e.rows) + "]"
    if isinstance(e, ast.Range):
        parts = [e.start] + ([e.step] if e.step is not None else []) + [e.stop]
        return ":".join(format_expr(p, _OR) for p in parts)
    if isinstance(e, ast.IfExpr):
        out = []
        for i, (cond, value) in enumerate(e.branches):
            out.append(f"{'if' if i == 0 else 'elseif'} {format_expr(cond)} then "
                       f"{format_expr(value)}")
        out.append(f"else {format_expr(e.else_value)}")
        return " ".join(out)
    if isinstance(e, ast.FunctionPartial):
        args = ", ".join(f"{name} = {format_expr(value)}" for name, value in e.named_args)
        return f"function {format_name(e.func)}({args})"
    raise TypeError(f"not an expression: {e!r}")


def _call_args(c: ast.Call) -> str:
    args = [format_expr(a) for a in c.args]
    args += [f"{name} = {format_expr(value)}" for name, value in c.named_args]
    return "(" + ", ".join(args) + ")"


def _indices(indices: tuple[ast.ForIndex, ...]) -> str:
    return ", ".join(i.name if i.range is None else f"{i.name} in {format_expr(i.range)}"
                     for i in indices)


def _dims(dims: tuple[ast.Expr, ...]) -> str:
    return "[" + ", ".join(format_expr(d) for d in dims) + "]" if dims else ""


# ---------------------------------------------------------------- modifications


def format_modification(m: ast.Modification) -> str:
    """`(a = 1, b(c = 2)) = binding`, `(args)` or ` = binding` (with a leading space)."""
    text = ""
    if m.arguments or m.binding is None:
        text = "(" + ", ".join(_mod_arg(a) for a in m.arguments) + ")"
    if m.binding is not None:
        text += f" = {format_expr(m.binding)}"
    return text


def _mod_arg(a: ast.ModArg) -> str:
    prefix = ("each " if a.each else "") + ("final " if a.final else "")
    if isinstance(a.redeclare, ast.ClassDef):  # (its header writes 'replaceable')
        return "redeclare " + prefix + _class(a.redeclare, 0)[0].rstrip(";")
    if isinstance(a.redeclare, ast.Component):
        c = a.redeclare
        words = (["replaceable"] if c.replaceable else []) + \
            [w for w in (c.variability, c.causality) if w] + [format_name(c.type_name)]
        text = f"redeclare {prefix}{' '.join(words)} {c.name}{_dims(c.dims)}"
        if c.modification is not None:
            text += format_modification(c.modification)
        return text + _description(c.description) + _constraint(c.constrainedby)
    text = prefix + ".".join(a.name)
    if a.modification is not None:
        text += format_modification(a.modification)
    return text


def _annotation(a: ast.Annotation | None) -> str:
    return "" if a is None else " annotation" + format_modification(a.modification)


def _description(s: str) -> str:
    return f" {format_string(s)}" if s else ""


# ---------------------------------------------------------------- equations


def format_equation(eq: ast.Equation, indent: int = 0) -> str:
    """One equation (with its ';'), nested bodies indented."""
    return "\n".join(_equation(eq, indent))


def _equation(eq: ast.Equation, indent: int) -> list[str]:
    ind = _INDENT * indent
    if isinstance(eq, ast.SimpleEquation):
        return [f"{ind}{format_expr(eq.lhs, _RANGE)} = {format_expr(eq.rhs)};"]
    if isinstance(eq, ast.ConnectEquation):
        return [f"{ind}connect({format_name(eq.a)}, {format_name(eq.b)});"]
    if isinstance(eq, ast.CallEquation):
        return [f"{ind}{format_name(eq.call.func)}{_call_args(eq.call)};"]
    if isinstance(eq, ast.TupleEquation):
        targets = ", ".join("" if t is None else format_expr(t) for t in eq.targets)
        return [f"{ind}({targets}) = {format_expr(eq.call)};"]
    if isinstance(eq, ast.ForEquation):
        return ([f"{ind}for {_indices(eq.indices)} loop"] + _equations(eq.body, indent + 1)
                + [f"{ind}end for;"])
    if isinstance(eq, ast.IfEquation):
        out = []
        for i, (cond, body) in enumerate(eq.branches):
            out.append(f"{ind}{'if' if i == 0 else 'elseif'} {format_expr(cond)} then")
            out += _equations(body, indent + 1)
        if eq.else_body:
            out.append(f"{ind}else")
            out += _equations(eq.else_body, indent + 1)
        return out + [f"{ind}end if;"]
    if isinstance(eq, ast.WhenEquation):
        out = []
        for i, (cond, body) in enumerate(eq.branches):
            out.append(f"{ind}{'when' if i == 0 else 'elsewhen'} {format_expr(cond)} then")
            out += _equations(body, indent + 1)
        return out + [f"{ind}end when;"]
    raise TypeError(f"not an equation: {eq!r}")


def _equations(eqs, indent: int) -> list[str]:
    out: list[str] = []
    for eq in eqs:
        out += _equation(eq, indent)
    return out


# ---------------------------------------------------------------- statements


def format_statement(st: ast.Statement, indent: int = 0) -> str:
    """One statement (with its ';'), nested bodies indented."""
    return "\n".join(_statement(st, indent))


def _statement(st: ast.Statement, indent: int) -> list[str]:
    ind = _INDENT * indent
    if isinstance(st, ast.AssignStatement):
        return [f"{ind}{format_name(st.target)} := {format_expr(st.value)};"]
    if isinstance(st, ast.TupleAssignStatement):
        slots = ", ".join("" if t is None else format_name(t) for t in st.targets)
        return [f"{ind}({slots}) := {format_name(st.call.func)}{_call_args(st.call)};"]
    if isinstance(st, ast.CallStatement):
        return [f"{ind}{format_name(st.call.func)}{_call_args(st.call)};"]
    if isinstance(st, ast.BreakStatement):
        return [f"{ind}break;"]
    if isinstance(st, ast.ReturnStatement):
        return [f"{ind}return;"]
    if isinstance(st, ast.IfStatement):
        out = []
        for i, (cond, body) in enumerate(st.branches):
            out.append(f"{ind}{'if' if i == 0 else 'elseif'} {format_expr(cond)} then")
            out += _statements(body, indent + 1)
        if st.else_body:
            out.append(f"{ind}else")
            out += _statements(st.else_body, indent + 1)
        return out + [f"{ind}end if;"]
    if isinstance(st, ast.ForStatement):
        return ([f"{ind}for {_indices(st.indices)} loop"] + _statements(st.body, indent + 1)
                + [f"{ind}end for;"])
    if isinstance(st, ast.WhileStatement):
        return ([f"{ind}while {format_expr(st.condition)} loop"]
                + _statements(st.body, indent + 1) + [f"{ind}end while;"])
    if isinstance(st, ast.WhenStatement):
        out = []
        for i, (cond, body) in enumerate(st.branches):
            out.append(f"{ind}{'when' if i == 0 else 'elsewhen'} {format_expr(cond)} then")
            out += _statements(body, indent + 1)
        return out + [f"{ind}end when;"]
    raise TypeError(f"not a statement: {st!r}")


def _statements(sts, indent: int) -> list[str]:
    out: list[str] = []
    for st in sts:
        out += _statement(st, indent)
    return out


def _external(x: ast.ExternalClause, indent: int) -> str:
    text = f"{_INDENT * indent}external {format_string(x.language)}"
    if x.function is not None:
        text += " "
        if x.output is not None:
            text += f"{format_name(x.output)} = "
        text += f"{format_name(x.function)}({', '.join(format_expr(a) for a in x.args)})"
    return text + _annotation(x.annotation) + ";"


def _branch(b: ast.Branch, indent: int) -> str:
    def term(t: ast.NameRef | None) -> str:
        return "reference" if t is None else format_name(t)

    return (f"{_INDENT * indent}{format_name(b.across)}, {format_name(b.through)} : "
            f"{term(b.from_terminal)} -> {term(b.to_terminal)};")


# ---------------------------------------------------------------- declarations


def _component(c: ast.Component, indent: int) -> str:
    words = []
    if c.final:
        words.append("final")
    if c.inner_outer:
        words.append(c.inner_outer)
    if c.replaceable:
        words.append("replaceable")
    if c.flow:
        words.append("flow")
    if c.stream:
        words.append("stream")
    if c.variability:
        words.append(c.variability)
    if c.causality:
        words.append(c.causality)
    words.append(format_name(c.type_name))
    text = " ".join(words) + f" {c.name}{_dims(c.dims)}"
    if c.modification is not None:
        text += format_modification(c.modification)
    if c.condition is not None:
        text += f" if {format_expr(c.condition)}"
    text += _constraint(c.constrainedby)
    return f"{_INDENT * indent}{text}{_description(c.description)}{_annotation(c.annotation)};"


def _constraint(k: ast.Constraint | None) -> str:
    if k is None:
        return ""
    mod = format_modification(k.modification) if k.modification is not None else ""
    return f" constrainedby {format_name(k.base)}{mod}"


def _import(i: ast.Import) -> str:
    path = ".".join(i.path)
    if i.alias is not None:
        return f"import {i.alias} = {path};"
    return f"import {path}{'.*' if i.wildcard else ''};"


def _extends(e: ast.Extends) -> str:
    mod = format_modification(e.modification) if e.modification is not None else ""
    return f"extends {format_name(e.base)}{mod};"


def _class_header(c: ast.ClassDef) -> str:
    words = []
    if c.replaceable:
        words.append("replaceable")
    if c.encapsulated:
        words.append("encapsulated")
    if c.partial:
        words.append("partial")
    if c.purity:
        words.append(c.purity)
    if c.kind_qualifier:
        words.append(c.kind_qualifier)
    words += [c.kind, ("extends " if c.class_extends else "") + c.name]
    return " ".join(words)


def format_class(c: ast.ClassDef, indent: int = 0) -> str:
    return "\n".join(_class(c, indent))


def _class(c: ast.ClassDef, indent: int) -> list[str]:
    ind = _INDENT * indent
    inner = _INDENT * (indent + 1)
    if c.short is not None and c.short.enumeration is not None:
        en = c.short.enumeration
        literals = ":" if en.unspecified else ", ".join(
            lit.name + _description(lit.description) for lit in en.literals)
        return [f"{ind}{_class_header(c)} = enumeration({literals})"
                f"{_constraint(c.constrainedby)}{_description(c.description)}"
                f"{_annotation(c.annotation)};"]
    if c.short is not None and c.short.derivative_of:
        s = c.short
        return [f"{ind}{_class_header(c)} = der({format_name(s.base)}, "
                f"{', '.join(s.derivative_of)}){_description(c.description)}"
                f"{_annotation(c.annotation)};"]
    if c.short is not None:
        s = c.short
        words = [w for w in (s.variability, s.causality) if w] + [format_name(s.base)]
        text = f"{ind}{_class_header(c)} = {' '.join(words)}{_dims(s.dims)}"
        if s.modification is not None:
            text += format_modification(s.modification)
        text += _constraint(c.constrainedby)
        return [f"{text}{_description(c.description)}{_annotation(c.annotation)};"]
    extends = c.extends
    header = _class_header(c)
    if c.class_extends:  # `model extends Base(mods)`: the first extends is Base's
        if extends[0].modification is not None:
            header += format_modification(extends[0].modification)
        extends = extends[1:]
    out = [f"{ind}{header}{_description(c.description)}"]
    out += [inner + _import(i) for i in c.imports]
    out += [inner + _extends(e) for e in extends]
    for nested in c.classes:
        out += _class(nested, indent + 1)
    protected = False
    for comp in c.components:
        if comp.protected != protected:
            protected = comp.protected
            out.append(f"{ind}{'protected' if protected else 'public'}")
        out.append(_component(comp, indent + 1))
    if c.equations:
        out.append(f"{ind}equation")
        out += _equations(c.equations, indent + 1)
    if c.initial_equations:
        out.append(f"{ind}initial equation")
        out += _equations(c.initial_equations, indent + 1)
    for alg in c.algorithms:
        out.append(f"{ind}algorithm")
        out += _statements(alg.statements, indent + 1)
    for alg in c.initial_algorithms:
        out.append(f"{ind}initial algorithm")
        out += _statements(alg.statements, indent + 1)
    if c.branches:
        out.append(f"{ind}branches")
        out += [_branch(b, indent + 1) for b in c.branches]
    if c.external is not None:
        out.append(_external(c.external, indent))
    if c.annotation is not None:
        out.append(f"{inner}{_annotation(c.annotation).lstrip()};")
    out.append(f"{ind}end {c.name}{_constraint(c.constrainedby)};")
    return out


def format_stored_definition(sd: ast.StoredDefinition) -> str:
    """The whole file as .mdl text, ending in a newline."""
    out = []
    if sd.within is not None:
        out.append(f"within {'.'.join(sd.within)};" if sd.within else "within;")
    for c in sd.classes:
        out += _class(c, 0)
    return "\n".join(out) + "\n"
