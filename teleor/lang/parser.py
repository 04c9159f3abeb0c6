"""Program text to AST, for both dialects, with errors in the user's words.

The layout pass cuts the text into items; each item is parsed by one LALR parser built from
``grammar.lark`` (loaded once, cached) and its tree is turned into AST nodes bottom-up,
without recursion, so deep input cannot exhaust the Python stack.  A syntax error in one
item does not stop the others from being parsed: every bad item gets its diagnostic.

The grammar's remaining LALR shift/reduce conflicts are all resolved by shifting, which is
the reading we want: an expression that ends a rule and a next rule that starts with ``-``
or ``wait`` (``x := 1 - 2`` is one expression), and ``wait T repeat N * 2`` (the product is
the repeat count).  ``tests/lang/test_grammar.py`` pins that list.
"""

from __future__ import annotations

import gc
import threading
from pathlib import Path
from typing import Any, Callable, Sequence

from lark import Lark, Token, Tree
from lark.exceptions import (LarkError, UnexpectedCharacters, UnexpectedEOF, UnexpectedInput,
                             UnexpectedToken)

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, DiagnosticError, Span
from teleor.lang import ast as A
from teleor.lang import lalr, layout, native
from teleor.lang.build_actions import ActionBuilders
from teleor.lang.build_decls import DeclBuilders
from teleor.lang.build_rules import RuleBuilders
from teleor.lang.build_terms import TermBuilders

GRAMMAR_PATH = Path(__file__).with_name("grammar.lark")
MAX_TREE_DEPTH = 400
"""Parse-tree depth beyond which an item is reported as ``too-deep`` (about 200 term levels)."""

MAX_ERRORS = 200
"""After this many errors in one file the rest of it is not parsed (and that is said)."""

_lock = threading.Lock()
_parser: Lark | None = None
_driver = native.load()  # lalr, or the same code compiled with mypyc (teleor/lang/native.py)
_fast: lalr.FastLALR | None = None


def _get_parser() -> Lark:
    global _parser
    if _parser is None:
        _parser = Lark.open(str(GRAMMAR_PATH), parser="lalr", cache=True,
                            maybe_placeholders=False, start=["start", "query_start"])
    return _parser


def _get_fast() -> lalr.FastLALR:
    global _fast
    if _fast is None:
        _fast = _driver.FastLALR(_get_parser(), _handler, MAX_TREE_DEPTH)
    return _fast


FAST_PATH = True
"""Parse good items with :mod:`teleor.lang.lalr` (off: every item goes through lark's tree)."""

PAUSE_GC = True
"""Pause Python's cyclic garbage collector while a file is parsed.  The parser allocates a
node per reduction and keeps most of them (the AST), which made the collector walk the
growing tree over and over: about a third of the parse time.  The AST is acyclic, so
reference counting frees everything the parser drops; the collector is switched back on
(if it was on) when the file is done."""


def _parse_item(parser: Lark, chunk: str, start: str, build: _Build) -> Any:
    """The item's AST; a bad item raises lark's error or the builders' DiagnosticError,
    exactly as lark's tree and the tree walker give them."""
    if FAST_PATH:
        try:
            return _get_fast().parse(chunk, start, build)
        except (_driver.Fallback, DiagnosticError):
            pass
    return _transform(parser.parse(chunk, start=start), build)


# Terminal names as a user would write them, for "expected ..." messages.
TERMINAL_TEXT: dict[str, str] = {
    "DEF": "def", "RESOURCE": "resource", "WHILE": "while", "ORWHILE": "or_while",
    "UNTIL": "until", "COMMITWHILE": "commit_while", "MIN": "min", "MINTIME": "min_time",
    "WAIT": "wait", "REPEAT": "repeat", "FOR": "for", "TO": "to", "NOT": "not", "ONCE": "once",
    "EXISTS": "exists", "FORALL": "forall", "IN": "in", "MOD": "mod", "DEFINE": "::=",
    "EQEQ": "==", "COMMIT": "::", "COLON": ":", "ASSIGN": ":=", "ADDTO": "+:=",
    "SUBFROM": "-:=", "NECK": "<=", "ARROW": "->",
    "LEADSTO": "~>", "AUXTO": "~+>", "IMPLIES": "=>", "QUERY": "?-", "NEQ2": "\\==", "NEQ": "\\=",
    "LE": "=<", "GE": ">=", "LT": "<", "GT": ">",
    "EQ": "=", "APPEND": "<>", "PLUSPLUS": "++", "PLUS": "+", "MINUS": "-", "STAR": "*",
    "SLASH": "/", "AMP": "&", "BARBAR": "||", "BAR": "|", "COMMA": ",", "SEMI": ";",
    "DOTDOT": "..", "FULLSTOP": ".", "LPAR": "(", "RPAR": ")", "LBRACK": "[", "RBRACK": "]",
    "LBRACE": "{", "RBRACE": "}", "MODE_ANY": "??", "MODE_OUT": "?", "MODE_IN": "!", "HANDLE": "an agent address",
    "FUNCTOR": "a call", "NAME": "a name", "QATOM": "a quoted atom", "VAR": "a variable",
    "GLOBAL": "a $global", "FLOAT": "a number", "INT": "a number", "STRING": "a string",
    "PERCEPT": "percept", "DURATIVE": "durative", "DISCRETE": "discrete",
    "TEL_PERCEPT": "tel_percept", "TEL_ACTION": "tel_action", "TEL": "tel",
    "TEL_START": "tel_start", "TEL_ATOMIC": "tel_atomic", "TASK_START": "task_start",
    "TASK_ATOMIC": "task_atomic", "REL": "rel", "FUN": "fun", "ACT": "act", "DYN": "dyn",
    "MREL": "mrel", "MFUN": "mfun", "DEFAULT": "default", "OF": "of", "QUERY_AT": "query_at",
    "TO_THREAD": "to_thread", "FROM": "from", "FROM_THREAD": "from_thread", "CASE": "case",
    "WAIT_CASE": "wait_case", "RECEIVE": "receive", "TIMEOUT": "timeout", "TRY": "try",
    "EXCEPT": "except", "ATOMIC_ACTION": "atomic_action", "UNION": "union", "DIFF": "diff",
    "INTER": "inter", "REM": "rem", "LISTOF": "listof", "QEQ": "=?", "PATAPP": "<>?",
    "PATCAT": "++?", "ONEEQ": "=@", "SLT": "@<", "SLE": "@=<", "SGT": "@>", "SGE": "@>=",
    "NUMEQ": "=:=", "NUMNE": "=\\=", "POW": "**", "IDIV": "//", "SHL": "<<", "SHR": ">>",
    "BAND": "/\\", "BOR": "\\/", "BACKSLASH": "\\", "HASH": "#", "CURRY": ")(",
    "VFUNCTOR": "a call through a variable",
    "$END": "the end of the item",
}


class _Build(RuleBuilders, TermBuilders, DeclBuilders, ActionBuilders):
    """Tree-to-AST callbacks.  ``line0``/``col0`` place the item in the file.  The
    builders of each kind of item live beside this module: ``build_rules`` (clauses,
    procedures, TR rules), ``build_exprs`` (the paper's expressions), ``build_terms``
    (TeleoR 1.0's further terms and conditions), ``build_decls`` (declarations and types)
    and ``build_actions`` (the QuLog action language)."""

    # ---- top level
    def start(self, meta: Any, kids: list[Any]) -> Any:
        return kids[0]

    def query_start(self, meta: Any, kids: list[Any]) -> Any:
        return self.cond(kids[0])

    def tname(self, meta: Any, kids: list[Any]) -> str:
        return str(kids[0])

    def type_body(self, meta: Any, kids: list[Any]) -> Any:
        return kids[0]

    def int_lit(self, meta: Any, kids: list[Any]) -> int:
        value = self._int(str(kids[-1]), self.mspan(meta))
        return -value if len(kids) == 2 else value

    def range(self, meta: Any, kids: list[Any]) -> A.Range:
        lo, hi = [k for k in kids if isinstance(k, int)]
        span = self.mspan(meta)
        if lo > hi:
            raise self.fail(d.BAD_TYPE, span, f"empty range {lo}..{hi}: the low end is above the high end")
        return A.Range(lo, hi, span)

    def alt_sep(self, meta: Any, kids: list[Any]) -> Token:
        return kids[0]  # type: ignore[no-any-return]

    def type_alts(self, meta: Any, kids: list[Any]) -> A.Alternatives:
        return A.Alternatives(tuple(self.toks(kids)), self.mspan(meta))

    def typedef_paper(self, meta: Any, kids: list[Any]) -> A.TypeDef:
        return A.TypeDef(str(kids[0]), kids[2], span=self.mspan(meta))

    def resource_paper(self, meta: Any, kids: list[Any]) -> A.TypeDef:
        return A.TypeDef("resource", kids[1], span=self.mspan(meta))

    # ---- types
    def type_name(self, meta: Any, kids: list[Any]) -> A.TypeName:
        return A.TypeName(str(kids[0]), self.mspan(meta))

    def type_list_paper(self, meta: Any, kids: list[Any]) -> A.TypeApp:
        return A.TypeApp("list", (kids[1],), (), self.mspan(meta))

    def type_tuple(self, meta: Any, kids: list[Any]) -> A.TupleType:
        return A.TupleType((kids[1], *kids[3]), self.mspan(meta))

    def type_list(self, meta: Any, kids: list[Any]) -> list[Any]:
        return self.toks(kids)

    def mode(self, meta: Any, kids: list[Any]) -> Token:
        return kids[0]  # type: ignore[no-any-return]

    def globalop(self, meta: Any, kids: list[Any]) -> Token:
        return kids[0]  # type: ignore[no-any-return]

    def arg_types(self, meta: Any, kids: list[Any]) -> list[Any]:
        return self.toks(kids)

    def _sig(self, meta: Any, name: Token, params: list[Any] | None, rest: list[Any]) -> Any:
        result = None
        if rest and isinstance(rest[0], Token) and rest[0].type == "ARROW":
            result = rest[1]
        return (str(name), None if params is None else tuple(params), result, self.mspan(meta))

    def sig_paper(self, meta: Any, kids: list[Any]) -> Any:
        # NAME COLON LPAR [arg_types] RPAR [ARROW type]
        params = kids[3] if not isinstance(kids[3], Token) else []
        rest = kids[5:] if not isinstance(kids[3], Token) else kids[4:]
        return self._sig(meta, kids[0], params, rest)

    def sig_paper1(self, meta: Any, kids: list[Any]) -> Any:
        return self._sig(meta, kids[0], [kids[2]], kids[3:])

    def sig_call(self, meta: Any, kids: list[Any]) -> Any:
        params = kids[2] if not isinstance(kids[2], Token) else []
        rest = kids[4:] if not isinstance(kids[2], Token) else kids[3:]
        return self._sig(meta, kids[0], params, rest)

    def sig_bare(self, meta: Any, kids: list[Any]) -> Any:
        return (str(kids[0]), None, None, self.mspan(meta))

    def type_line_paren(self, meta: Any, kids: list[Any]) -> A.Decl:
        name, params, result, span = self.sig_paper(meta, kids)
        if result is not None:
            raise self.fail(d.BAD_TYPE, span, "a procedure type line has no result type; "
                            "declare a function with `fun`")
        return A.Decl(A.DeclKind.TEL, name, params, None, span=span)

    def type_line_bare(self, meta: Any, kids: list[Any]) -> A.Decl:
        return A.Decl(A.DeclKind.TEL, str(kids[0]), tuple(self.toks(kids[2:])), None, span=self.mspan(meta))

    def global_decl(self, meta: Any, kids: list[Any]) -> A.GlobalDecl:
        if str(kids[2]) != ":=":
            raise self.fail(d.SYNTAX, self.tspan(kids[2]),
                            f"a global is declared with `:=`, not `{kids[2]}`")
        typ = str(kids[0])
        if typ not in ("int", "nat", "num"):
            raise self.fail(d.BAD_TYPE, self.tspan(kids[0]),
                            f"a global must be a number (`int`, `nat` or `num`), not `{typ}`")
        return A.GlobalDecl(typ, str(kids[1]), self.term(kids[3]), self.mspan(meta))


_Meta = lalr.Meta


_HANDLERS: dict[str, Callable[[_Build, Any, list[Any]], Any]] = {}


def _handler(name: str) -> Callable[[_Build, Any, list[Any]], Any]:
    fn = _HANDLERS.get(name)
    if fn is None:
        fn = _HANDLERS[name] = getattr(_Build, name)
    return fn


def _transform(tree: Tree[Token], build: _Build) -> Any:
    """Bottom-up, without recursion: each subtree's handler gets its children's results."""
    done: dict[int, tuple[Any, int, Token | None, Token | None]] = {}
    pop = done.pop
    for sub in tree.iter_subtrees():
        kids = []
        deepest = 0
        first: Token | None = None
        last: Token | None = None
        for c in sub.children:
            if type(c) is Token:
                kids.append(c)
                if first is None:
                    first = c
                last = c
            else:
                value, dep, cf, cl = pop(id(c))
                kids.append(value)
                if dep > deepest:
                    deepest = dep
                if cf is not None:
                    if first is None:
                        first = cf
                    last = cl
        meta = _Meta(first, last)
        if deepest >= MAX_TREE_DEPTH:
            raise build.fail(d.TOO_DEEP, build.mspan(meta),
                             "expression nested too deeply for a TeleoR program "
                             f"(more than {MAX_TREE_DEPTH // 2} levels)")
        done[id(sub)] = (_handler(str(sub.data))(build, meta, kids), deepest + 1, first, last)
    return done[id(tree)][0]


# ---------------------------------------------------------------- error messages
# Known bad inputs, each with the message a user should see.  lark's match_examples finds
# the example whose parser state at the error matches the user's.
_EXAMPLES: dict[str, list[str]] = {
    "expected `~>` after the guard": [
        "p(X) { q(X) r(X) }", "p { q(X) }", "p { true }", "p { q(X) & r ~ go }",
        "p { a ~> b\n c }", "p { q(X) while r(X) }", "p { q(X) while r min 3 }",
        "p { q(X) until r(X) }", "p { q(X) or_while r(X) }", "p { q commit_while r }",
    ],
    "expected a condition after `&`": ["p { q & ~> a }", "p <= q &", "p <= q & & r", "p { a & }"],
    "expected the rule's actions after `~>`": ["p { q ~> }", "p { q ~> ~> a }", "p { q ~> & }"],
    "expected a condition after `<=`": ["p <= ", "p(X) <= <= q"],
    "expected `,` or `)` in the argument list": ["p(a b)", "p(a, b c)", "p <= q(a b)",
                                                 "p { q(a b) ~> r }"],
    "expected `,` or `]` in the list": ["p([a b])", "p <= q([a b])"],
    "expected a type": ["percept p: (, a)", "tel p(,)", "def t ::= ", "rel p(a, )"],
    "a declaration lists its names with their argument types, e.g. `percept on(block, loc)`":
        ["percept", "tel_percept", "durative", "tel_action", "rel", "percept 3"],
    "expected a condition after `not`": ["p <= not", "p { not ~> a }"],
    "expected `{` to open a procedure body or `<=`/`->`/`~>` to continue the rule":
        ["p(X) q(X)", "p(X) X", "p 3"],
    "expected a time after `for`": ["p { q ~> a for }", "p { q ~> a for ; b for 2 }"],
    "expected `repeat N` after `wait T`": ["p { q ~> a wait 3 }", "p { q ~> a wait 3 b }"],
    "expected an expression after the operator": ["p <= X = ", "p <= X < ", "p <= X is 1 + "],
    "a rule inside `{ }` is `Guard ~> Action`; this looks like a relation rule":
        ["p { q <= r }", "p { q -> r }"],
}

_example_labels: dict[str, str] | None = None


def _match_example(err: UnexpectedInput, parser: Lark) -> str | None:
    def parse(text: str) -> Any:
        return parser.parse(text, start="start")
    try:
        label = err.match_examples(parse, _EXAMPLES, use_accepts=True)
    except LarkError:
        return None
    except TypeError:
        # lark 1.3.1 formats a debug message with `%d` of a ParserState when an example
        # fails in the same state with other accepted tokens (an error raised from a
        # resumed, interactive parse): match without comparing the accepted tokens
        try:
            label = err.match_examples(parse, _EXAMPLES, use_accepts=False)
        except (LarkError, TypeError):
            return None
    return label if isinstance(label, str) else None


def _expected_text(expected: Sequence[str]) -> str:
    names = sorted({TERMINAL_TEXT.get(e, e.lower()) for e in expected})
    quoted = [f"`{n}`" if not n.startswith(("a ", "an ", "the ")) else n for n in names]
    if len(quoted) > 8:
        return ", ".join(quoted[:8]) + ", ..."
    return ", ".join(quoted)


def _token_text(tok: Token) -> str:
    if tok.type == "$END":
        return "the end of the item"
    text = str(tok)
    if len(text) > 30:
        text = text[:27] + "..."
    return f"`{text}`"


def _syntax_diagnostic(err: UnexpectedInput, item: layout.ItemText, build: _Build,
                       parser: Lark) -> Diagnostic:
    file = build.file
    if isinstance(err, UnexpectedCharacters):
        span = build.tspan(Token("X", "", line=err.line, column=err.column,
                                 end_line=err.line, end_column=err.column + 1))
        ch = err.char
        shown = repr(ch)[1:-1] if not ch.isprintable() else ch
        return Diagnostic.error(d.UNEXPECTED_CHAR, span,
                                f"unexpected character `{shown}`", file)
    assert isinstance(err, (UnexpectedToken, UnexpectedEOF))
    tok = err.token if isinstance(err, UnexpectedToken) else Token("$END", "")
    at_end = tok.type == "$END"
    if at_end and item.unclosed:
        opener, ospan = item.unclosed[-1]
        return Diagnostic.error(d.UNCLOSED_BRACKET, ospan,
                                f"unclosed `{opener}` opened at {ospan}", file)
    prev = _previous_token(parser, build, item, tok)
    if prev is not None and (at_end or prev.end_line != tok.line):
        # something is missing at the end of a line: point at what it should follow
        span = build.tspan(prev)
    elif at_end:
        span = _end_span(item, build)
    else:
        span = build.tspan(tok)
    label = _match_example(err, parser)
    expected = list(getattr(err, "expected", None) or getattr(err, "accepts", None) or [])
    code = d.SYNTAX
    if label is not None:
        if "`~>`" in label and label.startswith("expected `~>`"):
            code = d.MISSING_ARROW
        message = f"{label}; found {_token_text(tok)}"
    elif expected:
        found = "the item ends too soon" if at_end else f"unexpected {_token_text(tok)}"
        message = f"{found}; expected {_expected_text(expected)}"
    else:
        message = "the item ends too soon" if at_end else f"unexpected {_token_text(tok)}"
    return Diagnostic.error(code, span, message, file)


def _previous_token(parser: Lark, build: _Build, item: layout.ItemText,
                    tok: Token) -> Token | None:
    """The token before ``tok`` in the item (``None`` if it cannot be found)."""
    chunk = build.chunk
    end = len(chunk) if tok.type == "$END" else (tok.start_pos or 0)
    prev = None
    try:
        for t in parser.lex(chunk[:end]):
            prev = t
    except LarkError:
        return None
    return prev


def _end_span(item: layout.ItemText, build: _Build) -> Span:
    """The span of the item's last character: where "the end of the item" is."""
    return build.last_span


# ---------------------------------------------------------------- entry points
class ParseResult:
    """The program (items that parsed) and every diagnostic found on the way."""

    def __init__(self, program: A.Program, diagnostics: list[Diagnostic], source: str) -> None:
        self.program = program
        self.diagnostics = diagnostics
        self.source = source

    @property
    def ok(self) -> bool:
        return not any(x.is_error for x in self.diagnostics)


def parse_text(text: str, file: str = "<input>") -> ParseResult:
    """Parse program text.  Never raises for bad input: errors come back as diagnostics."""
    if text.startswith("\ufeff"):
        text = text[1:]
    if "\x00" in text:
        pos = text.index("\x00")
        line = text.count("\n", 0, pos)
        col = pos - (text.rfind("\n", 0, pos) + 1)
        diag = Diagnostic.error(d.BINARY_FILE, Span(line, col, line, col + 1),
                                "the file contains a NUL byte: this is not program text", file)
        return ParseResult(A.Program((), (), file), [diag], text)
    with _lock:
        paused = PAUSE_GC and gc.isenabled()
        if paused:
            gc.disable()
        try:
            return _parse_text(text, file)
        finally:
            if paused:
                gc.enable()


def _parse_text(text: str, file: str) -> ParseResult:
    lay = layout.split_items(text, file)
    diags = list(lay.diagnostics)
    items: list[A.Item] = []
    parser = _get_parser()
    for it in lay.items:
        if it.failed:
            continue
        if len(diags) >= MAX_ERRORS:
            diags.append(Diagnostic.error(
                d.TOO_MANY_ERRORS, Span(it.line, it.column, it.line, it.column + 1),
                f"too many errors ({len(diags)}); the rest of the file, from here on, "
                "was not parsed", file))
            break
        chunk = text[it.start:it.end]
        build = _Build(file, it.line, it.column)
        build.last_span = _last_char_span(text, it)
        build.chunk = chunk
        try:
            node = _parse_item(parser, chunk, "start", build)
        except UnexpectedInput as err:
            diags.append(_syntax_diagnostic(err, it, build, parser))
            continue
        except DiagnosticError as err:
            diags.extend(err.diagnostics)
            continue
        if isinstance(node, list):
            items.extend(node)
        else:
            items.append(node)
    merged, more = _merge_atomic_markers(items, file)
    diags.extend(more)
    diags.sort(key=lambda x: (x.span.line, x.span.column))
    return ParseResult(A.Program(tuple(merged), tuple(lay.comments), file), diags, text)


def _last_char_span(text: str, it: layout.ItemText) -> Span:
    if it.last is not None:
        return it.last
    return Span(it.line, it.column, it.line, it.column + 1)


def _merge_atomic_markers(items: list[A.Item], file: str) -> tuple[list[A.Item], list[Diagnostic]]:
    """The paper writes ``task_atomic p`` (or ``task_start p``) and, separately, the type
    line ``p: (...)``.  Both spellings mean one declaration: merge them into
    ``Decl('tel_atomic', p, types)`` (or ``tel_start``) where the marker stood.  Markers and
    type lines of one name pair up in the order they appear."""
    markers: dict[str, list[int]] = {}
    lines: dict[str, list[int]] = {}
    for i, it in enumerate(items):
        if isinstance(it, A.Decl):
            if it.kind in ("tel_atomic", "tel_start") and it.params is None:
                markers.setdefault(it.name, []).append(i)
            elif it.kind == "tel":
                lines.setdefault(it.name, []).append(i)
    if not markers:
        return items, []
    out: list[A.Item | None] = list(items)
    diags = []
    for name, marks in markers.items():
        tlines = lines.get(name, [])
        for k, j in enumerate(marks):
            marker = items[j]
            assert isinstance(marker, A.Decl)
            if k < len(tlines):
                tl = items[tlines[k]]
                assert isinstance(tl, A.Decl)
                out[j] = A.Decl(marker.kind, name, tl.params, None, span=tl.span)
                out[tlines[k]] = None
                continue
            word = "task_atomic" if marker.kind == "tel_atomic" else "task_start"
            diags.append(Diagnostic.error(
                d.BAD_TYPE, marker.span,
                f"`{word} {name}` has no type line `{name}: (...)` giving its argument types",
                file))
            out[j] = None
    return [x for x in out if x is not None], diags


def read_source(path: str) -> tuple[str | None, Diagnostic | None]:
    """Read a program file as UTF-8; unreadable or non-UTF-8 files give a diagnostic."""
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        reason = err.strerror or str(err)
        return None, Diagnostic.error(d.FILE_UNREADABLE, Span(0, 0, 0, 1),
                                      f"cannot read `{path}`: {reason}", path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        before = data[:err.start]
        line = before.count(b"\n")
        col = len(before) - (before.rfind(b"\n") + 1)
        return None, Diagnostic.error(
            d.NOT_UTF8, Span(line, col, line, col + 1),
            f"byte 0x{data[err.start]:02x} at offset {err.start} is not UTF-8; "
            "save the program as UTF-8 text", path)
    return text, None


def parse_file(path: str) -> ParseResult:
    text, diag = read_source(path)
    if text is None:
        assert diag is not None
        return ParseResult(A.Program((), (), path), [diag], "")
    return parse_text(text, path)


def parse_query(text: str, file: str = "<query>") -> A.Cond:
    """Parse a condition such as ``tower(L, table1) & L = [_, ..]``; raise
    :class:`DiagnosticError` if it is not one."""
    lay = layout.split_items(text, file)
    if lay.diagnostics:
        raise DiagnosticError(lay.diagnostics)
    item = layout.ItemText(0, len(text), 0, 0)
    if lay.items:
        item.unclosed = [u for it in lay.items for u in it.unclosed]
        item.last = lay.items[-1].last
    build = _Build(file, 0, 0)
    build.chunk = text
    build.last_span = _last_char_span(text, item)
    with _lock:
        parser = _get_parser()
        try:
            return _parse_item(parser, text, "query_start", build)  # type: ignore[no-any-return]
        except UnexpectedInput as err:
            raise DiagnosticError([_syntax_diagnostic(err, item, build, parser)]) from None


def parse(text: str, file: str = "<input>") -> A.Program:
    """Parse or raise :class:`DiagnosticError` with every error found."""
    result = parse_text(text, file)
    if not result.ok:
        raise DiagnosticError([x for x in result.diagnostics if x.is_error])
    return result.program
