"""Shared machinery of the two suite runners (tests/compliance/run.py, tests/msl/run.py).

Three parts:

* a scanner of Modelica text that finds the classes of a .mo file (name, kind,
  `partial`, nesting) and the text of their `experiment(...)` and
  `__ModelicaAssociation(...)` annotations, so that the runners list their
  test models without asking mdlc (whose reading of the files is what is
  being measured);
* a pool of long-lived worker processes, one per core: each imports mdlc once
  and compiles its cases in-process (`mdlc.driver.load` and `compile_model`),
  builds the simulator through the cache of `mdlc.build` ($MDLC_CACHE) and runs
  it. The parent enforces the timeouts (compile, then run): a worker that
  overruns is killed with its children and replaced;
* the facts a case produces (`Facts`) and their timing.

A worker is this file run as `python suite_runner.py --worker DIR`: it reads one
JSON request per line on stdin and answers with JSON lines on stdout (a
`{"phase": "run"}` line when the simulator starts, then the facts).
"""
from __future__ import annotations

import json
import os
import re
import resource
import selectors
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from collections import deque
from dataclasses import asdict, dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared"  # CI keeps the suites next to the repository

# a worker may not take more memory than this (a model that asks for 10^9
# values must fail, not take the machine)
WORKER_MEMORY = 4 << 30


# ------------------------------------------------------------ Modelica text

_TOKEN = re.compile(r"""
    (?P<space>\s+)
  | (?P<comment>//[^\n]*|/\*.*?\*/)
  | (?P<string>"(?:\\.|[^"\\])*")
  | (?P<ident>[A-Za-z_][A-Za-z0-9_]*|'(?:\\.|[^'\\])*')
  | (?P<number>[0-9][0-9.]*(?:[eE][+-]?[0-9]+)?)
  | (?P<other>.)""", re.S | re.X)

CLASS_KEYWORDS = {"model", "block", "class", "package", "connector", "record", "function",
                  "type", "operator"}
_ANNOTATIONS = ("experiment", "__ModelicaAssociation")
# `function f(x = 1)` after these is a function argument (MLS 12.4.2.1), not a class
_IN_EXPRESSION = {"(", ",", "=", ":=", "{", "["}


@dataclass
class ClassText:
    """A class as the text defines it (no lookup, no inheritance)."""

    name: str
    qualified: str
    kind: str  # model, block, package, ...
    partial: bool
    file: Path
    short: bool = False  # `model A = B(...)`
    annotations: dict[str, str] = field(default_factory=dict)  # experiment -> "StopTime = 1"
    extends: list[str] = field(default_factory=list)  # names after `extends` in its body
    children: list["ClassText"] = field(default_factory=list)

    def walk(self):
        yield self
        for c in self.children:
            yield from c.walk()

    def child(self, name: str) -> "ClassText | None":
        return next((c for c in self.children if c.name == name), None)


def _tokens(text: str) -> list[tuple[str, str, int, int]]:
    return [(m.lastgroup, m.group(), m.start(), m.end()) for m in _TOKEN.finditer(text)
            if m.lastgroup not in ("space", "comment")]


def scan_classes(path: Path) -> list[ClassText]:
    """The top-level classes of a .mo file, with their nested classes."""
    text = path.read_text(encoding="utf-8", errors="replace")
    toks = _tokens(text)
    within: list[str] = []
    top: list[ClassText] = []
    stack: list[ClassText] = []
    i = 0
    value = lambda k: toks[k][1] if k < len(toks) else ""  # noqa: E731
    while i < len(toks):
        word = toks[i][1]
        if word == "within" and not stack:
            j = i + 1
            while value(j) != ";" and j < len(toks):
                j += 1
            within = "".join(t[1] for t in toks[i + 1:j]).split(".") if j > i + 1 else []
            i = j + 1
        elif word == "end":
            if stack and value(i + 1) == stack[-1].name:  # (`end B constrainedby A;` too)
                stack.pop()
                i += 2
            else:
                i += 1  # end if / end for / x[end]
        elif word in CLASS_KEYWORDS and toks[i][0] == "ident" and i + 1 < len(toks) \
                and toks[i + 1][0] == "ident" and value(i - 1) not in _IN_EXPRESSION:
            kind, j = word, i + 1
            if word == "operator" and value(j) in ("record", "function"):
                kind, j = value(j), j + 1
            if value(j) == "extends":  # `model extends A ... end A;`
                j += 1
            name = value(j)
            prefixes = {toks[k][1] for k in range(max(0, i - 4), i)}
            outer = ".".join(within + [c.name for c in stack])
            cls = ClassText(name, f"{outer}.{name}" if outer else name, kind,
                            "partial" in prefixes, path, short=value(j + 1) == "=")
            (stack[-1].children if stack else top).append(cls)
            if not cls.short:
                stack.append(cls)
            i = j + 1
        elif word == "extends" and stack:
            j = i + 1
            while j < len(toks) and (toks[j][0] == "ident" or value(j) == "."):
                j += 1
            stack[-1].extends.append("".join(t[1] for t in toks[i + 1:j]))
            i = j
        elif word in _ANNOTATIONS and value(i + 1) == "(" and stack:
            depth, j = 0, i + 1
            while j < len(toks):
                depth += {"(": 1, ")": -1}.get(toks[j][1], 0)
                if depth == 0:
                    break
                j += 1
            end = toks[j][3] if j < len(toks) else len(text)
            stack[-1].annotations[word] = text[toks[i + 1][3]:end - 1]
            i = j + 1
        else:
            i += 1
    return top


def annotation_number(text: str, key: str) -> float | None:
    """`StopTime = 0.01` in an annotation's text -> 0.01."""
    m = re.search(rf"\b{key}\s*=\s*([-+]?[0-9.]+(?:[eE][-+]?[0-9]+)?)", text or "")
    return float(m.group(1)) if m else None


def experiment_flags(experiment: str, default_stop: float | None) -> list[str]:
    """Simulator flags for an `experiment(...)` annotation's text."""
    flags = []
    for key, flag in (("StartTime", "--start-time"), ("StopTime", "--stop-time"),
                      ("Interval", "--interval"), ("Tolerance", "--tolerance")):
        v = annotation_number(experiment, key)
        if v is None and key == "StopTime":
            v = default_stop
        if v is not None:
            flags.append(f"{flag}={v!r}")
    return flags


# ------------------------------------------------------------ cases and facts

@dataclass
class Case:
    """One model to compile and simulate."""

    name: str  # qualified class name
    file: str | None  # the file to give mdlc (None: the class is looked up on `include`)
    include: list[str]
    sim_flags: list[str]
    reference: str | None = None  # a reference CSV to compare with by the tube
    signals: list[str] = field(default_factory=list)


@dataclass
class Facts:
    """What happened to one case, before any judgement."""

    name: str
    stage: str  # "compile" (rejected or crashed there), "run", "compare", "done"
    kind: str  # "ok", "error" (MdlcError), "internal" (other exception, crash), "timeout", "failed"
    message: str = ""  # first line of the error
    positioned: bool = False  # the error names file:line:col
    returncode: int | None = None  # the simulator's
    matched: bool | None = None  # tube comparison (None: no reference, or not reached)
    compile_s: float = 0.0
    run_s: float = 0.0
    wall_s: float = 0.0


def load_script(path: Path, name: str):
    """Import a runner script (tests/*/run.py) as module `name`, for its tests."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up while it loads
    spec.loader.exec_module(module)
    return module


def first_line(text: str) -> str:
    for line in text.splitlines():
        if line.strip():
            return line.strip()[:300]
    return ""


# ------------------------------------------------------------ the worker

def _worker_main(tmp: Path) -> None:
    """Serve requests: compile in-process, build through the cache, run."""
    proto = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # whatever else prints goes to the log, not into the protocol
    sys.path.insert(0, str(REPO / "compiler"))
    from mdlc.build import build_executable, model_cache_path
    from mdlc.driver import compile_model, load
    from mdlc.ir.source import MdlcError
    proto.write(json.dumps({"ready": True}) + "\n")  # (a case's time starts after the imports)
    for line in sys.stdin:
        request = json.loads(line)
        case, run_timeout = Case(**request["case"]), request["run_timeout"]
        facts = Facts(case.name, "compile", "ok")
        t0 = time.perf_counter()
        try:
            c = load(case.file, case.include, case.name)
            compile_model(c)
            exe = model_cache_path(c.sources)
            if not exe.is_file():
                build_executable(c.sources, exe)
        except MdlcError as err:
            d = err.diagnostics[0] if err.diagnostics else None
            facts.message = first_line(str(err))
            gcc = [line for line in str(err).splitlines()[1:] if "error:" in line]
            if gcc:  # gcc's own first error says more than "compiling ... failed"
                facts.message += " " + gcc[0].strip()[:200]
            facts.positioned = bool(d and d.span and d.span.line > 0)
            # gcc failing on generated C is mdlc's bug, not the model's
            facts.kind = "internal" if "bug in mdlc" in str(err) else "error"
        except BaseException as err:  # noqa: BLE001  (MemoryError, RecursionError, ...)
            tb = traceback.extract_tb(err.__traceback__)
            where = f" ({Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
            facts.kind, facts.message = "internal", f"{type(err).__name__}: {err}"[:300] + where
        facts.compile_s = time.perf_counter() - t0
        if facts.kind == "ok":
            proto.write(json.dumps({"phase": "run"}) + "\n")
            _run_simulator(case, exe, tmp, facts, run_timeout)
        facts.wall_s = time.perf_counter() - t0
        proto.write(json.dumps(asdict(facts)) + "\n")


def _run_simulator(case: Case, exe, tmp: Path, facts: Facts, timeout: float) -> None:
    facts.stage = "run"
    out = tmp / "result.csv"
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([str(exe), *case.sim_flags, "--output", str(out)],
                              capture_output=True, text=True, errors="replace",
                              timeout=timeout, cwd=tmp)
    except subprocess.TimeoutExpired:
        facts.kind, facts.message = "timeout", f"the simulator ran past {timeout:g} s"
        return
    finally:
        facts.run_s = time.perf_counter() - t0
    facts.returncode = proc.returncode
    if proc.returncode != 0:
        facts.kind = "internal" if proc.returncode < 0 else "failed"
        facts.message = first_line(proc.stderr) or f"exit status {proc.returncode}"
        if proc.returncode < 0:
            facts.message = f"the simulator crashed ({signal.Signals(-proc.returncode).name})"
        return
    if case.reference:
        facts.stage = "compare"
        from mdlc.compare import compare
        from mdlc.ir.source import MdlcError
        from mdlc.resultfile import read_csv
        try:
            report = compare(read_csv(out), read_csv(case.reference), case.signals or None)
        except MdlcError as err:
            facts.matched, facts.message = False, first_line(str(err))
        else:
            facts.matched = report.passed
            bad = [s for s in report.signals if not s.passed]
            if bad:
                facts.message = f"{bad[0].name}: {bad[0].message}"
    facts.stage = "done"
    out.unlink(missing_ok=True)


# ------------------------------------------------------------ the pool

@dataclass(frozen=True)
class Limits:
    compile_s: float = 30.0  # load, compile, gcc
    run_s: float = 30.0  # the simulator
    slack_s: float = 10.0  # the comparison, and the worker's own timing of the run


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (WORKER_MEMORY, WORKER_MEMORY))


class _Worker:
    """One worker process and the case it is working on."""

    def __init__(self, env: dict[str, str], folder: Path) -> None:
        folder.mkdir()
        self.log = open(folder / "worker.log", "ab")
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker", str(folder)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log, env=env,
            start_new_session=True, preexec_fn=_limit_memory)
        self.buffer = b""
        self.case: Case | None = None
        self.ready = False  # mdlc imported
        self.phase = "compile"
        self.started = self.deadline = 0.0

    def send(self, case: Case, limits: Limits) -> None:
        self.case, self.phase = case, "compile"
        self.started = time.perf_counter()
        self.deadline = self.started + limits.compile_s
        request = {"case": asdict(case), "run_timeout": limits.run_s}
        self.proc.stdin.write((json.dumps(request) + "\n").encode())
        self.proc.stdin.flush()

    def messages(self) -> list[dict] | None:
        """The complete lines read now; None when the worker has died."""
        chunk = os.read(self.proc.stdout.fileno(), 1 << 16)
        if not chunk:
            return None
        self.buffer += chunk
        *lines, self.buffer = self.buffer.split(b"\n")
        return [json.loads(line) for line in lines]

    def kill(self) -> None:
        """End the worker and everything it started (its own process group)."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait()
        self.log.close()


def run_cases(cases: list[Case], jobs: int | None = None, progress=None,
              limits: Limits = Limits(), cache: str | None = None) -> dict[str, Facts]:
    """Run every case in `jobs` worker processes (default: one per core).

    `progress(facts, done, total)` is called as each case finishes; `cache`
    is the MDLC_CACHE of the workers (default: this process's)."""
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(cases) or 1))
    env = dict(os.environ, PYTHONPATH=str(REPO / "compiler"))
    if cache:
        env["MDLC_CACHE"] = cache
    _prebuild_runtime(env)
    work = Path(tempfile.mkdtemp(prefix="mdlc-suite-"))  # a folder per worker: log, result
    pending, results = deque(cases), {}
    sel = selectors.DefaultSelector()
    workers: list[_Worker] = []

    def spawn() -> None:
        w = _Worker(env, work / f"worker{len(results)}-{time.monotonic_ns()}")
        workers.append(w)
        sel.register(w.proc.stdout, selectors.EVENT_READ, w)

    def retire(w: _Worker) -> None:
        sel.unregister(w.proc.stdout)
        workers.remove(w)
        w.kill()

    def finish(w: _Worker, facts: Facts) -> None:
        facts.wall_s = time.perf_counter() - w.started
        results[facts.name] = facts
        w.case = None
        if progress:
            progress(facts, len(results), len(cases))

    for _ in range(jobs):
        spawn()
    try:
        while pending or any(w.case for w in workers):
            for w in workers:
                if w.ready and w.case is None and pending:
                    w.send(pending.popleft(), limits)
            now = time.perf_counter()
            wait = min((w.deadline for w in workers if w.case), default=now + 0.2) - now
            for key, _ in sel.select(timeout=max(0.0, wait)):
                w = key.data
                msgs = w.messages()
                if msgs is None:  # died: a crash of mdlc itself, or the memory limit
                    code = w.proc.wait()
                    if not w.ready:
                        raise RuntimeError(f"a worker did not start (exit {code}): "
                                           + Path(w.log.name).read_text()[-2000:])
                    why = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit {code}"
                    if w.case is not None:
                        finish(w, Facts(w.case.name, w.phase, "internal",
                                        f"the compiler process died ({why})"))
                    retire(w)
                    spawn()
                    continue
                for msg in msgs:
                    if msg.get("ready"):
                        w.ready = True
                    elif msg.get("phase") == "run":
                        w.phase = "run"
                        w.deadline = time.perf_counter() + limits.run_s + limits.slack_s
                    elif w.case is not None:
                        finish(w, Facts(**msg))
            now = time.perf_counter()
            for w in [w for w in workers if w.case and now > w.deadline]:
                limit = limits.compile_s if w.phase == "compile" else limits.run_s
                finish(w, Facts(w.case.name, w.phase, "timeout",
                                f"{w.phase} did not finish within {limit:g} s"))
                retire(w)
                spawn()
    finally:
        for w in list(workers):
            retire(w)
        shutil.rmtree(work, ignore_errors=True)
    return results


def _prebuild_runtime(env: dict[str, str]) -> None:
    """The runtime library is built once, before any timeout runs."""
    subprocess.run([sys.executable, "-c", "from mdlc.build import runtime_library; "
                    "runtime_library()"], env=env, check=True)


if __name__ == "__main__" and sys.argv[1:2] == ["--worker"]:
    _worker_main(Path(sys.argv[2]))
