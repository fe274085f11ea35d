"""`mdlc fmu`: package a model as an FMI 2.0 or 3.0 FMU (model exchange and/or co-simulation).

    mdlc fmu FILE.mdl [--model NAME] [-o NAME.fmu] [--fmi 2|3] [--kind me|cs|both]
             [--internal-variables]

    from mdlc.fmu import build_fmu
    build_fmu(compilation, Path("RLC.fmu"), fmi=2, kinds=("me", "cs"))

The archive:

    modelDescription.xml
    binaries/linux64/<id>.so         (FMI 2; FMI 3: binaries/x86_64-linux/<id>.so)
    sources/                          the generated model.c and fmu_model.c, the FMI glue
                                      (runtime/fmi), the runtime files they use and the
                                      FMI headers; FMI 3 adds sources/buildDescription.xml
    documentation/index.html          the variable table

The C side is written once (runtime/fmi: fmu_core.c + fmi2_glue.c / fmi3_glue.c)
against the model interface mdlc_model.h. What it needs beyond that interface
(the type and access of each value reference, the state nominals, the event
hooks) is the small fmu_model.c generated here from templates/fmi2/fmu_model.c.j2.

Value references (see runtime/fmi/mdlc_fmu.h): vr = k for v[k] (the model
variables in CSV column order: states, derivatives, the others), n_vars + k for
p[k] (parameters and constants), and n_vars + n_params for `time` (FMI 3's
independent variable). Variables left out of modelDescription.xml (internal
variables unless --internal-variables) keep their number but are rejected by the
FMU.

Causality / variability / initial:

    state            local (output when a top-level output), continuous,
                     exact (fixed) or approx (not fixed) with its start value, settable
                     before initialization ends; calculated when the model has initial
                     equations (the start value is then an equation's input, not a known)
    derivative       local, continuous, calculated, derivative = its state
    top-level output output, continuous, calculated
    other variable   local, continuous, calculated (only with --internal-variables)
    free parameter   parameter, fixed, exact, start = its value
    computed param.  calculatedParameter, fixed, calculated
    structural / constant  local, constant, exact

ModelStructure dependencies are the symbolic incidence through the causal blocks:
each variable depends on the union of what the variables in its block's equations
depend on (for ME/CS unknowns: the states; for initial unknowns: the free
parameters and exact states), so they are a superset of the Jacobian's sparsity.

Co-simulation integrates with the simulator's default method (auto: bdf from the first
DoStep when the model is stiff over the run to the stop time, else dopri5 and bdf once the
model turns out stiff), so DoSteps on the simulator's output grid reproduce its CSV.
Directional derivatives come from the analytic state Jacobian (d der(x)/dx); they
are declared only when the model has it and no outputs.

The model has no inputs (the language has none at the top level yet). Events come
from the model's own functions (mdlc_model.h): the event indicators are its zero
crossings (FMI 2 numberOfEventIndicators), variables assigned in when-clauses are
variability="discrete". The compile of the
model-independent sources is cached in $MDLC_CACHE per source text and flags.
"""
from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable, Sequence

from . import __version__
from .ir.causal import Block, CausalModel
from .ir.expr import Var, evaluate, variables
from .ir.source import MdlcError

__all__ = ["FmuDescription", "FmuVariable", "describe", "model_description", "generate_sources",
           "support_files", "assemble", "build_fmu", "register", "run", "xml_escape",
           "parse_unit", "LOG_CATEGORIES"]

KINDS = {"me": ("me",), "cs": ("cs",), "both": ("me", "cs")}

# the names of runtime/fmi/fmu_core.c (mdlc_fmu_log_category_names), in order
LOG_CATEGORIES = [
    ("logEvents", "initialization, mode changes and events (debug logging)"),
    ("logStatusWarning", "warnings"),
    ("logStatusDiscard", "rejected integrator steps and failed iterations (debug logging)"),
    ("logStatusError", "errors"),
]

# every runtime/src file goes into an FMU except these (the simulator's main())
RUNTIME_EXCLUDED = {"cli.c"}
GLUE_SOURCES = {2: ["fmu_core.c", "fmi2_glue.c"], 3: ["fmu_core.c", "fmi3_glue.c"]}
FMI_HEADERS = {2: ["fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"],
               3: ["fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"]}

# -z defs: an unresolved symbol fails the build, not the importer's dlopen
SO_FLAGS = ["-fPIC", "-shared", "-fvisibility=hidden", "-Wl,-z,defs"]

TEMPLATE_DIR = Path(__file__).resolve().parent / "templates"


# ---------------------------------------------------------------- text

_XML_ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&apos;",
                "\t": "&#9;", "\n": "&#10;", "\r": "&#13;"}


def xml_escape(text: Any) -> str:
    """`text` safe inside an XML 1.0 attribute value or element (the only escaping used).

    Characters XML 1.0 cannot represent at all (other C0 controls, U+FFFE/U+FFFF,
    lone surrogates) become '?'.
    """
    s = str(text)
    out = []
    for ch in s:
        rep = _XML_ESCAPES.get(ch)
        if rep is not None:
            out.append(rep)
            continue
        o = ord(ch)
        if o < 0x20 or o in (0xFFFE, 0xFFFF) or 0xD800 <= o <= 0xDFFF:
            out.append("?")
        else:
            out.append(ch)
    return "".join(out)


def _number(x: float) -> str:
    """An xs:double literal that reads back exactly."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "INF" if x > 0 else "-INF"
    r = repr(float(x))
    return r[:-2] if r.endswith(".0") else r


# ---------------------------------------------------------------- units

# SI units as exponents of (kg, m, s, A, K, mol, cd, rad), with factor and offset
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _u(kg=0, m=0, s=0, A=0, K=0, mol=0, cd=0, rad=0, factor=1.0, offset=0.0):
    return ((kg, m, s, A, K, mol, cd, rad), factor, offset)


_UNITS = {
    "1": _u(), "kg": _u(kg=1), "g": _u(kg=1, factor=1e-3), "m": _u(m=1), "s": _u(s=1),
    "A": _u(A=1), "K": _u(K=1), "mol": _u(mol=1), "cd": _u(cd=1), "rad": _u(rad=1),
    "sr": _u(rad=2), "deg": _u(rad=1, factor=math.pi / 180), "degC": _u(K=1, offset=273.15),
    "min": _u(s=1, factor=60.0), "h": _u(s=1, factor=3600.0), "d": _u(s=1, factor=86400.0),
    "Hz": _u(s=-1), "N": _u(kg=1, m=1, s=-2), "Pa": _u(kg=1, m=-1, s=-2),
    "bar": _u(kg=1, m=-1, s=-2, factor=1e5), "J": _u(kg=1, m=2, s=-2), "W": _u(kg=1, m=2, s=-3),
    "C": _u(s=1, A=1), "V": _u(kg=1, m=2, s=-3, A=-1), "F": _u(kg=-1, m=-2, s=4, A=2),
    "Ohm": _u(kg=1, m=2, s=-3, A=-2), "S": _u(kg=-1, m=-2, s=3, A=2),
    "Wb": _u(kg=1, m=2, s=-2, A=-1), "T": _u(kg=1, s=-2, A=-1), "H": _u(kg=1, m=2, s=-2, A=-2),
    "l": _u(m=3, factor=1e-3), "L": _u(m=3, factor=1e-3), "rpm": _u(rad=1, s=-1,
                                                                     factor=math.pi / 30),
}
_PREFIXES = {"Y": 1e24, "Z": 1e21, "E": 1e18, "P": 1e15, "T": 1e12, "G": 1e9, "M": 1e6,
             "k": 1e3, "h": 1e2, "da": 1e1, "d": 1e-1, "c": 1e-2, "m": 1e-3, "u": 1e-6,
             "\u00b5": 1e-6, "n": 1e-9, "p": 1e-12, "f": 1e-15, "a": 1e-18}
_FACTOR = re.compile(r"([A-Za-z\u00b5]+|1)([+-]?\d+)?$")


def _symbol(sym: str):
    if sym in _UNITS:
        return _UNITS[sym]
    for pre in sorted(_PREFIXES, key=len, reverse=True):
        if sym.startswith(pre) and sym[len(pre):] in _UNITS and sym[len(pre):] not in ("1",):
            exps, factor, offset = _UNITS[sym[len(pre):]]
            if offset:
                return None
            return exps, factor * _PREFIXES[pre], 0.0
    return None


def _product(part: str, sign: int, exps: list[int]) -> tuple[float, float] | None:
    """Add the factors of "kg.m2" (times sign) to exps; (factor, offset) or None."""
    factor, offset = 1.0, 0.0
    if not part:
        return None
    for fac in part.split("."):
        mt = _FACTOR.match(fac)
        if mt is None:
            return None
        sym = _symbol(mt.group(1))
        if sym is None:
            return None
        e = int(mt.group(2) or 1) * sign
        sexps, sfactor, soffset = sym
        if soffset:
            if "." in part or e != 1:
                return None  # an offset unit (degC) only stands alone
            offset = soffset
        for k in range(len(_BASE)):
            exps[k] += sexps[k] * e
        factor *= sfactor ** e
    return factor, offset


def parse_unit(text: str):
    """Modelica unit syntax ("V", "m/s2", "kg.m2", "1/s", "(m/s)/s") -> (exponents, factor,
    offset) over (kg, m, s, A, K, mol, cd, rad), or None when not understood."""
    text = text.strip()
    if not text:
        return None
    exps = [0] * len(_BASE)
    if text.startswith("("):
        close = text.find(")")
        inner = parse_unit(text[1:close]) if close > 0 else None
        if inner is None:
            return None
        rest = text[close + 1:].strip()
        exps = list(inner[0])
        factor, offset = inner[1], inner[2]
        if not rest:
            return tuple(exps), factor, offset
        if not rest.startswith("/"):
            return None
        denominators = rest[1:].split("/")
    else:
        parts = text.split("/")
        num = _product(parts[0].strip(), 1, exps)
        if num is None:
            return None
        factor, offset = num
        denominators = parts[1:]
    for part in denominators:
        den = _product(part.strip(), -1, exps)
        if den is None or den[1] or offset:
            return None
        factor *= den[0]
    return tuple(exps), factor, offset


def _base_unit_attrs(unit: str) -> list[tuple[str, str]] | None:
    parsed = parse_unit(unit)
    if parsed is None:
        return None
    exps, factor, offset = parsed
    attrs = [(name, str(e)) for name, e in zip(_BASE, exps) if e != 0]
    if factor != 1.0:
        attrs.append(("factor", _number(factor)))
    if offset != 0.0:
        attrs.append(("offset", _number(offset)))
    return attrs


def _derivative_unit(unit: str) -> str:
    """The unit of der(x) for x in `unit` ("V" -> "V/s", "m/s" -> "m/s2", "1/s2" -> "1/s3")."""
    if not unit:
        return ""
    mt = re.fullmatch(r"(.*)/s(\d*)", unit)
    if mt and "/" not in mt.group(1):
        return f"{mt.group(1)}/s{int(mt.group(2) or 1) + 1}"
    if "/" in unit:
        return f"({unit})/s"  # unusual; parse_unit reads the parenthesized numerator
    return f"{unit}/s"


# ---------------------------------------------------------------- the variables

@dataclass
class FmuVariable:
    name: str
    vr: int
    type: str  # 'Real' | 'Integer' | 'Boolean'
    causality: str
    variability: str
    initial: str | None  # None: no initial attribute (time)
    start: float | None
    description: str = ""
    unit: str = ""
    nominal: float | None = None
    min: float | None = None
    max: float | None = None
    derivative_of: int | None = None  # vr of the state (for der(x))
    access: int = 1  # MDLC_FMU_READ (1) or MDLC_FMU_START (2)
    state: int | None = None  # index in x when this is a state
    kind: str = "var"  # 'var' | 'param' | 'time'


@dataclass
class FmuDescription:
    model_name: str
    identifier: str
    description: str
    guid: str
    n_vars: int
    n_params: int
    n_states: int
    variables: list[FmuVariable]  # the exposed ones, in modelDescription order (FMI 2 index - 1)
    state_vrs: list[int]
    derivative_vrs: list[int]
    outputs: list[int]  # vrs
    initial_unknowns: list[int]  # vrs
    # vr -> the vrs it depends on (ME/CS: states; initialization: exact knowns)
    dependencies: dict[int, list[int]]
    initial_dependencies: dict[int, list[int]]
    state_nominals: list[float]
    has_jacobian: bool
    experiment: dict[str, float]
    source_files: list[str]
    refs: list[tuple[int, int]] = field(default_factory=list)  # (type code, access) per vr
    naming: str = "structured"
    # the model's zero crossings: FMI 2's numberOfEventIndicators; FMI 3 has a Float64
    # variable per indicator, value reference n_vars + n_params + 1 + k (after time)
    n_event_indicators: int = 0
    # per event indicator: (slot of its relation's memory in v, the side of the zero
    # crossing g where the relation is true: -1 for < and <=, +1 for > and >=, 0 for ==
    # and <>); an indicator that is exactly 0 reports the side the relation is on
    indicator_sides: list[tuple[int, int]] = field(default_factory=list)
    # CompletedIntegratorStep does work: assertions, and the step event of a relation
    # that switched where the importer's root finder could not see it
    needs_completed_step: bool = False

    def by_vr(self) -> dict[int, FmuVariable]:
        return {v.vr: v for v in self.variables}


_TYPE_CODES = {"Real": 0, "Integer": 1, "Boolean": 2}


def _top_level(name: str) -> bool:
    """A name of the model itself, not of a component ('y', 'y[2]'; not 'R.v', 'R[3].i')."""
    depth = 0
    for ch in name:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "." and depth == 0:
            return False
    return True


_NAME = re.compile(r"(?:[A-Za-z_][A-Za-z0-9_]*|'(?:[^'\\]|\\.)+')(?:\[\d+(?:,\d+)*\])?")


def _structured_name(name: str) -> bool:
    """The FMI 'structured' variable naming convention."""
    mt = re.fullmatch(r"der\((.*?)(?:,\d+)?\)", name)
    body = mt.group(1) if mt else name
    parts = _split_dotted(body)
    return parts is not None and all(_NAME.fullmatch(p) for p in parts)


def _split_dotted(name: str) -> list[str] | None:
    parts, cur, quoted, depth = [], [], False, 0
    for ch in name:
        if ch == "'" and depth == 0:
            quoted = not quoted
        if ch == "[" and not quoted:
            depth += 1
        if ch == "]" and not quoted:
            depth -= 1
        if ch == "." and not quoted and depth == 0:
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    parts.append("".join(cur))
    return None if quoted or depth else parts


def _identifier(model_name: str) -> str:
    ident = re.sub(r"\W", "_", model_name.split(".")[-1], flags=re.ASCII) or "model"
    return ident if not ident[0].isdigit() else "_" + ident


def _var_name(var: Var) -> str:
    name = var.name
    for _ in range(var.der):
        name = f"der({name})"
    return name


def _finite(x) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def describe(causal: CausalModel, info: dict, internal: bool = False,
             description: str = "") -> FmuDescription:
    """The FMU's variables and structure from the causal model and model_info.json."""
    n_vars, n_params, n_states = len(info["vars"]), len(info["params"]), info["n_states"]
    if [r["name"] for r in info["vars"]] != [_var_name(v) for v, _ in causal.outputs]:
        raise MdlcError("fmu: model_info.json and the causal model disagree on the variables")
    if [r["name"] for r in info["params"]] != [fv.name for fv in causal.parameters]:
        raise MdlcError("fmu: model_info.json and the causal model disagree on the parameters")
    kinds = [r["kind"] for r in info["params"]]
    pvalues = {fv.name: (r["default"] if r["default"] is not None else float("nan"))
               for fv, r in zip(causal.parameters, info["params"])}
    has_initial_blocks = bool(causal.initial_blocks)
    # a state is Var(name, der): x, or der(x) itself when index reduction keeps both
    state_index = {(s.name, s.der): k for k, s in enumerate(causal.states)}
    state_vrs = [s["var_index"] for s in info["states"]]
    der_vrs = [s["der_var_index"] for s in info["states"]]
    der_of = {vd: vs for vs, vd in zip(state_vrs, der_vrs)}

    def lookup(var: Var) -> float:
        if var.der > 0:
            return 0.0
        return pvalues[var.name]

    variables_: list[FmuVariable] = []
    refs: list[tuple[int, int]] = []
    initial_of_state: dict[int, str] = {}
    for k, ((var, fv), row) in enumerate(zip(causal.outputs, info["vars"])):
        name = row["name"]
        vtype = "Real" if var.der else (fv.type if fv.type in _TYPE_CODES else "Real")
        is_state = (var.name, var.der) in state_index
        top = var.der == 0 and _top_level(var.name) and fv.causality == "output"
        causality = "output" if top else "local"
        discrete = vtype != "Real" or getattr(fv, "variability", "") == "discrete"
        variability = "discrete" if discrete and not var.der else "continuous"
        unit = fv.unit
        for _ in range(var.der):
            unit = _derivative_unit(unit)
        if not var.der:
            unit = row["unit"]
        v = FmuVariable(name, k, vtype, causality, variability, "calculated", None,
                        description=row["description"] if not var.der else "", unit=unit)
        if var.der == 0:
            v.nominal = _finite(fv.nominal)
            v.min, v.max = _finite(fv.min), _finite(fv.max)
        if is_state:
            s = causal.states[state_index[(var.name, var.der)]]
            v.state = state_index[(var.name, var.der)]
            start = None
            try:
                start = float(evaluate(s.start, lookup))
            except (KeyError, ValueError, ZeroDivisionError, OverflowError, TypeError):
                start = None
            if not has_initial_blocks and start is not None and math.isfinite(start):
                v.initial = "exact" if s.fixed else "approx"
                v.start = start
                v.access = 2
            initial_of_state[k] = v.initial
        v.derivative_of = der_of.get(k)
        exposed = is_state or k in der_of or top or internal
        if exposed:
            variables_.append(v)
        refs.append((_TYPE_CODES[vtype], v.access if exposed else 0))

    for j, (fv, row, kind) in enumerate(zip(causal.parameters, info["params"], kinds)):
        vtype = fv.type if fv.type in _TYPE_CODES else "Real"
        value = row["default"] if row["default"] is not None else float("nan")
        if kind == "MDLC_PARAM_FREE":
            p = FmuVariable(fv.name, n_vars + j, vtype, "parameter", "fixed", "exact", value,
                            access=2, kind="param")
        elif kind == "MDLC_PARAM_COMPUTED":
            p = FmuVariable(fv.name, n_vars + j, vtype, "calculatedParameter", "fixed",
                            "calculated", None, kind="param")
        else:
            p = FmuVariable(fv.name, n_vars + j, vtype, "local", "constant", "exact", value,
                            kind="param")
        p.description, p.unit = row["description"], row["unit"] if vtype == "Real" else ""
        p.min, p.max, p.nominal = _finite(fv.min), _finite(fv.max), _finite(fv.nominal)
        variables_.append(p)
        refs.append((_TYPE_CODES[vtype], p.access))

    by_vr = {v.vr: v for v in variables_}
    position = {v.vr: k for k, v in enumerate(variables_)}
    ode_deps = _ode_dependencies(causal, info)
    kind_of_param = {fv.name: kind for fv, kind in zip(causal.parameters, kinds)}
    param_vr = {fv.name: n_vars + j for j, fv in enumerate(causal.parameters)}
    pdeps = _parameter_dependencies(causal, kind_of_param)
    exact_states = {k for k, init in initial_of_state.items() if init == "exact"}
    state_init = _state_initial_dependencies(causal, info, pdeps, exact_states, has_initial_blocks)

    def me_deps(vr: int) -> list[int]:
        return sorted(state_vrs[n] for kind, n in ode_deps[vr] if kind == "x")

    def init_deps(vr: int) -> list[int]:
        out: set[int] = set()
        for kind, n in ode_deps[vr]:
            if kind == "x":
                out |= state_init[state_vrs[n]]
            else:
                out |= {param_vr[q] for q in pdeps[n]}
        return sorted(out)

    outputs = [v.vr for v in variables_ if v.causality == "output"]
    dependencies = {vr: me_deps(vr) for vr in outputs + der_vrs}
    initial_unknowns = sorted(
        {v.vr for v in variables_ if v.causality == "output" and v.initial != "exact"}
        | {v.vr for v in variables_ if v.causality == "calculatedParameter"}
        | {vr for vr in state_vrs + der_vrs if by_vr[vr].initial != "exact"},
        key=position.__getitem__)
    initial_dependencies: dict[int, list[int]] = {}
    for vr in initial_unknowns:
        v = by_vr[vr]
        if v.kind == "param":
            initial_dependencies[vr] = sorted(param_vr[q] for q in pdeps[v.name])
        elif v.state is not None:
            initial_dependencies[vr] = sorted(state_init[vr])
        else:
            initial_dependencies[vr] = init_deps(vr)

    exp = causal.experiment
    interval = exp.interval if exp.interval is not None else (exp.stop_time - exp.start_time) / 500
    naming = "structured" if all(_structured_name(v.name) for v in variables_) else "flat"
    nominals = []
    for vr in state_vrs:
        nom = by_vr[vr].nominal
        nominals.append(nom if nom is not None and nom > 0 else 1.0)
    return FmuDescription(
        model_name=causal.name, identifier=_identifier(causal.name),
        description=description, guid=info["guid"], n_vars=n_vars,
        n_params=n_params, n_states=n_states, variables=variables_, state_vrs=state_vrs,
        derivative_vrs=der_vrs, outputs=outputs, initial_unknowns=initial_unknowns,
        dependencies=dependencies, initial_dependencies=initial_dependencies,
        state_nominals=nominals, has_jacobian=bool(info["jacobian"]),
        experiment={"startTime": exp.start_time, "stopTime": exp.stop_time,
                    "tolerance": exp.tolerance, "stepSize": interval},
        source_files=list(causal.source_files), refs=refs, naming=naming,
        n_event_indicators=_event_indicator_count(causal, info),
        indicator_sides=_indicator_sides(causal, info),
        needs_completed_step=_needs_completed_step(causal))


def _event_indicator_count(causal: CausalModel, info: dict) -> int:
    """The model's zero crossings (one per relation of its event info; model_info.json's
    count when the code generator wrote one)."""
    if "n_zero_crossings" in info:
        return int(info["n_zero_crossings"])
    events = getattr(causal, "events", None)
    return len(events.relations) if events is not None else 0


def _needs_completed_step(causal: CausalModel) -> bool:
    events = getattr(causal, "events", None)
    return events is not None and bool(events.relations or events.assertions)


_TRUE_SIDE = {"<": -1, "<=": -1, ">": 1, ">=": 1}


def _indicator_sides(causal: CausalModel, info: dict) -> list[tuple[int, int]]:
    """(memory slot in v, side where true) of each relation's zero crossing: the core
    keeps an indicator that is exactly 0 on the side its relation's value belongs to, so
    an importer's root finder stops only where the relation has really switched."""
    from .ir.events import relation_memory
    events = getattr(causal, "events", None)
    if events is None or _event_indicator_count(causal, info) != len(events.relations):
        return []
    memory = list(info.get("memory", getattr(causal, "memory", [])))
    n_vars = len(info["vars"])
    sides = []
    for k, rel in enumerate(events.relations):
        name = relation_memory(k)
        slot = n_vars + memory.index(name) if name in memory else -1
        sides.append((slot, _TRUE_SIDE.get(rel.op, 0) if slot >= 0 else 0))
    return sides


def _class_description(compilation) -> str:
    """The description string of the compiled model's class ("" when not found)."""
    main = getattr(compilation, "main", None)
    if main is None:
        return ""
    parts = compilation.model_name.split(".")
    within = list(main.within or ())
    if parts[:len(within)] == within:
        parts = parts[len(within):]
    classes = main.classes
    cd = None
    for part in parts:
        cd = next((c for c in classes if c.name == part), None)
        if cd is None:
            return ""
        classes = cd.classes
    return cd.description if cd is not None else ""


# ---------------------------------------------------------------- dependencies

Known = tuple[str, Any]  # ('x', state index) or ('p', parameter name)


def _block_reads(block: Block) -> set[Var]:
    if block.solution is not None and len(block.unknowns) == 1:
        reads = variables(block.solution)
    else:
        reads = set()
        for eq in block.equations:
            reads |= variables(eq.lhs) | variables(eq.rhs)
    return {v for v in reads if v not in block.unknowns}


def _ode_dependencies(causal: CausalModel, info: dict) -> list[frozenset[Known]]:
    """For each v slot: the states and parameters it depends on in (t, x, p) -> v."""
    params = {fv.name for fv in causal.parameters}
    deps: dict[tuple[str, int], frozenset[Known]] = {
        (s.name, s.der): frozenset({("x", k)}) for k, s in enumerate(causal.states)}
    everything = frozenset({("x", k) for k in range(len(causal.states))}
                           | {("p", p) for p in params})
    for block in causal.blocks:
        d: set[Known] = set()
        for var in _block_reads(block):
            if var.name in params and var.der == 0:
                d.add(("p", var.name))
            elif var.name in params:
                continue  # der(parameter) = 0
            else:
                d |= deps.get((var.name, var.der), everything)
        fd = frozenset(d)
        for u in block.unknowns:
            deps[(u.name, u.der)] = fd
    return [deps.get((var.name, var.der), everything) for var, _ in causal.outputs]


def _parameter_dependencies(causal: CausalModel, kinds: dict[str, str]) -> dict[str, set[str]]:
    """For each parameter: the free parameters its value follows (through bindings)."""
    out: dict[str, set[str]] = {}
    for fv in causal.parameters:  # binding order: dependencies first
        kind = kinds[fv.name]
        if kind == "MDLC_PARAM_FREE":
            out[fv.name] = {fv.name}
        elif kind == "MDLC_PARAM_COMPUTED" and fv.binding is not None:
            d: set[str] = set()
            for var in variables(fv.binding):
                d |= out.get(var.name, set())
            out[fv.name] = d
        else:
            out[fv.name] = set()
    return out


def _state_initial_dependencies(causal: CausalModel, info: dict, pdeps: dict[str, set[str]],
                                exact_states: set[int], has_initial_blocks: bool
                                ) -> dict[int, set[int]]:
    """For each state vr: the initialization knowns (free parameters, exact states) its
    initial value depends on."""
    n_vars = len(info["vars"])
    param_vr = {fv.name: n_vars + j for j, fv in enumerate(causal.parameters)}
    state_vrs = [s["var_index"] for s in info["states"]]
    everything = set(param_vr[p] for p, d in pdeps.items() if p in d) | set(exact_states)

    def of_expr(e) -> set[int]:
        out: set[int] = set()
        for var in variables(e):
            if var.name in pdeps:
                out |= {param_vr[q] for q in pdeps[var.name]}
        return out

    result: dict[int, set[int]] = {}
    if not has_initial_blocks:
        for s, vr in zip(causal.states, state_vrs):
            result[vr] = {vr} if vr in exact_states else of_expr(s.start)
        return result
    unknown = set(causal.initial_unknown_states)  # their texts: 'x', 'der(x)'
    values: dict[tuple[str, int], set[int]] = {}
    for s in causal.states:
        if _var_name(Var(s.name, s.der)) not in unknown:
            values[(s.name, s.der)] = of_expr(s.start)
    for block in causal.initial_blocks:
        d: set[int] = set()
        for var in _block_reads(block):
            if var.name in pdeps:
                if var.der == 0:
                    d |= {param_vr[q] for q in pdeps[var.name]}
            else:
                d |= values.get((var.name, var.der), everything)
        for u in block.unknowns:
            values[(u.name, u.der)] = d
    for s, vr in zip(causal.states, state_vrs):
        result[vr] = set(values.get((s.name, s.der), everything))
    return result


# ---------------------------------------------------------------- rendering

@lru_cache(maxsize=1)
def _environment():
    from .codegen.render import template_environment
    env = template_environment(TEMPLATE_DIR)
    env.filters["xml"] = xml_escape
    return env


def _render(template: str, **context: Any) -> str:
    return _environment().get_template(template).render(**context)


def _attrs(pairs: Iterable[tuple[str, Any]]) -> list[tuple[str, str]]:
    """Attribute (name, text) pairs, dropping None values; numbers as xs:double / xs:int."""
    out = []
    for name, value in pairs:
        if value is None:
            continue
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, float):
            text = _number(value)
        else:
            text = str(value)
        out.append((name, text))
    return out


def _start_text(v: FmuVariable) -> str | None:
    if v.start is None:
        return None
    if v.type == "Boolean":
        return "true" if v.start != 0 else "false"
    if v.type == "Integer":
        return str(int(round(v.start))) if math.isfinite(v.start) else "0"
    return _number(v.start)


def _capabilities(desc: FmuDescription, fmi: int, kind: str) -> list[tuple[str, str]]:
    dd = provides_directional_derivatives(desc)
    common: list[tuple[str, Any]] = [("modelIdentifier", desc.identifier)]
    if fmi == 2:
        common += [("canGetAndSetFMUstate", True), ("canSerializeFMUstate", True),
                   ("providesDirectionalDerivative", dd)]
        if kind == "me":
            common += [("completedIntegratorStepNotNeeded", not desc.needs_completed_step)]
        else:
            common += [("canHandleVariableCommunicationStepSize", True),
                       ("maxOutputDerivativeOrder", 0)]
    else:
        common += [("canGetAndSetFMUState", True), ("canSerializeFMUState", True),
                   ("providesDirectionalDerivatives", dd), ("providesAdjointDerivatives", dd)]
        if kind == "me":
            common += [("needsCompletedIntegratorStep", desc.needs_completed_step)]
        else:
            common += [("canHandleVariableCommunicationStepSize", True),
                       ("maxOutputDerivativeOrder", 0), ("hasEventMode", False)]
    return _attrs(common)


def provides_directional_derivatives(desc: FmuDescription) -> bool:
    """Only d der(x)/dx exists analytically; claim the capability when that covers every
    continuous-time unknown (no outputs) and the model has an analytic Jacobian."""
    return desc.has_jacobian and not desc.outputs


def model_description(desc: FmuDescription, fmi: int = 2, kinds: Sequence[str] = ("me", "cs"),
                      c_files: Sequence[str] = (), timestamp: str | None = None) -> str:
    """modelDescription.xml for FMI `fmi` (2 or 3)."""
    if fmi not in (2, 3):
        raise MdlcError(f"fmu: FMI version {fmi} is not supported (2 or 3)")
    stamp = timestamp or _timestamp()
    units = sorted({v.unit for v in desc.variables if v.unit and v.type == "Real"})
    unit_rows = [{"name": u, "base": _base_unit_attrs(u)} for u in units]
    index = {v.vr: k + 1 for k, v in enumerate(desc.variables)}  # FMI 2 index (1-based)
    time_vr = desc.n_vars + desc.n_params
    header: list[tuple[str, Any]] = [
        ("fmiVersion", "2.0" if fmi == 2 else "3.0"), ("modelName", desc.model_name),
        ("guid" if fmi == 2 else "instantiationToken", desc.guid),
        ("description", desc.description or None),
        ("generationTool", f"mdlc {__version__}"), ("generationDateAndTime", stamp),
        ("variableNamingConvention", desc.naming)]
    if fmi == 2:
        header.append(("numberOfEventIndicators", desc.n_event_indicators))
    interfaces = []
    for kind in ("me", "cs"):
        if kind in kinds:
            interfaces.append({
                "element": "ModelExchange" if kind == "me" else "CoSimulation",
                "attrs": _capabilities(desc, fmi, kind)})
    experiment = _attrs((k, float(v)) for k, v in desc.experiment.items())

    rows = []
    if fmi == 3:
        rows.append({"element": "Float64", "attrs": _attrs([
            ("name", "time"), ("valueReference", time_vr),
            ("description", "Simulation time"), ("causality", "independent"),
            ("variability", "continuous")]), "type_attrs": []})
    for v in desc.variables:
        main = [("name", v.name), ("valueReference", v.vr),
                ("description", v.description or None), ("causality", v.causality),
                ("variability", v.variability), ("initial", v.initial)]
        typed: list[tuple[str, Any]] = []
        if v.type == "Real":
            typed += [("unit", v.unit or None), ("min", v.min), ("max", v.max),
                      ("nominal", v.nominal)]
        elif v.type == "Integer":
            typed += [("min", None if v.min is None else int(v.min)),
                      ("max", None if v.max is None else int(v.max))]
        typed.append(("start", _start_text(v)))
        if v.derivative_of is not None:
            typed.append(("derivative", index[v.derivative_of] if fmi == 2 else v.derivative_of))
        if fmi == 2:
            rows.append({"name_attrs": _attrs(main), "type": v.type,
                         "type_attrs": _attrs(typed), "index": index[v.vr]})
        else:
            element = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}[v.type]
            rows.append({"element": element, "attrs": _attrs(main + typed)})

    # FMI 3: event indicator k is a variable, value reference time + 1 + k
    indicator_vrs = [time_vr + 1 + k for k in range(desc.n_event_indicators)] if fmi == 3 else []
    for k, vr in enumerate(indicator_vrs):
        rows.append({"element": "Float64", "attrs": _attrs([
            ("name", f"_eventIndicator[{k + 1}]"), ("valueReference", vr),
            ("description", "event indicator (zero crossing) of the model"),
            ("causality", "local"), ("variability", "continuous"),
            ("initial", "calculated")])})

    def ref(vr: int) -> int:
        return index[vr] if fmi == 2 else vr

    def unknown(vr: int, deps: list[int]) -> dict[str, Any]:
        return {"ref": ref(vr), "dependencies": " ".join(str(ref(d)) for d in deps)}

    structure = {
        "outputs": [unknown(vr, desc.dependencies[vr]) for vr in desc.outputs],
        "derivatives": [unknown(vr, desc.dependencies[vr]) for vr in desc.derivative_vrs],
        "initial_unknowns": [unknown(vr, desc.initial_dependencies[vr])
                             for vr in desc.initial_unknowns],
        "event_indicators": indicator_vrs,
    }
    if fmi == 2:
        structure["initial_unknowns"].sort(key=lambda u: u["ref"])
    template = "fmi2/modelDescription.xml.j2" if fmi == 2 else "fmi3/modelDescription.xml.j2"
    return _render(template, header=_attrs(header), interfaces=interfaces, units=unit_rows,
                   log_categories=LOG_CATEGORIES, experiment=experiment, variables=rows,
                   structure=structure, c_files=list(c_files))


def build_description(desc: FmuDescription, c_files: Sequence[str]) -> str:
    """sources/buildDescription.xml (FMI 3)."""
    return _render("fmi3/buildDescription.xml.j2", identifier=desc.identifier,
                   c_files=list(c_files))


def fmu_model_c(desc: FmuDescription, kinds: Sequence[str]) -> str:
    """fmu_model.c: the tables the FMI glue needs beyond mdlc_model.h."""
    def chunks(items: list[str], n: int = 24) -> list[str]:
        return [", ".join(items[i:i + n]) for i in range(0, len(items), n)] or ["0"]

    nominals = [_c_double(x) for x in desc.state_nominals] or ["1.0"]
    return _render(
        "fmi2/fmu_model.c.j2", model_name=_c_comment_text(desc.model_name),
        n_refs=desc.n_vars + desc.n_params,
        types=chunks([str(t) for t, _ in desc.refs]), access=chunks([str(a) for _, a in desc.refs]),
        nominals=chunks(nominals, 8), model_exchange=int("me" in kinds),
        co_simulation=int("cs" in kinds),
        directional=int(provides_directional_derivatives(desc)),
        n_sides=len(desc.indicator_sides),
        side_slots=chunks([str(slot) for slot, _ in desc.indicator_sides]),
        true_sides=chunks([str(side) for _, side in desc.indicator_sides]))


def _c_double(x: float) -> str:
    r = repr(float(x))
    return r if ("." in r or "e" in r or "n" in r) else r + ".0"


def _c_comment_text(text: str) -> str:
    return "".join(ch if 32 <= ord(ch) < 127 else "?" for ch in text).replace("*/", "* /") \
        .replace("/*", "/ *").replace("??", "?-?")


def documentation_html(desc: FmuDescription, fmi: int) -> str:
    rows = [{"name": v.name, "vr": v.vr, "type": v.type, "causality": v.causality,
             "variability": v.variability, "initial": v.initial or "",
             "start": _start_text(v) or "", "unit": v.unit, "description": v.description}
            for v in desc.variables]
    return _render("fmi2/documentation.html.j2", model_name=desc.model_name,
                   description=desc.description, fmi="2.0" if fmi == 2 else "3.0",
                   guid=desc.guid, n_states=desc.n_states, rows=rows,
                   n_event_indicators=desc.n_event_indicators,
                   generator=f"mdlc {__version__}")


def _timestamp() -> str:
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    when = (datetime.datetime.fromtimestamp(int(epoch), datetime.timezone.utc) if epoch
            else datetime.datetime.now(datetime.timezone.utc))
    return when.strftime("%Y-%m-%dT%H:%M:%SZ")


# ---------------------------------------------------------------- building

def fmi_dir() -> Path:
    from .build import runtime_dir
    d = runtime_dir() / "fmi"
    if not (d / "mdlc_fmu.h").is_file():
        raise MdlcError("the mdlc FMI glue was not found (expected runtime/fmi/)")
    return d


def platform_dir(fmi: int) -> str:
    """binaries/<platform> for this machine."""
    machine = platform.machine().lower()
    system = platform.system().lower()
    if system != "linux":
        raise MdlcError(f"fmu: building FMUs on {platform.system()} is not supported (Linux only)")
    if fmi == 2:
        return "linux64" if sys.maxsize > 2**32 else "linux32"
    arch = {"amd64": "x86_64", "x86_64": "x86_64", "aarch64": "aarch64", "arm64": "aarch64",
            "i686": "x86", "i386": "x86"}.get(machine, machine)
    return f"{arch}-linux"


def support_files(fmi: int) -> dict[str, bytes]:
    """The model-independent files of sources/: the FMI glue (runtime/fmi), the runtime
    (runtime/src without cli.c, runtime/include) and the FMI headers with their license."""
    rt = fmi_dir().parent
    files: dict[str, bytes] = {}

    def add(name: str, data: bytes) -> None:
        if name in files:  # sources/ is flat: two files of one name would clash
            raise MdlcError(f"fmu: two source files are called '{name}'")
        files[name] = data

    for name in GLUE_SOURCES[fmi]:
        add(name, (rt / "fmi" / name).read_bytes())
    add("mdlc_fmu.h", (rt / "fmi" / "mdlc_fmu.h").read_bytes())
    for path in sorted((rt / "src").glob("*.[ch]")):
        if path.name not in RUNTIME_EXCLUDED:
            add(path.name, path.read_bytes())
    for header in sorted((rt / "include").glob("*.h")):
        add(header.name, header.read_bytes())
    vendor = rt / "fmi" / "include" / f"fmi{fmi}"
    for name in FMI_HEADERS[fmi]:
        add(name, (vendor / name).read_bytes())
    add(f"LICENSE-fmi{fmi}-headers.txt", (vendor / "LICENSE.txt").read_bytes())
    return files


def generate_sources(compilation, fmi: int = 2, kinds: Sequence[str] = ("me", "cs"),
                     internal: bool = False) -> tuple[FmuDescription, dict[str, bytes]]:
    """The FMU description and every file of sources/ (name -> bytes)."""
    causal = compilation.causal
    if causal is None or "model.c" not in compilation.sources:
        raise MdlcError("fmu: the model has not been compiled (run compile_model first)")
    info = json.loads(compilation.sources.info())
    desc = describe(causal, info, internal, _class_description(compilation))
    files = {"model.c": compilation.sources["model.c"].encode("utf-8"),
             "fmu_model.c": fmu_model_c(desc, kinds).encode("utf-8")}
    for name, data in support_files(fmi).items():
        if name in files:
            raise MdlcError(f"fmu: two source files are called '{name}'")
        files[name] = data
    files.update(external_files(compilation.sources))
    return desc, files


EXTERNAL_BUILD = "external/build.json"


def external_files(sources: dict[str, str]) -> dict[str, bytes]:
    """The C code of external functions for sources/external/: the files of each
    IncludeDirectory (external/include<k>/), the C sources (external/src/) and
    external/build.json, the build description with these relative paths and the
    libraries (-l). Library directories are used where the FMU is built, not packaged."""
    from .build import external_build
    ext = external_build(sources)
    if ext is None:
        return {}
    files: dict[str, bytes] = {}
    include_dirs = []
    for k, d in enumerate(ext.include_directories):
        folder = f"external/include{k}"
        include_dirs.append(folder)
        if Path(d).is_dir():
            for f in sorted(p for p in Path(d).iterdir() if p.is_file()):
                files[f"{folder}/{f.name}"] = f.read_bytes()
    srcs = []
    for path in ext.sources:
        name = f"external/src/{Path(path).name}"
        if name in files:
            raise MdlcError(f"fmu: two external C sources are called '{Path(path).name}'")
        files[name] = Path(path).read_bytes()
        srcs.append(name)
    build = {"include_directories": include_dirs, "sources": srcs,
             "libraries": list(ext.libraries),
             "library_directories": list(ext.library_directories)}
    files[EXTERNAL_BUILD] = (json.dumps(build, indent=1) + "\n").encode("utf-8")
    return files


def _cc() -> str:
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise MdlcError(f"C compiler '{cc}' not found (install gcc, or set CC)")
    return cc


# the per-model sources; every other .c of sources/ is model-independent and compiled
# once into the cache ($MDLC_CACHE) per source text and flags
MODEL_FILES = ("model.c", "fmu_model.c")


def _run_cc(cmd: list[str], what: str, ext=None) -> None:
    """ext: the model's build.ExternalBuild when the user's C code is compiled too."""
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        if ext is not None:
            from .build import _external_failure
            found = _external_failure(proc.stderr, ext)
            if found is not None:
                raise found
            raise MdlcError(f"{what} failed (check the C code of the model's external "
                            "functions):\n" + proc.stderr[-4000:])
        raise MdlcError(f"{what} failed (this is a bug in mdlc, please report it):\n"
                        + proc.stderr[-4000:])


def _common_objects(files: dict[str, bytes], extra_flags: Sequence[str]) -> list[Path]:
    """The model-independent C files of `files` (glue + runtime) as cached objects."""
    from .build import CFLAGS, cache_dir
    cc = _cc()
    flags = [*CFLAGS, "-fPIC", "-fvisibility=hidden", *extra_flags]
    common = sorted(n for n in files if n.endswith(".c") and n not in MODEL_FILES
                    and not n.startswith("external/"))
    digest = hashlib.sha256("\0".join([cc, *flags]).encode())
    shared = sorted(n for n in files if n.endswith((".c", ".h")) and n not in MODEL_FILES
                    and not n.startswith("external/"))
    for name in shared:
        digest.update(name.encode() + b"\0" + files[name])
    out = cache_dir() / f"fmu-objects-{digest.hexdigest()[:16]}"
    objects = [out / (Path(n).stem + ".o") for n in common]
    if all(o.is_file() for o in objects):
        return objects
    tmp = Path(tempfile.mkdtemp(dir=cache_dir()))
    src = tmp / "src"
    src.mkdir()
    for name in shared:
        (src / name).write_bytes(files[name])
    from concurrent.futures import ThreadPoolExecutor
    jobs = [([cc, *flags, "-I", str(src), "-c", str(src / name), "-o",
              str(tmp / (Path(name).stem + ".o"))], f"compiling the FMU runtime ({name})")
            for name in common]
    with ThreadPoolExecutor(max_workers=max(1, min(len(jobs), os.cpu_count() or 1))) as pool:
        for future in [pool.submit(_run_cc, *job) for job in jobs]:
            future.result()
    try:
        tmp.rename(out)
    except OSError:  # built concurrently by another process
        shutil.rmtree(tmp, ignore_errors=True)
    return objects


def compile_shared(src_dir: Path, files: dict[str, bytes], output: Path,
                   extra_flags: Sequence[str] = (), externals=None) -> None:
    """gcc the FMU's sources (written to src_dir) into a shared object; warnings are
    errors, and so is any symbol left unresolved. `externals` (build.ExternalBuild)
    positions the faults of external declarations (build._external_failure)."""
    from .build import CFLAGS
    objects = _common_objects(files, extra_flags)
    flags, ext_in, ext_link = list(CFLAGS), [], []
    if EXTERNAL_BUILD in files:  # external functions: the user's C code, not held to -Werror
        build = json.loads(files[EXTERNAL_BUILD])
        flags = [f for f in CFLAGS if f != "-Werror"]
        for d in build["include_directories"]:
            ext_in += ["-I", str(src_dir / d)]
        ext_in += [str(src_dir / f) for f in build["sources"]]
        ext_link = [f for d in build["library_directories"] for f in ("-L", d)] + \
            [f"-l{lib}" for lib in build["libraries"]]
    _run_cc([_cc(), *flags, *SO_FLAGS, *extra_flags, "-I", str(src_dir), *ext_in,
             *(str(src_dir / f) for f in MODEL_FILES), *map(str, objects), *ext_link, "-lm",
             "-o", str(output)], "compiling the FMU",
             externals if EXTERNAL_BUILD in files else None)


def build_fmu(compilation, output: Path, fmi: int = 2, kinds: Sequence[str] = ("me", "cs"),
              internal: bool = False, extra_flags: Sequence[str] = (),
              timestamp: str | None = None) -> Path:
    """Write the FMU archive `output` for a compiled model; returns it."""
    if fmi not in (2, 3):
        raise MdlcError(f"fmu: FMI version {fmi} is not supported (2 or 3)")
    kinds = _kinds(kinds)
    desc, files = generate_sources(compilation, fmi, kinds, internal)
    from .build import external_build
    return assemble(desc, files, output, fmi, kinds, extra_flags, timestamp,
                    externals=external_build(compilation.sources))


def _kinds(kinds: Sequence[str]) -> tuple[str, ...]:
    out = tuple(k for k in ("me", "cs") if k in kinds)
    if not out:
        raise MdlcError("fmu: no interface kind selected (me, cs or both)")
    return out


def assemble(desc: FmuDescription, files: dict[str, bytes], output: Path, fmi: int = 2,
             kinds: Sequence[str] = ("me", "cs"), extra_flags: Sequence[str] = (),
             timestamp: str | None = None, externals=None) -> Path:
    """Compile `files` (model.c, fmu_model.c and support_files(fmi)) and zip the FMU;
    `externals` (build.ExternalBuild) positions the faults of external declarations."""
    kinds = _kinds(kinds)
    files = dict(files)
    # included C files of external functions (external/include<k>/) are no sources
    c_files = sorted(n for n in files if n.endswith(".c")
                     and not n.startswith("external/include"))
    if fmi == 3:
        files["buildDescription.xml"] = build_description(desc, c_files).encode("utf-8")
    plat = platform_dir(fmi)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="mdlc-fmu-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, data in files.items():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            (src / name).write_bytes(data)
        so = Path(tmp) / f"{desc.identifier}.so"
        compile_shared(src, files, so, extra_flags, externals)
        entries: list[tuple[str, bytes]] = [
            ("modelDescription.xml",
             model_description(desc, fmi, kinds, c_files, timestamp).encode("utf-8")),
            (f"binaries/{plat}/{desc.identifier}.so", so.read_bytes()),
            ("documentation/index.html", documentation_html(desc, fmi).encode("utf-8")),
        ]
        entries += [(f"sources/{name}", files[name]) for name in sorted(files)]
        tmp_fmu = Path(tmp) / "out.fmu"
        with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as zf:
            for name, data in entries:
                zi = zipfile.ZipInfo(name, date_time=(2000, 1, 1, 0, 0, 0))
                zi.compress_type = zipfile.ZIP_DEFLATED
                zi.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
                zf.writestr(zi, data)
        shutil.move(str(tmp_fmu), str(output))
    return output


# ---------------------------------------------------------------- command line

def register(subparsers) -> argparse.ArgumentParser:
    """Add `fmu` to an argparse subparsers object (func=run)."""
    p = subparsers.add_parser(
        "fmu", help="export the model as an FMU (FMI 2.0 or 3.0, model exchange and/or "
        "co-simulation)",
        description="Export a model as a Functional Mock-up Unit: modelDescription.xml, the "
        "shared library for this platform, the C sources to rebuild it and a documentation "
        "page.")
    p.add_argument("file", nargs="?", help="the model file (.mo or .mdl), or the model's "
                   "qualified class name to find on the library roots")
    p.add_argument("--model", help="the model to use (default: the file's only model)")
    p.add_argument("-I", dest="include", action="append", default=[], metavar="DIR",
                   help="add a library folder (searched after the stdlib, before "
                        "MODELICAPATH's folders)")
    p.add_argument("-o", dest="output", metavar="NAME.fmu",
                   help="the FMU file (default: the model's name + .fmu)")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version (default: 2)")
    p.add_argument("--kind", choices=tuple(KINDS), default="both",
                   help="interface: me (model exchange), cs (co-simulation) or both (default)")
    p.add_argument("--internal-variables", action="store_true",
                   help="also expose every internal variable (locals), not only states, "
                   "derivatives, outputs and parameters")
    p.add_argument("--timings", action="store_true", help="print the time of each stage")
    p.set_defaults(func=run)
    return p


def _nothing_to_record(causal) -> bool:
    """Would the FMU, without internal variables, expose nothing that changes in time?"""
    return not causal.states and not any(
        fv.causality == "output" and _top_level(var.name) for var, fv in causal.outputs)


def run(args) -> int:
    import time
    from .driver import compile_model, load
    timings: list = []
    c = load(args.file, args.include, args.model, timings)
    args._library = c.library
    compile_model(c)
    out = Path(args.output or (c.model_name.split(".")[-1] + ".fmu"))
    t0 = time.perf_counter()
    build_fmu(c, out, fmi=args.fmi, kinds=KINDS[args.kind], internal=args.internal_variables)
    timings.append(("fmu", time.perf_counter() - t0))
    if args.timings:
        for stage, seconds in timings:
            print(f"  {stage:12s} {seconds * 1000:9.1f} ms", file=sys.stderr)
    if not args.internal_variables and _nothing_to_record(c.causal):
        print(f"warning: '{c.model_name}' has no states and no top-level outputs: the FMU "
              "exposes only its parameters, so an importer records nothing; export with "
              "--internal-variables to expose its variables", file=sys.stderr)
    print(f"built {out} (FMI {args.fmi}.0, {' + '.join(KINDS[args.kind])})")
    return 0
