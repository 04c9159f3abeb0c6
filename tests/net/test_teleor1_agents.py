"""teleor beside TeleoR 1.0 itself, through one Pedro router (slow: TeleoR 1.0 starts and
consults in a few seconds, and the worlds run in real time).

- Mixed agents: a teleor agent (programs/mate.qlg) and a TeleoR 1.0 agent
  (programs/partner1.qlg) ping each other, each asks the other to start a task,
  each subscribes to what the other publishes, and each refuses a message of a type it
  does not declare, as TeleoR 1.0 refuses it (handle_invalid_message, with the text).
- sim2d serves TeleoR 1.0: the same program (programs/towers1.qlg) run by TeleoR 1.0 and
  by teleor on the same sim2d world, layout and seed reaches the same final stacks; where
  TeleoR 1.0 is the agent, the world's own safety record is empty.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest

from tests.needs import needs
from tests.net.broker import PY, Proc, trace_events, wait_until
from tests.net.nets import Agent
from tests.net.pedro_router import (PEDRO_MISSING, TELEOR1_MISSING, PedroProc, pedro_binary,
                                    teleor1_built)
from tests.net.teleor1_agent import Teleor1Agent

pytestmark = pytest.mark.slow
P = Path("tests/net/programs")


@pytest.fixture
def router(tmp_path: Path) -> Any:
    needs(pedro_binary() is not None, PEDRO_MISSING)
    needs(teleor1_built(), TELEOR1_MISSING)
    r = PedroProc(tmp_path / "pedro").start()
    yield r
    r.stop()


def _agent(router: PedroProc, program: Path, name: str, *extra: str,
           trace: Path | None = None) -> Agent:
    args = [PY, "-m", "teleor", "agent", str(program), "--name", name, "--broker",
            router.url, "--quiet", *extra]
    if trace is not None:
        args += ["--trace", str(trace)]
    return Agent(args)


def test_teleor_and_teleor1_agents_talk_through_one_router(router: PedroProc,
                                                           tmp_path: Path) -> None:
    one = Teleor1Agent(router.port, "partner", P / "partner1.qlg", tmp_path / "one")
    trace = tmp_path / "mate.jsonl"
    mate = None
    try:
        one.consult()
        assert "success" in one.command("start_agent(nobody, all)")
        mate = _agent(router, P / "mate.qlg", "mate", "--subscribe",
                      "news(weather, N) :: N > 2", trace=trace)
        host = mate.address.split("@")[1]
        partner = f"partner@{host}"
        from tests.net.nets import to_pedro
        from tests.net.pedro_router import AuthorsPeer
        driver = AuthorsPeer(router.port, "driver")
        assert mate is not None

        def got() -> list[str]:
            return [r for e in trace_events(trace, "hook") for r in e["remember"]]

        def tell(msg: str) -> None:
            """Make mate send a message (relay(Msg, To)): its own send, over its transport."""
            assert mate is not None
            assert driver.send(mate.address, to_pedro(f"relay({msg})")) == 1

        # teleor -> 1.0: ping, a task start, then a message 1.0 does not take
        tell(f"hello(), {partner}")
        tell(f"ping(3), {partner}")
        assert wait_until(lambda: f"got(pong(3), {partner})" in got(), 20), \
            (got(), one.output()[-2000:])
        tell(f"begin(4), {partner}")          # 1.0 starts a task; it reports counted(4)
        assert wait_until(lambda: f"got(counted(4), {partner})" in got(), 20), \
            one.output()[-2000:]
        tell(f"counted(1), {partner}")        # of a 1.0 type, not its message type
        assert wait_until(lambda: f'got(refused("counted(1)"), {partner})' in got(), 20), \
            one.output()[-2000:]
        # 1.0 -> teleor: ping, a task start, a message teleor does not take
        one.command("ping(5) to mate")
        assert one.wait_output("GOT pong 5"), one.output()[-2000:]
        one.command("begin(6) to mate")
        assert wait_until(lambda: any(["shiner", "Start", None] in e["sequence"] for e in
                                      trace_events(trace, "arbiter")), 20), mate.err()
        one.command("saw(a, 1) to mate")      # of a 1.0 type; not mate's message type
        assert wait_until(lambda: f'got(refused("saw(a, 1)"), {partner})' in got(), 20), \
            mate.err()
        # subscriptions both ways: 1.0 publishes to mate's, mate publishes to 1.0's
        one.command("news(weather, 1) to pedro")
        one.command("news(weather, 5) to pedro")
        assert wait_until(lambda: "got(news(weather, 5), pedro)" in got(), 20), mate.err()
        tell(f"watch(), {partner}")           # 1.0's message thread subscribes
        time.sleep(1.0)
        tell("news(sport, 1), pedro")
        tell("news(sport, 7), pedro")
        assert one.wait_output("SAW sport 7 from pedro"), one.output()[-2000:]
        time.sleep(0.5)
    finally:
        if mate is not None:
            mate.stop()
        one.stop()
    assert "got(news(weather, 1), pedro)" not in got()
    assert "SAW sport 1 " not in one.output()
    err = mate.err() if mate is not None else ""
    assert "[net-ill-typed]" in err and "saw(a, 1)" in err and "refused" in err
    assert "Traceback" not in err


def _state(path: Path) -> dict[str, Any]:
    for _ in range(50):
        try:
            return dict(json.loads(path.read_text()))
        except (OSError, ValueError):
            time.sleep(0.1)
    return {}


LAYOUT = {"table1": [[2, 3], [1]], "shared": [[5]], "table2": [[4], [6, 7]]}
TASKS = ["make_tower(arm1, [5, 3, 1], table1)", "make_tower(arm2, [7, 4], table2)"]


def _world(router: PedroProc, tmp_path: Path, tag: str) -> tuple[Proc, Path]:
    layout = tmp_path / "layout.json"
    layout.write_text(json.dumps(LAYOUT))
    state = tmp_path / f"{tag}.state.json"
    sim = Proc([PY, "-m", "sim2d.serve", "--broker", router.url, "--robot", "arms",
                "--profile", "teleor1", "--layout", str(layout), "--seed", "3",
                "--state-file", str(state), "--max-sim-time", "120"])
    return sim, state


def _settled(state: Path, towers: dict[str, list[list[int]]]) -> bool:
    st = _state(state)
    return st.get("towers") == towers and all(
        a["action"] is None and a["held"] is None for a in st.get("arms", {}).values())


def test_teleor1_and_teleor_build_the_same_towers_in_a_sim2d_world(router: PedroProc,
                                                                   tmp_path: Path) -> None:
    # teleor first: its final stacks are what TeleoR 1.0 must reach
    sim, state = _world(router, tmp_path, "teleor")
    a = _agent(router, P / "towers1.qlg", "builder", *[x for t in TASKS for x in
                                                       ("--task", t)],
               "--robot", "pedro:arms", "--until-done", "--max-time", "90",
               trace=tmp_path / "teleor.jsonl")
    try:
        assert a.wait(120) == 0, a.err()
        assert wait_until(lambda: _state(state).get("arms") and all(
            v["action"] is None for v in _state(state)["arms"].values()), 10)
    finally:
        a.stop()
        sim.stop()
    ours = _state(state)
    assert ours["safety"] == [], ours["safety"]
    goal = ours["towers"]
    assert [5, 3, 1] in goal["table1"] and [7, 4] in goal["table2"], goal

    sim, state = _world(router, tmp_path, "teleor1")
    one = Teleor1Agent(router.port, "builder1", P / "towers1.qlg", tmp_path / "one")
    try:
        one.consult()
        assert "success" in one.command("start_agent(arms, all)")
        for i, t in enumerate(TASKS, 1):
            assert "success" in one.command(f"start_named_task({t}, t{i})")
        assert wait_until(lambda: _settled(state, goal), 90), (_state(state), one.output()[-3000:])
        time.sleep(1.0)
    finally:
        one.stop()
        sim.stop()
    theirs = _state(state)
    assert theirs["towers"] == goal
    assert theirs["safety"] == [], theirs["safety"]   # no monitor of teleor's ran here
    assert theirs["controls"] > 0
