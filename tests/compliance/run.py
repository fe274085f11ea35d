"""The Modelica Association's compliance suite, run through mdlc, with a ratchet.

    python tests/compliance/run.py [--update] [--only TEXT] [--jobs N] [--suite DIR]

Every test model of ../shared/modelica-compliance (a class annotated
`__ModelicaAssociation(TestCase(shouldPass = ...))`) is compiled as
`mdlc simulate -I <suite> <file> --model <name>` would, and simulated to the
StopTime of its `experiment` annotation (default 1 s). Its outcome:

  PASS            right: a valid model compiled and simulated without a failed
                  assert; an invalid model rejected at compile time with a
                  message that has a file position and does not name a missing
                  feature, or stopped by a failed assert at run time
  REJECTED        a valid (shouldPass = true) model rejected at compile time
  RUNTIME_FAIL    the simulator failed (for an invalid model: not by an assert)
  ACCEPTED        an invalid (shouldPass = false) model compiled and simulated
  WRONG_REASON    an invalid model rejected, but for a feature mdlc lacks (a
                  parse error, mdlc's words for its limits, an MLS builtin
                  reported unknown: missing_feature in tests/compliance/run.py),
                  by a message without a position, or while mdlc does not load
                  the suite's library at all
  INTERNAL_ERROR  a Python exception other than MdlcError, gcc failing on
                  generated C, a crashed simulator or compiler process
  TIMEOUT         compile or run past its limit (30 s each)

`--update` writes docs/compliance.md and adds the tests that are now right to
right.txt (it never removes one: a test that stops being right is a regression
to fix, or a line to delete by hand with a reason). Without it the table is
printed and the exit status is 1 when a test of right.txt is no longer right.
"""
from __future__ import annotations

import argparse
import collections
import json
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_runner as sr  # noqa: E402

HERE = Path(__file__).resolve().parent
SUITE = sr.SHARED / "modelica-compliance"
RIGHT = HERE / "right.txt"
DOC = sr.REPO / "docs" / "compliance.md"
DEFAULT_STOP = 1.0
# a test of the suite's library loading: an empty model extending Icons.TestCase
PROBE = "ModelicaCompliance.Template"

# A rejection of an invalid model counts only when it is for a rule of the
# language, not for something mdlc lacks. Three signs of the latter:
# mdlc's own words for its limits (today's messages: "not supported", the
# terminal-graph requirements of connectors, implicit for ranges, function
# variable types) ...
MISSING_FEATURE = re.compile(
    r"not supported|unsupported|not implemented|not yet|only supported|supports no|by mdlc|"
    r"mdlc does not|cannot yet|exactly one across and one flow|potential of its node is undefined|"
    r"must be Real, Integer or Boolean|needs a range", re.I)
# ... a parse error (every file of the suite is valid Modelica syntax: the invalid
# tests break rules of the later chapters, never the grammar) ...
PARSE_ERROR = re.compile(r"error: unexpected (?:.*; expected |end of file|character)")
# ... and a builtin class or function of the MLS reported as unknown.
MLS_BUILTINS = set("""
    Real Integer Boolean String StateSelect AssertionLevel ExternalObject Clock Connections
    abs sign sqrt div mod rem ceil floor integer sin cos tan asin acos atan atan2 sinh cosh
    tanh exp log log10 der delay cardinality homotopy semiLinear inStream actualStream
    spatialDistribution getInstanceName initial terminal noEvent smooth sample pre edge change
    reinit promote ndims size scalar vector matrix identity diagonal zeros ones fill linspace
    min max sum product transpose outerProduct symmetric cross skew cat array assert terminate
    hold subSample superSample shiftSample backSample noClock previous interval firstTick
    ModelicaError ModelicaMessage ModelicaFormatError ModelicaFormatMessage""".split())
_UNKNOWN = re.compile(r"unknown (?:function|class|name) '([^'.]*)")


def missing_feature(message: str) -> bool:
    """Whether a rejection names something mdlc lacks rather than a rule broken."""
    m = _UNKNOWN.search(message)
    return bool(MISSING_FEATURE.search(message) or PARSE_ERROR.search(message)
                or (m and m.group(1) in MLS_BUILTINS))


OUTCOMES = ("PASS", "REJECTED", "RUNTIME_FAIL", "ACCEPTED", "WRONG_REASON", "INTERNAL_ERROR",
            "TIMEOUT")


@dataclass
class Test:
    name: str  # ModelicaCompliance.Algorithms.While.WhileStatement
    category: str  # Algorithms
    should_pass: bool
    file: Path
    stop_time: float


@dataclass
class Outcome:
    test: Test
    outcome: str
    message: str
    facts: sr.Facts


def suite_present(suite: Path = SUITE) -> bool:
    return (suite / "ModelicaCompliance" / "package.mo").is_file()


def discover(suite: Path = SUITE) -> list[Test]:
    """Every test model of the suite's category folders, sorted by name."""
    tests = []
    root = suite / "ModelicaCompliance"
    for category in sorted(p for p in root.iterdir() if p.is_dir() and p.name != "Resources"):
        for f in sorted(category.rglob("*.mo")):
            for top in sr.scan_classes(f):
                for cls in top.walk():
                    tests += _test_of(cls, category.name)
    return sorted(tests, key=lambda t: t.name)


def _test_of(cls: sr.ClassText, category: str) -> list[Test]:
    m = re.search(r"shouldPass\s*=\s*(true|false)", cls.annotations.get("__ModelicaAssociation", ""))
    if not m:
        return []
    stop = sr.annotation_number(cls.annotations.get("experiment", ""), "StopTime")
    return [Test(cls.qualified, category, m.group(1) == "true", cls.file,
                 DEFAULT_STOP if stop is None else stop)]


def case_of(test: Test, suite: Path = SUITE) -> sr.Case:
    return sr.Case(test.name, str(test.file), [str(suite)], [f"--stop-time={test.stop_time!r}"])


def classify(test: Test, facts: sr.Facts, library_loads: bool = True) -> tuple[str, str]:
    """(outcome, message) of one test by the rules in the module docstring."""
    msg = facts.message
    if facts.kind == "internal":
        return "INTERNAL_ERROR", msg
    if facts.kind == "timeout":
        return "TIMEOUT", msg
    if test.should_pass:
        if facts.kind == "ok":
            return "PASS", ""
        return ("REJECTED" if facts.stage == "compile" else "RUNTIME_FAIL"), msg
    if facts.kind == "ok":
        return "ACCEPTED", ""
    if facts.stage == "compile":
        right = facts.positioned and not missing_feature(msg) and library_loads
        return ("PASS" if right else "WRONG_REASON"), msg
    return ("PASS" if "assertion failed" in msg else "RUNTIME_FAIL"), msg


def run(tests: list[Test], suite: Path = SUITE, jobs: int | None = None, progress=None,
        limits: sr.Limits = sr.Limits(),
        cache: str | None = None) -> tuple[list[Outcome], bool, float]:
    """Run the library probe, then the tests: (outcomes, library loads, wall seconds).

    `progress(outcome, done, total)` is called as each test finishes."""
    t0 = time.perf_counter()
    loads = library_loads(suite, cache)
    by_name = {t.name: t for t in tests}
    outcomes: dict[str, Outcome] = {}

    def judged(facts: sr.Facts, done: int, total: int) -> None:
        test = by_name[facts.name]
        outcomes[test.name] = Outcome(test, *classify(test, facts, loads), facts)
        if progress:
            progress(outcomes[test.name], done, total)
    sr.run_cases([case_of(t, suite) for t in tests], jobs, judged, limits, cache)
    return [outcomes[t.name] for t in tests], loads, time.perf_counter() - t0


def library_loads(suite: Path, cache: str | None = None) -> bool:
    """Whether mdlc loads the suite's own library: its empty Template test passes."""
    probe = discover_probe(suite)
    if not probe:
        return False
    facts = sr.run_cases([case_of(probe[0], suite)], 1, cache=cache)[probe[0].name]
    return facts.kind == "ok"


def discover_probe(suite: Path) -> list[Test]:
    f = suite / "ModelicaCompliance" / "Template.mo"
    if not f.is_file():
        return []
    return [t for top in sr.scan_classes(f) for c in top.walk() for t in _test_of(c, "")]


# ------------------------------------------------------------ the ratchet

def read_right(path: Path = RIGHT) -> list[str]:
    if not path.is_file():
        return []
    return [line.strip() for line in path.read_text().splitlines()
            if line.strip() and not line.startswith("#")]


def regressions(outcomes: list[Outcome], right: list[str]) -> list[str]:
    """'name: OUTCOME: message' for each listed test that is no longer right (or gone)."""
    by_name = {o.test.name: o for o in outcomes}
    out = []
    for name in right:
        o = by_name.get(name)
        if o is None:
            out.append(f"{name}: not in the suite any more")
        elif o.outcome != "PASS":
            out.append(f"{name}: {o.outcome}: {o.message}")
    return out


def update_right(outcomes: list[Outcome], path: Path = RIGHT) -> int:
    """Add the tests that are right now; returns how many were added."""
    old = set(read_right(path))
    new = old | {o.test.name for o in outcomes if o.outcome == "PASS"}
    path.write_text("# compliance tests whose outcome is right (tests/compliance/run.py --update "
                    "adds, never removes)\n" + "".join(f"{n}\n" for n in sorted(new)))
    return len(new - old)


# ------------------------------------------------------------ the table

def _short(msg: str, suite: Path) -> str:
    """The message without the suite's folder, fit for one table cell."""
    msg = msg.replace(str(suite / "ModelicaCompliance") + "/", "").replace(str(suite) + "/", "")
    return msg.replace("|", "\\|")


def _counts(outcomes: list[Outcome], columns: tuple[str, ...]) -> list[str]:
    c = collections.Counter(o.outcome for o in outcomes)
    n = len(outcomes)
    right = c["PASS"]
    return [str(n), f"{right} ({100 * right / n:.0f}%)" if n else "0"] + \
        [str(c[k]) for k in columns]


def render(outcomes: list[Outcome], loads: bool, wall: float, suite: Path = SUITE) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=sr.REPO,
                            capture_output=True, text=True).stdout.strip()
    cpu = sum(o.facts.wall_s for o in outcomes)
    lines = ["# The Modelica compliance suite",
             "",
             "Generated by `make compliance` (`tests/compliance/run.py --update`); do not edit. "
             f"mdlc at commit {commit}, the suite of `../shared/modelica-compliance`. "
             "The outcomes are defined in tests/compliance/run.py; `right.txt` next to it is the "
             "ratchet that `make test` checks.",
             "",
             f"{len(outcomes)} tests in {wall:.0f} s wall ({cpu:.0f} s summed over the tests, "
             f"{cpu / max(1, len(outcomes)):.2f} s per test).", ""]
    if not loads:
        lines += [f"**mdlc does not load the suite as a library yet** (`{PROBE}`, an empty test "
                  "model, fails): no rejection of an invalid model is counted as right.", ""]
    legend = __doc__[__doc__.index("  PASS "):__doc__.index("\n\n`--update`")]
    lines += ["The outcomes:", "", "```", legend.rstrip(), "```", ""]
    valid = [o for o in outcomes if o.test.should_pass]
    invalid = [o for o in outcomes if not o.test.should_pass]
    categories = sorted({o.test.category for o in outcomes})
    for title, group, columns in (
            ("shouldPass = true (valid models: PASS = compiled and simulated)", valid,
             ("REJECTED", "RUNTIME_FAIL", "INTERNAL_ERROR", "TIMEOUT")),
            ("shouldPass = false (invalid models: PASS = rejected for a reason)", invalid,
             ("WRONG_REASON", "ACCEPTED", "RUNTIME_FAIL", "INTERNAL_ERROR", "TIMEOUT"))):
        lines += [f"## {title}", "",
                  "| category | tests | right | " + " | ".join(columns) + " |",
                  "|---" * (len(columns) + 3) + "|"]
        for cat in categories:
            row = [o for o in group if o.test.category == cat]
            if row:
                lines.append(f"| {cat} | " + " | ".join(_counts(row, columns)) + " |")
        lines += ["| **total** | " + " | ".join(_counts(group, columns)) + " |", ""]
    lines += ["## The most common messages", "",
              "Valid models rejected, by message (names and positions removed):", "",
              "| tests | message |", "|---|---|"]
    common = collections.Counter(_pattern(o.message) for o in valid if o.outcome == "REJECTED")
    lines += [f"| {n} | {_short(m, suite)} |" for m, n in common.most_common(25)]
    lines += ["", "## Every test", "",
              "Time: the test's wall time in its worker (compile, gcc or the cache, run).", ""]
    for cat in categories:
        lines += [f"### {cat}", "", "| test | shouldPass | outcome | s | message |",
                  "|---|---|---|---|---|"]
        for o in sorted((o for o in outcomes if o.test.category == cat), key=lambda o: o.test.name):
            name = o.test.name.removeprefix(f"ModelicaCompliance.{cat}.")
            lines.append(f"| {name} | {str(o.test.should_pass).lower()} | {o.outcome} | "
                         f"{o.facts.wall_s:.2f} | {_short(o.message, suite)} |")
        lines.append("")
    return "\n".join(lines)


def _pattern(msg: str) -> str:
    """A message with its position and quoted names replaced, to count alike ones."""
    msg = re.sub(r"^\S+:\d+:\d+: ", "", msg)
    msg = re.sub(r"error: ", "", msg, count=1)
    return re.sub(r"'[^']*'", "'…'", msg)


def summary(outcomes: list[Outcome], loads: bool, wall: float) -> str:
    out = []
    for label, group in (("shouldPass = true ", [o for o in outcomes if o.test.should_pass]),
                         ("shouldPass = false", [o for o in outcomes if not o.test.should_pass])):
        c = collections.Counter(o.outcome for o in group)
        out.append(f"{label}: {len(group)} tests, " +
                   ", ".join(f"{k} {c[k]}" for k in OUTCOMES if c[k]))
    out.append(f"wall time {wall:.1f} s" + ("" if loads else
                                           f"; {PROBE} fails: the suite does not load"))
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--update", action="store_true",
                    help="write docs/compliance.md and add the newly right tests to right.txt")
    ap.add_argument("--only", metavar="TEXT", help="run only the tests whose name contains TEXT")
    ap.add_argument("--jobs", type=int, help="worker processes (default: one per core)")
    ap.add_argument("--suite", type=Path, default=SUITE, help="the suite's folder")
    ap.add_argument("--json", type=Path, metavar="FILE", help="also write every outcome as JSON")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every test's outcome")
    args = ap.parse_args(argv)
    if not suite_present(args.suite):
        print(f"compliance: the suite is not at {args.suite}; nothing to run")
        return 0
    tests = discover(args.suite)
    if args.only:
        tests = [t for t in tests if args.only in t.name]

    def progress(o: Outcome, done: int, total: int) -> None:
        if args.verbose:
            print(f"[{done}/{total}] {o.outcome:14s} {o.facts.wall_s:6.2f} s {o.test.name} "
                  f"{_short(o.message, args.suite)}", flush=True)
    outcomes, loads, wall = run(tests, args.suite, args.jobs, progress)
    print(summary(outcomes, loads, wall))
    if args.json:
        args.json.write_text(json.dumps([
            {"name": o.test.name, "category": o.test.category, "shouldPass": o.test.should_pass,
             "outcome": o.outcome, "message": o.message, "stage": o.facts.stage,
             "seconds": round(o.facts.wall_s, 3)} for o in outcomes], indent=1) + "\n")
    names = {t.name for t in tests}
    lost = regressions(outcomes, [n for n in read_right() if n in names])
    if args.update and not args.only:
        DOC.write_text(render(outcomes, loads, wall, args.suite) + "\n")
        added = update_right(outcomes)
        print(f"wrote {DOC.relative_to(sr.REPO)}; {added} tests added to right.txt")
    for line in lost:
        print(f"no longer right: {line}")
    return 1 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
