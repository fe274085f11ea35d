"""The Modelica Standard Library's examples, run through mdlc, with a ratchet.

    python tests/msl/run.py [--update] [--only TEXT] [--jobs N] [--msl DIR]

The examples are found by reading the library's folders (package.order,
package.mo, one file per class) with the text scanner of
tests/compliance/suite_runner.py, not by asking mdlc: in each package of
PACKAGES, every non-partial model, block or class, and those of its
sub-packages that the MSL marks as example packages (`extends
Modelica.Icons.ExamplesPackage`; helpers such as Utilities carry other icons).
Each is compiled as `mdlc simulate -I <msl> <Qualified.Name>` would and run to
its `experiment` stop time (with its interval and tolerance); those among the
reference cases (../shared/reference-results/MANIFEST.csv) are compared with
the reference by the tube (mdlc.compare, rel 2e-3) on the listed signals.

`--update` writes docs/msl.md and adds to passing.txt the examples that now
simulate and those that now match (never removing one: a line leaves by hand,
with a reason). Without it the table is printed and the exit status is 1 when
an example of passing.txt no longer simulates or matches.
"""
from __future__ import annotations

import argparse
import collections
import csv
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "compliance"))
import suite_runner as sr  # noqa: E402

HERE = Path(__file__).resolve().parent
MSL = sr.SHARED / "msl"
REFERENCES = sr.SHARED / "reference-results"
PASSING = HERE / "passing.txt"
DOC = sr.REPO / "docs" / "msl.md"
PACKAGES = ("Modelica.Electrical.Analog.Examples", "Modelica.Mechanics.Rotational.Examples",
            "Modelica.Mechanics.Translational.Examples", "Modelica.Thermal.HeatTransfer.Examples",
            "Modelica.Blocks.Examples", "Modelica.Mechanics.MultiBody.Examples.Elementary")
EXAMPLES_PACKAGE = "Modelica.Icons.ExamplesPackage"
DEFAULT_STOP = 1.0  # MLS 18.4: experiment's StopTime defaults to 1 s
# the ratchet's two lists, one line each: "simulates NAME", "matches NAME"
SIMULATES, MATCHES = "simulates", "matches"


@dataclass
class Example:
    name: str
    package: str  # one of PACKAGES
    experiment: str  # the text inside experiment(...)
    reference: Path | None = None
    signals: tuple[str, ...] = ()


@dataclass
class Outcome:
    example: Example
    compiles: bool
    simulates: bool
    matches: bool | None  # None: no reference
    outcome: str  # PASS (simulates; matches where a reference exists), REJECTED, ...
    message: str
    facts: sr.Facts


# ------------------------------------------------------------ finding the examples

def msl_present(msl: Path = MSL) -> bool:
    return (msl / "Modelica" / "package.mo").is_file()


def find_class(root: Path, qualified: str) -> sr.ClassText:
    """A class of an MLS-layout library by its qualified name, read from the folders
    (MLS 13.4): down folders while the name is a folder, then into the file that
    defines the class; a package met as a folder is read whole."""
    parts = qualified.split(".")
    folder, cls = root, None
    for k, part in enumerate(parts):
        if cls is None and (folder / part / "package.mo").is_file():
            folder = folder / part
            if k == len(parts) - 1:
                return _package(folder)
            continue
        if cls is None:  # the rest is inside a file: Part.mo, or the package.mo above
            if (folder / f"{part}.mo").is_file():
                (cls,) = sr.scan_classes(folder / f"{part}.mo")
                continue
            (cls,) = sr.scan_classes(folder / "package.mo")
        child = cls.child(part)
        if child is None:
            raise LookupError(f"{qualified}: no class {part} in {cls.qualified}")
        cls = child
    return cls


def _package(folder: Path) -> sr.ClassText:
    """A package stored as a folder: package.mo, then what package.order lists."""
    (pkg,) = sr.scan_classes(folder / "package.mo")
    order = folder / "package.order"
    names = order.read_text().split() if order.is_file() else []
    for name in names:
        if pkg.child(name) is not None:
            continue  # defined inside package.mo
        if (folder / name / "package.mo").is_file():
            pkg.children.append(_package(folder / name))
        elif (folder / f"{name}.mo").is_file():
            pkg.children += sr.scan_classes(folder / f"{name}.mo")
    return pkg


def examples_in(pkg: sr.ClassText) -> list[sr.ClassText]:
    out = []
    for c in pkg.children:
        if c.kind in ("model", "block", "class") and not c.partial and not c.short:
            out.append(c)
        elif c.kind == "package" and EXAMPLES_PACKAGE in c.extends:
            out += examples_in(c)
    return out


def references(folder: Path = REFERENCES) -> dict[str, tuple[Path, tuple[str, ...]]]:
    """msl_class -> (reference CSV, signals) from the MANIFEST."""
    manifest = folder / "MANIFEST.csv"
    if not manifest.is_file():
        return {}
    with open(manifest, newline="") as f:
        rows = list(csv.DictReader(f))
    return {r["msl_class"]: (folder / r["csv_file"],
                             tuple((r.get("comparisonSignals") or r["signals"]).split()))
            for r in rows if r["csv_file"] and (folder / r["csv_file"]).is_file()}


def discover(msl: Path = MSL) -> list[Example]:
    refs = references()
    out = []
    for package in PACKAGES:
        # the library's root folder holds Modelica/; find_class walks from there
        for c in examples_in(find_class(msl, package)):
            ref = refs.get(c.qualified)
            out.append(Example(c.qualified, package, c.annotations.get("experiment", ""),
                               ref[0] if ref else None, ref[1] if ref else ()))
    return out


def case_of(ex: Example, msl: Path = MSL) -> sr.Case:
    return sr.Case(ex.name, None, [str(msl)], sr.experiment_flags(ex.experiment, DEFAULT_STOP),
                   str(ex.reference) if ex.reference else None, list(ex.signals))


def classify(ex: Example, facts: sr.Facts) -> Outcome:
    compiles = facts.stage != "compile"
    simulates = facts.stage in ("compare", "done") and facts.kind == "ok"
    matches = facts.matched if ex.reference is not None else None
    if facts.kind == "internal":
        outcome = "INTERNAL_ERROR"
    elif facts.kind == "timeout":
        outcome = "TIMEOUT"
    elif not compiles:
        outcome = "REJECTED"
    elif not simulates:
        outcome = "RUNTIME_FAIL"
    else:
        outcome = "MISMATCH" if matches is False else "PASS"
    return Outcome(ex, compiles, simulates, matches, outcome, facts.message, facts)


def run(examples: list[Example], msl: Path = MSL, jobs: int | None = None, progress=None,
        limits: sr.Limits = sr.Limits(), cache: str | None = None) -> tuple[list[Outcome], float]:
    by_name = {e.name: e for e in examples}
    outcomes: dict[str, Outcome] = {}

    def judged(facts: sr.Facts, done: int, total: int) -> None:
        outcomes[facts.name] = classify(by_name[facts.name], facts)
        if progress:
            progress(outcomes[facts.name], done, total)
    t0 = time.perf_counter()
    sr.run_cases([case_of(e, msl) for e in examples], jobs, judged, limits, cache)
    return [outcomes[e.name] for e in examples], time.perf_counter() - t0


# ------------------------------------------------------------ the ratchet

def read_passing(path: Path = PASSING) -> set[tuple[str, str]]:
    """{("simulates" | "matches", name)}"""
    if not path.is_file():
        return set()
    out = set()
    for line in path.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            what, name = line.split()
            out.add((what, name))
    return out


def achieved(outcomes: list[Outcome]) -> set[tuple[str, str]]:
    return {(SIMULATES, o.example.name) for o in outcomes if o.simulates} | \
        {(MATCHES, o.example.name) for o in outcomes if o.matches}


def regressions(outcomes: list[Outcome], passing: set[tuple[str, str]]) -> list[str]:
    by_name = {o.example.name: o for o in outcomes}
    now = achieved(outcomes)
    out = []
    for what, name in sorted(passing - now):
        o = by_name.get(name)
        out.append(f"{name} no longer {what}: " +
                   (f"{o.outcome}: {o.message}" if o else "not found in the library"))
    return out


def update_passing(outcomes: list[Outcome], path: Path = PASSING) -> int:
    old = read_passing(path)
    new = old | achieved(outcomes)
    path.write_text("# MSL examples that simulate to their stop time, and that match their "
                    "reference (tests/msl/run.py --update adds, never removes)\n" +
                    "".join(f"{w} {n}\n" for w, n in sorted(new)))
    return len(new - old)


# ------------------------------------------------------------ the table

def _cell(text: str, msl: Path) -> str:
    return text.replace(str(msl) + "/", "").replace("|", "\\|")


def render(outcomes: list[Outcome], wall: float, msl: Path = MSL) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=sr.REPO,
                            capture_output=True, text=True).stdout.strip()
    cpu = sum(o.facts.wall_s for o in outcomes)
    lines = ["# The Modelica Standard Library's examples", "",
             "Generated by `make msl` (`tests/msl/run.py --update`); do not edit. "
             f"mdlc at commit {commit}, MSL 4.0.0 of `../shared/msl`, references of "
             "`../shared/reference-results` compared by the tube (rel 2e-3). "
             "`tests/msl/passing.txt` is the ratchet that `make test` checks.", "",
             f"{len(outcomes)} examples in {wall:.0f} s wall ({cpu:.0f} s summed over the "
             "examples).", "",
             "| package | examples | compile | simulate | with reference | match |",
             "|---|---|---|---|---|---|"]
    for package in PACKAGES + ("**total**",):
        group = [o for o in outcomes if o.example.package == package or package == "**total**"]
        lines.append(f"| {package} | {len(group)} | {sum(o.compiles for o in group)} | "
                     f"{sum(o.simulates for o in group)} | "
                     f"{sum(o.example.reference is not None for o in group)} | "
                     f"{sum(bool(o.matches) for o in group)} |")
    lines += ["", "The most common first errors (names and positions removed):", "",
              "| examples | error |", "|---|---|"]
    common = collections.Counter(_pattern(o.message) for o in outcomes if not o.simulates)
    lines += [f"| {n} | {_cell(m, msl)} |" for m, n in common.most_common(20)]
    yes = lambda b: "yes" if b else "no"  # noqa: E731
    for package in PACKAGES:
        lines += ["", f"## {package}", "",
                  "| example | compiles | simulates | matches | s | first error |",
                  "|---|---|---|---|---|---|"]
        for o in (o for o in outcomes if o.example.package == package):
            match = "no reference" if o.matches is None and o.example.reference is None \
                else yes(o.matches)
            lines.append(f"| {o.example.name.removeprefix(package + '.')} | {yes(o.compiles)} | "
                         f"{yes(o.simulates)} | {match} | {o.facts.wall_s:.1f} | "
                         f"{_cell(o.message, msl)} |")
    return "\n".join(lines)


def _pattern(msg: str) -> str:
    import re
    msg = re.sub(r"^\S+:\d+:\d+: ", "", msg)
    msg = re.sub(r"error: ", "", msg, count=1)
    return re.sub(r"'[^']*'", "'…'", msg)


def summary(outcomes: list[Outcome], wall: float) -> str:
    c = collections.Counter(o.outcome for o in outcomes)
    with_ref = [o for o in outcomes if o.example.reference is not None]
    return (f"{len(outcomes)} examples: {sum(o.compiles for o in outcomes)} compile, "
            f"{sum(o.simulates for o in outcomes)} simulate; {len(with_ref)} with a reference, "
            f"{sum(bool(o.matches) for o in with_ref)} match ("
            + ", ".join(f"{k} {n}" for k, n in sorted(c.items())) + f"); wall time {wall:.1f} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--update", action="store_true",
                    help="write docs/msl.md and add the newly passing examples to passing.txt")
    ap.add_argument("--only", metavar="TEXT", help="run only the examples whose name contains TEXT")
    ap.add_argument("--jobs", type=int, help="worker processes (default: one per core)")
    ap.add_argument("--msl", type=Path, default=MSL, help="the library root (holds Modelica/)")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every example's outcome")
    args = ap.parse_args(argv)
    if not msl_present(args.msl):
        print(f"msl: the library is not at {args.msl}; nothing to run")
        return 0
    examples = discover(args.msl)
    if args.only:
        examples = [e for e in examples if args.only in e.name]

    def progress(o: Outcome, done: int, total: int) -> None:
        if args.verbose:
            print(f"[{done}/{total}] {o.outcome:14s} {o.facts.wall_s:6.2f} s {o.example.name} "
                  f"{_cell(o.message, args.msl)}", flush=True)
    outcomes, wall = run(examples, args.msl, args.jobs, progress)
    print(summary(outcomes, wall))
    names = {e.name for e in examples}
    lost = regressions(outcomes, {p for p in read_passing() if p[1] in names})
    if args.update and not args.only:
        DOC.write_text(render(outcomes, wall, args.msl) + "\n")
        added = update_passing(outcomes)
        print(f"wrote {DOC.relative_to(sr.REPO)}; {added} lines added to passing.txt")
    for line in lost:
        print(f"regression: {line}")
    return 1 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
