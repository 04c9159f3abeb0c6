"""Tower tasks run by the agent in a discrete blocks world, to the end."""

from __future__ import annotations

from teleor.facts import term_of
from teleor.lang.parser import parse_file, parse_query
from teleor.runtime.agent import Agent
from teleor.runtime.beliefs import Update
from teleor.runtime.evaluator import Program
from tests.conftest import ROOT
from tests.runtime.blocks import BlocksWorld


SENT: list[str] = []


def run(program_file: str, tasks: dict[str, str], world: BlocksWorld, rounds: int = 200
        ) -> tuple[Agent, int]:
    SENT.clear()
    program = Program(parse_file(str(ROOT / "examples" / program_file)).program)
    agent = Agent(program)
    for name, call in tasks.items():
        agent.start_task(name, term_of(parse_query(call), program.db))  # type: ignore[arg-type]
    for n in range(rounds):
        change = agent.store.apply(Update(percepts=world.percepts(), time=float(n),
                                          new_percepts=True))
        r = agent.step(float(n), change)
        for rr in r.rounds.values():
            assert rr.error is None, rr.error.message
            for c in rr.controls:
                world.control(c)
                SENT.append(c.text())
        if n > 2 and all(not world.running for _ in [0]) and all(
                agent.arbiter.status[t] == "idle" for t in agent.arbiter.tasks) and not any(
                ev.last_actions for ev in agent.tasks.values()):
            return agent, n
        world.tick()
    return agent, rounds


def test_three_one_arm_tower_tasks_all_finish() -> None:
    world = BlocksWorld({1: "table1", 2: "table1", 3: "table1", 4: 3, 5: "table1", 6: 5},
                        ["arm1"])
    agent, n = run("towers_one_arm.tr", {"a": "makeTower([2, 1])", "b": "makeTower([4, 3])",
                                         "c": "makeTower([6, 5])"}, world)
    assert n < 200, world.on
    assert world.tower([2, 1], "table1") and world.tower([4, 3], "table1") and \
        world.tower([6, 5], "table1")
    assert world.clashes == [] and not agent.failed


def test_the_two_arm_tasks_finish_through_shared_and_never_share_an_arm() -> None:
    # blocks 1 and 2 start on the other arm's table: transfers go through `shared`
    world = BlocksWorld({1: "table2", 2: "table1", 3: "table1", 4: "table2", 5: "table2",
                         6: "table1"}, ["arm1", "arm2"])
    agent, n = run("towers_two_arm.tr", {
        "t1": "makeTower(arm1, [3, 1], table1)",
        "t2": "makeTower(arm2, [5, 2], table2)",
        "t3": "makeTower(arm1, [6, 4], table1)",
    }, world)
    assert n < 200, (world.on, agent.state())
    assert world.tower([3, 1], "table1") and world.tower([5, 2], "table2")
    assert world.tower([6, 4], "table1")
    assert world.clashes == [] and not agent.failed
    # blocks 1 and 4 crossed from table2 and block 2 from table1, each via shared
    handovers = [c for c in SENT if c.startswith("start(putdown(") and "shared, shared" in c]
    assert len(handovers) >= 3
    assert any(c.startswith("start(pickup(arm1,") and "shared" in c for c in SENT)
    assert any(c.startswith("start(pickup(arm2,") and "shared" in c for c in SENT)
