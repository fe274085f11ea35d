"""Every example model as an FMU (FMI 2.0 and 3.0, ME + CS): fmpy's validator finds no
problem, and fmpy's simulations (ME with CVODE and its own event location, CS with the
FMU's own integrator) match the standalone simulator's CSV within 1e-5 (peak-relative,
every variable). For models with events the comparison pairs the events of both sides
(compare_with_events): every event of the simulator that changes a value is in the FMU
result within EVENT_TOL (ME: the events fmpy recorded; CS: the events the FMU logged),
the values before and after each event match, and between events every output point."""
from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

from fmu_support import (EXAMPLE_MODELS, build, compare_with_events, compiled,  # noqa: F401
                         fmu_dir, model_description, reference_csv)

TOL = 1e-10  # both sides integrate tightly: the comparison tests the FMU, not the solvers
MATCH = 1e-5  # peak-relative: max |fmu - csv| / max |csv| per variable
MAX_POINTS = 400
# MassOnEndStop's gap law limits its damping force with noEvent (kinks, no events): CVODE
# loses accuracy at them, its contact times drift by 2e-6 s over 27 contacts at 1e-10
# (7e-5 s at 1e-8, 1.6e-7 s at 1e-12: converging on the simulator's), so ME runs tighter
ME_TOL = {"MassOnEndStop": 1e-12}
EVENT_TOL = 1e-6  # s per s of the run: both sides locate events far more tightly
EVENT_LOG = re.compile(r"(?:state|time) event at t=([-+0-9.eE]+)")


def _grid(ref, interval: float) -> float:
    """An output interval that is a multiple of the CSV's, with at most MAX_POINTS points."""
    span = ref.time[-1] - ref.time[0]
    k = 1
    while span / (k * interval) > MAX_POINTS:
        k *= 2
    return k * interval


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", EXAMPLE_MODELS, ids=lambda p: p.stem)
def test_example_fmu_validates_and_matches_the_simulator(model, fmi, fmu_dir, monkeypatch):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    import fmpy.sundials
    # fmpy's CVODE allows 500 steps per output interval: the stiff examples (Robertson,
    # Van der Pol) at tolerance 1e-10 need more; the solver is otherwise fmpy's own
    cvode_init = fmpy.sundials.CVodeSolver.__init__
    optional = [p for p in inspect.signature(cvode_init).parameters.values()
                if p.default is not inspect.Parameter.empty]
    assert "maxNumSteps" in [p.name for p in optional]
    monkeypatch.setattr(cvode_init, "__defaults__", tuple(
        200_000 if p.name == "maxNumSteps" else p.default for p in optional))

    fmu = build(model, fmu_dir, fmi=fmi)
    assert validate_fmu(str(fmu)) == []
    md = model_description(fmu)
    events = compiled(model).causal.events  # one event indicator per relation
    assert md.numberOfEventIndicators == (len(events.relations) if events else 0)
    assert md.modelExchange is not None and md.coSimulation is not None
    exp = md.defaultExperiment
    ref = reference_csv(model, fmu_dir, "--tolerance", str(TOL))
    assert float(exp.stopTime) == pytest.approx(ref.time[-1])
    interval = _grid(ref, float(exp.stepSize))
    names = [v.name for v in md.modelVariables
             if v.causality in ("local", "output") and v.variability in ("continuous", "discrete")
             and not v.name.startswith("_eventIndicator[")]
    assert set(names) == set(ref.names), "internal variables: the FMU exposes every CSV column"

    # a signal below 1e-9 of the model's largest one is round-off (a cancelling sum of
    # forces, a ground current): its own peak is no scale for it
    floor = 1e-9 * max(float(np.max(np.abs(ref[n]))) for n in names)
    span = float(ref.time[-1] - ref.time[0])
    worst = {}
    for kind in ("ModelExchange", "CoSimulation"):
        messages: list[str] = []

        def log(*args) -> None:  # (environment, [instance,] status, category, message)
            text = args[-1]
            messages.append(text.decode() if isinstance(text, bytes) else str(text))

        tol = ME_TOL.get(model.stem, TOL) if kind == "ModelExchange" else TOL
        res = simulate_fmu(str(fmu), fmi_type=kind, relative_tolerance=tol,
                           output_interval=interval, output=names, record_events=True,
                           debug_logging=kind == "CoSimulation", logger=log)
        t = np.asarray(res["time"])
        assert t[-1] == pytest.approx(ref.time[-1])
        logged = [float(x) for m in messages for x in EVENT_LOG.findall(m)]
        cmp = compare_with_events(ref, t, {n: res[n] for n in names}, names, floor,
                                  EVENT_TOL * max(1.0, span),
                                  result_events=kind == "ModelExchange", logged_events=logged,
                                  jump_tol=MATCH)
        assert not cmp.problems, f"{kind}: {cmp.problems[:5]}"
        name, err = cmp.worst()
        shift = max((abs(a - b) for a, b in cmp.matched), default=0.0)
        worst[kind] = (name, f"{err:.2g}", f"{len(cmp.matched)} events, max shift {shift:.2g} s")
        assert err <= MATCH, \
            f"{kind}: {name} deviates by {err:.3g} (peak-relative) at t={cmp.at[name]:.12g}"
    print(f"{model.stem} FMI {fmi}: worst ME {worst['ModelExchange']}, "
          f"CS {worst['CoSimulation']}")


@pytest.mark.parametrize("fmi", [2, 3])
def test_default_fmu_exposes_states_derivatives_and_parameters_only(fmi, fmu_dir):
    """Without --internal-variables: states, derivatives, parameters (and outputs)."""
    from fmpy.validation import validate_fmu
    model = [m for m in EXAMPLE_MODELS if m.stem == "RLC"][0]
    fmu = build(model, fmu_dir, fmi=fmi, internal=False)
    assert validate_fmu(str(fmu)) == []
    md = model_description(fmu)
    names = {v.name for v in md.modelVariables}
    assert {"L.i", "C.v", "der(L.i)", "der(C.v)", "R.R", "C.C", "V"} <= names
    assert "R.v" not in names and "source.p.i" not in names
    assert [d.variable.name for d in md.derivatives] == ["der(L.i)", "der(C.v)"]
