"""The multi-task agent: tasks contend for the arm of the one-arm tower program."""

from __future__ import annotations

from teleor.facts import term_of
from teleor.lang.parser import parse_file, parse_query
from teleor.logic.terms import Term, term_text
from teleor.runtime.agent import Agent
from teleor.runtime.beliefs import Update
from teleor.runtime.evaluator import Program
from tests.conftest import ROOT


def setup() -> tuple[Agent, Program]:
    program = Program(parse_file(str(ROOT / "examples" / "towers_one_arm.tr")).program)
    return Agent(program), program


def t(program: Program, text: str) -> Term:
    return term_of(parse_query(text), program.db)  # type: ignore[arg-type]


def perceive(agent: Agent, program: Program, now: float, *facts: str) -> dict[str, list[str]]:
    change = agent.store.apply(Update(percepts=[t(program, f) for f in facts], time=now,
                                      new_percepts=True))
    r = agent.step(now, change)
    return {name: [c.text() for c in rr.controls] for name, rr in r.rounds.items()}


def test_one_task_holds_the_arm_while_the_other_waits_then_takes_over() -> None:
    agent, program = setup()
    agent.start_task("a", t(program, "makeTower([2, 1])"))
    agent.start_task("b", t(program, "makeTower([4, 3])"))
    table = ["on(1, table1)", "on(2, table1)", "on(3, table1)", "on(4, table1)"]
    sent = perceive(agent, program, 0, *table)
    assert agent.state()["a"]["status"] == "running" and agent.state()["a"]["holds"] == ["arm1"]
    assert agent.state()["b"]["status"] == "waiting" and agent.state()["b"]["need"] == ["arm1"]
    assert sent == {"a": ["start(pickup(arm1, 2, table1))"], "b": []}
    sent = perceive(agent, program, 1, "on(1, table1)", "holding(arm1, 2)", "on(3, table1)",
                    "on(4, table1)")
    assert sent["a"] == ["stop(pickup(arm1, 2, table1))", "start(putdown(arm1, 1, table1))"]
    assert agent.state()["b"]["status"] == "waiting"
    # the block is down: a's tower stands, it leaves moveTo and releases the arm; b, which
    # responds after the running task, takes it in the same round
    sent = perceive(agent, program, 2, "on(1, table1)", "on(2, 1)", "on(3, table1)",
                    "on(4, table1)")
    assert agent.state()["a"]["status"] == "idle"
    assert agent.state()["b"]["status"] == "running" and agent.state()["b"]["holds"] == ["arm1"]
    assert sent["b"] == ["start(pickup(arm1, 4, table1))"]
    snap = agent.store.snapshot()
    assert [term_text(f) for f in snap.facts(("running_", 1))] == ["running_(b)"]
    assert [term_text(f) for f in snap.facts(("resources_", 3))] == [
        "resources_(b, running, [arm1])"]


def test_killing_a_task_inside_its_atomic_call_releases_its_resources() -> None:
    agent, program = setup()
    agent.start_task("a", t(program, "makeTower([2, 1])"))
    agent.start_task("b", t(program, "makeTower([4, 3])"))
    table = ["on(1, table1)", "on(2, table1)", "on(3, table1)", "on(4, table1)"]
    perceive(agent, program, 0, *table)
    stops = agent.kill_task("a")
    assert [c.text() for c in stops] == ["stop(pickup(arm1, 2, table1))"]
    sent = perceive(agent, program, 1, *table)
    assert agent.state()["b"]["status"] == "running"
    assert sent["b"] == ["start(pickup(arm1, 4, table1))"]


def test_a_failed_task_is_reported_and_the_others_carry_on() -> None:
    agent, program = setup()
    agent.start_task("a", t(program, "makeTower([])"))   # no rule matches an empty list
    agent.start_task("b", t(program, "makeTower([2, 1])"))
    perceive(agent, program, 0, "on(1, table1)", "on(2, table1)")
    assert "no-fireable-rule" in agent.failed["a"]
    assert agent.state()["b"]["status"] == "running"


def test_coordination_built_ins_can_be_queried() -> None:
    agent, program = setup()
    agent.start_task("a", t(program, "makeTower([2, 1])"))
    agent.start_task("b", t(program, "makeTower([4, 3])"))
    perceive(agent, program, 0, "on(1, table1)", "on(2, table1)", "on(3, table1)",
             "on(4, table1)")
    from teleor.logic.solve import Query
    snap = agent.store.snapshot()

    def ask(q: str) -> list[str]:
        return [a.text() for a in Query(program.db, parse_query(q)).answers(snap)]
    assert ask("running(N)") == ["N = a"] and ask("waiting(N)") == ["N = b"]
    assert ask("get_active_resources(L)") == ["L = [res_(a, [arm1])]"]   # TeleoR 1.0 shapes
    assert ask("get_waiting_resources(L)") == ["L = [res_(b, [arm1])]"]
    assert ask("task(b, C)") == ["C = makeTower([4, 3])"]


def test_tasks_start_and_end_from_rule_actions() -> None:
    from teleor.lang.parser import parse
    src = """
    percept go: (), stop: ()
    durative spin: ()
    boss() {
      stop() ~+> kill_task(worker)
      go() ~+> start_named_task(work(), worker)
      true ~> ()
    }
    work() {
      true ~> spin()
    }
    """
    import textwrap
    program = Program(parse(textwrap.dedent(src)))
    agent = Agent(program)
    agent.start_task("boss", t(program, "boss()"))
    perceive(agent, program, 0, "go()")
    assert set(agent.tasks) == {"boss", "worker"}
    sent = perceive(agent, program, 1, "go()")
    assert sent["worker"] == ["start(spin())"]
    change = agent.store.apply(Update(percepts=[t(program, "stop()")], time=2.0,
                                      new_percepts=True))
    r = agent.step(2.0, change)
    assert [c.text() for c in r.killed["worker"]] == ["stop(spin())"]
    assert set(agent.tasks) == {"boss"}
