"""Array subscripts and operators as the MLS defines them (10.5, 10.6): each
subscript selects along its own dimension, `^` of a square matrix is the
matrix power, `.^` the element-wise one. Values are checked by hand."""
from __future__ import annotations

import pytest

from mdlc.ir.source import MdlcError

from helpers import compiled


def values(body: str) -> dict[str, float]:
    f = compiled(f"model M\n{body}\nend M;", "M", "flat").flat
    return {n: v.value for n, v in f.variables.items()}


def array(vals: dict[str, float], name: str, shape: tuple[int, ...]):
    if len(shape) == 1:
        return [vals[f"{name}[{i}]"] for i in range(1, shape[0] + 1)]
    return [[vals[f"{name}[{i},{j}]"] for j in range(1, shape[1] + 1)]
            for i in range(1, shape[0] + 1)]


X = "  parameter Real x[2,2] = {{1,2},{3,4}};\n" \
    "  parameter Real z[3,3] = {{1,2,3},{4,5,6},{7,8,9}};\n"


def test_slices_select_along_their_own_dimension():
    v = values(X + "  parameter Real c[2] = x[:, 1];\n  parameter Real r[2] = x[2, :];\n"
               "  parameter Real s[2,2] = z[{1,3}, 2:3];\n  parameter Real l[3] = z[:, end];\n"
               "  parameter Real k[2] = z[end, 1:2];\n  parameter Real t[3,2] = z[:, {3,1}];")
    assert array(v, "c", (2,)) == [1, 3]  # column 1, not row 1
    assert array(v, "r", (2,)) == [3, 4]
    assert array(v, "s", (2, 2)) == [[2, 3], [8, 9]]
    assert array(v, "l", (3,)) == [3, 6, 9]
    assert array(v, "k", (2,)) == [7, 8]
    assert array(v, "t", (3, 2)) == [[3, 1], [6, 4], [9, 7]]


def test_matrix_power_is_the_repeated_matrix_product():
    v = values(X + "  parameter Real m[2,2] = [1,2;1,2]^2;\n  parameter Real i[2,2] = x^0;\n"
               "  parameter Real c[2,2] = x^3;\n  parameter Real e[2,2] = x.^2;\n"
               "  parameter Real one[2,2] = x^1;")
    assert array(v, "m", (2, 2)) == [[3, 6], [3, 6]]
    assert array(v, "i", (2, 2)) == [[1, 0], [0, 1]]
    assert array(v, "c", (2, 2)) == [[37, 54], [81, 118]]  # x*x*x by hand
    assert array(v, "e", (2, 2)) == [[1, 4], [9, 16]]
    assert array(v, "one", (2, 2)) == [[1, 2], [3, 4]]


def test_products_of_matrices_and_vectors():
    v = values(X + "  parameter Real mv[2] = x*{1,2};\n  parameter Real vm[2] = {1,2}*x;\n"
               "  parameter Real s = {1,2}*{3,4};\n  parameter Real mm[2,2] = x*x;")
    assert array(v, "mv", (2,)) == [5, 11]
    assert array(v, "vm", (2,)) == [7, 10]
    assert v["s"] == 11
    assert array(v, "mm", (2, 2)) == [[7, 10], [15, 22]]


@pytest.mark.parametrize("expr, words", [("z[1:2, :]^2", "square matrix"),
                                          ("x^(-1)", "Integer >= 0"),
                                          ("x^1.5", "Integer >= 0")])
def test_bad_matrix_powers_are_errors_with_a_position(expr, words):
    with pytest.raises(MdlcError) as err:
        values(X + f"  parameter Real p[2,2] = {expr};")
    assert words in str(err.value) and err.value.diagnostics[0].span.line == 4
