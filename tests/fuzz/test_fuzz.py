"""The fuzzer's budget in `make test`: a fixed seed, a few hundred inputs, and
no internal error, hang or crash among them; every user error has a position
(`make fuzz` runs 100 000)."""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import fuzz  # noqa: E402

BUDGET = 300


def test_fuzzed_inputs_never_crash_hang_or_lose_their_position():
    outcomes = fuzz.fuzz(BUDGET, seed=20261225, timeout=60.0)
    bad = [o for o in outcomes if o.kind not in ("ok", "error")]
    assert len(outcomes) == BUDGET
    assert sum(o.kind == "error" for o in outcomes) > BUDGET // 3  # the mutations bite
    assert not bad, fuzz.summary(outcomes)
