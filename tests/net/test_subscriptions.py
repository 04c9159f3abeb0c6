"""Pedro subscriptions (teleor/runtime/subscriptions.py) and the built-ins subscribe/2 and
unsubscribe/1: what Pedro takes, what a publication reaches (over MQTT the agent decides:
the same answers as the Pedro server's, which a test below asks), the numbering, and the
built-ins in a running program."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleor.logic import prolog_text as P
from teleor.logic.terms import Atom, Struct, term_text
from teleor.net.wire import bare_parser
from teleor.runtime.subscriptions import (SubscriptionError, Subscriptions,
                                          parse_subscription)
from tests.needs import needs
from tests.net.pedro_router import PEDRO_MISSING, PedroProc, pedro_binary

# (subscription, message, reaches?)
CASES = [
    ("temperature(kitchen, T) :: T > 30", "temperature(kitchen, 31)", True),
    ("temperature(kitchen, T) :: T > 30", "temperature(kitchen, 29)", False),
    ("temperature(kitchen, T) :: T > 30", "temperature(hall, 40)", False),
    ("temperature(kitchen, T) :: T > 30", "temperature(kitchen, hot)", False),  # type error
    ("news(weather, _)", "news(weather, 3)", True),
    ("news(weather, _)", "news(sport, 3)", False),
    ("f(X) :: member(X, [1, 2, 3])", "f(2)", True),
    ("f(X) :: member(X, [1, 2, 3])", "f(4)", False),
    ("g(L) :: split(L, [A|_], _), A = a", "g([a, b])", True),
    ("g(L) :: split(L, [A|_], _), A = a", "g([b])", False),
    ("h(X) :: (X > 3 -> true ; X = 0)", "h(5)", True),
    ("h(X) :: (X > 3 -> true ; X = 0)", "h(0)", True),
    ("h(X) :: (X > 3 -> true ; X = 0)", "h(2)", False),
    ("k(S) :: splitstring(S, _, R), splitstring(R, \"lo\", _)", "k(\"hello\")", True),
    ("k(S) :: splitstring(S, _, R), splitstring(R, \"lo\", _)", "k(\"help\")", False),
    ("p(X) :: not(X = 1)", "p(1)", False),
    ("p(X) :: not(X = 1)", "p(2)", True),
    ("n(X) :: not(X = 1), X > 5", "n(2)", False),     # the Pedro server hangs on this
    ("n(X) :: not(X = 1), X > 5", "n(7)", True),      # as written: it gets once(not(...))
    ("q(X, Y) :: Y is X * 2 + 1", "q(3, 7)", True),
    ("q(X, Y) :: Y is X * 2 + 1", "q(3, 8)", False),
    ("m(X, Y) :: Y is X mod 3", "m(-7, -1)", True),         # C's remainder
    ("m(X, Y) :: Y is X // 2", "m(-7, -3)", True),          # toward zero
    ("m(X, Y) :: Y is X / 2", "m(7, 3.5)", True),
    ("m(X, Y) :: Y is X // 2", "m(7.0, 3)", False),         # // of a float: no
    ("r(X) :: number(X) ; atom(X)", "r(abc)", True),
    ("r(X) :: number(X) ; atom(X)", "r(\"abc\")", False),
    ("s(X) :: string(X), once(member(Y, [1, 2])), Y = 1", "s(\"x\")", True),
    ("t(X, X)", "t(a, a)", True),
    ("t(X, X)", "t(a, b)", False),
    ("u(X) :: list(X)", "u([])", True),
    ("u(X) :: list(X)", "u(nil)", False),
    ("w(X) :: X >= pi", "w(3.5)", True),
    ("w(X) :: abs(X) =< 2, X < 0", "w(-2)", True),
    ("v(A) :: A = bob @ lab", "v(bob @ lab)", True),
    ("v(A) :: A = bob @ lab", "v(bob @ home)", False),
    ("z()", "z()", True),
    ("Any", "anything(at, all)", True),
]


@pytest.mark.parametrize("sub,msg,reaches", CASES)
def test_what_a_publication_reaches(sub: str, msg: str, reaches: bool) -> None:
    subs = Subscriptions()
    sid = subs.add(sub)
    assert sid == 1, subs.refused
    m = P.from_wire(P.read(msg))
    assert subs.matching(m) == ([1] if reaches else [])
    assert subs.matching(m) == ([1] if reaches else [])   # no binding is left behind


@pytest.mark.parametrize("text,why", [
    ("news(X) :: frob(X)", "`frob/1` is not a condition Pedro knows"),
    ("news(X) :: X", "not a condition"),
    ("news(X) :: (X > 1 -> true)", "needs an else part"),
    ("news(X :: true", "not a term"),
    ("42", "is not a term a message can be"),
    ("\"s\"", "is not a term a message can be"),
])
def test_what_pedro_would_not_take_is_refused_with_a_reason(text: str, why: str) -> None:
    with pytest.raises(SubscriptionError, match=why.replace("(", r"\(").replace(")", r"\)")):
        parse_subscription(text)
    subs = Subscriptions()
    assert subs.add(text) == 0
    assert why.split("`")[-1].strip() in subs.refused[0] or why in subs.refused[0]


def test_numbering_listeners_and_removal() -> None:
    subs = Subscriptions()
    heard: list[tuple[str, int]] = []
    subs.listeners.append(lambda what, s: heard.append((what, s.id)))
    assert [subs.add("a(X)"), subs.add("b :: fail"), subs.add("c(1)")] == [1, 2, 3]
    assert subs.add("nonsense(") == 0
    assert subs.remove(2) and not subs.remove(2) and not subs.remove(99)
    assert heard == [("add", 1), ("add", 2), ("add", 3), ("remove", 2)]
    assert [s.id for s in subs.current()] == [1, 3]
    assert subs.add("d") == 4                    # numbers are not used again
    assert subs.get(1) is not None and subs.get(1).wire() == ("a(X)", "true")  # type: ignore[union-attr]


def test_subscribe_and_unsubscribe_in_a_program(tmp_path: Path) -> None:
    from teleor.lang.parser import parse
    from teleor.runtime.driver import Driver
    from teleor.runtime.evaluator import Program
    from teleor.runtime.trace import ListSink
    prog = Program(parse("""
def message ::= sub(string) | unsub(nat)
dyn got(nat)
handle_message(sub(S), _) ~> subscribe(S, ID) ; remember([got(ID)])
handle_message(unsub(ID), _) ~> unsubscribe(ID)
""", "<t>"))
    sink = ListSink()
    d = Driver(prog, [], sink)
    subs = d.agent.threads.subscriptions
    d.message(Struct("sub", ("news(X) :: X > 2",)), Atom("a@b"), 0.0)
    d.message(Struct("sub", ("news(X) :: bogus(X)",)), Atom("a@b"), 0.1)
    d.message(Struct("sub", ("other(_)",)), Atom("a@b"), 0.2)
    assert [s.id for s in subs.current()] == [1, 2]
    d.message(Struct("unsub", (1,)), Atom("a@b"), 0.3)
    d.message(Struct("unsub", (7,)), Atom("a@b"), 0.4)      # none of that number: nothing
    assert [s.text for s in subs.current()] == ["other(_)"]
    hooks = [e for e in sink.events if e["event"] == "hook"]
    assert [h["remember"] for h in hooks][:3] == [["got(1)"], ["got(0)"], ["got(2)"]]
    notes = [e["note"] for e in sink.events if e["event"] == "note"]
    assert any("bogus/1" in n and "its number is 0" in n for n in notes), notes


def test_the_builtins_are_declared_as_in_teleor1() -> None:
    """builtin_decls.qlg: act subscribe(!string, ?nat), act unsubscribe(ID:!nat)."""
    from teleor.lang.printer import Printer
    from teleor.model import BUILTINS
    sub = BUILTINS.decl(("subscribe", 2))
    unsub = BUILTINS.decl(("unsubscribe", 1))
    assert sub is not None and unsub is not None
    pr = Printer("teleor1")
    assert pr.params(sub.params or ()) == "Subscription: !string, ID: ?nat"
    assert pr.params(unsub.params or ()) == "ID: !nat"
    assert sub.kind == unsub.kind == "act"


def test_the_pedro_server_answers_as_the_agent_does(tmp_path: Path) -> None:
    """Each case as a real Pedro subscription: the router delivers a notification exactly
    when teleor's own matching (the MQTT transport's) says it reaches the subscription.
    Each is subscribed after the one before was removed (the cases with `->` follow each
    other: the server crashes on that unless the condition is written round it)."""
    needs(pedro_binary() is not None, PEDRO_MISSING)
    from tests.net.test_prolog_text import _lines, _pedro_echo
    r = PedroProc(tmp_path).start()
    try:
        ack, data = _pedro_echo(r.port)
        for i, (sub, msg, reaches) in enumerate(CASES, 1):
            s = Subscriptions()
            s.add(sub)
            head, cond = s.current()[0].wire()
            data.sendall(f"subscribe({head}, ({cond}), {i})\n".encode())
            pid = _lines(ack, 1)[0]
            assert pid != "0", (sub, head, cond)
            data.sendall((P.write(P.from_wire(P.read(msg))) + "\n").encode())
            assert _lines(ack, 1) == ["1"], msg
            data.sendall(f"unsubscribe({pid})\n".encode())
            assert _lines(ack, 1) == [pid]
            # the notification (if any) came before the unsubscription's ack
            data.settimeout(0.3)
            got: list[str] = []
            try:
                got = data.recv(65536).decode().splitlines()
            except TimeoutError:
                pass
            assert bool(got) == reaches, (sub, msg, got)
            if got:
                assert got[0].startswith(f"{i} ")
        ack.close()
        data.close()
    finally:
        r.stop()
    assert term_text(bare_parser()("ok")) == "ok"
