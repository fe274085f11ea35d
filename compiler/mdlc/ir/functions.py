"""User functions: `function` classes with algorithm sections or an
`external "C"` declaration (elaborate -> functions -> codegen).

In flat expressions a call of a user function is ir.expr.Call(func, args)
with `func` the function's qualified name (a key of FlatModel.functions) and
the arguments in the order of its inputs (named arguments and defaults
already resolved by elaborate).

Inside a function body, names are the function's own: Var('x') is the input,
output or protected variable x (scalars; arrays are expanded like model
variables, 'a[2]').

Example:
    function sat
      input Real u; input Real limit = 1; output Real y;
    algorithm
      y := if u > limit then limit else u;
    end sat;
becomes FlatFunction('Pkg.sat', inputs=(Param('u'), Param('limit', Num(1))),
outputs=(Param('y'),), body=(Assign('y', If(Compare('>', ...), ...)),))
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

from .expr import Expr
from .source import Span


@dataclass(frozen=True, slots=True)
class Param:
    name: str
    type: str = "Real"  # 'Real' | 'Integer' | 'Boolean'
    default: Expr | None = None  # inputs: the default value, in earlier inputs
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class Assign:
    target: str
    value: Expr
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class IfStatement:
    branches: tuple[tuple[Expr, tuple["Statement", ...]], ...]
    else_body: tuple["Statement", ...]
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class ForStatement:
    index: str  # a local name, read as Var(index)
    start: Expr  # range start:step:stop in the function's names
    step: Expr
    stop: Expr
    body: tuple["Statement", ...]
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class WhileStatement:
    condition: Expr
    body: tuple["Statement", ...]
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class Return:
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class Break:
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class CallStatement:
    """assert(cond, message) or terminate(message) inside an algorithm."""

    func: str  # 'assert' | 'terminate'
    args: tuple[Expr, ...]
    message: str = ""
    span: Span | None = None


Statement = Union[Assign, IfStatement, ForStatement, WhileStatement, Return, Break,
                  CallStatement]


@dataclass(frozen=True, slots=True)
class External:
    """`external "C" y = c_name(u, k) annotation(Include=..., Library=...)`.

    args are the function's input names in C argument order; output is the
    output the C function returns ('' for a void function, whose outputs are
    then passed by pointer, listed in args too).
    """

    c_name: str
    args: tuple[str, ...]
    output: str
    include: str = ""  # Include annotation: C text placed before the model code
    include_directories: tuple[str, ...] = ()  # absolute paths (IncludeDirectory)
    libraries: tuple[str, ...] = ()  # Library annotation: names for -l
    library_directories: tuple[str, ...] = ()  # absolute paths (LibraryDirectory)
    sources: tuple[str, ...] = ()  # absolute paths of C files to compile with the model
    span: Span | None = None


@dataclass(frozen=True, slots=True)
class FlatFunction:
    name: str  # qualified, e.g. 'Controllers.pid'
    inputs: tuple[Param, ...]
    outputs: tuple[Param, ...]
    protected: tuple[Param, ...] = ()
    body: tuple[Statement, ...] = ()
    external: External | None = None
    span: Span | None = None
