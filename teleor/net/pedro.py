"""The Pedro transport: teleor's own client of Pedro, the message router of TeleoR 1.0.

**The protocol** (the Pedro server's, version 1.14).  A client connects to the server's
port (4550 by default) and reads one line, ``HOST ACKPORT DATAPORT``; it connects a second
socket to ACKPORT and reads its client id there; it connects a third to DATAPORT, writes
the id, and reads ``ok``.  From then on every request is one line of Prolog text on the
data socket, and the server answers each, in order, with one line on the ack socket: an
integer, 0 for a refusal.

====================================  ===========================================  ====
request                               meaning                                      ack
====================================  ===========================================  ====
``register(Name)``                    take the name on this machine                1 / 0
``deregister(Name)``                  give it back                                 1 / 0
``p2pmsg(To, From, Msg)``             a message to ``[Thread:]Name@Host``          1 / 0
``subscribe(Head, Body, Rock)``       a subscription                               its id
``unsubscribe(Id)``                   remove one                                   id / 0
any other term                        a notification (``Msg to pedro``)            1 / 0
====================================  ===========================================  ====

The server sends the client lines ``ROCK TERM``: a message addressed to it (rock 0,
``p2pmsg(To, From, Msg)``) or a notification that one of its subscriptions reaches (the
subscription's rock).  Lines are at most the server's size (1,024 bytes by default, its
``-S`` option); longer ones are refused.  An address's Host is matched against the
machine a client connected from: this client takes, as its host, the address the router
sees it at (``--host`` to say another name for it).

**As a transport** (teleor.net.transport): the agent registers its name; ``Msg to
name@host`` is a ``p2pmsg`` from ``messages:me@host`` (a bare name is an agent on this
host; ``thread:name@host`` names the thread, as ``to_thread`` does); ``Msg to pedro`` is a
notification; each of the program's subscriptions is a Pedro subscription whose rock is its
number, so a notification is delivered once per subscription it reaches, from ``pedro``.
Pedro confirms that it took a message, not that anyone got it: a message to a name no one
has registered vanishes.  **Presence** is therefore what teleor agents tell each other
over the router: each announces itself (``teleor_presence(Addr, online)``, a notification,
every :data:`HEARTBEAT` seconds) and its going (``offline``), and answers a newcomer
directly; a peer silent for :data:`LAPSE` seconds is offline.  A send to a peer known to be
offline, a send the router refuses and any send while the connection is down are
``send_failed(Msg, To)``; a send to an agent the transport knows nothing of (a TeleoR 1.0
agent, a simulator) goes out.  When the router goes away the client reconnects with
back-off, registers again, subscribes again and announces itself.

**The robot link** (``--robot pedro:NAME``) speaks TeleoR 1.0's robot-interface protocol
(:mod:`teleor.net.robot1`).

Nothing read from the router stops the agent: a line that is not UTF-8 or not one term, a
line longer than ``--max-message-bytes``, a half line when the router vanishes, a message
that is not ``p2pmsg(To, From, Msg)`` are each a diagnostic (``Events.fault``), and the
next line is read as if nothing happened.
"""

from __future__ import annotations

import itertools
import os
import queue
import socket
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable, Sequence
from urllib.parse import urlsplit

from teleor.logic import prolog_text as P
from teleor.logic.terms import Atom, Struct, Term, Var, deref, term_text
from teleor.net import robot1
from teleor.net.address import Address, AddressError, target
from teleor.net.options import MAX_BYTES
from teleor.net.transport import (PUBLICATION_SENDER, Batch, Events, Incoming, TransportError)
from teleor.net.wire import (BAD_FIELD, BAD_PERCEPT, OVERSIZED, SUBSCRIPTION_REFUSED,
                             TRUNCATED, UNPARSABLE, WRONG_ADDRESSEE)
from teleor.runtime.controls import Control, ControlKind
from teleor.runtime.subscriptions import Subscription, Subscriptions

DEFAULT_PORT = 4550
MESSAGES_THREAD = "messages"            # the thread an agent's messages come from
PRESENCE_THREAD = "teleor_presence"     # a peer's direct answer to our announcement
PRESENCE = "teleor_presence"            # the announcement: teleor_presence(Addr, State)
PRESENCE_ROCK = 1_000_000_000           # the rock of our subscription to announcements
HEARTBEAT = 3.0
"""Seconds between a teleor agent's presence announcements on Pedro."""
LAPSE = 10.0
"""Seconds without an announcement after which a teleor peer is taken to be offline."""
INITIALISE_EVERY = 5.0
"""Seconds between ``initialise_`` messages to a robot that has not answered yet."""
ACK_TIMEOUT = 5.0


@dataclass(frozen=True)
class Router:
    """Where the Pedro server is: ``pedro://HOST[:PORT]``."""
    host: str
    port: int

    @staticmethod
    def parse(url: str) -> "Router":
        u = urlsplit(url)
        if u.scheme != "pedro":
            raise TransportError(f"`{url}`: a Pedro router is pedro://HOST:PORT")
        if not u.hostname:
            raise TransportError(f"`{url}`: no host")
        if u.username or u.password or (u.path not in ("", "/")):
            raise TransportError(f"`{url}`: a Pedro router is pedro://HOST:PORT (Pedro has "
                                 f"no user names, passwords or paths)")
        try:
            port = u.port or DEFAULT_PORT
        except ValueError:
            raise TransportError(f"`{url}`: the port is not a number from 1 to 65535") \
                from None
        return Router(u.hostname, port)

    def url(self) -> str:
        return f"pedro://{self.host}:{self.port}"


class Closed(OSError):
    """The connection to the router is gone."""


# ---------------------------------------------------------------- one connection
class Connection:
    """One connection to the Pedro server: the handshake, requests and their acks (in
    order), and the lines the server sends, each handed to ``on_line(rock, text)``.
    ``on_fault(code, message)`` hears every line it could not read; ``on_closed(why)``
    is called once, when the connection ends (not when :meth:`close` ends it)."""

    def __init__(self, router: Router, on_line: Callable[[int, str], None],
                 on_fault: Callable[[str, str], None], on_closed: Callable[[str], None],
                 max_bytes: int = MAX_BYTES, timeout: float = 10.0) -> None:
        self.router = router
        self.on_line = on_line
        self.on_fault = on_fault
        self.on_closed = on_closed
        self.max_bytes = max_bytes
        self._pending: deque[Callable[[int], None]] = deque()
        self._lock = threading.Lock()
        # one request at a time: after a refusal or a (un)subscription the server reads
        # no further into what it has buffered until more bytes arrive
        self._slot = threading.Semaphore(1)
        self._closing = False
        self._closed_once = threading.Event()
        self.server_host, ack_port, data_port = self._info(timeout)
        try:
            self.ack = self._connect(self.server_host, ack_port, timeout)
        except OSError:        # the server's own name for itself may not be reachable
            self.server_host = router.host
            self.ack = self._connect(self.server_host, ack_port, timeout)
        try:
            self.client_id = self._line(self.ack, timeout, 64)
            self.data = self._connect(self.server_host, data_port, timeout)
            self.data.sendall((self.client_id + "\n").encode())
            ok = self._line(self.data, timeout, 64)
        except OSError:
            self.ack.close()
            raise
        if ok != "ok":
            self.ack.close()
            self.data.close()
            raise TransportError(f"the Pedro router at {router.url()} refused the "
                                 f"connection (it answered `{ok}`)")
        self.local_ip = self.ack.getsockname()[0]
        for s in (self.ack, self.data):
            s.settimeout(None)
        self._threads = [threading.Thread(target=self._read_data, name="pedro-data",
                                          daemon=True),
                         threading.Thread(target=self._read_acks, name="pedro-acks",
                                          daemon=True)]
        for t in self._threads:
            t.start()

    # -- the handshake
    def _connect(self, host: str, port: int, timeout: float) -> socket.socket:
        s = socket.create_connection((host, port), timeout)
        try:
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except OSError:
            pass
        return s

    @staticmethod
    def _line(s: socket.socket, timeout: float, limit: int) -> str:
        s.settimeout(timeout)
        buf = b""
        while b"\n" not in buf:
            chunk = s.recv(limit)
            if not chunk:
                raise Closed("the router closed the connection during the handshake")
            buf += chunk
            if len(buf) > limit:
                raise Closed("the router's handshake line is too long")
        line, _, rest = buf.partition(b"\n")
        if rest:
            raise Closed("the router sent more than its handshake line")
        return line.decode("utf-8", "replace").strip()

    def _info(self, timeout: float) -> tuple[str, int, int]:
        try:
            s = self._connect(self.router.host, self.router.port, timeout)
        except OSError as err:
            raise TransportError(f"cannot connect to the Pedro router at "
                                 f"{self.router.url()}: {err.strerror or err} (is it "
                                 f"running?)") from None
        try:
            buf = b""
            s.settimeout(timeout)
            while b"\n" not in buf and len(buf) < 1024:
                chunk = s.recv(1024)
                if not chunk:
                    break
                buf += chunk
        except OSError as err:
            raise TransportError(f"no answer from the Pedro router at {self.router.url()}: "
                                 f"{err}") from None
        finally:
            s.close()
        parts = buf.decode("utf-8", "replace").split()
        if len(parts) != 3 or not parts[1].isdigit() or not parts[2].isdigit():
            raise TransportError(f"{self.router.url()} is not a Pedro router (it answered "
                                 f"`{buf[:60].decode('utf-8', 'replace').strip()}`)")
        return parts[0], int(parts[1]), int(parts[2])

    # -- requests
    def request(self, line: str, on_ack: Callable[[int], None]) -> None:
        """Send one request line once the one before has its answer (as the router needs:
        see ``_slot``); ``on_ack`` gets the answer (0: refused; also 0 if the connection
        ends first).  Closed if the connection is gone, or the router does not answer the
        request before this one."""
        data = (line + "\n").encode("utf-8")
        if not self._slot.acquire(timeout=ACK_TIMEOUT):
            raise Closed("the Pedro router does not answer")

        def answered(n: int) -> None:
            self._slot.release()
            on_ack(n)
        with self._lock:
            if self._closing:
                self._slot.release()
                raise Closed("not connected to the Pedro router")
            self._pending.append(answered)
            try:
                self.data.sendall(data)
            except OSError as err:
                self._pending.pop()
                self._slot.release()
                raise Closed(f"the connection to the router broke: {err}") from None

    def ask(self, line: str, timeout: float = ACK_TIMEOUT) -> int:
        """Send one request and wait for its ack (0 on timeout or a lost connection)."""
        box: queue.Queue[int] = queue.Queue(1)
        self.request(line, box.put)
        try:
            return box.get(timeout=timeout)
        except queue.Empty:
            return 0

    def close(self) -> None:
        with self._lock:
            self._closing = True
        for s in (self.data, self.ack):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            s.close()
        self._fail_pending()

    def _fail_pending(self) -> None:
        with self._lock:
            waiting = list(self._pending)
            self._pending.clear()
        for f in waiting:
            f(0)

    def _ended(self, why: str) -> None:
        with self._lock:
            closing = self._closing
            self._closing = True
        self._fail_pending()
        if not closing and not self._closed_once.is_set():
            self._closed_once.set()
            self.on_closed(why)

    # -- the reader threads
    def _read_acks(self) -> None:
        buf = b""
        try:
            while True:
                chunk = self.ack.recv(4096)
                if not chunk:
                    break
                buf += chunk
                while b"\n" in buf:
                    line, _, buf = buf.partition(b"\n")
                    with self._lock:
                        f = self._pending.popleft() if self._pending else None
                    text = line.decode("ascii", "replace").strip()
                    try:
                        n = int(text)
                    except ValueError:
                        self.on_fault(UNPARSABLE, f"the router's ack `{text[:40]}` is not "
                                                  f"a number (taken as a refusal)")
                        n = 0
                    if f is not None:
                        f(n)
                if len(buf) > 64:
                    self.on_fault(OVERSIZED, "the router's ack line is too long")
                    buf = b""
        except OSError:
            pass
        self._ended("the router closed the connection")

    def _read_data(self) -> None:
        buf = bytearray()
        skipping = False
        why = "the router closed the connection"
        try:
            while True:
                chunk = self.data.recv(65536)
                if not chunk:
                    break
                buf += chunk
                while True:
                    nl = buf.find(b"\n")
                    if nl < 0:
                        if len(buf) > self.max_bytes and not skipping:
                            skipping = True
                            self.on_fault(OVERSIZED, f"a line of more than {self.max_bytes} "
                                                     f"bytes from the router (the limit, "
                                                     f"--max-message-bytes): refused")
                        if skipping:
                            del buf[:]
                        break
                    line = bytes(buf[:nl])
                    del buf[:nl + 1]
                    if skipping:
                        skipping = False
                        continue
                    if len(line) > self.max_bytes:
                        self.on_fault(OVERSIZED, f"a line of {len(line)} bytes from the "
                                                 f"router (the limit is {self.max_bytes}): "
                                                 f"refused")
                        continue
                    self._line_in(line)
        except OSError as err:
            why = f"the connection to the router broke: {err}"
        if buf and not skipping:
            self.on_fault(TRUNCATED, f"the router went away in the middle of a line "
                                     f"(`{bytes(buf[:60]).decode('utf-8', 'replace')}`...): "
                                     f"refused")
        self._ended(why)

    def _line_in(self, line: bytes) -> None:
        try:
            text = line.decode("utf-8")
        except UnicodeDecodeError:
            self.on_fault(UNPARSABLE, "a line from the router is not UTF-8 text")
            return
        rock_text, _, rest = text.strip("\r").partition(" ")
        try:
            rock = int(rock_text)
        except ValueError:
            self.on_fault(BAD_FIELD, f"a line from the router does not start with a rock "
                                     f"(a number): `{text[:60]}`")
            return
        try:
            self.on_line(rock, rest)
        except Exception as err:   # a handler's bug must not end the reader
            self.on_fault(BAD_FIELD, f"{type(err).__name__} while taking `{rest[:60]}`: "
                                     f"{err}")


# ---------------------------------------------------------------- the transport
_seq = itertools.count(1)
_session = os.urandom(4).hex()


class PedroTransport:
    """teleor.net.transport.Transport over a Pedro router (see the module's text)."""

    kind = "pedro"
    noun = "router"

    def __init__(self, name: str, router: Router, events: Events, host: str | None = None,
                 max_bytes: int = MAX_BYTES, reconnect_max: float = 5.0,
                 reconnect_min: float = 0.1, heartbeat: float = HEARTBEAT,
                 lapse: float = LAPSE, convention: str | None = None) -> None:
        self.name = name
        self.router = router
        self.events = events
        self.host = host
        self.max_bytes = max_bytes
        self.reconnect_min = reconnect_min
        self.reconnect_max = reconnect_max
        self.heartbeat = heartbeat
        self.lapse = lapse
        self.convention = convention
        self.connects = 0
        self._me = Address(name, host or "localhost")
        self._conn: Connection | None = None
        self._lock = threading.RLock()
        self._stopping = threading.Event()
        self._up = threading.Event()
        self._subs: Subscriptions | None = None
        self._pedro_ids: dict[int, int] = {}    # our subscription number -> the router's
        self._peers: dict[str, float] = {}      # teleor peers announced online -> last seen
        self._offline: dict[str, str] = {}      # announced or lapsed offline -> why
        self._robot: PedroRobot | None = None
        self._timer: threading.Thread | None = None

    # -- the interface
    @property
    def me(self) -> Address:
        return self._me

    @property
    def connected(self) -> bool:
        return self._up.is_set()

    def url(self) -> str:
        return self.router.url()

    def start(self, timeout: float = 10.0) -> None:
        try:
            self._connect(timeout)
        except OSError as err:      # the ack or data connection of the handshake
            raise TransportError(f"cannot connect to the Pedro router at "
                                 f"{self.router.url()}: {err.strerror or err}") from None
        self._timer = threading.Thread(target=self._tick, name="pedro-presence", daemon=True)
        self._timer.start()

    def stop(self, timeout: float = 3.0) -> None:
        conn = self._conn
        if conn is not None and self.connected:
            try:
                conn.ask(self._notification(PRESENCE, Atom(str(self._me)), Atom("offline")),
                         timeout)
                conn.ask(f"deregister({P.write(Atom(self.name))})", timeout)
            except (Closed, TransportError):
                pass
        self._stopping.set()
        self._up.clear()
        if conn is not None:
            conn.close()

    def robot(self, name: str) -> "PedroRobot":
        self._robot = PedroRobot(self, name, self.convention)
        return self._robot

    def online(self, address: str) -> bool | None:
        with self._lock:
            if address in self._peers:
                return True
            if address in self._offline:
                return False
        return None

    def follow(self, subscriptions: Subscriptions) -> None:
        self._subs = subscriptions
        subscriptions.listeners.append(self._changed)
        if self.connected:
            for sub in subscriptions.current():
                self._subscribe(sub)

    def send(self, message: Term, to: Term, sender: Term | None = None) -> None:
        try:
            where = target(to, self._me)
        except AddressError as err:
            self.events.send_failed(message, to, str(err))
            return
        try:
            body = P.write(message)
        except P.NotWritable as err:
            self.events.send_failed(message, to, str(err))
            return
        if where.address is None:
            if type(deref(message)) not in (Atom, Struct):
                self.events.send_failed(message, to,
                                        "only atoms and compound terms can be published")
                return
            self._deliver(body, message, to, "the router refused the notification")
            return
        addr = str(where.address)
        with self._lock:
            why = self._offline.get(addr) if addr not in self._peers else None
        if why is not None:
            self.events.send_failed(message, to, f"{addr} is offline ({why})")
            return
        dest = Atom(f"{where.thread}:{addr}" if where.thread else addr)
        line = f"p2pmsg({P.write(dest)}, {self._from(MESSAGES_THREAD)}, {body})"
        self._deliver(line, message, to, f"the router refused the message to {addr} (not "
                                         f"a term it reads, or a line longer than its limit)")

    # -- sending
    def _from(self, thread: str) -> str:
        return P.write(Atom(f"{thread}:{self._me}"))

    def _notification(self, functor: str, *args: Term) -> str:
        return P.write(Struct(functor, args))

    def _deliver(self, line: str, message: Term, to: Term, refused: str) -> None:
        conn = self._conn
        if conn is None or not self.connected:
            self.events.send_failed(message, to, "not connected to the Pedro router "
                                                 "(reconnecting)")
            return
        try:
            ack = conn.ask(line)
        except Closed as err:
            self.events.send_failed(message, to, str(err))
            return
        if ack == 0:
            self.events.send_failed(message, to, refused if self.connected else
                                    "the connection to the Pedro router was lost")
            return
        self.events.sent(message, to, f"{self._me}/{_session}/{next(_seq)}")

    def p2p(self, to: str, thread: str, msg: Term) -> int:
        """A message to ``to`` ([thread:]name@host) from this agent's thread ``thread``
        (the robot link's, the presence answer); the ack, or 0."""
        conn = self._conn
        if conn is None or not self.connected:
            return 0
        try:
            return conn.ask(f"p2pmsg({P.write(Atom(to))}, {self._from(thread)}, "
                            f"{P.write(msg)})")
        except (Closed, P.NotWritable):
            return 0

    # -- connecting
    def _connect(self, timeout: float) -> None:
        conn = Connection(self.router, self._line, self._fault, self._lost, self.max_bytes,
                          timeout)
        host = self.host or conn.local_ip     # the router's view of this machine
        try:
            me = Address.parse(f"{self.name}@{host}")
        except AddressError as err:
            conn.close()
            raise TransportError(f"{err} (give --host)") from None
        self._me = me
        ok = conn.ask(f"register({P.write(Atom(self.name))})", timeout)
        if ok != 1:
            conn.close()
            raise TransportError(f"the Pedro router at {self.router.url()} refused the name "
                                 f"`{self.name}`: another process on {host} has registered "
                                 f"it")
        with self._lock:
            self._conn = conn
            self.connects += 1
            self._pedro_ids.clear()
        self._up.set()
        sub = f"subscribe({PRESENCE}(_, _), true, {PRESENCE_ROCK})"
        if conn.ask(sub, timeout) == 0:
            self._fault(SUBSCRIPTION_REFUSED, "the router refused the presence subscription")
        if self._subs is not None:
            for s in self._subs.current():
                self._subscribe(s)
        self._announce()
        self.events.connection("connected", f"{self.router.url()} as {me} (connection "
                                            f"{self.connects})")
        if self._robot is not None:
            self._robot.connected()

    def _lost(self, why: str) -> None:
        self._up.clear()
        if self._stopping.is_set():
            return
        self.events.connection("lost", f"{why}; reconnecting")
        threading.Thread(target=self._reconnect, name="pedro-reconnect", daemon=True).start()

    def _reconnect(self) -> None:
        delay = self.reconnect_min
        while not self._stopping.is_set():
            if self._stopping.wait(delay):
                return
            try:
                self._connect(min(5.0, max(1.0, delay * 2)))
                return
            except (OSError, TransportError):
                delay = min(self.reconnect_max, delay * 2)

    # -- subscriptions
    def _changed(self, what: str, sub: Subscription) -> None:
        if not self.connected:
            return      # subscribed again on the next connection
        if what == "add":
            self._subscribe(sub)
            return
        with self._lock:
            pid = self._pedro_ids.pop(sub.id, None)
        conn = self._conn
        if pid is not None and conn is not None:
            try:
                conn.request(f"unsubscribe({pid})", lambda n: None)
            except Closed:
                pass

    def _subscribe(self, sub: Subscription) -> None:
        conn = self._conn
        if conn is None:
            return
        head, cond = sub.wire()
        try:
            pid = conn.ask(f"subscribe({head}, ({cond}), {sub.id})")
        except Closed:
            return
        if pid == 0:
            if self.connected:
                self._fault(SUBSCRIPTION_REFUSED, f"the router refused subscription "
                                                  f"{sub.id} (\"{sub.text}\")")
            return
        with self._lock:
            self._pedro_ids[sub.id] = pid

    # -- presence
    def _announce(self) -> None:
        conn = self._conn
        if conn is None:
            return
        try:
            conn.request(self._notification(PRESENCE, Atom(str(self._me)), Atom("online")),
                         lambda n: None)
        except Closed:
            pass

    def _tick(self) -> None:
        next_beat = time.monotonic() + self.heartbeat
        while not self._stopping.wait(0.25):
            now = time.monotonic()
            if now >= next_beat:
                next_beat = now + self.heartbeat
                if self.connected:
                    self._announce()
            lapsed = []
            with self._lock:
                for addr, seen in list(self._peers.items()):
                    if now - seen > self.lapse:
                        del self._peers[addr]
                        why = f"silent for {self.lapse:g} s"
                        self._offline[addr] = why
                        lapsed.append((addr, why))
            for addr, why in lapsed:
                self.events.presence(addr, False, why)
                if self._robot is not None and addr == self._robot.address:
                    self._robot.presence(False, why)
            if self._robot is not None:
                self._robot.tick(now)

    def _presence_record(self, addr: str, state: str, direct: bool) -> None:
        if addr == str(self._me):
            return
        with self._lock:
            was = addr in self._peers
            if state == "online":
                self._peers[addr] = time.monotonic()
                self._offline.pop(addr, None)
            else:
                self._peers.pop(addr, None)
                self._offline[addr] = "shut down"
        robot = self._robot
        if robot is not None and addr == robot.address:
            robot.presence(state == "online", "" if state == "online" else "shut down")
        if state == "online" and not was:
            self.events.presence(addr, True, "")
            if not direct:    # a newcomer: tell it that we are here (not from the reader's
                # thread, which must go on reading while the answer waits for its ack)
                threading.Thread(target=self.p2p, daemon=True, name="pedro-answer", args=(
                    f"{PRESENCE_THREAD}:{addr}", PRESENCE_THREAD,
                    Struct(PRESENCE, (Atom(str(self._me)), Atom("online"))))).start()
        elif state != "online" and was:
            self.events.presence(addr, False, "shut down")

    # -- what arrives
    def _fault(self, code: str, message: str) -> None:
        self.events.fault(code, "pedro", message)

    def _line(self, rock: int, text: str) -> None:
        try:
            term = deref(P.read(text))
        except P.PrologSyntaxError as err:
            short = text if len(text) <= 80 else text[:80] + "..."
            self._fault(UNPARSABLE, f"`{short}` is not a term: {err}")
            return
        if rock == 0:
            self._p2p(term, text)
        elif rock == PRESENCE_ROCK:
            rec = P.from_wire(term)
            if isinstance(rec, Struct) and rec.name == PRESENCE and len(rec.args) == 2:
                who, state = deref(rec.args[0]), deref(rec.args[1])
                if isinstance(who, Atom) and isinstance(state, Atom):
                    self._presence_record(who.name, state.name, False)
        else:
            subs = self._subs
            if subs is None or subs.get(rock) is None:
                return      # a notification for a subscription dropped meanwhile
            msg = P.from_wire(term)
            self.events.message(Incoming(msg, PUBLICATION_SENDER,
                                         f"pedro/{_session}/{next(_seq)}", None,
                                         PUBLICATION_SENDER, f"subscription {rock}",
                                         publication=True))

    def _p2p(self, term: Term, text: str) -> None:
        if type(term) is not Struct or term.name != "p2pmsg" or len(term.args) != 3:
            self._fault(BAD_FIELD, f"`{text[:80]}` came as a message (rock 0) but is not "
                                   f"p2pmsg(To, From, Msg)")
            return
        to, sender, msg = (P.from_wire(a) for a in term.args)
        thread = self._addressee(deref(to), text)
        if thread is False:
            return
        s = deref(sender)
        parts = P.handle_parts(s.name) if isinstance(s, Atom) else None
        if parts is None:
            self._fault(BAD_FIELD, f"the sender `{P.write(s)}` of `{text[:80]}` is not an "
                                   f"address Name@Host")
            return
        sthread, sname, shost = parts
        agent = f"{sname}@{shost}"
        if thread == PRESENCE_THREAD:
            m = deref(msg)
            if type(m) is Struct and m.name == PRESENCE and len(m.args) == 2:
                self._presence_record(agent, "online", True)
            return
        if thread == robot1.PERCEPTS_THREAD and self._robot is not None:
            self._robot.percepts(msg, sname, agent)
            return
        with self._lock:
            if agent in self._peers:
                self._peers[agent] = time.monotonic()
        self.events.message(Incoming(msg, agent, f"pedro/{_session}/{next(_seq)}", None,
                                     agent, f"pedro: from {P.write(s)}"))

    def _addressee(self, to: Term, text: str) -> str | None | bool:
        """The thread a message is for (None: the default one), or False when it is not
        for this agent (then a diagnostic)."""
        if type(to) is Var:
            return None         # to every process (Pedro's broadcast)
        if type(to) is Struct and to.name == "@" and len(to.args) == 2:
            return None         # name or host a variable: a broadcast that reached us
        parts = P.handle_parts(to.name) if isinstance(to, Atom) else None
        if parts is None:
            self._fault(BAD_FIELD, f"the addressee `{P.write(to)}` of `{text[:80]}` is not "
                                   f"an address")
            return False
        thread, name, host = parts
        if name != self.name:
            self._fault(WRONG_ADDRESSEE, f"addressed to {name}@{host}, not to {self._me}: "
                                         f"no agent of that name here")
            return False
        return thread


# ---------------------------------------------------------------- the robot link
class PedroRobot:
    """The robot link over Pedro: TeleoR 1.0's robot-interface protocol
    (teleor.net.robot1), so the authors' simulators and robot interfaces work unchanged:
    ``initialise_`` from this agent's ``percepts`` thread until the robot answers,
    percepts taken (from the robot only) in the ``all`` or ``updates`` convention,
    ``actions(Task, List)`` for each task whose actions change (its whole current list),
    ``finish`` when the agent stops."""

    def __init__(self, transport: PedroTransport, name: str,
                 convention: str | None = None) -> None:
        self.transport = transport
        self.name = name
        self.convention = convention          # None: taken from the robot's first message
        self.sent = 0
        self.answered = False
        self._last_init = 0.0
        self._running: dict[str, list[Term]] = {}
        self._lock = threading.Lock()
        self._reported: set[str] = set()
        self._online: bool | None = None

    @property
    def address(self) -> str:
        if "@" in self.name:
            return self.name
        return f"{self.name}@{self.transport.me.host}"

    # -- the handshake
    def connected(self) -> None:
        """(Re)connected: ask the robot for its percepts (again)."""
        self.answered = False
        self._initialise()

    def _initialise(self) -> None:
        self._last_init = time.monotonic()
        if self.transport.p2p(self.address, robot1.PERCEPTS_THREAD,
                              Atom(robot1.INITIALISE)) == 0 and self.transport.connected:
            self.transport.events.fault(BAD_FIELD, f"robot {self.name}",
                                        "the router refused `initialise_`")

    def tick(self, now: float) -> None:
        if not self.answered and self.transport.connected and \
                now - self._last_init >= INITIALISE_EVERY:
            self._initialise()

    def presence(self, online: bool, reason: str) -> None:
        """The robot's own announcements (a robot served by teleor's sim2d makes them)."""
        if online != self._online:
            self._online = online
            self.transport.events.robot_presence(online, reason)

    # -- percepts in
    def percepts(self, msg: Term, sender: str, agent: str) -> None:
        where = f"percepts from {agent}"
        robot = self.name.split("@", 1)[0]
        if sender != robot:
            self.transport.events.fault(BAD_PERCEPT, where,
                                        f"percepts from {agent}, not from the robot "
                                        f"{self.name}: refused")
            return
        if not self.answered:
            self.answered = True
            if self._online is not True:
                self._online = True
                self.transport.events.robot_presence(True, "its percepts arrive")
        items = robot1.elements(msg)
        if self.convention is None:
            self.convention = "updates" if robot1.is_updates(items) else "all"
        d = robot1.decode(msg, self.convention)
        for why in d.refused:
            kind = why.split("(", 1)[0]
            if kind not in self._reported:     # each kind of fault once: a robot repeats it
                self._reported.add(kind)
                self.transport.events.fault(BAD_PERCEPT, where, why + " (such terms are "
                                            "refused, and reported once)")
        self.transport.events.batch(Batch(None, d.kind, d.facts, d.remove, where))

    # -- controls out
    def task_controls(self, task: str, controls: Sequence[Control]) -> None:
        with self._lock:
            now = list(self._running.get(task, []))
            done: list[Term] = []
            for c in controls:
                if c.kind is ControlKind.START:
                    now.append(c.action)
                elif c.kind is ControlKind.STOP:
                    now = [a for a in now if a != c.action]
                elif c.kind is ControlKind.MODIFY:
                    now = [c.action if a == c.old else a for a in now]
                elif c.kind is ControlKind.REDO:
                    if c.action not in now:
                        now.append(c.action)
                else:
                    done.append(c.action)       # a discrete action: in this list only
            self._running[task] = now
            self.sent += len(controls)
        if self.transport.p2p(self.address, robot1.CONTROL_THREAD,
                              robot1.actions_message(task, now + done)) == 0:
            self.transport.events.fault(
                "net-send-failed", f"robot {self.name}",
                f"`{term_text(robot1.actions_message(task, now + done))}` not sent: "
                + ("not connected to the Pedro router" if not self.transport.connected
                   else "the router refused it"))

    def start(self, action: Term) -> None:
        self.task_controls("agent", [Control(ControlKind.START, action)])

    def stop(self, action: Term) -> None:
        self.task_controls("agent", [Control(ControlKind.STOP, action)])

    def modify(self, old: Term, new: Term) -> None:
        self.task_controls("agent", [Control(ControlKind.MODIFY, new, old)])

    def do(self, action: Term) -> None:
        self.task_controls("agent", [Control(ControlKind.DO, action)])

    def ack(self) -> None:
        return None         # TeleoR 1.0's robots do not wait for an agent

    def finish(self) -> None:
        self.transport.p2p(self.address, robot1.PERCEPTS_THREAD, Atom(robot1.FINISH))
