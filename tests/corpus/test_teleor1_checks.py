"""TeleoR 1.0 programs checked as TeleoR 1.0 checks them (issue 30, rules 10-16).

``teleor1_checks/*.qlg`` are realistic programs, each one consulted by TeleoR 1.0 itself
(the oracle test below asks it): each must parse, print in both spellings and read back,
check with no error (``teleor check`` exits 0 without ``--strict``; warnings allowed), and
run as asserted here.  ``teleor1_checks/slips/*.qlg`` are the same constructs with one slip
each, which TeleoR 1.0 refuses: ``teleor check`` must report an error on every line marked
``% E: code``, and on no other line.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path
from typing import Iterator, cast

import pytest

from teleor.check import check_program
from teleor.cli import main as teleor_main
from teleor.lang import ast as A
from teleor.lang import consult, parser, printer
from teleor.lang.parser import parse_query
from teleor.logic.builtins import EvalError
from teleor.logic.ground import term_of
from teleor.logic.meta import HASH_TABLES
from teleor.logic.terms import Atom, Term, term_text
from teleor.runtime.beliefs import Update
from teleor.runtime.driver import Driver
from teleor.runtime.evaluator import Program, TaskError, run_action
from teleor.runtime.messages import InProcessRouter
from teleor.runtime.trace import ListSink
from tests.needs import needs

HERE = Path(__file__).parent / "teleor1_checks"
PROGRAMS = sorted(HERE.glob("*.qlg"))
SLIPS = sorted((HERE / "slips").glob("*.qlg"))
ROOT = Path(__file__).resolve().parent.parent.parent
MARK = re.compile(r"%\s*E:\s*([\w-]+)")


def load(name: str) -> Program:
    result = consult.load_file(str(HERE / name))
    assert not [d for d in result.diagnostics if d.is_error], \
        [d.message for d in result.diagnostics]
    return Program(result.program)


def t(p: Program, text: str) -> Term:
    return term_of(cast(A.Expr, parse_query(text)), p.db)


def texts(terms: object) -> list[str]:
    return [term_text(x) for x in cast(list[Term], terms)]


# ---------------------------------------------------------------- every program
def test_there_is_a_program_per_rule_and_slips_for_them() -> None:
    assert len(PROGRAMS) >= 11 and len(SLIPS) >= 10


@pytest.mark.parametrize("path", PROGRAMS, ids=[p.stem for p in PROGRAMS])
def test_the_program_reads_prints_in_both_spellings_and_reads_back(path: Path) -> None:
    result = parser.parse_file(str(path))
    assert result.ok, [d.message for d in result.diagnostics]
    for dialect in printer.DIALECTS:
        text = printer.print_program(result.program, dialect)
        again = parser.parse_text(text)
        assert again.ok, (dialect, [d.message for d in again.diagnostics])
        assert again.program == result.program, dialect


@pytest.mark.parametrize("path", PROGRAMS, ids=[p.stem for p in PROGRAMS])
def test_teleor_check_exits_0(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = teleor_main(["check", str(path)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert " error:" not in out


@pytest.mark.parametrize("path", SLIPS, ids=[p.stem for p in SLIPS])
def test_the_slip_is_an_error_at_its_line(path: Path) -> None:
    marked = {(i, m.group(1)) for i, line in enumerate(path.read_text().splitlines())
              if (m := MARK.search(line))}
    assert marked, "a slip program marks its slip"
    result = consult.load_file(str(path))
    diags = list(result.diagnostics)
    if not any(d.is_error for d in diags):
        diags += check_program(result.program, str(path), z3=False).diagnostics
    errors = {(d.span.line, d.code.code) for d in diags if d.is_error}
    assert marked <= errors, sorted(errors)
    assert {line for line, _ in errors} <= {line for line, _ in marked}, sorted(errors)


# ---------------------------------------------------------------- TeleoR 1.0 agrees
def _oracle() -> Path | None:
    """run1.sh of the TeleoR 1.0 tools, if the oracle is built: the tools at
    ``$TELEOR1_TOOLS``, else ``../shared/tools/teleor1`` beside the repository (or beside
    the main checkout of a worktree), else ``/work/shared/tools/teleor1``; the install at
    ``$TELEOR1_HOME``, else ``.tools/teleor1`` (``make oracle``; the diff lane's
    tests/differential/oracle.py looks in the same places)."""
    home = Path(os.environ.get("TELEOR1_HOME", ROOT / ".tools" / "teleor1"))
    if not (home / "qulog" / "bin" / "teleor.qx").exists():
        return None
    tools = [Path(os.environ["TELEOR1_TOOLS"])] if os.environ.get("TELEOR1_TOOLS") else []
    tools += [ROOT.parent / "shared" / "tools" / "teleor1",
              ROOT.parent.parent / "shared" / "tools" / "teleor1",
              Path("/work/shared/tools/teleor1")]
    return next((t / "run1.sh" for t in tools if (t / "run1.sh").is_file()), None)


def consults(run1: Path, program: Path, tmp: Path) -> tuple[bool, str]:
    """Does TeleoR 1.0 consult ``program``?  (run1.sh exits 2 with 'consult failed'
    when it does not; a start of a task that does not exist fails later, after the
    consult.)"""
    script = tmp / "script.txt"
    script.write_text("[]\n")
    env = dict(os.environ)
    env.setdefault("TELEOR1_HOME", str(ROOT / ".tools" / "teleor1"))
    proc = subprocess.run([str(run1), program.name, str(script), "--task", "no_such_task_()",
                           "--quiet", "0.05", "--timeout", "20"], cwd=program.parent,
                          capture_output=True, text=True, env=env, timeout=120)
    return "consult failed" not in proc.stderr, proc.stderr


@pytest.mark.slow
def test_teleor1_consults_the_programs_and_refuses_the_slips(tmp_path: Path) -> None:
    run1 = _oracle()
    needs(run1, "the TeleoR 1.0 oracle (shared/tools/teleor1/build.sh into .tools/teleor1)")
    assert run1 is not None
    for path in PROGRAMS:
        ok, why = consults(run1, path, tmp_path)
        assert ok, (path.name, why)
    for path in SLIPS:
        ok, why = consults(run1, path, tmp_path)
        assert not ok, f"TeleoR 1.0 consults {path.name}: it is no slip"


# ---------------------------------------------------------------- behaviour
def test_reporter_sends_declared_terms_and_takes_only_messages() -> None:
    p = load("reporter.qlg")
    router = InProcessRouter()
    d = Driver(p, [("task1", t(p, "courier()"))], ListSink(), router=router)
    d.message(t(p, "goto(shelf)"), Atom("monitor"), time=0.0)
    d.percepts([t(p, "at(dock)"), t(p, "battery(50)")], time=1.0)
    assert texts(d.last["task1"].actions) == ["drive(shelf)"]
    d.percepts([t(p, "at(dock)"), t(p, "battery(5)")], time=2.0)
    d.percepts([t(p, "at(shelf)"), t(p, "battery(5)")], time=3.0)
    d.message(t(p, "ping(3)"), Atom("monitor"), time=4.0)
    d.percepts([t(p, "at(bay)")], time=5.0)
    sent = [(term_text(m.message), term_text(m.to)) for m in router.sent]
    assert sent[0] == ('note("new target")', "log:monitor@lab")
    assert ("status(shelf, 5)", "log:monitor@lab") in sent
    assert ("arrived(shelf)", "monitor") in sent
    assert ("pong(3)", "monitor") in sent
    assert sent[-1] == ("at(bay)", "sim")
    who = [m for m in router.sent if term_text(m.message).startswith("who_knows(")]
    assert len(who) == 1                         # a template: sent with its variable


def test_two_arms_hooks_resources_and_post_processing() -> None:
    p = load("two_arms.qlg")
    router = InProcessRouter()
    d = Driver(p, [("task1", t(p, "move_block(arm1, 3, right)"))], ListSink(), router=router)
    d.percepts([t(p, "on(3, left)")], time=0.0)
    assert texts(d.last["task1"].actions) == ["pick(arm1, 3)"]
    res = sorted(term_text(f) for f in d.agent.store.snapshot().facts(("resources", 2)))
    assert res == ["resources(task1, [arm1, right])"]
    d.percepts([t(p, "holding(arm1, 3)")], time=1.0)
    assert texts(d.last["task1"].actions) == ["put(arm1, right)"]
    d.percepts([t(p, "on(3, right)")], time=2.0)
    d.message(t(p, "hello(1)"), Atom("monitor"), time=2.5)
    assert texts(d.agent.store.snapshot().facts(("received_message", 3))) == [
        "received_message(hello(1), monitor, 2.5)"]
    sent = [term_text(m.message) for m in router.sent]
    # TeleoR 1.0 sends these too (the oracle's run of this program, messages to a robot)
    assert "holds(task1, [arm1, right])" in sent
    assert "busy([res_(task1, [arm1, right])])" in sent
    assert [m for m in sent if m.startswith("seen(")] == ["seen(0, 1)", "seen(1, 1)",
                                                          "seen(1, 1)"]
    assert sent[-1] == "busy([])"
    # the relation defined without a declaration is the arbiter's Overlap
    assert d.agent.arbiter.overlap is not None


def test_repeat_until_keeps_the_last_rounds_bindings() -> None:
    p = load("repeat_until.qlg")
    d = Driver(p, [], ListSink())
    d.agent.store.apply(Update(remember=[t(p, 'queue(job(1, "one"))'),
                                         t(p, 'queue(job(2, "two"))'),
                                         t(p, 'queue(job(3, "three"))')]))
    snap = d.agent.store.snapshot()
    out = run_action(p, Atom("go"), snap, dict(snap.globals))
    # what TeleoR 1.0 prints for the same beliefs
    assert "".join(out.output) == "last: 3 three\ntries: 6\n"
    assert sorted(texts(out.remember)) == ["done(1)", "done(2)", "done(3)"]
    assert out.globals == {"tries": 6}


def test_code_names_are_called_through() -> None:
    p = load("code_names.qlg")
    out = run_action(p, Atom("go"), {}, {})
    assert "".join(out.output) == "red [3, 7] 20 2.25\nhello!\nworld!\n"


def test_start_task_requests_with_their_names() -> None:
    p = load("start_tasks.qlg")
    out = run_action(p, Atom("go"), {}, {})
    tasks = [(k, term_text(c) if c is not None else None,
              term_text(n) if n is not None else None) for k, c, n in out.tasks]
    assert tasks == [("start", "visit(kitchen)", "trip1"), ("start", "visit(lab)", "trip2"),
                     ("start", "patrol([hall, lab])", "guard"),
                     ("start", "visit(hall)", "task1")]
    assert [term_text(m) for m, _ in out.messages] == ["started(trip1, kitchen)",
                                                      "started(trip2, lab)"]
    assert "".join(out.output) == "last started: task1\n"


def test_the_term_type_and_code_builtins_give_what_teleor1_gives() -> None:
    p = load("terms_and_types.qlg")
    out = run_action(p, Atom("go"), {}, {})
    # TeleoR 1.0's output for this program, line for line
    assert "".join(out.output).splitlines() == [
        "[red, green, blue]", "enumT_([red, green, blue])", "rangeT_(1, 3)",
        "[g, n, t, a, d, c]", "[a, d, c]", "[5, 4, 3, 1]", "pile([box(3, red), ball(blue), box(1, green)])", "2"]


@pytest.fixture
def no_hash_tables() -> Iterator[None]:
    saved = dict(HASH_TABLES)
    HASH_TABLES.clear()
    yield
    HASH_TABLES.clear()
    HASH_TABLES.update(saved)


def test_services_answer_remote_queries_and_count(no_hash_tables: None) -> None:
    p = load("services.qlg")
    router = InProcessRouter()
    d = Driver(p, [("w", t(p, "watch()"))], ListSink(), router=router,
               me=Atom("stores@depot"))
    d.percepts([t(p, "camera(cup)")], time=0.0)
    assert texts(d.agent.store.snapshot().facts(("seen", 1))) == ["seen(cup)"]
    assert term_text(HASH_TABLES["counts"][Atom("cup")]) == "1"
    d.message(t(p, "ask_count(cup)"), Atom("boss@hq"), time=1.0)
    d.message(t(p, "spotted(plate)"), Atom("boss@hq"), time=1.5)
    # the query comes from a client thread; handle_message does not take it, so it waits
    # in the mailbox for serve()'s receive (run by go())
    d.message(t(p, 'remote_query("X :: seen(X)")'), Atom("q1:boss@hq"), time=2.0)
    snap = d.agent.store.snapshot()
    out = run_action(p, Atom("go"), snap, dict(snap.globals), threads=d.agent.threads,
                     now=2.0)
    assert d.agent.threads.default_thread == "messages"
    sent = [(term_text(m.message), term_text(m.to)) for m in router.sent]
    assert ("count_of(cup, 1)", "boss@hq") in sent
    answers = [(term_text(m), term_text(to)) for m, to in out.messages]
    assert answers == [("i_am(stores)", "registry"),
                       ("home_is(stores@localhost)", "registry"),
                       ("counting(cup)", "registry"), ('ans("[cup]")', "q1:boss@hq"),
                       ('ans("[plate]")', "q1:boss@hq"),
                       ("ans(no_more_solutions)", "q1:boss@hq")]
    d.message(t(p, "uncount(cup)"), Atom("boss@hq"), time=3.0)
    assert HASH_TABLES["counts"] == {}
    d.percepts([], time=4.5)       # spotted(plate) was remembered for 2.5 s
    assert texts(d.agent.store.snapshot().facts(("seen", 1))) == ["seen(cup)"]
    d.advance(5.5)                 # and camera(cup)'s for 5
    assert texts(d.agent.store.snapshot().facts(("seen", 1))) == []


def test_streams_write_and_read_a_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    p = load("streams.qlg")
    out = run_action(p, Atom("go"), {}, {})
    assert (tmp_path / "route.txt").read_text() == (
        "% a saved route\nleg(dock, shelf, 2.5).\nleg(shelf, bay, 1).\n")
    assert "".join(out.output) == ("% a saved route\nleg(dock, shelf, 2.5)\n"
                                   "leg(shelf, bay, 1)\n")
    assert capsys.readouterr().err == "read 'route.txt' from '%'\n"      # writeDebug
    assert texts(out.remember) == ["route([leg(dock, shelf, 2.5), leg(shelf, bay, 1)])"]


def test_an_embedded_agent_polls_its_sensors_and_drives_its_devices() -> None:
    from teleor.runtime.embedded import Embedded, embedded_request
    p = load("embedded.qlg")
    entry = run_action(p, Atom("go"), {}, {})
    period = embedded_request(entry)
    assert period == 0.5
    d = Driver(p, [], ListSink())
    for kind, call, name in entry.tasks:
        if kind == "start" and call is not None and name is not None:
            d.start_task(term_text(name), call)
    e = Embedded(d, period)
    assert texts(e.poll(0.0)) == ["temp(low)"]
    assert texts(d.last["t1"].actions) == ["heat()"]
    d.remember([t(p, "reading(ok)")], time=0.2, forget=[t(p, "reading(low)")])
    assert not e.due(0.3) and e.due(0.5)
    e.poll(0.5)
    assert texts(d.last["t1"].actions) == []
    assert "".join(e.output) == "was [], now [heat()]\nwas [heat()], now []\n"
    assert texts(d.agent.store.snapshot().facts(("device_log", 1))) == ["device_log([])"]
    assert e.faults == []


def test_pconsulted_code_is_named_when_it_is_called() -> None:
    result = consult.load_file(str(HERE / "foreign.qlg"))
    assert [d.code.code for d in result.diagnostics] == ["prolog-code"]
    p = Program(result.program)
    with pytest.raises(TaskError) as err:
        run_action(p, Atom("go"), {}, {})
    assert "geometry.ql" in err.value.message and "beep/1" in err.value.message
    d = Driver(p, [("t1", t(p, "approach()"))], ListSink())
    d.percepts([t(p, "at(0)"), t(p, "target(3)")], time=0.0)
    assert "t1" in d.failed and "geometry.ql" in d.failed["t1"]
    with pytest.raises(EvalError):
        list(p.db.call_term("distance", (1, 2, Atom("x")), _ctx()))


def _ctx() -> object:
    from teleor.logic.context import Context
    return Context({})


def test_the_bottle_collector_reports_and_forgets_a_lost_bottle() -> None:
    p = load("bottle_collector.qlg")
    router = InProcessRouter()
    d = Driver(p, [("c", t(p, "deliver()"))], ListSink(), router=router)
    d.message(t(p, "collect(1)"), Atom("boss"), time=0.0)
    d.percepts([t(p, "see_at(bottle, 2, centre)"), t(p, "gripper_open()")], time=1.0)
    assert texts(d.last["c"].actions) == ["move(1.5)"]
    d.percepts([t(p, "gripper_open()")], time=2.0)
    assert texts(d.agent.store.snapshot().facts(("lost", 1))) == ["lost(bottle)"]
    sent = [term_text(m.message) for m in router.sent]
    assert sent == ["percepts_now(2)", "lost_sight(bottle)", "percepts_now(0)"]
    d.advance(5.5)
    assert texts(d.agent.store.snapshot().facts(("lost", 1))) == []
    d.percepts([t(p, "holding()"), t(p, "over_drop()")], time=6.0)
    assert term_text(router.sent[-1].message) == "delivered(1)"
    assert texts(d.agent.store.snapshot().facts(("delivered_count", 1))) == [
        "delivered_count(1)"]
    assert texts(d.last["c"].actions) == []      # one wanted, one delivered: the goal
