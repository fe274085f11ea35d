"""Every example model as an FMU (FMI 2.0 and 3.0, ME + CS): fmpy's validator finds no
problem, and fmpy's simulations (ME with CVODE, CS with the FMU's own integrator)
match the standalone simulator's CSV within 1e-5 (peak-relative, every variable)."""
from __future__ import annotations

import inspect

import numpy as np
import pytest

from fmu_support import (EXAMPLE_MODELS, build, compiled, fmu_dir,  # noqa: F401
                         model_description, peak_relative, reference_csv, rows_at)

TOL = 1e-10  # both sides integrate tightly: the comparison tests the FMU, not the solvers
MATCH = 1e-5  # peak-relative: max |fmu - csv| / max |csv| per variable
MAX_POINTS = 400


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
    worst = {}
    for kind in ("ModelExchange", "CoSimulation"):
        res = simulate_fmu(str(fmu), fmi_type=kind, relative_tolerance=TOL,
                           output_interval=interval, output=names)
        t = np.asarray(res["time"])
        assert t[-1] == pytest.approx(ref.time[-1])
        idx = rows_at(ref, t)
        errors = {n: peak_relative(np.asarray(res[n]), ref[n][idx], floor) for n in names}
        name, err = max(errors.items(), key=lambda kv: kv[1])
        worst[kind] = (name, err)
        assert err <= MATCH, f"{kind}: {name} deviates by {err:.3g} (peak-relative)"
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
