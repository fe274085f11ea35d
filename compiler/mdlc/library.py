"""The class tree: every library's and the model file's classes, merged into
one package tree, and class lookup in it (MLS §5.3: enclosing scopes, then
imports, then the root).

Libraries lie in root folders (the stdlib, each -I folder, each MODELICAPATH
folder). They are stored two ways:

* mdlc's own layout: `.mdl` files, each holding any number of classes, placed
  by `within A.B;` (package folders have a `package.mdl`). These are small and
  parsed at once.
* Modelica's layout (MLS §13.4): a package is one `X.mo` file or a folder `X/`
  with `package.mo` (and `package.order`); in a package folder every other
  `Y.mo` holds exactly the class `Y` and every subfolder with `package.mo` is a
  subpackage. These are read lazily: the tree knows a folder's classes by name
  from its listing and parses a file only when a lookup first needs what it
  defines. `within` must then name the package the file lies in.

This module is shared by elaborate (and by tools that list classes); it knows
nothing of instances.
"""
from __future__ import annotations

import difflib
import os
import re
from collections.abc import Callable
from pathlib import Path

from .ir import ast
from .ir.source import MdlcError, Span

BUILTIN_TYPES = ("Real", "Integer", "Boolean", "String")

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

# reads and parses one library file: (its text, its syntax tree)
FileParser = Callable[[Path], "tuple[str, ast.StoredDefinition]"]


class ClassNode:
    """One class of the tree. A node of Modelica's layout may not be read yet:
    `file` is then the file that defines it (`X.mo`, or a folder's
    `package.mo`) and `folder` the package folder whose entries are not listed
    yet. `defs` and `children` read what they need; `child(name)` lists the
    folder and reads the file only when the name is not among its entries."""

    __slots__ = ("name", "qualified", "parent", "_defs", "_children", "file", "folder", "_library")

    def __init__(self, name: str, qualified: str, parent: "ClassNode | None") -> None:
        self.name = name  # simple name
        self.qualified = qualified  # 'Electrical.Resistor'
        self.parent = parent
        self._defs: list[ast.ClassDef] = []  # >1 only for packages split over files
        self._children: dict[str, ClassNode] = {}
        self.file: Path | None = None
        self.folder: Path | None = None
        self._library: Library | None = None

    @property
    def defs(self) -> list[ast.ClassDef]:
        if self.file is not None:
            self._library._read(self)
        return self._defs

    @property
    def ast(self) -> ast.ClassDef:
        return self.defs[0]

    @property
    def imports(self) -> list[ast.Import]:
        return [imp for d in self.defs for imp in d.imports]

    @property
    def children(self) -> dict[str, "ClassNode"]:
        """Every nested class (reads this class's file and lists its folder)."""
        if self.folder is not None:
            self._library._list(self)
        if self.file is not None:
            self._library._read(self)
        return self._children

    def child(self, name: str) -> "ClassNode | None":
        if self.folder is not None:
            self._library._list(self)
        node = self._children.get(name)
        if node is None and self.file is not None:
            self._library._read(self)
            node = self._children.get(name)
        return node

    def __repr__(self) -> str:
        return f"ClassNode({self.qualified})"


class Library:
    def __init__(self, parse_file: FileParser | None = None) -> None:
        self.root = ClassNode("", "", None)
        self.roots: list[Path] = []  # the library folders, in search order
        self._resolved_roots: set[Path] = set()
        self.files: dict[str, list[str]] = {}  # path -> lines, for caret diagnostics
        self._parse_file = parse_file or _parse_plain
        self._found: dict[tuple[int, str], ClassNode | None] = {}  # lookup cache

    # ------------------------------------------------------------ building

    def add_root(self, folder: Path) -> None:
        """A library folder: its .mdl files are parsed now; its `X.mo` files and
        `X/package.mo` folders become top-level classes read when needed. A
        class an earlier root already has is not replaced (the first root wins)."""
        if folder.resolve() in self._resolved_roots:  # e.g. both -I and MODELICAPATH
            return
        if (folder / "package.mo").is_file():
            raise MdlcError(f"library folder '{folder}' is itself a package (it has package.mo): "
                            f"give the folder that holds it, '{folder.resolve().parent}'")
        self.roots.append(folder)
        self._resolved_roots.add(folder.resolve())
        for path in _mdl_files_outside_packages(folder):
            self._add_parsed(path)
        for name, file, sub in _entries(folder, top_level=True):
            if name not in self.root._children:
                self.root._children[name] = self._stub(self.root, name, file, sub)

    def _add_parsed(self, path: Path) -> None:
        text, sd = self._parse_file(path)
        self.files[sd.path] = text.splitlines()
        self.add(sd)

    def add(self, sd: ast.StoredDefinition, text: str | None = None) -> None:
        """Add a parsed file's classes to the package its `within` names. A class
        whose file lies in a library's package tree is that library's class."""
        if text is not None:
            self.files[sd.path] = text.splitlines()
        expected = self._within_of_location(Path(sd.path))
        if expected is not None and tuple(sd.within or ()) != expected:
            raise self._within_error(sd, expected)
        parent = self.root
        for part in sd.within or ():
            node = parent.child(part)
            if node is None:
                node = ClassNode(part, _join(parent.qualified, part), parent)
                parent._children[part] = node
            parent = node
        for cd in sd.classes:
            if parent.folder is not None:
                self._list(parent)
            stub = parent._children.get(cd.name)
            if stub is not None and stub.file is not None and _same_file(stub.file, sd.path):
                stub.file = None  # the file on the command line is the library's file
                self._fill(stub, cd)
            else:
                self._add_class(parent, cd)

    def _add_class(self, parent: ClassNode, cd: ast.ClassDef) -> None:
        self._found.clear()
        if parent.folder is not None:
            self._list(parent)
        node = parent._children.get(cd.name)
        if node is None:
            node = ClassNode(cd.name, _join(parent.qualified, cd.name), parent)
            parent._children[cd.name] = node
        elif node.file is not None:
            raise MdlcError(f"class '{node.qualified}' is defined twice", cd.span,
                            notes=(f"it is also stored in '{node.file}'",))
        elif node._defs and not (cd.kind == "package" and node._defs[0].kind == "package"):
            raise MdlcError(f"class '{node.qualified}' is defined twice", cd.span,
                            notes=(f"first definition at {node._defs[0].span}",))
        self._fill(node, cd)

    def _fill(self, node: ClassNode, cd: ast.ClassDef) -> None:
        self._found.clear()
        node._defs.append(cd)
        for sub in cd.classes:
            self._add_class(node, sub)

    # ------------------------------------------------------------ Modelica's layout, lazily

    def _stub(self, parent: ClassNode, name: str, file: Path, folder: Path | None) -> ClassNode:
        node = ClassNode(name, _join(parent.qualified, name), parent)
        node.file, node.folder, node._library = file, folder, self
        return node

    def _list(self, node: ClassNode) -> None:
        """Create the not-yet-read classes of a package folder from its entries."""
        folder, node.folder = node.folder, None
        for name, file, sub in _entries(folder, top_level=False):
            node._children[name] = self._stub(node, name, file, sub)

    def _read(self, node: ClassNode) -> None:
        """Parse the file that defines `node` and check it holds just that class."""
        if node.parent.file is not None:  # the enclosing package first: it may clash
            self._read(node.parent)
        if node.folder is not None:
            self._list(node)  # its file's nested classes must not clash with the entries
        path = node.file
        text, sd = self._parse_file(path)
        self.files[sd.path] = text.splitlines()
        expected = tuple(node.parent.qualified.split(".")) if node.parent.qualified else ()
        if tuple(sd.within or ()) != expected:
            raise self._within_error(sd, expected)
        if len(sd.classes) != 1 or sd.classes[0].name != node.name:
            names = ", ".join(f"'{c.name}'" for c in sd.classes) or "no class"
            where = sd.classes[0].span if sd.classes else sd.span
            raise MdlcError(f"'{path}' must hold exactly the class '{node.name}' (it holds "
                            f"{names})", where)
        node.file = None
        self._fill(node, sd.classes[0])

    def _within_of_location(self, path: Path) -> tuple[str, ...] | None:
        """The `within` a file must have where it lies: inside package folders
        up to a library root. None where the place says nothing: outside the
        roots, or a .mdl file outside a package.mdl folder (mdlc's layout lets
        `within` place it)."""
        place = package_place(path) if self._resolved_roots else None
        if place is None or place[0] not in self._resolved_roots:
            return None
        return place[1]

    def _within_error(self, sd: ast.StoredDefinition, expected: tuple[str, ...]) -> MdlcError:
        said = f"within {'.'.join(sd.within)};" if sd.within else "no 'within'"
        should = f"within {'.'.join(expected)};" if expected else "no 'within' (or 'within;')"
        return MdlcError(f"'{sd.path}' has {said} but lies where it must have {should}",
                         _within_span(sd, self.files.get(sd.path, [])))

    # ------------------------------------------------------------ lookup

    def lookup(self, name: str, scope: ClassNode, span: Span | None) -> ClassNode:
        """Resolve a dotted class name as written inside `scope`."""
        node = self.find(name, scope)
        if node is None:
            raise MdlcError(f"unknown class '{name}'", span, notes=self.suggest(name))
        return node

    def find(self, name: str, scope: ClassNode) -> ClassNode | None:
        key = (id(scope), name)
        if key not in self._found:
            found = self._find(name, scope)
            self._found[key] = found  # after _find: reading files clears the cache
        return self._found[key]

    def _find(self, name: str, scope: ClassNode) -> ClassNode | None:
        first, *rest = name.split(".")
        node = self._find_first(first, scope)
        for part in rest:
            if node is None:
                return None
            node = node.child(part)
        return node

    def _find_first(self, ident: str, scope: ClassNode) -> ClassNode | None:
        s: ClassNode | None = scope
        while s is not None:
            hit = s.child(ident)
            if hit is not None:
                return hit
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
            raise MdlcError(f"import of unknown class '{'.'.join(imp.path)}'", imp.span)
        if imp.wildcard:
            return target.child(ident)
        local = imp.alias or imp.path[-1]
        return target if local == ident else None

    def suggest(self, name: str) -> tuple[str, ...]:
        """Close names among the classes known so far (reads no file); of
        several classes with a close name, the one nearest the name's package."""
        *package, last = name.split(".")
        known: dict[str, list[str]] = {}  # simple name -> qualified names
        stack = [self.root]
        while stack:
            node = stack.pop()
            for child in node._children.values():
                known.setdefault(child.name, []).append(child.qualified)
                stack.append(child)

        def nearness(qualified: str) -> tuple[int, int]:  # packages in common, then depth
            parts, n = qualified.split(".")[:-1], 0
            while n < min(len(parts), len(package)) and parts[n] == package[n]:
                n += 1
            return n, -len(parts)
        close = difflib.get_close_matches(last, list(known), n=3, cutoff=0.7)
        return tuple(f"did you mean '{max(known[c], key=nearness)}'?" for c in close)

    def all_classes(self) -> list[ClassNode]:
        """Every class of every root (reads every library file)."""
        out, stack = [], [self.root]
        while stack:
            node = stack.pop()
            out.extend(node.children.values())
            stack.extend(node.children.values())
        return out


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _same_file(a: Path, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _class_name(entry: str) -> str | None:
    """The class an entry of a library folder stores: 'Modelica 4.0.0' (MLS
    §13.4.3, a version in the name) stores Modelica."""
    name = entry.split(" ", 1)[0]
    return name if _IDENT.fullmatch(name) else None


def _entries(folder: Path, top_level: bool) -> list[tuple[str, Path, Path | None]]:
    """The classes stored in a folder of Modelica's layout: (name, defining
    file, package folder or None), in package.order's order, then by name."""
    found: dict[str, tuple[Path, Path | None]] = {}
    try:
        names = sorted(os.listdir(folder))
    except OSError as err:
        raise MdlcError(f"cannot list library folder '{folder}': {err.strerror}") from None
    for entry in names:
        path = folder / entry
        if entry.endswith(".mo") and entry != "package.mo":
            name, file, sub = _class_name(entry[:-3]), path, None
        elif (path / "package.mo").is_file():
            name, file, sub = _class_name(entry), path / "package.mo", path
        else:
            continue
        if name is None or (top_level and name in found):
            continue  # at the top, the unversioned or first version wins
        if name in found:
            raise MdlcError(f"class '{name}' is stored twice in '{folder}': "
                            f"'{found[name][0]}' and '{file}'")
        found[name] = (file, sub)
    order = _package_order(folder)
    ranked = sorted(found, key=lambda n: (order.get(n, len(order)), n))
    return [(n, *found[n]) for n in ranked]


def _package_order(folder: Path) -> dict[str, int]:
    try:
        text = (folder / "package.order").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return {}
    return {line.strip(): i for i, line in enumerate(text.splitlines()) if line.strip()}


def _mdl_files_outside_packages(folder: Path) -> list[Path]:
    """mdlc's own layout: every .mdl below a root, except inside folders of
    Modelica's layout (those are read lazily, and only their .mo files)."""
    out = []
    for here, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if not os.path.isfile(os.path.join(here, d, "package.mo")))
        out += [Path(here) / f for f in sorted(files) if f.endswith(".mdl")]
    return out


def package_place(path: Path) -> tuple[Path, tuple[str, ...]] | None:
    """Where a file lies in a tree of package folders (each with package.mo,
    or package.mdl for .mdl files): the folder that holds the tree's top
    package, and the packages from the top down to the file's. None for a .mdl
    file outside a package.mdl folder."""
    marker = {".mo": "package.mo", ".mdl": "package.mdl"}.get(path.suffix)
    if marker is None:
        return None
    try:
        folder = path.resolve().parent
    except OSError:
        return None
    if path.name == marker:  # it defines its folder, which lies in the parent
        folder = folder.parent
    elif marker == "package.mdl" and not (folder / marker).is_file():
        return None
    names: list[str] = []
    while (folder / marker).is_file() and folder.parent != folder:
        names.append(_class_name(folder.name) or "")
        folder = folder.parent
    return folder, tuple(reversed(names))


def _within_span(sd: ast.StoredDefinition, lines: list[str]) -> Span:
    for number, line in enumerate(lines, 1):
        stripped = line.lstrip()
        if stripped.startswith("within"):
            col = len(line) - len(stripped) + 1
            return Span(sd.path, number, col, number, col + len(stripped.rstrip()))
    return sd.classes[0].span if sd.classes else Span(sd.path, 1, 1)


def read_source(path: Path) -> str:
    """A file's text; a missing, unreadable or non-UTF-8 file is a user error
    (the last with the line and column of the first bad byte)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise MdlcError(f"no such file: '{path}'") from None
    except OSError as err:
        raise MdlcError(f"cannot read '{path}': {err.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        before = data[:err.start]
        line_start = before.rfind(b"\n") + 1
        col = len(before[line_start:].decode("utf-8", errors="replace")) + 1
        line = before.count(b"\n") + 1
        raise MdlcError(f"'{path}' is not UTF-8 text: byte 0x{data[err.start]:02x} cannot be "
                        "decoded", Span(str(path), line, col, line, col + 1)) from None


def _parse_plain(path: Path) -> tuple[str, ast.StoredDefinition]:
    from .syntax import parse
    text = read_source(path)
    return text, parse(text, str(path))


def stdlib_dir() -> Path:
    """The stdlib shipped with mdlc: <repo>/stdlib, or mdlc/stdlib when installed."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "stdlib", here.parent.parent / "stdlib"):
        if candidate.is_dir():
            return candidate
    raise MdlcError("the mdlc standard library was not found (expected a stdlib/ folder)")


def mdl_files(directory: Path) -> list[Path]:
    return sorted(p for p in directory.rglob("*.mdl") if p.is_file())
