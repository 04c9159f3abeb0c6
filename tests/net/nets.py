"""One router of either kind, for the tests of what both transports do alike: agents
(``teleor agent`` processes), test peers and a stand-in robot, each spoken to in that
transport's own terms (an MQTT peer is a paho client; a Pedro peer is the authors' own
Pedro client, so that teleor's client is checked against theirs)."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any, Callable

from tests.net.broker import PY, BrokerProc, Peer, Proc
from tests.net.pedro_router import AuthorsPeer, PedroProc

ONLINE = re.compile(r"teleor agent (\S+): online at")


class Agent(Proc):
    @property
    def address(self) -> str:
        for line in self.lines:
            m = ONLINE.search(line)
            if m:
                return m.group(1)
        raise AssertionError(f"no `online at` line:\n{self.out()}\n{self.err()}")


class NetPeer:
    """A test's peer: sends messages, publishes, and records the messages it gets."""
    address: str

    def send(self, to: str, msg: str) -> None:
        raise NotImplementedError

    def publish(self, msg: str) -> None:
        raise NotImplementedError

    def messages(self) -> list[str]:
        raise NotImplementedError

    def wait(self, pred: Callable[[], bool], timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.02)
        return bool(pred())

    def close(self) -> None:
        raise NotImplementedError


class MqttPeer(NetPeer):
    def __init__(self, broker: BrokerProc, name: str) -> None:
        self.address = f"{name}@test"
        self.p = Peer(broker, address=self.address)

    def send(self, to: str, msg: str) -> None:
        self.p.send(to, msg)

    def publish(self, msg: str) -> None:
        import uuid
        m = re.match(r"([a-z][A-Za-z0-9_]*)(?:\((.*)\))?$", msg)
        assert m is not None
        arity = 0 if m.group(2) is None else len(_split_args(m.group(2)))
        self.p.publish(f"teleor/pub/{m.group(1)}/{arity}", json.dumps(
            {"from": self.address, "to": "pedro", "msg": msg, "id": str(uuid.uuid4()),
             "sent": time.time()}))

    def messages(self) -> list[str]:
        return [m["msg"] for m in self.p.payloads("/inbox")]

    def close(self) -> None:
        self.p.close()


def _split_args(text: str) -> list[str]:
    depth, out, cur = 0, [], ""
    for ch in text:
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur)
            cur = ""
        else:
            cur += ch
    return out + [cur]


def to_pedro(text: str) -> str:
    """A term in teleor's syntax, as Pedro's (handles name @ host, f() as f('$none_'))."""
    from teleor.logic import prolog_text
    from teleor.net.wire import bare_parser
    return prolog_text.write(bare_parser()(text))


def from_pedro(text: str) -> str:
    from teleor.logic import prolog_text
    from teleor.logic.terms import term_text
    return term_text(prolog_text.from_wire(prolog_text.read(text)))


class PedroPeer(NetPeer):
    def __init__(self, router: PedroProc, name: str) -> None:
        self.a = AuthorsPeer(router.port, name)
        self.address = f"{name}@{self.a.host}"

    def send(self, to: str, msg: str) -> None:
        assert self.a.send(to, to_pedro(msg)) == 1, f"the router refused {msg} to {to}"

    def publish(self, msg: str) -> None:
        assert self.a.notify(to_pedro(msg)) == 1

    def messages(self) -> list[str]:
        return [from_pedro(m) for m in self.a.messages()]

    def close(self) -> None:
        self.a.close()


class RobotPeer:
    """A stand-in robot: sends percepts (full sets), and works out which actions run
    from the controls it gets."""

    def percepts(self, facts: list[str]) -> None:
        raise NotImplementedError

    def current(self) -> set[str]:
        raise NotImplementedError

    def wait(self, pred: Callable[[], bool], timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.02)
        return bool(pred())

    def close(self) -> None:
        raise NotImplementedError


class MqttRobot(RobotPeer):
    def __init__(self, broker: BrokerProc, name: str) -> None:
        self.name = name
        self.p = Peer(broker)
        self.p.subscribe(f"teleor/robot/{name}/controls")
        self.t = 0.0

    def percepts(self, facts: list[str]) -> None:
        self.t += 1
        self.p.publish(f"teleor/robot/{self.name}/percepts",
                       json.dumps({"t": self.t, "percepts": facts}))

    def current(self) -> set[str]:
        now: set[str] = set()
        for c in self.p.controls():
            kind, _, rest = c.partition("(")
            act = rest[:-1]
            if kind == "start":
                now.add(act)
            elif kind == "stop":
                now.discard(act)
            elif kind == "modify":
                old, new = _split_args(act)
                now.discard(old.strip())
                now.add(new.strip())
        return now

    def started(self) -> bool:
        return True

    def close(self) -> None:
        self.p.close()


class PedroRobot(RobotPeer):
    """TeleoR 1.0's robot interface, with the authors' client: answers ``initialise_``,
    sends percepts to the agent's ``percepts`` thread, takes ``actions(Task, List)``."""

    def __init__(self, router: PedroProc, name: str) -> None:
        self.a = AuthorsPeer(router.port, name)
        self.handle: Any = None

    def _handle(self) -> Any:
        for t in self.a.terms():
            if t is not None and t.functor.val == "p2pmsg" and str(t.args[2]) == "initialise_":
                return t.args[1]
        return None

    def started(self) -> bool:
        return self._handle() is not None

    def percepts(self, facts: list[str]) -> None:
        assert self.wait(self.started), "no initialise_ from the agent"
        assert self.a.c.p2p(self._handle(),
                            "[" + ", ".join(to_pedro(f) for f in facts) + "]") == 1

    def current(self) -> set[str]:
        lists: dict[str, set[str]] = {}
        for t in self.a.terms():
            if t is None or t.functor.val != "p2pmsg":
                continue
            m = t.args[2]
            if m.get_type() == self.a.pc.PObject.structtype and m.functor.val == "actions":
                items = m.args[1].toList() if m.args[1].get_type() == \
                    self.a.pc.PObject.listtype else []
                lists[str(m.args[0])] = {str(i).replace("('$none_')", "()") for i in items}
        return set().union(*lists.values()) if lists else set()

    def finished(self) -> bool:
        return any(t is not None and t.functor.val == "p2pmsg" and str(t.args[2]) == "finish"
                   for t in self.a.terms())

    def close(self) -> None:
        self.a.close()


class Net:
    """A router of one kind and what a test needs on it."""

    def __init__(self, kind: str, router: BrokerProc | PedroProc) -> None:
        self.kind = kind
        self.router = router

    @property
    def url(self) -> str:
        return self.router.url

    def agent(self, program: str, name: str, *extra: str, trace: Path | None = None,
              ready: bool = True) -> Agent:
        args = [PY, "-m", "teleor", "agent", program, "--name", name, "--broker", self.url,
                "--quiet", *extra]
        if self.kind == "mqtt":
            args += ["--host", "lab"]
        if trace is not None:
            args += ["--trace", str(trace)]
        return Agent(args, "online at" if ready else None)

    def robot_option(self, name: str) -> str:
        return f"{self.kind}:{name}"

    def peer(self, name: str) -> NetPeer:
        if isinstance(self.router, BrokerProc):
            return MqttPeer(self.router, name)
        return PedroPeer(self.router, name)

    def robot(self, name: str) -> RobotPeer:
        if isinstance(self.router, BrokerProc):
            return MqttRobot(self.router, name)
        return PedroRobot(self.router, name)

    def restart(self) -> None:
        self.router.restart()

