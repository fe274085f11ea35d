"""Faults the compiler must catch (issue 24, compiler side): IEEE-exact constant
folding, division by a constant zero, experiment values, constant singular
linear blocks, endless loops in functions, external C that cannot be built.
Each case failed (or passed silently) before; docs/robustness-compiler.md."""
from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from conftest import mdlc

from mdlc.resultfile import read_csv


def _model(tmp_path: Path, text: str, name: str = "M") -> Path:
    path = tmp_path / f"{name}.mdl"
    path.write_text(text)
    return path


def _check(tmp_path: Path, text: str, *args: str):
    return mdlc("check", _model(tmp_path, text), *args)


def _error_at(proc, line: int, col: int, words: str) -> None:
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and "bug in mdlc" not in proc.stderr, proc.stderr
    first = proc.stderr.splitlines()[0]
    assert re.match(rf".*M\.mdl:{line}:{col}: error: ", first), proc.stderr
    assert words in first, proc.stderr


# ------------------------------------------------------------ constant folding

@pytest.mark.parametrize("expr, col, text", [
    ("0/0", 7, "'0 / 0'"),
    ("0*(1/0)", 10, "'1 / 0'"),
    ("(1/0) - (1/0)", 8, "'1 / 0'"),
    ("x/0", 7, "'x / 0'"),           # was +INFINITY for x = -2
    ("x/(1 - 1)", 7, "'x / (1 - 1)'"),
])
def test_division_by_a_constant_zero_is_a_positioned_error(tmp_path, expr, col, text):
    proc = _check(tmp_path, "model M\n  parameter Real x = -2;\n  Real a;\nequation\n"
                            f"  a = {expr} + time;\nend M;\n")
    _error_at(proc, 5, col, f"division by zero in {text}")


def _c_of(tmp_path: Path, rhs: str) -> str:
    proc = _check(tmp_path, f"model M\n  Real a;\nequation\n  a = {rhs};\nend M;\n",
                  "--emit", "c")
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_numbers_fold_as_ieee_754_computes():
    # the folding helpers against IEEE 754's own results (Python floats)
    from mdlc.ir import expr as fx
    inf = math.inf
    assert math.isnan(fx.mul(fx.ZERO, fx.Num(inf)).value)          # 0 * inf is NaN, not 0
    assert math.isnan(fx.sub(fx.Num(inf), fx.Num(inf)).value)      # inf - inf is NaN, not 0
    assert fx.add(fx.Num(0.1), fx.Num(0.2)).value == 0.1 + 0.2     # no rounding of our own
    assert fx.mul(fx.Num(-2.0), fx.Num(0.0)).value == 0.0 and \
        math.copysign(1, fx.mul(fx.Num(-2.0), fx.Num(0.0)).value) == -1  # -0 kept


def test_folded_constants_in_the_c_are_exact(tmp_path):
    c = _c_of(tmp_path, "0.1 + 0.2 + time")
    assert "0.30000000000000004" in c      # 0.1 + 0.2 in binary64
    assert "INFINITY" not in c and "NAN" not in c


@pytest.mark.parametrize("expr, col, words", [
    ("1e308*10", 7, "overflows"),
    ("1e400", 7, "too large for a Real"),
])
def test_an_overflowing_constant_is_a_positioned_error(tmp_path, expr, col, words):
    proc = _check(tmp_path, f"model M\n  Real a;\nequation\n  a = {expr} + time;\nend M;\n")
    _error_at(proc, 4, col, words)


@pytest.mark.parametrize("expr, words", [
    # casadi folds t - t to 0, then 1/0 to +inf, -1/0 to +inf too and inf - inf to 0
    ("(1/(time - time)) - (1/(time - time))", "division by zero in '1 / (time - time)'"),
    ("exp(1000) + time", "'exp(1000)' is inf"),
    ("sqrt(-1) + time", "'sqrt(-1)' is nan"),
])
def test_what_casadi_would_fold_to_inf_or_nan_is_a_positioned_error(tmp_path, expr, words):
    proc = _check(tmp_path, f"model M\n  Real a;\nequation\n  a = {expr};\nend M;\n",
                  "--emit", "c")
    _error_at(proc, 4, 3, words)


def test_a_constant_condition_selects_its_branch_before_a_division(tmp_path):
    c = _c_of(tmp_path, "if 1 > 2 then 1/0 else 5 + time")
    assert "5.0" in c


# ------------------------------------------------------------ div, mod, rem

@pytest.mark.parametrize("call", ["mod(3, 0)", "rem(3, 0)", "div(3, 0)"])
def test_integer_division_by_constant_zero(tmp_path, call):
    # was: mod and rem 3, so Real x[mod(3,0)+1] had 4 elements
    proc = _check(tmp_path, f"model M\n  Real x[{call} + 1];\nequation\n"
                            "  x = fill(time, size(x, 1));\nend M;\n")
    _error_at(proc, 2, 10, f"division by zero in '{call}'")


def test_integer_division_by_a_zero_parameter_names_the_divisor(tmp_path):
    proc = _check(tmp_path, "model M\n  parameter Integer k = 0;\n  Real x[div(3, k) + 1];\n"
                            "equation\n  x = fill(time, size(x, 1));\nend M;\n")
    _error_at(proc, 3, 10, "division by zero in this expression: 'k' is 0")
    assert "floor" not in proc.stderr and "ceil" not in proc.stderr  # not the desugared text


def test_integer_division_by_nonzero_constants_still_folds(tmp_path):
    # Modelica: div(7, 2) = 3, mod(-7, 2) = 1, rem(-7, 2) = -1 -> an array of 3 + 1 + 1 - 1
    proc = _check(tmp_path, "model M\n  Real x[div(7, 2) + mod(-7, 2) + rem(-7, 2)];\n"
                            "equation\n  x = fill(time, size(x, 1));\nend M;\n",
                  "--emit", "causal")
    assert proc.returncode == 0, proc.stderr
    assert "x[3] :=" in proc.stdout and "x[4]" not in proc.stdout


_RUNTIME_DIVISOR = """model M
  parameter Real k = 2;
  Real a, b, c, x;
equation
  x = if time < 0.5 then 1 else 0;
  a = div(time + 3, k);
  b = if x > 0.5 then mod(time + 3, x) else 0;
  c = rem(time + 7, x);
end M;
"""


def test_a_divisor_that_becomes_zero_at_run_time_names_the_call_as_written(tmp_path):
    out = tmp_path / "out.csv"
    proc = mdlc("simulate", _model(tmp_path, _RUNTIME_DIVISOR), "--stop-time", "1",
                "--interval", "0.25", "--output", out)
    assert proc.returncode == 2, proc.stderr
    # x drops to 0 at t = 0.5: rem's divisor; mod's branch is not taken there
    assert "at t = 0.5: division by zero in 'rem(time + 7, x)' (M.mdl:8:7)" in proc.stderr
    assert "mod(" not in proc.stderr and "floor" not in proc.stderr
    rows = read_csv(out)
    # the rows before it: div(3.25, 2) = 1, mod(3.25, 1) = 0.25, rem(7.25, 1) = 0.25
    assert rows["time"][1] == 0.25
    assert (rows["a"][1], rows["b"][1], rows["c"][1]) == (1.0, 0.25, 0.25)


def test_a_parameter_divisor_set_to_zero_names_the_call(tmp_path):
    proc = mdlc("simulate", _model(tmp_path, _RUNTIME_DIVISOR), "--stop-time", "0.4",
                "--param", "k=0", "--output", tmp_path / "out.csv")
    assert proc.returncode == 2, proc.stderr
    assert "division by zero in 'div(time + 3, k)' (M.mdl:6:7)" in proc.stderr


# ------------------------------------------------------------ experiment values

@pytest.mark.parametrize("args, col, words", [
    ("Interval = 0", 25, "Interval must be positive"),
    ("Interval = -1e-3", 25, "Interval must be positive"),
    ("Tolerance = -1e400", 38, "too large for a Real"),
    ("Tolerance = -1e-3", 25, "Tolerance must lie between 0 and 1"),
    ("Tolerance = 10", 25, "Tolerance must lie between 0 and 1"),
    ("StartTime = 2, StopTime = 1", 40, "StopTime (1) must be after StartTime (2)"),
])
def test_experiment_values_are_checked_with_their_position(tmp_path, args, col, words):
    proc = _check(tmp_path, "model M\n  Real x(start = 1, fixed = true);\nequation\n"
                            f"  der(x) = -x;\n  annotation(experiment({args}));\nend M;\n")
    _error_at(proc, 5, col, words)


def test_good_experiment_values_pass(tmp_path):
    proc = _check(tmp_path, "model M\n  Real x(start = 1, fixed = true);\nequation\n"
                            "  der(x) = -x;\n  annotation(experiment(StartTime = 0, StopTime = 2,"
                            " Interval = 0.1, Tolerance = 1e-8));\nend M;\n")
    assert proc.returncode == 0, proc.stderr


# ------------------------------------------------------------ singular linear blocks

def test_constant_singular_linear_block_names_its_equations(tmp_path):
    # was: check and build passed, the simulator said "variable 'x' is inf"
    proc = _check(tmp_path, "model M\n  Real x, y;\nequation\n  x + y = 1;\n"
                            "  2*x + 2*y = 2;\nend M;\n")
    _error_at(proc, 4, 3, "rank 1, not 2")
    assert "M.mdl:4:3: x + y = 1" in proc.stderr
    assert "M.mdl:5:3: 2 * x + 2 * y = 2" in proc.stderr


def test_a_constant_zero_coefficient_is_singular(tmp_path):
    proc = _check(tmp_path, "model M\n  Real x, z;\nequation\n  x = time;\n  z - z = x;\nend M;\n")
    _error_at(proc, 5, 3, "the coefficient of z is 0")


def test_rank_is_exact_not_thresholded(tmp_path):
    # a tiny but nonzero determinant (1e-300) is regular: the block is solved, not refused
    from fractions import Fraction
    from mdlc.structure.singular import _rank
    assert _rank([{0: Fraction(1), 1: Fraction(1)}, {0: Fraction(1), 1: Fraction(1 + 2**-52)}]) == 2
    assert _rank([{0: Fraction(1), 1: Fraction(1)}, {0: Fraction(3), 1: Fraction(3)}]) == 1
    proc = _check(tmp_path, "model M\n  Real x, y;\nequation\n  x + y = time;\n"
                            "  x + (1 + 1e-15)*y = 1;\nend M;\n")
    assert proc.returncode == 0, proc.stderr


def test_parameter_coefficients_are_left_to_run_time(tmp_path):
    # a = 2 makes the block singular, but --param may change a: no compile-time verdict
    proc = _check(tmp_path, "model M\n  parameter Real a = 2;\n  Real x, y;\nequation\n"
                            "  x + y = time;\n  a*x + 2*y = 1;\nend M;\n")
    assert proc.returncode == 0, proc.stderr


# ------------------------------------------------------------ endless loops in functions

_LOOPS = """
function spin
  input Real x;
  output Real y;
algorithm
  y := x;
  while y > 0 loop
    y := y + 1;
  end while;
end spin;

function collatz "steps of the Collatz sequence from n down to 1"
  input Real n;
  output Real steps;
protected
  Real m;
algorithm
  m := n;
  steps := 0;
  while m > 1 loop
    if mod(m, 2) == 0 then
      m := m / 2;
    else
      m := 3*m + 1;
    end if;
    steps := steps + 1;
  end while;
end collatz;

model M
  Real a, b;
equation
  a = collatz(27);
  b = if time > 0.5 then spin(time) else 0;
end M;
"""


def test_an_endless_while_loop_stops_the_run_naming_the_function(tmp_path):
    out = tmp_path / "out.csv"
    proc = mdlc("simulate", _model(tmp_path, _LOOPS), "--stop-time", "1", "--interval", "0.1",
                "--output", out)
    assert proc.returncode == 2, proc.stderr
    assert "function spin (M.mdl:2): more than 100000000 loop iterations" in proc.stderr
    rows = read_csv(out)
    # the rows before the endless call are kept, with the real function's value:
    # 27 takes 111 Collatz steps (a loop of 111 iterations is far below the limit)
    assert rows["time"][-1] == pytest.approx(0.5)
    assert set(rows["a"]) == {111.0}


# ------------------------------------------------------------ external C

def _external(tmp_path: Path, c_name: str, annotation: str) -> Path:
    (tmp_path / "twice.c").write_text("double twice(double x) { return 2*x; }\n")
    return _model(tmp_path, f'function f\n  input Real u;\n  output Real y;\n  external "C" '
                            f'y = {c_name}(u) annotation({annotation});\nend f;\n\nmodel M\n'
                            '  Real y;\nequation\n  y = f(time);\nend M;\n')


@pytest.mark.parametrize("c_name, annotation, words", [
    ("twice", r'Include = "#include \"missing.h\""', "the Include file 'missing.h'"),
    ("twice", r'Include = "#include \"twice.c\"", IncludeDirectory = ".", Library = "nolibx"',
     "the library 'nolibx'"),
    ("thrice", r'Include = "#include \"twice.c\"", IncludeDirectory = "."',
     "the C function 'thrice' that external function 'f' calls is not defined"),
])
def test_external_c_faults_are_positioned_at_the_declaration(tmp_path, c_name, annotation,
                                                             words):
    proc = mdlc("build", _external(tmp_path, c_name, annotation), "-o", tmp_path / "sim",
                "--no-cache")
    _error_at(proc, 4, 3, words)
    assert "ld returned" not in proc.stderr and "fatal error" not in proc.stderr


@pytest.mark.parametrize("c_name, annotation, words", [
    ("twice", r'Include = "#include \"missing.h\""', "the Include file 'missing.h'"),
    ("thrice", r'Include = "#include \"twice.c\"", IncludeDirectory = "."',
     "the C function 'thrice' that external function 'f' calls is not defined"),
])
def test_the_fmu_build_positions_external_c_faults_too(tmp_path, c_name, annotation, words):
    proc = mdlc("fmu", _external(tmp_path, c_name, annotation), "-o", tmp_path / "m.fmu")
    _error_at(proc, 4, 3, words)
    assert "undefined reference" not in proc.stderr and "fatal error" not in proc.stderr


def test_an_error_inside_the_users_c_file_keeps_gccs_message(tmp_path):
    path = _external(tmp_path, "twice", r'Include = "#include \"twice.c\"", IncludeDirectory = "."')
    (tmp_path / "twice.c").write_text("double twice(double x) { return 2*x }\n")
    proc = mdlc("build", path, "-o", tmp_path / "sim", "--no-cache")
    assert proc.returncode == 1
    assert "twice.c:1:" in proc.stderr and "expected" in proc.stderr
    assert "bug in mdlc" not in proc.stderr
