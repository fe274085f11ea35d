"""Initial equations: the free state is solved from them, the fixed one keeps its start."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def test_initial_equation_determines_free_state(simulate):
    res = simulate(Path(__file__).parent / "InitialEquation.mdl", "--tolerance", "1e-10")
    t = res.time
    # der(x) = -2x + 1 with der(x)(0) = -3  =>  x(0) = 2;  y' = x - y, y(0) = 3 (fixed)
    x = 0.5 + 1.5 * np.exp(-2 * t)
    y = 0.5 - 1.5 * np.exp(-2 * t) + 4 * np.exp(-t)
    assert np.max(np.abs(res["x"] - x)) < 1e-8
    assert np.max(np.abs(res["y"] - y)) < 1e-8
    assert abs(res["der(x)"][0] + 3) < 1e-12


# ---------------------------------------------------------------- parameters with fixed = false

from conftest import mdlc  # noqa: E402

FREE_PARAMETER = """model FreeParameter
  parameter Real p(start = 1, fixed = false);
  parameter Real q = 2*p "bound to a parameter computed at initialization";
  parameter Real r(start = 3, fixed = false) = p + 10 "its binding is an initial equation";
  Real x(start = 0, fixed = true);
  Real y(start = 0, fixed = true);
  Real z(start = p, fixed = true);
initial equation
  p*p = 4;
equation
  der(x) = p;
  der(y) = q + r;
  der(z) = -z;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end FreeParameter;
"""


def _write(tmp_path, text: str, name: str) -> Path:
    path = tmp_path / f"{name}.mdl"
    path.write_text(text)
    return path


def test_parameter_with_fixed_false_is_solved_at_initialization(tmp_path, simulate):
    """p*p = 4 from the guess p = 1 gives p = 2 (Newton stays on the positive root);
    q = 2p = 4, r = p + 10 = 12; x' = p, y' = q + r, z' = -z with z(0) = p."""
    res = simulate(_write(tmp_path, FREE_PARAMETER, "FreeParameter"), "--tolerance", "1e-10")
    t = res.time
    for name, value in (("p", 2.0), ("q", 4.0), ("r", 12.0)):
        assert np.max(np.abs(res[name] - value)) < 1e-9, name  # a column, constant in time
    assert np.max(np.abs(res["x"] - 2 * t)) < 1e-8
    assert np.max(np.abs(res["y"] - 16 * t)) < 1e-7
    assert np.max(np.abs(res["z"] - 2 * np.exp(-t))) < 1e-8
    assert abs(res["x"][-1] - 2) < 1e-8


def test_computed_parameters_cannot_be_set(tmp_path):
    exe = tmp_path / "free_parameter"
    proc = mdlc("build", _write(tmp_path, FREE_PARAMETER, "FreeParameter"), "-o", exe)
    assert proc.returncode == 0, proc.stderr
    import subprocess
    for name in ("p", "q", "r"):
        run = subprocess.run([str(exe), "--param", f"{name}=3"], capture_output=True, text=True,
                             timeout=60)
        assert run.returncode == 1
        assert f"'{name}' cannot be set" in run.stderr and "fixed = false" in run.stderr, \
            run.stderr


def _check_error(tmp_path, text: str, *fragments: str, line: int | None = None) -> str:
    proc = mdlc("check", _write(tmp_path, text, "M"))
    assert proc.returncode == 1, proc.stdout
    assert "Traceback" not in proc.stderr
    for f in fragments:
        assert f in proc.stderr, proc.stderr
    if line is not None:
        assert f"M.mdl:{line}:" in proc.stderr, proc.stderr
    return proc.stderr


def test_undetermined_parameter_is_a_positioned_error(tmp_path):
    _check_error(tmp_path, "model M\n  Real x(start = 0, fixed = true);\n"
                 "  parameter Real p(start = 1, fixed = false);\nequation\n  der(x) = p;\nend M;\n",
                 "under-determined", "parameter p", "fixed = false", line=3)


def test_overdetermined_parameter_is_a_positioned_error(tmp_path):
    err = _check_error(tmp_path, "model M\n  Real x(start = 0, fixed = true);\n"
                       "  parameter Real p(start = 1, fixed = false);\nequation\n  der(x) = p;\n"
                       "initial equation\n  p = 1;\n  2*p = 4;\nend M;\n",
                       "over-determine")
    assert "M.mdl:7:" in err or "M.mdl:8:" in err, err


def test_parameter_needed_at_compile_time_cannot_be_free(tmp_path):
    _check_error(tmp_path, "model M\n  parameter Integer n(start = 2, fixed = false);\n"
                 "  Real x[n](each start = 0, each fixed = true);\nequation\n"
                 "  der(x) = ones(n);\ninitial equation\n  n = 3;\nend M;\n",
                 "computed at initialization", "compiled", line=2)


def test_sample_interval_cannot_be_computed_at_initialization(tmp_path):
    _check_error(tmp_path, "model M\n  parameter Real p(start = 1, fixed = false);\n"
                 "  discrete Real d(start = 0);\n  Real x(start = 0, fixed = true);\n"
                 "initial equation\n  p*p = 0.04;\nequation\n  der(x) = d;\n"
                 "  when sample(0, p) then\n    d = pre(d) + 1;\n  end when;\nend M;\n",
                 "sample()", "p is a parameter computed at initialization", line=9)


# ---------------------------------------------------------------- der() of an algebraic variable

RC_DERIVATIVE = """model RCDerivative "10 V source, R = 2 in series, then C = 0.5 parallel to R2 = 4"
  parameter Real R = 2;
  parameter Real C = 0.5;
  parameter Real R2 = 4;
  parameter Real U = 10;
  Real vc(start = 1, fixed = false) "capacitor voltage (the state)";
  Real i "current through R: algebraic";
  Real i2;
  Real vr;
equation
  vr = U - vc;
  vr = R*i;
  i2 = vc/R2;
  C*der(vc) = i - i2;
initial equation
  der(i) = -1;
  annotation(experiment(StopTime = 2, Interval = 0.1));
end RCDerivative;
"""


def test_derivative_of_algebraic_variable_in_initial_equation(tmp_path, simulate):
    """der(i) = -der(vc)/R = -1 gives der(vc)(0) = 2, so (10 - vc)/2 - vc/4 = 1, vc(0) = 16/3;
    then vc' = 10 - 1.5 vc: vc = 20/3 - 4/3 exp(-1.5 t)."""
    res = simulate(_write(tmp_path, RC_DERIVATIVE, "RCDerivative"), "--tolerance", "1e-10")
    t = res.time
    vc = 20 / 3 - 4 / 3 * np.exp(-1.5 * t)
    assert np.max(np.abs(res["vc"] - vc)) < 1e-8
    assert abs(res["der(vc)"][0] - 2) < 1e-9
    assert abs(res["i"][0] - 7 / 3) < 1e-9
    assert "der(i)" not in res.names  # a value of the initial problem only, no column


def test_second_derivative_in_initial_equation(tmp_path, simulate):
    """x' = w, w = 3t - 2x and der(der(x))(0) = 0: w' = 3 - 2w = 0 gives w(0) = 1.5, so
    x(0) = -0.75, and x = 1.5 t - 0.75 exactly (the particular solution, no transient)."""
    model = ("model M\n  Real x(start = 1, fixed = false);\n  Real w;\nequation\n"
             "  der(x) = w;\n  w = 3*time - 2*x;\ninitial equation\n  der(der(x)) = 0;\n"
             "  annotation(experiment(StopTime = 1, Interval = 0.1));\nend M;\n")
    res = simulate(_write(tmp_path, model, "M"), "--tolerance", "1e-10")
    assert np.max(np.abs(res["x"] - (1.5 * res.time - 0.75))) < 1e-8
    assert abs(res["w"][0] - 1.5) < 1e-9


def test_derivative_of_resistor_current_in_a_circuit(tmp_path, simulate):
    """The same circuit from stdlib components (aliases, cut-set and circuit equations):
    der(R.i) = -1 at t = 0 gives C.v(0) = 16/3, C.v = 20/3 - 4/3 exp(-1.5 t)."""
    model = """model RCCircuit
  Electrical.ConstantVoltage source(V = 10);
  Electrical.Resistor R(R = 2);
  Electrical.Capacitor C(C = 0.5, v(start = 1, fixed = false));
  Electrical.Resistor R2(R = 4);
  Electrical.Ground ground;
initial equation
  der(R.i) = -1;
equation
  connect(source.p, R.p);
  connect(R.n, C.p);
  connect(R.n, R2.p);
  connect(C.n, source.n);
  connect(R2.n, source.n);
  connect(source.n, ground.p);
  annotation(experiment(StopTime = 2, Interval = 0.1));
end RCCircuit;
"""
    res = simulate(_write(tmp_path, model, "RCCircuit"), "--tolerance", "1e-10")
    vc = 20 / 3 - 4 / 3 * np.exp(-1.5 * res.time)
    assert np.max(np.abs(res["C.v"] - vc)) < 1e-8
    assert abs(res["R.i"][0] - 7 / 3) < 1e-9
