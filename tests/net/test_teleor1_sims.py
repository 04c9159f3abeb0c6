"""A teleor agent drives the authors' own TeleoR 1.0 simulators, unchanged, over Pedro
(slow: the simulators animate in real time).  Each runs headless under Xvfb, from the test's
own copy (twoArmSim.py's one Python 2 print statement made a call there); its Pedro client
is the authors' pedroclient.py, told the test router's port by a shim module of the test's
(the simulators connect to port 4550, which a shared machine cannot give each test).

- twoArmSim.py: two tower tasks, each needing a block from the shared table, are built;
- oneArmSim.py: two tower tasks on one arm;
- bottles_centre_env.py (one robot): percepts come and the robot obeys.

Each simulator stops at a message it does not know: none must show up in its output.  The
tower runs' traces pass ``teleor conform``."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.needs import needs
from tests.net.broker import PY, ROOT, trace_events
from tests.net.nets import Agent
from tests.net.pedro_router import (PEDRO_MISSING, SIMS_MISSING, PedroProc, pedro_binary,
                                    sims_dir)

pytestmark = pytest.mark.slow
P = ROOT / "tests" / "net" / "programs"

SHIM = '''"""The authors' pedroclient, with the test router's port (PEDRO_PORT) as its default."""
import importlib.util as _u, os as _os
_spec = _u.spec_from_file_location("_authors_pedroclient", _os.environ["AUTHORS_PEDROCLIENT"])
_m = _u.module_from_spec(_spec)
_spec.loader.exec_module(_m)
globals().update({k: v for k, v in vars(_m).items() if not k.startswith("__")})
_Base = _m.PedroClient


class PedroClient(_Base):
    def __init__(self, machine="localhost", port=None, is_async=True):
        _Base.__init__(self, machine, int(_os.environ["PEDRO_PORT"]) if port is None
                       else port, is_async)
'''


def _python_tk() -> str | None:
    for py in ("/usr/bin/python3", shutil.which("python3") or "", sys.executable):
        if py and subprocess.run([py, "-c", "import tkinter"], capture_output=True).returncode == 0:
            return py
    return None


@pytest.fixture
def router(tmp_path: Path) -> PedroProc:
    needs(pedro_binary() is not None, PEDRO_MISSING)
    needs(sims_dir() is not None, SIMS_MISSING)
    needs(shutil.which("xvfb-run"), "xvfb-run (Debian: apt-get install xvfb)")
    needs(_python_tk(), "Python's tkinter (Debian: apt-get install python3-tk)")
    r = PedroProc(tmp_path / "pedro").start()
    yield r  # type: ignore[misc]
    r.stop()


class Sim:
    """One of the authors' simulators, from the test's copy, under xvfb-run."""

    def __init__(self, router: PedroProc, name: str, tmp: Path, *args: str) -> None:
        src = sims_dir()
        assert src is not None
        tmp.mkdir(parents=True, exist_ok=True)
        text = (src / name).read_text()
        if name == "twoArmSim.py":       # its one Python 2 statement, made a call
            old = 'print "arm {0}  STOP ---- going home".format(self.i)'
            assert text.count(old) == 1
            text = text.replace(old, 'print("arm {0}  STOP ---- going home".format(self.i))')
        (tmp / name).write_text(text)
        (tmp / "pedroclient.py").write_text(SHIM)
        py = _python_tk()
        assert py is not None
        env = dict(os.environ, PEDRO_PORT=str(router.port),
                   AUTHORS_PEDROCLIENT=str(src / "pedroclient.py"), PYTHONUNBUFFERED="1")
        self.log = tmp / "sim.out"
        self.p = subprocess.Popen(["xvfb-run", "-a", py, name, *args], cwd=tmp, env=env,
                                  stdout=open(self.log, "w"), stderr=subprocess.STDOUT,
                                  start_new_session=True)

    def output(self) -> str:
        return self.log.read_text(errors="replace")

    def wait_registered(self, router: PedroProc, name: str, timeout: float = 30.0) -> None:
        """Until the simulator has registered its Pedro name (the router's log says so)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if f"register: {name} " in (router.dir / "pedro.log").read_text(errors="replace"):
                return
            if self.p.poll() is not None:
                raise AssertionError(f"the simulator exited:\n{self.output()}")
            time.sleep(0.1)
        raise AssertionError(f"the simulator did not register {name}:\n{self.output()}")

    def stop(self) -> None:
        import signal
        if self.p.poll() is None:
            os.killpg(self.p.pid, signal.SIGTERM)
            try:
                self.p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(self.p.pid, signal.SIGKILL)
                self.p.wait()


def _agent(router: PedroProc, program: Path, robot: str, tasks: list[str], trace: Path,
           *extra: str) -> Agent:
    args = [PY, "-m", "teleor", "agent", str(program), "--name", "builder", "--broker",
            router.url, "--robot", f"pedro:{robot}", "--quiet", "--trace", str(trace), *extra]
    for t in tasks:
        args += ["--task", t]
    return Agent(args)


def _unknown(out: str) -> list[str]:
    """What the simulator choked on (it asserts on an unknown message or action)."""
    return [line for line in out.splitlines()
            if "Traceback" in line or "AssertionError" in line or "COMMAND:" in line]


def _conforms(trace: Path, program: Path | None) -> None:
    """``teleor conform`` (with ``program``: the resource sets its task-atomic calls may
    ask for; without, the trace's own)."""
    r = subprocess.run([PY, "-m", "teleor", "conform", str(trace)]
                       + (["--program", str(program)] if program is not None else []),
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr


def test_a_teleor_agent_builds_towers_in_twoArmSim(router: PedroProc, tmp_path: Path) -> None:
    sim = Sim(router, "twoArmSim.py", tmp_path / "sim")
    trace = tmp_path / "t.jsonl"
    program = P / "towers1.qlg"
    try:
        sim.wait_registered(router, "twoArmSim")
        a = _agent(router, program, "twoArmSim",
                   ["t1=make_tower(arm1, [5, 2, 3], table1)",
                    "t2=make_tower(arm2, [6, 11, 12], table2)"], trace,
                   "--until-done", "--settle", "1", "--max-time", "150")
        assert a.wait(200) == 0, (a.out(), a.err(), sim.output()[-3000:])
        assert "done: every task's goal holds" in a.out()
    finally:
        sim.stop()
    out = sim.output()
    assert not _unknown(out), _unknown(out)
    assert "start_action t1 pickup(arm1, 5, shared)" in out, out[-3000:]
    assert "start_action t2 pickup(arm2, 6, shared)" in out
    assert "[net-" not in a.err(), a.err()
    # both tasks held the shared table, one at a time: the arbiter made one of them wait
    waits = [e for e in trace_events(trace, "arbiter") if any(
        t.get("status") == "waiting" for t in e["tasks"].values())]
    assert waits
    _conforms(trace, program)


def test_a_teleor_agent_builds_towers_in_oneArmSim(router: PedroProc, tmp_path: Path) -> None:
    sim = Sim(router, "oneArmSim.py", tmp_path / "sim")
    trace = tmp_path / "t.jsonl"
    program = P / "towers_one1.qlg"
    try:
        sim.wait_registered(router, "oneArmSim")
        a = _agent(router, program, "oneArmSim",
                   ["makeTower([3, 2, 1])", "makeTower([6, 5])"], trace,
                   "--until-done", "--settle", "1", "--max-time", "150")
        assert a.wait(200) == 0, (a.out(), a.err(), sim.output()[-3000:])
    finally:
        sim.stop()
    out = sim.output()
    assert not _unknown(out), _unknown(out)
    assert "[net-" not in a.err(), a.err()
    # (not --program: conform does not yet take the agent-wide lock, {all__}, of a task
    # atomic procedure without resource parameters as one of the program's resource sets)
    _conforms(trace, None)


def test_a_teleor_agent_drives_the_bottle_collector_world(router: PedroProc,
                                                          tmp_path: Path) -> None:
    """bottles_centre_env.py starts with no bottles (a user clicks some in): the agent's
    collector searches, turning, on the percepts the world sends in the updates
    convention; the world obeys each action and knows every message."""
    sim = Sim(router, "bottles_centre_env.py", tmp_path / "sim", "one")
    trace = tmp_path / "t.jsonl"
    program = ROOT / "examples" / "bottle_collector.qlg"
    try:
        sim.wait_registered(router, "env")
        a = _agent(router, program, "env", ["deliver()"], trace, "--max-time", "8")
        assert a.wait(60) == 0, (a.err(), sim.output()[-3000:])
    finally:
        sim.stop()
    out = sim.output()
    assert not _unknown(out), _unknown(out)
    assert "r0 : start_action open_gripper" in out and "r0 : start_action turn(left" in out
    batches = trace_events(trace, "percepts")
    seen = {f.split("(")[0] for b in batches for f in b["facts"]}
    assert {"see_at", "gripper_open"} <= seen, seen
    assert not any(b["rejected"] for b in batches)
    # (one task and no task-atomic procedure: nothing is arbitrated, so the trace has no
    # arbiter events for `teleor conform` to check)
