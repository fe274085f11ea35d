"""Shared helpers of the FMU tests: build FMUs once per session, run the standalone
simulator for the reference CSV, compare trajectories.

Truth for every comparison is independent of the FMU: the standalone simulator's
CSV (its own main(), linked from runtime/src), analytic finite differences, or a
second model file.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
HOST_C = Path(__file__).resolve().parent / "host.c"
FMI_INCLUDE = ROOT / "runtime" / "fmi" / "include"
sys.path.insert(0, str(ROOT / "compiler"))

fmpy = pytest.importorskip("fmpy")

EXAMPLE_MODELS = sorted(EXAMPLES.rglob("*.mdl"))
SAN_FLAGS = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer",
             "-fno-sanitize-recover=all", "-O1", "-g"]

_compiled: dict = {}
_built: dict = {}
_csv: dict = {}


def compiled(model: Path):
    from mdlc.driver import compile_model, load
    key = str(model)
    if key not in _compiled:
        _compiled[key] = compile_model(load(str(model)))
    return _compiled[key]


def build(model: Path, out_dir: Path, fmi: int = 2, kinds=("me", "cs"), internal: bool = True,
          extra_flags=()) -> Path:
    """The FMU of `model` (cached per session by its options)."""
    from mdlc.fmu import build_fmu
    key = (str(model), fmi, tuple(kinds), internal, tuple(extra_flags))
    if key not in _built:
        tag = f"{model.stem}-fmi{fmi}-{'-'.join(kinds)}{'-int' if internal else ''}" \
              f"{'-san' if extra_flags else ''}"
        path = out_dir / tag / f"{model.stem}.fmu"
        _built[key] = build_fmu(compiled(model), path, fmi=fmi, kinds=kinds, internal=internal,
                                extra_flags=list(extra_flags))
    return _built[key]


def extract(fmu: Path, where: Path) -> Path:
    if where.exists():
        shutil.rmtree(where)
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(where)
    return where


def reference_csv(model: Path, out_dir: Path, *flags: str):
    """The standalone simulator's result for `model` with `flags`."""
    from mdlc.build import cached_executable
    from mdlc.resultfile import read_csv
    key = (str(model), flags)
    if key not in _csv:
        c = compiled(model)
        exe = cached_executable(c.sources, c.model_name)
        out = out_dir / f"{model.stem}-{abs(hash(flags))}.csv"
        proc = subprocess.run([str(exe), "--quiet", "--output", str(out), *flags],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        _csv[key] = read_csv(out)
    return _csv[key]


def peak_relative(actual: np.ndarray, expected: np.ndarray, floor: float = 1e-12) -> float:
    """max |actual - expected| / max(max |expected|, floor)."""
    scale = max(float(np.max(np.abs(expected))), floor)
    return float(np.max(np.abs(actual - expected))) / scale


def rows_at(ref, times: np.ndarray) -> np.ndarray:
    """Indices of the reference rows at `times` (which must be among them)."""
    idx = np.searchsorted(ref.time, times - 1e-9 * np.maximum(1.0, np.abs(times)))
    idx = np.clip(idx, 0, len(ref.time) - 1)
    assert np.allclose(ref.time[idx], times, rtol=1e-9, atol=1e-12), "output grids differ"
    return idx


def model_description(fmu: Path):
    from fmpy import read_model_description
    return read_model_description(str(fmu))


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fmus")


def compile_host(out: Path, sanitize: bool = False) -> Path:
    cc = os.environ.get("CC", "gcc")
    flags = ["-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-pedantic"]
    if sanitize:
        flags += ["-fsanitize=address,undefined", "-fno-omit-frame-pointer",
                  "-fno-sanitize-recover=all"]
    cmd = [cc, *flags, "-I", str(FMI_INCLUDE / "fmi2"), "-I", str(FMI_INCLUDE / "fmi3"),
           str(HOST_C), "-ldl", "-lm", "-o", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


# ------------------------------------------------------------------ event-aware comparison

def event_groups(times: np.ndarray) -> list[tuple[int, int]]:
    """Row ranges [a, b) of the events in a result: runs of two or more rows with the
    same time (the values before the event, after it, and at an event on an output
    point possibly the output row too)."""
    t = np.asarray(times)
    groups, a = [], 0
    for b in range(1, len(t) + 1):
        if b == len(t) or t[b] != t[a]:
            if b - a >= 2:
                groups.append((a, b))
            a = b
    return groups


@dataclass
class EventComparison:
    """The outcome of compare_with_events."""
    errors: dict  # variable -> peak-relative deviation over every compared point
    at: dict  # variable -> the result time of that deviation
    matched: list  # (reference event time, result event time) in order
    problems: list  # events of one side the other side lacks, grids that differ

    def worst(self) -> tuple[str, float]:
        return max(self.errors.items(), key=lambda kv: kv[1])


def compare_with_events(ref, times, columns: dict, names, floor: float, event_tol: float,
                        result_events: bool = True, logged_events=None,
                        jump_tol: float = 1e-5) -> EventComparison:
    """Compare a result (times, columns[name]) with the simulator's CSV `ref` where both
    have events (two rows at an event time: before and after it).

    Events: each side's events are its runs of equal times. An event matters when some
    variable jumps across it by more than jump_tol of its scale (an event that only
    switches a relation the outputs do not show leaves equal rows). With
    result_events (model exchange recorded by the importer), the events of both sides
    are paired in time order within event_tol; an event that matters and has no partner
    is a problem. A paired event compares the result's first row with the reference's
    first (the values before it), the last with the last (after it).
    Without them (co-simulation: only communication points) every event of the
    reference that matters must be among `logged_events` (the times the FMU logged).

    Other rows are compared with the reference at the same time (it must be on the
    reference grid); near an event (within event_tol of either side's event time) the
    result may lie on either side of it, so the reference's rows at the event count as
    well, and the best-matching candidate row is used."""
    rt = np.asarray(ref.time, dtype=float)
    t = np.asarray(times, dtype=float)
    scale = {n: max(float(np.max(np.abs(ref[n]))), floor) for n in names}
    R = np.column_stack([np.asarray(ref[n], dtype=float) / scale[n] for n in names])
    Y = np.column_stack([np.asarray(columns[n], dtype=float) / scale[n] for n in names])
    problems: list[str] = []

    def jump(M, g) -> float:
        return float(np.max(np.abs(M[g[1] - 1] - M[g[0]])))

    ref_groups = event_groups(rt)
    res_groups = event_groups(t) if result_events else []
    matched: list = []
    pairs: list[tuple[tuple[int, int], tuple[int, int]]] = []
    if result_events:
        i = j = 0
        while i < len(ref_groups) or j < len(res_groups):
            tr = rt[ref_groups[i][0]] if i < len(ref_groups) else np.inf
            ty = t[res_groups[j][0]] if j < len(res_groups) else np.inf
            if abs(tr - ty) <= event_tol:
                pairs.append((ref_groups[i], res_groups[j]))
                matched.append((float(tr), float(ty)))
                i += 1
                j += 1
            elif tr < ty:  # only in the reference
                if jump(R, ref_groups[i]) > jump_tol:
                    problems.append(f"the event at t={tr:.12g} of the simulator is missing")
                i += 1
            else:
                if jump(Y, res_groups[j]) > jump_tol:
                    problems.append(f"the FMU has an event at t={ty:.12g} the simulator has not")
                j += 1
    else:
        logged = np.sort(np.asarray(logged_events if logged_events is not None else [], float))
        for g in ref_groups:
            te = rt[g[0]]
            near = logged[np.abs(logged - te) <= event_tol] if logged.size else logged
            if near.size:
                matched.append((float(te), float(near[np.argmin(np.abs(near - te))])))
            elif jump(R, g) > jump_tol:
                problems.append(f"the event at t={te:.12g} of the simulator is missing")

    dev = np.zeros(len(names))
    dev_at = np.full(len(names), float(t[0]) if len(t) else 0.0)

    def take(k: int, candidates) -> None:
        d = np.abs(R[candidates] - Y[k])  # candidates x variables
        worse = d[int(np.argmin(np.max(d, axis=1)))] > dev
        dev[worse] = d[int(np.argmin(np.max(d, axis=1)))][worse]
        dev_at[worse] = t[k]

    in_group = np.zeros(len(t), dtype=bool)
    for (ra, rb), (ya, yb) in pairs:
        in_group[ya:yb] = True
        take(ya, [ra])
        take(yb - 1, [rb - 1])
        for k in range(ya + 1, yb - 1):
            take(k, list(range(ra, rb)))
    # (event time, the reference rows at that event): either side's time of each event
    near = [(rt[a], range(a, b)) for a, b in ref_groups] + \
           [(t[ya], range(ra, rb)) for (ra, rb), (ya, _) in pairs]
    for k in np.flatnonzero(~in_group):
        tk = t[k]
        at = np.flatnonzero(np.abs(rt - tk) <= 1e-9 * max(1.0, abs(tk)))
        candidates = set(int(i) for i in at)
        for te, rows in near:
            if abs(te - tk) <= event_tol:
                candidates.update(rows)
        if not candidates:
            problems.append(f"the result's time {tk:.12g} is not on the simulator's grid")
            continue
        take(int(k), sorted(candidates))
    return EventComparison(dict(zip(names, map(float, dev))), dict(zip(names, map(float, dev_at))),
                           matched, problems)
