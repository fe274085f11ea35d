"""Enumeration types (MLS 4.9.5): part of the Elaborator (a mixin, see elaborator.py).

`type E = enumeration(a, b, c)` is an Integer-like type whose values are the
literals E.a, E.b, E.c, stored as the Integers 1, 2, 3 (their ordinals): a
variable of type E is an Integer variable of the flat model, and results show
it by that number. On top of the numbers, a light type check on the syntax
tree keeps the types apart where the MLS does: a value of E is no Integer
(`Integer(E.a)` converts it), `E(2)` converts back, literals are only
compared with values of the same enumeration.

Also here: the builtin enumerations StateSelect and AssertionLevel, the size
of an enumeration as an array dimension (`Real x[E]`) and as a for-range
(`for e in E loop`).
"""
from __future__ import annotations

from ..ir import ast
from ..ir import expr as fx
from ..ir.source import MdlcError, Span
from ..library import ClassNode
from .instances import _NOT_AN_INSTANCE, ArrayInst, Ctx, Expanded, Inst
from .values import Value

# MLS 4.9.5.1 (StateSelect) and 8.3.7 (AssertionLevel); mdlc reads neither but the
# literals have their values
BUILTIN_ENUMERATIONS = {
    "StateSelect": ("never", "avoid", "default", "prefer", "always"),
    "AssertionLevel": ("error", "warning"),
}

# attribute names of an enumeration type cannot name its literals (MLS 4.9.5)
_ATTRIBUTE_NAMES = ("quantity", "min", "max", "start", "fixed")

_RELATIONAL = frozenset(("<", "<=", ">", ">=", "==", "<>"))

NUMBER = "number"  # the type _enum_type gives a plain number (Integer or Real)


class Enumerations:
    """The enumeration part of Elaborator (a mixin of it): uses its `lib`,
    expand(), resolve() and `builtin_enums`."""

    def _expand_enumeration(self, exp: Expanded, en: ast.Enumeration, cls: ClassNode) -> None:
        """`type E = enumeration(...)`: an Integer-like type with literals."""
        seen: set[str] = set()
        for lit in en.literals:
            if lit.name in seen:
                raise MdlcError(f"enumeration literal '{lit.name}' is given twice", lit.span)
            if lit.name in _ATTRIBUTE_NAMES:
                raise MdlcError(f"'{lit.name}' is an attribute of enumeration types and cannot "
                                "name a literal", lit.span)
            seen.add(lit.name)
        exp.builtin = "Integer"
        exp.enumeration = tuple(lit.name for lit in en.literals)
        exp.enum_class = cls
        exp.enum_unspecified = en.unspecified

    def _builtin_enum(self, name: str) -> ClassNode | None:
        """The ClassNode of a builtin enumeration (made on first use, outside the library)."""
        if name not in BUILTIN_ENUMERATIONS:
            return None
        if name not in self.builtin_enums:
            span = Span("<builtin>", 1, 1)
            literals = tuple(ast.EnumLiteral(n, "", span) for n in BUILTIN_ENUMERATIONS[name])
            short = ast.ShortClass(ast.NameRef((ast.NamePart("enumeration"),), span), (), None,
                                   None, None, ast.Enumeration(literals, False, span))
            cd = ast.ClassDef(name, "type", False, False, "", (), (), (), (), (), (), (), None,
                              short, span)
            node = ClassNode(name, name, self.lib.root)
            node.defs.append(cd)  # not a library file: its definition is given here
            self.builtin_enums[name] = node
        return self.builtin_enums[name]

    def _find_class(self, name: str, scope: ClassNode) -> ClassNode | None:
        """lib.find, then the builtin enumerations (which a library class may shadow)."""
        cls = self.lib.find(name, scope)
        if cls is None and "." not in name:
            cls = self._builtin_enum(name)
        return cls

    def _enumeration(self, cls: ClassNode | None) -> Expanded | None:
        """The expansion of cls if it is an enumeration type, else None."""
        if cls is None or cls.ast.short is None:  # (an enumeration is a short class)
            return None
        exp = self.expand(cls)
        return exp if exp is not None and exp.enumeration is not None else None

    def _enum_literal(self, exp: Expanded, name: str, span: Span | None) -> fx.Num:
        if exp.enum_unspecified:
            raise MdlcError(f"'{exp.enum_class.qualified}' is enumeration(:): it has no "
                            "literals until it is redeclared", span)
        if name not in exp.enumeration:
            raise MdlcError(f"enumeration '{exp.enum_class.qualified}' has no literal '{name}' "
                            f"(it has {', '.join(exp.enumeration)})", span)
        return fx.Num(float(exp.enumeration.index(name) + 1))

    def _type_size(self, node: ast.Expr, ctx: Ctx) -> int | None:
        """The number of values of a type used as a dimension or range: an
        enumeration's literals, Boolean's 2; None if node does not name a type."""
        if not isinstance(node, ast.NameRef) or any(p.subscripts for p in node.parts):
            return None
        first = node.parts[0].ident
        if first in ctx.loop or (ctx.locals is not None and first in ctx.locals):
            return None
        if ctx.inst is not None and ctx.inst.expanded is not None and \
                first in ctx.inst.expanded.by_name:
            return None  # a component of that name
        if node.dotted == "Boolean":
            return 2
        exp = self._enumeration(self._find_class(node.dotted, ctx.lexical))
        if exp is None:
            return None
        if exp.enum_unspecified:
            raise MdlcError(f"'{node.dotted}' is enumeration(:): it has no literals", node.span)
        return len(exp.enumeration)

    def _enum_conversion(self, exp: Expanded, node: ast.Call, value: Value) -> Value:
        """`E(i)`: the literal of E whose ordinal is i (MLS 4.9.5.3)."""
        if len(node.args) != 1 or node.named_args:
            raise MdlcError(f"{node.func.dotted}() takes one Integer argument", node.span)
        if isinstance(value, fx.Num) and not 1 <= value.value <= len(exp.enumeration):
            raise MdlcError(f"{node.func.dotted}({value.value:g}): the enumeration has the "
                            f"values 1 to {len(exp.enumeration)}", node.span)
        return value

    # ------------------------------------------------------------ the type check

    def _enum_type(self, node: ast.Expr, ctx: Ctx):
        """The enumeration type (its ClassNode) of an expression, NUMBER for a
        plain number, None where this light check does not know."""
        if isinstance(node, ast.Number):
            return NUMBER
        if isinstance(node, ast.Binary):
            return None if node.op in _RELATIONAL or node.op in ("and", "or") else NUMBER
        if isinstance(node, ast.Unary):
            return self._enum_type(node.operand, ctx) if node.op != "not" else None
        if isinstance(node, ast.IfExpr):
            return self._enum_type(node.branches[0][1], ctx)
        if isinstance(node, ast.Call):
            name = node.func.dotted
            if name in ("Integer", "integer", "size", "div", "mod", "rem"):
                return NUMBER
            exp = self._enumeration(self._find_class(name, ctx.lexical)) \
                if name not in ("pre", "der", "noEvent") else None
            if exp is not None:
                return exp.enum_class
            if name in ("pre", "noEvent") and len(node.args) == 1:
                return self._enum_type(node.args[0], ctx)
            return None
        if isinstance(node, ast.NameRef):
            return self._name_enum_type(node, ctx)
        return None

    def _name_enum_type(self, ref: ast.NameRef, ctx: Ctx):
        first = ref.parts[0].ident
        if first in ctx.loop or (ctx.locals is not None and first in ctx.locals) or \
                ref.dotted == "time":
            return None
        if not ref.is_global:
            try:
                node = self.resolve(ref, ctx)
            except MdlcError:
                return None  # flattening reports it
            while isinstance(node, (list, ArrayInst)):
                elements = node.elements if isinstance(node, ArrayInst) else node
                if not elements:
                    return None
                node = elements[0]
            if isinstance(node, Inst):
                exp = self._enumeration(node.cls)
                return exp.enum_class if exp is not None else None
            if node is not _NOT_AN_INSTANCE:
                return None
        if len(ref.parts) >= 2:  # a literal E.a
            scope = self.lib.root if ref.is_global else ctx.lexical
            exp = self._enumeration(self._find_class(".".join(p.ident for p in ref.parts[:-1]),
                                                     scope))
            if exp is not None:
                return exp.enum_class
        return None

    def _check_binding_type(self, inst: Inst, binding: ast.Expr, ctx: Ctx) -> None:
        """The value bound to a variable has its type: a value of the same
        enumeration for an enumeration variable, no enumeration value otherwise."""
        declared = self._enumeration(inst.cls)
        if declared is None and not isinstance(binding, (ast.NameRef, ast.IfExpr, ast.Call)):
            return  # (the common case: a number or a formula bound to a Real)
        given = self._enum_type(binding, ctx)
        if declared is not None:
            want = declared.enum_class
            if given is NUMBER:
                raise MdlcError(f"'{inst.path}' is of type '{want.qualified}': bind it to a "
                                f"literal such as {want.name}.{(declared.enumeration or ('a',))[0]}"
                                f" (or convert a number with {want.name}(i))", binding.span)
            if isinstance(given, ClassNode) and not self._same_enum(given, want):
                raise MdlcError(f"'{inst.path}' is of type '{want.qualified}', the value is of "
                                f"type '{given.qualified}'", binding.span)
        elif isinstance(given, ClassNode):
            raise MdlcError(f"'{inst.path}' is of type {inst.builtin or 'Real'}, the value is of "
                            f"enumeration type '{given.qualified}': convert it with Integer(...)",
                            binding.span)

    def _check_comparison(self, node: ast.Binary, ctx: Ctx) -> None:
        left = self._enum_type(node.left, ctx)
        if left is None:
            return
        right = self._enum_type(node.right, ctx)
        if right is None or (left is NUMBER and right is NUMBER):
            return
        if left is NUMBER or right is NUMBER or not self._same_enum(left, right):
            def name(t) -> str:
                return "a number" if t is NUMBER else f"a value of '{t.qualified}'"
            raise MdlcError(f"'{node.op}' compares {name(left)} with {name(right)}; an "
                            "enumeration value only compares with values of its own type "
                            "(Integer(e) gives its ordinal)", node.span)

    def _same_enum(self, a: ClassNode, b: ClassNode) -> bool:
        return a is b or self.expand(a).enumeration == self.expand(b).enumeration and \
            (self.expand(a).enum_class is self.expand(b).enum_class)
