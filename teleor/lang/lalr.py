"""A fast LALR driver over lark's own tables: lexes, parses and builds AST nodes in one pass.

lark's LALR parser builds a parse tree (one ``Tree`` per node, through a chain of callback
wrappers) and the builders then walk it; its contextual lexer goes through a generator, a
line counter object and a callback per token.  This driver runs the same machine with the
same tables -- lark's parse table, the per-state terminal sets and keyword maps of lark's
contextual lexer, the child filtering and ``?rule`` inlining of lark's tree builder -- but
calls the builders directly at each reduction, with the first and last token of the
reduced span (what the builders' positions need).  It accepts exactly the items lark
accepts and hands the builders exactly the children lark's tree would give them.

It only handles the good path.  When an item has a syntax error, is nested too deeply, or a
builder rejects it, the driver raises :class:`Fallback` and the caller parses the item again
with lark and the tree walker, so every diagnostic (its message, position, and which of
several errors is reported) stays as lark and the tree walker produce it.
``tests/lang/test_fast_parse.py`` checks that the two paths build the same nodes.
"""

from __future__ import annotations

import importlib
import re
from typing import Any, Callable, Sequence

from lark import Lark, Token
from lark.parsers.lalr_analysis import Shift

Handler = Callable[[Any, Any, list[Any]], Any]
"""A builder callback: ``(builder, meta, children) -> value``."""

_NODE, _EXPAND1, _SPLICE, _UNIT, _NODE1 = 0, 1, 2, 3, 4
"""A reduction builds a node; builds one unless it has one child (``?rule``); hands its
children to the parent (lark's ``__anon`` repetition rules); is ``?rule: x`` (a unit); or
builds a node of its one child, a kept symbol (``var: VAR``)."""

_UNSET: Any = object()
sre_parse: Any = importlib.import_module("re._parser")  # the regular-expression parser of `re`
_WS = re.compile(r"[ \t\f\r\n]+")
_BLANKS = frozenset(" \t\f\r\n")


def _no_builder(build: Any, meta: Any, kids: list[Any]) -> Any:
    raise AssertionError("a rule with no builder built a node")


class Fallback(Exception):
    """The item is not a plain good parse: the caller reparses it with lark."""


class Meta:
    """Positions of a reduced span, from its first and last tokens (what lark's
    ``propagate_positions`` would give, without its cost)."""

    __slots__ = ("empty", "line", "column", "end_line", "end_column")

    def __init__(self, first: Token | None, last: Token | None) -> None:
        self.empty = first is None or last is None
        if first is not None and last is not None:
            self.line = first.line
            self.column = first.column
            self.end_line = last.end_line
            self.end_column = last.end_column


# A reduction: (size, goto symbol, mode, its builder, children to keep as
# (index, splice?), the generated function that pops its children and builds its entry)
_Rule = tuple[int, str, int, Handler, "tuple[tuple[int, bool], ...]", "_Reducer | None"]
_Reducer = Callable[[list[Any], list[int], Any], tuple[Any, Any, Any, int]]
"""``(value stack, state stack, builder) -> the reduction's value-stack entry``."""
# A state's lexer: (alternation by first character, keyword maps by terminal, ignored
# terminals, terminals that may span lines, terminals as (name, regexp, first characters))
_Lex = tuple[dict[str, "_Char | None"], dict[str, dict[str, str]], frozenset[str],
             frozenset[str], list[tuple[str, str, "frozenset[int] | None"]]]


_ALL = frozenset(range(128))


def _first_chars(items: Sequence[tuple[Any, Any]]) -> tuple[frozenset[int] | None, bool]:
    """The ASCII codes a parsed regular expression can start with (``None``: any, or not
    worked out) and whether it can match the empty string.  Over-approximates: a
    terminal listed for a character it cannot start with only costs a failed try."""
    out: set[int] = set()
    for op, av in items:
        first, nullable = _first_item(str(op), av)
        if first is None:
            return None, False
        out |= first
        if not nullable:
            return frozenset(out), False
    return frozenset(out), True


def _first_item(op: str, av: Any) -> tuple[frozenset[int] | None, bool]:
    if op == "LITERAL":
        return frozenset([av]), False
    if op == "NOT_LITERAL":
        return _ALL - {av}, False
    if op == "ANY":
        return _ALL, False
    if op == "IN":
        chars: set[int] = set()
        negate = False
        for o, a in av:
            o = str(o)
            if o == "LITERAL":
                chars.add(a)
            elif o == "RANGE":
                chars.update(range(a[0], a[1] + 1))
            elif o == "NEGATE":
                negate = True
            else:  # a category such as \\s or \\w: not worked out
                return None, False
        return (_ALL - chars if negate else frozenset(chars)), False
    if op == "SUBPATTERN":
        _group, add_flags, del_flags, sub = av
        if add_flags or del_flags:
            return None, False
        return _first_chars(sub)
    if op == "BRANCH":
        union: set[int] = set()
        any_nullable = False
        for alt in av[1]:
            first, nullable = _first_chars(alt)
            if first is None:
                return None, False
            union |= first
            any_nullable = any_nullable or nullable
        return frozenset(union), any_nullable
    if op in ("MAX_REPEAT", "MIN_REPEAT", "POSSESSIVE_REPEAT"):
        lo, _hi, sub = av
        first, nullable = _first_chars(sub)
        return first, nullable or lo == 0
    if op in ("ASSERT", "ASSERT_NOT", "AT"):
        return frozenset(), True  # zero width: the next item decides
    return None, False


# How a state reads a token that starts with a given character: (the alternation of the
# terminals that can start with it, the terminals that are ignored or may span lines, the
# ignored ones, the ones that may span lines, the keyword map of each terminal that has
# keywords)
_Char = tuple["re.Pattern[str]", frozenset[str], frozenset[str], frozenset[str],
              "dict[str, dict[str, str]] | None"]


_UNIT_ACT = "?unit"
"""A ``?rule: x`` reduction in the driver's rows (the top state changes, nothing else)."""


def _compact(act: "int | _Rule") -> Any:
    """An action as the driver's rows hold it (see ``FastLALR.__init__``)."""
    if type(act) is int:
        return act
    _size, origin, mode, fn, _keep, red = act  # type: ignore[misc]
    if mode == _UNIT:
        return _UNIT_ACT
    if mode == _NODE1:
        return (origin, fn)
    return [origin, red]


def _reducer(size: int, mode: int, fn: Handler, keep: tuple[tuple[int, bool], ...],
             max_depth: int) -> _Reducer:
    """The reduction of one rule shape as straight-line code: pop ``size`` entries, make the
    children list (a splice child's list is spliced in), take the span from the first and
    last kept children that have one, the depth from the deepest, and build the entry as
    the rule's mode says (what a loop over ``keep`` would do, without the loop)."""
    lines = ["def reduce(vstack, sstack, build):"]
    names = []
    for i, _splice in keep:
        k = i - size  # the child's place from the top of the stack
        lines.append(f"    v{i}, f{i}, l{i}, d{i} = vstack[{k}]")
        names.append(i)
    if size:
        lines.append(f"    del vstack[-{size}:]")
        lines.append(f"    del sstack[-{size}:]")
    parts = [f"*v{i}" if splice else f"v{i}" for i, splice in keep]
    lines.append(f"    kids = [{', '.join(parts)}]")
    # first: the first kept child's first token that is not None; last: the last one's
    first = "None"
    for i in reversed(names):
        first = f"(f{i} if f{i} is not None else {first})"
    last = "None"
    for i in names:
        last = f"(l{i} if f{i} is not None else {last})"
    lines.append(f"    first = {first}")
    lines.append(f"    last = {last}")
    lines.append(f"    deep = d{names[0]}" if names else "    deep = 0")
    for i in names[1:]:
        lines.append(f"    if d{i} > deep:")
        lines.append(f"        deep = d{i}")
    build_node = ["    if deep >= max_depth:", "        raise Fallback",
                  "    return (fn(build, (first, last), kids), first, last, deep + 1)"]
    if mode == _NODE:
        lines += build_node
    elif mode == _SPLICE:
        lines.append("    return (kids, first, last, deep)")
    else:  # _EXPAND1: a node unless it has one child, which then stands for the rule
        lines.append("    if len(kids) == 1:")
        lines.append("        return (kids[0], first, last, deep)")
        lines += build_node
    namespace: dict[str, Any] = {"fn": fn, "max_depth": max_depth, "Fallback": Fallback}
    exec("\n".join(lines), namespace)  # noqa: S102 -- generated from the grammar's own rules
    red: _Reducer = namespace["reduce"]
    return red


class FastLALR:
    """One driver per lark parser; :meth:`parse` is not re-entrant (the caller locks)."""

    def __init__(self, lark: Lark, handler: Callable[[str], Handler], max_depth: int) -> None:
        frontend: Any = lark.parser
        table = frontend.parser.parser.parse_table
        self._lexer: Any = frontend.lexer
        self._start: dict[str, int] = dict(table.start_states)
        self._end: dict[str, int] = dict(table.end_states)
        self._max_depth = max_depth
        rules: dict[int, _Rule] = {}
        self._handlers: dict[str, Handler] = {}
        self._states: dict[int, dict[str, int | _Rule]] = {}
        for state, actions in table.states.items():
            row: dict[str, int | _Rule] = {}
            for sym, (action, arg) in actions.items():
                if action is Shift:
                    row[sym] = arg
                else:
                    info = rules.get(id(arg))
                    if info is None:
                        info = rules[id(arg)] = self._rule(arg, handler)
                    row[sym] = info
            self._states[state] = row
        # the rows the driver reads: an action as its own type says what it is (a shift:
        # the state; a `?rule: x` reduction: _UNIT_ACT; a one-child node: (goto, builder);
        # any other reduction: [goto, reducer])
        self._rows: list[dict[str, Any]] = [
            {sym: _compact(act) for sym, act in self._states.get(i, {}).items()}
            for i in range(max(self._states) + 1)]
        self._by_state: list[dict[str, _Char | None]] = [{} for _ in self._rows]
        self._lexers: dict[int, _Lex] = {}
        self._by_lexer: dict[int, _Lex] = {}
        # blanks are skipped without the state's lexer only if they are lark's ignored WS
        ws = [t for t in lark.terminals if t.name == "WS"]
        plain_ws = (len(ws) == 1 and "WS" in lark.lexer_conf.ignore
                    and str(sre_parse.parse(ws[0].pattern.to_regexp()))
                    == str(sre_parse.parse(_WS.pattern)))
        self._blanks = _BLANKS if plain_ws else frozenset()
        self._chains: dict[tuple[int, int, str], int] = {}

    def _rule(self, rule: Any, handler: Callable[[str], Handler]) -> _Rule:
        keep = []
        plain = True
        for i, sym in enumerate(rule.expansion):
            if sym.is_term and sym.filter_out:
                plain = False
                continue
            splice = not sym.is_term and sym.name.startswith("_")
            plain = plain and not splice
            keep.append((i, splice))
        origin = rule.origin.name
        name = rule.alias or origin
        fn: Handler = _no_builder
        if origin.startswith("_"):
            mode = _SPLICE
        elif rule.options.expand1 and not rule.alias:
            mode = _EXPAND1
            try:  # a `?rule` needs a builder only if it can have more than one child
                fn = self._builder(name, handler)
            except AttributeError:
                fn = _no_builder
        else:
            mode = _NODE
            fn = self._builder(name, handler)
        if mode == _EXPAND1 and len(rule.expansion) == 1 and plain:
            mode = _UNIT
        elif mode == _NODE and len(rule.expansion) == 1 and plain:
            mode = _NODE1
        size = len(rule.expansion)
        red = None if mode in (_UNIT, _NODE1) else _reducer(size, mode, fn, tuple(keep),
                                                            self._max_depth)
        return (size, origin, mode, fn, tuple(keep), red)

    def _builder(self, name: str, handler: Callable[[str], Handler]) -> Handler:
        fn = self._handlers.get(name)
        if fn is None:
            fn = self._handlers[name] = handler(name)
        return fn

    def _lex_info(self, state: int) -> _Lex:
        lexer = self._lexer.lexers[state]
        info = self._by_lexer.get(id(lexer))
        if info is None:
            scanner = lexer.scanner  # built on first use, as lark does
            keywords = {}
            for typ, cb in lexer.callback.items():
                keywords[typ] = {t.pattern.value: t.name for t in cb.scanner.terminals}
            terms = []
            for t in scanner.terminals:
                regexp = t.pattern.to_regexp()
                first, _nullable = _first_chars(list(sre_parse.parse(regexp)))
                terms.append((t.name, regexp, first))
            info = ({}, keywords, frozenset(lexer.ignore_types), frozenset(lexer.newline_types),
                    terms)
            self._by_lexer[id(lexer)] = info
        self._lexers[state] = info
        return info

    @staticmethod
    def _pattern(info: _Lex, ch: str) -> "re.Pattern[str] | None":
        """The alternation of the state's terminals that can start with ``ch``, in lark's
        order (the first that matches wins, as in lark's scanner)."""
        code = ord(ch)
        terms = info[4]
        if code < 128:
            terms = [t for t in terms if t[2] is None or code in t[2]]
        if not terms:
            return None
        return re.compile("|".join(f"(?P<{name}>{rx})" for name, rx, _f in terms))

    def _entry(self, state: int, ch: str) -> _Char | None:
        """How the state's lexer reads a token that starts with ``ch``."""
        info = self._lexers.get(state)
        if info is None:
            info = self._lex_info(state)
        cached: Any = info[0].get(ch, _UNSET)
        if cached is _UNSET:
            pattern = self._pattern(info, ch)
            if pattern is None:
                cached = None
            else:  # the keyword maps of the terminals in the pattern (none: no map)
                kws = {t: kw for t, kw in info[1].items() if t in pattern.groupindex}
                cached = (pattern, info[2] | info[3], info[2], info[3], kws or None)
            if ord(ch) < 128:
                info[0][ch] = cached
        if ord(ch) < 128:
            self._by_state[state][ch] = cached
        return cached  # type: ignore[no-any-return]

    def parse(self, text: str, start: str, build: Any) -> Any:
        """The value the builders give the item's start rule; :class:`Fallback` if the
        item is not a good parse."""
        rows = self._rows
        chains = self._chains
        by_state = self._by_state
        max_depth = self._max_depth
        end_state = self._end[start]
        str_new = str.__new__
        blanks = self._blanks
        ws_match = _WS.match
        sstack = [self._start[start]]
        vstack: list[tuple[Any, Any, Any, int]] = []
        pos = 0
        n = len(text)
        line = 1
        line_start = 0
        at_end = False
        tok: Any = None
        typ = ""
        while True:
            # ---- the next token, lexed in the state the parser is in (a contextual lexer)
            if pos < n:
                ch = text[pos]
                if ch in blanks:
                    # white space (WS, ignored in every state and the only terminal that
                    # starts with a blank): skipped without a token
                    if ch == " " and pos + 1 < n and text[pos + 1] not in blanks:
                        pos += 1  # a lone space, the common case
                    else:
                        end = ws_match(text, pos).end()  # type: ignore[union-attr]
                        nl = text.count("\n", pos, end)
                        if nl:
                            line += nl
                            line_start = text.rindex("\n", pos, end) + 1
                        pos = end
                        if pos >= n:
                            continue
                    ch = text[pos]
                st = sstack[-1]
                ent = by_state[st].get(ch, _UNSET)
                if ent is _UNSET:
                    ent = self._entry(st, ch)
                if ent is None:
                    raise Fallback
                mre, special, ignore, multi, keywords = ent
                m = mre.match(text, pos)
                if m is None:
                    raise Fallback
                value = m[0]
                typ = m.lastgroup
                start_pos = pos
                start_line = line
                col = pos - line_start + 1
                pos += len(value)
                if typ in special:  # ignored (a comment or marker) or may span lines
                    if typ in multi:
                        nl = value.count("\n")
                        if nl:
                            line += nl
                            line_start = start_pos + value.rindex("\n") + 1
                    if typ in ignore:
                        continue
                if keywords is not None:
                    kw = keywords.get(typ)
                    if kw is not None:
                        typ = kw.get(value, typ)
                # a lark Token, its slots set here (lark's constructor is a Python call)
                tok = str_new(Token, value)
                tok.type = typ
                tok.start_pos = start_pos
                tok.value = value
                tok.line = start_line
                tok.column = col
                tok.end_line = line
                tok.end_column = pos - line_start + 1
                tok.end_pos = pos
            else:
                typ = "$END"
                at_end = True
            # ---- feed it: reduce as the table says, then shift
            while True:
                act = rows[sstack[-1]].get(typ)
                if type(act) is int:
                    if at_end:
                        raise Fallback
                    sstack.append(act)
                    vstack.append((tok, tok, tok, 0))
                    break
                if act is _UNIT_ACT:
                    # `?rule: x` with one child: the child stands for the rule, and only the
                    # top state changes; a run of these (`expr: conj: neg: cmp: sum: ...`)
                    # depends only on the two top states and the lookahead: remembered
                    key = (sstack[-2], sstack[-1], typ)
                    top = chains.get(key)
                    if top is None:
                        top = self._chain(key)
                    sstack[-1] = top
                elif type(act) is tuple:
                    # a node of one child (`var: VAR`, a third of the reductions): in place
                    origin, fn = act
                    v, first, last, deep = vstack[-1]
                    if deep >= max_depth:
                        raise Fallback
                    vstack[-1] = (fn(build, (first, last), [v]), first, last, deep + 1)
                    sstack[-1] = rows[sstack[-2]][origin]
                elif act is None:
                    raise Fallback
                else:
                    origin, red = act
                    entry = red(vstack, sstack, build)
                    sstack.append(rows[sstack[-1]][origin])
                    vstack.append(entry)
                if at_end and sstack[-1] == end_state:
                    return vstack[-1][0]

    def _chain(self, key: tuple[int, int, str]) -> int:
        """The top state after the run of one-child ``?rule`` reductions that starts with
        states ``below, top`` and lookahead ``typ``."""
        below, top, typ = key
        while True:
            act = self._states[top].get(typ)
            if act is None or type(act) is int:
                break
            size, origin, mode, _name, keep, _red = act  # type: ignore[misc]
            if mode != _UNIT:
                break
            top = self._states[below][origin]  # type: ignore[assignment]
            if top in self._end.values():
                break
        self._chains[key] = top
        return top
