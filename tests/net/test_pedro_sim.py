"""sim2d as a robot of TeleoR 1.0's robot interface on a Pedro router (sim2d/pedro_robot.py),
spoken to by the authors' own Pedro client: initialise_ and percepts, actions(Task, List)
as start/modify/stop, a message it does not know noted once, and finish as the fail-safe.
(Slow: the world runs in real time.)"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest

from tests.needs import needs
from tests.net.broker import PY, Proc
from tests.net.pedro_router import PEDRO_MISSING, AuthorsPeer, PedroProc, pedro_binary

pytestmark = pytest.mark.slow


def _state(path: Path) -> dict[str, Any]:
    for _ in range(50):
        try:
            return dict(json.loads(path.read_text()))
        except (OSError, ValueError):
            time.sleep(0.1)
    return {}


def test_sim2d_serves_teleor1s_robot_interface(tmp_path: Path) -> None:
    needs(pedro_binary() is not None, PEDRO_MISSING)
    r = PedroProc(tmp_path / "pedro").start()
    state = tmp_path / "state.json"
    layout = tmp_path / "layout.json"
    layout.write_text(json.dumps({"table1": [[2, 3], [1]], "shared": [], "table2": [[4]]}))
    sim = Proc([PY, "-m", "sim2d.serve", "--broker", r.url, "--robot", "arms", "--profile",
                "teleor1", "--layout", str(layout), "--convention", "updates",
                "--state-file", str(state)])
    peer = AuthorsPeer(r.port, "driver1")
    arms = f"arms@'{peer.host}'"

    def arm1() -> Any:
        return _state(state).get("arms", {}).get("arm1", {}).get("action")
    try:
        assert peer.send(arms, "initialise_") == 1
        assert peer.wait(lambda: any("r_(on(3, 2))" in m for m in peer.messages())), \
            (peer.messages(), sim.err())
        first = peer.messages()[0]
        assert "r_(on_table(2, table1))" in first and "r_(on_table(1, table1))" in first
        assert peer.send(arms, "actions(t1, [pickup(arm1, 3, table1)])") == 1
        assert peer.wait(lambda: arm1() is not None and "3" in arm1()), _state(state)
        assert peer.send(arms, "locked_resources([res_(t1, [arm1])])") == 1
        assert peer.send(arms, "locked_resources([])") == 1
        assert peer.wait(lambda: any(m.startswith("f_(") or "f_(" in m
                                     for m in peer.messages()[1:]), 15), peer.messages()
        assert peer.send(arms, "finish") == 1
        assert peer.wait(lambda: _state(state).get("failsafes"), 10), _state(state)
    finally:
        peer.close()
        sim.stop()
        r.stop()
    st = _state(state)
    assert "fail-safe: agent driver1@" in st["failsafes"][0]
    assert all(a["action"] is None for a in st["arms"].values()), st["arms"]
    noted = [n for n in st["notes"] if "ignored `locked_resources" in n]
    assert len(noted) == 1, st["notes"]            # a kind of message is noted once
    assert st["safety"] == []
