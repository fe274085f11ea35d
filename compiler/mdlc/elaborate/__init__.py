"""elaborate: ir.ast (in a Library) -> ir.flat.FlatModel.

    flat = elaborate(library, "Examples.RC")

Responsible for: instantiating the component tree of one model (MLS §5, §7):
name lookup, extends with modifiers, modifier merging (outer wins), short
type classes, component arrays and array modifiers (`each`), conditional
components, for-loops and parameter-conditioned if-equations, evaluation of
structural parameters, and flattening every expression to scalar ir.expr
with dotted names ('R[3].i'). Physical connections and each component's
terminal-graph edges are recorded for the graph stage; signal connections
become equations here. When-clauses, assertions and event operators are
recorded for the events stage, user functions as ir.functions.FlatFunction
for the functions stage.

Left to later stages: Kirchhoff's laws (graph/normaltree), causality
(structure), everything numeric at run time.

Instances are created lazily on first reference, so declarations may be
used before they appear (a modifier naming a parameter declared later).

The package's modules (one Elaborator class, split by concern):

    elaborator.py      classes, instances, variables, parameters, expressions, equations
    instances.py       Mod (modification merging), Inst, ArrayInst, Expanded, Ctx
    values.py          scalar/array values and the element-wise operations on them
    user_functions.py  function classes -> FlatFunction, call binding, compile-time calls
    algorithms.py      when-clauses and algorithm sections by symbolic execution
    connections.py     connect-equations, signal causality, terminal-graph edges
"""
from __future__ import annotations

from ..ir.flat import FlatModel
from ..ir.source import Span
from ..library import Library
from .elaborator import Elaborator

__all__ = ["elaborate"]


def elaborate(library: Library, model_name: str, span: Span | None = None,
              redeclare: dict[str, str] | None = None) -> FlatModel:
    """`redeclare` maps element paths ('motor.winding') to class names, as if
    the top model were modified with `motor(redeclare Class winding)`."""
    return Elaborator(library).run(model_name, span, redeclare or {})
