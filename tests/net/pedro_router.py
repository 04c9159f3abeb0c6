"""The Pedro router for tests, and TeleoR 1.0's own pieces around it.

- :class:`PedroProc`: the Pedro server of the TeleoR 1.0 build (``.tools/teleor1``, made by
  ``make oracle``) on a free loopback port, in the foreground so a test can stop and
  restart it by its own pid;
- :class:`AuthorsPeer`: a test peer that is the authors' own Python client
  (``pedroclient.py`` of the build), so that teleor's client is checked against theirs,
  not against itself;
- :class:`FakeRouter`: a router of the test's own that does the handshake and then sends
  whatever bytes the test gives it (bad input: half lines, oversized lines, garbage);
- :func:`teleor1_home`, :func:`sims_dir`: where the build and the authors' simulators are.

Where things are looked for: the build at ``$TELEOR1_HOME``, else ``.tools/teleor1`` in the
repository; the Pedro binary at ``$PEDRO``, else in the build; the authors' simulators at
``$TELEOR1_SIMS``, else ``shared/reference/teleor1-sims`` beside the repository (or
beside the checkout a worktree belongs to).
"""

from __future__ import annotations

import importlib.util
import os
import queue
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

ROOT = Path(__file__).resolve().parent.parent.parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def teleor1_home() -> Path:
    env = os.environ.get("TELEOR1_HOME")
    return Path(env) if env else ROOT / ".tools" / "teleor1"


def pedro_binary() -> Path | None:
    env = os.environ.get("PEDRO")
    p = Path(env) if env else teleor1_home() / "pedro" / "bin" / "pedro"
    return p if p.is_file() and os.access(p, os.X_OK) else None


def teleor1_built() -> bool:
    h = teleor1_home()
    return (h / "qp" / "bin" / "qem").is_file() and (h / "qulog" / "bin" / "teleor.qx").is_file()


PEDRO_MISSING = ("the Pedro router of the TeleoR 1.0 build (.tools/teleor1/pedro/bin/pedro): "
                 "run `make oracle`, or set PEDRO or TELEOR1_HOME")
TELEOR1_MISSING = ("TeleoR 1.0 built at .tools/teleor1 (qp/bin/qem, qulog/bin/teleor.qx): run "
                   "`make oracle`, or set TELEOR1_HOME")


def sims_dir() -> Path | None:
    env = os.environ.get("TELEOR1_SIMS")
    cands = [Path(env)] if env else []
    for base in (ROOT.parent, ROOT.parent.parent, Path("/work")):
        cands.append(base / "shared" / "reference" / "teleor1-sims")
    for c in cands:
        if (c / "twoArmSim.py").is_file() and (c / "pedroclient.py").is_file():
            return c
    return None


SIMS_MISSING = ("the authors' TeleoR 1.0 simulators (twoArmSim.py, pedroclient.py): set "
                "TELEOR1_SIMS, or put them at ../shared/reference/teleor1-sims")


def authors_client() -> ModuleType | None:
    """The authors' pedroclient module (from the build, else beside the simulators)."""
    cands = [teleor1_home() / "qulog" / "bin" / "pedroclient.py"]
    sd = sims_dir()
    if sd is not None:
        cands.append(sd / "pedroclient.py")
    for c in cands:
        if c.is_file():
            spec = importlib.util.spec_from_file_location("_authors_pedroclient", c)
            assert spec is not None and spec.loader is not None
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)
            return mod
    return None


class PedroProc:
    """The Pedro server on a free port (``-L stdout``: it stays in the foreground)."""

    def __init__(self, workdir: Path, port: int | None = None) -> None:
        exe = pedro_binary()
        assert exe is not None
        self.exe = exe
        self.dir = workdir
        self.port = port or free_port()
        self.proc: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"pedro://127.0.0.1:{self.port}"

    def start(self) -> "PedroProc":
        self.dir.mkdir(parents=True, exist_ok=True)
        log = open(self.dir / "pedro.log", "ab")
        self.proc = subprocess.Popen([str(self.exe), "-P", str(self.port), "-L", "stdout"],
                                     stdout=log, stderr=subprocess.STDOUT, cwd=self.dir,
                                     start_new_session=True)
        end = time.monotonic() + 10
        while time.monotonic() < end:
            try:
                s = socket.create_connection(("127.0.0.1", self.port), 0.2)
                s.recv(100)      # the server's info line: it is up
                s.close()
                return self
            except OSError:
                if self.proc.poll() is not None:
                    raise RuntimeError(f"pedro exited: "
                                       f"{(self.dir / 'pedro.log').read_text()[-2000:]}")
                time.sleep(0.05)
        raise RuntimeError(f"pedro did not start on port {self.port}")

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc = None

    def restart(self, down: float = 0.5, within: float = 90.0) -> None:
        """Stop, then start on the same port.  Pedro does not set SO_REUSEADDR, and it
        closes each client's info connection itself, so its port stays in TIME_WAIT for
        up to a minute: it is tried again until it binds."""
        self.stop()
        time.sleep(down)
        end = time.monotonic() + within
        while True:
            try:
                self.start()
                return
            except RuntimeError:
                if time.monotonic() > end:
                    raise
                time.sleep(1.0)


class AuthorsPeer:
    """A peer that is the authors' own Pedro client: registers ``name``, sends p2p messages
    and notifications, subscribes, and records every line it gets (as text)."""

    def __init__(self, port: int, name: str | None = None) -> None:
        pc = authors_client()
        assert pc is not None
        self.pc = pc
        self.c = pc.PedroClient("127.0.0.1", port, False)   # read by our thread, below
        self.name = name
        if name is not None:
            assert self.c.register(name) == 1, f"could not register {name}"
        self.got: list[tuple[str, int]] = []
        self._cv = threading.Condition()
        self._closed = False
        threading.Thread(target=self._read, daemon=True).start()

    @property
    def host(self) -> str:
        return str(self.c.my_machine_name)

    @property
    def address(self) -> str:
        return f"{self.name}@{self.host}"

    def _read(self) -> None:
        while not self._closed:
            try:
                ready = self.c.notification_ready()
                got = self.c.get_notification() if ready else None
            except Exception:
                return
            if got is None:
                time.sleep(0.01)
                continue
            with self._cv:
                self.got.append(got)
                self._cv.notify_all()

    def send(self, to: str, msg: str) -> int:
        """A p2p message (``to``: name@host, name@'ip', or a bare name on this host)."""
        if "@" in to:
            name, host = to.split("@", 1)
            if not host.startswith("'"):
                host = f"'{host}'"
            to = f"{name}@{host}"
        return int(self.c.p2p(to, msg))

    def notify(self, msg: str) -> int:
        return int(self.c.notify(msg))

    def subscribe(self, head: str, goal: str = "true", rock: int = 0) -> int:
        return int(self.c.subscribe(head, goal, rock))

    def terms(self) -> list[Any]:
        with self._cv:
            return [self.c.parse_string(t) for t, _ in self.got]

    def messages(self) -> list[str]:
        """The p2p messages' contents, as text."""
        out = []
        for t in self.terms():
            if t is not None and getattr(t, "get_type", lambda: -1)() == self.pc.PObject.structtype \
                    and t.functor.val == "p2pmsg":
                out.append(str(t.args[2]))
        return out

    def notifications(self) -> list[str]:
        with self._cv:
            return [t for t, rock in self.got if not t.startswith("p2pmsg(")]

    def wait(self, pred: Callable[[], bool], timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.02)
        return bool(pred())

    def close(self) -> None:
        self._closed = True
        time.sleep(0.03)
        try:
            self.c.disconnect()
        except Exception:
            pass


class FakeRouter:
    """A router of the test's own: it does Pedro's handshake, acks every request with 1
    (subscriptions with their rock's number), records the requests, and sends the client
    whatever the test writes with :meth:`send`.  :meth:`vanish` closes the connection."""

    def __init__(self) -> None:
        self.info = socket.socket()
        self.info.bind(("127.0.0.1", 0))
        self.info.listen(5)
        self.ack_srv = socket.socket()
        self.ack_srv.bind(("127.0.0.1", 0))
        self.ack_srv.listen(5)
        self.data_srv = socket.socket()
        self.data_srv.bind(("127.0.0.1", 0))
        self.data_srv.listen(5)
        self.port = int(self.info.getsockname()[1])
        self.requests: queue.Queue[str] = queue.Queue()
        self.log: list[str] = []
        self.connections = 0
        self._conn: tuple[socket.socket, socket.socket] | None = None
        self._ready = threading.Event()
        self._stop = False
        threading.Thread(target=self._serve, daemon=True).start()

    @property
    def url(self) -> str:
        return f"pedro://127.0.0.1:{self.port}"

    def _serve(self) -> None:
        while not self._stop:
            try:
                c, _ = self.info.accept()
            except OSError:
                return
            c.sendall(f"127.0.0.1 {self.ack_srv.getsockname()[1]} "
                      f"{self.data_srv.getsockname()[1]}\n".encode())
            c.close()
            ack, _ = self.ack_srv.accept()
            ack.sendall(b"4242\n")
            data, _ = self.data_srv.accept()
            buf = b""
            while b"\n" not in buf:
                buf += data.recv(64)
            data.sendall(b"ok\n")
            self.connections += 1
            self._conn = (ack, data)
            self._ready.set()
            threading.Thread(target=self._requests, args=(ack, data), daemon=True).start()

    def _requests(self, ack: socket.socket, data: socket.socket) -> None:
        buf = b""
        while True:
            try:
                chunk = data.recv(65536)
            except OSError:
                return
            if not chunk:
                return
            buf += chunk
            while b"\n" in buf:
                line, _, buf = buf.partition(b"\n")
                text = line.decode()
                self.log.append(text)
                self.requests.put(text)
                n = 1
                if text.startswith("subscribe("):
                    n = int(text.rstrip(")").rsplit(",", 1)[1])
                try:
                    ack.sendall(f"{n}\n".encode())
                except OSError:
                    return

    def wait_connected(self, n: int = 1, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.connections >= n:
                return True
            time.sleep(0.02)
        return False

    def send(self, data: bytes) -> None:
        assert self._conn is not None
        self._conn[1].sendall(data)

    def vanish(self) -> None:
        if self._conn is not None:
            for s in self._conn:
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                s.close()
            self._conn = None

    def requested(self, pred: Callable[[str], bool], timeout: float = 10.0) -> str | None:
        end = time.monotonic() + timeout
        seen = 0
        while time.monotonic() < end:
            for text in self.log[seen:]:
                if pred(text):
                    return text
            seen = len(self.log)
            time.sleep(0.02)
        return None

    def close(self) -> None:
        self._stop = True
        self.vanish()
        for s in (self.info, self.ack_srv, self.data_srv):
            s.close()
