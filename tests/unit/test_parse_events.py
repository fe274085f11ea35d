"""Parser: algorithm sections, statements, external clauses (mdlc.syntax, ir.ast_print)."""
from __future__ import annotations

import pytest

from mdlc.ir import ast
from mdlc.ir.source import MdlcError
from mdlc.syntax import parse

from test_syntax import error, roundtrip

FUNCTION = '''package P
  function sat "limits u"
    input Real u;
    input Real limit = 1;
    output Real y;
  protected
    Real a;
    Integer k;
  algorithm
    a := abs(u);
    (y, , k) := helper(u, limit = 2);
    if a > limit then
      y := limit;
    elseif a < -limit then
      y := -limit;
    else
      y := u;
    end if;
    for i in 1:3, j in 1:2 loop
      k := k + i*j;
    end for;
    while k > 10 loop
      k := k - 1;
      if k == 5 then
        break;
      end if;
    end while;
    assert(y <= limit, "too big", AssertionLevel.warning);
    return;
  end sat;
  function ext
    input Real u;
    output Real y;
  external "C" y = c_ext(u) annotation(Include = "#include \\"e.h\\"", Library = {"m", "e"},
    IncludeDirectory = "modelica://P/Resources/Include");
  end ext;
  function ext2
    input Real u;
    output Real y;
  external "C";
  end ext2;
  function ext3
    input Real u;
    output Real y;
  external;
    annotation(Documentation(info = "x"));
  end ext3;
  model M
    Real x;
    discrete Real d;
  equation
    der(x) = -x;
  algorithm
    when {x < 0.5, time > 1} then
      d := pre(d) + 1;
      reinit(x, 1);
    elsewhen initial() then
      terminate("done");
    end when;
  initial algorithm
    d := 0;
  end M;
end P;
'''


def test_function_and_algorithm_roundtrip():
    sd = roundtrip(FUNCTION)
    pkg = sd.classes[0]
    sat, ext, ext2, ext3, m = pkg.classes
    (alg,) = sat.algorithms
    kinds = [type(s).__name__ for s in alg.statements]
    assert kinds == ["AssignStatement", "TupleAssignStatement", "IfStatement", "ForStatement",
                     "WhileStatement", "CallStatement", "ReturnStatement"]
    tup = alg.statements[1]
    assert [t.dotted if t else None for t in tup.targets] == ["y", None, "k"]
    assert tup.call.func.dotted == "helper" and tup.call.named_args[0][0] == "limit"
    loop = alg.statements[4]
    assert isinstance(loop.body[1].branches[0][1][0], ast.BreakStatement)
    assert ext.external.language == "C" and ext.external.output.dotted == "y"
    assert ext.external.function.dotted == "c_ext"
    assert [a.dotted for a in ext.external.args] == ["u"]
    assert [a.name for a in ext.external.annotation.modification.arguments] == \
        [("Include",), ("Library",), ("IncludeDirectory",)]
    assert ext2.external.function is None and ext2.external.annotation is None
    assert ext3.external.language == "C" and ext3.annotation is not None
    assert len(m.algorithms) == 1 and len(m.initial_algorithms) == 1
    when = m.algorithms[0].statements[0]
    assert isinstance(when, ast.WhenStatement) and len(when.branches) == 2


def test_statement_spans():
    sd = parse("model A\n  Real x;\nalgorithm\n  x := 1;\n  if x > 0 then\n    x := 2;\n"
               "  end if;\nend A;\n", "s.mdl")
    (alg,) = sd.classes[0].algorithms
    a, i = alg.statements
    assert (a.span.line, a.span.col, a.span.end_line, a.span.end_col) == (4, 3, 4, 9)
    assert (i.span.line, i.span.col, i.span.end_line, i.span.end_col) == (5, 3, 7, 9)
    assert (alg.span.line, alg.span.col) == (3, 1)


def test_reference_is_a_name_outside_branches():
    sd = roundtrip("model A\n  Real reference;\n  Pin p;\nequation\n  reference = 1;\n"
                   "branches\n  v, i : p -> reference;\n  v2, i2 : reference -> p;\nend A;\n")
    cls = sd.classes[0]
    assert cls.components[0].name == "reference"
    assert cls.branches[0].to_terminal is None and cls.branches[1].from_terminal is None


@pytest.mark.parametrize("text, pos, start", [
    ("model A\nalgorithm\n  x := ;\nend A;", (3, 8), "unexpected ';'"),
    ("model A\nalgorithm\n  while x loop\n    x := 1;\n  end for;\nend A;", (5, 7),
     "unexpected 'for'"),
    ("function f\nexternal \"C\" y = g(u) annotation(Library = \"m\")\nend f;", (3, 1),
     "unexpected 'end'"),
    ("function f\nexternal \"C\" g(u = 1);\nend f;", (2, 20), "the arguments of an external"),
])
def test_statement_syntax_errors(text, pos, start):
    line, col, msg = error(text)
    assert (line, col) == pos and msg.startswith(start), msg


def test_when_statement_unclosed_names_the_construct():
    with pytest.raises(MdlcError) as info:
        parse("model A\nalgorithm\n  while x loop\n    x := 1;\n", "u.mdl")
    assert "end while" in info.value.diagnostics[0].message
