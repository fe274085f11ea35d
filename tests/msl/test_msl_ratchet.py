"""The ratchet: every MSL example of tests/msl/passing.txt still simulates, and
still matches its reference where it is listed as matching."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "compliance"))
import suite_runner as sr  # noqa: E402

run = sr.load_script(Path(__file__).resolve().parent / "run.py", "msl_run")
# the user's simulator cache (read before the test session points MDLC_CACHE at
# a fresh folder): its entries are keyed by content, and reusing them keeps this short
USER_CACHE = os.environ.get("MDLC_CACHE") or str(Path.home() / ".cache" / "mdlc")


def test_passing_examples_stay_passing():
    if not run.msl_present():
        pytest.skip(f"the MSL is not at {run.MSL}")
    passing = run.read_passing()
    if not passing:
        pytest.skip("tests/msl/passing.txt lists no example yet")
    names = {name for _, name in passing}
    examples = [e for e in run.discover() if e.name in names]
    outcomes, _ = run.run(examples, cache=USER_CACHE)
    # a timeout on a loaded machine is tried once more, alone
    again = {o.example.name for o in outcomes if o.outcome == "TIMEOUT"}
    if again:
        retried, _ = run.run([e for e in examples if e.name in again], jobs=1, cache=USER_CACHE)
        outcomes = [o for o in outcomes if o.example.name not in again] + retried
    lost = run.regressions(outcomes, passing)
    assert not lost, (f"{len(lost)} of the {len(passing)} lines of tests/msl/passing.txt "
                      "no longer hold:\n" + "\n".join(lost))
