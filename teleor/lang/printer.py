"""AST to canonical program text, in either dialect.

``print_program(p, "paper")`` spells the program as the multi-tasking paper does,
``"teleor1"`` as TeleoR 1.0 does.  A construct one dialect has no spelling for (the paper's
``wait ... repeat``, 1.0's ``commit_while``) is written the only way there is; the parser
reads both dialects at once, so for every AST ``parse(print(ast)) == ast``.  Comments and
``>>>``/``<<<`` markers of a parsed program are kept in place.
"""

from __future__ import annotations

import re
from typing import Iterable, Sequence, assert_never, cast, get_args

from teleor.lang import ast as A

DIALECTS = ("paper", "teleor1")

KEYWORDS = frozenset("""
def resource percept durative discrete tel_percept tel_action tel tel_start tel_atomic
task_start task_atomic rel fun act dyn while or_while until commit_while min min_time wait
repeat for to not once exists forall in mod mrel mfun default of query_at to_thread from
from_thread case wait_case receive timeout try except atomic_action union diff inter rem
""".split())

BUILTIN_TYPES = frozenset(
    "nat int num atom string term bool list trcall tel_term pedro_handle agent_handle".split())

MAX_WIDTH = 100
"""A procedure's rule longer than this is broken after its arrow."""

_EXPR_OR_COND: tuple[type, ...] = get_args(A.ExprOrCond)
_ACTION_ONLY: tuple[type, ...] = (A.Send, A.GlobalUpdate, A.ForallAct, A.Block, A.Case,
                                  A.WaitCond, A.Try, A.Repeat, A.AtomicAction, A.QueryAct,
                                  A.ReceiveOne)

_PLAIN_ATOM = re.compile(r"[a-z][A-Za-z0-9_]*\Z")

# precedence levels (higher binds tighter)
P_CONJ, P_NOT, P_CMP, P_SUM, P_PROD, P_POW, P_UNARY, P_PRIMARY = 1, 2, 3, 4, 5, 6, 7, 8
_PREFIX_WORD: dict[type, str] = {A.Not: "not", A.Once: "once"}
"""The word a prefix condition is printed with."""

_OP_PREC = {"+": P_SUM, "-": P_SUM, "<>": P_SUM, "++": P_SUM, "/\\": P_SUM, "\\/": P_SUM,
            "union": P_SUM, "diff": P_SUM, "*": P_PROD, "/": P_PROD, "mod": P_PROD,
            "//": P_PROD, "rem": P_PROD, "inter": P_PROD, "<<": P_PROD, ">>": P_PROD,
            "**": P_POW}


def _escape(text: str, quote: str) -> str:
    out = []
    for ch in text:
        if ch == "\\":
            out.append("\\\\")
        elif ch == quote:
            out.append("\\" + quote)
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ch == "\r":
            out.append("\\r")
        elif ch < " " or ch == "\x7f":
            out.append(f"\\x{ord(ch):02x}")
        else:
            out.append(ch)
    return quote + "".join(out) + quote


def number_text(value: int | float) -> str:
    """Numbers as the lexer reads them back: floats always have digits on both sides of
    the point (``1.0e-05``, not ``1e-05``)."""
    if isinstance(value, int):
        return str(value)
    text = repr(value)
    mantissa, e, exp = text.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    return mantissa + (("e" + exp) if e else "")


def atom_text(name: str) -> str:
    if _PLAIN_ATOM.match(name) and name not in KEYWORDS:
        return name
    return _escape(name, "'")


class Printer:
    def __init__(self, dialect: str = "paper", type_names: Iterable[str] = ()) -> None:
        if dialect not in DIALECTS:
            raise ValueError(f"unknown dialect {dialect!r}; use one of {', '.join(DIALECTS)}")
        self.paper = dialect == "paper"
        self.type_names = set(BUILTIN_TYPES) | set(type_names)

    # ---------------------------------------------------------------- expressions
    def prec(self, e: object) -> int:
        if not isinstance(e, _EXPR_OR_COND):
            return P_PRIMARY
        node = cast(A.ExprOrCond, e)
        match node:
            case A.Conj():
                return P_CONJ
            case A.Not() | A.Once() | A.NotExists() | A.Forall() | A.Exists() | A.QueryAt():
                return P_NOT
            case A.Compare() | A.PatternMatch():
                return P_CMP
            case A.BinOp():
                return _OP_PREC[node.op]
            case A.Neg() | A.UnOp():
                return P_UNARY
            case A.Num():
                return P_UNARY if node.value < 0 else P_PRIMARY
            case (A.Var() | A.Atom() | A.Str() | A.Call() | A.ListExpr() | A.TupleExpr()
                  | A.GlobalRef() | A.Handle() | A.Comprehension() | A.SetExpr()
                  | A.SetComprehension() | A.Apply()):
                return P_PRIMARY
            case _:
                assert_never(node)

    def sub(self, e: object, need: int) -> str:
        text = self.expr(e)
        return f"({text})" if self.prec(e) < need else text

    def expr(self, e: object) -> str:
        """A term or condition; ``TypeError`` for anything else."""
        if not isinstance(e, _EXPR_OR_COND):
            raise TypeError(f"not an expression: {e!r}")
        return self.expr_node(cast(A.ExprOrCond, e))

    def expr_node(self, e: A.ExprOrCond) -> str:
        match e:
            case A.Var():
                return e.name
            case A.Atom():
                return atom_text(e.name)
            case A.Num():
                return number_text(e.value)
            case A.Str():
                return _escape(e.value, '"')
            case A.Call():
                return f"{e.name}({self.args(e.args)})"
            case A.ListExpr():
                body = self.args(e.items)
                if e.tail is None:
                    return f"[{body}]"
                if isinstance(e.tail, A.Var) and e.tail.name == "_":
                    return f"[{body}, ..]"
                return f"[{body}, ..{self.expr(e.tail)}]"
            case A.TupleExpr():
                return f"({self.args(e.items)})"
            case A.BinOp():
                p = _OP_PREC[e.op]
                if e.op == "**":   # non-associative; `-X ** 2` reads as `-(X ** 2)`
                    left = self.sub(e.left, P_PRIMARY if self.prec(e.left) == P_UNARY else p + 1)
                    return f"{left} ** {self.sub(e.right, p + 1)}"
                return f"{self.sub(e.left, p)} {e.op} {self.sub(e.right, p + 1)}"
            case A.UnOp():
                return f"{e.op}{self.sub(e.operand, P_PRIMARY if e.op == '#' else P_UNARY)}"
            case A.SetExpr():
                return f"{{{self.args(e.items)}}}"
            case A.SetComprehension() | A.Comprehension():
                return self.comprehension(e)
            case A.Apply():
                return f"{self.expr(e.fn)}({self.args(e.args)})"
            case A.Exists() | A.NotExists():
                return self.quantified(e)
            case A.PatternMatch():
                segs = f" {e.op} ".join(self.pat_seg(s) for s in e.segments)
                return f"{self.sub(e.subject, P_SUM)} =? {segs}"
            case A.QueryAt():
                if not e.vars:
                    return f"{self.sub(e.cond, P_CMP)} query_at {self.sub(e.to, P_PRIMARY)}"
                vs = ", ".join(f"{v.name}: {self.type(t)}" for v, t in e.vars)
                count = "" if e.count is None else f"{self.expr(e.count)} of "
                return f"({count}{vs} :: {self.expr(e.cond)}) query_at {self.sub(e.to, P_PRIMARY)}"
            case A.Neg():
                inner = self.expr(e.operand)
                if self.prec(e.operand) == P_UNARY:
                    return f"- {inner}"  # `- -X`, not `-(-X)`: no bracket depth per minus
                if self.prec(e.operand) < P_PRIMARY:
                    inner = f"({inner})"
                return f"-{inner}"
            case A.GlobalRef():
                return f"${e.name}"
            case A.Handle():
                base = f"{e.name}@{e.host}"
                return f"{e.thread}:{base}" if e.thread else base
            case A.Conj():
                return " & ".join(self.sub(c, P_NOT) for c in e.items)
            case A.Not() | A.Once():
                return f"{_PREFIX_WORD[type(e)]} {self.sub(e.cond, P_NOT)}"
            case A.Forall():
                return f"forall {self.vars(e.vars)} ({self.expr(e.cond)} => {self.expr(e.then)})"
            case A.Compare():
                return f"{self.sub(e.left, P_SUM)} {e.op} {self.sub(e.right, P_SUM)}"
            case _:
                assert_never(e)

    def pat_seg(self, s: A.PatSeg) -> str:
        text = self.sub(s.term, P_POW)
        if s.regex is not None:
            text += "/" + self.sub(s.regex, P_POW)
        if s.test is not None:
            test = self.expr(s.test)
            text += " :: " + (test if isinstance(s.test, (A.Call, A.Atom)) else f"({test})")
        return text

    def comprehension(self, e: A.Comprehension | A.SetComprehension) -> str:
        """``[T :: C]`` (a list) or ``{T :: C}`` (a set)."""
        opener, closer = ("[", "]") if isinstance(e, A.Comprehension) else ("{", "}")
        return f"{opener}{self.expr(e.template)} :: {self.expr(e.cond)}{closer}"

    def quantified(self, e: A.Exists | A.NotExists) -> str:
        """``exists X C`` or ``not exists X (C)``."""
        if isinstance(e, A.Exists):
            return f"exists {self.vars(e.vars)} {self.sub(e.cond, P_NOT)}"
        return f"not exists {self.vars(e.vars)} ({self.expr(e.cond)})"

    def args(self, items: Sequence[object]) -> str:
        return ", ".join(self.expr(a) for a in items)

    @staticmethod
    def vars(vs: Sequence[A.Var]) -> str:
        return ", ".join(v.name for v in vs)

    def time(self, e: object) -> str:
        """A time or count after ``for``/``min``/``wait``/``repeat``/``:`` (a product at most)."""
        return self.sub(e, P_PROD)

    # ---------------------------------------------------------------- types
    def type(self, t: A.TypeExpr) -> str:
        match t:
            case A.TypeName():
                return t.name
            case A.TypeApp():
                if t.name == "list" and len(t.args) == 1 and self.paper and not t.arg_modes:
                    return f"[{self.type(t.args[0])}]"
                modes = t.arg_modes or ("",) * len(t.args)
                return f"{t.name}({', '.join(m + self.type(a) for m, a in zip(modes, t.args))})"
            case A.TupleType():
                return f"({', '.join(self.type(a) for a in t.items)})"
            case A.TypeVar():
                return t.name
            case A.TypeConst():
                return (_escape(t.value, '"') if isinstance(t.value, str)
                        else number_text(t.value))
            case A.CodeType():
                text = f"{t.kind}({self.params(t.params)})"
                return text + (f" -> {self.type(t.result)}" if t.result is not None else "")
            case _:
                assert_never(t)

    def arg_type(self, t: A.ArgType) -> str:
        text = (t.mode if t.explicit_mode else "") + self.type(t.type)
        if t.name is not None:
            text = f"{t.name}: {text}"
        if t.default is not None:
            text += f" default {self.sub(t.default, P_UNARY)}"
        return text

    def params(self, ps: Sequence[A.ArgType]) -> str:
        return ", ".join(self.arg_type(p) for p in ps)

    # ---------------------------------------------------------------- actions
    def action(self, a: object) -> str:
        """A QuLog action; a term in action position (a robot action or a call) is
        printed as a term."""
        if not isinstance(a, _ACTION_ONLY):
            return self.expr(a)
        act = cast(A.Action, a)
        match act:
            case A.Send():
                word = "to_thread" if act.thread else "to"
                return f"{self.expr(act.message)} {word} {self.expr(act.to)}"
            case A.GlobalUpdate():
                return f"{act.name} {act.op} {self.expr(act.value)}"
            case A.ForallAct():
                return (f"forall {self.vars(act.vars)} {{{self.expr(act.cond)} ~> "
                        f"{self.act_seq(act.actions)}}}")
            case A.Block():
                return "{" + self.act_seq(act.actions) + "}"
            case A.WaitCond():
                return f"wait({self.expr(act.cond)})"
            case A.AtomicAction():
                return f"atomic_action {self.action(act.action)}"
            case A.QueryAct():
                return f"?({self.expr(act.cond)})"
            case A.Repeat():
                text = f"repeat {self.action(act.action)}"
                return text + (f" until {self.sub(act.until, P_NOT)}" if act.until is not None
                               else "")
            case A.Try():
                return (f"try {self.action(act.action)} except {{"
                        + " ".join(self.alt(h, "except") for h in act.handlers) + "}")
            case A.ReceiveOne():
                word = "from_thread" if act.thread else "from"
                text = f"{self.expr(act.message)} {word} {self.expr(act.sender)}"
                return text + (f" :: {self.test(act.test)}" if act.test is not None else "")
            case A.Case():
                alts = [self.alt(x, act.kind) for x in act.alts]
                if act.timeout is not None:
                    alts.append(f"timeout {self.time(act.timeout)} ~> "
                                f"{self.act_seq(act.timeout_actions)}")
                return f"{act.kind} {{" + " ".join(alts) + "}"
            case A.Call() | A.Atom() | A.Var() | A.Apply():
                return self.expr(act)
            case _:
                assert_never(act)

    def test(self, c: object) -> str:
        """A ``::`` test after a message or exception pattern: one call or a bracketed
        condition."""
        text = self.expr(c)
        return text if isinstance(c, (A.Call, A.Atom)) else f"({text})"

    def alt(self, x: A.CaseAlt, kind: str) -> str:
        if kind in ("case", "wait_case"):
            guard = self.expr(x.cond)
            if guard.startswith(("-", "(")):
                guard = f"({guard})"
            return f"{guard} ~> {self.act_seq(x.actions)}"
        text = self.expr(x.cond)
        if x.sender is not None:
            text = ("query " if x.query else "") + text + (
                " from_thread " if x.thread else " from ") + self.expr(x.sender)
        if x.test is not None:
            text += f" :: {self.test(x.test)}"
        return f"{text} ~> {self.act_seq(x.actions)}"

    def act_seq(self, acts: Sequence[object]) -> str:
        return " ; ".join(self.action(a) for a in acts)

    def robot_acts(self, acts: Sequence[A.Expr], group: bool = False) -> str:
        text = ", ".join(self.expr(a) for a in acts)
        return f"({text})" if group and len(acts) > 1 else text

    def rhs(self, r: A.RHS) -> str:
        match r:
            case A.Actions():
                return "()" if not r.items else self.robot_acts(r.items)
            case A.WaitRepeat():
                return (f"{self.robot_acts(r.actions)} wait {self.time(r.wait)} "
                        f"repeat {self.time(r.repeat)}")
            case A.TimedSeq():
                if self.paper:
                    parts = [self.robot_acts(s.actions)
                             + ("" if s.time is None else f" for {self.time(s.time)}")
                             for s in r.steps]
                    return "; ".join(parts)
                els = [self.robot_acts(s.actions, group=True)
                       + ("" if s.time is None else f":{self.time(s.time)}") for s in r.steps]
                return "[" + ", ".join(els) + "]"
            case _:
                assert_never(r)

    def tr_rule(self, r: A.TRRule) -> str:
        return " ".join(self.tr_rule_parts(r))

    def tr_rule_lines(self, r: A.TRRule, indent: str = "  ") -> str:
        """A rule as it appears in a procedure: on one line, or, when that line would be
        longer than ``MAX_WIDTH``, broken after ``~>`` with the action indented further."""
        lhs, rest = self.tr_rule_parts(r)
        one = f"{indent}{lhs} {rest}"
        if len(one) <= MAX_WIDTH:
            return one
        arrow, _, action = rest.partition(" ")
        return f"{indent}{lhs} {arrow}\n{indent}  {action}"

    def tr_rule_parts(self, r: A.TRRule) -> tuple[str, str]:
        """The left-hand side and the rest (from the arrow on) of a rule."""
        guard = self.expr(r.guard)
        if guard.startswith("-"):   # else it reads as a subtraction from the rule above
            guard = f"({guard})"
        parts = [guard]
        if r.while_ is not None:
            word, minw = ("while", "min") if self.paper else ("or_while", "min_time")
            parts.append(self.inhibit(word, minw, r.while_))
        if r.until is not None:
            parts.append(self.inhibit("until", "min", r.until))
        if r.commit_while is not None:
            parts.append(self.inhibit("commit_while", "min_time", r.commit_while))
        lhs = " ".join(parts)
        empty = isinstance(r.rhs, A.Actions) and not r.rhs.items
        if empty and r.aux:
            if not self.paper:
                return lhs, f"~+> {self.act_seq(r.aux)}"
            if all(isinstance(a, A.Send) for a in r.aux):
                return lhs, f"~> {', '.join(self.action(a) for a in r.aux)}"
        text = f"~> {self.rhs(r.rhs)}"
        if r.aux:
            text += f" ++ {self.act_seq(r.aux)}"
        return lhs, text

    def inhibit(self, word: str, minw: str, inh: A.Inhibit) -> str:
        text = word
        if inh.cond is not None:
            text += f" {self.expr(inh.cond)}"
        if inh.min_time is not None:
            text += f" {minw} {self.time(inh.min_time)}"
        return text

    # ---------------------------------------------------------------- items
    def sig(self, d: A.Decl) -> str:
        if d.params is None:
            return d.name
        if self.paper and d.kind in ("percept", "durative", "discrete", "tel", "tel_start", "tel_atomic"):
            return f"{d.name}: ({self.params(d.params)})"
        text = f"{d.name}({self.params(d.params)})"
        if d.result is not None:
            text += f" -> {self.type(d.result)}"
        return text

    def doc(self, doc: str | None) -> str:
        return "" if doc is None else " " + _escape(doc, '"')

    def decl(self, d: A.Decl) -> str:
        if self.paper:
            word = {"percept": "percept", "durative": "durative", "discrete": "discrete",
                    "tel": "", "tel_start": "task_start", "tel_atomic": "task_atomic"}.get(d.kind, d.kind)
        else:
            word = {"percept": "tel_percept", "durative": "tel_action"}.get(d.kind, d.kind)
        if d.memo:
            word = "m" + d.kind
        if d.doc is not None and not word:
            word = "tel"
        text = f"{word} {self.sig(d)}" if word else self.sig(d)
        return text + self.doc(d.doc)

    def typedef(self, t: A.TypeDef) -> str:
        return self._typedef(t) + self.doc(t.doc)

    def _typedef(self, t: A.TypeDef) -> str:
        plain = not t.params and t.doc is None
        name = f"{t.name}({', '.join(t.params)})" if t.params else t.name
        match t.body:
            case A.Range():
                body = f"{t.body.lo}..{t.body.hi}"
                if self.paper and t.name != "resource" and plain:
                    return f"{t.name} ::= {body}"
                return f"def {name} ::= {body}"
            case A.Alternatives():
                alts = t.body.items
            case _:
                assert_never(t.body)
        if self.paper and (plain or t.name == "resource"):
            body = " | ".join(self.type(a) for a in alts)
            return f"resource {body}" if t.name == "resource" else f"{t.name} ::= {body}"
        union = t.name == "resource" or any(
            isinstance(a, A.TypeName) and a.name in self.type_names for a in alts) or any(
            isinstance(a, A.TypeApp) and a.name == "list" for a in alts)
        if union:
            return f"def {name} == " + " || ".join(self.type(a) for a in alts)
        return f"def {name} ::= " + " | ".join(self.type(a) for a in alts)

    def item_lines(self, it: A.Item) -> list[str]:
        match it:
            case A.TypeDef():
                return [self.typedef(it)]
            case A.Decl():
                return [self.decl(it)]
            case A.GlobalDecl():
                return [f"{it.type} {it.name} := {self.expr(it.init)}"]
            case A.RelRule():
                text = self.expr(it.head)
                if it.commit is not None:
                    text += f" :: {self.expr(it.commit)}"
                if it.body is not None:
                    text += f" <= {self.expr(it.body)}"
                return [text]
            case A.FunRule():
                text = self.expr(it.head)
                if it.guard is not None:
                    text += f" :: {self.expr(it.guard)}"
                return [text + f" -> {self.expr(it.result)}"]
            case A.ActRule():
                text = self.expr(it.head)
                if it.guard is not None:
                    text += f" :: {self.expr(it.guard)}"
                one = text + f" ~> {self.act_seq(it.actions)}"
                if len(it.actions) < 2 or len(one) <= 90:
                    return [one]
                # a long sequence: one action a line, indented (continuation lines)
                acts = [self.action(a) for a in it.actions]
                return [text + " ~>"] + [f"    {a} ;" for a in acts[:-1]] + [f"    {acts[-1]}"]
            case A.Directive():
                return [f"?- {self.act_seq(it.actions)}"]
            case A.Consult():
                if it.kind == A.ConsultKind.CONSULT:
                    return [f"?- [{atom_text(it.path)}]"]
                return [f"?- {it.kind} {atom_text(it.path)}"]
            case A.Procedure():
                return ([f"{self.expr(it.head)} {{"] + [self.tr_rule_lines(r) for r in it.rules]
                        + ["}"])
            case _:
                assert_never(it)

    # ---------------------------------------------------------------- programs
    def program(self, prog: A.Program) -> str:
        comments = sorted(prog.comments, key=lambda c: c.line)
        ci = 0
        out: list[str] = []
        prev_end = -1
        prev: A.Item | None = None

        def blank() -> None:
            if out and out[-1] != "":
                out.append("")

        def leading(before_line: int) -> None:
            """The comments above an item, keeping one blank line wherever the source had
            at least one (after a file's header comment, between comment blocks)."""
            nonlocal ci
            last: int | None = None
            while ci < len(comments) and comments[ci].line < before_line:
                if last is not None and comments[ci].line - last > 1:
                    blank()
                out.append(comments[ci].text)
                last = comments[ci].line
                ci += 1
            if last is not None and before_line - last > 1:
                blank()

        def trailing(upto_line: int) -> str:
            nonlocal ci
            extra = []
            while ci < len(comments) and comments[ci].line <= upto_line:
                extra.append(comments[ci].text)
                ci += 1
            return ("  " + "  ".join(extra)) if extra else ""

        for it in prog.items:
            span = it.span
            is_proc = isinstance(it, A.Procedure)
            first = (comments[ci].line if ci < len(comments) and comments[ci].line < span.line
                     else span.line)
            # a procedure's declaration stays on the line above it; everything else around
            # a procedure is set off by a blank line, and with comments the source's
            # blank lines between items are kept
            signature = (is_proc and isinstance(prev, A.Decl) and first == span.line
                         and prev.name == _head_name(it))
            prev_proc = isinstance(prev, A.Procedure)
            if out and not signature and (is_proc or prev_proc
                                          or (comments and first - prev_end > 1)):
                blank()
            leading(span.line)
            if isinstance(it, A.Procedure) and comments:
                out.append(f"{self.expr(it.head)} {{" + trailing(it.rules[0].span.line - 1
                                                                 if it.rules else span.line))
                for r in it.rules:
                    while ci < len(comments) and comments[ci].line < r.span.line:
                        out.append("  " + comments[ci].text)
                        ci += 1
                    out.append(self.tr_rule_lines(r) + trailing(r.span.end_line))
                leading(span.end_line)
                out.append("}" + trailing(span.end_line))
            else:
                lines = self.item_lines(it)
                lines[-1] += trailing(span.end_line) if comments else ""
                out.extend(lines)
            prev_end = span.end_line
            prev = it
        while ci < len(comments):
            out.append(comments[ci].text)
            ci += 1
        return "\n".join(out) + "\n" if out else ""


def _head_name(proc: A.Item) -> str | None:
    head = getattr(proc, "head", None)
    return head.name if isinstance(head, (A.Call, A.Atom)) else None


def type_names_of(prog: A.Program) -> set[str]:
    return {it.name for it in prog.items if isinstance(it, A.TypeDef)}


def print_program(prog: A.Program, dialect: str = "paper") -> str:
    return Printer(dialect, type_names_of(prog)).program(prog)


def print_expr(e: object, dialect: str = "paper") -> str:
    return Printer(dialect).expr(e)
