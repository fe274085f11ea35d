"""The pipeline: model text -> C sources, as one commented, timed step per stage.

Every stage is a pure function from one IR to the next (see the modules);
this file only calls them in order, times them and keeps their products.
"""
from __future__ import annotations

import dataclasses
import gc
import hashlib
import os
import pickle
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from . import __version__
from .build import cache_dir
from .elaborate import elaborate
from .functions import attach_functions, functions as inline_functions
from .events import events
from .multibody import multibody
from .graph import build_graph
from .ir import ast
from .ir.causal import CausalModel
from .ir.equations import Equations
from .ir.flat import FlatModel
from .ir.source import MdlcError, Span
from .ir.sysgraph import SystemGraph
from .library import Library, package_place, read_source, stdlib_dir
from .normaltree import normal_tree
from .units import check_units
from .structure.causalize import causalize
from .syntax import parse


@dataclass
class Compilation:
    library: Library
    model_name: str
    main: ast.StoredDefinition
    flat: FlatModel | None = None
    graph: SystemGraph | None = None
    equations: Equations | None = None
    causal: CausalModel | None = None
    sources: dict[str, str] = field(default_factory=dict)  # codegen.GeneratedFiles once compiled
    timings: list[tuple[str, float]] = field(default_factory=list)
    warnings: list = field(default_factory=list)  # ir.source.Diagnostic, severity "warning"
    redeclare: dict[str, str] = field(default_factory=dict)  # --redeclare PATH=CLASS


class _Timer:
    def __init__(self, out: list[tuple[str, float]]) -> None:
        self.out = out

    def __call__(self, stage: str):
        timer = self

        class _Scope:
            def __enter__(self):
                self.t0 = time.perf_counter()

            def __exit__(self, *exc):
                timer.out.append((stage, time.perf_counter() - self.t0))
        return _Scope()


def load(path: str | None, include: list[str] | None = None, model: str | None = None,
         timings: list | None = None) -> Compilation:
    """Set up the library roots (the stdlib, the -I folders, then MODELICAPATH's),
    read the model file and pick the model. With `path` None, `model` is a
    class found on the roots. Files of Modelica's layout are parsed later, when
    elaboration first needs one of their classes (library.py)."""
    timings = [] if timings is None else timings
    timed = _Timer(timings)
    library = Library(parse_file=_parse_library_file)
    with timed("parse"):
        for directory in [Path(p) for p in include or []]:
            if not directory.is_dir():
                raise MdlcError(f"library folder '{directory}' does not exist")
        for directory in [stdlib_dir(), *(Path(p) for p in include or []), *modelicapath()]:
            library.add_root(directory)
        named = path
        if path is not None and model is None and _is_class_name(path) and not Path(path).exists():
            path, model = None, path  # `mdlc check Modelica.Blocks.Examples.PID_Controller`
        if path is None:
            if not model:
                raise MdlcError("no model given: name a model file or a class (--model)")
            main = None
            if library.find(model, library.root) is None:
                no_file = (f"there is no file '{named}' either",) if named else ()
                raise MdlcError(f"class '{model}' was not found", None,
                                notes=(*library.suggest(model), _roots_note(library), *no_file))
        else:
            main = _add_file(library, Path(path))
            _check_uses(library, main)
    name = model or _default_model(main, path)
    return Compilation(library, name, main, timings=timings)


def modelicapath() -> list[Path]:
    """The folders of the MODELICAPATH variable that exist (os.pathsep-separated)."""
    value = os.environ.get("MODELICAPATH", "")
    return [Path(p) for p in value.split(os.pathsep) if p and Path(p).is_dir()]


def _is_class_name(text: str) -> bool:
    parts = text.split(".")
    return (parts[-1] not in ("mo", "mdl")
            and all(p.isidentifier() and p.isascii() for p in parts))


def _roots_note(library: Library) -> str:
    return "library roots searched: " + ", ".join(f"'{r}'" for r in library.roots)


def _check_uses(library: Library, sd: ast.StoredDefinition) -> None:
    """`annotation(uses(Lib(version = ...)))`: each used library must be on a root."""
    for cd in sd.classes:
        mod = cd.annotation.modification if cd.annotation is not None else None
        for arg in mod.arguments if mod is not None else ():
            if arg.name != ("uses",) or arg.modification is None:
                continue
            for used in arg.modification.arguments:
                lib = used.name[0]
                if library.root.child(lib) is None:
                    raise MdlcError(f"'{cd.name}' uses the library '{lib}', which is on no "
                                    "library root", used.span,
                                    notes=(_roots_note(library), "add its folder with -I DIR "
                                           "or to MODELICAPATH"))


def _add_file(library: Library, path: Path) -> ast.StoredDefinition:
    """The model file: parsed, never cached (it is the file being edited). A
    .mo file that lies in a library's package folders, as its `within` says,
    brings that library along when no root has it (`mdlc check Lib/Sub/M.mo`)."""
    text = read_source(path)
    library.files[str(path)] = text.splitlines()
    sd = parse(text, str(path))
    place = package_place(path) if path.suffix == ".mo" else None
    if place is not None and place[1] and place[1] == tuple(sd.within or ()) \
            and library.root.child(place[1][0]) is None:
        library.add_root(place[0])
    library.add(sd)
    return sd


def _parse_library_file(path: Path) -> tuple[str, ast.StoredDefinition]:
    text = read_source(path)
    return text, _parse_cached(text, str(path))


# ------------------------------------------------------------ the parse cache
# Library files (the stdlib, -I and MODELICAPATH folders) rarely change, and parsing them
# took most of a small model's build. Their syntax trees are pickled in
# $MDLC_CACHE/ast, one file per library path (so the cache does not grow when
# a file is edited), checked against the text's hash; the cache folder's name
# is a fingerprint of the parser and AST sources, so another mdlc version
# never reads a tree it did not write. A damaged or foreign entry is parsed
# again; entries are replaced atomically, so concurrent builds are safe.

_AST_FINGERPRINT: str | None = None


def _ast_cache_folder() -> Path:
    global _AST_FINGERPRINT
    if _AST_FINGERPRINT is None:
        pkg = Path(__file__).resolve().parent
        digest = hashlib.sha256(f"{__version__} {sys.version}".encode())
        for src in [pkg / "syntax.py", pkg / "grammar.lark", *sorted((pkg / "ir").glob("*.py"))]:
            digest.update(src.name.encode() + b"\0" + src.read_bytes() + b"\0")
        _AST_FINGERPRINT = digest.hexdigest()[:20]
    return cache_dir() / "ast" / _AST_FINGERPRINT


class _TreePickler(pickle.Pickler):
    """Stores a syntax-tree dataclass as a call of its constructor: loading is
    then several times faster than the generic state restore of slotted,
    frozen dataclasses."""

    def reducer_override(self, obj):
        cls = type(obj)
        names = _INIT_FIELDS.get(cls)
        if names is None:
            if not (dataclasses.is_dataclass(cls) and cls.__module__.startswith(_IR_MODULE)):
                return NotImplemented
            fields = dataclasses.fields(cls)
            names = tuple(f.name for f in fields) if all(f.init for f in fields) else ()
            _INIT_FIELDS[cls] = names
        if not names:
            return NotImplemented
        return cls, tuple(getattr(obj, n) for n in names)


_IR_MODULE = ast.__name__.rsplit(".", 1)[0] + "."
_INIT_FIELDS: dict[type, tuple[str, ...]] = {}


def _parse_cached(text: str, path: str) -> ast.StoredDefinition:
    try:
        folder = _ast_cache_folder()
    except OSError:  # no usable cache folder: parse as usual
        return parse(text, path)
    entry = folder / (hashlib.sha256(path.encode()).hexdigest()[:32] + ".pickle")
    text_hash = hashlib.sha256(text.encode()).hexdigest()
    try:
        with open(entry, "rb") as f:
            stored_path, stored_hash, sd = pickle.load(f)
        if stored_path == path and stored_hash == text_hash and isinstance(sd, ast.StoredDefinition):
            return sd
    except Exception:  # missing, truncated or foreign: parse again  # noqa: BLE001
        pass
    sd = parse(text, path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                _TreePickler(f, protocol=pickle.HIGHEST_PROTOCOL).dump((path, text_hash, sd))
            os.replace(tmp, entry)
        except BaseException:
            os.unlink(tmp)
            raise
    except (OSError, pickle.PicklingError, RecursionError):
        pass  # the cache is an optimization only
    return sd


def _default_model(sd: ast.StoredDefinition, path: str) -> str:
    prefix = ".".join(sd.within or ())
    qual = lambda n: f"{prefix}.{n}" if prefix else n  # noqa: E731
    models = [c for c in sd.classes if c.kind in ("model", "block", "class") and not c.partial]
    stem = Path(path).stem
    named = [c for c in models if c.name == stem]
    if named:
        return qual(named[0].name)
    if len(models) == 1:
        return qual(models[0].name)
    if not models:
        # at the first class the file has (else its start): the place to look
        where = sd.classes[0].span if sd.classes else Span(path, 1, 1)
        raise MdlcError(f"'{path}' has no non-partial top-level model; name one with --model",
                        where)
    raise MdlcError(f"'{path}' has {len(models)} models ({', '.join(c.name for c in models)});"
                    " choose one with --model", models[1].span)


def compile_model(c: Compilation, until: str = "codegen") -> Compilation:
    """Run the stages up to and including `until`.

    The cycle collector is off meanwhile: the IRs hold millions of small
    acyclic objects, and its full passes over them cost more than all stages.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        return _compile(c, until)
    finally:
        if enabled:
            gc.enable()


def _compile(c: Compilation, until: str) -> Compilation:
    timed = _Timer(c.timings)
    # 1. instantiate the component tree and flatten it
    with timed("elaborate"):
        c.flat = elaborate(c.library, c.model_name, redeclare=c.redeclare)
    # 1a. user functions: inline what can be; opaque calls get hidden variables
    if c.flat.functions:
        with timed("functions"):
            c.flat = inline_functions(c.flat)
    with timed("units"):
        c.warnings = check_units(c.flat)  # dimensional consistency of the model's equations
    # 1b. MultiBody: composite bodies, redundant joints, equations of motion
    if c.flat.multibody_parts:
        with timed("multibody"):
            c.flat = multibody(c.flat)
    # 1c. events: relations, pre/sample/initial() become event memory (ir.events)
    with timed("events"):
        c.flat = events(c.flat)
    if until == "flat":
        return c
    # 2. union of the terminal graphs
    with timed("graph"):
        c.graph = build_graph(c.flat)
    if until == "graph":
        return c
    # 3. normal tree: cut-set and circuit equations, state priorities
    with timed("normaltree"):
        c.equations = normal_tree(c.graph)
    if until == "equations":
        return c
    # 4. alias elimination, index reduction, matching, BLT
    with timed("structure"):
        try:
            c.causal = causalize(c.equations)
        except MdlcError as err:
            _note_imbalance(err, c.flat)
            raise
        c.warnings += c.causal.warnings
        # base names only: generated code never carries this machine's paths
        c.causal.source_files = [Path(c.main.path).name] if c.main is not None else []
        attach_functions(c.causal, c.flat)
    if until == "causal":
        return c
    # 5. C sources
    with timed("codegen"):
        from . import codegen  # here: `check` stops before and need not import casadi
        c.sources = codegen.generate(c.causal)
    return c


def _note_imbalance(err: MdlcError, flat: FlatModel) -> None:
    """An under- or over-determined model whose components without `branches` break
    the MLS local balance: name them (the counts alone cannot say where)."""
    if not flat.imbalanced or not err.diagnostics or "-determined" not in \
            err.diagnostics[0].message:
        return
    first = err.diagnostics[0]
    err.diagnostics[0] = dataclasses.replace(first, notes=first.notes + tuple(
        "unbalanced: " + text for text in flat.imbalanced[:8]))
