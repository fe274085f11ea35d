"""Parser: .mdl text -> `ir.ast.StoredDefinition` (the only module that imports lark).

`parse(text, path)` runs lark's LALR(1) parser over `grammar.lark` with `_ToAst`
(a Transformer with one method per grammar rule) applied *while parsing*: no
parse tree is built, each rule's method builds `ir.ast` nodes as soon as the
rule is reduced. The LALR table is cached on disk by lark, see `_parser`.

Spans come from tokens, not from lark's `propagate_positions` (which costs
about as much as the parse itself): every method computes its node's span from
its first and last child, a token or a value that has a span. The grammar keeps
(by naming them) the keyword and bracket tokens that start or end a construct.

Every lark error becomes an `MdlcError` whose message names the offending token
and what was expected, in user terms, e.g.

    model.mdl:4:9: error: unexpected ')'; expected an expression
"""
from __future__ import annotations

import re
import threading
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

from lark import Lark, Token, Transformer
from lark.lexer import Lexer
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from .ir import ast
from .ir.source import Diagnostic, MdlcError, Span

__all__ = ["parse", "KEYWORDS"]

# Every Modelica 3.5 keyword plus mdlc's `branches` and `reference`. The ones
# the grammar uses are keyword tokens; the lexer rejects the others (with a
# specific message for the unsupported constructs they start).
KEYWORDS = frozenset("""
    algorithm and annotation block branches break class connect connector constant
    constrainedby der discrete each else elseif elsewhen encapsulated end enumeration
    equation expandable extends external false final flow for function if import impure
    in initial inner input loop model not operator or outer output package parameter
    partial protected public pure record redeclare reference replaceable return stream
    then true type when while within
""".split())

_UNSUPPORTED_KEYWORDS: dict[str, str] = {}


# ---------------------------------------------------------------- lexing


class _LexProblem(Exception):
    """Raised by the lexer; `parse` turns it into an MdlcError."""

    def __init__(self, message: str, token: Token):
        super().__init__(message)
        self.message = message
        self.token = token


class _Lexer(Lexer):
    """The tokenizer: lark's basic-lexer semantics (but faster) plus a few contextual rules.

    The terminals (and their order: priority, then longest pattern first, as
    lark's basic lexer does) come from grammar.lark; keywords are the string
    terminals that look like identifiers and are looked up in a dict. On top:

    - `end` inside ( [ { is END_SUB, the `end` of a subscript like `x[end - 1]`
      (`end` closing a class, `for`, `if` or `when` is never inside brackets);
    - `initial` directly followed by `(` is INITIAL_FN, the `initial()` call;
    - `reference` is a keyword only where a branch terminal stands (after ':' or
      '->', outside brackets); elsewhere it is a name (Modelica does not reserve it);
    - reserved words the grammar does not use, `redeclare`/`replaceable` in a
      modification, bad characters, unclosed comments and strings raise
      `_LexProblem` with a readable message.
    """

    def __init__(self, conf):
        terminals = list(conf.terminals)
        ident = next(t for t in terminals if t.name == "IDENT")
        ident_re = re.compile(ident.pattern.to_regexp())
        self.keywords = {t.pattern.value: t.name for t in terminals
                         if t.pattern.type == "str" and ident_re.fullmatch(t.pattern.value)}
        rest = [t for t in terminals if t.name not in self.keywords.values()]
        rest.sort(key=lambda t: (-t.priority, -t.pattern.max_width, -len(t.pattern.value),
                                 t.name))
        self.regex = re.compile("|".join(f"(?P<{t.name}>{t.pattern.to_regexp()})"
                                         for t in rest))
        self.ignore = frozenset(conf.ignore)

    def lex(self, text: str):
        match = self.regex.match
        keywords = self.keywords
        ignore = self.ignore
        pos, n = 0, len(text)
        line, line_start = 1, 0
        depth = 0
        pending = None  # an INITIAL token waiting for its successor
        previous = ""  # the type of the last token yielded
        while pos < n:
            m = match(text, pos)
            if m is None:
                raise _LexProblem(self._bad_character(text, pos),
                                  Token("ERROR", text[pos], pos, line, pos - line_start + 1,
                                        line, pos - line_start + 2, pos + 1))
            kind = m.lastgroup
            value = m.group()
            end = m.end()
            if kind in ignore:
                newlines = value.count("\n")
                if newlines:
                    line += newlines
                    line_start = pos + value.rfind("\n") + 1
                pos = end
                continue
            col = pos - line_start + 1
            if kind == "STRING" and "\n" in value:
                start_line = line
                line += value.count("\n")
                line_start = pos + value.rfind("\n") + 1
                tok = Token(kind, value, pos, start_line, col, line, end - line_start + 1, end)
            else:
                if kind == "IDENT":
                    kind = keywords.get(value, "IDENT")
                    if kind == "REFERENCE" and (depth or previous not in ("COLON", "ARROW")):
                        kind = "NAME"  # a name spelled 'reference' (typed IDENT below)
                tok = Token(kind, value, pos, line, col, line, col + end - pos, end)
            pos = end
            if pending is not None:
                if kind == "LPAR":
                    pending.type = "INITIAL_FN"
                yield pending
                pending = None
            if kind == "NAME":
                tok.type = "IDENT"
            elif kind == "IDENT":
                if value in KEYWORDS:
                    raise _LexProblem(_UNSUPPORTED_KEYWORDS.get(
                        value, f"'{value}' is a reserved word"), tok)
            elif kind in ("LPAR", "LSQB", "LBRACE", "DOT_LBRACE"):
                depth += 1
            elif kind in ("RPAR", "RSQB", "RBRACE"):
                if depth:
                    depth -= 1
            elif kind == "END":
                if depth:
                    tok.type = "END_SUB"
            elif kind == "INITIAL":
                pending = tok
                previous = kind
                continue
            elif kind == "SLASH" and text.startswith("*", pos):
                raise _LexProblem("unterminated comment: '/*' without '*/'", tok)
            previous = kind
            yield tok
        if pending is not None:
            yield pending

    @staticmethod
    def _bad_character(text: str, pos: int) -> str:
        ch = text[pos]
        if ch == '"':
            return "unterminated string: '\"' without a closing '\"'"
        if ch == "'":
            return "unterminated quoted name: \"'\" without a closing \"'\""
        return f"unexpected character {_quote(ch)}"


_PARSER: Lark | None = None
_TRANSFORMER: "_ToAst | None" = None
_LOCK = threading.Lock()  # the parser's transformer holds the current file's path


def _parser() -> Lark:
    """The lark parser, built once per process; lark caches the LALR table on disk."""
    global _PARSER, _TRANSFORMER
    if _PARSER is None:
        _TRANSFORMER = _ToAst()
        _PARSER = Lark.open("grammar.lark", rel_to=__file__, parser="lalr", lexer=_Lexer,
                            propagate_positions=False, maybe_placeholders=False,
                            transformer=_TRANSFORMER, cache=True)
    return _PARSER


# ---------------------------------------------------------------- entry point


def parse(text: str, path: str) -> ast.StoredDefinition:
    """Parse one .mdl file. Raises MdlcError (never a lark exception) on bad text."""
    with _LOCK:
        parser = _parser()
        assert _TRANSFORMER is not None
        _TRANSFORMER.path = path
        if text.startswith("\ufeff"):  # a byte-order mark: a blank, for the lexer
            text = " " + text[1:]
        try:
            within, classes = parser.parse(text)
        except _LexProblem as e:
            raise MdlcError(e.message, _token_span(e.token, path)) from None
        except UnexpectedInput as e:
            raise _syntax_error(e, text, path, parser) from None
    end_line, end_col = _end_position(text)
    return ast.StoredDefinition(path, within, classes, Span(path, 1, 1, end_line, end_col))


def _token_span(tok: Token, path: str) -> Span:
    return Span(path, tok.line, tok.column, tok.end_line, tok.end_column)


def _end_position(text: str) -> tuple[int, int]:
    line = text.count("\n") + 1
    col = len(text) - (text.rfind("\n") + 1) + 1
    return line, col


# ---------------------------------------------------------------- syntax errors

# user-facing names of the regex terminals
_TERMINAL_WORDS = {
    "IDENT": "a name",
    "UNSIGNED_NUMBER": "a number",
    "STRING": "a string",
}
_HIDDEN_TERMINALS = {"$END", "END_SUB", "INITIAL_FN"}
# terminals (by pattern) that can start an expression / equation / declaration
_EXPR_START = {"(", "[", "{", "true", "false", "der", "not", "+", "-", ".+", ".-", "if", ".",
               "IDENT", "UNSIGNED_NUMBER", "STRING", "END_SUB", "INITIAL_FN"}
_EQUATION_START = _EXPR_START | {"connect", "for", "when", "while", "break", "return"}
_DECLARATION_START = {"IDENT", "class", "model", "record", "block", "connector", "type",
                      "package", "function", "operator", "expandable", "partial", "pure",
                      "impure", ".",
                      "encapsulated", "redeclare", "final", "inner", "outer", "replaceable",
                      "flow", "stream", "discrete", "parameter", "constant", "input",
                      "output", "import", "extends"}
_OPERATORS = {"+", "-", ".+", ".-", "*", "/", ".*", "./", "^", ".^", "<", "<=", ">", ">=",
              "==", "<>", "and", "or"}
_CLOSERS = (";", ")", "]", "}", ",")


def _syntax_error(e: UnexpectedInput, text: str, path: str, parser: Lark) -> MdlcError:
    if isinstance(e, UnexpectedCharacters):
        ch = text[e.pos_in_stream] if e.pos_in_stream < len(text) else ""
        return MdlcError(f"unexpected character {_quote(ch)}",
                         Span(path, e.line, e.column, e.line, e.column + 1))
    tok = getattr(e, "token", None)
    at_eof = isinstance(e, UnexpectedEOF) or (tok is not None and tok.type == "$END")
    if at_eof:
        if tok is not None and getattr(tok, "end_line", None):
            line, col = tok.end_line, tok.end_column  # just after the last token
        else:
            line, col = _end_position(text)
        span = Span(path, line, col, line, col)
        found = "end of file"
    else:
        span = _token_span(tok, path)
        found = _describe_token(tok)

    expected, closer = _expected_words(e, parser)
    notes: tuple[str, ...] = ()
    if at_eof and closer is not None:
        message = f"unexpected end of file; expected {closer}"
    else:
        message = f"unexpected {found}"
        if expected:
            message += "; expected " + _join_or(expected)
        if tok.type != "IDENT" and tok.value in KEYWORDS and "a name" in expected:
            notes = (f"'{tok.value}' is a reserved word; it cannot be used as a name",)
        elif "';'" in expected and not at_eof:
            before = text[:tok.start_pos].rstrip()
            prev_line = before.count("\n") + 1
            if before and prev_line < span.line:
                notes = (f"is a ';' missing at the end of line {prev_line}?",)
    return MdlcError([Diagnostic(span, message, notes=notes)])


def _expected_words(e: UnexpectedInput, parser: Lark) -> tuple[list[str], str | None]:
    """What the parser would have accepted, as a short list of user-facing words,
    plus the closing phrase of the innermost open construct (e.g. "'end Foo;'")."""
    names: set[str] = set()
    if isinstance(e, UnexpectedToken) and e.interactive_parser is not None:
        try:  # accepts() replays the parser on every candidate token: exact
            names = set(e.accepts)
        except Exception:
            names = set()
    if not names:
        names = set(getattr(e, "expected", None) or ())
    patterns = {t.name: t.pattern.value for t in parser.terminals
                if t.pattern.type == "str"}
    keys = {patterns.get(n, n) for n in names} - _HIDDEN_TERMINALS
    words: list[str] = []
    closer = None
    if "end" in keys:
        closer = _open_construct(e)
        keys.discard("end")
    for c in _CLOSERS:
        if c in keys:
            words.append(f"'{c}'")
            keys.discard(c)
    if closer is not None:
        words.append(closer)
    if "connect" in keys:
        words.append("an equation")
        keys -= _EQUATION_START
    elif "UNSIGNED_NUMBER" in keys:
        words.append("an expression")
        keys -= _EXPR_START
    if "parameter" in keys:
        words.append("a declaration")
        keys -= _DECLARATION_START
    if "*" in keys:
        words.append("an operator")
        keys -= _OPERATORS
    if "IDENT" in keys:
        class_name = _class_name_after_end(e)
        words.append(f"'{class_name}'" if class_name else "a name")
        keys.discard("IDENT")
    if "=" in keys:  # `a:b = ...` is legal, but ':' only confuses here
        keys.discard(":")
    words += [f"'{k}'" for k in sorted(keys - _TERMINAL_WORDS.keys())]
    words += [_TERMINAL_WORDS[k] for k in sorted(keys & _TERMINAL_WORDS.keys())]
    if len(words) > 5:
        words = words[:4] + ["..."]
    return words, closer


def _value_stack(e: UnexpectedInput) -> list[Any]:
    ip = getattr(e, "interactive_parser", None)
    try:
        return list(ip.parser_state.value_stack) if ip is not None else []
    except AttributeError:
        return []


def _open_construct(e: UnexpectedInput) -> str:
    """The `end ...;` that closes the innermost open class, for, if or when."""
    stack = _value_stack(e)
    for i in range(len(stack) - 1, -1, -1):
        item = stack[i]
        if isinstance(item, Token):
            if item.type in ("FOR", "IF", "WHEN", "WHILE"):
                return f"'end {item.value};'"
        elif isinstance(item, _ClassPrefixes):
            if i + 1 < len(stack) and isinstance(stack[i + 1], Token):
                return f"'end {stack[i + 1].value};'"
    return "'end'"


def _class_name_after_end(e: UnexpectedInput) -> str | None:
    """After the `end` of a class, the only acceptable name is the class's own."""
    stack = _value_stack(e)
    if not stack or not isinstance(stack[-1], Token) or stack[-1].type != "END":
        return None
    for i in range(len(stack) - 2, -1, -1):
        item = stack[i]
        if isinstance(item, _ClassPrefixes):
            if i + 1 < len(stack) and isinstance(stack[i + 1], Token):
                return str(stack[i + 1].value)
    return None


def _describe_token(tok: Token) -> str:
    if tok.type == "STRING":
        s = tok.value if len(tok.value) <= 20 else tok.value[:16] + '..."'
        return f"string {s}"
    return _quote(tok.value)


def _quote(s: str) -> str:
    if s == "":
        return "end of file"
    if s == "'":
        return '"\'"'
    if s.isprintable():
        return f"'{s}'"
    return repr(s)


def _join_or(words: list[str]) -> str:
    if len(words) == 1:
        return words[0]
    if words[-1] == "...":
        return ", ".join(words)
    return ", ".join(words[:-1]) + " or " + words[-1]


# ---------------------------------------------------------------- literals

_ESCAPES = {'"': '"', "'": "'", "?": "?", "\\": "\\", "a": "\a", "b": "\b", "f": "\f",
            "n": "\n", "r": "\r", "t": "\t", "v": "\v"}


def _decode_string(tok: Token, path: str) -> str:
    body = tok.value[1:-1]
    if "\\" not in body:
        return body
    out = []
    i, n = 0, len(body)
    while i < n:
        ch = body[i]
        if ch == "\\":
            esc = body[i + 1]  # the STRING pattern never ends in a lone backslash
            if esc not in _ESCAPES:
                raise MdlcError(f"unknown escape sequence '\\{esc}' in a string",
                                _token_span(tok, path),
                                notes=("known escapes: \\\" \\' \\? \\\\ \\a \\b \\f \\n "
                                       "\\r \\t \\v",))
            out.append(_ESCAPES[esc])
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


# ---------------------------------------------------------------- operators

# binding power of each binary operator (B.2.7): or < and < (not) < relational
# < additive < multiplicative < power
_OR, _AND, _NOT, _REL, _ADD, _MUL, _POW = 1, 2, 3, 4, 5, 6, 7
_BINARY_LEVEL = {
    "or": _OR, "and": _AND,
    "<": _REL, "<=": _REL, ">": _REL, ">=": _REL, "==": _REL, "<>": _REL,
    "+": _ADD, "-": _ADD, ".+": _ADD, ".-": _ADD,
    "*": _MUL, "/": _MUL, ".*": _MUL, "./": _MUL,
    "^": _POW, ".^": _POW,
}


# ---------------------------------------------------------------- intermediate values
# Passed between Transformer methods; never part of the AST. Those with a
# `span` provide a position to the span of their parent.


class _Name(NamedTuple):  # name: a.b.c
    parts: tuple[str, ...]
    span: Span
    is_global: bool = False  # written with a leading '.'


class _Subs(NamedTuple):  # array_subscripts
    items: tuple[ast.Expr, ...]
    span: Span


class _Desc(NamedTuple):  # string_comment
    text: str
    span: Span


class _Comment(NamedTuple):
    description: str
    annotation: ast.Annotation | None
    span: Span


_NO_COMMENT = _Comment("", None, None)  # type: ignore[arg-type]


class _TypePrefix(NamedTuple):
    flow: bool
    stream: bool
    variability: str | None
    causality: str | None
    tokens: tuple[Token, ...]


class _ElementPrefix(NamedTuple):
    final: bool
    inner_outer: str | None
    replaceable: bool = False


class _Condition(NamedTuple):
    expr: ast.Expr
    span: Span


class _Decl(NamedTuple):
    name: str
    dims: tuple[ast.Expr, ...]
    modification: ast.Modification | None
    condition: ast.Expr | None
    description: str
    annotation: ast.Annotation | None
    span: Span


class _ComponentGroup(NamedTuple):
    """One component clause; composition() makes a Component per declaration."""

    prefix: _ElementPrefix
    type_prefix: _TypePrefix
    type_name: ast.NameRef
    type_dims: tuple[ast.Expr, ...]
    decls: tuple[_Decl, ...]
    constraint: "ast.Constraint | None" = None


class _Section(NamedTuple):
    # 'public' | 'protected' | 'equation' | 'initial' | 'branches' |
    # 'algorithm' | 'initial algorithm' (items: (ast.Algorithm,))
    kind: str
    items: tuple


class _Args(NamedTuple):  # function_call_args / function_arguments
    args: tuple[ast.Expr, ...]
    named: tuple[tuple[str, ast.Expr], ...]
    span: Span | None  # of the parentheses (function_call_args only)


class _Named(NamedTuple):
    name: str
    value: ast.Expr
    span: Span


class _Pair(NamedTuple):  # (condition, value-or-body) of elseif / elsewhen
    cond: ast.Expr
    then: Any


class _Else(NamedTuple):
    body: tuple


def _if_parts(c) -> tuple[tuple, tuple, Token]:
    """(branches, else body, the closing token) of an if- or when-equation or
    statement: IF cond "then" body (elseif: _Pair)* (else: _Else)? "end" IF, and
    WHEN cond "then" body (elsewhen: _Pair)* "end" WHEN (no else)."""
    branches = [(c[1], c[2])]
    else_body: tuple = ()
    end_tok = c[0]
    for x in c[3:]:
        if isinstance(x, _Pair):
            branches.append((x.cond, x.then))
        elif isinstance(x, _Else):
            else_body = x.body
        elif isinstance(x, Token):
            end_tok = x
    return tuple(branches), else_body, end_tok


class _Slot(NamedTuple):  # output_slot of a tuple assignment
    ref: "ast.NameRef | None"


class _Within(NamedTuple):
    path: tuple[str, ...]


class _ExternalCall(NamedTuple):  # external_function_call
    output: "ast.NameRef | None"
    function: ast.NameRef
    args: tuple[ast.Expr, ...]
    span: Span


class _Output(NamedTuple):  # output_item of a tuple equation
    expr: ast.Expr
    span: Span


@dataclass(frozen=True, slots=True)
class _ClassPrefixes:
    partial: bool
    kind: str
    qualifier: str | None  # 'operator' (record, function) | 'expandable' (connector)
    first: Token
    purity: str | None = None  # 'pure' | 'impure' (function)


@dataclass(frozen=True, slots=True)
class _ClassSpec:
    name: str
    description: str
    body: "_Body | None"
    short: ast.ShortClass | None
    annotation: ast.Annotation | None
    end_name: str | None
    last: Any  # the token or value the class definition ends with
    extends: "ast.Extends | None" = None  # of `extends Name(mods) ... end Name`


@dataclass(frozen=True, slots=True)
class _Body:
    components: tuple[ast.Component, ...]
    extends: tuple[ast.Extends, ...]
    imports: tuple[ast.Import, ...]
    classes: tuple[ast.ClassDef, ...]
    equations: tuple[ast.Equation, ...]
    initial_equations: tuple[ast.Equation, ...]
    branches: tuple[ast.Branch, ...]
    annotation: ast.Annotation | None
    algorithms: tuple[ast.Algorithm, ...] = ()
    initial_algorithms: tuple[ast.Algorithm, ...] = ()
    external: ast.ExternalClause | None = None


_EMPTY_BODY = _Body((), (), (), (), (), (), (), None)


def _start(x) -> tuple[int, int]:
    if isinstance(x, Token):
        return x.line, x.column
    s = x.span
    return s.line, s.col


def _end(x) -> tuple[int, int]:
    if isinstance(x, Token):
        return x.end_line, x.end_column
    s = x.span
    return s.end_line, s.end_col


class _ToAst(Transformer):
    """One method per grammar rule (or alias); the docstring is the production.

    Runs inside the LALR parser (lark's `transformer=` option): each method gets
    the rule's children (sub-results, and the named tokens) as a list.
    """

    def __init__(self):
        super().__init__(visit_tokens=False)
        self.path = "<unknown>"

    def _sp(self, first, last) -> Span:
        """The span from the start of `first` to the end of `last` (tokens or spanned)."""
        line, col = _start(first)
        end_line, end_col = _end(last)
        return Span(self.path, line, col, end_line, end_col)

    def _tok(self, tok: Token) -> Span:
        return Span(self.path, tok.line, tok.column, tok.end_line, tok.end_column)

    # B.2.1 stored definition ------------------------------------------------

    def start(self, c):
        """start: stored_definition"""
        return c[0]

    def stored_definition(self, c):
        """stored_definition: within_clause? stored_class*
        (parse() adds the path and the span of the whole file)"""
        if c and isinstance(c[0], _Within):
            return c[0].path, tuple(c[1:])
        return None, tuple(c)

    def within_clause(self, c):
        """within_clause: "within" name? ";" """
        return _Within(c[0].parts if c else ())

    def stored_class(self, c):
        """stored_class: FINAL? class_definition ";"  (a top-level 'final' is ignored)"""
        return c[-1]

    # B.2.2 class definition -------------------------------------------------

    def class_definition(self, c):
        """class_definition: ENCAPSULATED? class_prefixes class_specifier"""
        prefixes: _ClassPrefixes = c[-2]
        spec: _ClassSpec = c[-1]
        body = spec.body or _EMPTY_BODY
        extends = body.extends if spec.extends is None else (spec.extends,) + body.extends
        return ast.ClassDef(
            name=spec.name, kind=prefixes.kind, partial=prefixes.partial,
            encapsulated=len(c) == 3, description=spec.description,
            components=body.components, extends=extends, imports=body.imports,
            classes=body.classes, equations=body.equations,
            initial_equations=body.initial_equations, branches=body.branches,
            annotation=spec.annotation, short=spec.short,
            span=self._sp(prefixes.first if len(c) == 2 else c[0], spec.last),
            end_name=spec.end_name, kind_qualifier=prefixes.qualifier,
            algorithms=body.algorithms, initial_algorithms=body.initial_algorithms,
            external=body.external, purity=prefixes.purity,
            class_extends=spec.extends is not None)

    def class_prefixes(self, c):
        """class_prefixes: PARTIAL? ("class" | "model" | OPERATOR? "record" | "block"
                                    | EXPANDABLE? "connector" | "type" | "package"
                                    | (PURE | IMPURE)? OPERATOR? "function" | OPERATOR)"""
        words = [t.value for t in c]
        partial = words[0] == "partial"
        if partial:
            words = words[1:]
        purity = words[0] if words[0] in ("pure", "impure") else None
        qualifier = next((w for w in words[:-1] if w in ("operator", "expandable")), None)
        return _ClassPrefixes(partial, words[-1], qualifier, c[0], purity)

    def long_class_specifier(self, c):
        """long_class_specifier: IDENT string_comment? composition "end" IDENT"""
        name_tok, end_tok = c[0], c[-1]
        description = c[1].text if len(c) == 4 else ""
        body: _Body = c[-2]
        if end_tok.value != name_tok.value:
            raise MdlcError(f"class '{name_tok.value}' ends with 'end {end_tok.value}'",
                            self._tok(end_tok),
                            notes=(f"write 'end {name_tok.value};' to close the class "
                                   f"'{name_tok.value}' opened on line {name_tok.line}",))
        return _ClassSpec(name_tok.value, description, body, None, body.annotation,
                          end_tok.value, end_tok)

    def extends_class_specifier(self, c):
        """long_class_specifier: EXTENDS IDENT class_modification? string_comment?
                                 composition "end" IDENT
        (the class is its inherited namesake, extended and modified, MLS 7.3.4)"""
        mod = c[2] if isinstance(c[2], ast.Modification) else None
        spec = self.long_class_specifier([x for x in c[1:] if x is not mod])
        base = ast.NameRef((ast.NamePart(c[1].value),), self._tok(c[1]))
        extends = ast.Extends(base, mod, self._sp(c[0], mod if mod is not None else c[1]))
        return replace(spec, extends=extends)

    def enumeration_specifier(self, c):
        """short_class_specifier: IDENT "=" ENUMERATION "(" (enum_list | COLON)? RPAR comment?"""
        name_tok, enum_tok = c[0], c[1]
        literals: tuple = ()
        unspecified = False
        comment = _NO_COMMENT
        rpar = None
        for x in c[2:]:
            if isinstance(x, Token):
                if x.type == "COLON":
                    unspecified = True
                else:
                    rpar = x
            elif isinstance(x, tuple) and not isinstance(x, _Comment):
                literals = x
            else:
                comment = x
        enum = ast.Enumeration(literals, unspecified, self._sp(enum_tok, rpar))
        base = ast.NameRef((ast.NamePart("enumeration"),), self._tok(enum_tok))
        short = ast.ShortClass(base, (), None, None, None, enumeration=enum)
        return _ClassSpec(name_tok.value, comment.description, None, short,
                          comment.annotation, None, c[-1])

    def enum_list(self, c):
        """enum_list: enumeration_literal ("," enumeration_literal)*"""
        return tuple(c)

    def enumeration_literal(self, c):
        """enumeration_literal: IDENT comment?"""
        description = c[1].description if len(c) == 2 else ""
        return ast.EnumLiteral(c[0].value, description, self._tok(c[0]))

    def der_class_specifier(self, c):
        """der_class_specifier: IDENT "=" DER "(" type_specifier "," IDENT ("," IDENT)* RPAR
                                comment?"""
        name_tok, base = c[0], c[2]
        inputs = tuple(t.value for t in c[3:] if isinstance(t, Token) and t.type == "IDENT")
        comment = c[-1] if isinstance(c[-1], _Comment) else _NO_COMMENT
        short = ast.ShortClass(base, (), None, None, None, derivative_of=inputs)
        return _ClassSpec(name_tok.value, comment.description, None, short,
                          comment.annotation, None, c[-1])

    def short_class_specifier(self, c):
        """short_class_specifier: IDENT "=" base_prefix type_specifier array_subscripts?
                                  class_modification? comment?"""
        name_tok, prefix, base = c[0], c[1], c[2]
        dims: tuple = ()
        mod = None
        comment = _NO_COMMENT
        for x in c[3:]:
            if isinstance(x, _Subs):
                dims = x.items
            elif isinstance(x, ast.Modification):
                mod = x
            else:
                comment = x
        for tok in prefix.tokens:
            if tok.type in ("FLOW", "STREAM"):
                raise MdlcError(f"'{tok.value}' is not supported in a short class definition",
                                self._tok(tok))
        short = ast.ShortClass(base, dims, mod, prefix.variability, prefix.causality)
        return _ClassSpec(name_tok.value, comment.description, None, short,
                          comment.annotation, None, c[-1])

    def base_prefix(self, c):
        """base_prefix: type_prefix"""
        return c[0]

    def composition(self, c):
        """composition: element_list composition_section* external_clause?
                        composition_annotation?"""
        components: list[ast.Component] = []
        extends: list[ast.Extends] = []
        imports: list[ast.Import] = []
        classes: list[ast.ClassDef] = []
        equations: list[ast.Equation] = []
        initial: list[ast.Equation] = []
        branches: list[ast.Branch] = []
        algorithms: list[ast.Algorithm] = []
        initial_algorithms: list[ast.Algorithm] = []
        external = None
        annotation = None
        protected = False
        for part in c:
            if isinstance(part, ast.Annotation):
                annotation = part
                continue
            if isinstance(part, ast.ExternalClause):
                external = part
                continue
            if isinstance(part, _Section):
                kind, items = part.kind, part.items
                if kind == "equation":
                    equations.extend(items)
                    continue
                if kind == "initial":
                    initial.extend(items)
                    continue
                if kind == "branches":
                    branches.extend(items)
                    continue
                if kind == "algorithm":
                    algorithms.extend(items)
                    continue
                if kind == "initial algorithm":
                    initial_algorithms.extend(items)
                    continue
                protected = kind == "protected"
            else:  # the leading element_list
                items = part
            for el in items:
                if isinstance(el, tuple) and not isinstance(el, _ComponentGroup):
                    imports.extend(el)  # import A.{B, C}
                elif isinstance(el, _ComponentGroup):
                    components.extend(_components(el, protected))
                elif isinstance(el, ast.Extends):
                    extends.append(el)
                elif isinstance(el, ast.Import):
                    imports.append(el)
                else:
                    classes.append(el)
        return _Body(tuple(components), tuple(extends), tuple(imports), tuple(classes),
                     tuple(equations), tuple(initial), tuple(branches), annotation,
                     tuple(algorithms), tuple(initial_algorithms), external)

    def external_clause(self, c):
        """external_clause: EXTERNAL STRING? external_function_call? annotation_clause? ";"
        (a trailing ';' is not kept: the span ends at the last part)"""
        language = "C"
        call = None
        annotation = None
        for x in c[1:]:
            if isinstance(x, Token):
                language = _decode_string(x, self.path)
            elif isinstance(x, ast.Annotation):
                annotation = x
            else:
                call = x
        output, function, args = (call.output, call.function, call.args) if call is not None \
            else (None, None, ())
        return ast.ExternalClause(language, output, function, args, annotation,
                                  self._sp(c[0], c[-1]))

    def external_function_call(self, c):
        """external_function_call: component_reference (EQUAL component_reference)?
                                   function_call_args"""
        args: _Args = c[-1]
        if args.named:
            raise MdlcError("the arguments of an external function call cannot be named",
                            args.named[0][1].span)
        span = self._sp(c[0], args)
        if len(c) == 4:
            return _ExternalCall(c[0], c[2], args.args, span)
        return _ExternalCall(None, c[0], args.args, span)

    def public_section(self, c):
        """composition_section: "public" element_list"""
        return _Section("public", c[0])

    def protected_section(self, c):
        """composition_section: "protected" element_list"""
        return _Section("protected", c[0])

    def composition_annotation(self, c):
        """composition_annotation: annotation_clause ";" """
        return c[0]

    def element_list(self, c):
        """element_list: (element ";")*"""
        return c

    def element(self, c):
        """element: import_clause | extends_clause"""
        return c[0]

    def class_element(self, c):
        """element: element_prefixes class_definition constraining_clause?
        (`redeclare` as an element prefix, inner/outer and final are accepted and ignored)"""
        prefix: _ElementPrefix = c[0]
        constraint, description = c[2] if len(c) == 3 else (None, "")
        if not prefix.replaceable and constraint is None:
            return c[1]
        return replace(c[1], replaceable=prefix.replaceable, constrainedby=constraint,
                       description=c[1].description or description)

    def component_element(self, c):
        """element: element_prefixes component_clause constraining_clause?"""
        prefix, g = c[0], c[1]
        constraint, description = c[2] if len(c) == 3 else (None, "")
        decls = tuple(d._replace(description=d.description or description) for d in g.decls)
        return _ComponentGroup(prefix, g.type_prefix, g.type_name, g.type_dims, decls,
                               constraint)

    def constraining_clause(self, c):
        """constraining_clause: CONSTRAINEDBY type_specifier class_modification? comment?
        (a description after it belongs to the element)"""
        mod = next((x for x in c[2:] if isinstance(x, ast.Modification)), None)
        comment = next((x for x in c[2:] if isinstance(x, _Comment)), _NO_COMMENT)
        last = mod if mod is not None else c[1]
        return ast.Constraint(c[1], mod, self._sp(c[0], last)), comment.description

    def element_prefixes(self, c):
        """element_prefixes: REDECLARE? FINAL? INNER? OUTER? REPLACEABLE?"""
        final = inner = outer = replaceable = False
        for t in c:
            ty = t.type
            if ty == "FINAL":
                final = True
            elif ty == "INNER":
                inner = True
            elif ty == "OUTER":
                outer = True
            elif ty == "REPLACEABLE":
                replaceable = True
        io = "inner outer" if inner and outer else "inner" if inner else "outer" if outer else None
        return _ElementPrefix(final, io, replaceable)

    def import_alias(self, c):
        """import_clause: IMPORT IDENT "=" name comment?"""
        return ast.Import(c[2].parts, c[1].value, False, self._sp(c[0], c[2]))

    def import_wildcard(self, c):
        """import_clause: IMPORT name DOT_STAR comment?"""
        return ast.Import(c[1].parts, None, True, self._sp(c[0], c[2]))

    def import_list(self, c):
        """import_clause: IMPORT name DOT_LBRACE IDENT ("," IDENT)* RBRACE comment?
        (`import A.{B, C}` is `import A.B; import A.C;`, MLS 13.2.1)"""
        path = c[1].parts
        return tuple(ast.Import(path + (t.value,), None, False, self._sp(c[0], t))
                     for t in c[3:] if isinstance(t, Token) and t.type == "IDENT")

    def import_clause(self, c):
        """import_clause: IMPORT name comment?"""
        return ast.Import(c[1].parts, None, False, self._sp(c[0], c[1]))

    # B.2.3 extends ----------------------------------------------------------

    def extends_clause(self, c):
        """extends_clause: EXTENDS type_specifier class_modification? annotation_clause?
        (the annotation is accepted and ignored)"""
        mod = c[2] if len(c) > 2 and isinstance(c[2], ast.Modification) else None
        return ast.Extends(c[1], mod, self._sp(c[0], c[-1]))

    # B.2.4 component clause -------------------------------------------------

    def component_clause(self, c):
        """component_clause: type_prefix type_specifier array_subscripts? component_list"""
        dims = c[2].items if len(c) == 4 else ()
        return _ComponentGroup(_ElementPrefix(False, None), c[0], c[1], dims, c[-1])

    def type_prefix(self, c):
        """type_prefix: (FLOW | STREAM)? (DISCRETE | PARAMETER | CONSTANT)? (INPUT | OUTPUT)?"""
        if not c:
            return _NO_TYPE_PREFIX
        flow = stream = False
        variability = causality = None
        for t in c:
            ty = t.type
            if ty == "FLOW":
                flow = True
            elif ty == "STREAM":
                stream = True
            elif ty in ("INPUT", "OUTPUT"):
                causality = t.value
            else:
                variability = t.value
        return _TypePrefix(flow, stream, variability, causality, tuple(c))

    def component_list(self, c):
        """component_list: component_declaration ("," component_declaration)*"""
        return c

    def component_declaration(self, c):
        """component_declaration: declaration condition_attribute? comment?"""
        name_tok, dims, mod, last = c[0]
        cond = None
        comment = _NO_COMMENT
        for x in c[1:]:
            if isinstance(x, _Condition):
                cond = x.expr
            else:
                comment = x
            last = x
        return _Decl(name_tok.value, dims, mod, cond, comment.description, comment.annotation,
                     self._sp(name_tok, last))

    def condition_attribute(self, c):
        """condition_attribute: "if" expression"""
        return _Condition(c[0], c[0].span)

    def declaration(self, c):
        """declaration: IDENT array_subscripts? modification?"""
        dims: tuple = ()
        mod = None
        for x in c[1:]:
            if isinstance(x, _Subs):
                dims = x.items
            else:
                mod = x
        return (c[0], dims, mod, c[-1])

    # B.2.5 modification -----------------------------------------------------

    def modification(self, c):
        """modification: class_modification ("=" expression)?"""
        binding = c[1] if len(c) == 2 else None
        return ast.Modification(c[0].arguments, binding, self._sp(c[0], c[-1]))

    def binding_modification(self, c):
        """modification: EQUAL expression | ASSIGN expression"""
        return ast.Modification((), c[1], self._sp(c[0], c[1]))

    def class_modification(self, c):
        """class_modification: LPAR argument_list? RPAR"""
        return ast.Modification(c[1] if len(c) == 3 else (), None, self._sp(c[0], c[-1]))

    def argument_list(self, c):
        """argument_list: element_modification ("," element_modification)*"""
        return tuple(c)

    def element_modification(self, c):
        """element_modification: EACH? FINAL? name modification? string_comment?
        (the description string is accepted and ignored)"""
        each = final = False
        name: tuple[str, ...] = ()
        mod = None
        for x in c:
            if isinstance(x, Token):
                if x.type == "EACH":
                    each = True
                else:
                    final = True
            elif isinstance(x, _Name):
                name = x.parts
            elif isinstance(x, ast.Modification):
                mod = x
        return ast.ModArg(name, mod, each, final, self._sp(c[0], c[-1]))

    def redeclare_class(self, c):
        """element_redeclaration: REDECLARE? EACH? FINAL? REPLACEABLE? class_prefixes
                                  short_class_specifier constraining_clause?
        (`replaceable` without `redeclare` in a modification replaces all the same)"""
        each = any(isinstance(x, Token) and x.type == "EACH" for x in c)
        final = any(isinstance(x, Token) and x.type == "FINAL" for x in c)
        replaceable = any(isinstance(x, Token) and x.type == "REPLACEABLE" for x in c)
        constraint = None
        if isinstance(c[-1], tuple) and isinstance(c[-1][0], ast.Constraint):
            constraint = c[-1][0]
            c = c[:-1]
        cd = self.class_definition(list(c[-2:]))
        if replaceable or constraint is not None:
            cd = replace(cd, replaceable=replaceable, constrainedby=constraint)
        return ast.ModArg((cd.name,), None, each, final,
                          self._sp(c[0], constraint if constraint is not None else c[-1].last),
                          redeclare=cd)

    def redeclare_component(self, c):
        """element_redeclaration: REDECLARE? EACH? FINAL? REPLACEABLE? type_prefix
                                  type_specifier declaration comment? constraining_clause?"""
        each = any(isinstance(x, Token) and x.type == "EACH" for x in c)
        final = any(isinstance(x, Token) and x.type == "FINAL" for x in c)
        replaceable = any(isinstance(x, Token) and x.type == "REPLACEABLE" for x in c)
        constraint = None
        if isinstance(c[-1], tuple) and isinstance(c[-1][0], ast.Constraint):
            constraint = c[-1][0]
            c = c[:-1]
        k = next(i for i, x in enumerate(c) if isinstance(x, _TypePrefix))
        tp, type_name, decl = c[k], c[k + 1], c[k + 2]
        comment = c[k + 3] if len(c) > k + 3 else _NO_COMMENT
        name_tok, dims, mod, last = decl
        span = self._sp(c[0], constraint if constraint is not None
                        else c[k + 3] if len(c) > k + 3 else last)
        comp = ast.Component(
            name=name_tok.value, type_name=type_name, variability=tp.variability,
            causality=tp.causality, flow=tp.flow, stream=tp.stream, dims=dims,
            modification=mod, condition=None, description=comment.description,
            annotation=comment.annotation, protected=False, final=final, inner_outer=None,
            span=span, replaceable=replaceable, constrainedby=constraint)
        return ast.ModArg((comp.name,), mod, each, final, span, redeclare=comp)

    # B.2.6 equations --------------------------------------------------------

    def equation_section(self, c):
        """equation_section: INITIAL? "equation" (equation ";")*"""
        if c and isinstance(c[0], Token):
            return _Section("initial", tuple(c[1:]))
        return _Section("equation", tuple(c))

    def simple_equation(self, c):
        """simple_equation: simple_expression "=" expression comment?
        (the comment is accepted and ignored, as for every equation)"""
        return ast.SimpleEquation(c[0], c[1], self._sp(c[0], c[1]))

    def tuple_equation(self, c):
        """tuple_equation: LPAR output_item? (COMMA output_item?)+ RPAR "=" expression comment?
        (MLS 8.3.1: the right side is a call of a function with several outputs)"""
        k = next(i for i, x in enumerate(c) if isinstance(x, Token) and x.type == "RPAR")
        targets: list = []
        slot_open = True  # a comma (or the '(') was seen since the last item
        for x in c[1:k]:
            if isinstance(x, _Output):
                targets.append(x.expr)
                slot_open = False
            else:
                if slot_open:
                    targets.append(None)
                slot_open = True
        if slot_open:
            targets.append(None)
        call = c[k + 1]
        if not isinstance(call, ast.Call):
            raise MdlcError("the right side of an equation `(a, b) = ...` must be a call of a "
                            "function with several outputs", call.span)
        return ast.TupleEquation(tuple(targets), call, self._sp(c[0], call))

    def output_item(self, c):
        """output_item: expression"""
        return _Output(c[0], c[0].span)

    def call_equation(self, c):
        """call_equation: component_reference function_call_args comment?"""
        func: ast.NameRef = c[0]
        args: _Args = c[1]
        span = self._sp(func, args)
        return ast.CallEquation(ast.Call(func, args.args, args.named, span), span)

    def connect_clause(self, c):
        """connect_clause: CONNECT "(" component_reference "," component_reference RPAR comment?"""
        return ast.ConnectEquation(c[1], c[2], self._sp(c[0], c[3]))

    def for_equation(self, c):
        """for_equation: FOR for_indices "loop" equation_list "end" FOR comment?"""
        return ast.ForEquation(c[1], c[2], self._sp(c[0], c[3]))

    def if_equation(self, c):
        """if_equation: IF expression "then" equation_list elseif_equation* else_equation?
                        "end" IF comment?"""
        branches, else_body, end_tok = _if_parts(c)
        return ast.IfEquation(branches, else_body, self._sp(c[0], end_tok))

    def elseif_equation(self, c):
        """elseif_equation: "elseif" expression "then" equation_list"""
        return _Pair(c[0], c[1])

    def else_equation(self, c):
        """else_equation: "else" equation_list"""
        return _Else(c[0])

    def when_equation(self, c):
        """when_equation: WHEN expression "then" equation_list elsewhen_equation*
                          "end" WHEN comment?"""
        branches, _, end_tok = _if_parts(c)
        return ast.WhenEquation(branches, self._sp(c[0], end_tok))

    def elsewhen_equation(self, c):
        """elsewhen_equation: "elsewhen" expression "then" equation_list"""
        return _Pair(c[0], c[1])

    def equation_list(self, c):
        """equation_list: (equation ";")*"""
        return tuple(c)

    def for_indices(self, c):
        """for_indices: for_index ("," for_index)*"""
        return tuple(c)

    def for_index(self, c):
        """for_index: IDENT ("in" expression)?"""
        return ast.ForIndex(c[0].value, c[1] if len(c) == 2 else None, self._sp(c[0], c[-1]))

    # B.2.6 statements -------------------------------------------------------

    def algorithm_section(self, c):
        """algorithm_section: INITIAL? ALGORITHM (statement ";")*"""
        initial = c[0].type == "INITIAL"
        keyword = c[1] if initial else c[0]
        statements = tuple(c[2:] if initial else c[1:])
        last = statements[-1] if statements else keyword
        alg = ast.Algorithm(statements, self._sp(c[0], last))
        return _Section("initial algorithm" if initial else "algorithm", (alg,))

    def assign_statement(self, c):
        """assign_statement: component_reference ASSIGN expression comment?"""
        return ast.AssignStatement(c[0], c[2], self._sp(c[0], c[2]))

    def tuple_assign_statement(self, c):
        """tuple_assign_statement: LPAR output_slot ("," output_slot)* RPAR ASSIGN
                                   component_reference function_call_args comment?"""
        k = next(i for i, x in enumerate(c) if isinstance(x, Token) and x.type == "RPAR")
        targets = tuple(x.ref for x in c[1:k])
        func, args = c[k + 2], c[k + 3]
        call = ast.Call(func, args.args, args.named, self._sp(func, args))
        return ast.TupleAssignStatement(targets, call, self._sp(c[0], args))

    def output_slot(self, c):
        """output_slot: component_reference?  (an empty slot skips that output)"""
        return _Slot(c[0] if c else None)

    def call_statement(self, c):
        """call_statement: component_reference function_call_args comment?"""
        func: ast.NameRef = c[0]
        args: _Args = c[1]
        span = self._sp(func, args)
        return ast.CallStatement(ast.Call(func, args.args, args.named, span), span)

    def break_statement(self, c):
        """break_statement: BREAK comment?"""
        return ast.BreakStatement(self._tok(c[0]))

    def return_statement(self, c):
        """return_statement: RETURN comment?"""
        return ast.ReturnStatement(self._tok(c[0]))

    def if_statement(self, c):
        """if_statement: IF expression "then" statement_list elseif_statement*
                         else_statement? "end" IF comment?"""
        branches, else_body, end_tok = _if_parts(c)
        return ast.IfStatement(branches, else_body, self._sp(c[0], end_tok))

    def elseif_statement(self, c):
        """elseif_statement: "elseif" expression "then" statement_list"""
        return _Pair(c[0], c[1])

    def else_statement(self, c):
        """else_statement: "else" statement_list"""
        return _Else(c[0])

    def for_statement(self, c):
        """for_statement: FOR for_indices "loop" statement_list "end" FOR comment?"""
        return ast.ForStatement(c[1], c[2], self._sp(c[0], c[3]))

    def while_statement(self, c):
        """while_statement: WHILE expression "loop" statement_list "end" WHILE comment?"""
        return ast.WhileStatement(c[1], c[2], self._sp(c[0], c[3]))

    def when_statement(self, c):
        """when_statement: WHEN expression "then" statement_list elsewhen_statement*
                           "end" WHEN comment?"""
        branches, _, end_tok = _if_parts(c)
        return ast.WhenStatement(branches, self._sp(c[0], end_tok))

    def elsewhen_statement(self, c):
        """elsewhen_statement: "elsewhen" expression "then" statement_list"""
        return _Pair(c[0], c[1])

    def statement_list(self, c):
        """statement_list: (statement ";")*"""
        return tuple(c)

    def branches_section(self, c):
        """branches_section: "branches" (branch ";")*"""
        return _Section("branches", tuple(c))

    def branch(self, c):
        """branch: component_reference "," component_reference ":" terminal ARROW terminal comment?
        (the comment is accepted and ignored)"""
        across, through, frm, _arrow, to = c[:5]
        return ast.Branch(across, through, None if isinstance(frm, Token) else frm,
                          None if isinstance(to, Token) else to, self._sp(across, to))

    def reference_terminal(self, c):
        """terminal: REFERENCE  (kept as the token; branch() makes it None)"""
        return c[0]

    # B.2.7 expressions ------------------------------------------------------

    def if_expression(self, c):
        """if_expression: IF expression "then" expression elseif_expression* "else" expression"""
        branches = [(c[1], c[2])] + [(p.cond, p.then) for p in c[3:-1]]
        return ast.IfExpr(tuple(branches), c[-1], self._sp(c[0], c[-1]))

    def elseif_expression(self, c):
        """elseif_expression: "elseif" expression "then" expression"""
        return _Pair(c[0], c[1])

    def range_expression(self, c):
        """simple_expression: logical_expression ":" logical_expression [":" logical_expression]"""
        if len(c) == 2:
            return ast.Range(c[0], None, c[1], self._sp(c[0], c[1]))
        return ast.Range(c[0], c[1], c[2], self._sp(c[0], c[2]))

    def operation(self, c):
        """operation: prefix* operand (binary_operator prefix* operand)*

        Rebuilds B.2.7's chain from the flat list of operands and operator tokens:
            logical_expression : logical_term { or logical_term }
            logical_term       : logical_factor { and logical_factor }
            logical_factor     : [ not ] relation
            relation           : arithmetic_expression [ rel_op arithmetic_expression ]
            arithmetic_expression : [ add_op ] term { add_op term }
            term               : factor { mul_op factor }
            factor             : primary [ ("^" | ".^") primary ]
        so `-a*b` is -(a*b), `not a and b` is (not a) and b, `a - b - c` is
        (a - b) - c; `a < b < c`, `a^b^c`, `a * -b` and `not not a` are errors.
        """
        if len(c) == 1:
            return c[0]
        return _Climber(self, c).run()

    def number(self, c):
        """primary: UNSIGNED_NUMBER"""
        tok = c[0]
        text = tok.value
        if "." in text or "e" in text or "E" in text:
            return ast.Number(float(text), False, self._tok(tok))
        return ast.Number(int(text), True, self._tok(tok))

    def string(self, c):
        """primary: STRING"""
        return ast.StringLit(_decode_string(c[0], self.path), self._tok(c[0]))

    def false(self, c):
        """primary: FALSE"""
        return ast.BoolLit(False, self._tok(c[0]))

    def true(self, c):
        """primary: TRUE"""
        return ast.BoolLit(True, self._tok(c[0]))

    def matrix(self, c):
        """primary: LSQB expression_list (";" expression_list)* RSQB"""
        return ast.MatrixLit(tuple(c[1:-1]), self._sp(c[0], c[-1]))

    def array(self, c):
        """primary: LBRACE expression_list? RBRACE"""
        return ast.ArrayLit(c[1] if len(c) == 3 else (), self._sp(c[0], c[-1]))

    def array_comprehension(self, c):
        """primary: LBRACE expression "for" for_indices RBRACE"""
        return ast.ArrayComp(c[1], c[2], self._sp(c[0], c[-1]))

    def end_marker(self, c):
        """primary: END_SUB  (`end` inside a subscript)"""
        return ast.EndMarker(self._tok(c[0]))

    def function_call(self, c):
        """function_call: (component_reference | DER | INITIAL_FN) function_call_args"""
        func, args = c
        if isinstance(func, Token):
            func = ast.NameRef((ast.NamePart(func.value),), self._tok(func))
        return ast.Call(func, args.args, args.named, self._sp(func, args))

    def type_specifier(self, c):
        """type_specifier: name"""
        name: _Name = c[0]
        return ast.NameRef(tuple(ast.NamePart(n) for n in name.parts), name.span,
                           name.is_global)

    def name(self, c):
        """name: DOT? IDENT ("." IDENT)*"""
        if c[0].type == "DOT":
            return _Name(tuple(t.value for t in c[1:]), self._sp(c[0], c[-1]), True)
        return _Name(tuple(t.value for t in c), self._sp(c[0], c[-1]))

    def component_reference(self, c):
        """component_reference: DOT? IDENT array_subscripts? ("." IDENT array_subscripts?)*"""
        if c[0].type == "DOT":
            ref = self.component_reference(c[1:])
            return ast.NameRef(ref.parts, self._sp(c[0], c[-1]), is_global=True)
        if len(c) == 1:
            tok = c[0]
            return ast.NameRef((ast.NamePart(tok.value),), self._tok(tok))
        parts = []
        i, n = 0, len(c)
        while i < n:
            ident = c[i].value
            if i + 1 < n and isinstance(c[i + 1], _Subs):
                parts.append(ast.NamePart(ident, c[i + 1].items))
                i += 2
            else:
                parts.append(ast.NamePart(ident))
                i += 1
        return ast.NameRef(tuple(parts), self._sp(c[0], c[-1]))

    def function_call_args(self, c):
        """function_call_args: "(" function_arguments? RPAR"""
        rpar = c[-1]
        span = self._tok(rpar)
        if len(c) == 1:
            return _Args((), (), span)
        return c[0]._replace(span=span)

    def function_arguments(self, c):
        """function_arguments: function_argument ("," function_argument)*
        function_argument: expression | named_argument  (inline)"""
        args = []
        named = []
        seen = set()
        for x in c:
            if isinstance(x, _Named):
                if x.name in seen:
                    raise MdlcError(f"argument '{x.name}' is given twice", x.span)
                seen.add(x.name)
                named.append((x.name, x.value))
            elif named:
                raise MdlcError("a positional argument cannot follow a named argument",
                                x.span)
            else:
                args.append(x)
        return _Args(tuple(args), tuple(named), None)

    def reduction_arguments(self, c):
        """function_arguments: expression "for" for_indices
        (`sum(e for i in r)` is kept as the single argument `{e for i in r}`)"""
        return _Args((ast.ArrayComp(c[0], c[1], self._sp(c[0], c[1][-1])),), (), None)

    def named_argument(self, c):
        """named_argument: IDENT "=" (expression | function_partial)"""
        return _Named(c[0].value, c[1], self._sp(c[0], c[1]))

    def function_partial(self, c):
        """function_partial: FUNCTION type_specifier "(" (named_argument ("," named_argument)*)?
                             RPAR"""
        named = tuple((x.name, x.value) for x in c[2:-1])
        return ast.FunctionPartial(c[1], named, self._sp(c[0], c[-1]))

    def expression_list(self, c):
        """expression_list: expression ("," expression)*"""
        return tuple(c)

    def array_subscripts(self, c):
        """array_subscripts: "[" subscript ("," subscript)* RSQB
        subscript: COLON | expression  (inline; a COLON token becomes ast.Colon)"""
        items = tuple(ast.Colon(self._tok(x)) if isinstance(x, Token) else x for x in c[:-1])
        return _Subs(items, self._tok(c[-1]))

    def comment(self, c):
        """comment: string_comment annotation_clause? | annotation_clause"""
        first = c[0]
        if isinstance(first, _Desc):
            return _Comment(first.text, c[1] if len(c) == 2 else None, c[-1].span)
        return _Comment("", first, first.span)

    def string_comment(self, c):
        """string_comment: STRING ("+" STRING)*"""
        if len(c) == 1:
            text = _decode_string(c[0], self.path)
        else:
            text = "".join(_decode_string(t, self.path) for t in c)
        return _Desc(text, self._sp(c[0], c[-1]))

    def annotation_clause(self, c):
        """annotation_clause: ANNOTATION class_modification"""
        return ast.Annotation(c[1], self._sp(c[0], c[1]))


_NO_TYPE_PREFIX = _TypePrefix(False, False, None, None, ())


def _components(g: _ComponentGroup, protected: bool):
    tp, ep = g.type_prefix, g.prefix
    for d in g.decls:
        yield ast.Component(
            name=d.name, type_name=g.type_name, variability=tp.variability,
            causality=tp.causality, flow=tp.flow, stream=tp.stream,
            dims=g.type_dims + d.dims, modification=d.modification,
            condition=d.condition, description=d.description, annotation=d.annotation,
            protected=protected, final=ep.final, inner_outer=ep.inner_outer, span=d.span,
            replaceable=ep.replaceable, constrainedby=g.constraint)


class _Climber:
    """Precedence climbing over `operation`'s children (see `_ToAst.operation`).

    `items` alternates prefix-operator tokens, operands (ast nodes) and binary
    operator tokens. `expr(level)` parses operators binding at least as tightly
    as `level`; a prefix is only allowed where its production may start:
    `not` where a logical_factor may, a sign where an arithmetic_expression may.
    """

    __slots__ = ("t", "items", "i")

    def __init__(self, t: _ToAst, items: list):
        self.t = t
        self.items = items
        self.i = 0

    def run(self) -> ast.Expr:
        return self.expr(_OR)

    def error(self, tok: Token, message: str) -> MdlcError:
        return MdlcError(message, self.t._tok(tok))

    def operand(self, level: int) -> ast.Expr:
        x = self.items[self.i]
        self.i += 1
        if not isinstance(x, Token):
            return x
        if x.value == "not":
            if level > _NOT:
                raise self.error(x, "unexpected 'not'; 'not' may only start a logical operand "
                                    "(at the start or after 'and' / 'or'): add parentheses, "
                                    "as in 'a == (not b)'")
            operand = self.expr(_REL)
            return ast.Unary("not", operand, self.t._sp(x, operand))
        if level > _ADD:
            prev = self.items[self.i - 2] if self.i >= 2 else None
            after = f" after '{prev.value}'" if isinstance(prev, Token) else ""
            raise self.error(x, f"unexpected '{x.value}'{after}; a sign may only start an "
                                f"arithmetic expression: put the signed operand in parentheses"
                                f", as in 'a {prev.value if isinstance(prev, Token) else '*'} ({x.value}b)'")
        operand = self.expr(_MUL)
        return ast.Unary(x.value, operand, self.t._sp(x, operand))

    def expr(self, level: int) -> ast.Expr:
        items = self.items
        n = len(items)
        left = self.operand(level)
        while self.i < n:
            op = items[self.i]
            op_level = _BINARY_LEVEL[op.value]
            if op_level < level:
                break
            self.i += 1
            if op_level == _POW:
                right = items[self.i]
                if isinstance(right, Token):
                    raise self.error(right, f"unexpected '{right.value}' after '{op.value}'; "
                                            f"the exponent must be a primary: add parentheses")
                self.i += 1
            elif op_level == _REL:
                right = self.expr(_ADD)
            else:
                right = self.expr(op_level + 1)
            left = ast.Binary(op.value, left, right, self.t._sp(left, right))
            if op_level in (_REL, _POW) and self.i < n:
                nxt = items[self.i]
                if _BINARY_LEVEL[nxt.value] == op_level:
                    if op_level == _REL:
                        raise self.error(nxt, f"unexpected '{nxt.value}'; relational operators "
                                              f"do not associate: add parentheses")
                    raise self.error(nxt, f"unexpected '{nxt.value}'; '^' does not associate: "
                                          f"write a^(b^c) or (a^b)^c")
        return left
