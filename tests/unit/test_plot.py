"""Tests of mdlc.plot (`mdlc plot` and plot_signals)."""
from __future__ import annotations

import argparse
import struct
from pathlib import Path

import numpy as np
import pytest

from mdlc.plot import Band, Curve, Markers, plot_signals, register
from mdlc.resultfile import Result, write_csv

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    return struct.unpack(">II", data[16:24])


def cli(argv, capsys):
    parser = argparse.ArgumentParser(prog="mdlc")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(["plot", *map(str, argv)])
    code = args.func(args)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def result_file(tmp_path):
    t = np.linspace(0, 1, 201)
    t = np.sort(np.concatenate([t, [0.5]]))  # an event row
    sig = {f"s{i}.x": np.sin((i + 1) * t) for i in range(8)}
    sig["der(R[3].i)"] = np.where(t > 0.5, 1.0, 0.0)
    p = tmp_path / "res.csv"
    write_csv(p, Result.from_arrays(t, sig))
    return p


def test_plot_named_signals(result_file, tmp_path, capsys):
    out = tmp_path / "two.png"
    code, stdout, err = cli([result_file, "s0.x", "der(R[3].i)", "-o", out], capsys)
    assert code == 0, err
    assert png_size(out)[0] > 100
    assert stdout.strip() == f"plot: wrote {out} (2 signals)"


def test_plot_all_signals_uses_grid(result_file, tmp_path, capsys):
    few = tmp_path / "few.png"
    many = tmp_path / "many.png"
    assert cli([result_file, "s0.x,s1.x,s2.x", "-o", few], capsys)[0] == 0
    assert cli([result_file, "-o", many], capsys)[0] == 0  # 9 signals: one subplot each
    w1, h1 = png_size(few)
    w2, h2 = png_size(many)
    assert h2 > h1  # the grid figure is taller than the single-axes one


def test_plot_default_output_name(result_file, capsys):
    code, _, _ = cli([result_file, "s1.x"], capsys)
    assert code == 0
    assert png_size(result_file.with_suffix(".png"))[0] > 0


def test_plot_unknown_signal_is_an_error(result_file, tmp_path, capsys):
    out = tmp_path / "x.png"
    code, stdout, err = cli([result_file, "s0.y", "-o", out], capsys)
    assert code == 1 and stdout == ""
    assert err.startswith("error: ") and "unknown signal" in err and "'s0.y'" in err
    assert "did you mean s0.x" in err
    assert not out.exists()


def test_plot_missing_file_is_an_error(tmp_path, capsys):
    code, _, err = cli([tmp_path / "none.csv"], capsys)
    assert code == 1 and err.startswith("error: ") and "none.csv" in err


def test_plot_signals_with_band_and_markers(tmp_path):
    t = np.linspace(0, 1, 50)
    out = plot_signals(tmp_path / "b.png", [Curve("a", t, t), Curve("b", t, -t, style="--")],
                       bands=[Band("tube", t, t - 0.1, t + 0.1)],
                       markers=[Markers("bad", t[:3], t[:3])], title="t")
    assert out == tmp_path / "b.png"
    assert png_size(out)[0] > 0


def test_plot_signals_rejects_band_in_grid(tmp_path):
    t = np.linspace(0, 1, 5)
    with pytest.raises(ValueError):
        plot_signals(tmp_path / "x.png", [Curve("a", t, t)], layout="grid",
                     bands=[Band("tube", t, t, t)])


def _write(path, t, signals):
    write_csv(path, Result.from_arrays(t, signals))
    return path


def test_plot_overlays_files_with_a_legend_by_file(tmp_path, capsys):
    t = np.linspace(0, 1, 50)
    a = _write(tmp_path / "a.csv", t, {"x": t, "y": -t})
    b = _write(tmp_path / "b.csv", t, {"x": 2 * t})  # b lacks y: drawn from a only
    out = tmp_path / "both.svg"
    code, stdout, err = cli([a, b, "x,y", "-o", out], capsys)
    assert code == 0, err
    assert stdout.strip() == f"plot: wrote {out} (2 signals from 2 files)"
    svg = out.read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    # matplotlib names each text element in a comment: the legend entries by file
    assert "x (a.csv)" in svg and "x (b.csv)" in svg and "y (a.csv)" in svg
    assert "y (b.csv)" not in svg


def test_plot_patterns_and_formats(result_file, tmp_path, capsys):
    out = tmp_path / "p.pdf"
    code, stdout, err = cli([result_file, "s*.x", "-o", out], capsys)
    assert code == 0, err
    assert "(8 signals)" in stdout and out.read_bytes()[:5] == b"%PDF-"
    code, _, err = cli([result_file, "q*", "-o", tmp_path / "q.png"], capsys)
    assert code == 1 and "unknown signal" in err and "'q*'" in err
    code, _, err = cli([result_file, "s0.x", "-o", tmp_path / "p.jpg"], capsys)
    assert code == 1 and "unknown plot format" in err


def test_plot_defaults_to_the_states(tmp_path, capsys):
    t = np.linspace(0, 1, 20)
    few = _write(tmp_path / "few.csv", t, {"x": t, "der(x)": 1 + 0 * t, "y": t * t})
    code, stdout, err = cli([few, "-o", tmp_path / "few.svg"], capsys)
    assert code == 0, err
    assert "(1 signal)" in stdout
    svg = (tmp_path / "few.svg").read_text()
    assert "y" not in [line.strip().strip("<!-> ") for line in svg.splitlines()]
    many = _write(tmp_path / "many.csv", t, {**{f"C[{k}].v": t for k in range(1, 14)},
                                             **{f"der(C[{k}].v)": t for k in range(1, 14)}})
    code, stdout, err = cli([many, "-o", tmp_path / "many.png"], capsys)
    assert code == 1 and "13 states, too many for one figure" in err and "C[*].v" in err
    assert not (tmp_path / "many.png").exists()
