"""The event paths of the FMU core, with a hand-written model (tests/fmu/events/model.c,
the mdlc_model.h event interface): time events in co-simulation (inside DoStep) and
model exchange (nextEventTime), and a state event through an event indicator in model
exchange (fmpy's CVODE root finding) and inside co-simulation steps (the runtime's own
root finding, events.c). Truth: the piecewise exponential solution."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fmu_support import peak_relative

from mdlc import fmu as F

MODEL_C = Path(__file__).resolve().parent / "events" / "model.c"
K, PERIOD, KICK, STOP = 1.0, 0.3, 0.1, 2.0


def exact(times: np.ndarray, state_event: bool) -> np.ndarray:
    """x' = -K x, x(0) = 1; +KICK at multiples of PERIOD; reset to 1 when x reaches 0.5."""
    out = np.empty_like(times)
    t0, x0 = 0.0, 1.0
    events = [PERIOD * m for m in range(1, int(STOP / PERIOD) + 2)]
    i = 0
    for j, t in enumerate(times):
        while True:
            nxt = events[i] if i < len(events) else math.inf
            t_cross = t0 + math.log(x0 / 0.5) / K if state_event and x0 > 0.5 else math.inf
            if min(nxt, t_cross) > t:
                break
            if t_cross < nxt:
                t0, x0 = t_cross, 1.0
            else:
                x0 = x0 * math.exp(-K * (nxt - t0)) + KICK
                t0 = nxt
                i += 1
        out[j] = x0 * math.exp(-K * (t - t0))
    return out


def _build(tmp: Path, fmi: int, state_event: bool, kinds) -> Path:
    variables = [
        F.FmuVariable("x", 0, "Real", "output", "continuous", "calculated", None,
                      description="decaying state", state=0),
        F.FmuVariable("der(x)", 1, "Real", "local", "continuous", "calculated", None,
                      derivative_of=0),
        F.FmuVariable("k", 2, "Real", "parameter", "fixed", "exact", K, unit="1/s",
                      access=2, kind="param"),
        F.FmuVariable("period", 3, "Real", "parameter", "fixed", "exact", PERIOD, unit="s",
                      access=2, kind="param"),
        F.FmuVariable("kick", 4, "Real", "parameter", "fixed", "exact", KICK, access=2,
                      kind="param"),
    ]
    desc = F.FmuDescription(
        model_name="Events", identifier="Events", description="events test",
        guid="{events-test-guid}", n_vars=2, n_params=3, n_states=1, variables=variables,
        state_vrs=[0], derivative_vrs=[1], outputs=[0], initial_unknowns=[0, 1],
        dependencies={0: [0], 1: [0]}, initial_dependencies={0: [], 1: [2]},
        state_nominals=[1.0], has_jacobian=True,
        experiment={"startTime": 0.0, "stopTime": STOP, "tolerance": 1e-8, "stepSize": 0.07},
        source_files=[], n_event_indicators=1 if state_event else 0)
    files = {"model.c": MODEL_C.read_bytes(),
             "fmu_model.c": b"/* the tables are in model.c */\ntypedef int events_unused;\n"}
    files.update(F.support_files(fmi))
    flags = ["-DSTATE_EVENT"] if state_event else []
    return F.assemble(desc, files, tmp / f"Events{fmi}{'s' if state_event else ''}.fmu", fmi,
                      kinds, extra_flags=flags)


@pytest.mark.parametrize("fmi", [2, 3])
def test_time_events_in_co_simulation_and_model_exchange(fmi, tmp_path):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    fmu = _build(tmp_path, fmi, False, ("me", "cs"))
    assert validate_fmu(str(fmu)) == []
    for kind in ("CoSimulation", "ModelExchange"):
        res = simulate_fmu(str(fmu), fmi_type=kind, relative_tolerance=1e-10,
                           output_interval=0.07, output=["x"], record_events=False)
        t = np.asarray(res["time"])
        assert len(t) > 20
        # the kicks happened (a pure decay would be exp(-2) = 0.135 at the end)
        assert res["x"][-1] > 0.2
        assert peak_relative(np.asarray(res["x"]), exact(t, False)) < 1e-6, kind


def test_state_events_in_model_exchange(tmp_path):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    fmu = _build(tmp_path, 2, True, ("me",))
    assert validate_fmu(str(fmu)) == []
    res = simulate_fmu(str(fmu), fmi_type="ModelExchange", relative_tolerance=1e-10,
                       output_interval=0.07, output=["x"], record_events=False)
    t = np.asarray(res["time"])
    x = np.asarray(res["x"])
    assert np.min(x) > 0.49 and np.max(x) <= 1.0 + 1e-9  # reset at 0.5, to 1
    assert peak_relative(x, exact(t, True)) < 1e-5


@pytest.mark.parametrize("fmi", [2, 3])
def test_state_events_in_co_simulation(fmi, tmp_path):
    """DoStep locates the reset x = 0.5 inside the step (steps of 0.07 s are much longer
    than the root tolerance), like the simulator does."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    fmu = _build(tmp_path, fmi, True, ("cs",))
    assert validate_fmu(str(fmu)) == []
    res = simulate_fmu(str(fmu), fmi_type="CoSimulation", output_interval=0.07,
                       output=["x"])
    t = np.asarray(res["time"])
    x = np.asarray(res["x"])
    assert len(t) > 20
    assert np.min(x) > 0.49 and np.max(x) <= 1.0 + 1e-9
    # the model's tolerance is 1e-8; the located event times move x by about that
    assert peak_relative(x, exact(t, True)) < 1e-6
