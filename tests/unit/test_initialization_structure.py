"""The structure stage's initialization problem: parameters with fixed = false and
der() of algebraic variables in initial equations (the CausalModel it builds)."""
from __future__ import annotations

from mdlc import driver
from mdlc.ir import expr as fx


def _causal(tmp_path, text: str):
    path = tmp_path / "M.mdl"
    path.write_text(text)
    return driver.compile_model(driver.load(str(path)), until="causal").causal


def _initial_unknowns(model) -> set[str]:
    return {fx.to_text(u) for b in model.initial_blocks for u in b.unknowns}


def test_free_parameter_is_an_initial_unknown_and_known_to_the_ode(tmp_path):
    m = _causal(tmp_path, "model M\n  parameter Real k = 3;\n"
                "  parameter Real p(start = 1, fixed = false);\n  parameter Real q = k*p;\n"
                "  Real x(start = 0, fixed = true);\ninitial equation\n  p*p = 4;\n"
                "equation\n  der(x) = q - x;\nend M;\n")
    assert m.initial_parameters == ["p", "q"]  # q = k*p follows p (binding order)
    assert [fv.name for fv in m.parameters] == ["k"]  # only k stays in p[]
    outputs = [fx.to_text(v) for v, _ in m.outputs]
    assert "p" in outputs and "q" in outputs
    ode_unknowns = {fx.to_text(u) for b in m.blocks for u in b.unknowns}
    assert not {"p", "q"} & ode_unknowns  # constant after initialization: no ODE block
    assert {"p", "q"} <= _initial_unknowns(m)
    assert [s.name for s in m.states] == ["x"] and m.states[0].fixed


def test_derivative_of_algebraic_variable_adds_differentiated_blocks(tmp_path):
    m = _causal(tmp_path, "model M\n  Real x(start = 1, fixed = false);\n  Real y;\n"
                "equation\n  y = 2*x + time;\n  der(x) = -x;\ninitial equation\n"
                "  der(y) = 0;\nend M;\n")
    # der(y) = 2 der(x) + 1 = -2x + 1 = 0: x(0) = 0.5
    assert [fx.to_text(v) for v, _ in m.hidden] == ["der(y)"]
    assert "der(y)" not in [fx.to_text(v) for v, _ in m.outputs]
    assert m.initial_unknown_states == ["x"]
    assert {"der(y)", "x", "der(x)", "y"} <= _initial_unknowns(m)
    # the differentiated equation is in the initial blocks, not the ODE
    texts = [fx.to_text(fx.sub(e.lhs, e.rhs)) for b in m.initial_blocks for e in b.equations]
    assert any("der(y)" in t and "der(x)" in t for t in texts), texts
    assert all("der(y)" not in fx.to_text(fx.sub(e.lhs, e.rhs))
               for b in m.blocks for e in b.equations)
