"""Builtin array functions and operators of MLS chapter 10 (and a few of
chapter 3): part of the Elaborator (a mixin, see elaborator.py).

Arrays have sizes known when the model is compiled, so every function here
works on the nested lists of scalar expressions (elaborate/values.py) and
gives one: ndims, scalar, vector, matrix, transpose, outerProduct, symmetric,
cross, skew, identity, diagonal, linspace, cat, semiLinear, homotopy.
The operators that need a run-time memory (delay, spatialDistribution) and
the ones that make strings are reported as not supported, where they stand.
"""
from __future__ import annotations

from ..ir import ast
from ..ir import expr as fx
from ..ir.source import MdlcError
from .instances import Ctx
from .values import Value, _arith, _flat_list, _shape

# name -> (least, most) number of positional arguments
ARRAY_BUILTINS = {
    "ndims": (1, 1), "scalar": (1, 1), "vector": (1, 1), "matrix": (1, 1),
    "transpose": (1, 1), "outerProduct": (2, 2), "symmetric": (1, 1), "cross": (2, 2),
    "skew": (1, 1), "identity": (1, 1), "diagonal": (1, 1), "linspace": (3, 3),
    "cat": (2, 1 << 30), "semiLinear": (3, 3), "homotopy": (0, 2),
}

_NOT_SUPPORTED = {
    "delay": "delay() needs a memory of past values at run time",
    "spatialDistribution": "spatialDistribution() needs a memory of a distributed "
                           "quantity at run time",
    "String": "strings are only supported in the messages of assert() and terminate()",
    "getInstanceName": "strings are only supported in the messages of assert() and "
                       "terminate()",
    "cardinality": "cardinality() (deprecated in MLS 3.5)",
}


class Builtins:
    """The array builtins of Elaborator (a mixin of it): uses its flatten()
    and _structural_int()."""

    def _array_builtin(self, node: ast.Call, ctx: Ctx) -> Value:
        name = node.func.dotted
        least, most = ARRAY_BUILTINS[name]
        if name == "homotopy":
            return self._homotopy(node, ctx)
        if not least <= len(node.args) <= most or node.named_args:
            count = str(least) if least == most else f"at least {least}"
            raise MdlcError(f"{name}() takes {count} argument(s), got {len(node.args)}",
                            node.span)
        if name == "identity":
            n = self._structural_int(node.args[0], ctx)
            return [[fx.Num(1.0 if i == j else 0.0) for j in range(n)] for i in range(n)]
        if name == "cat":
            k = self._structural_int(node.args[0], ctx)
            return _cat(k, [self.flatten(a, ctx) for a in node.args[1:]], node)
        if name == "linspace":
            x1, x2 = (_scalar_arg(self.flatten(a, ctx), a, name) for a in node.args[:2])
            n = self._structural_int(node.args[2], ctx)
            if n < 2:
                raise MdlcError(f"linspace(x1, x2, n) needs n >= 2, got {n}", node.args[2].span)
            step = _arith("/", fx.sub(x2, x1), fx.Num(float(n - 1)))
            return [x1 if k == 0 else fx.add(x1, _arith("*", fx.Num(float(k)), step))
                    for k in range(n)]
        args = [self.flatten(a, ctx) for a in node.args]
        if name == "semiLinear":
            return _semi_linear(*args, node=node)
        return _ARRAY_FUNCTIONS[name](node, *args)

    def _homotopy(self, node: ast.Call, ctx: Ctx) -> Value:
        """homotopy(actual, simplified): `actual` (MLS 3.7.4.4: a simulator may use
        the simplified expression to find the initial values; mdlc does not)."""
        given = dict(zip(("actual", "simplified"), node.args))
        for key, value in node.named_args:
            if key not in ("actual", "simplified") or key in given:
                raise MdlcError(f"homotopy() has no argument '{key}' (or it is given twice); "
                                "it takes actual and simplified", value.span)
            given[key] = value
        if set(given) != {"actual", "simplified"}:
            raise MdlcError("homotopy() takes two arguments: homotopy(actual = ..., "
                            "simplified = ...)", node.span)
        return self.flatten(given["actual"], ctx)

    def _unsupported_builtin(self, node: ast.Call) -> None:
        name = node.func.dotted
        raise MdlcError(f"{name}() is not supported: {_NOT_SUPPORTED[name]}", node.span)


def _scalar_arg(v: Value, arg: ast.Expr, name: str) -> fx.Expr:
    if isinstance(v, list):
        raise MdlcError(f"{name}(): this argument must be a scalar", arg.span)
    return v


def _dims(v: Value, node: ast.Call, want: tuple[int, ...], what: str) -> list[int]:
    shape = _shape(v)
    if len(shape) not in want:
        raise MdlcError(f"{node.func.dotted}() needs {what}, got "
                        f"{'a scalar' if not shape else 'an array of size ' + str(shape)}",
                        node.span)
    return shape


def _ndims(node, a):
    return fx.Num(float(len(_shape(a))))


def _scalar(node, a):
    if any(d != 1 for d in _shape(a)):
        raise MdlcError(f"scalar() needs an array whose every size is 1, got size {_shape(a)}",
                        node.span)
    return _flat_list(a)[0]


def _vector(node, a):
    """A vector of the elements; at most one size of `a` may exceed 1 (MLS 10.3.5)."""
    if sum(1 for d in _shape(a) if d > 1) > 1:
        raise MdlcError(f"vector() needs an array with at most one size above 1, got size "
                        f"{_shape(a)}", node.span)
    return _flat_list(a)


def _matrix(node, a):
    """The first two dimensions of `a` as a matrix; the others must be 1 (MLS 10.3.5)."""
    shape = _shape(a)
    if len(shape) == 0:
        return [[a]]
    if len(shape) == 1:
        return [[x] for x in a]
    if any(d != 1 for d in shape[2:]):
        raise MdlcError(f"matrix() needs the sizes after the second to be 1, got {shape}",
                        node.span)
    return [[_flat_list(x)[0] for x in row] for row in a]


def _transpose(node, a):
    shape = _dims(a, node, tuple(range(2, 64)), "an array of two or more dimensions")
    return [[a[i][j] for i in range(shape[0])] for j in range(shape[1])]


def _outer_product(node, x, y):
    _dims(x, node, (1,), "two vectors")
    _dims(y, node, (1,), "two vectors")
    return [[_arith("*", xi, yj) for yj in y] for xi in x]


def _symmetric(node, a):
    """B[i, j] = A[i, j] for i <= j, A[j, i] below the diagonal (MLS 10.3.6)."""
    n, m = _dims(a, node, (2,), "a square matrix")
    if n != m:
        raise MdlcError(f"symmetric() needs a square matrix, got size {[n, m]}", node.span)
    return [[a[i][j] if i <= j else a[j][i] for j in range(n)] for i in range(n)]


def _three(node, *vs):
    for v in vs:
        if _shape(v) != [3]:
            raise MdlcError(f"{node.func.dotted}() needs vectors of 3 elements, got size "
                            f"{_shape(v)}", node.span)


def _cross(node, x, y):
    _three(node, x, y)

    def term(i, j):  # x[i]*y[j] - x[j]*y[i]
        return fx.sub(_arith("*", x[i], y[j]), _arith("*", x[j], y[i]))
    return [term(1, 2), term(2, 0), term(0, 1)]


def _skew(node, x):
    """The matrix with skew(x) * y = cross(x, y)."""
    _three(node, x)
    z = fx.ZERO
    return [[z, fx.neg(x[2]), x[1]], [x[2], z, fx.neg(x[0])], [fx.neg(x[1]), x[0], z]]


def _diagonal(node, v):
    (n,) = _dims(v, node, (1,), "a vector")
    return [[v[i] if i == j else fx.ZERO for j in range(n)] for i in range(n)]


def _cat(k: int, arrays: list[Value], node: ast.Call) -> Value:
    """Concatenation along dimension k (MLS 10.4.2): the other sizes must agree."""
    shapes = [_shape(a) for a in arrays]
    nd = len(shapes[0])
    if nd == 0 or any(len(s) != nd for s in shapes):
        raise MdlcError(f"cat() needs arrays of one number of dimensions, got sizes "
                        f"{', '.join(str(s) for s in shapes)}", node.span)
    if not 1 <= k <= nd:
        raise MdlcError(f"cat({k}, ...): the arrays have {nd} dimension(s)", node.args[0].span)
    for s in shapes[1:]:
        if s[:k - 1] + s[k:] != shapes[0][:k - 1] + shapes[0][k:]:
            raise MdlcError(f"cat({k}, ...): the sizes other than dimension {k} differ "
                            f"({shapes[0]} and {s})", node.span)

    def join(parts: list, depth: int):
        if depth == k:
            return [x for p in parts for x in p]
        return [join([p[i] for p in parts], depth + 1) for i in range(len(parts[0]))]
    return join(arrays, 1)


def matrix_literal(rows: list[list[Value]], node: ast.MatrixLit) -> Value:
    """`[a, b; c, d]` = cat(1, cat(2, a, b), cat(2, c, d)), each element first made
    a matrix of at least two dimensions (MLS 10.4.2: a vector is a column)."""
    def promote(v: Value) -> Value:
        shape = _shape(v)
        if not shape:
            return [[v]]
        if len(shape) == 1:
            return [[x] for x in v]
        return v
    fake = ast.Call(ast.NameRef((ast.NamePart("cat"),), node.span), (), (), node.span)
    joined = [_cat(2, [promote(v) for v in row], fake) for row in rows]
    return _cat(1, joined, fake)


def _semi_linear(x, k_pos, k_neg, node):
    """semiLinear(x, k+, k-) = if x >= 0 then k+*x else k-*x (MLS 3.7.2.5), element-wise."""
    if isinstance(x, list) or isinstance(k_pos, list) or isinstance(k_neg, list):
        n = next(len(v) for v in (x, k_pos, k_neg) if isinstance(v, list))

        def item(v, i):
            if not isinstance(v, list):
                return v
            if len(v) != n:
                raise MdlcError("semiLinear(): the arguments have different sizes", node.span)
            return v[i]
        return [_semi_linear(item(x, i), item(k_pos, i), item(k_neg, i), node)
                for i in range(n)]
    return fx.If(fx.Compare(">=", x, fx.ZERO), _arith("*", k_pos, x), _arith("*", k_neg, x))


_ARRAY_FUNCTIONS = {
    "ndims": _ndims, "scalar": _scalar, "vector": _vector, "matrix": _matrix,
    "transpose": _transpose, "outerProduct": _outer_product, "symmetric": _symmetric,
    "cross": _cross, "skew": _skew, "diagonal": _diagonal,
}
