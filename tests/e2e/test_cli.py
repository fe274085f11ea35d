"""The mdlc command line as users and CI scripts call it: statistics, JSON keys,
the graph file, timings, and user errors with positions and exit code 1."""
from __future__ import annotations

import json

import pytest

from conftest import EXAMPLES, mdlc

ELEC = EXAMPLES / "Electrical"
JSON_KEYS = {"components", "nodes", "edges", "graph_components", "branches", "chords",
             "states", "equations", "algebraic_loops"}


def test_check_json_has_the_public_keys_and_counts():
    proc = mdlc("check", ELEC / "RLC.mdl", "--json")
    assert proc.returncode == 0, proc.stderr
    stats = json.loads(proc.stdout)
    assert JSON_KEYS <= set(stats)
    # series RLC + source + ground: 5 edges, 5 nodes incl. the datum, one loop
    assert stats["edges"] == 5 and stats["nodes"] == 5
    assert stats["branches"] == 4 and stats["chords"] == 1
    assert sorted(stats["states"]) == ["C.v", "L.i"]
    assert stats["graph_components"] == {"Electrical.Pin": 1}
    assert stats["algebraic_loops"] == []


def test_check_prints_statistics_and_timings(tmp_path):
    dot = tmp_path / "g.dot"
    proc = mdlc("check", ELEC / "ParallelCapacitors.mdl", "--graph", dot, "--timings")
    assert proc.returncode == 0, proc.stderr
    assert "states            1: C1.v" in proc.stdout
    assert "dependent stores  C2.v" in proc.stdout
    for stage in ("parse", "elaborate", "graph", "normaltree", "structure"):
        assert stage in proc.stderr
    text = dot.read_text()
    assert text.startswith("digraph") and text.count("->") == 5
    assert text.count("style=bold") == 3 and text.count("style=dashed") == 2


def test_rc_ladder_1000_sections_has_1000_states(tmp_path):
    src = (ELEC / "RCLadder.mdl").read_text().replace("N = 10", "N = 1000")
    model = tmp_path / "RCLadder.mdl"
    model.write_text(src)
    proc = mdlc("check", model, "--json")
    assert proc.returncode == 0, proc.stderr
    assert len(json.loads(proc.stdout)["states"]) == 1000
    proc = mdlc("build", model, "-o", tmp_path / "ladder", "--timings")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "ladder").is_file()


def test_emit_every_stage():
    for what in ("flat", "equations", "causal", "c"):
        proc = mdlc("check", ELEC / "RLC.mdl", "--emit", what)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.strip()


def write(tmp_path, text: str, name: str = "M.mdl"):
    path = tmp_path / name
    path.write_text(text)
    return path


def check_error(tmp_path, text: str, *fragments: str, line: int | None = None):
    proc = mdlc("check", write(tmp_path, text))
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    for f in fragments:
        assert f in proc.stderr, proc.stderr
    if line is not None:
        assert f"M.mdl:{line}:" in proc.stderr, proc.stderr
    return proc.stderr


def test_syntax_error_has_position_and_caret(tmp_path):
    err = check_error(tmp_path, "model M\n  Real x\nequation\n  der(x) = -x;\nend M;\n",
                      "error", line=3)
    assert "^" in err


def test_unknown_class(tmp_path):
    check_error(tmp_path, "model M\n  Electrical.Resistr R1;\nend M;\n",
                "unknown class 'Electrical.Resistr'", "did you mean 'Electrical.Resistor'",
                line=2)


def test_unknown_parameter_in_modifier(tmp_path):
    check_error(tmp_path, "model M\n  Electrical.Resistor R1(Rx = 2);\n  Electrical.Ground g;\n"
                "equation\n  connect(R1.p, g.p);\n  connect(R1.n, g.p);\nend M;\n",
                "modifier 'Rx' does not name an element", line=2)


def test_missing_equation_names_the_variable(tmp_path):
    check_error(tmp_path, "model M\n  Real x(start = 1);\n  Real y;\nequation\n"
                "  der(x) = -x;\nend M;\n", "under-determined", "y")


def test_extra_equation_names_the_equation(tmp_path):
    check_error(tmp_path, "model M\n  Real x(start = 1);\nequation\n  der(x) = -x;\n"
                "  x = 2;\nend M;\n", "over-determined")


def test_bad_param_flag(tmp_path):
    model = write(tmp_path, "model M\n  parameter Real k = 1;\n  parameter Real k2 = 2*k;\n"
                  "  Real x(start = 1);\nequation\n  der(x) = -k*x;\nend M;\n")
    for flag, text in [("nosuch=1", "unknown parameter"), ("k2=3", "computed"),
                       ("k=abc", "")]:
        proc = mdlc("simulate", model, "--param", flag, "--output", tmp_path / "o.csv")
        assert proc.returncode == 1, (flag, proc.stderr)
        assert text in proc.stderr


def test_plain_equations_without_components(simulate, tmp_path):
    import numpy as np
    model = write(tmp_path, "model M\n  parameter Real k = 2;\n  Real x(start = 1, fixed = true);"
                  "\n  Real y;\nequation\n  der(x) = -k*x;\n  y = x^2;\n"
                  "  annotation(experiment(StopTime = 1, Interval = 0.01));\nend M;\n")
    res = simulate(model, "--tolerance", "1e-10")
    assert np.max(np.abs(res["x"] - np.exp(-2 * res.time))) < 1e-8
    assert np.max(np.abs(res["y"] - np.exp(-4 * res.time))) < 1e-8


@pytest.mark.parametrize("model", sorted(p.name for p in ELEC.glob("*.mdl")))
def test_every_example_checks(model):
    proc = mdlc("check", ELEC / model)
    assert proc.returncode == 0, proc.stderr


def test_library_folder_and_model_selection(tmp_path):
    lib = tmp_path / "lib" / "MyLib"
    lib.mkdir(parents=True)
    (lib / "package.mdl").write_text('package MyLib "a user library"\nend MyLib;\n')
    (lib / "Parts.mdl").write_text(
        "within MyLib;\nmodel Leak \"a resistor to ground\"\n  Electrical.Pin p;\n"
        "  Electrical.Resistor R(R = 2);\n  Electrical.Ground g;\nequation\n"
        "  connect(p, R.p);\n  connect(R.n, g.p);\nend Leak;\n")
    model = write(tmp_path, "model A\n  Electrical.ConstantCurrent I(I = 3);\n  MyLib.Leak leak;\n"
                  "equation\n  connect(I.n, leak.p);\n  connect(I.p, leak.g.p);\nend A;\n"
                  "model B\n  Real x(start = 1);\nequation\n  der(x) = -x;\nend B;\n")
    proc = mdlc("check", model)
    assert proc.returncode == 1 and "--model" in proc.stderr
    proc = mdlc("check", model, "--model", "A")
    assert proc.returncode == 1 and "unknown class 'MyLib.Leak'" in proc.stderr
    out = tmp_path / "a.csv"
    proc = mdlc("simulate", model, "--model", "A", "-I", tmp_path / "lib", "--output", out)
    assert proc.returncode == 0, proc.stderr
    from mdlc.resultfile import read_csv
    res = read_csv(out)
    # 3 A into the composite's port: through its resistor, 6 V across it
    assert abs(res["leak.R.v"][-1] - 6.0) < 1e-12
    assert abs(res["leak.p.i"][-1] - 3.0) < 1e-12


def test_vars_writes_only_the_chosen_columns(tmp_path):
    """--vars: names and * patterns, the model's column order, the same values as
    the full result (aliases of left-out columns included); a pattern that matches
    nothing is a command-line error."""
    from mdlc.resultfile import read_csv
    model = EXAMPLES / "Electrical" / "RLC.mdl"
    full_csv, some_csv = tmp_path / "full.csv", tmp_path / "some.csv"
    assert mdlc("simulate", model, "--quiet", "--output", full_csv).returncode == 0
    proc = mdlc("simulate", model, "--quiet", "--vars", "time,L.*,C.v,der(*)", "--output",
                some_csv)
    assert proc.returncode == 0, proc.stderr
    full, some = read_csv(full_csv), read_csv(some_csv)
    want = [n for n in full.names if n.startswith("L.") or n == "C.v" or n.startswith("der(")]
    assert some.names == want and "C.v" in want and "L.v" in want
    for name in want:
        assert list(some[name]) == list(full[name]), name
    proc = mdlc("simulate", model, "--quiet", "--vars", "C.v,Q.*", "--output", some_csv)
    assert proc.returncode == 1
    assert "no variable matches 'Q.*'" in proc.stderr
