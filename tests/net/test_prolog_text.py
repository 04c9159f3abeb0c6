"""Pedro's term syntax (teleor/logic/prolog_text.py): what TeleoR 1.0 and the Pedro server
write is read, what teleor writes reads back the same, and the real server takes it."""

from __future__ import annotations

import random
import socket
import time
from pathlib import Path

import pytest

from teleor.logic import prolog_text as P
from teleor.logic.terms import NIL, Atom, Struct, Term, make_list, term_text
from tests.needs import needs
from tests.net.pedro_router import PEDRO_MISSING, PedroProc, pedro_binary


def wire(text: str) -> str:
    return term_text(P.from_wire(P.read(text)))


@pytest.mark.parametrize("text,expect", [
    # what TeleoR 1.0 (Qu-Prolog) sends, as the router forwards it
    ("p2pmsg(robo @ '192.0.2.2', eval_handler_ : agent @ '192.0.2.2', actions(t1, []))",
     "p2pmsg(robo@192.0.2.2, eval_handler_:agent@192.0.2.2, actions(t1, []))"),
    ("p2pmsg(robo @ '192.0.2.2', percepts : agent @ '192.0.2.2', initialise_)",
     "p2pmsg(robo@192.0.2.2, percepts:agent@192.0.2.2, initialise_)"),
    ("actions(t1, [go('$none_'), move(-1.5), turn(left, 2)])",
     "actions(t1, [go(), move(-1.5), turn(left, 2)])"),
    # what the authors' simulators send
    ("[r_(holding(arm1, 3)), f_(on_table(3, table1)), fa_(on(_, _))]",
     "[r_(holding(arm1, 3)), f_(on_table(3, table1)), fa_(on(V, V))]"),
    ("u_(see_at(!(r1), bottle, 12, left))", "u_(see_at('!'(r1), bottle, 12, left))"),
    # QuLog values: tuples, sets, strings, quoted atoms, operators as plain terms
    ("f((a, b, c), {}((x, y)), \"say \\\"hi\\\"\\n\", 'Big one', [a|T])",
     "f((a, b, c), {x, y}, \"say \\\"hi\\\"\\n\", 'Big one', [a, ..V])"),
    ("X is A + - B + C * D", "is(V, '+'('+'(V, '-'(V)), '*'(V, V)))"),
    ("f(- 3, -3, 2 - 3, 1.5e-07, 12)", "f(-3, -3, '-'(2, 3), 1.5e-07, 12)"),
    ("a :- b.", None),
])
def test_reads_what_pedro_and_teleor1_write(text: str, expect: str | None) -> None:
    if expect is None:
        with pytest.raises(P.PrologSyntaxError):
            P.read(text)
        return
    import re
    assert re.sub(r"_G[0-9]+", "V", wire(text)) == expect


@pytest.mark.parametrize("text", ["f(a", "f(a))", "[a, b", "'unterminated", "f(a) g(b)",
                                  "\"bad \\q escape\"", "f(,)", "p2pmsg(a @, b)", ""])
def test_malformed_text_is_a_syntax_error_with_a_position(text: str) -> None:
    with pytest.raises(P.PrologSyntaxError) as err:
        P.read(text)
    assert "at character" in str(err.value)


def test_deep_nesting_is_refused_not_a_recursion_error() -> None:
    deep = "f(" * 5000 + "a" + ")" * 5000
    with pytest.raises(P.PrologSyntaxError, match="nests more than"):
        P.read(deep)
    with pytest.raises(P.PrologSyntaxError):
        P.read("[" * 5000 + "]" * 5000)
    chain = " , ".join(["a"] * 150)       # an operator chain within the limit reads
    assert P.read(f"({chain})")


def _random_term(rng: random.Random, depth: int = 0) -> Term:
    k = rng.randrange(9 if depth < 4 else 5)
    if k == 0:
        return rng.randrange(-10**6, 10**6)
    if k == 1:
        return rng.choice([0.5, -2.25, 1e-07, 3.0e20, 12.0])
    if k == 2:
        return rng.choice(["", "hello world", "quote \" and \\ and\nnewline", "ünïcode"])
    if k == 3:
        return Atom(rng.choice(["a", "b_c", "Upper", "with space", "[]", "it's", "x@lab",
                                "t1:bob@192.0.2.2", "mod", "{}", "hé"]))
    if k == 4:
        return NIL
    if k == 5:
        return make_list([_random_term(rng, depth + 1) for _ in range(rng.randrange(4))])
    if k == 6:      # (a, (b, c)) is Prolog's (a, b, c): a tuple never ends in a tuple here
        items = [_random_term(rng, depth + 1) for _ in range(rng.randrange(2, 4))]
        if isinstance(items[-1], Struct) and items[-1].name == "()":
            items[-1] = Atom("end")
        return Struct("()", tuple(items))
    if k == 7:
        return Struct(rng.choice(["f", "g", "-", "=", "Odd Name"]), ())
    return Struct(rng.choice(["f", "actions", "on", "-", "=<", "a_b"]),
                  tuple(_random_term(rng, depth + 1) for _ in range(rng.randrange(1, 4))))


def test_what_teleor_writes_reads_back_the_same() -> None:
    rng = random.Random(7)
    for _ in range(2000):
        t = _random_term(rng)
        text = P.write(t)
        assert "\n" not in text
        back = P.from_wire(P.read(text))
        assert term_text(back) == term_text(t), text


def test_values_pedro_cannot_carry_are_refused() -> None:
    for bad in (float("inf"), float("nan")):
        with pytest.raises(P.NotWritable):
            P.write(Struct("f", (bad,)))


def _pedro_echo(port: int) -> tuple[socket.socket, socket.socket]:
    info = socket.create_connection(("127.0.0.1", port))
    host, ack_port, data_port = info.recv(200).decode().split()
    info.close()
    ack = socket.create_connection((host, int(ack_port)))
    cid = ack.recv(64)
    data = socket.create_connection((host, int(data_port)))
    data.sendall(cid)
    assert data.recv(16) == b"ok\n"
    return ack, data


def _lines(s: socket.socket, n: int, timeout: float = 5.0) -> list[str]:
    s.settimeout(timeout)
    buf = b""
    while buf.count(b"\n") < n:
        chunk = s.recv(65536)
        if not chunk:
            break
        buf += chunk
    return buf.decode().splitlines()


def test_the_pedro_server_takes_what_teleor_writes(tmp_path: Path) -> None:
    """Each term written is a notification the real server parses (ack 1) and forwards to a
    subscription to everything; read back, it is the term written."""
    needs(pedro_binary() is not None, PEDRO_MISSING)
    r = PedroProc(tmp_path).start()
    try:
        ack, data = _pedro_echo(r.port)
        data.sendall(b"subscribe(X, true, 7)\n")
        assert _lines(ack, 1) == ["1"]
        rng = random.Random(11)
        # a notification is a compound term (the server refuses lists, though its manual
        # allows them, and lone operator atoms)
        terms = [t for t in (_random_term(rng) for _ in range(400))
                 if isinstance(t, Struct) and t.name != "."]
        sent = [P.write(t) for t in terms]
        # the server reads up to 1,023 bytes a line (its default size)
        sent = [s for s in sent if len(s) < 1000]
        acks = []
        for s in sent:      # one at a time: the server reads no further after a refusal
            data.sendall((s + "\n").encode())
            acks += _lines(ack, 1)
        refused = [s for s, a in zip(sent, acks) if a != "1"]
        # graphic atoms that are Pedro's operators cannot stand alone as arguments there
        assert all(any(op in s for op in ("'-'", "'='", "-(", "'=<'", "=<(", "=(")) for s in refused), refused
        got = _lines(data, len(sent) - len(refused))
        taken = [s for s, a in zip(sent, acks) if a == "1"]
        assert len(taken) >= len(sent) * 2 // 3
        for line, s in zip(got, taken):
            rock, _, text = line.partition(" ")
            assert rock == "7"
            assert term_text(P.from_wire(P.read(text))) == term_text(P.from_wire(P.read(s)))
        ack.close()
        data.close()
    finally:
        r.stop()
    time.sleep(0.1)
