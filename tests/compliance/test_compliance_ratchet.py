"""The ratchet: every test of tests/compliance/right.txt still has the right outcome.

Runs only the listed tests (in one worker per core), so that `make test` stays
short; `make compliance` runs the whole suite and adds newly right tests."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import suite_runner as sr  # noqa: E402

run = sr.load_script(HERE / "run.py", "compliance_run")
# the user's simulator cache (read before the test session points MDLC_CACHE at
# a fresh folder): its entries are keyed by content, and reusing them keeps this short
USER_CACHE = os.environ.get("MDLC_CACHE") or str(Path.home() / ".cache" / "mdlc")


def test_right_tests_stay_right():
    if not run.suite_present():
        pytest.skip(f"the compliance suite is not at {run.SUITE}")
    right = run.read_right()
    if not right:
        pytest.skip("tests/compliance/right.txt lists no test yet")
    listed = set(right)
    tests = [t for t in run.discover() if t.name in listed]
    outcomes, _, _ = run.run(tests, cache=USER_CACHE)
    # a timeout on a loaded machine is tried once more, alone
    again = {o.test.name for o in outcomes if o.outcome == "TIMEOUT"}
    if again:
        retried, _, _ = run.run([t for t in tests if t.name in again], jobs=1, cache=USER_CACHE)
        outcomes = [o for o in outcomes if o.test.name not in again] + retried
    lost = run.regressions(outcomes, right)
    assert not lost, (f"{len(lost)} of the {len(right)} tests in tests/compliance/right.txt "
                      "are no longer right:\n" + "\n".join(lost))
