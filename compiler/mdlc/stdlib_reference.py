"""The stdlib reference (docs/stdlib.md), generated from the stdlib sources.

    python -m mdlc.stdlib_reference [OUT.md]      (make docs)

For every class: its path, description, the MSL class it mirrors (the
class's `annotation(__mdlc_mirrors = "...")`), its ports (connector
components, with the condition of a conditional one), and its parameters
with their defaults as written, units and descriptions. Ports, units and
defaults come from elaborating the class as a model, so inherited elements
and modifiers of extends clauses are included; a class that cannot stand
alone (a connector, a type) is described from its declaration. The test
tests/unit/test_stdlib_reference.py checks that the committed file is current.
"""
from __future__ import annotations

import sys
from pathlib import Path

from .elaborate import elaborate
from .elaborate.elaborator import Elaborator
from .ir import ast
from .ir.ast_print import format_expr
from .ir.source import MdlcError
from .library import ClassNode, Library, mdl_files, stdlib_dir
from .syntax import parse

HEADER = """# Standard library reference

Generated from `stdlib/` by `make docs` (`python -m mdlc.stdlib_reference`); do not edit.
Every class lists the Modelica Standard Library 4.0.0 class it mirrors, where there is one:
the class path differs (mdlc's packages are flat: `Electrical.Resistor` for
`Modelica.Electrical.Analog.Basic.Resistor`), the port and parameter names and defaults
follow the MSL class. Classes without a mirror are mdlc's own (`Drives`, `Hydraulic`).
Ports are connector components; a conditional port exists only when its condition holds.
"""


def stdlib_library() -> Library:
    lib = Library()
    for f in mdl_files(stdlib_dir()):
        text = f.read_text(encoding="utf-8")
        lib.add(parse(text, str(f)), text)
    return lib


def annotation_value(cd: ast.ClassDef, key: str) -> str:
    ann = cd.annotation
    if ann is None:
        return ""
    for arg in ann.modification.arguments:
        m = arg.modification
        if arg.name == (key,) and m is not None and isinstance(m.binding, ast.StringLit):
            return m.binding.value
    return ""


def reference(lib: Library) -> str:
    out = [HEADER]
    packages = sorted((n for n in lib.root.children.values()), key=lambda n: n.name)
    for pkg in packages:
        out.append(f"## {pkg.name}\n")
        if pkg.ast.description:
            out.append(f"{pkg.ast.description}.\n")
        mirror = annotation_value(pkg.ast, "__mdlc_mirrors")
        if mirror:
            out.append(f"Mirrors `{mirror}`.\n")
        constants = [c for c in pkg.ast.components if c.variability == "constant"]
        if constants:
            out.append("\n".join(["| constant | value | description |", "|---|---|---|",
                                   *(f"| `{pkg.name}.{c.name}` | `{format_expr(c.modification.binding)}` "
                                     f"| {c.description} |" for c in constants
                                     if c.modification is not None and c.modification.binding
                                     is not None)]) + "\n")
        classes = sorted(_classes_below(pkg), key=lambda n: n.qualified)
        if pkg.name == "SI":
            out.append(_units_table(lib, classes))
            continue
        for node in classes:
            out.append(_class_section(lib, node))
    return "\n".join(out).rstrip() + "\n"  # sections end in a newline: one blank line between


def _classes_below(pkg: ClassNode) -> list[ClassNode]:
    found, stack = [], list(pkg.children.values())
    while stack:
        node = stack.pop()
        if node.ast.kind == "package":
            stack.extend(node.children.values())
        else:
            found.append(node)
    return found


def _units_table(lib: Library, classes: list[ClassNode]) -> str:
    rows = ["| type | unit |", "|---|---|"]
    for node in classes:
        unit = _short_unit(node.ast)
        rows.append(f"| `{node.qualified}` | {unit or '—'} |")
    return "\n".join(rows) + "\n"


def _short_unit(cd: ast.ClassDef) -> str:
    mod = cd.short.modification if cd.short is not None else None
    for arg in mod.arguments if mod is not None else ():
        if arg.name == ("unit",) and arg.modification is not None and \
                isinstance(arg.modification.binding, ast.StringLit):
            return f"`{arg.modification.binding.value}`"
    return ""


def _class_section(lib: Library, node: ClassNode) -> str:
    cd = node.ast
    kind = ("partial " if cd.partial else "") + cd.kind
    lines = [f"### {node.qualified}", f"*{kind}* — {cd.description or '(no description)'}"]
    mirror = annotation_value(cd, "__mdlc_mirrors")
    lines.append(f"Mirrors `{mirror}`." if mirror else "mdlc's own class (no MSL counterpart).")
    if cd.short is not None:
        lines.append(f"Short class: `{node.name} = {cd.short.base.dotted}`.")
        return "\n\n".join(lines) + "\n"
    elab = Elaborator(lib)
    try:
        exp = elab.expand(node)
    except MdlcError:
        return "\n\n".join(lines) + "\n"
    try:
        flat = elaborate(lib, node.qualified)
    except MdlcError:
        flat = None  # e.g. a connector or a partial class that cannot stand alone
    ports, params, variables = [], [], []
    for comp, scope in exp.components:
        cls = lib.find(comp.type_name.dotted, scope)
        is_port = cls is not None and elab.expand(cls).kind == "connector"
        dims = "[" + ", ".join(format_expr(d) for d in comp.dims) + "]" if comp.dims else ""
        if is_port:
            cond = f" (if `{format_expr(comp.condition)}`)" if comp.condition is not None else ""
            direction = f"{comp.causality} " if comp.causality else ""
            ports.append(f"`{comp.name}{dims}`: {direction}`{cls.qualified}`{cond}")
        elif comp.variability in ("parameter", "constant") and not comp.protected:
            params.append(_parameter_row(comp, dims, flat))
        elif comp.variability is None and not comp.protected and comp.causality is None:
            variables.append(f"`{comp.name}{dims}`")
    if ports:
        lines.append("Ports: " + "; ".join(ports) + ".")
    if variables and cd.kind != "connector":
        lines.append("Variables: " + ", ".join(variables) + ".")
    elif variables:
        lines.append("Members: " + ", ".join(_connector_members(exp)) + ".")
    if params:
        lines.append("\n".join(["| parameter | default | unit | description |",
                                "|---|---|---|---|", *params]))
    return "\n\n".join(lines) + "\n"


def _connector_members(exp) -> list[str]:
    return [("flow " if c.flow else "") + f"`{c.name}` ({c.type_name.dotted})"
            for c, _ in exp.components]


def _parameter_row(comp: ast.Component, dims: str, flat) -> str:
    binding = comp.modification.binding if comp.modification is not None else None
    default = f"`{format_expr(binding)}`" if binding is not None else "—"
    unit = ""
    if flat is not None:
        key = comp.name if not comp.dims else f"{comp.name}[1]"
        var = flat.variables.get(key) or flat.variables.get(f"{comp.name}[1,1]")
        unit = var.unit if var is not None else ""
    prefix = "constant " if comp.variability == "constant" else ""
    desc = comp.description.replace("|", "\\|")
    return (f"| {prefix}`{comp.type_name.dotted} {comp.name}{dims}` | {default} | "
            f"{f'`{unit}`' if unit else ''} | {desc} |")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    text = reference(stdlib_library())
    if argv:
        Path(argv[0]).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
