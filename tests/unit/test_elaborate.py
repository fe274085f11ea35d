from __future__ import annotations

import pytest

from mdlc.ir import expr as fx
from mdlc.ir.flat import ElementKind
from mdlc.ir.source import MdlcError

from helpers import compiled


def flat(text: str, model: str = "M"):
    return compiled(text, model, "flat").flat


def test_extends_modifiers_and_outer_wins():
    f = flat("model M\n Electrical.Capacitor C1(C = 2);\n"
             " Electrical.Capacitor C2(v(start = 1, fixed = true));\nend M;")
    assert f.variables["C1.C"].value == 2.0
    assert f.variables["C1.C"].binding == fx.Num(2.0)
    assert f.variables["C1.v"].start == fx.Num(0.0)  # from `extends OnePort(v(start = 0))`
    assert f.variables["C2.v"].start == fx.Num(1.0)  # the outer modifier wins
    assert f.variables["C2.v"].fixed is True
    assert f.variables["C1.v"].unit == "V"  # from `type Voltage = Real(unit = "V")`


def test_component_array_with_array_and_each_modifiers():
    f = flat("model M\n Electrical.Resistor R[3](R = {1/k for k in 1:3}, each T_ref = 280);"
             "\nend M;")
    assert [f.variables[f"R[{k}].R"].binding for k in (1, 2, 3)] == \
        [fx.Num(1.0), fx.Num(0.5), fx.Num(1 / 3)]
    assert all(f.variables[f"R[{k}].T_ref"].binding == fx.Num(280.0) for k in (1, 2, 3))
    assert f.components == ["R[1]", "R[2]", "R[3]"]


def test_array_modifier_size_mismatch_is_an_error():
    with pytest.raises(MdlcError, match="3 values for 2 elements"):
        flat("model M\n Electrical.Resistor R[2](R = {1, 2, 3});\nend M;")


def test_parameter_expressions_and_structural_sizes():
    f = flat("model M\n parameter Integer N = 2 + 1;\n parameter Real a[N] = {k^2 for k in 1:N};"
             "\n parameter Real s = sum(a);\n Real x[N];\nequation\n"
             " for k in 1:N loop\n  x[k] = a[k] * s;\n end for;\nend M;")
    assert f.variables["N"].structural
    assert [v for v in f.variables if v.startswith("x[")] == ["x[1]", "x[2]", "x[3]"]
    assert len(f.equations) == 3
    assert fx.evaluate(f.variables["s"].binding, lambda v: f.variables[v.name].binding.value) == 14


def test_two_dimensional_arrays_and_matrix_vector_product():
    f = flat("model M\n parameter Real A[2, 2] = [1, 2; 3, 4];\n Real x[2];\n Real y[2];\n"
             "equation\n x = {1, 1};\n y = A * x;\nend M;")
    assert "A[2,1]" in f.variables
    y1 = [e for e in f.equations if e.lhs == fx.Var("y[1]")][0]
    assert fx.to_text(y1.rhs) == "A[1,1] * x[1] + A[1,2] * x[2]"


def test_conditional_connector_and_if_equation():
    f = flat("model M\n Electrical.Resistor R1;\n Electrical.Resistor R2(useHeatPort = true);"
             "\nend M;")
    assert "R1.heatPort" not in f.terminals and "R2.heatPort" in f.terminals
    r1_eqs = [e for e in f.equations if e.origin == "R1"]
    r2_eqs = [e for e in f.equations if e.origin == "R2"]
    assert len(r1_eqs) == len(r2_eqs) + 1  # T_heatPort = T only without the port
    assert len([e for e in f.edges if e.component == "R2"]) == 2


def test_imports_and_lookup():
    f = flat("model M\n import E = Electrical;\n import Electrical.*;\n E.Resistor R1;\n"
             " Capacitor C1;\n parameter Real p = Constants.pi;\nend M;")
    assert "R1.R" in f.variables and "C1.C" in f.variables
    assert f.variables["p"].binding == fx.Num(3.141592653589793)


@pytest.mark.parametrize("cls, kind", [
    ("Resistor", ElementKind.DISSIPATOR), ("Conductor", ElementKind.DISSIPATOR),
    ("Capacitor", ElementKind.ACROSS_STORE), ("Inductor", ElementKind.THROUGH_STORE),
    ("ConstantVoltage", ElementKind.ACROSS_DRIVER), ("SineVoltage", ElementKind.ACROSS_DRIVER),
    ("ConstantCurrent", ElementKind.THROUGH_DRIVER), ("VoltageSensor", ElementKind.THROUGH_DRIVER),
    ("CurrentSensor", ElementKind.ACROSS_DRIVER), ("SignalVoltage", ElementKind.ACROSS_DRIVER),
    ("SignalCurrent", ElementKind.THROUGH_DRIVER), ("Ground", ElementKind.ACROSS_DRIVER),
    ("PotentialSensor", ElementKind.THROUGH_DRIVER),
])
def test_element_class_is_inferred_from_the_terminal_equations(cls, kind):
    # a controlled source's input must be connected (an unconnected input is an error)
    signal = {"SignalVoltage": "v", "SignalCurrent": "i"}.get(cls)
    drive = f" Blocks.Constant c;\nequation\n connect(c.y, X.{signal});\n" if signal else ""
    f = flat(f"model M\n Electrical.{cls} X;\n{drive}end M;")
    assert [e.kind for e in f.edges] == [kind]


def test_unknown_names_and_bad_modifiers_are_errors():
    with pytest.raises(MdlcError, match="unknown name 'y'"):
        flat("model M\n Real x;\nequation\n x = y;\nend M;")
    with pytest.raises(MdlcError, match="'foo' is not an attribute of Real"):
        flat("model M\n Real x(foo = 1);\nend M;")
    with pytest.raises(MdlcError, match="has no element 'q'"):
        flat("model M\n Electrical.Resistor R;\n Real x;\nequation\n x = R.q;\nend M;")
    with pytest.raises(MdlcError, match="depends on itself"):
        flat("model M\n parameter Real a = b;\n parameter Real b = a;\n Real x[integer(a)];"
             "\nend M;")


def test_signal_connections_become_equations():
    f = flat("model M\n Blocks.Constant k1(k = 3);\n Electrical.SignalVoltage s;\n"
             "equation\n connect(k1.y, s.v);\nend M;")
    sig = [e for e in f.equations if e.kind == "signal"]
    assert [(e.lhs, e.rhs) for e in sig] == [(fx.Var("k1.y"), fx.Var("s.v"))]


# ---------------------------------------------------------------- global names, imported constants

_SHADOWED = """
package Shadow
  constant Real c = 2;
  model Gain
    parameter Real k = 3;
  end Gain;
  model M
    model Gain  // shadows Shadow.Gain inside M
      parameter Real k = 5;
    end Gain;
    constant Real c = 7;
    .Shadow.Gain global;
    Gain local;
    parameter Real a = .Shadow.c;
    parameter Real b = c;
  end M;
end Shadow;
"""


def test_a_leading_dot_looks_up_from_the_top_past_a_shadowing_class():
    f = flat(_SHADOWED, "Shadow.M")
    assert f.variables["global.k"].value == 3.0  # Shadow.Gain, not M.Gain
    assert f.variables["local.k"].value == 5.0
    assert f.variables["a"].value == 2.0 and f.variables["b"].value == 7.0


def test_a_constant_imported_by_name_or_wildcard():
    f = flat("package K\n  constant Real e = 2.5;\n  constant Real g = 4;\nend K;\n"
             "model M\n  import K.e;\n  import G = K.g;\n"
             "  parameter Real a = e;\n  parameter Real b = G;\n"
             "  model Inner\n    import K.*;\n    parameter Real c = g * e;\n  end Inner;\n"
             "  Inner i;\nend M;\n")
    assert (f.variables["a"].value, f.variables["b"].value, f.variables["i.c"].value) == \
        (2.5, 4.0, 10.0)


@pytest.mark.parametrize("text, line, col, message", [
    ("function f\n input Real x;\n output Real a;\n output Real b;\nalgorithm\n a := x;\n"
     " b := x;\nend f;\nmodel M\n Real a, b, c;\nequation\n (a, b, c) = f(time);\nend M;\n",
     12, 14, "has 2 output(s), not 3"),
    ("model B\n Real x;\nend B;\nmodel M\n model extends B\n end B;\n B b;\nend M;\n",
     5, 2, "is not supported"),
    ("function f\n input Real x;\n output Real y;\nalgorithm\n y := x;\nend f;\n"
     "function g = der(f, x);\nmodel M\n Real y = g(time);\nend M;\n", 7, 18, "der(f, x)"),
    ("function f\n input Real x;\n output Real y;\nalgorithm\n y := x;\nend f;\n"
     "model M\n Real y = f(function f());\nend M;\n", 8, 13, "functions as arguments"),
])
def test_parsed_but_unsupported_constructs_are_positioned_errors(text, line, col, message):
    with pytest.raises(MdlcError) as info:
        flat(text)
    d = info.value.diagnostics[0]
    assert (d.span.file, d.span.line, d.span.col) == ("test.mdl", line, col)
    assert message in d.message


@pytest.mark.parametrize("decl, message", [
    ("outer Real g;", "has no inner declaration of 'g'"),
    ("model A\n  outer Real g = 1;\nend A;\ninner Real g = 2;\nA a;", "cannot have modifiers"),
    ("connector C\n  Real p;\n  flow Real m;\n  stream Real h;\nend C;\nC c;", "stream variables"),
    ("expandable connector Bus\nend Bus;\nBus bus;", "expandable connectors"),
])
def test_parsed_prefixes_without_semantics_are_positioned_errors(decl, message):
    with pytest.raises(MdlcError) as info:
        flat(f"model M\n{decl}\nend M;\n")
    d = info.value.diagnostics[0]
    assert d.span.file == "test.mdl" and message in d.message


def test_an_inner_component_alone_is_an_ordinary_component():
    f = flat("model M\n  inner parameter Real g = 9.81;\n  Real y = 2 * g;\nend M;\n")
    assert f.variables["g"].value == 9.81


def test_outer_elements_are_the_closest_enclosing_inner_ones():
    # MLS 5.4: an outer element is the inner element of that name in the closest
    # enclosing instance; variables and components are shared, equations made once
    f = flat("model M\n"
             "  connector Pin\n    Real v;\n    flow Real i;\n  end Pin;\n"
             "  model World\n    parameter Real g = 9.81;\n    Real t = time;\n  end World;\n"
             "  model Leaf\n    outer World world;\n    outer parameter Real k;\n"
             "    Real y = world.g * k;\n  end Leaf;\n"
             "  model Sub\n    inner parameter Real k = 3;\n    Leaf leaf;\n  end Sub;\n"
             "  inner World world(g = 2);\n  inner parameter Real k = 5;\n"
             "  Leaf top;\n  Sub sub;\nend M;\n")
    names = set(f.variables)
    assert {"world.g", "world.t", "k", "sub.k"} <= names
    assert not any(n.startswith(("top.world", "sub.leaf.world", "top.k", "sub.leaf.k"))
                   for n in names)
    rhs = {fx.to_text(e.lhs): fx.to_text(e.rhs) for e in f.equations}
    assert rhs["top.y"] == "world.g * k" and rhs["sub.leaf.y"] == "world.g * sub.k"
    assert sum(1 for e in f.equations if fx.to_text(e.lhs) == "world.t") == 1


def test_a_class_containing_itself_is_an_error_not_an_endless_instantiation():
    with pytest.raises(MdlcError, match="a class cannot contain itself") as info:
        flat("package P\n  model M\n    import A = P.M;\n    Real x;\n    A a;\n  end M;\n"
             "end P;\n", "P.M")
    assert info.value.diagnostics[0].span.line == 5
    with pytest.raises(MdlcError, match="cannot contain itself"):
        flat("model N\n  model Inner\n    N n;\n  end Inner;\n  Inner i;\nend N;\n", "N")


@pytest.mark.parametrize("imports, message", [
    ("import P.y;", "'P.y' is protected and cannot be imported"),
    ("import P.*;", "unknown name 'y'"),  # only public elements come in
    ("import Q.*;\n  import R.*;", "'y' is ambiguous: the unqualified imports of Q, R"),
])
def test_imports_of_constants_follow_mls_13_2_1(imports, message):
    text = ("package P\n  constant Real x = 1;\nprotected\n  constant Real y = 2;\nend P;\n"
            "package Q\n  constant Real y = 3;\nend Q;\n"
            "package R\n  constant Real y = 4;\nend R;\n"
            f"model M\n  {imports}\n  Real z = y;\nend M;\n")
    with pytest.raises(MdlcError) as info:
        flat(text)
    d = info.value.diagnostics[0]
    assert message in d.message and d.span.line in (13, 14), (d.message, d.span)


def test_an_imported_constant_from_one_unqualified_import_is_found():
    text = ("package Q\n  constant Real y = 3;\nend Q;\n"
            "model M\n  import Q.*;\n  Real z = y;\nend M;\n")
    (eq,) = [e for e in flat(text).equations if e.lhs == fx.Var("z")]
    assert eq.rhs == fx.Num(3.0)


def test_connects_to_a_disabled_conditional_component_are_dropped():
    """MLS 4.4.5: connect(u, addD.u1) with `Blocks.Add addD if withD` and withD = false
    is removed, as the MSL's LimPID writes it; with withD = true it is kept."""
    text = ("model M\n  parameter Boolean withD = {on};\n  Blocks.Constant c(k = 2);\n"
            "  Blocks.Add addD(k1 = 3) if withD;\n  Blocks.Gain g(k = 1);\nequation\n"
            "  connect(c.y, addD.u1);\n  connect(c.y, addD.u2);\n  connect(c.y, g.u);\nend M;")
    off = flat(text.format(on="false"))
    assert not any(n.startswith("addD.") for n in off.variables)
    on = flat(text.format(on="true"))
    assert {"addD.u1", "addD.u2", "addD.y"} <= set(on.variables)
