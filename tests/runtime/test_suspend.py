"""Action sequences that wait between rounds (wait, thread_sleep, receive, wait_case):
the sequence is suspended, the agent goes on with its rounds and tasks, and the sequence
resumes when its condition holds, its time has passed or a message comes."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleor.facts import term_of
from teleor.lang import consult
from teleor.lang.parser import parse_query, parse_text
from teleor.logic.terms import Atom, Term, term_text
from teleor.runtime import sequences
from teleor.runtime.evaluator import Program
from teleor.runtime.replay import AgentReplay, Replay, ScriptLine
from teleor.runtime.trace import ListSink

CORPUS = Path(__file__).parent.parent / "corpus"


def clerk() -> Program:
    result = consult.load_file(str(CORPUS / "waiting.qlg"))
    assert result.ok
    return Program(result.program)


def t(p: Program, text: str) -> Term:
    return term_of(parse_query(text), p.db)  # type: ignore[arg-type]


def ledger(store: object) -> list[str]:
    return [term_text(f) for f in store.snapshot().all_facts()  # type: ignore[attr-defined]
            if term_text(f).startswith("ledger(")]


def actions(sink: ListSink) -> list[tuple[float, list[str]]]:
    return [(e["time"], e["actions"]) for e in sink.events if e["event"] == "round"]


def test_a_waiting_sequence_resumes_while_the_task_goes_on() -> None:
    p = clerk()
    sink = ListSink()
    r = Replay(p, t(p, "clerk()"), sink)
    r.feed(ScriptLine(1, 0.0, "percepts", []))
    assert ledger(r.agent.store) == [] and len(r.task.threads.suspended) == 1   # wait(arrived(P))
    r.feed(ScriptLine(2, 1.0, "delta", [t(p, "arrived(box)")]))
    # the task fired its next rule at once, and the sequence went on to thread_sleep(2)
    assert ledger(r.agent.store) == ["ledger(got(box))"]
    assert r.wakeup == pytest.approx(3.0)           # the sleep's end is a timer round
    r.feed(ScriptLine(3, 2.5, "time"))
    assert ledger(r.agent.store) == ["ledger(got(box))"]  # still asleep
    r.feed(ScriptLine(4, 3.5, "time"))             # the timer at 3.0 woke it: now receive
    assert ledger(r.agent.store) == ["ledger(got(box))", "ledger(slept(box))"]
    # a message handle_message accepts is not for receive; the next one is
    r.feed(ScriptLine(5, 4.0, "message", message=t(p, "hello()"), sender=Atom("ann")))
    assert len(r.task.threads.suspended) == 1
    r.feed(ScriptLine(6, 4.5, "message", message=t(p, "pay(0)"), sender=Atom("bob")))
    assert [term_text(m) for m, _ in r.task.threads.mailbox] == ["pay(0)"]  # the test fails
    r.feed(ScriptLine(7, 5.0, "message", message=t(p, "pay(7)"), sender=Atom("bob")))
    assert ledger(r.agent.store)[-2:] == ["ledger(paid(bob, 7))", "ledger(closed())"]
    assert r.agent.store.snapshot().globals["served"] == 7
    assert r.task.threads.suspended == [] and [term_text(m) for m, _ in
                                               r.task.threads.mailbox] == ["pay(0)"]
    acts = actions(sink)
    assert acts[0][1] == ["idle()"] and ["ring(box)"] in [a for _, a in acts]
    assert acts[-1][1] == []                       # ledger(closed()): the goal rule
    notes = [e["note"] for e in sink.events if e["event"] == "note"]
    assert any("pay(0)" in n and "waits for a receive" in n for n in notes)


def test_a_receive_timeout_runs_when_its_time_has_passed() -> None:
    p = clerk()
    r = Replay(p, t(p, "clerk()"), ListSink())
    r.feed(ScriptLine(1, 0.0, "percepts", [t(p, "arrived(crate)")]))
    # the guard `arrived(P)` fires ring(crate); the ++ of `true` never ran
    assert r.task.threads.suspended == []
    r2 = Replay(p, t(p, "clerk()"), ListSink())
    r2.feed(ScriptLine(1, 0.0, "percepts", []))
    r2.feed(ScriptLine(2, 1.0, "delta", [t(p, "arrived(crate)")]))
    r2.finish(until=4.0)                          # slept at 3.0; receive waits to 8.0
    assert ledger(r2.agent.store)[-1] == "ledger(slept(crate))"
    r2.finish(until=7.9)
    assert ledger(r2.agent.store)[-1] == "ledger(slept(crate))"
    r2.finish(until=9.0)
    assert ledger(r2.agent.store)[-2:] == ["ledger(unpaid(crate))", "ledger(closed())"]


AGENT = """
dyn go(), seen(atom), done(atom)
tel_action tick(atom)
tel_start worker(atom)
worker(W) {
  done(W) ~> ()
  true ~> tick(W) ++ {wait(go()) ; remember([seen(W)]) ; wait_case {
      seen(other) & seen(W) ~> remember([done(W)])
      timeout 1 ~> remember([done(W), seen(late)])
  }}
}
act handle_message(!term, !agent_handle)
handle_message(start(), _) ~> remember([go()])
"""


def test_suspended_sequences_of_several_tasks_resume_under_the_agent() -> None:
    res = parse_text(AGENT)
    assert res.ok, [d.message for d in res.diagnostics]
    p = Program(res.program)
    sink = ListSink()
    r = AgentReplay(p, [("a", t(p, "worker(other)")), ("b", t(p, "worker(me)"))], sink)
    r.feed(ScriptLine(1, 0.0, "percepts", []))
    assert len(r.agent.threads.suspended) == 2
    r.feed(ScriptLine(2, 1.0, "message", message=t(p, "start()"), sender=Atom("boss")))
    facts = sorted(term_text(f) for f in r.agent.store.snapshot().all_facts()
                   if term_text(f).split("(")[0] in ("seen", "done"))
    assert facts == ["done(me)", "done(other)", "seen(me)", "seen(other)"]
    assert r.agent.threads.suspended == []
    ticks = [e["actions"] for e in sink.events if e["event"] == "round" and e["actions"]]
    assert ["tick(other)"] in ticks and ["tick(me)"] in ticks


def test_without_an_agent_a_wait_is_still_a_would_block_error() -> None:
    from teleor.runtime.evaluator import TaskError, run_action
    p = clerk()
    prog = parse_text("act nap()\nnap() ~> thread_sleep(1)\n").program
    with pytest.raises(TaskError) as err:
        run_action(Program(prog), Atom("nap"), {}, {})
    assert err.value.code == "would-block" and "thread_sleep(1)" in err.value.message
    assert p is not None


def test_the_number_of_suspended_sequences_is_bounded() -> None:
    from teleor.runtime.evaluator import TaskError, run_action
    prog = Program(parse_text("dyn never()\nact hang()\nhang() ~> wait(never())\n").program)
    threads = sequences.ActionThreads()
    for _ in range(sequences.MAX_SUSPENDED):
        run_action(prog, Atom("hang"), {}, {}, threads=threads)
    with pytest.raises(TaskError) as err:
        run_action(prog, Atom("hang"), {}, {}, threads=threads)
    assert err.value.code == "too-many-suspended"
    assert len(threads.suspended) == sequences.MAX_SUSPENDED


def test_the_mailbox_keeps_arrival_order_and_is_bounded() -> None:
    threads = sequences.ActionThreads()
    for i in range(sequences.MAX_MAILBOX):
        assert sequences.post(threads, Atom(f"m{i}"), Atom("x")) is None
    note = sequences.post(threads, Atom("last"), Atom("x"))
    assert note is not None and "m0" in note
    assert term_text(threads.mailbox[0][0]) == "m1" and term_text(threads.mailbox[-1][0]) == "last"


SERVER = """
dyn asked(term), flag()
tel_action serve()
tel_start server()
server() {
  asked(stop()) ~> ()
  true ~> serve() ++ {
      repeat {Q from Who ; remember([asked(Q)]) ; answer(Q) to Who} until asked(stop())
  }
}
act handle_message(!term, !agent_handle)
handle_message(ping(), From) ~> pong() to From
"""


def replay(text: str, call: str) -> tuple[Program, Replay, ListSink]:
    res = parse_text(text)
    assert res.ok, [d.message for d in res.diagnostics]
    p = Program(res.program)
    sink = ListSink()
    return p, Replay(p, t(p, call), sink), sink


def test_a_server_loop_takes_each_message_as_it_comes() -> None:
    p, r, sink = replay(SERVER, "server()")
    r.feed(ScriptLine(1, 0.0, "percepts", []))
    for i, (msg, who) in enumerate([("q(1)", "ann"), ("ping()", "bob"), ("q(2)", "cat"),
                                    ("stop()", "ann")]):
        r.feed(ScriptLine(2 + i, 1.0 + i, "message", message=t(p, msg), sender=Atom(who)))
    sent = [(term_text(m.message), term_text(m.to)) for m in r.router.sent]  # type: ignore[attr-defined]
    assert sent == [("answer(q(1))", "ann"), ("pong()", "bob"), ("answer(q(2))", "cat"),
                    ("answer(stop())", "ann")]
    assert r.task.threads.suspended == [] and r.task.threads.mailbox == []
    assert [e["actions"] for e in sink.events if e["event"] == "round"][-1] == []


UPDATES = """
dyn job(atom), did(atom), flag()
tel_action work()
tel_start boss()
boss() {
  did(_) ~> ()
  true ~> work() ++ {
      remember([job(a), job(b)]) ;
      forget([job(a)]) ;
      case {
        job(a) ~> remember([did(wrong)])
        job(b) ~> remember([did(right)])
      } ;
      try { remember([flag()]) ; raise(oops()) } except { oops() ~> {} } ;
      case { flag() ~> remember([did(flag_kept)])  true ~> {} }
  }
}
"""


def test_a_sequence_sees_its_own_updates_and_the_store_ends_as_it_saw() -> None:
    p, r, _ = replay(UPDATES, "boss()")
    r.feed(ScriptLine(1, 0.0, "percepts", []))
    got = sorted(term_text(f) for f in r.agent.store.snapshot().all_facts()
                 if term_text(f).split("(")[0] in ("job", "did", "flag"))
    # job(a) was remembered then forgotten (not left in the store); the try undid flag()
    assert got == ["did(right)", "job(b)"]


FAULTY = """
dyn go()
tel_action idle()
tel_start t()
t() {
  true ~> idle() ++ {wait(go()) ; ?(false)}
}
"""


def test_a_resumed_sequence_that_faults_fails_its_task_with_a_readable_error() -> None:
    p, r, sink = replay(FAULTY, "t()")
    r.feed(ScriptLine(1, 0.0, "percepts", []))
    assert r.task.failed is None
    r.feed(ScriptLine(2, 1.0, "delta", [t(p, "go()")]))
    assert r.task.failed is not None and r.task.failed.code == "action-failure"


def test_a_sequence_waits_across_a_try_and_its_handler_runs_after_the_wait() -> None:
    text = """
dyn go(), seen(term)
tel_action idle()
tel_start t()
t() {
  seen(_) ~> ()
  true ~> idle() ++ {try {wait(go()) ; raise(late())} except {late() ~> remember([seen(late)])}}
}
"""
    p, r, _ = replay(text, "t()")
    r.feed(ScriptLine(1, 0.0, "percepts", []))
    r.feed(ScriptLine(2, 1.0, "delta", [t(p, "go()")]))
    assert [term_text(f) for f in r.agent.store.snapshot().all_facts()
            if term_text(f).startswith("seen(")] == ["seen(late)"]


def test_teleor_trace_shows_the_clerk_waiting_sleeping_and_paid(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from teleor import cli
    script = tmp_path / "shop.jsonl"
    script.write_text('{"t": 0, "percepts": []}\n{"t": 1, "add": ["arrived(box)"]}\n'
                      '{"t": 4, "message": "pay(7)", "from": "bob"}\n')
    code = cli.main(["trace", str(CORPUS / "waiting.qlg"), "--task", "clerk()",
                     "--percepts", str(script)])
    out = capsys.readouterr().out
    assert code == 0, out
    lines = [ln.split() for ln in out.splitlines()]
    assert ["1.00s", "clerk()#2", "stop(idle())", "start(ring(box))", "remember",
            "ledger(got(box))"] in lines
    assert ["3.00s", "clerk()#2", "remember", "ledger(slept(box))"] in lines
    assert any(ln[:3] == ["4.00s", "hook", "receive"] and "ledger(closed())" in ln
               for ln in lines)


def test_killing_a_task_drops_its_suspended_sequence_with_a_note() -> None:
    res = parse_text(AGENT)
    p = Program(res.program)
    sink = ListSink()
    r = AgentReplay(p, [("a", t(p, "worker(other)")), ("b", t(p, "worker(me)"))], sink)
    r.feed(ScriptLine(1, 0.0, "percepts", []))
    r.agent.kill_task("a")
    assert len(r.agent.threads.suspended) == 1
    r.feed(ScriptLine(2, 0.5, "time"))
    notes = [e["note"] for e in sink.events if e["event"] == "note"]
    assert any("worker(other)" in n and "dropped" in n for n in notes)


def test_a_handler_s_sequence_that_faults_after_waiting_is_a_note() -> None:
    text = """
dyn ready()
tel_action idle()
tel_start t()
t() {
  true ~> idle()
}
act handle_message(!term, !agent_handle)
handle_message(go(), _) ~> wait(ready()) ; ?(false)
"""
    p, r, sink = replay(text, "t()")
    r.feed(ScriptLine(1, 0.0, "percepts", []))
    r.feed(ScriptLine(2, 1.0, "message", message=t(p, "go()"), sender=Atom("ann")))
    assert len(r.task.threads.suspended) == 1
    r.feed(ScriptLine(3, 2.0, "delta", [t(p, "ready()")]))
    assert r.task.failed is None and r.task.threads.suspended == []
    notes = [e["note"] for e in sink.events if e["event"] == "note"]
    assert any(n.startswith("handle_message(go(), ann), resumed after wait(...), failed: "
                            "[action-failure]") for n in notes), notes


def test_in_the_shell_a_wait_is_a_readable_would_block_error_and_updates_are_seen() -> None:
    import io

    from teleor.shell import Shell
    out = io.StringIO()
    sh = Shell(out)
    assert sh.load(str(CORPUS / "waiting.qlg"))
    sh.run(iter(["do thread_sleep(1)", "do wait(arrived(box))",
                 'do remember([arrived(box)]) ; wait(arrived(P)) ; write_list(["got ", P, nl_])',
                 "arrived(X)"]))
    got = out.getvalue().splitlines()[1:]
    assert got[0].startswith("error: thread_sleep(1): it would have to wait")
    assert got[1].startswith("error: wait(...): it would have to wait")
    # the sequence sees its own remember: its wait goes on at once
    assert got[2:] == ["got box", "X = box"]
