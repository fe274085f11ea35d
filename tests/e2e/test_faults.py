"""The simulator under faults: a full disk or a file-size limit, signals during
a wide model's output, a closed pipe, impossible output grids, tolerances out
of range, a solution that blows up, a simulator killed under `mdlc simulate`.
The truth checked: every row in the CSV is whole (as many fields as the
header, a final newline), the messages count the rows the file really holds,
the exit codes are the documented ones, and kept values match the analytic
solution."""
from __future__ import annotations

import math
import os
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT, mdlc

RLC = EXAMPLES / "Electrical" / "RLC.mdl"

BLOW_UP = """model BlowUp "x' = x^2, x(0) = 1: x = 1/(1 - t), infinite at t = 1"
  Real x(start = 1, fixed = true);
equation
  der(x) = x^2;
  annotation(experiment(StopTime = 2, Interval = 0.1));
end BlowUp;
"""

# wide rows (3001 columns, ~55 kB a row), so that a row takes many writes
WIDE = """model Wide
  parameter Integer n = 1500;
  Real x[n](each start = 1, each fixed = true);
equation
  for i in 1:n loop
    der(x[i]) = -1e-3 * i * x[i];
  end for;
  annotation(experiment(StopTime = 1000, Interval = 0.01));
end Wide;
"""


@pytest.fixture(scope="module")
def sims(tmp_path_factory):
    """Simulators built once: {name: path}."""
    d = tmp_path_factory.mktemp("fault-sims")
    out = {}
    for name, src in (("rlc", RLC), ("blow", BLOW_UP), ("wide", WIDE)):
        if isinstance(src, str):
            model = d / f"{name}.mdl"
            model.write_text(src)
            src = model
        proc = mdlc("build", src, "-o", d / name)
        assert proc.returncode == 0, proc.stderr
        out[name] = d / name
    return out


def whole_rows(path: Path) -> int:
    """The number of data rows, asserting that every row is whole."""
    data = path.read_bytes()
    assert data.endswith(b"\n"), f"partial last row: ...{data[-80:]!r}"
    lines = data.decode().splitlines()
    width = lines[0].count(",")
    for i, line in enumerate(lines[1:], 2):
        assert line.count(",") == width, f"row {i} has {line.count(',') + 1} fields"
        for cell in line.split(","):
            float(cell)
    return len(lines) - 1


def held_rows(stderr: str) -> int:
    m = re.search(r"holds the header and (\d+) whole rows?", stderr)
    assert m, stderr
    return int(m.group(1))


# ---------------------------------------------------------------- write failures

def test_a_file_size_limit_stops_the_run_with_whole_rows(sims, tmp_path):
    out = tmp_path / "r.csv"

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))
    proc = subprocess.run([sims["rlc"], "--output", out], preexec_fn=limit,
                          capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr  # not killed by SIGXFSZ
    assert "the file size limit is reached" in proc.stderr
    n = whole_rows(out)
    assert n == held_rows(proc.stderr) and 0 < n < 200
    assert out.stat().st_size <= 20000


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root")
def test_a_full_disk_stops_the_run_with_whole_rows(sims, tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    mount = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", disk],
                           capture_output=True, text=True)
    if mount.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {mount.stderr}")
    try:
        out = disk / "r.csv"
        proc = subprocess.run([sims["rlc"], "--output", out, "--stop-time", "100"],
                              capture_output=True, text=True)
        assert proc.returncode == 2
        assert "the disk is full" in proc.stderr
        n = whole_rows(out)
        assert n == held_rows(proc.stderr) and n > 100
        assert f"keeps the results up to" in proc.stderr
    finally:
        subprocess.run(["umount", disk])


# ---------------------------------------------------------------- signals

@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_wide_output_leaves_whole_rows(sims, tmp_path, sig):
    for attempt, delay in enumerate((0.05, 0.13, 0.21, 0.34)):
        out = tmp_path / f"w{attempt}.csv"
        proc = subprocess.Popen([sims["wide"], "--output", out, "--solver", "rk4"],
                                stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 60
        while (not out.exists() or out.stat().st_size < 200000) and time.time() < deadline:
            time.sleep(0.005)
        time.sleep(delay)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == -sig, err  # it ends by the signal, as without the handler
        assert f"stopped by {signal.Signals(sig).name}" in err
        assert whole_rows(out) == held_rows(err)


def test_a_closed_pipe_ends_the_simulator_quietly(sims):
    proc = subprocess.Popen([sims["wide"], "--output", "-", "--solver", "rk4"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read()
    proc.wait(timeout=60)
    assert first.startswith(b'"time"')
    assert proc.returncode == -signal.SIGPIPE and err == b""


def test_mdlc_simulate_into_a_closed_pipe_exits_quietly(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "compiler"))
    proc = subprocess.Popen([sys.executable, "-m", "mdlc", "simulate", RLC, "--output", "-",
                             "--stop-time", "1000"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env, cwd=tmp_path)
    first = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=300)
    assert first.startswith(b'"time"')
    assert proc.returncode == 141 and "Traceback" not in err and "error" not in err, err


def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(c) for c in path.read_text().split()] if path.exists() else []


def test_mdlc_simulate_names_the_signal_that_killed_the_simulator(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "compiler"))
    out = tmp_path / "r.csv"
    proc = subprocess.Popen([sys.executable, "-m", "mdlc", "simulate", RLC, "--output", out,
                             "--stop-time", "1e6", "--quiet"], stderr=subprocess.PIPE,
                            text=True, env=env, cwd=tmp_path)
    deadline = time.time() + 300
    while not (out.exists() and out.stat().st_size > 1000) and time.time() < deadline:
        time.sleep(0.01)
    kids = _children(proc.pid)
    assert kids, "the simulator did not start"
    os.kill(kids[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert "the simulator was killed by SIGKILL" in err
    assert whole_rows(out) == held_rows(err)


# ---------------------------------------------------------------- impossible grids and tolerances

@pytest.mark.parametrize("flags, words", [
    (["--stop-time", "1e15", "--interval", "1e-4"], "too many"),
    (["--interval", "1e-300"], "too many"),
    (["--start-time", "-1e308", "--stop-time", "1e308"], "too large"),
    (["--start-time", "1e6", "--stop-time", "1000001", "--interval", "1e-11"], "resolution"),
])
def test_an_impossible_output_grid_is_refused(sims, tmp_path, flags, words):
    out = tmp_path / "r.csv"
    # (a timeout: a grid finer than the time resolution used to run forever)
    proc = subprocess.run([sims["rlc"], *flags, "--output", out], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 1 and words in proc.stderr, proc.stderr
    assert not out.exists()


@pytest.mark.parametrize("tol", ["10", "1", "0", "-1e-3"])
def test_a_tolerance_outside_0_1_is_refused(sims, tmp_path, tol):
    proc = subprocess.run([sims["rlc"], "--tolerance", tol, "--output", tmp_path / "r.csv"],
                          capture_output=True, text=True)
    assert proc.returncode == 1
    assert "the tolerance must be between 0 and 1" in proc.stderr


@pytest.mark.parametrize("solver", ["auto", "dopri5", "bdf"])
def test_a_tiny_tolerance_fails_without_nan_in_the_message(sims, tmp_path, solver):
    proc = subprocess.run([sims["blow"], "--tolerance", "1e-300", "--solver", solver,
                           "--output", tmp_path / "r.csv"], capture_output=True, text=True)
    assert proc.returncode == 2 and "error" in proc.stderr
    assert "nan" not in proc.stderr.lower(), proc.stderr


# ---------------------------------------------------------------- a blow-up

@pytest.mark.parametrize("solver", ["auto", "dopri5", "bdf"])
@pytest.mark.parametrize("interval", ["0.1", "0.5", "0.002"])
def test_a_blow_up_keeps_only_rows_that_match_the_solution(sims, tmp_path, solver, interval):
    out = tmp_path / "r.csv"
    proc = subprocess.run([sims["blow"], "--solver", solver, "--interval", interval,
                           "--output", out], capture_output=True, text=True)
    assert proc.returncode == 2
    m = re.search(r"step size too small \(h=[^)]*\) at t=([0-9.e+-]+)", proc.stderr)
    assert m and abs(float(m.group(1)) - 1.0) < 1e-4, proc.stderr
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    assert rows
    for t, x, dx in rows:
        t, x = float(t), float(x)
        assert t < 1, f"a row at t={t}, x={x}: at or past the singularity"
        # bdf's global error near the pole is larger: 5% is still far from 1e7
        assert x == pytest.approx(1 / (1 - t), rel=5e-2)
