"""The `mdlc` command line: check, build, simulate, compare, plot.

Exit codes: 0 ok, 1 user error (bad model, bad flags, failed comparison);
a simulator run that fails returns the simulator's code (2), also when a
signal killed the simulator (named in a message); a closed pipe on stdout
(`mdlc simulate ... --output - | head -1`) ends the run quietly with 141, as
for other command-line tools. User errors are
printed as `file:line:col: error: message` with a caret line, never as a
Python traceback.
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from . import __version__
from .ir.source import MdlcError

EMIT = ("flat", "equations", "causal", "c")


def _add_model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", nargs="?", help="the model file (.mo or .mdl), or the model's "
                   "qualified class name to find on the library roots")
    p.add_argument("--model", help="the model to use (default: the file's only model)")
    p.add_argument("-I", dest="include", action="append", default=[], metavar="DIR",
                   help="add a library folder (searched after the stdlib, before "
                        "MODELICAPATH's folders)")
    p.add_argument("--timings", action="store_true", help="print the time of each stage")
    p.add_argument("--redeclare", action="append", default=[], metavar="PATH=CLASS",
                   help="use CLASS for the replaceable component or class PATH "
                        "(e.g. motor.winding=DetailedWinding); repeatable")


def _add_opt_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("-O", dest="opt", choices=("0", "1", "2"), default="1",
                   help="gcc optimization level for the generated model (default 1; "
                        "0 builds very large models fastest)")
    p.add_argument("--no-cache", dest="cache", action="store_false",
                   help="always run gcc, ignoring (and not filling) the cache of built "
                        "simulators in $MDLC_CACHE (default ~/.cache/mdlc)")


def run() -> None:
    """The `mdlc` program: main() without the cycle collector and without the
    interpreter's teardown. A compiler run is short and allocates millions of
    small IR objects: the collector's full passes over them, and freeing them
    one by one at exit, cost more than the memory they could give back before
    the process ends anyway."""
    gc.disable()
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


# Subcommands whose modules import numpy or casadi (0.5-1 s): imported only when
# they are the command run; otherwise their one-line help stands in for them.
_TOOLS = {
    "compare": "compare a result CSV with a reference CSV (csv-compare tube)",
    "plot": "plot signals of result files into a PNG, SVG or PDF",
    "fmu": "export the model as an FMU (FMI 2.0 or 3.0, model exchange and/or co-simulation)",
}


def _register_tools(sub, argv: list[str]) -> None:
    import importlib
    command = next((a for a in argv if not a.startswith("-")), None)
    for name, help_text in _TOOLS.items():
        if name == command:
            importlib.import_module(f".{name}", __package__).register(sub)
        else:
            sub.add_parser(name, help=help_text)


class _Parser(argparse.ArgumentParser):
    """argparse with mdlc's exit codes: a bad flag is a user error (1), not
    argparse's 2, which the README reserves for a simulation that failed."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        self.exit(1, f"{self.prog}: error: {message}\n")


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(prog="mdlc", description="Compile Modelica-style "
                     "component models (.mdl) into C simulators.")
    parser.add_argument("--version", action="version", version=f"mdlc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("version", help="print the versions of mdlc, its runtime, gcc and Python")
    p.set_defaults(func=_version)

    p = sub.add_parser("check", help="parse, elaborate and analyse a model; print statistics")
    _add_model_args(p)
    p.add_argument("--json", action="store_true", help="print the statistics as JSON")
    p.add_argument("--graph", metavar="FILE.dot", help="write the system graph (Graphviz)")
    p.add_argument("--emit", choices=EMIT, help="print an intermediate representation")
    p.set_defaults(func=_check)

    p = sub.add_parser("build", help="build a standalone simulator executable")
    _add_model_args(p)
    p.add_argument("-o", dest="output", help="the executable (default: the model's name)")
    p.add_argument("--keep-c", metavar="DIR", help="also keep the generated C sources in DIR")
    _add_opt_arg(p)
    p.set_defaults(func=_build)

    p = sub.add_parser("simulate", help="build into the cache and run; other options go to "
                       "the simulator (see ./sim --help)")
    _add_model_args(p)
    _add_opt_arg(p)
    p.set_defaults(func=_simulate)

    _register_tools(sub, argv if argv is not None else sys.argv[1:])

    args, extra = parser.parse_known_args(argv)
    if extra and args.command != "simulate":
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    args.extra = extra
    try:
        return int(args.func(args))
    except MdlcError as err:
        _print_error(err, getattr(args, "_library", None))
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # our stdout's reader has gone: nothing left to tell it
        return _closed_pipe()
    except Exception as err:  # a bug in mdlc: one clear line, the traceback on request
        if os.environ.get("MDLC_DEBUG"):
            raise
        print(f"mdlc: internal error: {type(err).__name__}: {err} (set MDLC_DEBUG=1 for the "
              "traceback; please report this)", file=sys.stderr)
        return 3


def _version(args) -> int:
    import platform
    import shutil

    import hashlib

    from .build import runtime_dir
    from .library import stdlib_dir
    rt = runtime_dir()
    digest = hashlib.sha256()  # the runtime ships with mdlc: its sources identify it
    for f in sorted(rt.glob("src/*.[ch]")) + sorted(rt.rglob("include/**/*.h")):
        digest.update(f.name.encode() + b"\0" + f.read_bytes())
    gcc = shutil.which("gcc")
    gcc_line = "not found on PATH"
    if gcc:
        out = subprocess.run([gcc, "--version"], capture_output=True, text=True).stdout
        gcc_line = out.splitlines()[0] if out else gcc
    print(f"mdlc {__version__}")
    print(f"runtime  {__version__}, sources {digest.hexdigest()[:12]} ({rt})")
    print(f"stdlib   {stdlib_dir()}")
    print(f"gcc      {gcc_line}")
    print(f"python   {platform.python_version()} ({sys.executable})")
    return 0


def _print_error(err: MdlcError, library) -> None:
    files = dict(library.files) if library is not None else {}
    for d in err.diagnostics:
        lines = None
        if d.span is not None and d.span.line > 0:
            if d.span.file not in files:
                try:
                    files[d.span.file] = Path(d.span.file).read_text(encoding="utf-8").splitlines()
                except (OSError, UnicodeDecodeError):
                    files[d.span.file] = []
            lines = files[d.span.file]
        print(d.format(lines), file=sys.stderr)


def _compile(args, until: str = "codegen"):
    from .driver import compile_model, load
    timings: list = []
    c = load(args.file, args.include, args.model, timings)
    args._library = c.library
    for item in args.redeclare:
        path, sep, cls = item.partition("=")
        if not sep or not path.strip() or not cls.strip():
            raise MdlcError(f"--redeclare expects PATH=CLASS, got '{item}'")
        c.redeclare[path.strip()] = cls.strip()
    try:
        compile_model(c, until)
    finally:
        for w in c.warnings:  # printed like errors, but compilation goes on
            _print_error(MdlcError([w]), c.library)
    if args.timings:
        for stage, seconds in timings:
            print(f"  {stage:12s} {seconds * 1000:9.1f} ms", file=sys.stderr)
    return c


def _check(args) -> int:
    from .report import emit_text, format_stats, graph_dot, translation_stats
    c = _compile(args, "codegen" if args.emit == "c" else "causal")
    if args.graph:
        Path(args.graph).write_text(graph_dot(c), encoding="utf-8")
    if args.emit:
        sys.stdout.write(emit_text(c, args.emit))
        return 0
    stats = translation_stats(c)
    print(json.dumps(stats, indent=2) if args.json else format_stats(stats))
    return 0


def _build(args) -> int:
    from .build import build_executable, model_cache_path
    c = _compile(args)
    out = Path(args.output or c.model_name.split(".")[-1])
    t0 = time.perf_counter()
    hit = args.cache and model_cache_path(c.sources, opt=args.opt).is_file()
    build_executable(c.sources, out, keep_sources=Path(args.keep_c) if args.keep_c else None,
                     opt=args.opt, cache=args.cache)
    if args.timings:
        print(f"  {'gcc':12s} {(time.perf_counter() - t0) * 1000:9.1f} ms"
              + (" (cached)" if hit else ""), file=sys.stderr)
    print(f"built {out}")
    return 0


def _simulate(args) -> int:
    import tempfile

    from .build import build_executable, cache_dir, model_cache_path
    c = _compile(args)
    extra = list(args.extra)
    if not any(a == "--output" or a.startswith("--output=") for a in extra):
        extra += ["--output", f"{c.model_name.split('.')[-1]}_res.csv"]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
        if args.cache:
            exe = model_cache_path(c.sources, opt=args.opt)
            hit = exe.is_file()
            if not hit:
                build_executable(c.sources, exe, opt=args.opt)
        else:
            hit = False
            exe = build_executable(c.sources, Path(tmp) / "sim", opt=args.opt, cache=False)
        if args.timings:
            print(f"  {'gcc':12s} {(time.perf_counter() - t0) * 1000:9.1f} ms"
                  + (" (cached)" if hit else ""), file=sys.stderr)
        sys.stdout.flush()
        rc = subprocess.call([str(exe), *extra], env=os.environ.copy())
        return rc if rc >= 0 else _simulator_killed(-rc, _output_path(extra))


def _output_path(extra: list[str]) -> str | None:
    """The simulator's --output (the last one given), None for stdout."""
    path = None
    for i, a in enumerate(extra):
        if a == "--output" and i + 1 < len(extra):
            path = extra[i + 1]
        elif a.startswith("--output="):
            path = a[len("--output="):]
    return None if path == "-" else path


def _closed_pipe() -> int:
    """Exit status for a write to a closed pipe: quiet, 128 + SIGPIPE as a shell
    reports for tools that die of it (stdout goes to /dev/null so that the
    final flush cannot fail again)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except OSError:
        pass
    return 128 + signal.SIGPIPE


def _simulator_killed(signum: int, output: str | None) -> int:
    """The simulator died of a signal: SIGPIPE (its stdout, ours, is a closed
    pipe) ends quietly; any other is a failed run (exit 2) with a message that
    names the signal and says what the result file holds. The simulator writes
    rows whole, but a SIGKILL can stop it inside a row's write: such a partial
    last row is cut off here."""
    if signum == signal.SIGPIPE:
        return _closed_pipe()
    try:
        name = signal.Signals(signum).name
    except ValueError:
        name = f"signal {signum}"
    msg = f"mdlc: error: the simulator was killed by {name}"
    if output is not None and os.path.isfile(output):
        try:
            rows, cut = _whole_rows(Path(output))
        except OSError as err:
            print(f"{msg}; {output} cannot be read: {err.strerror}", file=sys.stderr)
            return 2
        msg += (f"; {output} holds the header and {rows} whole row{'s' if rows != 1 else ''}"
                + (" (a partial last row was removed)" if cut else ""))
    print(msg, file=sys.stderr)
    return 2


def _whole_rows(path: Path) -> tuple[int, bool]:
    """(data rows, whether a partial last row was cut off) of a result file,
    read in chunks (it may be large)."""
    lines, end = 0, 0  # end: the offset after the last newline
    with open(path, "r+b") as f:
        offset = 0
        while chunk := f.read(1 << 20):
            n = chunk.count(b"\n")
            if n:
                lines += n
                end = offset + chunk.rfind(b"\n") + 1
            offset += len(chunk)
        cut = offset > end
        if cut:
            f.truncate(end)
    return max(lines - 1, 0), cut


if __name__ == "__main__":
    sys.exit(main())
