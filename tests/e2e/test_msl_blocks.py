"""MSL rebuild (Blocks): PID_Controller, a limited PI speed controller with anti-windup
driving an elastic drive train, against Dymola's result. The limiter saturates during
the acceleration phases, so the run crosses the limits (state events) several times."""
from __future__ import annotations

from msl_rebuild import compare_with_msl

from conftest import EXAMPLES, mdlc
from mdlc.resultfile import read_csv


def test_msl_pid_controller_matches_reference(tmp_path):
    compare_with_msl(tmp_path, "Blocks", "PID_Controller")


def test_pid_controller_limiter_saturates_at_events(tmp_path):
    out = tmp_path / "pid.csv"
    proc = mdlc("simulate", EXAMPLES / "Blocks" / "PID_Controller.mdl", "--quiet", "--stats",
                "--output", out)
    assert proc.returncode == 0, proc.stderr
    events = int(next(line.split()[-1] for line in proc.stdout.splitlines() + proc.stderr.splitlines()
                      if line.strip().startswith("state events")))
    assert events >= 4  # into and out of saturation, twice
    y = read_csv(out)["PI.y"]
    assert max(abs(v) for v in y) == 12.0  # held exactly at the limit while saturated
