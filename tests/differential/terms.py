"""Terms as both systems print them, read into teleor's terms and printed one way.

TeleoR 1.0's side of a log is printed by the authors' Python Pedro client (actions,
messages) and by Qu-Prolog's writer (beliefs, call stacks); teleor's by
:func:`teleor.logic.terms.term_text`; scripts are written by hand or by the generator.  The
harness reads every one of them with this one reader (Prolog data syntax: atoms, quoted
atoms, variables, numbers with exponents, strings, lists with ``|`` or ``..``, compounds
including ``f()``, the handle forms ``name@host`` and ``thread:name@host``, prefix ``-``
and ``!``, and the infix ``- + * / : @ =``) and prints them with ``term_text``, so that a
difference in the comparison is one of value, never of spelling.  Variables print as
``_``.
"""

from __future__ import annotations

import re

from teleor.logic.terms import NIL, Atom, Struct, Term, Var, make_list, term_text

_TOKEN = re.compile(r"""
  (?P<ws>\s+)
| (?P<num>\d+\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+|\d+)
| (?P<var>[A-Z_][A-Za-z0-9_]*)
| (?P<atom>[a-z][A-Za-z0-9_$]*)
| (?P<quoted>'(?:[^'\\]|\\.|'')*')
| (?P<string>"(?:[^"\\]|\\.)*")
| (?P<punct>\.\.|\(\)|[()\[\]{},|])
| (?P<op>[-+*/:@=!<>\\^~#&?]+)
""", re.X)

_INFIX = {"=": 700, ":": 200, "@": 150, "-": 500, "+": 500, "*": 400, "/": 400, "**": 200}
_PREFIX = {"-": 200, "!": 100, "?": 100, "+": 200}


class TermSyntaxError(ValueError):
    pass


class _Reader:
    def __init__(self, text: str) -> None:
        self.toks: list[tuple[str, str]] = []
        pos = 0
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if m is None:
                raise TermSyntaxError(f"cannot read {text[pos:pos + 20]!r}")
            pos = m.end()
            kind = m.lastgroup or ""
            if kind != "ws":
                self.toks.append((kind, m.group()))
        self.i = 0

    def peek(self) -> tuple[str, str]:
        return self.toks[self.i] if self.i < len(self.toks) else ("end", "")

    def take(self) -> tuple[str, str]:
        t = self.peek()
        self.i += 1
        return t

    def expect(self, text: str) -> None:
        kind, val = self.take()
        if val != text:
            raise TermSyntaxError(f"expected {text!r}, found {val!r}")

    def term(self, limit: int = 1200) -> Term:
        left = self.primary()
        while True:
            kind, val = self.peek()
            if kind != "op" or val not in _INFIX or _INFIX[val] > limit:
                return left
            prec = _INFIX[val]
            self.take()
            # xfy for ':' and '@' (right-nested), yfx for the arithmetic ones
            right = self.term(prec if val in (":", "@") else prec - 1)
            left = _infix(val, left, right)

    def args(self, close: str) -> list[Term]:
        out: list[Term] = []
        if self.peek()[1] == close:
            self.take()
            return out
        while True:
            out.append(self.term(999))
            kind, val = self.take()
            if val == close:
                return out
            if val != ",":
                raise TermSyntaxError(f"expected ',' or {close!r}, found {val!r}")

    def primary(self) -> Term:
        kind, val = self.take()
        if kind == "num":
            return float(val) if any(c in val for c in ".eE") else int(val)
        if kind == "var":
            return Var(val)
        if kind == "string":
            return bytes(val[1:-1], "utf-8").decode("unicode_escape")
        if kind in ("atom", "quoted") or (kind == "op" and self.peek()[1] == "("):
            name = val
            if kind == "quoted":
                name = val[1:-1].replace("''", "'").replace("\\'", "'").replace("\\\\", "\\")
            if self.peek() == ("punct", "()"):
                self.take()
                return Struct(name, ())
            if self.peek()[1] == "(":
                self.take()
                return Struct(name, tuple(self.args(")")))
            return Atom(name)
        if kind == "op" and val in _PREFIX:
            nxt = self.peek()
            if val == "-" and nxt[0] == "num":
                self.take()
                n = float(nxt[1]) if any(c in nxt[1] for c in ".eE") else int(nxt[1])
                return -n
            return Struct(val, (self.term(_PREFIX[val]),))
        if val == "()":
            return Struct("()", ())
        if val == "(":
            items = self.args(")")
            return items[0] if len(items) == 1 else Struct("()", tuple(items))
        if val == "[":
            if self.peek()[1] == "]":
                self.take()
                return NIL
            items = []
            tail: Term = NIL
            while True:
                items.append(self.term(999))
                k2, v2 = self.take()
                if v2 == "]":
                    break
                if v2 in ("|", ".."):
                    tail = self.term(999)
                    self.expect("]")
                    break
                if v2 != ",":
                    raise TermSyntaxError(f"expected ',' or ']' in a list, found {v2!r}")
            return make_list(items, tail)
        if val == "{":
            return Struct("{}", tuple(self.args("}")))
        raise TermSyntaxError(f"unexpected {val!r}")


def _infix(op: str, left: Term, right: Term) -> Term:
    # handles are atoms in teleor (`robo@localhost`, `t:robo@localhost`)
    if op in ("@", ":") and type(left) is Atom and type(right) is Atom:
        return Atom(f"{left.name}{op}{right.name}")
    return Struct(op, (left, right))


def read(text: str) -> Term:
    """The term ``text`` spells; TermSyntaxError if it is not one term."""
    r = _Reader(text)
    t = r.term()
    if r.peek()[0] != "end":
        raise TermSyntaxError(f"more after the term: {r.peek()[1]!r}")
    return t


def canon(text: str) -> str:
    """``text`` read and printed one way (unreadable text: its words, spaces dropped)."""
    try:
        return show(read(text))
    except (TermSyntaxError, RecursionError, UnicodeDecodeError):
        return "".join(text.split())


def show(t: Term) -> str:
    """A term printed the one way (variables as ``_``)."""
    return _VAR.sub("_", term_text(t))


_VAR = re.compile(r"\b_G\d+\b")
