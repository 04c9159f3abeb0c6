"""The QuLog terms, conditions and built-ins beyond the paper's: sets, ``#``, ``=?``
pattern matching of lists and strings, calls through terms (``R(X, Y)``, ``f(X)(Y)``), and
the string and term built-ins of the TeleoR 1.0 listing.

Sets are terms ``{}(E1, ..., En)`` whose ground elements are kept in the standard order
without duplicates, so two equal sets are the same term and unify.
"""

from __future__ import annotations

import random
import re
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator, Sequence

from teleor.diagnostics import Span
from teleor.lang import ast as A
from teleor.logic import builtins as B
from teleor.logic.builtins import EvalError
from teleor.logic.terms import (CONS, NIL, Atom, Struct, Term, Var, deref, is_ground, list_items,
                                make_list, resolve, term_text, undo, unify)

if TYPE_CHECKING:
    from teleor.logic.compile import Context, Database, Goal, Scope

SET = "{}"


# ---------------------------------------------------------------- sets
def make_set(items: Iterable[Term], span: Span | None = None) -> Struct:
    seen: dict[tuple[Any, ...], Term] = {}
    for item in items:
        item = resolve(item)
        if not is_ground(item):
            raise EvalError(f"a set element must be ground, not `{term_text(item)}`", span)
        seen.setdefault(B._order_key(item), item)
    return Struct(SET, tuple(seen[k] for k in sorted(seen)))


def set_items(t: Term) -> list[Term] | None:
    t = deref(t)
    if type(t) is Struct and t.name == SET:
        return list(t.args)
    return None


def collection(t: Term, what: str, span: Span | None) -> list[Term]:
    """The elements of a list or a set."""
    items = set_items(t)
    if items is None:
        items = list_items(t)
    if items is None:
        raise EvalError(f"{what} needs a list or a set, not `{term_text(t)}`", span)
    return items


def set_op(op: str, a: Term, b: Term, span: Span | None) -> Term:
    xs, ys = set_items(a), set_items(b)
    if xs is None or ys is None:
        raise EvalError(f"`{op}` works on two sets, not `{term_text(a)}` and `{term_text(b)}`",
                        span)
    keys = {B._order_key(y) for y in ys}
    if op == "union":
        return make_set(xs + ys)
    if op == "inter":
        return make_set(x for x in xs if B._order_key(x) in keys)
    return make_set(x for x in xs if B._order_key(x) not in keys)


def size(t: Term, span: Span | None) -> int:
    t = deref(t)
    if type(t) is str:
        return len(t)
    return len(collection(t, "`#`", span))


def unop(op: str, t: Term, span: Span | None) -> Term:
    if op == "#":
        return size(t, span)
    x = deref(t)
    if type(x) is not int:
        raise EvalError(f"`\\` (bitwise complement) needs an integer, not `{term_text(x)}`", span)
    return ~x


# ---------------------------------------------------------------- functions on terms
def _str(t: Term) -> str:
    t = deref(t)
    return t if type(t) is str else term_text(t)


def _tolist(t: Term) -> Term:
    t = deref(t)
    if type(t) is str:
        return make_list(list(t))
    return make_list(collection(t, "tolist", None))


def _toset(t: Term) -> Term:
    t = deref(t)
    if type(t) is str:
        return make_set(list(t))
    return make_set(collection(t, "toset", None))


def _numbers(t: Term, who: str) -> list[int | float]:
    return [B.num(x, f"an element of the list given to {who}", None)
            for x in collection(t, who, None)]


def _prod(t: Term) -> Term:
    out: int | float = 1
    for x in _numbers(t, "prod"):
        out *= x
    return out


def _mod(m: Term, n: Term) -> Term:
    return B.arith("mod", m, n, None)


def _random_int(m: Term, n: Term) -> Term:
    lo = B.num(m, "the low end of random_int", None)
    hi = B.num(n, "the high end of random_int", None)
    if type(lo) is not int or type(hi) is not int or lo > hi:
        raise EvalError(f"random_int needs two integers M =< N, not {lo} and {hi}")
    return random.randint(lo, hi)


TERM_FUNCTIONS: dict[tuple[str, int], Callable[..., Term]] = {
    ("str", 1): lambda t: _str(t),
    ("tolist", 1): _tolist,
    ("toset", 1): _toset,
    ("prod", 1): _prod,
    ("sum", 1): lambda t: sum(_numbers(t, "sum")),
    ("mod", 2): _mod,
    ("pi", 0): lambda: 3.141592653589793,
    ("e", 0): lambda: 2.718281828459045,
    ("random_num", 0): lambda: random.random(),
    ("random_int", 2): _random_int,
}
"""Built-in functions that take any terms (the numeric ones are ``B.BUILTIN_FUNCTIONS``)."""

CONTEXT_FUNCTIONS = {("now", 0), ("start_time", 0), ("exec_time", 0),
                     ("map", 2), ("filter", 2), ("filter_map", 3)}
"""Built-in functions evaluated with the inference context (the clock, calls of relations
and functions given as arguments): see :func:`context_function`."""


def context_function(db: "Database", key: tuple[str, int], args: Sequence[Term],
                     ctx: "Context", span: Span | None) -> Term:
    name = key[0]
    if name in ("now", "exec_time"):
        return ctx.now()
    if name == "start_time":
        return ctx.start
    if name == "map":
        return make_list(apply_fun(db, args[0], [x], ctx, span)
                         for x in collection(args[1], "map", span))
    if name == "filter":
        return make_list(x for x in collection(args[1], "filter", span)
                         if holds(db, args[0], [x], ctx, span))
    items = [x for x in collection(args[2], "filter_map", span)
             if holds(db, args[0], [x], ctx, span)]
    return make_list(apply_fun(db, args[1], [x], ctx, span) for x in items)


def _callable(fn: Term, extra: Sequence[Term], span: Span | None) -> tuple[str, tuple[Term, ...]]:
    f = deref(fn)
    if type(f) is Atom:
        return f.name, tuple(extra)
    if type(f) is Struct and f.name not in (CONS, SET):
        return f.name, tuple(f.args) + tuple(extra)
    if type(f) is Var:
        raise EvalError("a call through an unbound variable", span)
    raise EvalError(f"`{term_text(f)}` cannot be called", span)


def apply_fun(db: "Database", fn: Term, extra: Sequence[Term], ctx: "Context",
              span: Span | None) -> Term:
    """The value of ``F(Args)`` where F is a function name or a partial call ``f(A)``; a
    name that is not a function builds the term ``f(A, Args)``."""
    name, args = _callable(fn, extra, span)
    return db.call_function(name, args, ctx, span)


def holds(db: "Database", rel: Term, extra: Sequence[Term], ctx: "Context",
          span: Span | None) -> bool:
    name, args = _callable(rel, extra, span)
    mark = len(ctx.trail)
    for _ in db.call_term(name, args, ctx, span):
        undo(ctx.trail, mark)
        return True
    return False


# ---------------------------------------------------------------- relations on strings / terms
def _unify_once(a: Term, b: Term, trail: list[Var]) -> Iterator[None]:
    mark = len(trail)
    if unify(a, b, trail):
        yield
    undo(trail, mark)


def _string(t: Term, who: str, span: Span | None) -> str:
    t = deref(t)
    if type(t) is not str:
        raise EvalError(f"{who} needs a string, not `{term_text(t)}`", span)
    return t


def rel_sub_string(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    """``sub_string(S, Start, Length, After, Sub)``: Sub is the part of S from position
    Start (counting from 0), Length characters long, with After characters after it."""
    s = _string(args[0], "sub_string", span)
    n = len(s)
    sub = deref(args[4])
    if type(sub) is str:
        k = len(sub)
        starts: Iterable[int] = [i for i in range(n - k + 1) if s.startswith(sub, i)]
        pairs: Iterable[tuple[int, int]] = ((i, k) for i in starts)
    else:
        b, ln = deref(args[1]), deref(args[2])
        if type(b) is int and type(ln) is int:
            pairs = [(b, ln)] if 0 <= b and 0 <= ln and b + ln <= n else []
        else:
            pairs = ((i, k) for i in range(n + 1) for k in range(n - i + 1))
    for i, k in pairs:
        mark = len(trail)
        if unify(args[1], i, trail) and unify(args[2], k, trail) and \
                unify(args[3], n - i - k, trail) and unify(args[4], s[i:i + k], trail):
            yield
        undo(trail, mark)


def rel_re_match(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    """``re_match(RE, S, Match)``: each match of RE in S, as a list of (start, end) pairs
    (the whole match, then each group); fails if RE is not a regular expression."""
    pattern = _string(args[0], "re_match", span)
    s = _string(args[1], "re_match", span)
    try:
        rx = re.compile(pattern)
    except re.error:
        return
    for m in rx.finditer(s):
        spans = [m.span(0)] + [m.span(g) for g in range(1, (rx.groups or 0) + 1)]
        pairs = make_list(Struct("()", (a, b)) for a, b in spans if a >= 0)
        yield from _unify_once(args[2], pairs, trail)


def rel_term2string(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    return _unify_once(args[1], term_text(resolve(args[0])), trail)


def rel_string2term(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    text = _string(args[0], "string2term", span)
    try:
        value = parse_term(text)
    except EvalError:
        raise EvalError(f"string2term: `{text}` is not a term", span) from None
    return _unify_once(args[1], value, trail)


def parse_term(text: str) -> Term:
    """The term ``text`` writes (variables fresh, named as written; nothing evaluated);
    EvalError if it is not one."""
    from teleor.diagnostics import DiagnosticError
    from teleor.lang.parser import parse_text
    result = parse_text(f"string2term__({text})")
    items = result.program.items
    head = items[0].head if len(items) == 1 and isinstance(items[0], A.RelRule) else None
    if not result.ok or not isinstance(head, A.Call) or len(head.args) != 1:
        raise EvalError(f"`{text}` is not a term")
    names: dict[str, Var] = {}
    try:
        return ast_term(head.args[0], names)
    except DiagnosticError:
        raise EvalError(f"`{text}` is not a term") from None


def ast_term(e: A.Expr, names: dict[str, Var]) -> Term:
    """A term for a parsed expression, without evaluating anything (operators stay terms)."""
    if isinstance(e, A.Var):
        return Var() if e.name == "_" else names.setdefault(e.name, Var(e.name))
    if isinstance(e, A.Atom):
        return Atom(e.name)
    if isinstance(e, (A.Num, A.Str)):
        return e.value
    if isinstance(e, A.Call):
        return Struct(e.name, tuple(ast_term(a, names) for a in e.args))
    if isinstance(e, A.ListExpr):
        tail = ast_term(e.tail, names) if e.tail is not None else NIL
        return make_list([ast_term(a, names) for a in e.items], tail)
    if isinstance(e, A.TupleExpr):
        return Struct("()", tuple(ast_term(a, names) for a in e.items))
    if isinstance(e, A.SetExpr):
        return make_set(ast_term(a, names) for a in e.items)
    if isinstance(e, A.BinOp):
        return Struct(e.op, (ast_term(e.left, names), ast_term(e.right, names)))
    if isinstance(e, A.Neg):
        return Struct("-", (ast_term(e.operand, names),))
    if isinstance(e, A.Handle):
        text = f"{e.name}@{e.host}"
        return Atom(f"{e.thread}:{text}" if e.thread else text)
    raise EvalError(f"`{type(e).__name__}` is not a plain term")


def rel_between(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    lo = B.num(args[0], "the start of between", span)
    hi = B.num(args[1], "the end of between", span)
    for i in range(int(lo), int(hi) + 1):
        yield from _unify_once(args[2], i, trail)


def rel_range(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    """``range(N, Start, End)`` / ``range(N, Start, End, Step)``: Start =< N < End."""
    start = B.num(args[1], "the start of range", span)
    end = B.num(args[2], "the end of range", span)
    step = B.num(args[3], "the step of range", span) if len(args) == 4 else 1
    if type(start) is not int or type(end) is not int or type(step) is not int or step == 0:
        raise EvalError("range needs integers and a step other than 0", span)
    for i in range(start, end, step):
        yield from _unify_once(args[0], i, trail)


def rel_delete(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    items = collection(args[1], "delete", span)
    mark = len(trail)
    kept = []
    for x in items:
        if unify(args[0], x, trail):
            undo(trail, mark)
        else:
            kept.append(x)
    return _unify_once(args[2], make_list(kept), trail)


def rel_copy_term(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    fresh: dict[int, Var] = {}

    def copy(t: Term) -> Term:
        t = deref(t)
        if type(t) is Var:
            return fresh.setdefault(id(t), Var())
        if type(t) is Struct:
            return Struct(t.name, tuple(copy(a) for a in t.args))
        return t
    return _unify_once(args[1], copy(args[0]), trail)


def rel_var(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    if type(deref(args[0])) is Var:
        yield


def rel_term2list(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    t = deref(args[0])
    if type(t) is Struct:
        return _unify_once(args[1], make_list([Atom(t.name), *t.args]), trail)
    if type(t) is not Var:
        return _unify_once(args[1], make_list([t]), trail)
    items = list_items(args[1])
    if not items:
        raise EvalError("term2list needs a term or a list", span)
    head = deref(items[0])
    value = head if len(items) == 1 else Struct(_callable(head, [], span)[0], tuple(items[1:]))
    return _unify_once(t, value, trail)


def rel_in(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    """``X in L``: members of a list, a set, or (singleton strings) of a string."""
    coll = deref(args[1])
    if type(coll) is str:
        for ch in coll:
            yield from _unify_once(args[0], ch, trail)
        return
    items = set_items(coll)
    if items is not None:
        for x in items:
            yield from _unify_once(args[0], x, trail)
        return
    yield from B.rel_member(args, trail, span)


def rel_write_list_to_string(args: Sequence[Term], trail: list[Var],
                             span: Span | None) -> Iterator[None]:
    return _unify_once(args[1], layout_text(args[0], span), trail)


def layout_text(items_term: Term, span: Span | None) -> str:
    """The text ``write_list`` writes for a list of terms and layout terms: ``nl_``,
    ``sp_(N)``, ``q_(S)`` (quoted), ``uq_(A)``, ``wr_(T)``; strings are written unquoted."""
    items = list_items(items_term)
    if items is None:
        raise EvalError(f"write_list needs a list, not `{term_text(items_term)}`", span)
    out = []
    for x in items:
        x = resolve(x)
        if type(x) is Atom and x.name == "nl_":
            out.append("\n")
        elif type(x) is Struct and len(x.args) == 1 and x.name in ("sp_", "q_", "uq_", "wr_"):
            a = deref(x.args[0])
            if x.name == "sp_":
                out.append(" " * int(B.num(a, "sp_", span)))
            elif x.name == "q_":
                out.append(term_text(a))
            elif x.name == "uq_":
                out.append(a.name if type(a) is Atom else _str(a))
            else:
                out.append(term_text(a))
        else:
            out.append(_str(x))
    return "".join(out)


QULOG_RELATIONS: dict[tuple[str, int], B.BuiltinRel] = {
    ("sub_string", 5): rel_sub_string,
    ("re_match", 3): rel_re_match,
    ("term2string", 2): rel_term2string,
    ("string2term", 2): rel_string2term,
    ("between", 3): rel_between,
    ("range", 3): rel_range,
    ("range", 4): rel_range,
    ("delete", 3): rel_delete,
    ("copy_term", 2): rel_copy_term,
    ("var", 1): rel_var,
    ("term2list", 2): rel_term2list,
    ("write_list_to_string", 2): rel_write_list_to_string,
}


# ---------------------------------------------------------------- =? pattern matching
_REGEX_CACHE: dict[str, re.Pattern[str]] = {}


def _regex(text: Term, span: Span | None) -> re.Pattern[str]:
    s = _string(text, "a pattern's regular expression", span)
    rx = _REGEX_CACHE.get(s)
    if rx is None:
        try:
            rx = _REGEX_CACHE[s] = re.compile(s)
        except re.error as err:
            raise EvalError(f"`{s}` is not a regular expression: {err}", span) from None
    return rx


def _fixed_length(tmpl: Any) -> int | None:
    """The length of every list a segment template can match, if it is fixed."""
    n = 0
    t = tmpl
    while True:
        if type(t) is Struct and t.name == CONS and len(t.args) == 2:
            n, t = n + 1, t.args[1]
            continue
        name = getattr(t, "name", None)
        args = getattr(t, "args", None)
        if name == CONS and args is not None and len(args) == 2:
            n, t = n + 1, args[1]
            continue
        return n if t is NIL else None


def pattern_goal(db: "Database", c: A.PatternMatch, scope: "Scope") -> "Goal":
    from teleor.logic.compile import build
    subject = db.term(c.subject, scope)
    segs = [(db.term(s.term, scope),
             db.term(s.regex, scope) if s.regex is not None else None,
             db.goal(s.test, scope) if s.test is not None else None,
             None if c.op == "++" else _fixed_length(db.term(s.term, scope)))
            for s in c.segments]
    strings = c.op == "++"
    span = c.span
    last = len(segs) - 1

    def goal(frame: list[Any], ctx: "Context") -> Iterator[None]:
        value = resolve(build(subject, frame, ctx))
        if strings:
            if type(value) is not str:
                raise EvalError(f"`=? ... ++ ...` splits a string, not `{term_text(value)}`",
                                span)
            whole: Any = value
        else:
            whole = list_items(value)
            if whole is None or not is_ground(value):
                raise EvalError(f"`=? ... <> ...` splits a ground list, not "
                                f"`{term_text(value)}`", span)
        n = len(whole)
        trail = ctx.trail

        def split(i: int, start: int) -> Iterator[None]:
            tmpl, rx, test, fixed = segs[i]
            if rx is not None:
                m = _regex(build(rx, frame, ctx), span).match(whole, start)
                ends: Iterable[int] = [m.end()] if m is not None and (
                    i < last or m.end() == n) else []
            elif i == last:
                ends = [n] if fixed is None or start + fixed == n else []
            elif fixed is not None:
                ends = [start + fixed] if start + fixed <= n else []
            else:
                ends = range(start, n + 1)
            for end in ends:
                piece = whole[start:end] if strings else make_list(whole[start:end])
                mark = len(trail)
                if unify(build(tmpl, frame, ctx), piece, trail):
                    if test is None:
                        if i == last:
                            yield
                        else:
                            yield from split(i + 1, end)
                    else:
                        for _ in test(frame, ctx):
                            if i == last:
                                yield
                            else:
                                yield from split(i + 1, end)
                undo(trail, mark)
        yield from split(0, 0)
    return goal


def one_sided(a: Term, b: Term, trail: list[Var]) -> bool:
    """``A =@ B``: unify, binding variables of A only (B is left unchanged)."""
    before = {id(v) for v in _vars(b)}
    mark = len(trail)
    if not unify(a, b, trail):
        return False
    if any(id(v) in before for v in trail[mark:]):
        undo(trail, mark)
        return False
    return True


def _vars(t: Term) -> list[Var]:
    out = []
    stack = [t]
    while stack:
        x = deref(stack.pop())
        if type(x) is Var:
            out.append(x)
        elif type(x) is Struct:
            stack.extend(x.args)
    return out


# ---------------------------------------------------------------- query_at, in process
RemoteAnswers = Callable[[A.Cond, "int | None"], list[dict[str, Term]]]
REMOTE_AGENTS: dict[str, RemoteAnswers] = {}
"""Agents of this process that answer ``query_at``, by handle (``name@host``)."""


def serve_queries(handle: str, db: "Database", facts: Callable[[], Any]) -> None:
    """Let ``Cond query_at handle`` be answered by ``db`` against ``facts()`` (a snapshot
    of that agent's beliefs, taken when the query comes)."""
    from teleor.logic.solve import Query

    def answer(cond: A.Cond, limit: int | None) -> list[dict[str, Term]]:
        snap = facts()
        q = Query(db, cond)
        return [dict(a.bindings) for a in q.answers(snap, getattr(snap, "globals", None),
                                                    limit=limit)]
    REMOTE_AGENTS[handle] = answer


def stop_serving(handle: str) -> None:
    REMOTE_AGENTS.pop(handle, None)


def query_at_goal(db: "Database", c: A.QueryAt, scope: "Scope") -> "Goal":
    """``Cond query_at Agent``: the answers of Cond from another agent of this process
    (one registered with :func:`serve_queries`); an agent elsewhere needs the messaging
    transport, and asking one is an error naming it."""
    from teleor.logic.compile import build
    to = db.term(c.to, scope)
    names = ([v.name for v, _ in c.vars] if c.vars else
             sorted({v.name for v in A.variables(c.cond, own_scopes=True) if v.name != "_"}))
    slots = [(n, scope.slot(n)) for n in names]
    count = db.term(c.count, scope) if c.count is not None else None
    span = c.span
    cond = c.cond

    def goal(frame: list[Any], ctx: "Context") -> Iterator[None]:
        handle = term_text(resolve(build(to, frame, ctx)))
        ask = REMOTE_AGENTS.get(handle)
        if ask is None:
            raise EvalError(f"`query_at {handle}`: no agent {handle} answers queries in this "
                            "process (`teleor agent` over MQTT carries messages, not queries: ask with a "
                            "message and answer in its handler)", span)
        limit = None
        if count is not None:
            n = deref(build(count, frame, ctx))
            limit = n if type(n) is int else None
        for answer in ask(cond, limit):
            mark = len(ctx.trail)
            if all(n not in answer or unify(build(s, frame, ctx), answer[n], ctx.trail)
                   for n, s in slots):
                yield
            undo(ctx.trail, mark)
    return goal
