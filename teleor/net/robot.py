"""A robot on the broker: :class:`MqttRobot` is the agent's RobotInterface whose controls
go out on ``teleor/robot/ROBOT/controls`` and whose percept batches come in on
``teleor/robot/ROBOT/percepts`` (the percept-script shapes, docs/percepts.md).  The robot
side (``python -m sim2d.serve`` or a real robot's bridge) reads the same JSON."""

from __future__ import annotations

from typing import Callable

from teleor.logic.terms import Term, term_text
from teleor.net.address import Address, Topics
from teleor.net.mqtt import Link
from teleor.net.wire import PerceptBatch, WireError, decode_percepts, encode_ack, encode_control


class MqttRobot:
    def __init__(self, link: Link, me: Address, robot: str, topics: Topics,
                 on_batch: Callable[[PerceptBatch], None],
                 on_error: Callable[[str, WireError], None],
                 on_presence: Callable[[bool, str], None] | None = None) -> None:
        self.link = link
        self.me = me
        self.robot = robot
        self.topic = topics.robot(robot, "controls")
        self.sent = 0
        self.on_batch = on_batch
        self.on_error = on_error
        self.last_t: float | None = None
        self.online: bool | None = None
        self.on_presence = on_presence
        link.subscribe(topics.robot(robot, "percepts"), self._percepts)
        link.subscribe(topics.robot(robot, "presence"), self._presence)

    def _presence(self, topic: str, payload: bytes) -> None:
        import json
        try:
            rec = json.loads(payload) if payload else {}
        except (ValueError, UnicodeDecodeError):
            rec = {}
        online = bool(rec.get("online")) if isinstance(rec, dict) else False
        reason = str(rec.get("reason", "")) if isinstance(rec, dict) else ""
        if online != self.online:
            self.online = online
            if self.on_presence is not None:
                self.on_presence(online, reason)

    def _percepts(self, topic: str, payload: bytes) -> None:
        try:
            batch = decode_percepts(payload)
        except WireError as err:
            self.on_error(topic, err)
            return
        self.last_t = batch.t
        self.on_batch(batch)

    def ack(self) -> None:
        """After the round that took the latest batch: its controls are out (a simulator
        in lockstep waits for this before it steps on)."""
        if self.last_t is not None:
            self.link.publish(self.topic, encode_ack(self.me, self.last_t))

    def _send(self, text: str) -> None:
        self.sent += 1
        self.link.publish(self.topic, encode_control(self.me, text))

    def start(self, action: Term) -> None:
        self._send(f"start({term_text(action)})")

    def stop(self, action: Term) -> None:
        self._send(f"stop({term_text(action)})")

    def modify(self, old: Term, new: Term) -> None:
        self._send(f"modify({term_text(old)}, {term_text(new)})")

    def do(self, action: Term) -> None:
        self._send(f"do({term_text(action)})")


class NoRobot:
    """An agent without a robot link: its controls are counted (and traced), not sent."""

    def __init__(self) -> None:
        self.sent = 0

    def start(self, action: Term) -> None:
        self.sent += 1

    def stop(self, action: Term) -> None:
        self.sent += 1

    def modify(self, old: Term, new: Term) -> None:
        self.sent += 1

    def do(self, action: Term) -> None:
        self.sent += 1
