"""replaceable / redeclare / constrainedby (MLS §7.3)."""
from __future__ import annotations

import pytest

from mdlc.ir.source import MdlcError

from helpers import compiled

CIRCUIT = """package Lib
  model Circuit
    replaceable Electrical.Resistor load(R = 5) constrainedby Electrical.OnePort;
    Electrical.ConstantVoltage V(V = 2);
    Electrical.Resistor R(R = 1);
    Electrical.Ground g;
  equation
    connect(V.p, R.p); connect(R.n, load.p); connect(load.n, V.n); connect(V.n, g.p);
  end Circuit;
  model Holder
    replaceable model Part = Electrical.Resistor constrainedby Electrical.OnePort;
    Part part;
    Electrical.Ground g;
  equation
    connect(part.p, g.p); connect(part.n, g.p);
  end Holder;
  model WithCap
    extends Circuit(redeclare Electrical.Capacitor load(C = 1e-3));
  end WithCap;
  model HolderCap
    Holder h(redeclare model Part = Electrical.Inductor(L = 2));
  end HolderCap;
  model Bad
    extends Circuit(redeclare Electrical.Ground load);
  end Bad;
  model NotReplaceable
    extends Circuit(redeclare Electrical.Capacitor R);
  end NotReplaceable;
end Lib;
"""


def run(model: str, until: str = "causal", **kw):
    return compiled(CIRCUIT, f"Lib.{model}", until)


def test_default_class_is_used_and_recorded():
    c = run("Circuit")
    assert c.causal.states == []
    (choice,) = c.flat.replaceables
    assert (choice.path, choice.chosen, choice.redeclared) == ("load", "Electrical.Resistor",
                                                              False)
    assert c.flat.variables["load.R"].binding.value == 5.0


def test_redeclared_component_gets_the_new_class_and_its_modifiers():
    c = run("WithCap")
    assert [s.name for s in c.causal.states] == ["load.v"]
    assert c.flat.variables["load.C"].binding.value == 1e-3
    assert "load.R" not in c.flat.variables  # the original declaration's R = 5 is gone
    assert c.flat.replaceables[0].chosen == "Electrical.Capacitor"


def test_redeclared_local_class():
    c = run("HolderCap")
    assert [s.name for s in c.causal.states] == ["h.part.i"]
    assert c.flat.variables["h.part.L"].binding.value == 2.0


def test_a_class_that_does_not_fit_the_constraint_is_a_positioned_error():
    with pytest.raises(MdlcError) as err:
        run("Bad", "flat")
    text = str(err.value)
    assert "'Electrical.Ground' cannot replace 'load'" in text
    assert "no element 'n'" in text
    lines = CIRCUIT.splitlines()
    line = next(k for k, text in enumerate(lines, 1) if "redeclare Electrical.Ground" in text)
    span = err.value.diagnostics[0].span
    assert (span.line, span.col) == (line, lines[line - 1].index("redeclare") + 1)


def test_only_replaceable_elements_can_be_redeclared():
    with pytest.raises(MdlcError, match="'R' is not replaceable"):
        run("NotReplaceable", "flat")


def test_command_line_redeclaration():
    from mdlc.driver import Compilation, compile_model

    from helpers import library_with
    lib = library_with(CIRCUIT)
    c = Compilation(lib, "Lib.Circuit", None, redeclare={"load": "Electrical.Inductor"})
    compile_model(c)
    assert [s.name for s in c.causal.states] == ["load.i"]


def test_constraining_clause_modifiers_apply_to_the_default_too():
    text = ("model M\n  replaceable Electrical.Resistor r(T_ref = 280) constrainedby "
            "Electrical.Resistor(R = 7);\n  Electrical.Ground g;\nequation\n"
            "  connect(r.p, g.p); connect(r.n, g.p);\nend M;\n")
    f = compiled(text, "M", "flat").flat
    assert f.variables["r.R"].binding.value == 7.0
    assert f.variables["r.T_ref"].binding.value == 280.0


def test_without_constrainedby_the_declarations_modifiers_are_kept():
    """MLS 7.3.2: without a constraining clause the declaration (its type and its
    modifiers) is the constraint, so a redeclaration keeps them (the MSL's step
    sources: `replaceable SignalSource signalSource(final startTime = startTime)`
    redeclared as a Step); with one, only the clause's modifiers are kept."""
    text = """package Lib
  model Src
    parameter Real k = 1;
    parameter Real startTime = 0;
    Real y;
  equation
    y = k*startTime;
  end Src;
  model Src2
    extends Src;
  end Src2;
  model Plain
    replaceable Src s(startTime = 3);
  end Plain;
  model Constrained
    replaceable Src s(startTime = 3) constrainedby Src(k = 5);
  end Constrained;
  model A
    Plain p(redeclare Src2 s(k = 2));
    Constrained c(redeclare Src2 s);
  end A;
end Lib;"""
    flat = compiled(text, "Lib.A", "flat").flat
    assert (flat.variables["p.s.k"].value, flat.variables["p.s.startTime"].value) == (2.0, 3.0)
    assert (flat.variables["c.s.k"].value, flat.variables["c.s.startTime"].value) == (5.0, 0.0)
