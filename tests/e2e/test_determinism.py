"""Deterministic output: the same model, compiled by two fresh processes with
different hash seeds and from different folders, gives byte-identical C.

Set iteration order, ids or addresses in names, timestamps or absolute paths
in the generated code would all show up as a difference here.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT

# a resistive loop with an inductor, series/parallel capacitors (one dependent
# store) and a for-loop generated ladder: many components, several graph loops
LOOPS_MODEL = """model LoopsAndLadder "resistor loop, capacitor cut set, inductor, a ladder"
  parameter Integer N = 6;
  Electrical.SineVoltage src(V = 1, f = 2);
  Electrical.Resistor R1(R = 1);
  Electrical.Resistor R2(R = 2);
  Electrical.Resistor R3(R = 3);
  Electrical.Capacitor C1(C = 1e-3, v(start = 0, fixed = true));
  Electrical.Capacitor C2(C = 2e-3);
  Electrical.Capacitor C3(C = 1e-3);
  Electrical.Inductor L1(L = 1e-2);
  Electrical.Resistor Rk[N](each R = 0.5);
  Electrical.Capacitor Ck[N](each C = 1e-3);
  Electrical.Ground g;
equation
  connect(src.p, R1.p);
  connect(R1.n, R2.p);
  connect(R2.n, src.n);
  connect(R1.n, R3.p);
  connect(R3.n, src.n);
  connect(R1.n, C1.p);
  connect(C1.n, C2.p);
  connect(C2.n, src.n);
  connect(C1.n, C3.p);
  connect(C3.n, src.n);
  connect(R1.n, L1.p);
  connect(L1.n, src.n);
  connect(src.n, g.p);
  connect(R1.n, Rk[1].p);
  for k in 1:N loop
    connect(Rk[k].n, Ck[k].p);
    connect(Ck[k].n, g.p);
  end for;
  for k in 1:N - 1 loop
    connect(Rk[k].n, Rk[k + 1].p);
  end for;
end LoopsAndLadder;
"""


def _generate(model: Path, out_dir: Path, seed: str, cwd: Path) -> dict[str, bytes]:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "compiler"), PYTHONHASHSEED=seed)
    proc = subprocess.run([sys.executable, "-m", "mdlc", "build", str(model), "-o",
                           str(out_dir / "sim"), "--keep-c", str(out_dir / "c"), "--no-cache"],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert (out_dir / "sim").is_file()
    return {p.name: p.read_bytes() for p in sorted((out_dir / "c").iterdir())}


@pytest.mark.parametrize("model", [
    "LoopsAndLadder",
    EXAMPLES / "Electrical" / "NonlinearLoop.mdl",          # an algebraic loop
    EXAMPLES / "Rotational" / "GearedDriveTrain.mdl",       # dependent stores (index reduction)
    EXAMPLES / "Mixed" / "DCMotorSpeedControl.mdl",         # several domains and blocks
], ids=lambda m: m if isinstance(m, str) else m.stem)
def test_same_model_twice_gives_byte_identical_c(tmp_path, model):
    # the same text in two different folders: no absolute path may leak into the C
    copies = []
    for where in ("first", "second/deeper"):
        folder = tmp_path / where
        folder.mkdir(parents=True)
        target = folder / (f"{model}.mdl" if isinstance(model, str) else model.name)
        if isinstance(model, str):
            target.write_text(LOOPS_MODEL)
        else:
            shutil.copy(model, target)
        copies.append(target)
    a = _generate(copies[0], tmp_path / "out1", "1", cwd=tmp_path)
    b = _generate(copies[1], tmp_path / "out2", "4242", cwd=copies[1].parent)
    assert "model.c" in a and len(a["model.c"]) > 1000
    assert a.keys() == b.keys()
    for name in a:
        assert a[name] == b[name], f"{name} differs between two compilations"
    assert str(tmp_path).encode() not in a["model.c"]


# ------------------------------------------------------------ the build cache

RC_MODEL = """model CachedRC "a capacitor discharging through a resistor: v = exp(-t/(R*C))"
  parameter Real Rv = 2;
  Electrical.Resistor R(R = Rv);
  Electrical.Capacitor C(C = 0.5, v(start = 1, fixed = true));
  Electrical.Ground g;
equation
  connect(R.p, C.p);
  connect(R.n, C.n);
  connect(C.n, g.p);
  annotation(experiment(StopTime = 1, Interval = 1e-2));
end CachedRC;
"""


def _mdlc(cache: Path, *args) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "compiler"), MDLC_CACHE=str(cache))
    return subprocess.run([sys.executable, "-m", "mdlc", *map(str, args)], capture_output=True,
                          text=True, env=env, timeout=600)


def _gcc_line(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip().startswith("gcc")]
    assert len(lines) == 1, stderr
    return lines[0]


def _final_voltage(csv: Path) -> float:
    from mdlc.resultfile import read_csv
    res = read_csv(csv)
    return float(res["C.v"][-1])


def test_second_build_of_unchanged_model_is_a_cache_hit(tmp_path):
    import math
    cache = tmp_path / "cache"
    model = tmp_path / "CachedRC.mdl"
    model.write_text(RC_MODEL)
    first = _mdlc(cache, "build", model, "-o", tmp_path / "a", "--timings")
    assert first.returncode == 0, first.stderr
    assert "cached" not in _gcc_line(first.stderr)
    second = _mdlc(cache, "build", model, "-o", tmp_path / "b", "--timings")
    assert second.returncode == 0, second.stderr
    assert "(cached)" in _gcc_line(second.stderr)
    assert (tmp_path / "a").read_bytes() == (tmp_path / "b").read_bytes()
    # simulate finds the same cached executable; the result is still right
    out = tmp_path / "r.csv"
    sim = _mdlc(cache, "simulate", model, "--timings", "--quiet", "--output", out)
    assert sim.returncode == 0, sim.stderr
    assert "(cached)" in _gcc_line(sim.stderr)
    assert abs(_final_voltage(out) - math.exp(-1 / (2 * 0.5))) < 1e-3
    # --no-cache always runs gcc
    forced = _mdlc(cache, "build", model, "-o", tmp_path / "c", "--timings", "--no-cache")
    assert forced.returncode == 0, forced.stderr
    assert "cached" not in _gcc_line(forced.stderr)


def test_changing_a_parameter_default_rebuilds(tmp_path):
    import math
    cache = tmp_path / "cache"
    model = tmp_path / "CachedRC.mdl"
    model.write_text(RC_MODEL)
    out = tmp_path / "r.csv"
    assert _mdlc(cache, "simulate", model, "--quiet", "--output", out).returncode == 0
    model.write_text(RC_MODEL.replace("Rv = 2", "Rv = 4"))
    sim = _mdlc(cache, "simulate", model, "--timings", "--quiet", "--output", out)
    assert sim.returncode == 0, sim.stderr
    assert "cached" not in _gcc_line(sim.stderr)
    assert abs(_final_voltage(out) - math.exp(-1 / (4 * 0.5))) < 1e-3
