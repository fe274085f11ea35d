"""FMU behaviour through fmpy's low-level API: instances side by side, parameters and
start values, FMU states, directional derivatives against finite differences, the
ModelStructure against the numeric Jacobian, rebuilding from sources/, the CLI,
per-instance logging, initial equations, outputs and non-Real parameters."""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_support import (EXAMPLE_MODELS, ROOT, build, compiled, extract, fmu_dir,  # noqa: F401
                         model_description, peak_relative, reference_csv, rows_at)

RLC = ROOT / "examples" / "Electrical" / "RLC.mdl"
TOL = 1e-10


def _vr(md, name: str) -> int:
    return next(v.valueReference for v in md.modelVariables if v.name == name)


def _slave(fmu: Path, unzipdir: Path, md, name: str):
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave
    cls = FMU2Slave if md.fmiVersion == "2.0" else FMU3Slave
    s = cls(guid=md.guid, unzipDirectory=str(unzipdir),
            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    return s


def _model(unzipdir: Path, md, name: str):
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model
    cls = FMU2Model if md.fmiVersion == "2.0" else FMU3Model
    m = cls(guid=md.guid, unzipDirectory=str(unzipdir),
            modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
    m.instantiate()
    return m


def _initialize(inst, md, params: dict[int, float], stop: float, tol: float = TOL):
    if md.fmiVersion == "2.0":
        inst.setupExperiment(tolerance=tol, startTime=0.0, stopTime=stop)
        for vr, value in params.items():
            inst.setReal([vr], [value])
        inst.enterInitializationMode()
    else:
        for vr, value in params.items():
            inst.setFloat64([vr], [value])
        inst.enterInitializationMode(tolerance=tol, startTime=0.0, stopTime=stop)
    inst.exitInitializationMode()


def _interface_attr(fmu: Path, element: str, attr: str) -> str | None:
    """An attribute of <ModelExchange> / <CoSimulation>, read from the XML itself."""
    import xml.etree.ElementTree as ET
    with zipfile.ZipFile(fmu) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    node = root.find(element)
    return None if node is None else node.get(attr)


def _provides_dd(fmu: Path, fmi: int) -> bool:
    attr = "providesDirectionalDerivative" if fmi == 2 else "providesDirectionalDerivatives"
    values = {_interface_attr(fmu, e, attr) for e in ("ModelExchange", "CoSimulation")}
    assert len(values) == 1
    return values.pop() == "true"


def _get(inst, md, vrs: list[int]) -> np.ndarray:
    return np.array(inst.getReal(vrs) if md.fmiVersion == "2.0" else inst.getFloat64(vrs))


def _carray(x):
    from ctypes import c_double
    a = (c_double * max(len(x), 1))()
    a[:len(x)] = [float(v) for v in x]
    return a


def _set_x(m, x):
    m.setContinuousStates(_carray(x), len(x))


def _get_x(m, nx: int) -> np.ndarray:
    a = _carray([0.0] * nx)
    m.getContinuousStates(a, nx)
    return np.array(a[:nx])


def _get_dx(m, md, nx: int) -> np.ndarray:
    a = _carray([0.0] * nx)
    if md.fmiVersion == "2.0":
        m.getDerivatives(a, nx)
    else:
        m.getContinuousStateDerivatives(a, nx)
    return np.array(a[:nx])


# ---------------------------------------------------------------- several instances

@pytest.mark.parametrize("fmi", [2, 3])
def test_two_cs_instances_side_by_side_equal_separate_runs(fmi, fmu_dir, tmp_path):
    fmu = build(RLC, fmu_dir, fmi=fmi)
    md = model_description(fmu)
    d = extract(fmu, tmp_path / "x")
    rr, cv, li = _vr(md, "R.R"), _vr(md, "C.v"), _vr(md, "L.i")
    dt, stop = 1e-3, 0.2
    n = round(stop / dt)

    def run(instances, params):
        for inst, p in zip(instances, params):
            _initialize(inst, md, p, stop)
        traces = [[] for _ in instances]
        t = 0.0
        for k in range(n):
            t_next = (k + 1) * dt
            for inst, trace in zip(instances, traces):
                inst.doStep(currentCommunicationPoint=t, communicationStepSize=t_next - t)
                trace.append(_get(inst, md, [cv, li]))
            t = t_next
        for inst in instances:
            if fmi == 3:  # the independent variable is readable by its value reference
                assert inst.getFloat64([_vr(md, "time")])[0] == pytest.approx(stop)
            inst.terminate()
            inst.freeInstance()
        return [np.array(tr) for tr in traces]

    alone_a, = run([_slave(fmu, d, md, "a")], [{rr: 10.0}])
    alone_b, = run([_slave(fmu, d, md, "b")], [{rr: 20.0}])
    both = run([_slave(fmu, d, md, "a2"), _slave(fmu, d, md, "b2")], [{rr: 10.0}, {rr: 20.0}])
    assert np.array_equal(both[0], alone_a) and np.array_equal(both[1], alone_b)
    assert np.max(np.abs(alone_a - alone_b)) > 1e-3  # the parameter matters
    # and each equals the standalone simulator with that parameter
    ref = reference_csv(RLC, fmu_dir, "--tolerance", str(TOL), "--param", "R.R=20",
                        "--interval", str(dt))
    assert peak_relative(alone_b[:, 0], ref["C.v"][1:]) < 1e-9


@pytest.mark.parametrize("fmi", [2, 3])
def test_two_me_instances_interleaved_equal_separate_runs(fmi, fmu_dir, tmp_path):
    """An RK4 loop over two model-exchange instances, alternating calls."""
    fmu = build(RLC, fmu_dir, fmi=fmi)
    md = model_description(fmu)
    d = extract(fmu, tmp_path / "x")
    rr = _vr(md, "R.R")
    nx = len(md.derivatives)
    h, steps = 1e-4, 500

    def deriv(m, t, x):
        m.setTime(t)
        _set_x(m, x)
        return _get_dx(m, md, nx)

    def start(name, r):
        m = _model(d, md, name)
        _initialize(m, md, {rr: r}, 1.0)
        if fmi == 2:
            m.newDiscreteStates()
        else:
            m.updateDiscreteStates()
        m.enterContinuousTimeMode()
        return m, _get_x(m, nx)

    def run(ms):
        xs = [x for _, x in ms]
        t = 0.0
        for _ in range(steps):
            for i, (m, _) in enumerate(ms):
                x = xs[i]
                k1 = deriv(m, t, x)
                k2 = deriv(m, t + h / 2, x + h / 2 * k1)
                k3 = deriv(m, t + h / 2, x + h / 2 * k2)
                k4 = deriv(m, t + h, x + h * k3)
                xs[i] = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
        for m, _ in ms:
            m.terminate()
            m.freeInstance()
        return xs

    alone_a = run([start("a", 10.0)])[0]
    alone_b = run([start("b", 25.0)])[0]
    both = run([start("a2", 10.0), start("b2", 25.0)])
    assert np.array_equal(both[0], alone_a) and np.array_equal(both[1], alone_b)
    assert not np.allclose(alone_a, alone_b)


# ---------------------------------------------------------------- parameters and start values

@pytest.mark.parametrize("fmi", [2, 3])
def test_parameters_and_computed_parameters_follow(fmi, fmu_dir):
    """R.R and V set through start values: the result equals the simulator's --param run;
    the computed parameter source.V = V follows."""
    from fmpy import simulate_fmu
    fmu = build(RLC, fmu_dir, fmi=fmi)
    res = simulate_fmu(str(fmu), fmi_type="CoSimulation", start_values={"R.R": 15.0, "V": 2.0},
                       relative_tolerance=TOL, output_interval=1e-3,
                       output=["C.v", "source.V", "source.v"])
    ref = reference_csv(RLC, fmu_dir, "--tolerance", str(TOL), "--param", "R.R=15",
                        "--param", "V=2", "--interval", "1e-3")
    assert peak_relative(res["C.v"], ref["C.v"]) < 1e-9
    assert np.all(res["source.V"] == 2.0)
    with pytest.raises(Exception):  # a computed parameter cannot be set
        simulate_fmu(str(fmu), fmi_type="CoSimulation", start_values={"source.V": 3.0})


@pytest.mark.parametrize("fmi", [2, 3])
def test_state_start_value_is_honoured(fmi, fmu_dir, tmp_path):
    """C.v(start) set through the FMU equals a model file with that start value."""
    from fmpy import simulate_fmu
    fmu = build(RLC, fmu_dir, fmi=fmi)
    variant = tmp_path / "RLC.mdl"
    variant.write_text(RLC.read_text().replace("v(start = 0, fixed = true)",
                                               "v(start = 0.5, fixed = true)"))
    assert "start = 0.5" in variant.read_text()
    ref = reference_csv(variant, tmp_path, "--tolerance", str(TOL), "--interval", "1e-3")
    for kind in ("CoSimulation", "ModelExchange"):
        res = simulate_fmu(str(fmu), fmi_type=kind, start_values={"C.v": 0.5},
                           relative_tolerance=TOL, output_interval=1e-3, output=["C.v", "L.i"])
        assert res["C.v"][0] == 0.5
        idx = rows_at(ref, np.asarray(res["time"]))
        assert peak_relative(res["C.v"], ref["C.v"][idx]) < 1e-6, kind


# ---------------------------------------------------------------- FMU states

@pytest.mark.parametrize("fmi", [2, 3])
def test_fmu_state_get_set_and_serialize(fmi, fmu_dir, tmp_path):
    fmu = build(RLC, fmu_dir, fmi=fmi)
    md = model_description(fmu)
    d = extract(fmu, tmp_path / "x")
    cv = _vr(md, "C.v")
    s = _slave(fmu, d, md, "s")
    _initialize(s, md, {}, 0.2)
    s.doStep(0.0, 0.05)
    if fmi == 2:
        state = s.getFMUstate()
        blob = s.serializeFMUstate(state)
    else:
        state = s.getFMUState()
        blob = s.serializeFMUState(state)
    s.doStep(0.05, 0.05)
    first = _get(s, md, [cv])
    # restore from the deserialized bytes into a second instance, and into the first
    s2 = _slave(fmu, d, md, "s2")
    _initialize(s2, md, {}, 0.2)
    if fmi == 2:
        s2.setFMUstate(s2.deSerializeFMUstate(blob))
        s.setFMUstate(state)
    else:
        s2.setFMUState(s2.deserializeFMUState(blob))
        s.setFMUState(state)
    for inst in (s, s2):
        inst.doStep(0.05, 0.05)
        assert _get(inst, md, [cv])[0] == first[0]  # the same continuation, bit for bit
        inst.terminate()
        inst.freeInstance()


# ---------------------------------------------------------------- directional derivatives

def _jacobian_models():
    out = []
    for m in EXAMPLE_MODELS:
        info = json.loads(compiled(m).sources.info())
        out.append(pytest.param(m, info["jacobian"], id=m.stem))
    return out


def _me_at_random_point(fmu, d, md, seed=1):
    """An ME instance in continuous-time mode at a random (t, x)."""
    m = _model(d, md, "dd")
    _initialize(m, md, {}, float(md.defaultExperiment.stopTime))
    fmi2 = md.fmiVersion == "2.0"
    m.newDiscreteStates() if fmi2 else m.updateDiscreteStates()
    m.enterContinuousTimeMode()
    nx = len(md.derivatives)
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, nx)
    m.setTime(0.37 * float(md.defaultExperiment.stopTime))
    return m, x, nx


def _fd_jacobian(m, md, x):
    nx = len(x)
    J = np.zeros((nx, nx))
    for j in range(nx):
        h = 1e-6 * max(1.0, abs(x[j]))
        cols = []
        for sign in (1, -1):
            xp = x.copy()
            xp[j] += sign * h
            _set_x(m, xp)
            cols.append(_get_dx(m, md, nx))
        J[:, j] = (cols[0] - cols[1]) / (2 * h)
    _set_x(m, x)
    return J


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model,has_jacobian", _jacobian_models())
def test_directional_derivatives_equal_finite_differences(model, has_jacobian, fmi, fmu_dir,
                                                          tmp_path):
    fmu = build(model, fmu_dir, fmi=fmi)
    md = model_description(fmu)
    assert _provides_dd(fmu, fmi) == bool(has_jacobian)
    if fmi == 3:
        assert _interface_attr(fmu, "ModelExchange", "providesAdjointDerivatives") == \
            ("true" if has_jacobian else "false")
    if not has_jacobian:
        pytest.skip("the model has no analytic Jacobian (providesDirectionalDerivative=false)")
    d = extract(fmu, tmp_path / "x")
    m, x, nx = _me_at_random_point(fmu, d, md)
    states = [der.variable.derivative.valueReference for der in md.derivatives]
    ders = [der.variable.valueReference for der in md.derivatives]
    _set_x(m, x)
    J = np.zeros((nx, nx))
    for j in range(nx):
        J[:, j] = m.getDirectionalDerivative(ders, [states[j]], [1.0])
    fd = _fd_jacobian(m, md, x)
    print(f"{model.stem} FMI {fmi}: |J - FD| peak-relative {peak_relative(J, fd):.2e}")
    assert peak_relative(J, fd) < 1e-6
    # a seed over all states at once is J @ seed
    seed = np.linspace(-1.0, 2.0, nx)
    np.testing.assert_allclose(m.getDirectionalDerivative(ders, states, list(seed)), J @ seed,
                               rtol=1e-12, atol=1e-12 * np.max(np.abs(J)))
    if fmi == 3:
        w = np.linspace(0.5, -1.5, nx)
        adj = m.getAdjointDerivative(ders, states, list(w), nSensitivity=nx)
        np.testing.assert_allclose(adj, w @ J, rtol=1e-12, atol=1e-12 * np.max(np.abs(J)))
    # only d der(x) / d x exists: other unknowns are refused with an error, no crash
    with pytest.raises(Exception):
        m.getDirectionalDerivative([states[0]], [states[0]], [1.0])
    m.freeInstance()


@pytest.mark.parametrize("model", EXAMPLE_MODELS, ids=lambda p: p.stem)
def test_model_structure_covers_the_numeric_jacobian(model, fmu_dir, tmp_path):
    """Every nonzero of the finite-difference Jacobian is a declared dependency."""
    fmu = build(model, fmu_dir, fmi=2)
    md = model_description(fmu)
    d = extract(fmu, tmp_path / "x")
    m, x, nx = _me_at_random_point(fmu, d, md, seed=7)
    if nx == 0:  # an algebraic model: nothing to depend on
        assert md.derivatives == []
        m.freeInstance()
        return
    fd = _fd_jacobian(m, md, x)
    m.freeInstance()
    states = [der.variable.derivative for der in md.derivatives]
    scale = max(np.max(np.abs(fd)), 1e-300)
    declared = 0
    for i, der in enumerate(md.derivatives):
        deps = set(der.dependencies)
        declared += len(deps)
        for j, s in enumerate(states):
            if abs(fd[i, j]) > 1e-9 * scale:
                assert s in deps, f"{der.variable.name} depends on {s.name} (not declared)"
    assert declared < nx * nx or nx <= 2  # the structure is sparse, not 'everything'


# ---------------------------------------------------------------- sources/

@pytest.mark.parametrize("fmi", [2, 3])
def test_sources_rebuild_the_binary(fmi, fmu_dir, tmp_path):
    """sources/ alone (with the listed files) rebuilds a working shared object."""
    from fmpy import simulate_fmu
    from fmpy.model_description import read_build_description
    fmu = build(RLC, fmu_dir, fmi=fmi)
    md = model_description(fmu)
    d = extract(fmu, tmp_path / "x")
    if fmi == 3:
        config = read_build_description(str(d))[0]
    else:
        config = md.buildConfigurations[0]
    assert config.modelIdentifier == "RLC"
    files = config.sourceFileSets[0].sourceFiles
    assert "model.c" in files and "fmu_model.c" in files and "cli.c" not in files
    so = next((d / "binaries").rglob("*.so"))
    so.unlink()
    cmd = ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fPIC",
           "-shared", "-Wl,-z,defs", "-I", str(d / "sources"),
           *[str(d / "sources" / f) for f in files], "-lm", "-o", str(so)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rebuilt = simulate_fmu(str(d), fmi_type="CoSimulation", output=["C.v"],
                           relative_tolerance=TOL, output_interval=1e-3)
    original = simulate_fmu(str(fmu), fmi_type="CoSimulation", output=["C.v"],
                            relative_tolerance=TOL, output_interval=1e-3)
    assert np.array_equal(rebuilt["C.v"], original["C.v"])


# ---------------------------------------------------------------- command line

def _mdlc(*args, cwd=None):
    import os
    env = dict(os.environ, PYTHONPATH=str(ROOT / "compiler"))
    return subprocess.run([sys.executable, "-m", "mdlc", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=600)


def test_cli_fmu(tmp_path):
    from fmpy.validation import validate_fmu
    proc = _mdlc("fmu", RLC, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "built RLC.fmu" in proc.stdout
    md = model_description(tmp_path / "RLC.fmu")
    assert md.fmiVersion == "2.0" and md.modelExchange and md.coSimulation
    with zipfile.ZipFile(tmp_path / "RLC.fmu") as zf:
        names = set(zf.namelist())
    assert {"modelDescription.xml", "binaries/linux64/RLC.so", "documentation/index.html",
            "sources/model.c", "sources/fmu_model.c", "sources/fmi2_glue.c",
            "sources/fmi2Functions.h"} <= names
    assert not any(n.endswith("cli.c") for n in names)

    proc = _mdlc("fmu", RLC, "--fmi", "3", "--kind", "cs", "-o", tmp_path / "out" / "r3.fmu")
    assert proc.returncode == 0, proc.stderr
    fmu3 = tmp_path / "out" / "r3.fmu"
    assert validate_fmu(str(fmu3)) == []
    md = model_description(fmu3)
    assert md.fmiVersion == "3.0" and md.coSimulation and md.modelExchange is None
    with zipfile.ZipFile(fmu3) as zf:
        names = set(zf.namelist())
    assert "binaries/x86_64-linux/RLC.so" in names and "sources/buildDescription.xml" in names

    proc = _mdlc("fmu", RLC, "--kind", "me", "-o", tmp_path / "me.fmu")
    assert proc.returncode == 0
    md = model_description(tmp_path / "me.fmu")
    assert md.coSimulation is None and md.modelExchange is not None

    bad = tmp_path / "Bad.mdl"
    bad.write_text("model Bad\n  Real x;\nequation\n  der(x) = -y;\nend Bad;\n")
    proc = _mdlc("fmu", bad, cwd=tmp_path)
    assert proc.returncode == 1 and "error" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "Bad.fmu").exists()


def test_instantiating_the_wrong_interface_kind_fails_cleanly(fmu_dir, tmp_path):
    """An ME-only FMU refuses a co-simulation instance (logged), and vice versa."""
    fmu = build(RLC, fmu_dir, fmi=2, kinds=("me",))
    md = model_description(fmu)
    d = extract(fmu, tmp_path / "x")
    from fmpy.fmi2 import FMU2Slave
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(d),
                  modelIdentifier=md.modelExchange.modelIdentifier, instanceName="cs")
    with pytest.raises(Exception):
        s.instantiate()


# ---------------------------------------------------------------- logging

def test_messages_go_to_the_instance_that_caused_them(fmu_dir, tmp_path):
    from fmpy.fmi2 import (fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                           fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE)
    from fmpy import calloc, free
    fmu = build(RLC, fmu_dir, fmi=2)
    md = model_description(fmu)
    d = extract(fmu, tmp_path / "x")
    logs: dict[str, list] = {"a": [], "b": []}

    def make_callbacks(key):
        def logger(env, name, status, category, message):
            logs[key].append((name.decode(), status, category.decode(), message.decode()))
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        return cb

    from fmpy.fmi2 import FMU2Slave
    insts = {}
    for key in ("a", "b"):
        s = FMU2Slave(guid=md.guid, unzipDirectory=str(d),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"inst-{key}")
        s.instantiate(callbacks=make_callbacks(key))
        insts[key] = s
    _initialize(insts["a"], md, {}, 0.2)
    with pytest.raises(Exception):
        insts["b"].getReal([0])  # not initialized yet
    with pytest.raises(Exception):
        insts["b"].getReal([10**6])
    assert logs["a"] == []
    assert logs["b"] and all(name == "inst-b" and status == 3 and cat == "logStatusError"
                             for name, status, cat, _ in logs["b"])
    assert "fmi2GetReal" in logs["b"][0][3]
    for s in insts.values():
        s.freeInstance()


# ---------------------------------------------------------------- other model shapes

def test_initial_equations_model(fmu_dir):
    """A model with initial equations: states are calculated at initialization, the
    FMU validates and reproduces the simulator."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    model = ROOT / "tests" / "e2e" / "InitialEquation.mdl"
    for fmi in (2, 3):
        fmu = build(model, fmu_dir, fmi=fmi)
        assert validate_fmu(str(fmu)) == []
        md = model_description(fmu)
        states = [der.variable.derivative for der in md.derivatives]
        ref = reference_csv(model, fmu_dir, "--tolerance", str(TOL))
        names = [s.name for s in states]
        for kind in ("ModelExchange", "CoSimulation"):
            res = simulate_fmu(str(fmu), fmi_type=kind, relative_tolerance=TOL, output=names,
                               output_interval=float(md.defaultExperiment.stepSize) * 4)
            idx = rows_at(ref, np.asarray(res["time"]))
            for n in names:
                assert peak_relative(res[n], ref[n][idx]) < 1e-5, (kind, n)


OUTPUT_MODEL = '''model Outputs "Model text <with> & \\"quotes\\" and a unit: \u03a9"
  parameter Integer n = 3 "an integer";
  parameter Boolean flag = true "a boolean";
  parameter Real k(unit = "1/s") = 2 "rate";
  parameter Real k2 = k * n "computed";
  output Real y "an output";
  output Real z;
  Real x(start = 1, fixed = true, unit = "m", nominal = 2);
  Real w(start = 0, fixed = true, unit = "m/s");
equation
  der(x) = -k*x + w;
  der(w) = -x - (if flag then 1 else 0)*w;
  y = 3*x;
  z = k2 * w;
  annotation(experiment(StopTime = 2, Interval = 0.01));
end Outputs;
'''


@pytest.mark.parametrize("fmi", [2, 3])
def test_outputs_integer_boolean_parameters_and_escaping(fmi, fmu_dir, tmp_path):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    model = tmp_path / "Outputs.mdl"
    model.write_text(OUTPUT_MODEL, encoding="utf-8")
    fmu = build(model, fmu_dir / f"out{fmi}", fmi=fmi, internal=False)
    assert validate_fmu(str(fmu)) == []
    md = model_description(fmu)
    assert "<with> &" in md.description and "\u03a9" in md.description
    by = {v.name: v for v in md.modelVariables}
    assert by["y"].causality == "output" and by["z"].causality == "output"
    assert by["n"].type == ("Integer" if fmi == 2 else "Int32")
    assert by["flag"].type == "Boolean"
    assert by["k2"].causality == "calculatedParameter"
    assert float(by["x"].nominal) == 2.0
    units = {u.name for u in md.unitDefinitions}
    assert {"m", "m/s", "m/s2", "1/s"} <= units
    outputs = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    assert outputs == {"y": {"x"}, "z": {"w"}}
    assert not _provides_dd(fmu, fmi)  # outputs exist: only d der(x)/dx would be available
    ref = reference_csv(model, tmp_path, "--tolerance", str(TOL))
    for kind in ("ModelExchange", "CoSimulation"):
        res = simulate_fmu(str(fmu), fmi_type=kind, relative_tolerance=TOL, output_interval=0.04,
                           output=["y", "z", "n", "flag"], start_values={"k": 2.0})
        idx = rows_at(ref, np.asarray(res["time"]))
        assert peak_relative(res["y"], ref["y"][idx]) < 1e-5
        assert peak_relative(res["z"], ref["z"][idx]) < 1e-5
        assert np.all(res["n"] == 3) and np.all(res["flag"])
