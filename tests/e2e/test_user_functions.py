"""User functions end to end: inlined algorithm functions, a while loop compiled
to C, external "C" functions from a .c file next to the model, each against a
closed-form or independently computed truth."""
from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import mdlc

SAN = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=all",
       "-O1", "-g"]

TAYLOR = """
function taylorExp "exp(x) by its first n terms, with a cap"
  input Real x;
  input Integer n = 6;
  output Real y;
protected
  Real term;
algorithm
  y := 1;
  term := 1;
  for k in 1:n-1 loop
    term := term*x/k;
    y := y + term;
  end for;
  if y > 50 then
    y := 50;
  end if;
end taylorExp;

model Taylor
  Real x(start = 0, fixed = true);
  Real r;
equation
  der(x) = taylorExp(time);
  r = taylorExp(2*time - 1, 4);
  annotation(experiment(StopTime = 1));
end Taylor;
"""

NEWTON = """
function nsqrt "square root by Newton's iteration"
  input Real a;
  output Real y;
protected
  Real e;
algorithm
  y := if a > 1 then a else 1;
  e := y*y - a;
  while abs(e) > 1e-14*max(a, 1) loop
    y := 0.5*(y + a/y);
    e := y*y - a;
  end while;
end nsqrt;

model NewtonSqrt
  Real x(start = 1, fixed = true);
  Real r;
equation
  der(x) = 1 + 10*time;
  r = nsqrt(x);
end NewtonSqrt;
"""

CTRL_C = """/* a saturated gain: k*u limited to [-1, 1] */
double gain_sat(double u, double k)
{
    double y = k * u;
    return y > 1.0 ? 1.0 : (y < -1.0 ? -1.0 : y);
}
"""

GAIN_SAT = """
function gainSat
  input Real u;
  input Real k;
  output Real y;
external "C" y = gain_sat(u, k)
  annotation(Include = "#include \\"ctrl.c\\"", IncludeDirectory = "csrc");
end gainSat;
"""

EXT_CONT = GAIN_SAT + """
model ExtCont
  Real x(start = 2, fixed = true);
equation
  der(x) = -gainSat(x, 2);
  annotation(experiment(StopTime = 2));
end ExtCont;
"""

EXT_SAMPLED = GAIN_SAT + """
model ExtSampled
  discrete Real u(start = 0);
  Real x(start = 1, fixed = true);
equation
  der(x) = u;
  when sample(0, 0.1) then
    u = gainSat(-x, 5);
  end when;
  annotation(experiment(StopTime = 1));
end ExtSampled;
"""

LOOP = NEWTON.replace("model NewtonSqrt", "model InLoop").replace("end NewtonSqrt;", "end InLoop;") \
    .replace("r = nsqrt(x);", "r = nsqrt(r + x) - 1;")


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.mdl"
    path.write_text(text)
    (tmp_path / "csrc").mkdir(exist_ok=True)
    (tmp_path / "csrc" / "ctrl.c").write_text(CTRL_C)
    return path


def test_inlined_if_and_for_function(tmp_path, simulate):
    res = simulate(_write(tmp_path, "Taylor", TAYLOR))
    t = res.time
    # x = integral of the 6-term Taylor polynomial of exp (below the cap on [0, 1])
    x_true = sum(t ** (k + 1) / math.factorial(k + 1) for k in range(6))
    assert np.max(np.abs(res.columns["x"] - x_true)) < 1e-5
    u = 2 * t - 1
    r_true = sum(u ** k / math.factorial(k) for k in range(4))
    assert np.max(np.abs(res.columns["r"] - r_true)) < 1e-12
    # inlined: no hidden call results, no C function for it
    assert set(res.names) == {"x", "der(x)", "r"}


def test_while_loop_function_runs_in_c(tmp_path, simulate):
    path = _write(tmp_path, "NewtonSqrt", NEWTON)
    res = simulate(path)
    x_true = 1 + res.time + 5 * res.time ** 2
    assert np.max(np.abs(res.columns["x"] - x_true)) < 1e-6
    assert np.max(np.abs(res.columns["r"] - np.sqrt(res.columns["x"]))) < 1e-12
    assert set(res.names) == {"x", "der(x)", "r"}  # the call's hidden variable is no column
    keep = tmp_path / "c"
    proc = mdlc("build", path, "-o", tmp_path / "sim", "--keep-c", keep)
    assert proc.returncode == 0, proc.stderr
    text = (keep / "model.c").read_text()
    assert "static double fn_nsqrt(double l_a)" in text and "while (" in text


def test_external_c_function_in_an_equation(tmp_path, simulate):
    res = simulate(_write(tmp_path, "ExtCont", EXT_CONT))
    t = res.time
    # der(x) = -sat(2x): slope -1 until x = 1/2 at t = 1.5, then x = exp(-2 (t - 1.5)) / 2
    x_true = np.where(t < 1.5, 2 - t, 0.5 * np.exp(-2 * (t - 1.5)))
    assert np.max(np.abs(res.columns["x"] - x_true)) < 1e-5


def test_external_c_function_in_a_sampled_when(tmp_path, simulate):
    res = simulate(_write(tmp_path, "ExtSampled", EXT_SAMPLED))
    # the discrete controller: u_k = sat(-5 x_k) held over [0.1 k, 0.1 (k + 1))
    x, xs = 1.0, []
    for _ in range(10):
        u = max(-1.0, min(1.0, -5 * x))
        xs.append((x, u))
        x += 0.1 * u
    for k, (xk, uk) in enumerate(xs):
        tk = 0.1 * k + 0.05  # mid-interval rows: away from the event instants
        i = int(np.argmin(np.abs(res.time - tk)))
        assert res.columns["u"][i] == pytest.approx(uk, abs=1e-9)
        assert res.columns["x"][i] == pytest.approx(xk + uk * (res.time[i] - 0.1 * k), abs=1e-6)


def test_opaque_call_in_an_algebraic_loop_is_a_positioned_error(tmp_path):
    path = _write(tmp_path, "InLoop", LOOP)
    proc = mdlc("check", path)
    assert proc.returncode == 1
    assert "nsqrt" in proc.stderr and "algebraic loop" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"{path}:" in proc.stderr or "InLoop.mdl:" in proc.stderr


@pytest.mark.parametrize("name,text", [("NewtonSqrt", NEWTON), ("ExtCont", EXT_CONT)])
def test_function_models_are_sanitizer_clean(tmp_path, name, text):
    from mdlc.build import build_executable
    from mdlc.driver import compile_model, load
    c = compile_model(load(str(_write(tmp_path, name, text))))
    exe = build_executable(c.sources, tmp_path / "sim", extra_flags=SAN, cache=False)
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    proc = subprocess.run([str(exe), "--quiet", "--output", str(tmp_path / "out.csv")],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "runtime error" not in proc.stderr and "Sanitizer" not in proc.stderr


def test_fmu_packages_the_external_c_code(tmp_path):
    import zipfile
    fmpy = pytest.importorskip("fmpy")
    path = _write(tmp_path, "ExtCont", EXT_CONT)
    fmu = tmp_path / "ExtCont.fmu"
    proc = mdlc("fmu", path, "-o", fmu)
    assert proc.returncode == 0, proc.stderr
    names = zipfile.ZipFile(fmu).namelist()
    assert "sources/external/include0/ctrl.c" in names
    assert "sources/external/build.json" in names
    res = fmpy.simulate_fmu(str(fmu), stop_time=2.0, fmi_type="CoSimulation")
    assert res["x"][-1] == pytest.approx(0.5 * math.exp(-1.0), abs=1e-5)
