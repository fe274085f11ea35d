"""mdlc as pip installs it: a wheel built from the repository, installed into a
folder of its own, simulates a model and exports an FMU from a folder outside
the repository (so it can only use the stdlib, runtime and templates the wheel
carries); `mdlc --version`, `mdlc version` and the exit code of a bad flag."""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT, mdlc
from mdlc.resultfile import read_csv

RC = """model RC "RC discharge: v(t) = exp(-t/(R*C))"
  Electrical.Resistor R(R = 2);
  Electrical.Capacitor C(C = 0.5, v(start = 1, fixed = true));
  Electrical.Ground ground;
equation
  connect(R.p, C.p);
  connect(R.n, C.n);
  connect(C.n, ground.p);
  annotation(experiment(StopTime = 2, Interval = 0.01, Tolerance = 1e-8));
end RC;
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(site folder holding the installed wheel, the wheel's file names)."""
    work = tmp_path_factory.mktemp("wheel")
    src = work / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "out", "*.egg-info", "__pycache__", ".pytest_cache"))
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                           str(work / "dist"), str(src)], capture_output=True, text=True,
                          timeout=600)
    if proc.returncode != 0 and "Could not find a version" in proc.stderr + proc.stdout:
        pytest.skip("no package index reachable to fetch the build backend")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    wheel, = (work / "dist").glob("mdlc-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    site = work / "site"
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q",
                           "--target", str(site), str(wheel)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return site, names


def _run_installed(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    # only the installed copy on the path: the repository's compiler/ is not
    env = dict(os.environ, PYTHONPATH=str(site), MDLC_CACHE=str(cwd / "cache"))
    return subprocess.run([sys.executable, "-m", "mdlc", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=600)


def test_the_wheel_carries_stdlib_runtime_and_templates(installed):
    _, names = installed
    for needed in ("mdlc/grammar.lark", "mdlc/templates/c/model.c.j2",
                   "mdlc/stdlib/Electrical/Basic.mdl", "mdlc/runtime/src/simulate.c",
                   "mdlc/runtime/include/mdlc_model.h", "mdlc/runtime/fmi"):
        assert any(n.startswith(needed) for n in names), needed


def test_installed_mdlc_simulates_and_exports_an_fmu_outside_the_repository(installed,
                                                                          tmp_path):
    site, _ = installed
    (tmp_path / "RC.mdl").write_text(RC)
    where = _run_installed(site, tmp_path, "version")
    assert where.returncode == 0, where.stderr
    # its own stdlib and runtime (the interpreter may well live in the repository's .venv)
    for line in where.stdout.splitlines():
        if line.startswith(("runtime", "stdlib")):
            assert str(site) in line and str(ROOT) not in line, line
    proc = _run_installed(site, tmp_path, "simulate", "RC.mdl", "--output", "rc.csv", "--quiet")
    assert proc.returncode == 0, proc.stderr
    result = read_csv(tmp_path / "rc.csv")
    assert len(result["time"]) == 201
    for t, v in zip(result["time"], result["C.v"]):
        assert abs(v - math.exp(-t)) < 1e-6  # R*C = 1 s
    proc = _run_installed(site, tmp_path, "fmu", "RC.mdl", "-o", "RC.fmu")
    assert proc.returncode == 0, proc.stderr
    members = zipfile.ZipFile(tmp_path / "RC.fmu").namelist()
    assert "modelDescription.xml" in members and any(m.startswith("binaries/") for m in members)


def test_version_flag_and_bad_flags_exit_1():
    from mdlc import __version__
    proc = mdlc("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"mdlc {__version__}"
    proc = mdlc("version")
    assert proc.returncode == 0 and proc.stdout.startswith(f"mdlc {__version__}\n")
    for line in ("runtime ", "stdlib ", "gcc ", "python "):
        assert line in proc.stdout
    proc = mdlc("check", "--no-such-flag", "x.mdl")
    assert proc.returncode == 1 and "unrecognized arguments: --no-such-flag" in proc.stderr
    proc = mdlc("frobnicate")
    assert proc.returncode == 1 and "invalid choice" in proc.stderr
