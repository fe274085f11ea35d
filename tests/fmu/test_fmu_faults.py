"""FMU misuse through fmpy's low-level API: calls on a freed instance (a second
FreeInstance, DoStep and getters after it) return an error and never crash;
NaN and infinite inputs to setters and states are refused with fmiError and a
logged reason, and leave the instance's values as they were; a serialized FMU
state with a flipped byte is refused, while the intact one still restores."""
from __future__ import annotations

import math
import subprocess
import sys
import textwrap

import pytest

from fmu_support import ROOT, build, extract, fmu_dir, model_description  # noqa: F401

RLC = ROOT / "examples" / "Electrical" / "RLC.mdl"


def _vr(md, name: str) -> int:
    return next(v.valueReference for v in md.modelVariables if v.name == name)


class Log:
    """The messages an instance logs: (status, category, text)."""

    def __init__(self):
        self.lines: list[tuple[int, str, str]] = []

    def fmi2_callbacks(self):
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

        def logger(env, name, status, category, message):
            self.lines.append((status, category.decode(), message.decode()))
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._keep = cb
        return cb

    def fmi3_logger(self):
        def logger(env, status, category, message):
            self.lines.append((status, category.decode(), message.decode()))
        return logger

    def errors(self) -> list[str]:
        return [text for status, cat, text in self.lines if cat == "logStatusError"]


def _instance(fmu, d, md, kind: str, log: Log):
    if md.fmiVersion == "2.0":
        from fmpy.fmi2 import FMU2Model, FMU2Slave
        cls, ident = ((FMU2Slave, md.coSimulation.modelIdentifier) if kind == "cs"
                      else (FMU2Model, md.modelExchange.modelIdentifier))
        inst = cls(guid=md.guid, unzipDirectory=str(d), modelIdentifier=ident, instanceName=kind)
        inst.instantiate(callbacks=log.fmi2_callbacks())
    else:
        from fmpy.fmi3 import FMU3Model, FMU3Slave
        cls, ident = ((FMU3Slave, md.coSimulation.modelIdentifier) if kind == "cs"
                      else (FMU3Model, md.modelExchange.modelIdentifier))
        inst = cls(guid=md.guid, unzipDirectory=str(d), modelIdentifier=ident, instanceName=kind)
        inst.instantiate(logMessage=log.fmi3_logger())
    return inst


def _set_real(inst, md, vr, value):
    if md.fmiVersion == "2.0":
        inst.setReal([vr], [value])
    else:
        inst.setFloat64([vr], [value])


def _get_real(inst, md, vr):
    return (inst.getReal([vr]) if md.fmiVersion == "2.0" else inst.getFloat64([vr]))[0]


def _initialize(inst, md, stop=1.0):
    if md.fmiVersion == "2.0":
        inst.setupExperiment(tolerance=1e-8, startTime=0.0, stopTime=stop)
        inst.enterInitializationMode()
    else:
        inst.enterInitializationMode(tolerance=1e-8, startTime=0.0, stopTime=stop)
    inst.exitInitializationMode()


# ---------------------------------------------------------------- freed instances

USE_AFTER_FREE = """
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
d, = sys.argv[1:]
md = read_model_description(d)
cls = FMU2Slave if md.fmiVersion == "2.0" else FMU3Slave
s = cls(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="s")
s.instantiate()
keep = cls(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
           instanceName="keep")
keep.instantiate()  # a live instance next to the freed one
v2 = md.fmiVersion == "2.0"
if v2:
    s.setupExperiment(startTime=0.0, stopTime=1.0)
    s.enterInitializationMode()
else:
    s.enterInitializationMode(startTime=0.0, stopTime=1.0)
s.exitInitializationMode()
free = s.fmi2FreeInstance if v2 else s.fmi3FreeInstance
free(s.component)
free(s.component)  # a second free
results = []
calls = [
    ("DoStep", lambda: s.doStep(0.0, 0.1)),
    ("GetReal", lambda: s.getReal([0]) if v2 else s.getFloat64([0])),
    ("Terminate", lambda: s.terminate()),
    ("Reset", lambda: s.reset()),
]
for name, call in calls:
    try:
        call()
        results.append(name + ":ok")
    except Exception as e:
        results.append(name + ":" + type(e).__name__)
keep.freeInstance()
print(" ".join(results))
"""


@pytest.mark.parametrize("fmi", [2, 3])
def test_calls_on_a_freed_instance_return_errors(fmi, fmu_dir, tmp_path):
    fmu = build(RLC, fmu_dir, fmi=fmi)
    d = extract(fmu, tmp_path / "x")
    # in a child process: on a crash (a double free aborts) the test sees it as such
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(USE_AFTER_FREE), str(d)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-2000:]}"
    assert proc.stdout.split() == ["DoStep:FMICallException", "GetReal:FMICallException",
                                   "Terminate:FMICallException", "Reset:FMICallException"]


# ---------------------------------------------------------------- NaN and infinite inputs

@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_parameters_are_refused(fmi, bad, fmu_dir, tmp_path):
    fmu = build(RLC, fmu_dir, fmi=fmi)
    md = model_description(fmu)
    d = extract(fmu, tmp_path / "x")
    log = Log()
    s = _instance(fmu, d, md, "cs", log)
    r = _vr(md, "R.R")
    with pytest.raises(Exception):
        _set_real(s, md, r, bad)
    errors = log.errors()
    assert errors and "R.R" in errors[-1] and "finite" in errors[-1]
    s.reset()  # out of the error state: the parameter is its start value
    _initialize(s, md)
    start = next(v.start for v in md.modelVariables if v.name == "R.R")
    assert _get_real(s, md, r) == float(start)
    s.freeInstance()


@pytest.mark.parametrize("fmi", [2, 3])
def test_non_finite_states_are_refused(fmi, fmu_dir, tmp_path):
    from ctypes import c_double
    fmu = build(RLC, fmu_dir, fmi=fmi)
    md = model_description(fmu)
    d = extract(fmu, tmp_path / "x")
    log = Log()
    m = _instance(fmu, d, md, "me", log)
    _initialize(m, md)
    m.enterContinuousTimeMode()
    n = md.numberOfContinuousStates
    assert n == 2
    x = (c_double * n)()
    m.getContinuousStates(x, n)
    with pytest.raises(Exception):
        m.setContinuousStates((c_double * n)(math.nan, math.inf), n)
    errors = log.errors()
    assert errors and "finite" in errors[-1] and "nan" in errors[-1]
    # the states were not taken: they read back as before (getters work in the error state)
    y = (c_double * n)()
    m.getContinuousStates(y, n)
    assert list(x) == list(y)
    # one bad value among good ones is refused too (after a reset out of the error state)
    m.reset()
    _initialize(m, md)
    m.enterContinuousTimeMode()
    with pytest.raises(Exception):
        m.setContinuousStates((c_double * n)(1.0, -math.inf), n)
    assert "-inf" in log.errors()[-1]
    m.getContinuousStates(y, n)
    assert list(y) == list(x)
    m.freeInstance()


# ---------------------------------------------------------------- damaged FMU states

@pytest.mark.parametrize("fmi", [2, 3])
def test_a_damaged_serialized_state_is_refused(fmi, fmu_dir, tmp_path):
    fmu = build(RLC, fmu_dir, fmi=fmi)
    md = model_description(fmu)
    d = extract(fmu, tmp_path / "x")
    log = Log()
    s = _instance(fmu, d, md, "cs", log)
    _initialize(s, md)
    s.doStep(0.0, 0.1)
    state = s.getFMUstate() if fmi == 2 else s.getFMUState()
    blob = s.serializeFMUstate(state) if fmi == 2 else s.serializeFMUState(state)
    cv = _vr(md, "C.v")
    at_save = _get_real(s, md, cv)
    s.doStep(0.1, 0.1)
    deserialize = s.deSerializeFMUstate if fmi == 2 else s.deserializeFMUState
    # every byte position of the state matters: flip one in the header, the values, the end
    for pos in (9, len(blob) // 2, len(blob) - 1):
        damaged = bytearray(blob)
        damaged[pos] ^= 0x10
        with pytest.raises(Exception):
            deserialize(bytes(damaged))
        assert "damaged" in log.errors()[-1] or "not an FMU state" in log.errors()[-1]
        s.reset()
        _initialize(s, md)
    # the intact bytes restore the saved point
    restored = deserialize(blob)
    (s.setFMUstate if fmi == 2 else s.setFMUState)(restored)
    assert _get_real(s, md, cv) == at_save
    s.freeInstance()


@pytest.mark.parametrize("tolerance", [1.0, 10.0, 0.0, -1e-3, math.nan])
def test_a_tolerance_outside_0_1_is_refused_at_setup(tolerance, fmu_dir, tmp_path):
    """fmi2SetupExperiment refuses a tolerance that is no relative error (the
    simulator's --tolerance rule), with a logged reason; a good one is taken."""
    fmu = build(RLC, fmu_dir, fmi=2)
    md = model_description(fmu)
    log = Log()
    s = _instance(fmu, extract(fmu, tmp_path / "x"), md, "cs", log)
    with pytest.raises(Exception):
        s.setupExperiment(tolerance=tolerance, startTime=0.0, stopTime=1.0)
    assert "the tolerance must lie between 0 and 1" in log.errors()[-1]
    s.reset()
    s.setupExperiment(tolerance=1e-6, startTime=0.0, stopTime=1.0)
    s.freeInstance()
