"""A real MQTT broker for tests: mosquitto on a free loopback port (persistent, so a
restart keeps sessions and queued messages), or the embedded amqtt broker when mosquitto
is not installed.  Processes (agents, the simulator) run as subprocesses; a test peer is
a paho client."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import paho.mqtt.client as paho
from paho.mqtt.enums import CallbackAPIVersion

ROOT = Path(__file__).resolve().parent.parent.parent
PY = sys.executable


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _amqtt() -> list[str] | None:
    """The embedded broker's command: amqtt importable here, or an `amqtt` on PATH."""
    try:
        import amqtt  # noqa: F401
        return [PY, "-m", "amqtt.scripts.broker_script"]
    except ImportError:
        exe = shutil.which("amqtt")
        return [exe] if exe else None


def which_broker() -> str | None:
    """mosquitto if installed, else amqtt; TELEOR_TEST_BROKER=amqtt forces the fallback."""
    want = os.environ.get("TELEOR_TEST_BROKER")
    if want != "amqtt" and (shutil.which("mosquitto") or Path("/usr/sbin/mosquitto").exists()):
        return "mosquitto"
    return "amqtt" if _amqtt() is not None else None


class BrokerProc:
    def __init__(self, workdir: Path, extra: str = "", port: int | None = None,
                 anonymous: bool = True) -> None:
        kind = which_broker()
        assert kind is not None
        self.kind = kind
        self.dir = workdir
        self.port = port or free_port()
        self.extra = extra
        self.anonymous = anonymous
        self.proc: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"mqtt://127.0.0.1:{self.port}"

    def start(self) -> "BrokerProc":
        self.dir.mkdir(parents=True, exist_ok=True)
        log = open(self.dir / "broker.log", "ab")
        if self.kind == "mosquitto":
            conf = self.dir / "mosquitto.conf"
            import getpass
            conf.write_text(f"per_listener_settings false\n"
                            f"allow_anonymous {'true' if self.anonymous else 'false'}\n"
                            f"listener {self.port} 127.0.0.1\n"
                            f"user {getpass.getuser()}\n"
                            f"persistence true\npersistence_location {self.dir}/\n"
                            f"autosave_interval 1\nset_tcp_nodelay true\n{self.extra}")
            exe = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
            cmd = [exe, "-c", str(conf)]
        else:
            conf = self.dir / "amqtt.yaml"
            conf.write_text(f"listeners:\n  default:\n    type: tcp\n    bind: "
                            f"127.0.0.1:{self.port}\nplugins:\n  amqtt.plugins.authentication."
                            f"AnonymousAuthPlugin:\n    allow_anonymous: true\n")
            cmd = [*(_amqtt() or []), "-c", str(conf)]
        self.proc = subprocess.Popen(cmd, stdout=log, stderr=log)
        end = time.monotonic() + 10
        while time.monotonic() < end:
            try:
                socket.create_connection(("127.0.0.1", self.port), 0.2).close()
                return self
            except OSError:
                if self.proc.poll() is not None:
                    raise RuntimeError(f"{self.kind} exited: "
                                       f"{(self.dir / 'broker.log').read_text()[-2000:]}")
                time.sleep(0.05)
        raise RuntimeError(f"{self.kind} did not start on port {self.port}")

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc = None

    def restart(self, down: float = 0.5) -> None:
        self.stop()
        time.sleep(down)
        self.start()


class Proc:
    """A subprocess (an agent or the simulator) whose output lines are collected."""

    def __init__(self, args: list[str], ready: str | None = "online at",
                 timeout: float = 15.0, env: dict[str, str] | None = None) -> None:
        self.args = args
        self.lines: list[str] = []
        self.errs: list[str] = []
        self.p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True, cwd=ROOT, env={**os.environ, **(env or {})})
        self._threads = [threading.Thread(target=self._read, args=(self.p.stdout, self.lines),
                                          daemon=True),
                         threading.Thread(target=self._read, args=(self.p.stderr, self.errs),
                                          daemon=True)]
        for t in self._threads:
            t.start()
        if ready is not None:
            self.wait_for(ready, timeout)

    @staticmethod
    def _read(stream: Any, into: list[str]) -> None:
        for line in stream:
            into.append(line.rstrip("\n"))

    def out(self) -> str:
        return "\n".join(self.lines)

    def err(self) -> str:
        return "\n".join(self.errs)

    def wait_for(self, text: str, timeout: float = 15.0, stream: str = "out") -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            src = self.lines if stream == "out" else self.errs
            for line in list(src):
                if text in line:
                    return line
            if self.p.poll() is not None:
                time.sleep(0.1)
                src = self.lines if stream == "out" else self.errs
                if any(text in line for line in src):
                    return next(line for line in src if text in line)
                raise AssertionError(f"exited {self.p.returncode} before `{text}`:\n"
                                     f"{self.out()}\n{self.err()}")
            time.sleep(0.02)
        raise AssertionError(f"no `{text}` within {timeout} s:\n{self.out()}\n{self.err()}")

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 15.0) -> int:
        if self.p.poll() is None:
            self.p.send_signal(sig)
        try:
            rc = self.p.wait(timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            rc = self.p.wait()
        for t in self._threads:
            t.join(2)
        return rc

    def wait(self, timeout: float = 60.0) -> int:
        try:
            rc = self.p.wait(timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            self.p.wait()
            raise AssertionError(f"did not exit within {timeout} s:\n{self.out()}\n{self.err()}")
        for t in self._threads:
            t.join(2)
        return rc


def agent(broker: BrokerProc, program: str, name: str, *extra: str, host: str = "lab",
          trace: Path | None = None, ready: bool = True) -> Proc:
    args = [PY, "-m", "teleor", "agent", program, "--name", name, "--host", host,
            "--broker", broker.url, "--quiet", *extra]
    if trace is not None:
        args += ["--trace", str(trace)]
    return Proc(args, "online at" if ready else None)


def serve(broker: BrokerProc, robot: str, *extra: str) -> Proc:
    return Proc([PY, "-m", "sim2d.serve", "--broker", broker.url, "--robot", robot, *extra])


class Peer:
    """A test's own MQTT client: publishes raw payloads, records what arrives."""

    def __init__(self, broker: BrokerProc, client_id: str = "", address: str | None = None,
                 root: str = "teleor", user: tuple[str, str] | None = None) -> None:
        self.got: list[tuple[str, bytes]] = []
        self._cv = threading.Condition()
        self.c = paho.Client(CallbackAPIVersion.VERSION2, client_id=client_id,
                             clean_session=not client_id)
        self.c.on_message = self._on
        if user is not None:
            self.c.username_pw_set(*user)
        self.address = address
        self.root = root
        self.c.connect("127.0.0.1", broker.port)
        self.c.loop_start()
        if address is not None:   # an agent address, online, with its inbox subscribed
            name, host = address.split("@")
            self.subscribe(f"{root}/agent/{host}/{name}/inbox")
            self.publish(f"{root}/agent/{host}/{name}/presence",
                         json.dumps({"address": address, "online": True}).encode(), True)

    def _on(self, client: Any, userdata: Any, msg: Any) -> None:
        with self._cv:
            self.got.append((msg.topic, bytes(msg.payload)))
            self._cv.notify_all()

    def subscribe(self, topic: str) -> None:
        rc, mid = self.c.subscribe(topic, 1)
        time.sleep(0.1)

    def publish(self, topic: str, payload: bytes | str, retain: bool = False) -> None:
        self.c.publish(topic, payload, qos=1, retain=retain).wait_for_publish(5)

    def send(self, to: str, msg: str, mid: str | None = None) -> str:
        import uuid
        name, host = to.split("@")
        mid = mid or str(uuid.uuid4())
        self.publish(f"{self.root}/agent/{host}/{name}/inbox",
                     json.dumps({"from": self.address, "to": to, "msg": msg, "id": mid,
                                 "sent": time.time()}))
        return mid

    def payloads(self, topic_part: str) -> list[dict[str, Any]]:
        with self._cv:
            return [json.loads(p) for t, p in self.got if topic_part in t]

    def controls(self) -> list[str]:
        """The controls received on robot topics, in order (an agent's acks left out)."""
        return [p["control"] for p in self.payloads("/controls") if "control" in p]

    def acks(self) -> list[float]:
        return [p["ack"] for p in self.payloads("/controls") if "ack" in p]

    def wait(self, pred: Any, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        with self._cv:
            while not pred():
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(min(left, 0.1))
            return True

    def close(self) -> None:
        if self.address is not None:
            name, host = self.address.split("@")
            self.publish(f"{self.root}/agent/{host}/{name}/presence", b"", True)
        self.c.disconnect()
        self.c.loop_stop()


def trace_events(path: Path, kind: str | None = None) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            e = json.loads(line)
        except json.JSONDecodeError:
            continue   # a line being written
        if kind is None or e.get("event") == kind:
            out.append(e)
    return out


def wait_until(pred: Any, timeout: float = 10.0, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())
