"""Plots of result files: `mdlc plot RESULT.csv [MORE.csv...] [signals...] -o FILE.png`.

Signals are names or patterns (`*` stands for any characters: 'C[*].v'); with
none named, the states (the columns X that have a der(X) column) are drawn.
One file: up to 6 signals share one axes with a legend, more get one subplot
each. Several files: each signal is drawn from every file that has it, one
subplot per signal with a legend by file, so runs can be compared. The format
follows the output's extension: PNG, SVG or PDF. matplotlib is imported only
when a plot is drawn, without pyplot, a GUI backend or global state.
"""
from __future__ import annotations

import argparse
import difflib
import math
import re
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from mdlc.ir.source import MdlcError
from mdlc.resultfile import read_csv, split_names

__all__ = ["Curve", "Band", "Markers", "plot_signals", "register", "run", "MAX_SHARED_AXES"]

MAX_SHARED_AXES = 6
MAX_SUBPLOTS = 12  # more than this is unreadable: the user is asked to choose
FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
RESULT_SUFFIXES = (".csv", ".mat")


@dataclass
class Curve:
    label: str
    t: np.ndarray
    y: np.ndarray
    style: str = "-"  # matplotlib line style
    group: str = ""  # curves of one group share a subplot in the grid layout (default: label)


@dataclass
class Band:
    """A shaded region between lower(t) and upper(t) (e.g. the comparison tube)."""
    label: str
    t: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


@dataclass
class Markers:
    """Isolated points to mark (e.g. result points outside the tube)."""
    label: str
    t: np.ndarray
    y: np.ndarray


def _matplotlib():
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise MdlcError(f"plotting needs matplotlib, which is not available: {exc}") from None
    return Figure, FigureCanvasAgg


def plot_signals(out_path: str | Path, curves: Sequence[Curve], *,
                 bands: Sequence[Band] = (), markers: Sequence[Markers] = (),
                 title: str | None = None, xlabel: str = "time", ylabel: str | None = None,
                 layout: str = "auto") -> Path:
    """Draw curves (plus optional shaded bands and point markers) into a PNG, SVG
    or PDF file (by the extension).

    layout: "single" (one axes, legend), "grid" (one subplot per curve) or "auto"
    (single for at most MAX_SHARED_AXES curves, grid above). Bands and markers
    need the single layout. Returns the path written."""
    if layout not in ("auto", "single", "grid"):
        raise ValueError(f"unknown layout {layout!r}")
    if layout == "auto":
        layout = "single" if len(curves) <= MAX_SHARED_AXES else "grid"
    if layout == "grid" and (bands or markers):
        raise ValueError("bands and markers need the single-axes layout")
    Figure, FigureCanvasAgg = _matplotlib()
    path = Path(out_path)

    if layout == "single":
        fig = Figure(figsize=(9, 5.0), dpi=100)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
        for b in bands:
            ax.fill_between(np.asarray(b.t), np.asarray(b.lower), np.asarray(b.upper),
                            color="tab:green", alpha=0.25, linewidth=0, label=b.label)
        for c in curves:
            ax.plot(np.asarray(c.t), np.asarray(c.y), c.style, linewidth=1.2, label=c.label)
        for m in markers:
            if np.size(m.t):
                ax.plot(np.asarray(m.t), np.asarray(m.y), "x", color="red", markersize=5,
                        label=f"{m.label} ({np.size(m.t)})")
        ax.set_xlabel(xlabel)
        if ylabel:
            ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if curves or bands:
            ax.legend(loc="best", fontsize="small")
        if title:
            ax.set_title("\n".join(textwrap.wrap(title, 110)), fontsize="medium")
    else:
        groups: dict[str, list[Curve]] = {}
        for c in curves:
            groups.setdefault(c.group or c.label, []).append(c)
        n = len(groups)
        ncols = min(4, max(1, math.ceil(math.sqrt(n))))
        nrows = math.ceil(n / ncols)
        fig = Figure(figsize=(4.2 * ncols, 2.6 * nrows + 0.6), dpi=80)
        FigureCanvasAgg(fig)
        for i, (name, members) in enumerate(groups.items()):
            ax = fig.add_subplot(nrows, ncols, i + 1)
            for c in members:
                ax.plot(np.asarray(c.t), np.asarray(c.y), c.style, linewidth=1.0,
                        label=c.label)
            ax.set_title(name, fontsize="small")
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize="x-small")
            if len(members) > 1 or members[0].label != name:  # e.g. labels by file
                ax.legend(loc="best", fontsize="x-small")
            if i >= n - ncols:
                ax.set_xlabel(xlabel, fontsize="small")
        if title:
            fig.suptitle(title)
    fig.tight_layout()
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise MdlcError(f"{path}: unknown plot format '{path.suffix}' (use .png, .svg or .pdf)")
    try:
        fig.savefig(str(path), format=fmt)
    except OSError as exc:
        raise MdlcError(f"{path}: cannot write the plot: {exc.strerror or exc}") from None
    return path


# --------------------------------------------------------------------------- CLI

def register(subparsers) -> argparse.ArgumentParser:
    """Add `plot` to an argparse subparsers object (func=run)."""
    p = subparsers.add_parser(
        "plot", help="plot signals of result files into a PNG, SVG or PDF",
        description="Plot signals of one or more result files (.csv). Signals are names or "
                    "patterns ('C[*].v'); with none named, the states are plotted. Several "
                    "files are overlaid, one subplot per signal with a legend by file.")
    p.add_argument("items", nargs="+", metavar="RESULT.csv|SIGNAL",
                   help="result files (.csv), then signals or patterns (also comma separated)")
    p.add_argument("-o", "--output", metavar="FILE.png",
                   help="output file, .png, .svg or .pdf (default: the first RESULT with the "
                        "suffix .png)")
    p.add_argument("--title", help="figure title (default: the file names)")
    p.set_defaults(func=run)
    return p


def _pattern(name: str) -> re.Pattern | None:
    if "*" not in name:
        return None
    return re.compile("".join(".*" if ch == "*" else re.escape(ch) for ch in name) + r"\Z")


def _select(names: list[str], results: list, files: list[str]) -> list[str]:
    """The signals to draw, in file order, from names and patterns; the states
    (or every signal, when there are no more than MAX_SUBPLOTS) when none is named."""
    available: list[str] = []
    for res in results:
        available += [n for n in res.names if n not in available]
    if not names:
        states = [n for n in available if f"der({n})" in available]
        chosen = states or available
        if not chosen:
            raise MdlcError(f"{files[0]}: no signals to plot (only a time column)")
        if len(chosen) > MAX_SUBPLOTS:
            what = "states" if states else "signals"
            raise MdlcError(f"{files[0]}: {len(chosen)} {what}, too many for one figure; name "
                            f"the signals to plot (patterns work: 'C[*].v'), e.g. "
                            f"{', '.join(chosen[:3])}")
        return chosen
    chosen, unknown = [], []
    for name in names:
        pat = _pattern(name)
        hits = [n for n in available if pat.match(n)] if pat else \
            ([name] if name in available else [])
        if not hits:
            unknown.append(name)
        chosen += [h for h in hits if h not in chosen]
    if unknown:
        msgs = []
        for n in unknown:
            close = difflib.get_close_matches(n, available, n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            msgs.append(f"'{n}'{hint}")
        raise MdlcError(f"{', '.join(files)}: unknown signal(s): {', '.join(msgs)}")
    return chosen


def run(args) -> int:
    try:
        files = [x for x in args.items if Path(x).suffix.lower() in RESULT_SUFFIXES]
        if not files:
            raise MdlcError("name a result file (.csv) to plot")
        names: list[str] = []
        for item in args.items:
            if item not in files:
                names.extend(split_names(item))
        results = [read_csv(f) for f in files]
        chosen = _select(names, results, files)
        out = Path(args.output) if args.output else Path(files[0]).with_suffix(".png")
        several = len(results) > 1
        curves = [Curve(f"{n} ({Path(f).name})" if several else n, res.time, res.columns[n],
                        group=n)
                  for n in chosen for f, res in zip(files, results) if n in res.columns]
        layout = "single" if len(chosen) == 1 or (not several and
                                                   len(chosen) <= MAX_SHARED_AXES) else "grid"
        plot_signals(out, curves, layout=layout,
                     title=args.title or ", ".join(Path(f).name for f in files),
                     ylabel=chosen[0] if len(chosen) == 1 else None)
    except MdlcError as exc:
        text = str(exc)
        print(text if text.startswith("error:") else f"error: {text}", file=sys.stderr)
        return 1
    print(f"plot: wrote {out} ({len(chosen)} signal{'s' if len(chosen) != 1 else ''}"
          + (f" from {len(files)} files" if len(files) > 1 else "") + ")")
    return 0
