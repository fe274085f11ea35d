"""A mutation fuzzer for the compiler's front end: `mdlc check` must answer every
input with a result (exit 0) or a user error (exit 1) with a position, never an
internal error (a Python exception), a hang or a crash.

    python tests/fuzz/fuzz.py [-n COUNT] [--seed S] [--timeout SECONDS] [--report F]
    make fuzz                       (100 000 inputs)

Seeds are the examples and the stdlib's files; each input is one seed with a few
mutations: token deletion, duplication and swap, a random keyword or number
(huge, tiny, non-finite, a huge array size) put in, truncation, bytes that are
not UTF-8, and two generated stress shapes (500-deep parentheses, 200 nested
packages). Every input runs in a forked child (the parent imported mdlc once),
with a memory limit and a wall-clock timeout; the input's text and the outcome
are recorded. The same seed gives the same inputs, so a failure is reproduced
with `--seed S -n N` and the input file the report names.
"""
from __future__ import annotations

import argparse
import io
import os
import random
import re
import resource
import signal
import sys
import tempfile
import time
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "compiler"))

KEYWORDS = ("model", "end", "equation", "algorithm", "connect", "der", "parameter", "when",
            "then", "if", "else", "for", "loop", "in", "extends", "package", "within",
            "function", "input", "output", "flow", "record", "connector", "block", "annotation",
            "initial", "import", "each", "final", "redeclare", "replaceable", "constant",
            "branches", "reference", "->", "while", "break", "return", "not", "and", "or",
            "true", "false", "pre", "edge", "sample", "reinit", "assert", "time", ";", ",",
            "(", ")", "{", "}", "[", "]", "=", ":=", ".", ":", "+", "-", "*", "/", "^")
NUMBERS = ("0", "1", "-1", "1e308", "1e999", "1e-320", "0.0", "1000000000", "2147483648",
           "99999999999999999999", "3.5", "1e-300", "-0")
TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\w+|->|:=|<=|>=|==|<>'
                   r'|\.[*/^+-]|\S')
MEMORY_LIMIT = 2 << 30  # bytes of address space per check: a MemoryError, not swapping

OUTCOMES = ("ok", "error", "error_without_position", "internal_error", "hang", "crash")


@dataclass
class Outcome:
    index: int
    kind: str  # one of OUTCOMES
    message: str  # the first line of what was printed
    seconds: float


def seeds() -> list[tuple[str, str]]:
    files = sorted((ROOT / "examples").rglob("*.mdl")) + sorted((ROOT / "stdlib").rglob("*.mdl"))
    return [(str(f.relative_to(ROOT)), f.read_text(encoding="utf-8")) for f in files]


def deep_parentheses(depth: int = 500) -> str:
    return f"model Deep\n  Real x = {'(' * depth}1{')' * depth};\nend Deep;\n"


def nested_packages(depth: int = 200) -> str:
    names = [f"P{k}" for k in range(depth)]
    head = "".join(f"package {n}\n" for n in names)
    tail = "".join(f"end {n};\n" for n in reversed(names))
    return head + "model M\n  Real x;\nequation\n  x = 1;\nend M;\n" + tail


def mutate(text: str, rng: random.Random) -> bytes:
    """One fuzzed input from a seed's text."""
    choice = rng.random()
    if choice < 0.01:
        return deep_parentheses(rng.choice((200, 500, 2000))).encode()
    if choice < 0.02:
        return nested_packages(rng.choice((50, 200, 1000))).encode()
    # tokens with the text before each (whitespace, comments), so that an input
    # differs from its seed only where it was mutated
    tokens, gaps, end = [], [], 0
    for m in TOKEN.finditer(text):
        gaps.append(text[end:m.start()])
        tokens.append(m.group(0))
        end = m.end()
    for _ in range(rng.randint(1, 4)):
        if not tokens:
            break
        k = rng.randrange(len(tokens))
        op = rng.randrange(6)
        if op == 0:
            del tokens[k], gaps[k]
        elif op == 1:
            tokens.insert(k, tokens[k])
            gaps.insert(k, " ")
        elif op == 2:
            j = rng.randrange(len(tokens))
            tokens[k], tokens[j] = tokens[j], tokens[k]
        elif op == 3:
            tokens.insert(k, rng.choice(KEYWORDS))
            gaps.insert(k, " ")
        elif op == 4:
            tokens[k] = rng.choice(NUMBERS) if rng.random() < 0.7 else f"[{rng.choice(NUMBERS)}]"
        else:
            del tokens[k:], gaps[k:]
    out = "".join(g + t for g, t in zip(gaps, tokens)).encode()
    if rng.random() < 0.05:  # bytes that are not UTF-8
        k = rng.randrange(len(out) + 1)
        out = out[:k] + bytes([rng.choice((0xff, 0xc3, 0x80, 0xfe))]) + out[k:]
    return out


def inputs(count: int, seed: int):
    rng = random.Random(seed)
    pool = seeds()
    for k in range(count):
        name, text = pool[rng.randrange(len(pool))]
        yield k, name, mutate(text, rng)


def _check_in_child(path: str) -> tuple[str, str]:
    """Run `mdlc check path` in this (forked) process: (kind, first line)."""
    from mdlc import cli
    err, out = io.StringIO(), io.StringIO()
    os.environ["MDLC_DEBUG"] = "1"  # let an internal error propagate as an exception
    try:
        with redirect_stderr(err), redirect_stdout(out):
            code = cli.main(["check", path])
    except BaseException as exc:  # noqa: BLE001 - the point is to catch everything
        return "internal_error", f"{type(exc).__name__}: {str(exc)[:300]}"
    text = err.getvalue()
    first = text.strip().splitlines()[0] if text.strip() else ""
    if code == 0:
        return "ok", ""
    if code == 1:
        # a message is positioned when it starts `file:line:col:` (or names the file, for
        # errors about the file as a whole, such as unreadable bytes at a line and column)
        positioned = re.match(r"[^:\n]+:\d+:\d+: ", first) is not None
        return ("error" if positioned else "error_without_position"), first
    return "internal_error", f"exit {code}: {first}"


def run_one(path: str, timeout: float) -> tuple[str, str, float]:
    read, write = os.pipe()
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # the child: limits, the check, the answer through the pipe
        os.close(read)
        try:
            resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
            sys.setrecursionlimit(10000)
            kind, msg = _check_in_child(path)
        except BaseException as exc:  # noqa: BLE001
            kind, msg = "internal_error", f"{type(exc).__name__}: {exc}"
        os.write(write, f"{kind}\n{msg}".encode("utf-8", "replace")[:4000])
        os._exit(0)
    os.close(write)
    deadline = t0 + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.perf_counter() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            os.close(read)
            return "hang", f"no answer in {timeout:g} s", time.perf_counter() - t0
        time.sleep(0.002)
    data = os.read(read, 4096).decode("utf-8", "replace")
    os.close(read)
    seconds = time.perf_counter() - t0
    if not data:
        how = f"signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status) else \
            f"exit {os.WEXITSTATUS(status)}"
        return "crash", f"the check died ({how})", seconds
    kind, _, msg = data.partition("\n")
    return kind, msg, seconds


def fuzz(count: int, seed: int, timeout: float, keep: Path | None = None,
         progress: bool = False) -> list[Outcome]:
    import mdlc.cli  # noqa: F401 - imported once here, shared by the forked children
    import mdlc.driver  # noqa: F401
    outcomes = []
    with tempfile.TemporaryDirectory() as tmp:
        os.environ.setdefault("MDLC_CACHE", str(Path(tmp) / "cache"))
        for k, _, data in inputs(count, seed):
            path = Path(tmp) / "M.mdl"
            path.write_bytes(data)
            kind, msg, seconds = run_one(str(path), timeout)
            outcomes.append(Outcome(k, kind, msg, seconds))
            if keep is not None and kind not in ("ok", "error"):
                keep.mkdir(parents=True, exist_ok=True)
                (keep / f"input-{seed}-{k}.mdl").write_bytes(data)
            if progress and (k + 1) % 500 == 0:
                bad = sum(o.kind not in ("ok", "error") for o in outcomes)
                print(f"  {k + 1}/{count} inputs, {bad} failures", file=sys.stderr)
    return outcomes


def summary(outcomes: list[Outcome]) -> str:
    counts = {kind: sum(o.kind == kind for o in outcomes) for kind in OUTCOMES}
    lines = [f"{len(outcomes)} inputs: " + ", ".join(f"{k} {v}" for k, v in counts.items())]
    seen: set[str] = set()
    for o in outcomes:
        if o.kind in ("ok", "error"):
            continue
        key = o.kind + re.sub(r"'[^']*'|\d+", "#", o.message)[:80]
        if key not in seen:
            seen.add(key)
            lines.append(f"  input {o.index}: {o.kind}: {o.message}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", "--count", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--keep", type=Path, help="folder for the inputs that failed")
    ap.add_argument("--report", type=Path, help="also write the summary to this file")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    outcomes = fuzz(args.count, args.seed, args.timeout, args.keep, progress=True)
    text = summary(outcomes) + f"\n{time.perf_counter() - t0:.0f} s"
    print(text)
    if args.report:
        args.report.write_text(text + "\n")
    return 0 if all(o.kind in ("ok", "error") for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
