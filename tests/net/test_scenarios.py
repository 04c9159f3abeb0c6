"""The scenarios of docs/messaging.md as processes on a real broker: the paper's call for
help, the simulator as a robot process (towers, fail-safe), and a broker restart mid-run."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pytest

from tests.net.broker import BrokerProc, Peer, agent, serve, trace_events, which_broker

P = "tests/net/programs"
TOWERS = ["--task", "makeTower(arm1, [1, 2, 3], table1)",
          "--task", "makeTower(arm2, [7, 4, 5, 6], table2)",
          "--task", "makeTower(arm1, [8, 9], table1)"]


def state(peer: Peer) -> dict:
    got = peer.payloads("/state")
    return got[-1] if got else {}


def test_call_for_help(broker: BrokerProc, tmp_path: Path) -> None:
    """The robot's wait...repeat gives up, help goes to Bill's agent process, whose
    retry(Action) reaches the robot agent's handler; the task resumes and reaches its goal."""
    gripper = Peer(broker)
    gripper.subscribe("teleor/robot/gripper/controls")
    bill = agent(broker, "examples/net/helper.tr", "bill", host="phone.home",
                 trace=tmp_path / "bill.jsonl")
    rob = agent(broker, "examples/task_wrapper.tr", "rob", "--robot", "mqtt:gripper",
                "--task", "task_wrapper(collect_bottle(), bill@phone.home)", "--until-done",
                "--settle", "0.3", "--max-time", "40", trace=tmp_path / "rob.jsonl")

    def closes() -> int:
        return gripper.controls().count("do(close_gripper())")
    try:
        gripper.publish("teleor/robot/gripper/percepts",
                        json.dumps({"t": 0.0, "percepts": ["see(bottle, centre, 0.05)"]}))
        assert gripper.wait(lambda: closes() >= 5, 20), rob.err()   # 1 + 3 repeats, then a retry
        gripper.publish("teleor/robot/gripper/percepts", json.dumps(
            {"t": 1.0, "percepts": ["see(bottle, centre, 0.05)", "holding(bottle)"]}))
        assert rob.wait(30) == 0, rob.err()
        assert "done: every task's goal holds" in rob.out()
    finally:
        rob.stop()
        bill.stop()
    sent = trace_events(tmp_path / "rob.jsonl", "sent")
    assert [(e["message"], e["to"]) for e in sent] == \
        [("help(close_gripper(), wait(2, repeat(3)))", "bill@phone.home")]
    got = trace_events(tmp_path / "rob.jsonl", "received")
    assert [(e["message"], e["from"]) for e in got] == [("retry(close_gripper())",
                                                         "bill@phone.home")]
    hook = trace_events(tmp_path / "rob.jsonl", "hook")
    assert hook[0]["forget"][0].startswith("error(close_gripper()")
    assert [e["remember"] for e in trace_events(tmp_path / "bill.jsonl", "hook")] == \
        [["helped(rob@lab, close_gripper())"]]
    # the help left only after the last of the four tries, the retry caused a fifth
    help_t = sent[0]["time"]
    rounds = trace_events(tmp_path / "rob.jsonl", "round")
    tries = [e["time"] for e in rounds if "do(close_gripper())" in e["controls"]]
    assert len([t for t in tries if t < help_t]) == 4 and len(tries) >= 5
    gripper.close()


def test_agent_and_simulator_processes_build_the_towers(broker: BrokerProc,
                                                        tmp_path: Path) -> None:
    """In lockstep the two processes make `teleor run`'s run: the same controls in the same
    order, the same towers."""
    import subprocess
    from tests.net.broker import PY, ROOT
    ref = tmp_path / "run.jsonl"
    subprocess.run([PY, "-m", "teleor", "run", "examples/towers_two_arm.tr", "--quiet",
                    "--until-done", "--trace", str(ref)], cwd=ROOT, check=True,
                   capture_output=True)
    watch = Peer(broker)
    watch.subscribe("teleor/robot/arms/state")
    sim = serve(broker, "arms", "--lockstep", "--agent", "builder@lab")
    a = agent(broker, "examples/towers_two_arm.tr", "builder", "--robot", "mqtt:arms",
              *TOWERS, "--until-done", "--max-time", "90", "--debug",
              trace=tmp_path / "t.jsonl")
    try:
        assert a.wait(100) == 0, (a.out(), a.err(), state(watch))
        time.sleep(0.5)
    finally:
        a.stop()
        sim.stop()
    s = state(watch)
    assert s["towers"]["table1"] == [[1, 2, 3], [8, 9]] and s["towers"]["table2"] == \
        [[7, 4, 5, 6]], s
    assert s["safety"] == [] and s["controls"] > 10
    assert "no answer" not in sim.err(), sim.err()

    def controls(path: Path) -> list[tuple[str, str]]:
        return [(e["task_name"], c) for e in trace_events(path, "round") for c in e["controls"]]
    assert controls(tmp_path / "t.jsonl") == controls(ref)
    arb = trace_events(tmp_path / "t.jsonl", "arbiter")
    assert {"task1", "task2", "task3"} <= set(arb[1]["tasks"])
    # the agent process's trace is checked against the spec like any other
    from teleor.runtime.tracecheck import arbiter_events, replay_arbiter
    r = replay_arbiter(arbiter_events((tmp_path / "t.jsonl").read_text().splitlines()))
    assert r.updates > 100 and r.steps > 300
    watch.close()


def test_agent_and_simulator_in_real_time(broker: BrokerProc, tmp_path: Path) -> None:
    """Without lockstep: the simulator runs on its own clock (here 3 times real time) and
    the agent acts on the percepts as they come (examples/net/handover.tr's builder, which
    needs no hand-over here)."""
    watch = Peer(broker)
    watch.subscribe("teleor/robot/rt/state")
    sim = serve(broker, "rt", "--speed", "3", "--layout", "examples/net/handover_layout.json")
    a = agent(broker, "examples/net/handover.tr", "rtb", "--robot", "mqtt:rt",
              "--task", "work(arm2, [1, 4], table2, nobody@lab, first)", "--until-done",
              "--max-time", "60", trace=tmp_path / "t.jsonl")
    try:
        assert a.wait(70) == 0, (a.out(), a.err(), state(watch))
        time.sleep(0.5)
    finally:
        a.stop()
        sim.stop()
    s = state(watch)
    assert s["towers"]["table2"] == [[1, 4]] and s["towers"]["table1"] == [[2, 3], [5]], s
    assert s["safety"] == []
    watch.close()


def test_simulator_fail_safe_when_its_agent_dies(broker: BrokerProc, tmp_path: Path) -> None:
    watch = Peer(broker)
    watch.subscribe("teleor/robot/safe/state")
    sim = serve(broker, "safe", "--speed", "1")
    a = agent(broker, "examples/towers_two_arm.tr", "fragile", "--robot", "mqtt:safe", *TOWERS)
    try:
        assert watch.wait(lambda: any(arm["action"] for arm in
                                      state(watch).get("arms", {}).values()), 15)
        a.stop(signal.SIGKILL)
        assert watch.wait(lambda: state(watch).get("failsafes"), 20), state(watch)
        assert watch.wait(lambda: not any(arm["action"] for arm in
                                          state(watch)["arms"].values()), 5)
    finally:
        sim.stop()
    assert "fragile@lab went offline; every action of arm" in state(watch)["failsafes"][0]
    assert "fail-safe" in sim.err()
    watch.close()


@pytest.mark.needs(which_broker() == "mosquitto",
                   "mosquitto: amqtt may forward the retained offline record ahead of the stops "
                   "it acknowledged earlier (MQTT orders messages per topic only)")
def test_shutdown_stops_robot_actions_before_going_offline(broker: BrokerProc) -> None:
    robot = Peer(broker)
    robot.subscribe("teleor/robot/lamp2/controls")
    robot.subscribe("teleor/agent/lab/lamplighter/presence")
    a = agent(broker, f"{P}/tasks.tr", "lamplighter", "--robot", "mqtt:lamp2",
              "--task", "shine(green)")
    assert robot.wait(lambda: robot.controls())
    assert a.stop(signal.SIGINT) == 0
    order = [(t, json.loads(p)) for t, p in robot.got]
    controls = [p["control"] for t, p in order if t.endswith("controls") and "control" in p]
    assert controls == ["start(glow(green))", "stop(glow(green))"]
    last_control = max(i for i, (t, _) in enumerate(order) if t.endswith("controls"))
    offline = [i for i, (t, p) in enumerate(order) if t.endswith("presence")
               and p.get("online") is False]
    assert offline and offline[0] > last_control
    robot.close()


@pytest.mark.needs(which_broker() == "mosquitto",
                   "mosquitto: a restart that keeps sessions needs its persistence")
def test_broker_restart_loses_and_duplicates_nothing(own_broker: BrokerProc,
                                                     tmp_path: Path) -> None:
    peer = Peer(own_broker, client_id="peer-restart", address="steady@test")
    a = agent(own_broker, f"{P}/echo.tr", "survivor", trace=tmp_path / "t.jsonl")
    n = 30
    try:
        for i in range(1, n + 1):
            if i == 11:
                own_broker.stop()
            if i == 21:
                own_broker.start()
            msg = json.dumps({"from": "steady@test", "to": "survivor@lab", "msg": f"ping({i})",
                              "id": f"p{i}", "sent": time.time()})
            peer.c.publish("teleor/agent/lab/survivor/inbox", msg, qos=1)
            time.sleep(0.05)

        def distinct() -> set[str]:
            return {m["msg"] for m in peer.payloads("/inbox")}
        assert peer.wait(lambda: len(distinct()) == n, 40), (sorted(distinct()), a.err())
    finally:
        a.stop()
    assert distinct() == {f"pong({i})" for i in range(1, n + 1)}
    # every ping handled once in effect (a redelivery is dropped by its id)
    handled = [e["remember"][0] for e in trace_events(tmp_path / "t.jsonl", "hook")]
    assert sorted(handled) == sorted(f"got({i})" for i in range(1, n + 1))
    ids = [m["id"] for m in peer.payloads("/inbox")]
    assert len(set(ids)) == n
    conns = trace_events(tmp_path / "t.jsonl", "connection")
    assert [c["what"] for c in conns].count("connected") >= 2
    assert "broker lost" in a.err()
    peer.close()


def test_two_agents_one_per_arm_hand_blocks_over_by_messages(broker: BrokerProc,
                                                             tmp_path: Path) -> None:
    """examples/net/handover.tr: each agent drives one arm; each tower needs a block from the
    other arm's table; they coordinate only by messages (want, token_please, token)."""
    watch = Peer(broker)
    watch.subscribe("teleor/robot/hand/state")
    sim = serve(broker, "hand", "--lockstep", "--agent", "one@lab", "--agent", "two@lab",
                "--layout", "examples/net/handover_layout.json")
    common = ["--robot", "mqtt:hand", "--max-time", "90"]
    two = agent(broker, "examples/net/handover.tr", "two", *common, "--wait-for", "one@lab",
                "--task", "work(arm2, [5, 4], table2, one@lab, second)",
                trace=tmp_path / "two.jsonl", ready=False)
    one = agent(broker, "examples/net/handover.tr", "one", *common, "--wait-for", "two@lab",
                "--task", "work(arm1, [1, 2, 3], table1, two@lab, first)",
                trace=tmp_path / "one.jsonl")

    def built() -> bool:
        t = state(watch).get("towers", {})
        return t.get("table1") == [[1, 2, 3]] and t.get("table2") == [[5, 4]]
    try:
        assert watch.wait(built, 80), (state(watch), one.err(), two.err())
    finally:
        assert one.stop() == 0 and two.stop() == 0
        sim.stop()
    s = state(watch)
    assert s["safety"] == [], s["safety"]
    # they coordinated by messages: each asked the other for a block, the token went round
    sent = {name: [e["message"] for e in trace_events(tmp_path / f"{name}.jsonl", "sent")]
            for name in ("one", "two")}
    assert "want(1)" in sent["one"] and "want(5)" in sent["two"]
    assert "token" in sent["one"] and "token" in sent["two"]
    watch.close()


def test_simulator_reports_bad_controls_and_carries_on(broker: BrokerProc) -> None:
    watch = Peer(broker)
    watch.subscribe("teleor/robot/tough/state")
    sim = serve(broker, "tough", "--agent", "boss@lab")
    try:
        topic = "teleor/robot/tough/controls"
        watch.publish(topic, b"not json")
        watch.publish(topic, json.dumps({"from": "boss@lab", "id": "1", "sent": 0,
                                         "control": "go(arm1)"}))
        watch.publish(topic, json.dumps({"from": "thief@lab", "id": "2", "sent": 0,
                                         "control": "start(pickup(arm1, 2, table1))"}))
        watch.publish(topic, json.dumps({"from": "boss@lab", "id": "3", "sent": 0,
                                         "control": "start(pickup(arm1, 2, table1))"}))
        assert watch.wait(lambda: state(watch).get("controls") == 1
                          and state(watch).get("refused") == 1, 10), state(watch)
        assert state(watch)["arms"]["arm1"]["action"] is not None
    finally:
        sim.stop()
    assert "[net-bad-json]" in sim.err() and "[net-bad-control]" in sim.err()
    assert "thief@lab refused" in sim.err()
    watch.close()


def test_agent_follows_its_robots_presence(broker: BrokerProc, tmp_path: Path) -> None:
    sim = serve(broker, "gone")
    a = agent(broker, f"{P}/tasks.tr", "watcher", "--robot", "mqtt:gone",
              trace=tmp_path / "t.jsonl")
    try:
        sim.stop()
        a.wait_for("robot gone is offline (shut down)", 10, stream="err")
    finally:
        a.stop()
    ev = [(e["address"], e["online"]) for e in trace_events(tmp_path / "t.jsonl", "presence")
          if e["address"].startswith("robot:")]
    assert ev == [("robot:gone", True), ("robot:gone", False)]
