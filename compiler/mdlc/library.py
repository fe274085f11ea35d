"""The class tree: every parsed file's classes, merged into one package tree,
and class lookup in it (MLS §5.3: enclosing scopes, then imports, then the root).

`load_library(paths)` parses every .mdl below the given directories; a file
starting with `within A.B;` adds its classes to package A.B. This module is
shared by elaborate (and by tools that list classes); it knows nothing of
instances.
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path

from .ir import ast
from .ir.source import MdlcError, Span

BUILTIN_TYPES = ("Real", "Integer", "Boolean", "String")


@dataclass(eq=False)
class ClassNode:
    name: str  # simple name
    qualified: str  # 'Electrical.Resistor'
    parent: "ClassNode | None"
    defs: list[ast.ClassDef] = field(default_factory=list)  # >1 only for packages split over files
    children: dict[str, "ClassNode"] = field(default_factory=dict)

    @property
    def ast(self) -> ast.ClassDef:
        return self.defs[0]

    @property
    def imports(self) -> list[ast.Import]:
        return [imp for d in self.defs for imp in d.imports]

    def __repr__(self) -> str:
        return f"ClassNode({self.qualified})"


class Library:
    def __init__(self) -> None:
        self.root = ClassNode("", "", None)
        self.files: dict[str, list[str]] = {}  # path -> lines, for caret diagnostics
        self._found: dict[tuple[int, str], ClassNode | None] = {}  # lookup cache

    # ------------------------------------------------------------ building

    def add(self, sd: ast.StoredDefinition, text: str | None = None) -> None:
        if text is not None:
            self.files[sd.path] = text.splitlines()
        parent = self.root
        for part in sd.within or ():
            parent = parent.children.setdefault(
                part, ClassNode(part, _join(parent.qualified, part), parent))
        for cd in sd.classes:
            self._add_class(parent, cd)

    def _add_class(self, parent: ClassNode, cd: ast.ClassDef) -> None:
        self._found.clear()
        node = parent.children.get(cd.name)
        if node is None:
            node = ClassNode(cd.name, _join(parent.qualified, cd.name), parent)
            parent.children[cd.name] = node
        elif node.defs and not (cd.kind == "package" and node.ast.kind == "package"):
            raise MdlcError(f"class '{node.qualified}' is defined twice", cd.span,
                            notes=(f"first definition at {node.ast.span}",))
        node.defs.append(cd)
        for sub in cd.classes:
            self._add_class(node, sub)

    # ------------------------------------------------------------ lookup

    def lookup(self, name: str, scope: ClassNode, span: Span | None) -> ClassNode:
        """Resolve a dotted class name as written inside `scope`."""
        node = self.find(name, scope)
        if node is None:
            raise MdlcError(f"unknown class '{name}'", span, notes=self._suggest(name, scope))
        return node

    def find(self, name: str, scope: ClassNode) -> ClassNode | None:
        key = (id(scope), name)
        if key not in self._found:
            self._found[key] = self._find(name, scope)
        return self._found[key]

    def _find(self, name: str, scope: ClassNode) -> ClassNode | None:
        first, *rest = name.split(".")
        node = self._find_first(first, scope)
        for part in rest:
            if node is None:
                return None
            node = node.children.get(part)
        return node

    def _find_first(self, ident: str, scope: ClassNode) -> ClassNode | None:
        s: ClassNode | None = scope
        while s is not None:
            if ident in s.children:
                return s.children[ident]
            if s.name == ident and s.parent is not None:
                return s
            for imp in s.imports:
                hit = self._from_import(imp, ident)
                if hit is not None:
                    return hit
            s = s.parent
        return None

    def _from_import(self, imp: ast.Import, ident: str) -> ClassNode | None:
        target = self.find(".".join(imp.path), self.root)
        if target is None:
            if not imp.wildcard and len(imp.path) > 1 and \
                    self.find(".".join(imp.path[:-1]), self.root) is not None:
                return None  # `import A.B.c` of a constant c of class A.B: not a class
            raise MdlcError(f"import of unknown class '{'.'.join(imp.path)}'", imp.span)
        if imp.wildcard:
            return target.children.get(ident)
        local = imp.alias or imp.path[-1]
        return target if local == ident else None

    def _suggest(self, name: str, scope: ClassNode) -> tuple[str, ...]:
        last = name.split(".")[-1]
        candidates: dict[str, str] = {}
        stack = [self.root]
        while stack:
            node = stack.pop()
            for child in node.children.values():
                candidates.setdefault(child.name, child.qualified)
                stack.append(child)
        close = difflib.get_close_matches(last, list(candidates), n=3, cutoff=0.7)
        return tuple(f"did you mean '{candidates[c]}'?" for c in close)

    def all_classes(self) -> list[ClassNode]:
        out, stack = [], [self.root]
        while stack:
            node = stack.pop()
            out.extend(node.children.values())
            stack.extend(node.children.values())
        return out


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def stdlib_dir() -> Path:
    """The stdlib shipped with mdlc: <repo>/stdlib, or mdlc/stdlib when installed."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "stdlib", here.parent.parent / "stdlib"):
        if candidate.is_dir():
            return candidate
    raise MdlcError("the mdlc standard library was not found (expected a stdlib/ folder)")


def mdl_files(directory: Path) -> list[Path]:
    return sorted(p for p in directory.rglob("*.mdl") if p.is_file())
