"""codegen: CausalModel -> generated source files ({relative path: text}).

    files = generate(causal_model)          # {'model.c': ...}
    files.info()                            # model_info.json's text, made when asked for

model.c implements runtime/include/mdlc_model.h and compiles warning-free
with `gcc -std=c99 -Wall -Wextra -Werror -pedantic`; it contains no
Python-side paths (source files appear by base name only).

Modules:
    casadi_backend  blocks -> casadi SX Functions ("kernels"): explicit chunks,
                    symbolic small linear blocks, Newton residual + Jacobian,
                    parameter bindings, start values, the state Jacobian
    reroll          blocks of one shape (component arrays) -> one loop over a
                    table of slots and constants, instead of straight-line C
    cprinter        a casadi Function's algorithm -> C statements
    cnames          c_string / c_comment / c_identifier: the only ways model
                    text reaches C
    ctarget         the model.c layout: tables, enumerators, records for the template
    render          the jinja2 environment over compiler/mdlc/templates

Limits (see casadi_backend): chunks of at most 100 blocks; linear blocks of
at most 4 unknowns are solved symbolically, every other non-explicit block by
mdlc_newton_solve (tolerance 1e-10, 50 iterations) on its tearing variables
(structure/tearing.py); the analytic state Jacobian exists when no ODE block
needs Newton: `jacobian_sparse` (CSC nonzeros) up to 20 000 states, the dense
`jacobian` up to 500 states. A rerolled model (one with loops) gets the
Jacobian by forward mode instead: the derivative of every derivative step in
the same form (chunks stay chunks, loops loops), swept once per group of
columns that share no row (`jacobian_values`), so its C does not grow with N. The sparsity pattern (`jac_colptr`/`jac_rowind`)
is always filled, structurally when there is a Newton block, and
`state_nominal` holds the states' `nominal` values.

Derivatives only: the ODE blocks the state derivatives, zero crossings and
assertions depend on (backward reachability, casadi_backend.derivative_blocks)
come first; `derivatives` runs only those (the integrators call it at every
stage, the event search at every accepted step), `evaluate` runs them and
then the output-only blocks (sensors, powers nobody reads). The analytic Jacobian is composed from the derivative blocks
alone, so a Newton block that only computes outputs does not prevent it.
On the derivative path a small explicit block with a single reader is
inlined into that reader (casadi_backend.inline_single_use: an RC section's
four loops become two) and computed again with the outputs; derivatives and
what the event functions read keep their own slots. Divisions on the derivative
path by a parameter or a parameter-only variable (i/C, v/R) become
multiplications by reciprocals that initialize computes once
(casadi_backend.hoist_reciprocals); the output-only blocks keep theirs.

Events (templates/c/events.c.j2, records from ctarget._events): the event
memory (CausalModel.memory) follows the n_vars outputs in v (n_work);
zero_crossings gives left - right of every relation; event_update runs the
event iteration (relations take their live values, when-branches fire on a
rising condition, pre() values update; at most 100 passes, else an error
naming the discrete variables still changing); next_time_event gives the
next sample instant; check_assertions the model's assert()s; initialize
reruns initialization until the relations settle (at most 10 rounds).
"""
from __future__ import annotations

import json
from typing import Any

from ..ir.causal import CausalModel
from ..ir.source import MdlcError
from . import ctarget
from .casadi_backend import ConstantFault
from .render import TARGETS, render


class GeneratedFiles(dict):
    """The files a simulator build compiles ({relative path: text}), and the
    model's tables for tools (`info()`: the text of model_info.json). The
    tables are made only when asked for: FMU export reads them, a simulator
    build never does (at N = 4000 sections they are 11 MB of JSON, 0.3 s)."""

    def __init__(self, files: dict[str, str], context: dict[str, Any]) -> None:
        super().__init__(files)
        self._context: dict[str, Any] | None = context
        self._info: str | None = None

    def info(self) -> str:
        if self._info is None:
            assert self._context is not None
            self._info = ctarget.info_json(self._context)
            self._context = None
        return self._info


def generate(model: CausalModel, target: str = "c") -> GeneratedFiles:
    """The generated files for `model`, by relative path."""
    if target not in TARGETS:
        raise ValueError(f"unknown code generation target {target!r}")
    try:
        context = ctarget.context(model)
    except ConstantFault as fault:  # found while converting: point at its equation
        raise MdlcError(fault.args[0], fault.where(model)) from None
    files = {path: render(template, context) for path, template in TARGETS[target]}
    files["model.c"], context["guid"] = ctarget.with_guid(files["model.c"])
    if context.get("build_info"):
        # what external functions need to build (build.py, fmu.py): absolute paths
        files["model_build.json"] = json.dumps(context["build_info"], indent=1) + "\n"
    return GeneratedFiles(files, {"info": context["info"], "guid": context["guid"]})
