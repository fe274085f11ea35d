"""Parser stage: .mdl text -> ir.ast (mdlc.syntax) and back (mdlc.ir.ast_print)."""
from __future__ import annotations

import dataclasses

import pytest

from mdlc.ir import ast
from mdlc.ir.ast_print import format_expr, format_stored_definition
from mdlc.ir.source import MdlcError, Span
from mdlc.syntax import KEYWORDS, parse

# ---------------------------------------------------------------- helpers


def strip(x):
    """An AST as nested tuples, without spans (for comparing ASTs)."""
    if dataclasses.is_dataclass(x):
        return (type(x).__name__,) + tuple(
            (f.name, strip(getattr(x, f.name))) for f in dataclasses.fields(x)
            if f.name != "span")
    if isinstance(x, tuple):
        return tuple(strip(i) for i in x)
    return x


def sx(e: ast.Expr) -> str:
    """A compact prefix form of an expression: `-2^2` -> '(- (^ 2 2))'."""
    if isinstance(e, ast.Number):
        return repr(e.value)
    if isinstance(e, ast.NameRef):
        return ".".join(p.ident + (f"[{','.join(sx(s) for s in p.subscripts)}]"
                                   if p.subscripts else "") for p in e.parts)
    if isinstance(e, ast.Binary):
        return f"({e.op} {sx(e.left)} {sx(e.right)})"
    if isinstance(e, ast.Unary):
        return f"({e.op} {sx(e.operand)})"
    if isinstance(e, ast.BoolLit):
        return "true" if e.value else "false"
    if isinstance(e, ast.StringLit):
        return repr(e.value)
    if isinstance(e, ast.Call):
        args = [sx(a) for a in e.args] + [f"{k}={sx(v)}" for k, v in e.named_args]
        return f"{e.func.dotted}({', '.join(args)})"
    if isinstance(e, ast.Range):
        step = f" {sx(e.step)}" if e.step is not None else ""
        return f"(range {sx(e.start)}{step} {sx(e.stop)})"
    if isinstance(e, ast.IfExpr):
        br = " ".join(f"{sx(c)} {sx(v)}" for c, v in e.branches)
        return f"(if {br} else {sx(e.else_value)})"
    if isinstance(e, ast.ArrayLit):
        return "{" + ", ".join(sx(x) for x in e.elements) + "}"
    if isinstance(e, ast.ArrayComp):
        its = ", ".join(f"{i.name} in {sx(i.range)}" if i.range else i.name for i in e.iterators)
        return "{" + f"{sx(e.element)} for {its}" + "}"
    if isinstance(e, ast.MatrixLit):
        return "[" + "; ".join(", ".join(sx(x) for x in r) for r in e.rows) + "]"
    if isinstance(e, ast.Colon):
        return ":"
    if isinstance(e, ast.EndMarker):
        return "end"
    raise TypeError(e)


def model(body: str, name: str = "M") -> ast.ClassDef:
    """Parse `model M <body> end M;` and return the class."""
    sd = parse(f"model {name}\n{body}\nend {name};\n", "t.mdl")
    return sd.classes[0]


def expr(text: str) -> ast.Expr:
    """Parse `text` as the right-hand side of an equation."""
    return model(f"equation\n  x = {text};").equations[0].rhs


def error(text: str) -> tuple[int, int, str]:
    with pytest.raises(MdlcError) as info:
        parse(text, "bad.mdl")
    d = info.value.diagnostics[0]
    assert d.span is not None and d.span.file == "bad.mdl"
    return d.span.line, d.span.col, d.message


def roundtrip(text: str) -> ast.StoredDefinition:
    """Assert parse(format(parse(text))) == parse(text) (spans aside); return the first AST."""
    first = parse(text, "rt.mdl")
    printed = format_stored_definition(first)
    second = parse(printed, "rt.mdl")
    assert strip(second) == strip(first), printed
    assert format_stored_definition(second) == printed  # printing is deterministic
    return first


# ---------------------------------------------------------------- the brief's example

DEMO = '''within;
package Demo "A demo"
  import SI = Modelica.SIunits;
  type Voltage = Real(unit = "V");
  connector Pin "across v, through i"
    Voltage v;
    flow Real i(unit = "A");
  end Pin;
  partial model OnePort
    Pin p, n;
    Voltage v "p.v - n.v";
    Real i;
  branches
    v, i : p -> n;
  end OnePort;
  model Resistor "ideal resistor"
    extends OnePort;
    parameter Real R(unit = "Ohm", min = 0) = 1 "resistance";
    parameter Boolean useHeatPort = false;
    HeatPort heatPort if useHeatPort;
  equation
    v = R * i;
  end Resistor;
  model Ladder
    parameter Integer N = 10;
    Resistor R[N](R = {1 / k for k in 1:N});
    Capacitor C[N](each C = 1e-3, v(each start = 0, each fixed = true));
  equation
    for k in 1:N - 1 loop
      connect(R[k].n, R[k + 1].p);
    end for;
  initial equation
    C[1].v = 0;
    annotation(experiment(StopTime = 2, Interval = 1e-3));
  end Ladder;
end Demo;
'''


def test_demo_package():
    sd = parse(DEMO, "demo.mdl")
    assert sd.path == "demo.mdl"
    assert sd.within == ()
    (demo,) = sd.classes
    assert (demo.name, demo.kind, demo.description, demo.end_name) == ("Demo", "package",
                                                                       "A demo", "Demo")
    assert [i.path for i in demo.imports] == [("Modelica", "SIunits")]
    assert demo.imports[0].alias == "SI"
    assert [c.name for c in demo.classes] == ["Voltage", "Pin", "OnePort", "Resistor", "Ladder"]
    voltage, pin, oneport, resistor, ladder = demo.classes

    assert voltage.kind == "type" and voltage.short is not None
    assert voltage.short.base.dotted == "Real"
    assert strip(voltage.short.modification.arguments) == strip(
        (ast.ModArg(("unit",), ast.Modification((), ast.StringLit("V", None), None),
                    False, False, None),))

    assert pin.kind == "connector" and pin.description == "across v, through i"
    v, i = pin.components
    assert (v.name, v.type_name.dotted, v.flow) == ("v", "Voltage", False)
    assert (i.name, i.type_name.dotted, i.flow) == ("i", "Real", True)

    assert oneport.partial
    assert [c.name for c in oneport.components] == ["p", "n", "v", "i"]
    assert oneport.components[0].type_name.dotted == "Pin"
    assert oneport.components[1].type_name.dotted == "Pin"
    assert oneport.components[2].description == "p.v - n.v"
    (b,) = oneport.branches
    assert (b.across.dotted, b.through.dotted, b.from_terminal.dotted,
            b.to_terminal.dotted) == ("v", "i", "p", "n")

    assert resistor.description == "ideal resistor"
    assert [e.base.dotted for e in resistor.extends] == ["OnePort"]
    r, use, heat = resistor.components
    assert (r.variability, r.description) == ("parameter", "resistance")
    assert [a.name for a in r.modification.arguments] == [("unit",), ("min",)]
    assert sx(r.modification.binding) == "1"
    assert sx(use.modification.binding) == "false"
    assert sx(heat.condition) == "useHeatPort"
    (eq,) = resistor.equations
    assert isinstance(eq, ast.SimpleEquation)
    assert (sx(eq.lhs), sx(eq.rhs)) == ("v", "(* R i)")

    n, rr, cc = ladder.components
    assert sx(rr.dims[0]) == "N"
    (arg,) = rr.modification.arguments
    assert sx(arg.modification.binding) == "{(/ 1 k) for k in (range 1 N)}"
    each_c, v_mod = cc.modification.arguments
    assert each_c.each and each_c.name == ("C",) and sx(each_c.modification.binding) == "0.001"
    assert v_mod.name == ("v",) and not v_mod.each
    assert [(a.name, a.each) for a in v_mod.modification.arguments] == [
        (("start",), True), (("fixed",), True)]
    (loop,) = ladder.equations
    assert isinstance(loop, ast.ForEquation)
    assert sx(loop.indices[0].range) == "(range 1 (- N 1))"
    (conn,) = loop.body
    assert isinstance(conn, ast.ConnectEquation)
    assert (sx(conn.a), sx(conn.b)) == ("R[k].n", "R[(+ k 1)].p")
    (init,) = ladder.initial_equations
    assert (sx(init.lhs), sx(init.rhs)) == ("C[1].v", "0")
    (exp,) = ladder.annotation.modification.arguments
    assert exp.name == ("experiment",)
    assert [(a.name[0], sx(a.modification.binding)) for a in exp.modification.arguments] == [
        ("StopTime", "2"), ("Interval", "0.001")]


def test_demo_roundtrip():
    roundtrip(DEMO)


# ---------------------------------------------------------------- stored definition


@pytest.mark.parametrize("text, within", [
    ("model A end A;", None),
    ("within; model A end A;", ()),
    ("within A.B; model C end C;", ("A", "B")),
])
def test_within(text, within):
    assert parse(text, "t.mdl").within == within


def test_empty_file_and_several_classes():
    assert parse("", "e.mdl").classes == ()
    assert parse("// only a comment\n/* and\n another */\n", "e.mdl").classes == ()
    sd = parse("model A end A; final model B end B; block C end C;", "t.mdl")
    assert [(c.name, c.kind) for c in sd.classes] == [("A", "model"), ("B", "model"),
                                                      ("C", "block")]


# ---------------------------------------------------------------- class definitions


@pytest.mark.parametrize("prefix, kind, qualifier", [
    ("model", "model", None), ("block", "block", None), ("connector", "connector", None),
    ("package", "package", None), ("type", "type", None), ("record", "record", None),
    ("function", "function", None), ("class", "class", None),
    ("expandable connector", "connector", "expandable"),
    ("operator record", "record", "operator"),
])
def test_class_kinds(prefix, kind, qualifier):
    (c,) = parse(f"{prefix} X \"d\" end X;", "t.mdl").classes
    assert (c.name, c.kind, c.kind_qualifier, c.description) == ("X", kind, qualifier, "d")
    assert not c.partial and not c.encapsulated and c.short is None


def test_class_prefixes():
    (c,) = parse("encapsulated partial model X end X;", "t.mdl").classes
    assert c.encapsulated and c.partial and c.kind == "model"


def test_short_class_definitions():
    text = '''package P
  type Voltage = Real(unit = "V", quantity = "ElectricPotential") "desc";
  type Vec3 = Real[3];
  connector PositivePin = Pin "desc";
  connector RealInput = input Real "in" annotation(Icon(x = 1));
  type K = parameter Real;
end P;'''
    volt, vec, pos, rin, k = parse(text, "t.mdl").classes[0].classes
    assert volt.short.base.dotted == "Real" and volt.description == "desc"
    assert [a.name for a in volt.short.modification.arguments] == [("unit",), ("quantity",)]
    assert [sx(d) for d in vec.short.dims] == ["3"] and vec.short.modification is None
    assert pos.kind == "connector" and pos.short.base.dotted == "Pin"
    assert (pos.short.causality, pos.short.variability) == (None, None)
    assert rin.short.causality == "input" and rin.description == "in"
    assert rin.annotation.modification.arguments[0].name == ("Icon",)
    assert k.short.variability == "parameter"
    for c in (volt, vec, pos, rin, k):
        assert c.components == () and c.equations == () and c.end_name is None


def test_short_class_rejects_flow():
    line, col, msg = error("connector C = flow Real;")
    assert (line, col) == (1, 15)
    assert "'flow' is not supported in a short class definition" in msg


def test_nested_classes_and_element_prefixes():
    c = model('''  replaceable model Inner end Inner;
  redeclare final model Other = Inner;
  final parameter Real a = 1;
  inner Real w;
  outer Real x;
  inner outer Real y;
  replaceable Real z;''')
    assert [k.name for k in c.classes] == ["Inner", "Other"]
    a, w, x, y, z = c.components
    assert a.final and a.variability == "parameter"
    assert (w.inner_outer, x.inner_outer, y.inner_outer, z.inner_outer) == (
        "inner", "outer", "inner outer", None)
    assert not z.final


def test_imports():
    c = model("  import A.B.C;\n  import X = A.B;\n  import A.B.*;\n  import D \"why\";")
    assert [(i.path, i.alias, i.wildcard) for i in c.imports] == [
        (("A", "B", "C"), None, False), (("A", "B"), "X", False), (("A", "B"), None, True),
        (("D",), None, False)]


def test_extends():
    c = model("  extends Base.Name(mod = 1, c(v(start = 1)));\n"
              "  extends Other annotation(Dialog(tab = \"x\"));\n  extends E();")
    e1, e2, e3 = c.extends
    assert e1.base.dotted == "Base.Name"
    mod, cmod = e1.modification.arguments
    assert mod.name == ("mod",) and sx(mod.modification.binding) == "1"
    assert cmod.name == ("c",) and cmod.modification.binding is None
    (vmod,) = cmod.modification.arguments
    (start,) = vmod.modification.arguments
    assert start.name == ("start",) and sx(start.modification.binding) == "1"
    assert e2.base.dotted == "Other" and e2.modification is None
    assert e3.modification is not None and e3.modification.arguments == ()


# ---------------------------------------------------------------- components


def test_component_prefixes():
    c = model('''  flow Real f;
  stream Real s;
  discrete Integer d;
  parameter Real p;
  constant Real k = 2;
  input Real u;
  output Real y;
  final parameter output Real q;
  flow parameter input Real all3;''')
    got = [(x.name, x.flow, x.stream, x.variability, x.causality, x.final)
           for x in c.components]
    assert got == [
        ("f", True, False, None, None, False), ("s", False, True, None, None, False),
        ("d", False, False, "discrete", None, False),
        ("p", False, False, "parameter", None, False),
        ("k", False, False, "constant", None, False), ("u", False, False, None, "input", False),
        ("y", False, False, None, "output", False),
        ("q", False, False, "parameter", "output", True),
        ("all3", True, False, "parameter", "input", False)]


def test_component_list_shares_type_and_prefixes():
    c = model('  parameter Real[2] a[3] = 1 "A", b "B" annotation(X(y = 2)), c(start = 0);')
    a, b, cc = c.components
    assert [x.name for x in c.components] == ["a", "b", "c"]
    assert all(x.variability == "parameter" and x.type_name.dotted == "Real"
               for x in c.components)
    assert [sx(d) for d in a.dims] == ["2", "3"]  # type dims first, then name dims
    assert [sx(d) for d in b.dims] == ["2"]
    assert (a.description, b.description, cc.description) == ("A", "B", "")
    assert b.annotation.modification.arguments[0].name == ("X",)
    assert a.annotation is None
    assert sx(a.modification.binding) == "1"
    assert cc.modification.arguments[0].name == ("start",)


def test_conditional_component():
    c = model('  Pin heatPort if useHeatPort "descr" annotation(Placement(visible = true));\n'
              '  Real x(start = 1) = 2 if a and b;')
    hp, x = c.components
    assert sx(hp.condition) == "useHeatPort"
    assert hp.description == "descr" and hp.annotation is not None
    assert sx(x.condition) == "(and a b)"
    assert sx(x.modification.binding) == "2"


def test_protected_and_public_sections():
    c = model("  Real a;\nprotected\n  Real b, c;\n  model N end N;\npublic\n  Real d;\n"
              "protected\n  Real e;")
    assert [(x.name, x.protected) for x in c.components] == [
        ("a", False), ("b", True), ("c", True), ("d", False), ("e", True)]
    assert [k.name for k in c.classes] == ["N"]


def test_description_concatenation_and_escapes():
    c = model(r'''  Real a "one " + "two";
  Real b "q\"uote\\ back\nnew";
  Real c "multi
line";''')
    a, b, cc = c.components
    assert a.description == "one two"
    assert b.description == 'q"uote\\ back\nnew'
    assert cc.description == "multi\nline"


def test_quoted_identifiers():
    c = model("  Real 'a b';\nequation\n  'a b' = 1;")
    assert c.components[0].name == "'a b'"
    assert c.equations[0].lhs.dotted == "'a b'"


# ---------------------------------------------------------------- modifications


def test_modifications():
    c = model('''  R r1(R = 10);
  C c(v(start = 1, fixed = true));
  C d(each R = 2, final v.start = 1 "why");
  parameter Real p := 3;
  Real x(start = 1) = 2;
  Real y();
  A a(b);''')
    r1, cc, d, p, x, y, a = c.components
    (arg,) = r1.modification.arguments
    assert (arg.name, sx(arg.modification.binding), arg.each, arg.final) == (
        ("R",), "10", False, False)
    assert r1.modification.binding is None
    (v,) = cc.modification.arguments
    assert v.modification.binding is None
    assert [(m.name, sx(m.modification.binding)) for m in v.modification.arguments] == [
        (("start",), "1"), (("fixed",), "true")]
    each_r, vstart = d.modification.arguments
    assert each_r.each and not each_r.final
    assert vstart.name == ("v", "start") and vstart.final and not vstart.each
    assert p.modification.arguments == () and sx(p.modification.binding) == "3"
    assert sx(x.modification.binding) == "2" and x.modification.arguments[0].name == ("start",)
    assert y.modification.arguments == () and y.modification.binding is None
    assert a.modification.arguments[0].name == ("b",)
    assert a.modification.arguments[0].modification is None


def test_annotation_values_are_modifications():
    c = parse('''model A
  Pin p annotation(Placement(transformation(extent = {{-10, -10}, {10, 10}}, rotation = 90)));
  annotation(experiment(StartTime = 0, StopTime = 1, Interval = 0.001, Tolerance = 1e-6),
             Documentation(info = "<html>x</html>"), flag = true);
end A;''', "t.mdl").classes[0]
    (placement,) = c.components[0].annotation.modification.arguments
    (transformation,) = placement.modification.arguments
    extent, rotation = transformation.modification.arguments
    assert sx(extent.modification.binding) == "{{(- 10), (- 10)}, {10, 10}}"
    assert sx(rotation.modification.binding) == "90"
    exp, doc, flag = c.annotation.modification.arguments
    assert [(a.name[0], sx(a.modification.binding)) for a in exp.modification.arguments] == [
        ("StartTime", "0"), ("StopTime", "1"), ("Interval", "0.001"), ("Tolerance", "1e-06")]
    assert sx(doc.modification.arguments[0].modification.binding) == "'<html>x</html>'"
    assert sx(flag.modification.binding) == "true"


def test_replaceable_constrainedby_and_redeclare():
    sd = roundtrip("model A\n  replaceable model W = Ideal constrainedby Partial(k = 1) \"w\";\n"
                   "  replaceable E.R r(R = 2) constrainedby E.OnePort \"load\";\n"
                   "  B b(redeclare C c(x = 1), redeclare model W = Detailed);\nend A;")
    a = sd.classes[0]
    w = a.classes[0]
    assert w.replaceable and w.constrainedby.base.dotted == "Partial" and w.description == "w"
    r = a.components[0]
    assert r.replaceable and r.constrainedby.base.dotted == "E.OnePort" and r.description == "load"
    args = a.components[1].modification.arguments
    assert [x.name for x in args] == [("c",), ("W",)]
    assert isinstance(args[0].redeclare, ast.Component) and args[0].redeclare.type_name.dotted == "C"
    assert args[0].modification.arguments[0].name == ("x",)
    assert isinstance(args[1].redeclare, ast.ClassDef) and args[1].redeclare.short.base.dotted == \
        "Detailed"
    assert args[0].span.line == 4 and args[0].span.col == 7


# ---------------------------------------------------------------- equations


def test_equation_kinds():
    c = model('''equation
  der(x) = -x "decay" annotation(ok = true);
  connect(a.b, c[2].d) annotation(Line(points = {{0, 0}, {1, 1}}));
  assert(x > 0, "positive");
  reinit(x, 0);
  terminate("done");
initial equation
  x = 1;''')
    der, conn, asrt, reinit, term = c.equations
    assert (sx(der.lhs), sx(der.rhs)) == ("der(x)", "(- x)")
    assert (sx(conn.a), sx(conn.b)) == ("a.b", "c[2].d")
    assert isinstance(asrt, ast.CallEquation)
    assert sx(asrt.call) == "assert((> x 0), 'positive')"
    assert sx(reinit.call) == "reinit(x, 0)"
    assert sx(term.call) == "terminate('done')"
    assert sx(c.initial_equations[0].lhs) == "x"


def test_for_equations():
    c = model('''equation
  for i in 1:N, j in 1:M loop
    x[i, j] = 0;
  end for;
  for i in {1, 3, 5} loop
    for j in 1:2:9 loop
      y[i] = j;
    end for;
  end for;
  for k loop
    z[k] = 1;
  end for;''')
    f1, f2, f3 = c.equations
    assert [(i.name, sx(i.range)) for i in f1.indices] == [("i", "(range 1 N)"),
                                                          ("j", "(range 1 M)")]
    assert sx(f1.body[0].lhs) == "x[i,j]"
    assert sx(f2.indices[0].range) == "{1, 3, 5}"
    (inner,) = f2.body
    assert isinstance(inner, ast.ForEquation) and sx(inner.indices[0].range) == "(range 1 2 9)"
    assert f3.indices[0].range is None


def test_if_and_when_equations():
    c = model('''equation
  if a > 1 then
    x = 1;
    y = 1;
  elseif a > 0 then
    x = 2;
  else
    x = 3;
  end if;
  if b then
    z = 1;
  end if;
  when x > 1 then
    reinit(v, 0);
  elsewhen initial() then
    w = 1;
  elsewhen {sample(0, 1), y < 0} then
  end when;''')
    if1, if2, when = c.equations
    assert [sx(cond) for cond, _ in if1.branches] == ["(> a 1)", "(> a 0)"]
    assert [len(body) for _, body in if1.branches] == [2, 1]
    assert sx(if1.else_body[0].rhs) == "3"
    assert if2.else_body == () and len(if2.branches) == 1
    assert [sx(cond) for cond, _ in when.branches] == [
        "(> x 1)", "initial()", "{sample(0, 1), (< y 0)}"]
    assert isinstance(when.branches[0][1][0], ast.CallEquation)
    assert when.branches[2][1] == ()


def test_lhs_may_be_any_simple_expression():
    (eq,) = model("equation\n  0 = a + b;\n").equations
    assert (sx(eq.lhs), sx(eq.rhs)) == ("0", "(+ a b)")
    (eq,) = model("equation\n  -x * 2 = if c then 1 else 2;\n").equations
    assert sx(eq.lhs) == "(- (* x 2))"


# ---------------------------------------------------------------- branches


def test_branches():
    c = model('''  Real v, i;
branches
  v, i : p -> n;
  s, f : flange -> reference;
  v2, i2 : reference -> p;
  v[k], i[k] : p[k] -> n[k];
  a.b, c.d : x.y -> z "comment";''')
    got = [(sx(b.across), sx(b.through),
            b.from_terminal and sx(b.from_terminal), b.to_terminal and sx(b.to_terminal))
           for b in c.branches]
    assert got == [("v", "i", "p", "n"), ("s", "f", "flange", None), ("v2", "i2", None, "p"),
                   ("v[k]", "i[k]", "p[k]", "n[k]"), ("a.b", "c.d", "x.y", "z")]


def test_sections_in_any_order():
    c = model('''  Real a;
equation
  a = 1;
branches
  v, i : p -> n;
protected
  Real b;
initial equation
  a = 2;
equation
  b = 3;
public
  Real c;
  annotation(x = 1);''')
    assert [x.name for x in c.components] == ["a", "b", "c"]
    assert [x.protected for x in c.components] == [False, True, False]
    assert [sx(e.rhs) for e in c.equations] == ["1", "3"]
    assert [sx(e.rhs) for e in c.initial_equations] == ["2"]
    assert len(c.branches) == 1 and c.annotation is not None


# ---------------------------------------------------------------- expressions


@pytest.mark.parametrize("text, tree", [
    ("-2^2", "(- (^ 2 2))"),
    ("2*3^2", "(* 2 (^ 3 2))"),
    ("a - b - c", "(- (- a b) c)"),
    ("a / b / c", "(/ (/ a b) c)"),
    ("a - b * c", "(- a (* b c))"),
    ("-a*b", "(- (* a b))"),
    ("-a*b + c", "(+ (- (* a b)) c)"),
    ("-a + b", "(+ (- a) b)"),
    ("+a", "(+ a)"),
    ("not a and b", "(and (not a) b)"),
    ("not a < b", "(not (< a b))"),
    ("a or b and c", "(or a (and b c))"),
    ("a and b or c and d", "(or (and a b) (and c d))"),
    ("a or b or c", "(or (or a b) c)"),
    ("a and not b", "(and a (not b))"),
    ("a + b < c * d", "(< (+ a b) (* c d))"),
    ("a < -b", "(< a (- b))"),
    ("a == b and c <> d", "(and (== a b) (<> c d))"),
    ("a <= b or a >= b or a > b", "(or (or (<= a b) (>= a b)) (> a b))"),
    ("(a + b) * c", "(* (+ a b) c)"),
    ("a ^ (b ^ c)", "(^ a (^ b c))"),
    ("(a ^ b) ^ c", "(^ (^ a b) c)"),
    ("2 ^ (-1)", "(^ 2 (- 1))"),
    ("a .* b .+ c ./ d .- e", "(.- (.+ (.* a b) (./ c d)) e)"),
    ("a .^ 2", "(.^ a 2)"),
    ("not (a or b)", "(not (or a b))"),
    ("-(a + b)", "(- (+ a b))"),
    ("if a then b else c", "(if a b else c)"),
    ("if a then 1 elseif b then 2 else 3", "(if a 1 b 2 else 3)"),
    ("if a then if b then 1 else 2 else 3", "(if a (if b 1 else 2) else 3)"),
    ("1 + (if a then 1 else 2)", "(+ 1 (if a 1 else 2))"),
    ("if a > 0 then -a else a + 1", "(if (> a 0) (- a) else (+ a 1))"),
])
def test_precedence_and_associativity(text, tree):
    assert sx(expr(text)) == tree


@pytest.mark.parametrize("text, col, message", [
    ("a ^ b ^ c", 13, "'^' does not associate"),
    ("a < b < c", 13, "relational operators do not associate"),
    ("a == b <> c", 14, "relational operators do not associate"),
    ("a * -b", 11, "a sign may only start an arithmetic expression"),
    ("a + -b", 11, "unexpected '-' after '+'"),
    ("2 ^ -1", 11, "unexpected '-' after '^'"),
    ("--a", 8, "unexpected '-'"),
    ("not not a", 11, "unexpected 'not'"),
    ("a == not b", 12, "'not' may only start a logical operand"),
    ("a + not b", 11, "unexpected 'not'"),
])
def test_operator_restrictions(text, col, message):
    line, c, msg = error(f"model M\nequation\n  x = {text};\nend M;")
    assert (line, c) == (3, col)
    assert message in msg


@pytest.mark.parametrize("text, value, is_integer", [
    ("1", 1, True), ("1.5", 1.5, False), ("1e-3", 0.001, False), ("2.5E+6", 2.5e6, False),
    (".5", 0.5, False), ("3.", 3.0, False), ("12345678901234567890", 12345678901234567890, True),
])
def test_numbers(text, value, is_integer):
    e = expr(text)
    assert isinstance(e, ast.Number)
    assert (e.value, e.is_integer) == (value, is_integer)
    assert isinstance(e.value, int) == is_integer


def test_literals():
    assert strip(expr('"a\\tb"')) == strip(ast.StringLit("a\tb", None))
    assert strip(expr("true")) == strip(ast.BoolLit(True, None))
    assert strip(expr("false")) == strip(ast.BoolLit(False, None))
    assert sx(expr("time")) == "time"


def test_component_references_and_subscripts():
    e = expr("a.b[i, j].c[:, end, end - 1, 1:2]")
    assert isinstance(e, ast.NameRef)
    assert [p.ident for p in e.parts] == ["a", "b", "c"]
    assert e.dotted == "a.b.c"
    assert [sx(s) for s in e.parts[1].subscripts] == ["i", "j"]
    sub = e.parts[2].subscripts
    assert isinstance(sub[0], ast.Colon) and isinstance(sub[1], ast.EndMarker)
    assert [sx(s) for s in sub] == [":", "end", "(- end 1)", "(range 1 2)"]
    assert sx(expr("x[size(x, 1) - end + min(end, 2)]")) == \
        "x[(+ (- size(x, 1) end) min(end, 2))]"


def test_function_calls():
    assert sx(expr("f(a, b, x = c)")) == "f(a, b, x=c)"
    assert sx(expr("Modelica.Math.sin(2 * time)")) == "Modelica.Math.sin((* 2 time))"
    assert sx(expr("der(x) + initial()")) == "(+ der(x) initial())"
    assert sx(expr("g()")) == "g()"
    assert sx(expr("size(a, 1)")) == "size(a, 1)"
    e = expr("sum(x[i] for i in 1:N)")  # a reduction: one array-comprehension argument
    assert sx(e) == "sum({x[i] for i in (range 1 N)})"
    assert isinstance(e.args[0], ast.ArrayComp)
    call = expr("f(1, k = 2, m = {3})")
    assert [k for k, _ in call.named_args] == ["k", "m"]
    assert isinstance(call.func, ast.NameRef) and call.func.dotted == "f"


def test_function_call_argument_errors():
    line, col, msg = error("model M\nequation\n  x = f(a = 1, 2);\nend M;")
    assert (line, col, msg) == (3, 16, "a positional argument cannot follow a named argument")
    line, col, msg = error("model M\nequation\n  x = f(a = 1, a = 2);\nend M;")
    assert (line, col) == (3, 16) and "'a' is given twice" in msg


def test_arrays_matrices_ranges():
    assert sx(expr("{1, 2, 3}")) == "{1, 2, 3}"
    assert sx(expr("{}")) == "{}"
    assert sx(expr("{{1, 2}, {3, 4}}")) == "{{1, 2}, {3, 4}}"
    assert sx(expr("{1 / k for k in 1:N}")) == "{(/ 1 k) for k in (range 1 N)}"
    assert sx(expr("{i * j for i in 1:N, j in 1:M}")) == \
        "{(* i j) for i in (range 1 N), j in (range 1 M)}"
    assert sx(expr("[1, 2; 3, 4]")) == "[1, 2; 3, 4]"
    assert sx(expr("[1; 2]")) == "[1; 2]"
    m = expr("[a, b]")
    assert isinstance(m, ast.MatrixLit) and len(m.rows) == 1
    assert sx(expr("x[1:2:9]")) == "x[(range 1 2 9)]"
    assert sx(model("equation\n  for i in 2 * a:b + 1 loop\n  end for;").equations[0]
              .indices[0].range) == "(range (* 2 a) (+ b 1))"


def test_comments_are_ignored():
    c = model('''  // a line comment
  Real x; /* a block
  comment */ Real y; // trailing
equation
  x = /* inline */ 1;''')
    assert [x.name for x in c.components] == ["x", "y"]
    assert sx(c.equations[0].rhs) == "1"


# ---------------------------------------------------------------- spans


def test_spans():
    text = ('model A "d"\n'
            '  parameter Real k(start = 1) = 2 "gain";\n'
            'equation\n'
            '  der(x) = -k * x;\n'
            'branches\n'
            '  v, i : p -> reference;\n'
            'end A;\n')
    sd = parse(text, "s.mdl")
    (a,) = sd.classes
    assert sd.span == Span("s.mdl", 1, 1, 8, 1)
    assert a.span == Span("s.mdl", 1, 1, 7, 6)
    (k,) = a.components
    assert k.span == Span("s.mdl", 2, 18, 2, 41)  # the declaration: name .. description
    assert k.type_name.span == Span("s.mdl", 2, 13, 2, 17)
    assert k.modification.span == Span("s.mdl", 2, 19, 2, 34)
    assert k.modification.arguments[0].span == Span("s.mdl", 2, 20, 2, 29)
    assert k.modification.binding.span == Span("s.mdl", 2, 33, 2, 34)
    (eq,) = a.equations
    assert eq.span == Span("s.mdl", 4, 3, 4, 18)
    assert eq.lhs.span == Span("s.mdl", 4, 3, 4, 9)  # der(x)
    assert eq.lhs.func.span == Span("s.mdl", 4, 3, 4, 6)
    assert eq.rhs.span == Span("s.mdl", 4, 12, 4, 18)  # -k * x
    assert eq.rhs.operand.span == Span("s.mdl", 4, 13, 4, 18)  # k * x
    assert eq.rhs.operand.right.span == Span("s.mdl", 4, 17, 4, 18)
    (b,) = a.branches
    assert b.span == Span("s.mdl", 6, 3, 6, 24)
    assert b.to_terminal is None and b.from_terminal.span == Span("s.mdl", 6, 10, 6, 11)


def test_spans_of_nested_constructs():
    text = ('model A\n'
            '  import X = A.B;\n'
            '  extends B(c = 1);\n'
            'equation\n'
            '  for i in 1:3 loop\n'
            '    connect(a[i], b);\n'
            '  end for;\n'
            '  if c then\n'
            '    x = {1, 2};\n'
            '  end if;\n'
            '  assert(x > 0, "msg");\n'
            'end A;\n')
    (a,) = parse(text, "s.mdl").classes
    assert a.imports[0].span == Span("s.mdl", 2, 3, 2, 17)
    assert a.extends[0].span == Span("s.mdl", 3, 3, 3, 19)
    loop, cond, call = a.equations
    assert loop.span == Span("s.mdl", 5, 3, 7, 10)
    assert loop.indices[0].span == Span("s.mdl", 5, 7, 5, 15)
    assert loop.body[0].span == Span("s.mdl", 6, 5, 6, 21)
    assert loop.body[0].a.span == Span("s.mdl", 6, 13, 6, 17)
    assert cond.span == Span("s.mdl", 8, 3, 10, 9)
    assert call.span == Span("s.mdl", 11, 3, 11, 23)
    assert call.call.span == call.span


def test_multiline_string_positions():
    text = 'model A\n  Real x "two\nlines";\n  Real y;\nend A;\n'
    x, y = parse(text, "s.mdl").classes[0].components
    assert x.span == Span("s.mdl", 2, 8, 3, 7)
    assert y.span == Span("s.mdl", 4, 8, 4, 9)


# ---------------------------------------------------------------- errors


def test_missing_semicolon():
    line, col, msg = error("model A\n  Real x\n  Real y;\nend A;\n")
    assert (line, col) == (3, 3)
    assert msg.startswith("unexpected 'Real'; expected ';'")
    with pytest.raises(MdlcError) as info:
        parse("model A\n  Real x\n  Real y;\nend A;\n", "bad.mdl")
    assert info.value.diagnostics[0].notes == ("is a ';' missing at the end of line 2?",)


def test_missing_semicolon_after_equation():
    line, col, msg = error("model A\nequation\n  x = 1\n  y = 2;\nend A;\n")
    assert (line, col) == (4, 3)
    assert "expected ';'" in msg and "an operator" in msg


def test_bad_token_in_expression():
    assert error("model A\nequation\n  x = (1 + );\nend A;") == (
        3, 12, "unexpected ')'; expected an expression")
    assert error("model A\nequation\n  x = ;\nend A;") == (
        3, 7, "unexpected ';'; expected an expression")


def test_unexpected_character():
    assert error("model A\n  Real x @ 3;\nend A;") == (2, 10, "unexpected character '@'")


def test_unclosed_class_and_unexpected_eof():
    assert error("model Foo\n  Real x;\nequation\n  x = 1;\n") == (
        4, 9, "unexpected end of file; expected 'end Foo;'")
    assert error("package P\n  model Inner\n    Real x;\n") == (
        3, 12, "unexpected end of file; expected 'end Inner;'")
    assert error("model A\nequation\n  for i in 1:3 loop\n    x = 1;\n") == (
        4, 11, "unexpected end of file; expected 'end for;'")
    line, col, msg = error("model A\n  Real x = ")
    assert (line, col, msg) == (2, 11, "unexpected end of file; expected an expression")


def test_mismatched_end_name():
    line, col, msg = error("package P\n  model A\n    Real x;\n  end B;\nend P;")
    assert (line, col, msg) == (4, 7, "class 'A' ends with 'end B'")
    line, col, msg = error("model A\n  Real x;\nend;")
    assert (line, col, msg) == (3, 4, "unexpected ';'; expected 'A'")


def test_mismatched_end_of_for():
    line, col, msg = error("model A\nequation\n  for i in 1:2 loop\n    x = 1;\n  end if;\nend A;")
    assert (line, col, msg) == (5, 7, "unexpected 'if'; expected 'for'")


def test_equation_without_equals():
    assert error("model A\nequation\n  x + 1;\nend A;") == (3, 8, "unexpected ';'; expected '='")


@pytest.mark.parametrize("word", ["model", "end", "equation", "der", "initial",
                                  "branches", "each", "flow", "algorithm", "while"])
def test_keywords_are_reserved(word):
    line, col, msg = error(f"model A\n  Real {word};\nend A;")
    assert (line, col) == (2, 8)
    assert msg.startswith(f"unexpected '{word}'")


@pytest.mark.parametrize("word", sorted({"while", "break", "return", "external",
                                         "constrainedby", "pure", "enumeration"}))
def test_unused_keywords_are_reserved_too(word):
    line, col, msg = error(f"model A\n  Real {word};\nend A;")
    assert (line, col) == (2, 8)
    assert word in msg
    assert word in KEYWORDS


def test_every_grammar_keyword_is_listed():
    import re

    from mdlc import syntax

    words = {t.pattern.value for t in syntax._parser().terminals
             if t.pattern.type == "str" and re.fullmatch(r"[a-z]+", t.pattern.value)}
    assert words and words <= KEYWORDS


def test_every_rule_has_a_transformer_method():
    from mdlc import syntax

    # `?rule` alternatives without an alias have one child and are inlined
    names = {r.alias or r.origin.name for r in syntax._parser().rules
             if r.alias or not r.options.expand1}
    names = {n for n in names if not n.startswith("_")}
    missing = sorted(n for n in names if not callable(getattr(syntax._ToAst, n, None)))
    assert not missing
    for n in names:
        assert getattr(syntax._ToAst, n).__doc__, f"{n} has no production docstring"


def test_statement_errors_are_positioned():
    # `=` is an equation, not a statement
    line, col, msg = error("model A\n  Real x;\nalgorithm\n  x = 1;\nend A;")
    assert (line, col) == (4, 5) and msg.startswith("unexpected '='")


def test_lexical_errors():
    assert error('model A "abc\nend A;')[:2] == (1, 9)
    assert "unterminated string" in error('model A "abc\nend A;')[2]
    assert error("model A /* abc\nend A;")[:2] == (1, 9)
    assert "unterminated comment" in error("model A /* abc\nend A;")[2]
    assert error(r'model A "a\qb" end A;') == (1, 9, r"unknown escape sequence '\q' in a string")


def test_errors_never_leak_lark_exceptions():
    import lark

    for text in ["model", "model A", "model A end", "within", "model A Real x(", "}",
                 "model A equation x = {1, 2 for i in 1:2}; end A;", "model A Real x[; end A;",
                 "model A equation when c then x = 1; else y = 2; end when; end A;",
                 "model A equation x = a[end; end A;", "'unclosed"]:
        with pytest.raises(MdlcError) as info:
            parse(text, "x.mdl")
        assert not isinstance(info.value, lark.exceptions.LarkError)
        d = info.value.diagnostics[0]
        assert d.span is not None and d.span.line >= 1 and d.span.col >= 1
        assert "RPAR" not in d.message and "IDENT" not in d.message and "$END" not in d.message


# ---------------------------------------------------------------- printing


@pytest.mark.parametrize("text", [
    "a - (b - c)", "(a - b) - c", "a / (b * c)", "-(a + b)", "-a * b", "(-a) * b",
    "a + (-b)", "a * (-b)", "a ^ (b ^ c)", "(a ^ b) ^ c", "(-2) ^ 2", "-2 ^ 2",
    "not (a and b)", "(not a) and b", "(a < b) == c", "(a or b) and c", "a or (b or c)",
    "(if a then b else c) + 1", "if a then (if b then 1 else 2) else 3",
    "f(if a then b else c, k = 1:3)", "{(1:3)}", "x[1:2, :, end]", "a[(b)]",
    "[1, 2; 3, 4] * {1, 2}", '"a\\"b\\\\c\\n"', "1e-06 + 2.5 + 1000.0 + 3", "not -a < b",
])
def test_print_keeps_meaning(text):
    e = expr(text)
    printed = format_expr(e)
    again = expr(printed)
    assert strip(again) == strip(e), printed


def test_print_is_readable():
    text = '''within A.B;
package P "pkg"
  model M "m"
    extends Base(k = 2);
    parameter Real x[3](each start = 0) = {1, 2, 3} "x";
  protected
    Real y if c;
  equation
    y = -a * (b + c) ^ 2;
    if a then
      z = 1;
    else
      z = 2;
    end if;
  branches
    v, i : p -> reference;
  end M;
end P;
'''
    assert format_stored_definition(parse(text, "p.mdl")) == text


SAMPLE = r'''within Lib.Sub;
encapsulated package Sample "covers every construct"
  import SI = Modelica.SIunits;
  import Modelica.Constants;
  import Modelica.Math.*;
  type Voltage = Real(unit = "V", quantity = "ElectricPotential") "voltage";
  type Vec3 = Real[3];
  connector RealInput = input Real "input" annotation(Icon(graphics = {Rectangle(extent = {{-1, -1}, {1, 1}})}));
  connector RealOutput = output Real;
  type Par = parameter Real(min = 0);
  expandable connector Bus "bus"
  end Bus;
  operator record Complex
    Real re, im;
  end Complex;
  record R "a record"
    Real a = 1;
  end R;
  function f "a function"
    input Real u;
    output Real y;
  end f;
  connector Pin "pin"
    Voltage v "potential";
    flow Real i "current";
    stream Real h;
  end Pin;
  partial model OnePort
    Pin p annotation(Placement(transformation(extent = {{-110, -10}, {-90, 10}})));
    Pin n;
    Voltage v;
    Real i;
  branches
    v, i : p -> n;
    v2, i2 : p -> reference;
    v3, i3 : reference -> n;
    va[k], ia[k] : pa[k] -> na[k];
  end OnePort;
  final model Everything "all of it"
    extends OnePort(v(start = 0, fixed = true), final i.start = 1) annotation(Dialog);
    extends Base;
    replaceable model Inner = OnePort;
    parameter Integer N = 3 "size";
    parameter Real k[N] := {1, 2, 3};
    constant Real c1 = 1.5e3, c2 = .25, c3 = 2.5E+6, c4 = 3.;
    discrete Integer d(start = 0);
    input Real u "in" annotation(Dialog(group = "a" + "b"));
    output Real y;
    flow parameter input Real weird;
    inner outer Real io;
    inner Real inn;
    outer Real out;
    final Real fin;
    Real[2] m[3, N](each start = 0.0) "matrix";
    HeatPort heatPort if useHeatPort "optional" annotation(Placement(visible = true));
    Real withCond(start = 1) = 2 if a > 1 and not b;
    Real 'quoted name';
    Real s = "esc\"apes\\ \n\t done";
    Real x(final min = -1, max = +1, nominal = 1, stateSelect = StateSelect.prefer);
  protected
    Real hidden "hidden";
    model Nested
      Real z;
    equation
      der(z) = -z;
    end Nested;
  public
    Real shown;
  equation
    der(x) = -k[1] * x + u "decay" annotation(Documentation(info = "eq"));
    y = if x > 0 then x elseif x < -1 then -x ^ 2 else 0;
    0 = a - b - c + a * b / c ^ 2 .* d ./ e .^ 2 .+ f .- g;
    z = not a and b or c and (d or e);
    w = (a < b) == (c <> d) or a <= b and a >= b;
    q = {1 / i for i in 1:N} * [1, 2; 3, 4] * {{1, 2}, {3, 4}} * {i * j for i in 1:2, j in 1:3};
    r = x[end] + x[end - 1] + m[:, 1] + m[1:2, 2:1:3] + size(m, 1) + sum(k[i] for i in 1:N);
    s2 = f(1, 2, u = 3) + Modelica.Math.sin(2 * time) + initial() + g();
    t = (if a then 1 else 2) + (-3) + (-4) * (+5) + (-x) ^ 2 + 2 ^ (-1) + true + false + {};
    connect(p, n) annotation(Line(points = {{0, 0}, {1, 1}}, color = {0, 0, 255}));
    connect(a.b[1].c, d[2, 3].e);
    for i in 1:N loop
      k2[i] = i;
      for j in {1, 3, 5}, l in 1:2:9 loop
        connect(r[i].n, r[j].p);
      end for;
    end for;
    for idx loop
      v[idx] = 0;
    end for;
    if N > 2 then
      a = 1;
    elseif N > 1 then
      a = 2;
      b = 3;
    else
      a = 3;
    end if;
    if c then
      b = 1;
    end if;
    when sample(0, 0.1) then
      reinit(x, 0);
    elsewhen {time > 1, initial()} then
      d = pre(d) + 1;
    end when;
    assert(x > -1, "x too small");
    terminate("done");
  initial equation
    x = 0;
    der(y) = 0;
    annotation(experiment(StartTime = 0, StopTime = 1, Interval = 0.001, Tolerance = 1e-6),
               Documentation(info = "<html></html>"));
  end Everything;
  partial block B
  end B;
  class C
  end C;
end Sample;
model Second "another top-level class"
end Second;
'''


def test_roundtrip_sample_covering_every_construct():
    sd = roundtrip(SAMPLE)
    assert sd.within == ("Lib", "Sub")
    (pkg, second) = sd.classes
    assert pkg.encapsulated and second.name == "Second"
    ev = next(c for c in pkg.classes if c.name == "Everything")
    assert len(ev.equations) == 18 and len(ev.initial_equations) == 2
    assert ev.annotation is not None and len(ev.extends) == 2
    assert [c.name for c in ev.components if c.protected] == ["hidden"]


def test_long_and_deep_expressions():
    chain = " - ".join(f"y{i}" for i in range(3000))
    text = f"model A\nequation\n  x = {'(' * 200}1{')' * 200} + {chain};\nend A;\n"
    sd = parse(text, "deep.mdl")  # (too deep for strip(): compare the printed text)
    printed = format_stored_definition(sd)
    assert format_stored_definition(parse(printed, "deep.mdl")) == printed
    assert printed.count("(") == 0
    rhs = sd.classes[0].equations[0].rhs
    assert isinstance(rhs, ast.Binary) and rhs.op == "-" and sx(rhs.right) == "y2999"


def test_roundtrip_stdlib_and_examples():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    files = sorted((root / "stdlib").rglob("*.mdl")) + sorted((root / "examples").rglob("*.mdl"))
    assert files
    for f in files:
        roundtrip(f.read_text())


# ---------------------------------------------------------------- the Modelica of real libraries
# (MSL 4.0 and the compliance suite use these; MLS 3.5 appendix B gives the productions)


def test_pure_impure_and_operator_class_prefixes():
    sd = roundtrip("package P\n"
                   "  pure function f\n    input Real x;\n    output Real y;\n"
                   "  algorithm\n    y := x;\n  end f;\n"
                   "  impure function g\n  end g;\n"
                   "  operator record R\n"
                   "    encapsulated operator 'constructor'\n"
                   "      function fromReal\n      end fromReal;\n"
                   "    end 'constructor';\n"
                   "    encapsulated operator function '+'\n    end '+';\n"
                   "  end R;\n"
                   "end P;\n")
    f, g, r = sd.classes[0].classes
    assert (f.kind, f.purity, g.purity) == ("function", "pure", "impure")
    assert (r.kind, r.kind_qualifier) == ("record", "operator")
    ctor, plus = r.classes
    assert (ctor.name, ctor.kind, ctor.kind_qualifier, ctor.encapsulated) == \
        ("'constructor'", "operator", None, True)
    assert (plus.name, plus.kind, plus.kind_qualifier) == ("'+'", "function", "operator")


def test_leading_dot_names_are_global():
    sd = roundtrip("model M\n"
                   "  extends .Lib.Base;\n"
                   "  parameter .Lib.Types.T k = .Lib.Types.T.a;\n"
                   "equation\n"
                   "  y = .sin(.Lib.c) + a.b;\n"
                   "  .Lib.check(y);\n"
                   "end M;\n")
    m = sd.classes[0]
    assert m.extends[0].base.is_global and m.extends[0].base.dotted == "Lib.Base"
    k = m.components[0]
    assert k.type_name.is_global and k.modification.binding.is_global
    rhs = m.equations[0].rhs
    assert rhs.left.func.is_global and rhs.left.func.dotted == "sin"
    assert rhs.left.args[0].is_global and not rhs.right.is_global
    assert m.equations[1].call.func.is_global


def test_import_of_a_list_is_one_import_per_name():
    m = model("import Lib.Sub.{A, b};\nimport Lib.Constants.pi;")
    assert [(i.path, i.alias, i.wildcard) for i in m.imports] == [
        (("Lib", "Sub", "A"), None, False), (("Lib", "Sub", "b"), None, False),
        (("Lib", "Constants", "pi"), None, False)]


def test_tuple_equations_with_skipped_outputs():
    m = model("equation\n  (a, b) = f(x);\n  (a, , c[1]) = f(x);\n  (, b) = f(x);\n"
              "  (a) = g(x);")
    e1, e2, e3, e4 = m.equations
    assert isinstance(e1, ast.TupleEquation) and [t.dotted for t in e1.targets] == ["a", "b"]
    assert e2.targets[1] is None and e2.targets[2].parts[0].subscripts[0].value == 1
    assert e3.targets[0] is None and e3.targets[1].dotted == "b"
    assert e1.call.func.dotted == "f"
    assert isinstance(e4, ast.SimpleEquation)  # a parenthesized name, not a tuple
    roundtrip("model M\nequation\n  (a, , c) = f(x, y);\nend M;\n")


def test_tuple_equation_needs_a_call_on_the_right():
    line, col, msg = error("model M\nequation\n  (a, b) = x + 1;\nend M;\n")
    assert (line, col) == (3, 12) and "call of a function with several outputs" in msg


def test_enumeration_types():
    sd = roundtrip('package P\n'
                   '  type E = enumeration(one "the first", two, three) "three values";\n'
                   '  replaceable type Open = enumeration(:) constrainedby Base;\n'
                   'end P;\n')
    e, open_ = sd.classes[0].classes
    assert e.kind == "type" and e.description == "three values"
    en = e.short.enumeration
    assert [(lit.name, lit.description) for lit in en.literals] == \
        [("one", "the first"), ("two", ""), ("three", "")]
    assert not en.unspecified and open_.short.enumeration.unspecified
    assert open_.replaceable and open_.constrainedby.base.dotted == "Base"
    assert open_.short.enumeration.literals == ()


def test_derivative_function_and_class_extends():
    sd = roundtrip("package P\n"
                   "  function dfdx = der(f, x, y) \"partial derivative\";\n"
                   "  redeclare model extends Base(p(start = 1)) \"more\"\n"
                   "    Real z;\n"
                   "  end Base;\n"
                   "end P;\n")
    d, ext = sd.classes[0].classes
    assert d.short.base.dotted == "f" and d.short.derivative_of == ("x", "y")
    assert ext.class_extends and ext.name == "Base" and ext.description == "more"
    assert ext.extends[0].base.dotted == "Base"
    assert ext.extends[0].modification.arguments[0].name == ("p",)
    assert [c.name for c in ext.components] == ["z"]


def test_replaceable_and_constrainedby_in_modifications():
    sd = roundtrip("model M\n"
                   "  extends C(replaceable model X = B constrainedby P(k = 1), "
                   "redeclare replaceable Real r constrainedby Real);\n"
                   "  D d(redeclare each final model X = B constrainedby P);\n"
                   "end M;\n")
    m = sd.classes[0]
    x, r = m.extends[0].modification.arguments
    assert isinstance(x.redeclare, ast.ClassDef) and x.redeclare.replaceable
    assert x.redeclare.constrainedby.base.dotted == "P"
    assert isinstance(r.redeclare, ast.Component) and r.redeclare.replaceable
    assert r.redeclare.constrainedby.base.dotted == "Real"
    (dx,) = m.components[0].modification.arguments
    assert dx.each and dx.final and dx.redeclare.constrainedby.base.dotted == "P"


def test_function_partial_application_as_argument():
    e = expr("integrate(function Sine(A = 2, w = time), 0, b = function f())")
    assert isinstance(e.args[0], ast.FunctionPartial)
    assert e.args[0].func.dotted == "Sine" and [n for n, _ in e.args[0].named_args] == ["A", "w"]
    assert isinstance(e.named_args[0][1], ast.FunctionPartial)
    roundtrip("model M\nequation\n  y = q(function S(A = 2), 0);\nend M;\n")


def test_external_clauses_of_every_form():
    sd = roundtrip('package P\n'
                   '  function a\n    input Real x;\n    output Real y;\n'
                   '  external "builtin" y = sin(x);\n  end a;\n'
                   '  function b\n    input Real x;\n    output Real y;\n'
                   '  external "C";\n  end b;\n'
                   '  function c\n    input Real x;\n    output Real y;\n'
                   '  external "C" c_impl(x, y) annotation(Library = "m");\n  end c;\n'
                   '  function d\n  external;\n  end d;\n'
                   'end P;\n')
    a, b, c, d = sd.classes[0].classes
    assert (a.external.language, a.external.output.dotted, a.external.function.dotted) == \
        ("builtin", "y", "sin")
    assert a.external.span.line == 5 and a.external.span.col == 3
    assert b.external.function is None and b.external.span.end_col == 15
    assert c.external.annotation is not None and len(c.external.args) == 2
    assert (d.external.language, d.external.function) == ("C", None)


def test_vendor_annotations_and_prefixes_anywhere():
    m = model('  expandable connector Bus "a bus"\n  end Bus;\n'
              '  inner outer Real s annotation(__Dymola_tag = true);\n'
              '  stream Real h_outflow;\n'
              '  Real x[3](each start = 0, each final fixed = true);\n'
              '  Real c if false "conditional";\n'
              'equation\n'
              '  for i loop\n    connect(a[i], b[i]) annotation(Line(points = {{0, 0}}));\n'
              '  end for;\n'
              '  if c then\n    connect(a, b);\n  end if;\n'
              'initial algorithm\n  x[end] := 1;\n'
              'algorithm\n  while x[1] < 2 loop\n    break;\n  end while;\n  return;\n'
              'annotation(experiment(StopTime = 1, __OpenModelica_simulationFlags(s = "dassl")),'
              ' __Dymola_experimentSetupOutput);')
    assert m.classes[0].kind_qualifier == "expandable"
    s, h, x, c = m.components
    assert s.inner_outer == "inner outer" and h.stream and c.condition is not None
    assert x.modification.arguments[0].each
    assert m.equations[0].indices[0].range is None
    assert len(m.initial_algorithms) == 1 and len(m.algorithms) == 1
