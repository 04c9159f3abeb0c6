"""Terms in Prolog syntax, as the Pedro router and TeleoR 1.0 (Qu-Prolog) write them.

Pedro's wire carries Prolog terms as text, one per line: ``p2pmsg(To, From, Msg)``,
notifications, subscriptions ``subscribe(Head, Body, Rock)``.  This module reads and
writes that syntax for teleor's terms (:mod:`teleor.logic.terms`); nothing here knows
about sockets.

Reading (:func:`read`) follows the Pedro server's grammar (its operator table: ``;`` 1100,
``->`` 1050, ``,`` 1000, ``= is < =< > >=`` 700, ``+ - /\\ \\/`` 500, ``* / // mod << >>``
400, ``**`` 200, prefix ``-``, ``@`` 100, ``:`` 50), plus ``::`` at 1150 where a Pedro
subscription string is read (``Pattern :: Condition``).  It builds plain terms: operators
are compound terms (``a - b`` is ``-(a, b)``), nothing is evaluated.  Every fault is a
:class:`PrologSyntaxError` with a position; deep nesting is refused, never a
``RecursionError``.

:func:`from_wire` and :func:`to_wire` translate between Prolog's spelling of QuLog values
and teleor's: an agent handle ``bill @ lab`` or ``t1 : bill @ lab`` is teleor's handle atom
``bill@lab`` / ``t1:bill@lab``; ``f('$none_')`` (Qu-Prolog's zero-argument compound) is
``f()``; a tuple ``(a, b)`` is a ``,`` chain; a set ``{a, b}`` is ``{}((a, b))``.
:func:`write` prints a term in the form the Pedro server and Qu-Prolog read back.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from teleor.logic.terms import (CONS, NIL, TUPLE, Atom, Struct, Term, Var, deref, make_list)

MAX_DEPTH = 200
"""Brackets and operators nest at most this deep in a term read."""

NONE = "$none_"
"""Qu-Prolog's argument of a zero-argument compound: ``f()`` is written ``f('$none_')``."""


class PrologSyntaxError(ValueError):
    def __init__(self, message: str, pos: int) -> None:
        super().__init__(f"{message} (at character {pos + 1})")
        self.message = message
        self.pos = pos


# ---------------------------------------------------------------- the operator table
# name -> (precedence, type); Pedro's table (its server's parser), and `::` for the
# subscription strings of TeleoR 1.0's subscribe/2
INFIX: dict[str, tuple[int, str]] = {
    ";": (1100, "xfy"), "->": (1050, "xfy"), ",": (1000, "xfy"),
    "=": (700, "xfx"), "is": (700, "xfx"), "<": (700, "xfx"), "=<": (700, "xfx"),
    ">": (700, "xfx"), ">=": (700, "xfx"),
    "+": (500, "yfx"), "-": (500, "yfx"), "/\\": (500, "yfx"), "\\/": (500, "yfx"),
    "*": (400, "yfx"), "/": (400, "yfx"), "//": (400, "yfx"), "mod": (400, "yfx"),
    "<<": (400, "yfx"), ">>": (400, "yfx"),
    "**": (200, "xfx"), "@": (100, "xfx"), ":": (50, "xfx"),
}
SUBSCRIPTION_OP = ("::", (1150, "xfx"))
PREFIX: dict[str, tuple[int, str]] = {"-": (200, "fy")}

_GRAPHIC = "#$&*+-./:<=>?@^~\\`!"
_TOKEN = re.compile(r"""
    (?P<ws>\s+)
  | (?P<float>\d+\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)
  | (?P<int>\d+)
  | (?P<var>[_A-Z][A-Za-z0-9_]*)
  | (?P<name>[a-z][A-Za-z0-9_]*)
  | (?P<qatom>'(?:[^'\\\n]|\\.)*')
  | (?P<string>"(?:[^"\\\n]|\\.)*")
  | (?P<punct>[()\[\],|])
  | (?P<curly>\{\})
  | (?P<graphic>[#$&*+\-./:<=>?@^~\\`!]+|;)
""", re.VERBOSE)

_ESCAPES = {"n": "\n", "t": "\t", "\\": "\\", "'": "'", '"': '"', "r": "\r", "0": "\0",
            "a": "\a", "b": "\b", "f": "\f", "v": "\v", "`": "`"}


def _unescape(body: str, pos: int) -> str:
    out: list[str] = []
    i = 0
    while i < len(body):
        c = body[i]
        if c == "\\" and i + 1 < len(body):
            e = body[i + 1]
            if e in _ESCAPES:
                out.append(_ESCAPES[e])
                i += 2
                continue
            if e == "\n":          # a continued line
                i += 2
                continue
            raise PrologSyntaxError(f"unknown escape `\\{e}`", pos + i)
        out.append(c)
        i += 1
    return "".join(out)


@dataclass(frozen=True)
class _Tok:
    kind: str        # float int var name qatom string punct curly graphic end
    text: str
    pos: int
    space_before: bool
    value: object = None


def _tokens(text: str) -> list[_Tok]:
    out: list[_Tok] = []
    pos = 0
    space = False
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise PrologSyntaxError(f"unexpected character `{text[pos]}`", pos)
        kind = m.lastgroup or ""
        s = m.group()
        if kind == "ws":
            space = True
            pos = m.end()
            continue
        value: object = None
        if kind == "float":
            value = float(s)
        elif kind == "int":
            value = int(s)
        elif kind == "qatom":
            value = _unescape(s[1:-1], pos + 1)
        elif kind == "string":
            value = _unescape(s[1:-1], pos + 1)
        elif kind in ("name", "graphic", "curly"):
            value = s
        out.append(_Tok(kind, s, pos, space, value))
        space = False
        pos = m.end()
    out.append(_Tok("end", "", len(text), space))
    return out


class _Reader:
    def __init__(self, text: str, subscription: bool) -> None:
        self.toks = _tokens(text)
        self.i = 0
        self.vars: dict[str, Var] = {}
        self.infix = dict(INFIX)
        if subscription:
            self.infix[SUBSCRIPTION_OP[0]] = SUBSCRIPTION_OP[1]
        self.depth = 0

    @property
    def tok(self) -> _Tok:
        return self.toks[self.i]

    def advance(self) -> _Tok:
        t = self.toks[self.i]
        self.i += 1
        return t

    def fail(self, what: str) -> PrologSyntaxError:
        t = self.tok
        found = "the end of the text" if t.kind == "end" else f"`{t.text}`"
        return PrologSyntaxError(f"{what}; found {found}", t.pos)

    def expect(self, text: str) -> None:
        if self.tok.kind != "punct" or self.tok.text != text:
            raise self.fail(f"expected `{text}`")
        self.advance()

    def atom_name(self, t: _Tok) -> str | None:
        """The name of an atom token (None: not one)."""
        if t.kind in ("name", "graphic", "curly"):
            return t.text
        if t.kind == "qatom":
            return str(t.value)
        return None

    # -- terms
    def term(self, max_prec: int) -> Term:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise PrologSyntaxError(f"the term nests more than {MAX_DEPTH} deep", self.tok.pos)
        try:
            left, left_prec = self.primary(max_prec)
            return self.infix_tail(left, left_prec, max_prec)
        finally:
            self.depth -= 1

    def infix_tail(self, left: Term, left_prec: int, max_prec: int) -> Term:
        while True:
            t = self.tok
            name = t.text if t.kind in ("graphic", "name") or (
                t.kind == "punct" and t.text in (",", "|")) else None
            if name == "|" or name is None or name not in self.infix:
                return left
            prec, typ = self.infix[name]
            if prec > max_prec:
                return left
            la = prec - 1 if typ[0] == "x" else prec
            ra = prec - 1 if typ[2] == "x" else prec
            if left_prec > la:
                return left
            self.advance()
            right = self.term(ra)
            left = Struct(name, (left, right))
            left_prec = prec

    def primary(self, max_prec: int) -> tuple[Term, int]:
        t = self.tok
        if t.kind == "end":
            raise self.fail("expected a term")
        if t.kind in ("int", "float"):
            self.advance()
            return t.value, 0  # type: ignore[return-value]
        if t.kind == "string":
            self.advance()
            return str(t.value), 0
        if t.kind == "var":
            self.advance()
            if t.text == "_":
                return Var("_"), 0
            v = self.vars.get(t.text)
            if v is None:
                v = self.vars[t.text] = Var(t.text)
            return v, 0
        if t.kind == "punct":
            if t.text == "(":
                self.advance()
                inner = self.term(1200)
                self.expect(")")
                return inner, 0
            if t.text == "[":
                self.advance()
                return self.list_rest(), 0
            raise self.fail("expected a term")
        name = self.atom_name(t)
        assert name is not None
        self.advance()
        nxt = self.tok
        if nxt.kind == "punct" and nxt.text == "(" and not nxt.space_before:
            self.advance()
            args = self.args()
            if not args:
                return Struct(name, ()), 0
            if name == CONS and len(args) == 2:
                return Struct(CONS, (args[0], args[1])), 0
            return Struct(name, tuple(args)), 0
        if t.kind != "qatom" and name in PREFIX and self.starts_term(nxt):
            prec, typ = PREFIX[name]
            if name == "-" and nxt.kind in ("int", "float") and not nxt.space_before:
                self.advance()
                return -nxt.value, 0  # type: ignore[operator]
            if prec <= max_prec:
                arg = self.term(prec if typ == "fy" else prec - 1)
                if name == "-" and type(arg) in (int, float):
                    return -arg, 0  # type: ignore[operator]
                return Struct(name, (arg,)), prec
        if t.kind != "qatom" and (name in self.infix or name in PREFIX):
            return Atom(name), max(self.infix.get(name, (0, ""))[0], PREFIX.get(name, (0, ""))[0])
        return Atom(name), 0

    def starts_term(self, t: _Tok) -> bool:
        if t.kind in ("int", "float", "string", "var", "name", "qatom", "curly"):
            return t.text not in self.infix or t.kind == "qatom"
        if t.kind == "punct":
            return t.text in ("(", "[")
        if t.kind == "graphic":
            return t.text not in self.infix
        return False

    def args(self) -> list[Term]:
        if self.tok.kind == "punct" and self.tok.text == ")":
            self.advance()
            return []
        out = [self.term(999)]
        while self.tok.kind == "punct" and self.tok.text == ",":
            self.advance()
            out.append(self.term(999))
        self.expect(")")
        return out

    def list_rest(self) -> Term:
        if self.tok.kind == "punct" and self.tok.text == "]":
            self.advance()
            return NIL
        items = [self.term(999)]
        tail: Term = NIL
        while True:
            t = self.tok
            if t.kind == "punct" and t.text == ",":
                self.advance()
                items.append(self.term(999))
                continue
            if t.kind == "punct" and t.text == "|":
                self.advance()
                tail = self.term(999)
            self.expect("]")
            return make_list(items, tail)


def read(text: str, subscription: bool = False) -> Term:
    """One term in Prolog syntax (a final full stop is allowed); PrologSyntaxError if the
    text is not one term.  With ``subscription``, ``::`` is an operator (1150, xfx)."""
    r = _Reader(text, subscription)
    t = r.term(1200)
    if r.tok.kind == "graphic" and r.tok.text == "." and r.toks[r.i + 1].kind == "end":
        r.advance()
    if r.tok.kind != "end":
        raise r.fail("expected the end of the term")
    return t


# ---------------------------------------------------------------- QuLog values and Prolog's
_NAME = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
_HANDLE = re.compile(r"(?:([a-z][A-Za-z0-9_]*):)?([a-z][A-Za-z0-9_]*)@([A-Za-z0-9_]+(?:\.[A-Za-z0-9_]+)*)\Z")


def handle_parts(name: str) -> tuple[str | None, str, str] | None:
    """``t1:bill@lab`` -> ("t1", "bill", "lab"); ``bill@lab`` -> (None, "bill", "lab");
    None if the atom is not a handle."""
    m = _HANDLE.match(name)
    return None if m is None else (m.group(1), m.group(2), m.group(3))


def _handle_of(t: Term) -> Atom | None:
    """Prolog's ``Name @ Host`` / ``Thread : Name @ Host`` as teleor's handle atom."""
    if type(t) is not Struct or t.name != "@" or len(t.args) != 2:
        return None
    who, host = deref(t.args[0]), deref(t.args[1])
    if type(host) is not Atom:
        return None
    thread = None
    if type(who) is Struct and who.name == ":" and len(who.args) == 2:
        th, who = deref(who.args[0]), deref(who.args[1])
        if type(th) is not Atom:
            return None
        thread = th.name
    if type(who) is not Atom:
        return None
    text = f"{thread + ':' if thread is not None else ''}{who.name}@{host.name}"
    return Atom(text) if _HANDLE.match(text) else None


def from_wire(t: Term) -> Term:
    """A term as Pedro carries it, in teleor's terms (see the module's text); iterative."""
    out: dict[int, Term] = {}
    stack: list[tuple[Term, bool]] = [(t, False)]
    root = deref(t)
    while stack:
        node, ready = stack.pop()
        node = deref(node)
        if type(node) is not Struct:
            continue
        if id(node) in out and not ready:
            continue
        if not ready:
            stack.append((node, True))
            stack.extend((a, False) for a in node.args)
            continue
        args = tuple(out.get(id(deref(a)), deref(a)) for a in node.args)
        h = _handle_of(Struct(node.name, args))
        if h is not None:
            out[id(node)] = h
        elif len(args) == 1 and type(args[0]) is Atom and args[0].name == NONE \
                and node.name != CONS:
            out[id(node)] = Struct(node.name, ())
        elif node.name == "," and len(args) == 2:
            rest = args[1]
            tail = rest.args if type(rest) is Struct and rest.name == TUPLE else (rest,)
            out[id(node)] = Struct(TUPLE, (args[0], *tail))
        elif node.name == "{}" and len(args) == 1:
            inner = args[0]
            out[id(node)] = Struct("{}", inner.args if type(inner) is Struct and
                                   inner.name == TUPLE else (inner,))
        else:
            out[id(node)] = Struct(node.name, args)
    return out.get(id(root), root)


class NotWritable(ValueError):
    """A value Pedro's syntax has no spelling for (an infinite float, a NaN)."""


def _atom(name: str) -> str:
    if name == "[]" or _NAME.match(name) and name not in INFIX:
        return name
    if name and all(c in _GRAPHIC for c in name) and name not in INFIX and name not in PREFIX:
        return name
    return "'" + name.replace("\\", "\\\\").replace("'", "\\'").replace("\n", "\\n") + "'"


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _number(n: int | float) -> str:
    if isinstance(n, bool):
        raise NotWritable(f"`{n}` is not a term")
    if isinstance(n, int):
        return str(n)
    if math.isinf(n) or math.isnan(n):
        raise NotWritable(f"the float `{n}` has no spelling in Pedro's syntax")
    text = repr(n)
    mant, e, exp = text.partition("e")
    if "." not in mant:
        mant += ".0"
    return mant + ("e" + exp if e else "")


def write(t: Term, var_names: dict[int, str] | None = None) -> str:
    """Prolog syntax for a term, as Pedro and Qu-Prolog read it (iterative): handles as
    ``name @ host``, ``f()`` as ``f('$none_')``, tuples as ``(a, b)``, sets as
    ``{}((a, b))``, every other compound in functional notation.  NotWritable for a value
    the syntax cannot carry."""
    names = var_names if var_names is not None else {}
    out: list[str] = []
    stack: list[object] = [t]
    while stack:
        x = stack.pop()
        if isinstance(x, _Lit):
            out.append(x.text)
            continue
        x = deref(x)  # type: ignore[arg-type]
        tx = type(x)
        if tx is Atom:
            assert isinstance(x, Atom)
            parts = handle_parts(x.name)
            if parts is not None:
                th, who, host = parts
                out.append((f"{_atom(th)} : " if th is not None else "")
                           + f"{_atom(who)} @ {_atom(host)}")
            else:
                out.append(_atom(x.name))
        elif tx is Var:
            name = names.get(id(x))
            if name is None:
                vn = getattr(x, "name", None)
                used = set(names.values())
                name = vn if isinstance(vn, str) and re.match(r"[A-Z][A-Za-z0-9_]*\Z", vn) \
                    and vn not in used else f"_G{len(names)}"
                names[id(x)] = name
            out.append(name)
        elif tx is str:
            out.append(_string(x))  # type: ignore[arg-type]
        elif tx is int or tx is float:
            out.append(_number(x))  # type: ignore[arg-type]
        elif tx is Struct:
            assert isinstance(x, Struct)
            seq: list[object] = []
            if x.name == CONS and len(x.args) == 2:
                items: list[Term] = []
                cur: Term = x
                while type(cur) is Struct and cur.name == CONS and len(cur.args) == 2:
                    items.append(cur.args[0])
                    cur = deref(cur.args[1])
                seq.append(_Lit("["))
                for i, it in enumerate(items):
                    if i:
                        seq.append(_Lit(", "))
                    seq.append(it)
                if cur is not NIL:
                    seq += [_Lit("|"), cur]
                seq.append(_Lit("]"))
            elif x.name == TUPLE and len(x.args) >= 2:
                seq.append(_Lit("("))
                for i, a in enumerate(x.args):
                    if i:
                        seq.append(_Lit(", "))
                    seq.append(a)
                seq.append(_Lit(")"))
            elif x.name == "{}":
                if not x.args:
                    seq.append(_Lit("{}"))
                else:
                    seq.append(_Lit("{}(("))
                    for i, a in enumerate(x.args):
                        if i:
                            seq.append(_Lit(", "))
                        seq.append(a)
                    seq.append(_Lit("))"))
            elif not x.args:
                seq.append(_Lit(f"{_functor(x.name)}('{NONE}')"))
            else:
                seq.append(_Lit(_functor(x.name) + "("))
                for i, a in enumerate(x.args):
                    if i:
                        seq.append(_Lit(", "))
                    seq.append(a)
                seq.append(_Lit(")"))
            stack.extend(reversed(seq))
        else:
            raise NotWritable(f"`{x!r}` is not a term")
    return "".join(out)


def _functor(name: str) -> str:
    """A functor: plain names and graphic atoms as they are (Pedro reads ``-(a, b)``), the
    rest quoted."""
    if _NAME.match(name) or (name and all(c in _GRAPHIC for c in name)) or name == ";":
        return name
    if name == ",":
        return "','"
    return _atom(name)


class _Lit:
    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text
