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

import sys
import threading
from pathlib import Path
from typing import Any, Callable, Sequence

from lark import Lark, Token, Tree
from lark.exceptions import (LarkError, UnexpectedCharacters, UnexpectedEOF, UnexpectedInput,
                             UnexpectedToken)

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, DiagnosticError, Span
from teleor.lang import ast as A
from teleor.lang import layout
from teleor.lang.build_actions import ActionBuilders
from teleor.lang.build_base import _CONDS, describe, unquote
from teleor.lang.build_decls import DeclBuilders
from teleor.lang.build_terms import TermBuilders

GRAMMAR_PATH = Path(__file__).with_name("grammar.lark")
MAX_TREE_DEPTH = 400
"""Parse-tree depth beyond which an item is reported as ``too-deep`` (about 200 term levels)."""

MAX_ERRORS = 200
"""After this many errors in one file the rest of it is not parsed (and that is said)."""

_lock = threading.Lock()
_parser: Lark | None = None


def _get_parser() -> Lark:
    global _parser
    if _parser is None:
        _parser = Lark.open(str(GRAMMAR_PATH), parser="lalr", cache=True,
                            maybe_placeholders=False, start=["start", "query_start"])
    return _parser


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


class _Build(TermBuilders, DeclBuilders, ActionBuilders):
    """Tree-to-AST callbacks.  ``line0``/``col0`` place the item in the file.  The
    builders of the later constructs live in ``build_terms``, ``build_decls`` and
    ``build_actions``."""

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
        return A.Decl("tel", name, params, None, span=span)

    def type_line_bare(self, meta: Any, kids: list[Any]) -> A.Decl:
        return A.Decl("tel", str(kids[0]), tuple(self.toks(kids[2:])), None, span=self.mspan(meta))

    def global_decl(self, meta: Any, kids: list[Any]) -> A.GlobalDecl:
        if str(kids[2]) != ":=":
            raise self.fail(d.SYNTAX, self.tspan(kids[2]),
                            f"a global is declared with `:=`, not `{kids[2]}`")
        typ = str(kids[0])
        if typ not in ("int", "nat", "num"):
            raise self.fail(d.BAD_TYPE, self.tspan(kids[0]),
                            f"a global must be a number (`int`, `nat` or `num`), not `{typ}`")
        return A.GlobalDecl(typ, str(kids[1]), self.term(kids[3]), self.mspan(meta))

    # ---- clauses
    def head(self, meta: Any, kids: list[Any]) -> A.Call | A.Atom:
        span = self.mspan(meta)
        tok = kids[0]
        if tok.type == "FUNCTOR":
            args = kids[2] if len(kids) == 4 else []
            return A.Call(str(tok), tuple(self.term(a) for a in args), span)
        if tok.type == "QATOM":
            return A.Atom(_unquote(str(tok)), span)
        return A.Atom(str(tok), span)

    def rel_body(self, meta: Any, kids: list[Any]) -> Any:
        return ("rel", self.cond(kids[1]))

    def fun_body(self, meta: Any, kids: list[Any]) -> Any:
        return ("fun", self.term(kids[1]))

    def act_body(self, meta: Any, kids: list[Any]) -> Any:
        return ("act", kids[1])

    def clause(self, meta: Any, kids: list[Any]) -> A.Item:
        span = self.mspan(meta)
        head = kids[0]
        commit = None
        body = None
        rest = kids[1:]
        if rest and isinstance(rest[0], Token) and rest[0].type == "COMMIT":
            commit = self.cond(rest[1])
            rest = rest[2:]
        if rest:
            body = rest[0]
        if body is None:
            return A.RelRule(head, commit, None, span)
        kind, value = body
        if kind == "rel":
            return A.RelRule(head, commit, value, span)
        if kind == "fun":
            return A.FunRule(head, commit, value, span)
        return A.ActRule(head, commit, tuple(value), span)

    def directive(self, meta: Any, kids: list[Any]) -> A.Directive | A.Consult:
        acts = kids[1]
        if len(acts) == 1 and isinstance(acts[0], A.Call) and acts[0].name in (
                "consult", "pconsult") and len(acts[0].args) == 1 and isinstance(
                    acts[0].args[0], (A.Atom, A.Str)):
            arg = acts[0].args[0]
            path = arg.name if isinstance(arg, A.Atom) else arg.value
            return A.Consult(path, acts[0].name, self.mspan(meta))
        return A.Directive(tuple(acts), self.mspan(meta))

    # ---- procedures
    def procedure(self, meta: Any, kids: list[Any]) -> A.Procedure:
        rules = tuple(k for k in kids[1:] if isinstance(k, A.TRRule))
        return A.Procedure(kids[0], rules, self.mspan(meta))

    def min_kw(self, meta: Any, kids: list[Any]) -> Token:
        return kids[0]  # type: ignore[no-any-return]

    def _inhib(self, meta: Any, kids: list[Any], kind: str) -> Any:
        cond = None
        min_time = None
        rest = kids[1:]
        if rest and not isinstance(rest[0], Token):
            cond = self.cond(rest[0])
            rest = rest[1:]
        if rest:
            min_time = self.term(rest[1])
        span = self.mspan(meta)
        if cond is None and min_time is None:
            raise self.fail(d.BAD_INHIBITION, span,
                            f"`{kids[0]}` needs a condition or a `min_time`")
        return (kind, A.Inhibit(cond, min_time, span))

    def inhib_while(self, meta: Any, kids: list[Any]) -> Any:
        return self._inhib(meta, kids, "while")

    def inhib_until(self, meta: Any, kids: list[Any]) -> Any:
        return self._inhib(meta, kids, "until")

    def inhib_commit(self, meta: Any, kids: list[Any]) -> Any:
        return self._inhib(meta, kids, "commit")

    def tr_rule(self, meta: Any, kids: list[Any]) -> A.TRRule:
        span = self.mspan(meta)
        guard = self.cond(kids[0])
        parts: dict[str, A.Inhibit] = {}
        i = 1
        while i < len(kids) and isinstance(kids[i], tuple):
            kind, inh = kids[i]
            if kind in parts:
                word = {"while": "while/or_while", "until": "until", "commit": "commit_while"}[kind]
                raise self.fail(d.BAD_INHIBITION, inh.span, f"a rule can have only one `{word}` part")
            parts[kind] = inh
            i += 1
        arrow = kids[i]
        if arrow.type == "AUXTO":
            rhs: A.RHS = A.Actions((), self.tspan(arrow))
            aux = tuple(kids[i + 1])
        else:
            rhs, aux = kids[i + 1]
        if "commit" in parts and ("while" in parts or "until" in parts):
            raise self.fail(d.BAD_INHIBITION, parts["commit"].span,
                            "`commit_while` cannot be combined with `while`/`or_while` or `until`")
        return A.TRRule(guard, rhs, aux, parts.get("while"), parts.get("until"),
                        parts.get("commit"), span)

    def rhs(self, meta: Any, kids: list[Any]) -> Any:
        body, sends = kids[0]
        aux = tuple(sends) + (tuple(kids[2]) if len(kids) > 2 else ())
        return body, aux

    def _split_sends(self, acts: list[Any]) -> tuple[tuple[A.Expr, ...], list[A.Send]]:
        for a in acts:
            if isinstance(a, A.WaitCond):
                raise self.fail(d.BAD_ACTION, a.span, "`wait(Cond)` is a QuLog action, not a "
                                "robot action; put it after `++`")
        robot = tuple(a for a in acts if not isinstance(a, A.Send))
        sends = [a for a in acts if isinstance(a, A.Send)]
        return robot, sends

    def _no_sends(self, acts: list[Any], where: str) -> tuple[A.Expr, ...]:
        for a in acts:
            if isinstance(a, A.Send):
                raise self.fail(d.BAD_ACTION, a.span,
                                f"a message send cannot be part of {where}; put it after `++`")
        return tuple(acts)

    def rhs_empty(self, meta: Any, kids: list[Any]) -> Any:
        return A.Actions((), self.mspan(meta)), []

    def rhs_actions(self, meta: Any, kids: list[Any]) -> Any:
        robot, sends = self._split_sends(kids[0])
        return A.Actions(robot, self.mspan(meta)), sends

    def rhs_wait(self, meta: Any, kids: list[Any]) -> Any:
        acts = self._no_sends(kids[0], "a `wait ... repeat` action")
        repeat = self.term(kids[4])
        if isinstance(repeat, A.Num) and not (isinstance(repeat.value, int) and 1 <= repeat.value <= 5):
            raise self.fail(d.BAD_REPEAT, repeat.span,
                            f"`repeat {repeat.value}`: the repeat count must be 1 to 5")
        return A.WaitRepeat(acts, self.term(kids[2]), repeat, self.mspan(meta)), []

    def rhs_timed_paper(self, meta: Any, kids: list[Any]) -> Any:
        steps = []
        i = 0
        while i < len(kids):
            acts = self._no_sends(kids[i], "a timed sequence")
            step_span = _acts_span(kids[i]) or self.mspan(meta)
            if i + 1 < len(kids) and kids[i + 1].type == "FOR":
                time = self.term(kids[i + 2])
                steps.append(A.TimedStep(acts, time, step_span.to(time.span)))
                i += 4  # acts FOR time SEMI
            else:
                steps.append(A.TimedStep(acts, None, step_span))
                i += 2
        return A.TimedSeq(tuple(steps), self.mspan(meta)), []

    def rhs_timed_list(self, meta: Any, kids: list[Any]) -> Any:
        steps = tuple(self.toks(kids))
        if len(steps) == 1 and steps[0].time is None:
            # `[A]`: one untimed element is just the action A
            return A.Actions(steps[0].actions, self.mspan(meta)), []
        for step in steps[:-1]:
            if step.time is None:
                raise self.fail(d.SYNTAX, step.span,
                                "only the last element of a timed sequence may be untimed; "
                                "write `Action : Seconds`")
        return A.TimedSeq(steps, self.mspan(meta)), []

    def tl_el(self, meta: Any, kids: list[Any]) -> A.TimedStep:
        acts = self._no_sends(kids[0], "a timed sequence")
        time = self.term(kids[2]) if len(kids) == 3 else None
        return A.TimedStep(acts, time, self.mspan(meta))

    def tl_acts(self, meta: Any, kids: list[Any]) -> list[Any]:
        return self.toks(kids)

    def acts(self, meta: Any, kids: list[Any]) -> list[Any]:
        return self.toks(kids)

    def send(self, meta: Any, kids: list[Any]) -> A.Send:
        return A.Send(kids[0], kids[2], False, self.mspan(meta))

    def a_call(self, meta: Any, kids: list[Any]) -> A.Call | A.WaitCond:
        args = kids[2] if len(kids) == 4 else []
        if str(kids[0]) == "wait" and len(args) == 1 and isinstance(args[0], _CONDS):
            return A.WaitCond(self.cond(args[0]), self.mspan(meta))
        return self.call(meta, kids)

    def a_atom(self, meta: Any, kids: list[Any]) -> A.Atom:
        return A.Atom(str(kids[0]), self.mspan(meta))

    def a_qatom(self, meta: Any, kids: list[Any]) -> A.Atom:
        return A.Atom(_unquote(str(kids[0])), self.mspan(meta))

    def a_var(self, meta: Any, kids: list[Any]) -> A.Var:
        return A.Var(str(kids[0]), self.mspan(meta))

    def a_handle(self, meta: Any, kids: list[Any]) -> A.Handle:
        return self.handle(meta, kids)

    def act_seq(self, meta: Any, kids: list[Any]) -> list[Any]:
        # in a QuLog action sequence `wait(C)` waits for condition C
        return [self.qact(a) for a in self.toks(kids)]

    def global_update(self, meta: Any, kids: list[Any]) -> A.GlobalUpdate:
        name = str(kids[0]).lstrip("$")
        return A.GlobalUpdate(name, str(kids[1]), self.term(kids[2]), self.mspan(meta))

    def forall_act(self, meta: Any, kids: list[Any]) -> A.ForallAct:
        # FORALL var_list LBRACE expr LEADSTO act_seq RBRACE
        return A.ForallAct(tuple(kids[1]), self.cond(kids[3]), tuple(kids[5]), self.mspan(meta))

    # ---- expressions
    def conj(self, meta: Any, kids: list[Any]) -> A.Conj:
        items: list[A.Cond] = []
        for k in self.toks(kids):
            c = self.cond(k)
            if isinstance(c, A.Conj):
                items.extend(c.items)
            else:
                items.append(c)
        return A.Conj(tuple(items), self.mspan(meta))

    def once(self, meta: Any, kids: list[Any]) -> A.Once:
        return A.Once(self.cond(kids[1]), self.mspan(meta))

    def forall(self, meta: Any, kids: list[Any]) -> A.Forall:
        return A.Forall(tuple(kids[1]), self.cond(kids[3]), self.cond(kids[5]), self.mspan(meta))

    def compare(self, meta: Any, kids: list[Any]) -> A.Compare:
        return A.Compare(str(kids[1]), self.term(kids[0]), self.term(kids[2]), self.mspan(meta))

    def binop(self, meta: Any, kids: list[Any]) -> A.BinOp:
        return A.BinOp(str(kids[1]), self.term(kids[0]), self.term(kids[2]), self.mspan(meta))

    def neg(self, meta: Any, kids: list[Any]) -> A.Expr:
        operand = self.term(kids[1])
        span = self.mspan(meta)
        if isinstance(operand, A.Num) and not isinstance(operand.value, bool):
            return A.Num(-operand.value, span)
        return A.Neg(operand, span)

    def var(self, meta: Any, kids: list[Any]) -> A.Var:
        return A.Var(str(kids[0]), self.mspan(meta))

    def atom(self, meta: Any, kids: list[Any]) -> A.Atom:
        return A.Atom(str(kids[0]), self.mspan(meta))

    def qatom(self, meta: Any, kids: list[Any]) -> A.Atom:
        return A.Atom(_unquote(str(kids[0])), self.mspan(meta))

    def string(self, meta: Any, kids: list[Any]) -> A.Str:
        return A.Str(_unquote(str(kids[0])), self.mspan(meta))

    def _int(self, text: str, span: Span) -> int:
        try:
            return int(text)
        except ValueError:  # over Python's digit limit for converting text to int
            raise self.fail(d.SYNTAX, span, f"an integer of {len(text)} digits is too long "
                            f"(at most {sys.get_int_max_str_digits() or len(text)} digits)"
                            ) from None

    def int_(self, meta: Any, kids: list[Any]) -> A.Num:
        return A.Num(self._int(str(kids[0]), self.mspan(meta)), self.mspan(meta))

    def float_(self, meta: Any, kids: list[Any]) -> A.Num:
        value = float(kids[0])
        if value != value or value in (float("inf"), float("-inf")):
            raise self.fail(d.SYNTAX, self.mspan(meta), f"number `{kids[0]}` is out of range")
        return A.Num(value, self.mspan(meta))

    def global_ref(self, meta: Any, kids: list[Any]) -> A.GlobalRef:
        return A.GlobalRef(str(kids[0])[1:], self.mspan(meta))

    def handle(self, meta: Any, kids: list[Any]) -> A.Handle:
        text = str(kids[0])
        thread = None
        if ":" in text.split("@", 1)[0]:
            thread, text = text.split(":", 1)
        name, host = text.split("@", 1)
        return A.Handle(name, host, thread, self.mspan(meta))

    def call(self, meta: Any, kids: list[Any]) -> A.Call:
        args = kids[2] if len(kids) == 4 else []
        return A.Call(str(kids[0]), tuple(self.term(a) for a in args), self.mspan(meta))

    def paren(self, meta: Any, kids: list[Any]) -> Any:
        return kids[1]

    def tuple(self, meta: Any, kids: list[Any]) -> A.TupleExpr:
        return A.TupleExpr((self.term(kids[1]), *(self.term(a) for a in kids[3])),
                           self.mspan(meta))

    def list_empty(self, meta: Any, kids: list[Any]) -> A.ListExpr:
        return A.ListExpr((), None, self.mspan(meta))

    def list_el(self, meta: Any, kids: list[Any]) -> Any:
        return self.term(kids[0])

    def list_rest(self, meta: Any, kids: list[Any]) -> Any:
        tail = self.term(kids[1]) if len(kids) == 2 else A.Var("_", self.mspan(meta))
        return ("rest", tail, self.mspan(meta))

    def _list(self, meta: Any, els: list[Any], tail: A.Expr | None) -> A.ListExpr:
        items: list[A.Expr] = []
        for i, el in enumerate(els):
            if isinstance(el, tuple):
                if i != len(els) - 1 or tail is not None:
                    raise self.fail(d.SYNTAX, el[2], "`..Tail` can only end a list: `[H, ..T]`")
                if i == 0:
                    raise self.fail(d.SYNTAX, el[2], "`[..T]` needs an element first: `[H, ..T]`")
                tail = el[1]
            else:
                items.append(el)
        return A.ListExpr(tuple(items), tail, self.mspan(meta))

    def list_(self, meta: Any, kids: list[Any]) -> A.ListExpr:
        return self._list(meta, self.toks(kids), None)

    def list_bar(self, meta: Any, kids: list[Any]) -> A.ListExpr:
        els = self.toks(kids)
        return self._list(meta, els[:-1], self.term(els[-1]))

    def comprehension(self, meta: Any, kids: list[Any]) -> A.Comprehension:
        return A.Comprehension(self.term(kids[1]), self.cond(kids[3]), self.mspan(meta))

    def wait_term(self, meta: Any, kids: list[Any]) -> A.Call:
        span = self.mspan(meta)
        n = self.term(kids[3])
        return A.Call("wait", (self.term(kids[1]), A.Call("repeat", (n,), n.span)), span)

    def args(self, meta: Any, kids: list[Any]) -> list[Any]:
        # raw: each user checks its arguments are terms (``wait(Cond)`` takes a condition)
        return self.toks(kids)

    def var_list(self, meta: Any, kids: list[Any]) -> list[A.Var]:
        return [A.Var(str(t), self.tspan(t)) for t in kids if t.type == "VAR"]


def _acts_span(acts: Sequence[Any]) -> Span | None:
    spans = [a.span for a in acts if hasattr(a, "span")]
    return spans[0].to(spans[-1]) if spans else None


_unquote = unquote


class _Meta:
    """Positions of a subtree, computed from its first and last tokens (cheaper than lark's
    propagate_positions, which costs a third of the parse)."""

    __slots__ = ("empty", "line", "column", "end_line", "end_column")

    def __init__(self, first: Token | None, last: Token | None) -> None:
        self.empty = first is None or last is None
        if first is not None and last is not None:
            self.line = first.line
            self.column = first.column
            self.end_line = last.end_line
            self.end_column = last.end_column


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
    lay = layout.split_items(text, file)
    diags = list(lay.diagnostics)
    items: list[A.Item] = []
    with _lock:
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
                tree = parser.parse(chunk, start="start")
                node = _transform(tree, build)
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
            tree = parser.parse(text, start="query_start")
            return _transform(tree, build)  # type: ignore[no-any-return]
        except UnexpectedInput as err:
            raise DiagnosticError([_syntax_diagnostic(err, item, build, parser)]) from None


def parse(text: str, file: str = "<input>") -> A.Program:
    """Parse or raise :class:`DiagnosticError` with every error found."""
    result = parse_text(text, file)
    if not result.ok:
        raise DiagnosticError([x for x in result.diagnostics if x.is_error])
    return result.program
