"""The event paths of the FMU core, with a hand-written model (tests/fmu/events/model.c,
the mdlc_model.h event interface): time events in co-simulation (inside DoStep) and
model exchange (nextEventTime), and a state event through an event indicator in model
exchange (fmpy's CVODE root finding) and inside co-simulation steps (the runtime's own
root finding, events.c). Truth: the piecewise exponential solution."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from fmu_support import EXAMPLES, build, fmu_dir, peak_relative  # noqa: F401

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


# ------------------------------------------------------------------ generated models

def _bouncing_ball_impacts(h0: float, e: float, g: float, v_rest: float) -> list[float]:
    """Impact times of BouncingBall.mdl: t1 = sqrt(2 h0/g), t_{k+1} = t_k + 2 e^k v1/g;
    the first impact slower than v_rest is the last (the ball rests)."""
    v1 = math.sqrt(2 * g * h0)
    times = [math.sqrt(2 * h0 / g)]
    k = 1
    while e ** (k - 1) * v1 >= v_rest:
        times.append(times[-1] + 2 * e ** k * v1 / g)
        k += 1
    return times


@pytest.mark.parametrize("fmi", [2, 3])
def test_bouncing_ball_impacts_in_model_exchange_and_co_simulation(fmi, fmu_dir):
    """fmpy's own event location (ME, CVODE's root finding on the event indicators) and
    DoStep's find the analytic impact times of examples/Events/BouncingBall.mdl."""
    from fmpy import simulate_fmu
    model = EXAMPLES / "Events" / "BouncingBall.mdl"
    text = model.read_text()
    declared = r"parameter Real {}\b(?:\([^)]*\))?\s*=\s*([0-9.eE+-]+)"
    params = {n: float(re.search(declared.format(n), text).group(1))
              for n in ("h0", "e", "g", "vRest")}
    exact_impacts = np.array(_bouncing_ball_impacts(params["h0"], params["e"], params["g"],
                                                    params["vRest"]))
    assert len(exact_impacts) == 29  # the model's parameters: impact 29 is below vRest
    fmu = build(model, fmu_dir, fmi=fmi)

    res = simulate_fmu(str(fmu), fmi_type="ModelExchange", relative_tolerance=1e-10,
                       output_interval=0.016, output=["h", "v", "impacts"])
    t, impacts = np.asarray(res["time"]), np.asarray(res["impacts"])
    counted = np.flatnonzero(np.diff(impacts) > 0)  # row before each impact's "after" row
    assert np.all(t[counted] == t[counted + 1])  # two rows at each impact: before and after
    assert len(counted) == len(exact_impacts) and impacts[-1] == len(exact_impacts)
    assert np.max(np.abs(t[counted] - exact_impacts)) < 1e-6
    v = np.asarray(res["v"])
    assert np.all(v[counted] < 0) and np.all(v[counted + 1] >= 0)  # the reinit happened

    messages: list[str] = []
    res = simulate_fmu(str(fmu), fmi_type="CoSimulation", output_interval=0.016,
                       output=["h", "impacts"], debug_logging=True,
                       logger=lambda *args: messages.append(args[-1].decode()))
    logged = np.array([float(x) for m in messages
                       for x in re.findall(r"state event at t=(\S+)", m)])
    assert res["impacts"][-1] == len(exact_impacts)
    nearest = np.min(np.abs(logged[:, None] - exact_impacts[None, :]), axis=0)
    assert np.max(nearest) < 1e-6


SWITCH_AT_START = """
model SwitchAtStart "two relations exactly at their switching point at the start"
  Real x(start = 0, fixed = true);
  Real y(start = 0, fixed = true);
  Boolean neg "x < 0: false at the start, true as soon as x falls";
  Boolean nonpos "y <= 0: true at the start, false as soon as y rises";
equation
  der(x) = -1;
  der(y) = 1;
  neg = x < 0;
  nonpos = y <= 0;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end SwitchAtStart;
"""


def _switch_at_start_fmu(tmp_path: Path, fmi: int) -> Path:
    from mdlc.driver import compile_model, load
    from mdlc.fmu import build_fmu
    source = tmp_path / "SwitchAtStart.mdl"
    source.write_text(SWITCH_AT_START)
    return build_fmu(compile_model(load(str(source))), tmp_path / f"SwitchAtStart{fmi}.fmu",
                     fmi=fmi, kinds=("me",), internal=True)


@pytest.mark.parametrize("fmi", [2, 3])
def test_event_indicator_exactly_zero_keeps_its_relation_side(fmi, tmp_path):
    """An event indicator that is exactly 0 (here at the start; in general where the
    importer's root finder lands on the zero) reports the side its relation holds, so the
    root finder sees the crossing right after it: x < 0 switches on, y <= 0 off. (At 0
    itself CVODE would ignore the indicator until it is nonzero and miss the crossing.)"""
    from fmpy import simulate_fmu
    fmu = _switch_at_start_fmu(tmp_path, fmi)
    res = simulate_fmu(str(fmu), fmi_type="ModelExchange", relative_tolerance=1e-10,
                       output_interval=0.1, output=["x", "y", "neg", "nonpos"])
    t = np.asarray(res["time"])
    later = t > 1e-9
    assert np.allclose(res["x"], -t) and np.allclose(res["y"], t)
    assert not res["neg"][0] and res["nonpos"][0]
    assert np.all(res["neg"][later]) and not np.any(res["nonpos"][later])
    events = t[:-1][np.diff(t) == 0]
    assert len(events) >= 1 and np.all(events < 1e-9)  # right after the start


def test_relation_switched_unseen_is_a_step_event(tmp_path):
    """When the states jump across a relation's switching point without a root the
    importer could locate (here: set directly), CompletedIntegratorStep asks for an event,
    and the event iteration then switches the relation."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model
    fmu = _switch_at_start_fmu(tmp_path, 2)
    md = read_model_description(str(fmu))
    assert md.modelExchange.needsCompletedIntegratorStep
    vr = {v.name: v.valueReference for v in md.modelVariables}
    inst = FMU2Model(guid=md.guid, unzipDirectory=extract(str(fmu)),
                     modelIdentifier=md.modelExchange.modelIdentifier, instanceName="probe")
    inst.instantiate()
    inst.setupExperiment(startTime=0.0)
    inst.enterInitializationMode()
    inst.exitInitializationMode()
    inst.newDiscreteStates()
    inst.enterContinuousTimeMode()
    assert inst.getBoolean([vr["neg"]]) == [False]
    inst.setTime(0.5)
    inst.setContinuousStates(np.array([-0.5, 0.5]).ctypes.data_as(
        __import__("ctypes").POINTER(__import__("ctypes").c_double)), 2)
    enter, terminate = inst.completedIntegratorStep()
    assert enter and not terminate
    inst.enterEventMode()
    inst.newDiscreteStates()
    assert inst.getBoolean([vr["neg"], vr["nonpos"]]) == [True, False]
    inst.terminate()
    inst.freeInstance()
