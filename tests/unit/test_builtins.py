"""Builtin functions and operators of MLS chapters 3 and 10, each against the
value the MLS defines (computed here independently, mostly with numpy)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mdlc.ir.source import MdlcError

from helpers import compiled

A = [1.5, -2.0, 4.0]
B = [0.5, 3.0, -1.0]
M = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]


def _lit(v) -> str:
    if isinstance(v, list):
        return "{" + ", ".join(_lit(x) for x in v) + "}"
    return repr(float(v))


def values(decls: str) -> dict:
    """Elaborate a model of parameters; their compile-time values by name."""
    text = (f"model M\n  parameter Real a[3] = {_lit(A)};\n  parameter Real b[3] = {_lit(B)};\n"
            f"  parameter Real m[3, 3] = {_lit(M)};\n{decls}\nend M;\n")
    flat = compiled(text, "M", "flat").flat
    return {n: v.value for n, v in flat.variables.items()}


def array(vals: dict, name: str, shape: tuple[int, ...]) -> np.ndarray:
    out = np.empty(shape)
    for idx in np.ndindex(*shape):
        out[idx] = vals[f"{name}[{','.join(str(i + 1) for i in idx)}]"]
    return out


def test_vector_and_matrix_algebra():
    v = values("  parameter Real c[3] = cross(a, b);\n"
               "  parameter Real s[3] = skew(a) * b;\n"
               "  parameter Real o[3, 3] = outerProduct(a, b);\n"
               "  parameter Real t[3, 3] = transpose(m);\n"
               "  parameter Real y[3, 3] = symmetric(m);\n"
               "  parameter Real d[3, 3] = diagonal(a);\n"
               "  parameter Real i[3, 3] = identity(3);")
    a, b, m = np.array(A), np.array(B), np.array(M)
    assert np.allclose(array(v, "c", (3,)), np.cross(a, b))
    assert np.allclose(array(v, "s", (3,)), np.cross(a, b))  # skew(x)*y = cross(x, y)
    assert np.allclose(array(v, "o", (3, 3)), np.outer(a, b))
    assert np.allclose(array(v, "t", (3, 3)), m.T)
    assert np.allclose(array(v, "y", (3, 3)), np.triu(m) + np.triu(m, 1).T)
    assert np.allclose(array(v, "d", (3, 3)), np.diag(a))
    assert np.allclose(array(v, "i", (3, 3)), np.eye(3))


def test_construction_and_concatenation():
    v = values("  parameter Real l[5] = linspace(-1, 3, 5);\n"
               "  parameter Real c1[6] = cat(1, a, b);\n"
               "  parameter Real c2[3, 6] = cat(2, m, m[:, 1:3]);\n"
               "  parameter Real c3[4, 3] = cat(1, m, {b});\n"
               "  parameter Real f[2, 3] = fill(2.5, 2, 3);\n"
               "  parameter Real z[2] = zeros(2) + ones(2);")
    m = np.array(M)
    assert np.allclose(array(v, "l", (5,)), np.linspace(-1, 3, 5))
    assert np.allclose(array(v, "c1", (6,)), np.concatenate([A, B]))
    assert np.allclose(array(v, "c2", (3, 6)), np.concatenate([m, m], axis=1))
    assert np.allclose(array(v, "c3", (4, 3)), np.concatenate([m, [B]], axis=0))
    assert np.allclose(array(v, "f", (2, 3)), np.full((2, 3), 2.5))
    assert np.allclose(array(v, "z", (2,)), [1, 1])


def test_dimension_conversions_and_reductions():
    v = values("  parameter Integer n1 = ndims(a);\n"
               "  parameter Integer n2 = ndims(m);\n"
               "  parameter Real s = scalar({{a[2]}});\n"
               "  parameter Real v[3] = vector({{1}, {2}, {3}});\n"
               "  parameter Real mc[3, 1] = matrix(a);\n"
               "  parameter Real sm = sum(m);\n"
               "  parameter Real pr = product(a);\n"
               "  parameter Real mn = min(m);\n"
               "  parameter Real mx = max(b);\n"
               "  parameter Real mr = max(a[i] * b[i] for i in 1:3);\n"
               "  parameter Integer sz = size(m, 2);")
    assert (v["n1"], v["n2"], v["s"], v["sz"]) == (1, 2, -2.0, 3)
    assert np.allclose(array(v, "v", (3,)), [1, 2, 3])
    assert np.allclose(array(v, "mc", (3, 1)), np.array(A).reshape(3, 1))
    assert v["sm"] == np.sum(M) and v["pr"] == np.prod(A)
    assert v["mn"] == np.min(M) and v["mx"] == np.max(B)
    assert v["mr"] == np.max(np.array(A) * np.array(B))


def test_end_in_subscripts_is_the_size_of_its_dimension():
    v = values("  parameter Real e1 = a[end];\n"
               "  parameter Real e2 = m[end - 1, end];\n"
               "  parameter Real e3 = a[integer(end / 2)];\n"
               "  parameter Real e4[2] = b[end - 1:end];\n"
               "  parameter Real e5 = m[end, a[end] - 3];")  # the inner end is a's
    assert (v["e1"], v["e2"], v["e3"]) == (A[2], M[1][2], A[0])
    assert (v["e4[1]"], v["e4[2]"], v["e5"]) == (B[1], B[2], M[2][0])


def test_integer_functions_and_scalar_mathematics():
    v = values("  parameter Real d1 = div(7, 2);\n  parameter Real d2 = div(-7, 2);\n"
               "  parameter Real m1 = mod(-7, 3);\n  parameter Real r1 = rem(-7, 3);\n"
               "  parameter Real c = ceil(-1.5);\n  parameter Real f = floor(-1.5);\n"
               "  parameter Integer i = integer(-1.5);\n  parameter Real s = sign(-3);\n"
               "  parameter Real q = sqrt(2);\n  parameter Real at = atan2(1, -1);")
    # MLS 3.7.1: div truncates toward zero, mod(x, y) = x - floor(x/y)*y,
    # rem(x, y) = x - div(x, y)*y, integer(x) = floor(x)
    assert (v["d1"], v["d2"], v["m1"], v["r1"]) == (3, -3, 2, -1)
    assert (v["c"], v["f"], v["i"], v["s"]) == (-1, -2, -2, -1)
    assert math.isclose(v["q"], math.sqrt(2)) and math.isclose(v["at"], 3 * math.pi / 4)


def test_semi_linear_smooth_no_event_and_homotopy():
    v = values("  parameter Real p = semiLinear(2, 3, 5);\n"
               "  parameter Real n = semiLinear(-2, 3, 5);\n"
               "  parameter Real e[3] = semiLinear(a, 2, 10);\n"
               "  parameter Real s = smooth(1, if a[1] > 0 then a[1] ^ 2 else 0);\n"
               "  parameter Real ne = noEvent(if a[2] > 0 then 1 else -1);\n"
               "  parameter Real h1 = homotopy(actual = a[3], simplified = 0);\n"
               "  parameter Real h2 = homotopy(a[1], simplified = a[2]);")
    # MLS 3.7.2.5: semiLinear(x, k+, k-) = if x >= 0 then k+*x else k-*x
    assert (v["p"], v["n"]) == (6, -10)
    assert [v[f"e[{k}]"] for k in (1, 2, 3)] == [2 * A[0], 10 * A[1], 2 * A[2]]
    assert (v["s"], v["ne"]) == (A[0] ** 2, -1)
    assert (v["h1"], v["h2"]) == (A[2], A[0])  # homotopy's value is `actual`


@pytest.mark.parametrize("decl, message", [
    ("parameter Real x[3] = cross(a, {1, 2});", "vectors of 3 elements"),
    ("parameter Real x = scalar(a);", "every size is 1"),
    ("parameter Real x[9] = vector(m);", "at most one size above 1"),
    ("parameter Real x[3] = transpose(a);", "two or more dimensions"),
    ("parameter Real x[6] = cat(1, a, m);", "one number of dimensions"),
    ("parameter Real x[3, 6] = cat(1, m, {{1, 2}});", "sizes other than dimension 1"),
    ("parameter Real x[1] = linspace(0, 1, 1);", "n >= 2"),
    ("parameter Real x = homotopy(actual = 1);", "takes two arguments"),
    ("parameter Real x = homotopy(actual = 1, simple = 0);", "no argument 'simple'"),
    ("Real x = delay(time, 0.1);", "delay() is not supported"),
    ("Real x = spatialDistribution(time);", "spatialDistribution() is not supported"),
    ("parameter Real x = smooth(a[1]);", "smooth() takes 2"),
    ("parameter Real x = a[end + 1];", "out of range"),
])
def test_wrong_arguments_are_positioned_errors(decl, message):
    with pytest.raises(MdlcError) as info:
        values("  " + decl)
    d = info.value.diagnostics[0]
    assert d.span.file == "test.mdl" and d.span.line == 5
    assert message in d.message


def test_matrix_constructor_concatenates_arrays():
    v = values("  parameter Real c[3, 2] = [a, b];\n"
               "  parameter Real r[1, 4] = [-1, zeros(1, 2), 1];\n"
               "  parameter Real k[4, 3] = [m; transpose(matrix(b))];\n"
               "  parameter Real f[2, 3] = fill(a, 2);")
    a, b, m = np.array(A), np.array(B), np.array(M)
    assert np.allclose(array(v, "c", (3, 2)), np.column_stack([a, b]))
    assert np.allclose(array(v, "r", (1, 4)), [[-1, 0, 0, 1]])
    assert np.allclose(array(v, "k", (4, 3)), np.vstack([m, b]))
    assert np.allclose(array(v, "f", (2, 3)), np.vstack([a, a]))
