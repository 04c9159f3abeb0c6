"""The MQTT transport (paho-mqtt): one client per agent or robot process.

:class:`MqttTransport` is :class:`teleor.net.transport.Transport` over a broker; the JSON
payloads are :mod:`teleor.net.wire`'s, the topics :mod:`teleor.net.address`'s.

- **Sessions**: the client id is the agent's address (or ``robot:NAME``), the session is
  persistent (``clean_session=False``) and every publication and subscription is QoS 1, so
  a message sent while the addressee is briefly disconnected (a broker restart, a network
  drop) waits in its session and the sender's in-flight messages are re-sent on reconnect.
  QoS 1 delivers at least once: receivers drop redeliveries by message id
  (:class:`teleor.net.wire.Seen`), so nothing is lost or duplicated in effect.
- **Reconnect**: paho's loop thread reconnects with exponential back-off between
  ``reconnect_min`` and ``reconnect_max`` seconds; every reconnect re-subscribes and
  re-publishes the online record.
- **Presence**: each process publishes a retained ``{"address", "online": true}`` record on
  its presence topic and leaves a last will ``{"online": false, "reason": "connection
  lost"}`` that the broker publishes (retained) if the process dies; a clean shutdown
  publishes ``"reason": "shut down"`` itself.  :class:`Presence` follows every agent's
  record, so :class:`MqttTransport` reports a send to an absent agent as a
  ``send_failed(Msg, To)`` belief instead of letting it vanish.
- **Security**: ``mqtt://user:password@host:port`` or ``--username/--password`` (the
  password also from ``TELEOR_MQTT_PASSWORD``); ``mqtts://`` for TLS with ``--cafile``,
  ``--certfile``/``--keyfile`` and ``--tls-insecure`` (no host name check; tests only).
"""

from __future__ import annotations

import json
import os
import ssl
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable
from urllib.parse import unquote, urlsplit

import paho.mqtt.client as paho
from paho.mqtt.enums import CallbackAPIVersion

from teleor.logic.terms import Atom, Struct, Term, deref, term_text
from teleor.net.address import Address, AddressError, Topics, target
from teleor.net.options import MAX_BYTES
from teleor.net.transport import (PUBLICATION_SENDER, Batch, Events, Incoming, TransportError)
from teleor.net.wire import (BAD_PERCEPT, WRONG_ADDRESSEE, TermParser, WireError,
                             decode_message, decode_percepts, encode_ack, encode_control,
                             encode_message, new_id)
from teleor.runtime.subscriptions import Subscription, Subscriptions


class BrokerError(TransportError):
    """The broker cannot be reached or refused us: a message for the user."""


@dataclass(frozen=True)
class Broker:
    """Where the broker is and how to authenticate (``mqtt://`` or ``mqtts://`` URL)."""
    host: str
    port: int
    tls: bool = False
    username: str | None = None
    password: str | None = None
    cafile: str | None = None
    certfile: str | None = None
    keyfile: str | None = None
    tls_insecure: bool = False

    @staticmethod
    def parse(url: str, username: str | None = None, password: str | None = None,
              cafile: str | None = None, certfile: str | None = None,
              keyfile: str | None = None, tls_insecure: bool = False) -> "Broker":
        u = urlsplit(url)
        if u.scheme not in ("mqtt", "mqtts"):
            raise BrokerError(f"`{url}`: a broker is mqtt://HOST:PORT or mqtts://HOST:PORT")
        if not u.hostname:
            raise BrokerError(f"`{url}`: no host")
        try:
            port = u.port or (8883 if u.scheme == "mqtts" else 1883)
        except ValueError:
            raise BrokerError(f"`{url}`: the port is not a number from 1 to 65535") from None
        user = username or (unquote(u.username) if u.username else None)
        pw = password or (unquote(u.password) if u.password else None) or \
            os.environ.get("TELEOR_MQTT_PASSWORD")
        if (certfile is None) != (keyfile is None):
            raise BrokerError("--certfile and --keyfile go together")
        return Broker(u.hostname, port, u.scheme == "mqtts", user, pw, cafile, certfile,
                      keyfile, tls_insecure)

    def url(self) -> str:
        return f"{'mqtts' if self.tls else 'mqtt'}://{self.host}:{self.port}"


Handler = Callable[[str, bytes], None]


@dataclass
class Link:
    """A paho client with persistent QoS 1 session, will, reconnect and per-topic handlers."""
    client_id: str
    broker: Broker
    will: tuple[str, bytes] | None = None
    online: tuple[str, bytes] | None = None       # (re)published retained on every connect
    reconnect_min: float = 0.1
    reconnect_max: float = 5.0
    clean: bool = False
    on_event: Callable[[str, str], None] | None = None   # ("connected"/"lost", detail)
    connects: int = 0
    _handlers: dict[str, Handler] = field(default_factory=dict)
    _connected: threading.Event = field(default_factory=threading.Event)
    _subscribed: threading.Event = field(default_factory=threading.Event)
    _pending_subs: set[int] = field(default_factory=set)
    _refused: str | None = None
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _inflight: list[Any] = field(default_factory=list)

    def __post_init__(self) -> None:
        c = paho.Client(CallbackAPIVersion.VERSION2, client_id=self.client_id,
                        clean_session=self.clean, protocol=paho.MQTTv311)
        c.max_inflight_messages_set(1000)
        c.max_queued_messages_set(0)
        c.reconnect_delay_set(self.reconnect_min, self.reconnect_max)  # type: ignore[arg-type]
        if self.broker.username:
            c.username_pw_set(self.broker.username, self.broker.password)
        if self.broker.tls:
            c.tls_set(ca_certs=self.broker.cafile, certfile=self.broker.certfile,
                      keyfile=self.broker.keyfile, cert_reqs=ssl.CERT_REQUIRED)
            if self.broker.tls_insecure:
                c.tls_insecure_set(True)
        if self.will is not None:
            c.will_set(self.will[0], self.will[1], qos=1, retain=True)
        c.on_socket_open = self._on_socket_open
        c.on_connect = self._on_connect
        c.on_disconnect = self._on_disconnect
        c.on_subscribe = self._on_subscribe
        c.on_message = self._on_message
        self.client = c

    # -- paho callbacks (paho's network thread)
    @staticmethod
    def _on_socket_open(client: paho.Client, userdata: Any, sock: Any) -> None:
        """No Nagle delay: a message is a small packet that should leave at once (with
        Nagle and delayed ACKs a reply after an acknowledgement waits ~40 ms)."""
        import socket
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except (OSError, AttributeError):   # not a TCP socket (a Unix socket, a TLS wrapper)
            pass
    def _on_connect(self, client: paho.Client, userdata: Any, flags: Any, rc: Any,
                    props: Any = None) -> None:
        if rc.is_failure:
            self._refused = str(rc)
            self._connected.set()   # wake start(): it reports the refusal
            return
        self._refused = None
        self.connects += 1
        with self._lock:
            topics = list(self._handlers)
            self._subscribed.clear()
            self._pending_subs.clear()
            if topics:
                rc2, mid = client.subscribe([(t, 1) for t in topics])
                if mid is not None:
                    self._pending_subs.add(mid)
            else:
                self._subscribed.set()
                self._announce()
        self._connected.set()
        if self.on_event is not None:
            self.on_event("connected", f"{self.broker.url()} (connection {self.connects})")

    def _on_disconnect(self, client: paho.Client, userdata: Any, flags: Any, rc: Any,
                       props: Any = None) -> None:
        self._connected.clear()
        if self.on_event is not None and rc.is_failure:
            self.on_event("lost", f"{rc}; reconnecting")

    def _announce(self) -> None:
        """The online record goes out once the subscriptions hold: "online" means that
        what is sent to this process now reaches it."""
        if self.online is not None:
            self.client.publish(self.online[0], self.online[1], qos=1, retain=True)

    def _on_subscribe(self, client: paho.Client, userdata: Any, mid: int, rcs: Any,
                      props: Any = None) -> None:
        with self._lock:
            self._pending_subs.discard(mid)
            if not self._pending_subs and not self._subscribed.is_set():
                self._subscribed.set()
                self._announce()

    def _on_message(self, client: paho.Client, userdata: Any, msg: paho.MQTTMessage) -> None:
        with self._lock:
            handlers = [h for sub, h in self._handlers.items()
                        if paho.topic_matches_sub(sub, msg.topic)]
        for h in handlers:
            try:
                h(msg.topic, bytes(msg.payload))
            except Exception as err:  # a handler's bug must not kill the network thread
                if self.on_event is not None:
                    self.on_event("error", f"{msg.topic}: {type(err).__name__}: {err}")

    # -- what the process calls
    def subscribe(self, topic: str, handler: Handler) -> None:
        with self._lock:
            self._handlers[topic] = handler
            if self._connected.is_set():
                self._subscribed.clear()
                rc, mid = self.client.subscribe(topic, qos=1)
                if mid is not None:
                    self._pending_subs.add(mid)

    def start(self, timeout: float = 10.0) -> "Link":
        try:
            self.client.connect(self.broker.host, self.broker.port, keepalive=10)
        except (OSError, ValueError) as err:
            raise BrokerError(f"cannot connect to the broker at {self.broker.url()}: "
                              f"{err.strerror if isinstance(err, OSError) and err.strerror else err}"
                              f" (is it running?)") from None
        self.client.loop_start()
        if not self._connected.wait(timeout):
            self.client.loop_stop()
            raise BrokerError(f"no answer from the broker at {self.broker.url()} within "
                              f"{timeout:g} s (is it running?)")
        if self._refused is not None:
            self.client.loop_stop()
            raise BrokerError(f"the broker at {self.broker.url()} refused the connection: "
                              f"{self._refused}")
        self._subscribed.wait(timeout)
        return self

    @property
    def connected(self) -> bool:
        return self._connected.is_set()

    def wait_subscribed(self, timeout: float = 5.0) -> bool:
        return self._subscribed.wait(timeout)

    def publish(self, topic: str, payload: bytes, retain: bool = False) -> None:
        """QoS 1; while disconnected the message waits in paho's queue for the reconnect."""
        info = self.client.publish(topic, payload, qos=1, retain=retain)
        with self._lock:
            self._inflight.append(info)
            if len(self._inflight) > 2000:
                self._inflight = [i for i in self._inflight if not i.is_published()]

    def flush(self, timeout: float = 5.0) -> bool:
        """Wait until every publication so far has been acknowledged by the broker."""
        end = time.monotonic() + timeout
        with self._lock:
            infos = list(self._inflight)
        for info in infos:
            while not info.is_published():
                if time.monotonic() > end:
                    return False
                time.sleep(0.005)
        return True

    def stop(self, last: tuple[str, bytes] | None = None, timeout: float = 3.0) -> None:
        """Publish ``last`` (retained), wait for it and everything before it, disconnect."""
        if last is not None and self.connected:
            self.publish(last[0], last[1], retain=True)
        self.flush(timeout)
        self.client.disconnect()
        self.client.loop_stop()


def presence_record(address: str, online: bool, reason: str = "") -> bytes:
    rec: dict[str, Any] = {"address": address, "online": online, "t": time.time()}
    if reason:
        rec["reason"] = reason
    return json.dumps(rec).encode()


class Presence:
    """Who is online, from the retained presence records."""

    def __init__(self, topics: Topics) -> None:
        self.topics = topics
        self._state: dict[str, bool] = {}
        self._lock = threading.Lock()
        self.listeners: list[Callable[[str, bool, str], None]] = []

    def on_record(self, topic: str, payload: bytes) -> None:
        addr = self.topics.address_of_presence(topic)
        if addr is None:
            return
        online, reason = False, "no record"
        if payload:
            try:
                rec = json.loads(payload)
                online = bool(rec.get("online")) if isinstance(rec, dict) else False
                reason = str(rec.get("reason", "")) if isinstance(rec, dict) else "bad record"
            except (ValueError, UnicodeDecodeError):
                online, reason = False, "bad record"
        with self._lock:
            before = self._state.get(str(addr))
            self._state[str(addr)] = online
        if before != online:
            for f in self.listeners:
                f(str(addr), online, reason)

    def online(self, address: str) -> bool | None:
        """True / False from its record; None if it never had one."""
        with self._lock:
            return self._state.get(address)

    def known(self) -> dict[str, bool]:
        with self._lock:
            return dict(self._state)


class MqttTransport:
    """The MQTT transport (teleor.net.transport): the agent's inbox topic, its retained
    presence record and last will, every agent's presence, publications by functor and
    arity (matched here against the program's subscriptions, Pedro's rules), and the robot
    link on the robot's topics."""

    kind = "mqtt"
    noun = "broker"

    def __init__(self, me: Address, broker: Broker, topics: Topics, parse: TermParser,
                 events: Events, max_bytes: int = MAX_BYTES,
                 reconnect_max: float = 5.0) -> None:
        self._me = me
        self.broker = broker
        self.topics = topics
        self.parse = parse
        self.events = events
        self.max_bytes = max_bytes
        self.presence = Presence(topics)
        self.presence.listeners.append(events.presence)
        self.link = Link(f"agent:{me}", broker,
                         will=(topics.presence(me),
                               presence_record(str(me), False, "connection lost")),
                         online=(topics.presence(me), presence_record(str(me), True)),
                         reconnect_max=reconnect_max, on_event=self._link_event)
        self.link.subscribe(topics.all_presence(), self.presence.on_record)
        self.link.subscribe(topics.inbox(me), self._inbox)
        self.subscriptions: Subscriptions | None = None
        self._topics: set[str] = set()
        self._robot: MqttRobot | None = None

    # -- the interface
    @property
    def me(self) -> Address:
        return self._me

    @property
    def connected(self) -> bool:
        return self.link.connected

    @property
    def connects(self) -> int:
        return self.link.connects

    def url(self) -> str:
        return self.broker.url()

    def start(self, timeout: float = 10.0) -> None:
        try:
            self.link.start(timeout)
        except BrokerError as err:
            raise TransportError(str(err)) from None
        self.link.wait_subscribed(timeout)
        time.sleep(0.1)     # retained presence records follow the subscription's ack

    def stop(self, timeout: float = 3.0) -> None:
        self.link.stop(last=(self.topics.presence(self._me),
                             presence_record(str(self._me), False, "shut down")),
                       timeout=timeout)

    def online(self, address: str) -> bool | None:
        return self.presence.online(address)

    def robot(self, name: str) -> "MqttRobot":
        self._robot = MqttRobot(self.link, self._me, name, self.topics, self.parse,
                                self.events)
        return self._robot

    def follow(self, subscriptions: Subscriptions) -> None:
        self.subscriptions = subscriptions
        subscriptions.listeners.append(self._changed)
        for sub in subscriptions.current():
            self._changed("add", sub)

    def send(self, message: Term, to: Term, sender: Term | None = None) -> None:
        """``Msg to name@host`` publishes to that agent's inbox if its presence record says
        it is online, ``Msg to pedro`` to the subscribers of the message's functor; any
        other send is ``send_failed``."""
        try:
            where = target(to, self._me)
        except AddressError as err:
            self.events.send_failed(message, to, str(err))
            return
        if where.address is None:
            m = deref(message)
            if isinstance(m, Struct):
                functor, arity = m.name, len(m.args)
            elif isinstance(m, Atom):
                functor, arity = m.name, 0
            else:
                self.events.send_failed(message, to,
                                        "only atoms and compound terms can be published")
                return
            mid = new_id(str(self._me))
            self.link.publish(self.topics.publication(functor, arity),
                              encode_message(self._me, None, message, mid))
            self.events.sent(message, to, mid)
            return
        addr = where.address
        state = self.presence.online(str(addr))
        if state is not True:
            self.events.send_failed(message, to, f"{addr} is " + (
                "offline" if state is False else "unknown (never online)"))
            return
        mid = new_id(str(self._me))
        self.link.publish(self.topics.inbox(addr), encode_message(self._me, addr, message, mid))
        self.events.sent(message, to, mid)

    # -- inside
    def _link_event(self, what: str, detail: str) -> None:
        self.events.connection(what, detail)

    def _changed(self, what: str, sub: Subscription) -> None:
        if what != "add":
            return      # the topic stays: publications are matched against what is current
        key = sub.key
        topic = (self.topics.publication(*key) if key is not None
                 else f"{self.topics.root}/pub/#")
        if topic not in self._topics:
            self._topics.add(topic)
            self.link.subscribe(topic, self._publication)

    def _inbox(self, topic: str, payload: bytes) -> None:
        self._take(topic, payload, publication=False)

    def _publication(self, topic: str, payload: bytes) -> None:
        self._take(topic, payload, publication=True)

    def _take(self, topic: str, payload: bytes, publication: bool) -> None:
        try:
            wm = decode_message(payload, self.max_bytes)
            if publication and wm.to is not None:
                raise WireError(WRONG_ADDRESSEE, f"a publication is addressed to pedro, not "
                                                 f"{wm.to}")
            if not publication and wm.to != self._me:
                raise WireError(WRONG_ADDRESSEE, f"addressed to {wm.to}, not to {self._me}: "
                                                 f"no agent of that name here")
            msg = self.parse(wm.text)
        except WireError as err:
            self.events.fault(err.code, topic, err.message)
            return
        if not publication:
            self.events.message(Incoming(msg, str(wm.sender), wm.id, wm.sent, str(wm.sender),
                                         topic))
            return
        subs = self.subscriptions
        # Pedro's rule: one delivery per subscription the message reaches
        for sid in (subs.matching(msg) if subs is not None else []):
            self.events.message(Incoming(msg, PUBLICATION_SENDER, f"{wm.id}#{sid}", wm.sent,
                                         str(wm.sender), topic, publication=True))


class MqttRobot:
    """The robot link over MQTT: controls out on ``teleor/robot/ROBOT/controls``, percept
    batches in from ``teleor/robot/ROBOT/percepts`` (the percept-script shapes,
    docs/percepts.md), the robot's presence record followed.  The robot side
    (``python -m sim2d.serve`` or a real robot's bridge) reads the same JSON."""

    def __init__(self, link: Link, me: Address, robot: str, topics: Topics,
                 parse: TermParser, events: Events) -> None:
        self.link = link
        self.me = me
        self.name = robot
        self.topic = topics.robot(robot, "controls")
        self.parse = parse
        self.events = events
        self.sent = 0
        self.last_t: float | None = None
        self.online: bool | None = None
        link.subscribe(topics.robot(robot, "percepts"), self._percepts)
        link.subscribe(topics.robot(robot, "presence"), self._presence)

    def _presence(self, topic: str, payload: bytes) -> None:
        try:
            rec = json.loads(payload) if payload else {}
        except (ValueError, UnicodeDecodeError):
            rec = {}
        online = bool(rec.get("online")) if isinstance(rec, dict) else False
        reason = str(rec.get("reason", "")) if isinstance(rec, dict) else ""
        if online != self.online:
            self.online = online
            self.events.robot_presence(online, reason)

    def _percepts(self, topic: str, payload: bytes) -> None:
        try:
            batch = decode_percepts(payload)
        except WireError as err:
            self.events.fault(err.code, topic, err.message)
            return

        def terms(texts: list[str]) -> list[Term]:
            out = []
            for text in texts:
                try:
                    out.append(self.parse(text))
                except WireError as err:
                    self.events.fault(BAD_PERCEPT, topic, err.message)
            return out
        self.last_t = batch.t
        self.events.batch(Batch(batch.t, batch.kind, terms(batch.facts), terms(batch.remove),
                                topic))

    def ack(self) -> None:
        """After the round that took the latest batch: its controls are out (a simulator
        in lockstep waits for this before it steps on)."""
        if self.last_t is not None:
            self.link.publish(self.topic, encode_ack(self.me, self.last_t))

    def finish(self) -> None:
        return None         # the offline record says it (the robot's fail-safe follows it)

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
