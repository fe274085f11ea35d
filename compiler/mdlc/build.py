"""Compile generated C and the runtime into a simulator executable.

The runtime is compiled once per runtime version into the cache
($MDLC_CACHE, default ~/.cache/mdlc) as a static library; a model is
compiled against it. Compiler output is shown only when gcc fails. Built
simulators are kept in the cache's models/ folder, keyed by a hash of the C
text, the flags, the compiler and the runtime: an unchanged model is not
compiled twice.

External functions (codegen/cfunctions.py): when the sources hold
model_build.json, its include and library directories, libraries and C
sources join the gcc command, and the user's C files join the cache key.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .ir.source import MdlcError, Span

WARNINGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
CFLAGS = WARNINGS + ["-O2"]  # the runtime: small, hot
# generated model code is straight-line and large: -O1 keeps nearly all of -O2's
# speed at a fraction of gcc's time; -O0 is for very large models. At -O1,
# dead-store elimination and dominator optimizations are skipped: every store
# to v[] is live and casadi already removed common subexpressions, while those
# two passes took 60% of gcc's time on a 5000-section ladder (58 s -> 22 s).
# For the same reason full redundancy elimination (whose alias walks over the
# long runs of v[] stores are quadratic), RTL dead-store elimination and
# unbounded CSE tables are left out: on the 1000-section RC circuit gcc went
# from 10.7 s to 5.1 s CPU for a simulator 5% slower, with identical results.
#
# gcc 12.2 (Debian 12's) miscompiles generated models when its interprocedural
# mod/ref and pure/const analyses are both on: on a 100-stage drive train it
# deleted the call of a loop kernel (`v[a+4j] = v[b+13j] - ...`, reading and
# writing v only) as dead although a later kernel reads what it writes, at -O1
# (and at -O2 with the kernels kept out of line); turning off either analysis
# alone did not help. The kernels are
# separate, called once each: nothing is lost without them.
SAFE_IPA = ["-fno-ipa-modref", "-fno-ipa-pure-const"]
MODEL_OPT = "1"
MODEL_OPT_FLAGS = {"0": ["-O0"],
                   "1": ["-O1", "-fno-tree-dse", "-fno-tree-dominator-opts", "-fno-tree-fre",
                         "-fno-dse", "--param=max-cselib-memory-locations=50",
                         "--param=max-cse-insns=100", *SAFE_IPA],
                   "2": ["-O2", *SAFE_IPA]}


def runtime_dir() -> Path:
    here = Path(__file__).resolve().parent
    for candidate in (here / "runtime", here.parent.parent / "runtime"):
        if (candidate / "include" / "mdlc_model.h").is_file():
            return candidate
    raise MdlcError("the mdlc C runtime was not found (expected a runtime/ folder)")


def cache_dir() -> Path:
    root = Path(os.environ.get("MDLC_CACHE") or Path.home() / ".cache" / "mdlc")
    root.mkdir(parents=True, exist_ok=True)
    return root


def _cc() -> str:
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise MdlcError(f"C compiler '{cc}' not found (install gcc, or set CC)")
    return cc


def _run(cmd: list[str], what: str, user_code: bool = False,
         ext: "ExternalBuild | None" = None) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        if ext is not None:
            found = _external_failure(proc.stderr, ext)
            if found is not None:
                raise found
        why = "check the C code of the model's external functions" if user_code else \
            "this is a bug in mdlc, please report it"
        raise MdlcError(f"{what} failed ({why}):\n" + proc.stderr[-4000:])


# gcc's and ld's words for the three faults of an external declaration
_MISSING_HEADER = re.compile(r"^(.*?):\d+:\d+: fatal error: (.+?): No such file or directory",
                             re.M)
_MISSING_LIBRARY = re.compile(r"cannot find -l([^\s:]+)")
_UNDEFINED = re.compile(r"undefined reference to [`'‘](\w+)['’]")


def _external_failure(stderr: str, ext: "ExternalBuild") -> MdlcError | None:
    """A missing Include file (included by model.c, i.e. by an Include annotation)
    or library, or an undefined external symbol: an error at the external
    function's declaration, without gcc's text. Anything else (an error in the
    user's own C file) is None: gcc's output is the useful message then."""
    m = _MISSING_HEADER.search(stderr)
    if m is not None and Path(m.group(1)).name == "model.c":
        header = m.group(2)
        decl = next((d for d in ext.externals if header in d.get("include", "")), None)
        if decl is not None:
            dirs = decl.get("include_directories") or []
            where = f"searched {', '.join(dirs)}" if dirs else "no IncludeDirectory is given"
            return _at(decl, f"the Include file '{header}' of external function "
                             f"'{decl['function']}' was not found ({where})")
    m = _MISSING_LIBRARY.search(stderr)
    if m is not None:
        lib = m.group(1)
        decl = next((d for d in ext.externals if lib in d.get("libraries", [])), None)
        if decl is not None:
            dirs = decl.get("library_directories") or []
            where = f"searched {', '.join(dirs)} and the system's" if dirs else \
                "searched the system's library folders; no LibraryDirectory is given"
            return _at(decl, f"the library '{lib}' (Library annotation) of external function "
                             f"'{decl['function']}' was not found ({where})")
    for m in _UNDEFINED.finditer(stderr):
        decl = next((d for d in ext.externals if d.get("c_name") == m.group(1)), None)
        if decl is not None:
            return _at(decl, f"the C function '{m.group(1)}' that external function "
                             f"'{decl['function']}' calls is not defined: neither its Include "
                             "code nor its Library provides it")
    return None


def _at(decl: dict, message: str) -> MdlcError:
    span = decl.get("span")
    return MdlcError(message, Span(*span) if span else None)


BUILD_FILE = "model_build.json"  # codegen: what external functions need (cfunctions.py)


@dataclass(frozen=True, slots=True)
class ExternalBuild:
    """The C build needs of a model's external functions (from model_build.json)."""

    include_directories: tuple[str, ...] = ()
    library_directories: tuple[str, ...] = ()
    libraries: tuple[str, ...] = ()
    sources: tuple[str, ...] = ()  # C files compiled with the model
    # each external function's name, C name, Include text, libraries, directories
    # and declaration span (cfunctions.emit), for the messages of _external_failure
    externals: tuple[dict, ...] = ()

    def compile_flags(self) -> list[str]:
        return [f for d in self.include_directories for f in ("-I", d)]

    def link_flags(self) -> list[str]:
        return [f for d in self.library_directories for f in ("-L", d)] + \
            [f"-l{lib}" for lib in self.libraries]


def external_build(sources: dict[str, str]) -> ExternalBuild | None:
    """What model_build.json asks for; None for a model without external functions."""
    text = sources.get(BUILD_FILE)
    if text is None:
        return None
    data = json.loads(text)
    for lib in data.get("libraries", []):
        if not lib or lib.startswith("-") or any(ch.isspace() for ch in lib):
            raise MdlcError(f"Library annotation '{lib}': give a library name such as \"m\" "
                            "(for -lm)")
    return ExternalBuild(*(tuple(data.get(key, [])) for key in
                           ("include_directories", "library_directories", "libraries",
                            "sources", "externals")))


def _external_digest(ext: ExternalBuild | None, digest) -> None:
    """The user's C files go into the cache key: editing them rebuilds the simulator."""
    if ext is None:
        return
    files = [Path(f) for f in ext.sources]
    for d in ext.include_directories:
        if Path(d).is_dir():
            files += sorted(p for p in Path(d).iterdir() if p.is_file())
    for f in files:
        digest.update(b"\0" + str(f).encode() + b"\0")
        try:
            digest.update(f.read_bytes())
        except OSError:
            pass


def _model_warnings(ext: ExternalBuild | None) -> list[str]:
    # the user's C code (Include annotations, sources) is compiled with the model:
    # its warnings must not fail the build (mdlc's own code is checked without it)
    return WARNINGS if ext is None else [w for w in WARNINGS if w != "-Werror"]


def runtime_library(extra_flags: list[str] | None = None) -> tuple[Path, Path]:
    """(libmdlc_runtime.a, include dir), built on first use."""
    rt = runtime_dir()
    sources = sorted((rt / "src").glob("*.c"))
    flags = CFLAGS + (extra_flags or [])
    digest = hashlib.sha256(" ".join(flags).encode())
    for f in sources + sorted((rt / "src").glob("*.h")) + sorted((rt / "include").rglob("*.h")):
        digest.update(f.name.encode())
        digest.update(f.read_bytes())
    out = cache_dir() / f"runtime-{digest.hexdigest()[:16]}"
    lib = out / "libmdlc_runtime.a"
    if lib.is_file():
        return lib, rt / "include"
    tmp = Path(tempfile.mkdtemp(dir=cache_dir()))
    objs = []
    for src in sources:
        obj = tmp / (src.stem + ".o")
        _run([_cc(), *flags, "-I", str(rt / "include"), "-c", str(src), "-o", str(obj)],
             f"compiling the runtime ({src.name})")
        objs.append(str(obj))
    _run(["ar", "rcs", str(tmp / "libmdlc_runtime.a"), *objs], "archiving the runtime")
    try:
        tmp.rename(out)
    except OSError:  # built concurrently by another process
        shutil.rmtree(tmp, ignore_errors=True)
    return lib, rt / "include"


def _cc_identity() -> str:
    """The compiler's own version text: a different gcc must not reuse a cached build."""
    global _CC_IDENTITY
    cc = _cc()
    if _CC_IDENTITY is None or _CC_IDENTITY[0] != cc:
        proc = subprocess.run([cc, "--version"], capture_output=True, text=True)
        _CC_IDENTITY = (cc, f"{shutil.which(cc)}\n{proc.stdout}")
    return _CC_IDENTITY[1]


_CC_IDENTITY: tuple[str, str] | None = None


def model_cache_path(sources: dict[str, str], extra_flags: list[str] | None = None,
                     opt: str = MODEL_OPT) -> Path:
    """Where the simulator built from exactly these sources and flags is cached.

    The key hashes everything that goes into the executable: the C text, the
    gcc flags, the compiler's identity and the runtime library (whose folder
    name is the hash of its sources and flags).
    """
    lib, _ = runtime_library(extra_flags)
    ext = external_build(sources)
    flags = _model_warnings(ext) + MODEL_OPT_FLAGS[opt] + (extra_flags or [])
    digest = hashlib.sha256("\0".join([lib.parent.name, _cc_identity(), *flags]).encode())
    for key in sorted(sources):
        digest.update(b"\0" + key.encode() + b"\0")
        digest.update(sources[key].encode())
    _external_digest(ext, digest)
    return cache_dir() / "models" / digest.hexdigest()[:24]


def build_executable(sources: dict[str, str], output: Path, extra_flags: list[str] | None = None,
                     keep_sources: Path | None = None, opt: str = MODEL_OPT,
                     cache: bool = True) -> Path:
    """Write the generated sources, compile and link them into `output`.

    With `cache`, an executable built before from the same sources and flags
    is copied instead of running gcc again, and a new build is kept there.
    """
    lib, include = runtime_library(extra_flags)
    ext = external_build(sources)
    for path in ext.sources if ext is not None else ():
        if not Path(path).is_file():
            raise MdlcError(f"the C source '{path}' of an external function does not exist")
    flags = _model_warnings(ext) + MODEL_OPT_FLAGS[opt] + (extra_flags or [])
    cached = model_cache_path(sources, extra_flags, opt) if cache else None
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    hit = cached is not None and cached.is_file()
    with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
        src_dir = Path(keep_sources) if keep_sources else Path(tmp)
        src_dir.mkdir(parents=True, exist_ok=True)
        c_files = []
        for name, text in sources.items():
            if keep_sources or not hit:
                (src_dir / name).write_text(text, encoding="utf-8")
            if name.endswith(".c"):
                c_files.append(str(src_dir / name))
        if hit:
            assert cached is not None
            if cached.resolve() != output.resolve():
                shutil.copy(cached, output)
            return output
        target = Path(tmp) / "sim" if cached is not None else output
        if ext is None and len(c_files) == 1 and len(sources[Path(c_files[0]).name]) > SPLIT_BYTES:
            _compile_halves(c_files[0], flags, include, lib, target, Path(tmp))
        elif ext is None:
            _run([_cc(), *flags, "-I", str(include), *c_files, str(lib), "-lm", "-o",
                  str(target)], "compiling the generated model")
        else:
            _run([_cc(), *flags, "-I", str(include), *ext.compile_flags(), *c_files,
                  *ext.sources, str(lib), *ext.link_flags(), "-lm", "-o", str(target)],
                 "compiling the generated model with its external C code", user_code=True,
                 ext=ext)
        if cached is not None:
            cached.parent.mkdir(parents=True, exist_ok=True)
            if cached.resolve() != output.resolve():
                shutil.copy(target, output)
            os.replace(target, cached)  # atomic: a concurrent build sees all or nothing
    return output


# model.c files above this size are compiled as two halves at once (its
# MDLC_PART 1: the code, MDLC_PART 2: the name tables, which are a third to a
# half of gcc's time on large models), on two cores about 1.6x sooner
SPLIT_BYTES = 1_000_000


def _compile_halves(model_c: str, flags: list[str], include: Path, lib: Path, target: Path,
                    tmp: Path) -> None:
    objects = [tmp / f"part{k}.o" for k in (1, 2)]
    procs = [subprocess.Popen([_cc(), *flags, f"-DMDLC_PART={k}", "-I", str(include), "-c",
                               model_c, "-o", str(obj)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for k, obj in zip((1, 2), objects)]
    errors = [proc.communicate()[1] for proc in procs]  # (the other keeps compiling)
    for proc, err in zip(procs, errors):
        if proc.returncode != 0:
            raise MdlcError("compiling the generated model failed (this is a bug in mdlc, "
                            "please report it):\n" + err[-4000:])
    _run([_cc(), *flags, *map(str, objects), str(lib), "-lm", "-o", str(target)],
         "linking the generated model")


def cached_executable(sources: dict[str, str], name: str = "", opt: str = MODEL_OPT) -> Path:
    """The simulator for these sources in the cache, built when missing.

    (`name` is accepted for older callers; the cache is keyed by content.)
    """
    exe = model_cache_path(sources, opt=opt)
    if not exe.is_file():
        build_executable(sources, exe, opt=opt)
    return exe
