"""Which transport a URL names, and how to open it: ``mqtt://`` and ``mqtts://``
(:mod:`teleor.net.mqtt`), ``pedro://`` (:mod:`teleor.net.pedro`).

:class:`Spec` holds what ``teleor agent`` (or a test) says about the router; the agent
process opens it with :meth:`Spec.open` and never asks which kind it got.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from urllib.parse import urlsplit

from teleor.net.address import Address, AddressError, Topics, default_host, robot_name
from teleor.net.options import MAX_BYTES
from teleor.net.transport import Events, Transport, TransportError
from teleor.net.wire import TermParser

SCHEMES = {"mqtt": "mqtt", "mqtts": "mqtt", "pedro": "pedro"}


@dataclass(frozen=True)
class Spec:
    url: str
    name: str
    host: str | None = None             # None: this machine's (MQTT) / the router's view (Pedro)
    username: str | None = None
    password: str | None = None
    cafile: str | None = None
    certfile: str | None = None
    keyfile: str | None = None
    tls_insecure: bool = False
    topic_root: str = "teleor"
    max_bytes: int = MAX_BYTES
    reconnect_max: float = 5.0
    convention: str | None = None       # a Pedro robot's percept convention (None: its own)

    @property
    def kind(self) -> str:
        scheme = urlsplit(self.url).scheme
        kind = SCHEMES.get(scheme)
        if kind is None:
            raise TransportError(f"`{self.url}`: a broker is mqtt://HOST:PORT, "
                                 f"mqtts://HOST:PORT or pedro://HOST:PORT")
        return kind

    def check(self) -> None:
        """TransportError (or AddressError) for a URL, name or option that cannot work,
        before anything connects."""
        kind = self.kind
        Address.parse(f"{self.name}@{self.host or 'localhost'}")
        if self.max_bytes <= 0:
            raise TransportError("--max-message-bytes must be positive")
        if self.convention is not None and kind != "pedro":
            raise TransportError("--convention is for a Pedro robot (--broker pedro://...): "
                                 "an MQTT robot's batches say which convention they are")
        if kind == "mqtt":
            from teleor.net.mqtt import Broker
            Broker.parse(self.url, self.username, self.password, self.cafile,
                         self.certfile, self.keyfile, self.tls_insecure)
        else:
            from teleor.net.pedro import Router
            Router.parse(self.url)

    def address(self) -> Address:
        """The agent's address as far as it is known before connecting."""
        return Address.parse(f"{self.name}@{self.host or default_host()}")

    def open(self, events: Events, parse: TermParser) -> Transport:
        self.check()
        if self.kind == "mqtt":
            from teleor.net.mqtt import Broker, MqttTransport
            broker = Broker.parse(self.url, self.username, self.password, self.cafile,
                                  self.certfile, self.keyfile, self.tls_insecure)
            return MqttTransport(self.address(), broker, Topics(self.topic_root), parse,
                                 events, self.max_bytes, self.reconnect_max)
        from teleor.net.pedro import PedroTransport, Router
        return PedroTransport(self.name, Router.parse(self.url), events, self.host,
                              self.max_bytes, self.reconnect_max, convention=self.convention)


def robot_of(text: str, kind: str) -> str:
    """``--robot KIND:NAME`` (KIND the transport's: mqtt or pedro) -> NAME."""
    prefix, _, name = text.partition(":")
    if not name or prefix not in ("mqtt", "pedro"):
        raise AddressError(f"--robot `{text}`: write {kind}:ROBOT")
    if prefix != kind:
        raise AddressError(f"--robot `{text}`: this agent's router is {kind} "
                           f"(--broker); write {kind}:ROBOT")
    if kind == "pedro" and "@" in name:     # a robot process on another host
        return str(Address.parse(name))
    return robot_name(name)


def spec_of(args: argparse.Namespace) -> Spec:
    return Spec(args.broker, args.name, args.host, args.username, args.password, args.cafile,
                args.certfile, args.keyfile, args.tls_insecure, args.topic_root,
                args.max_message_bytes, convention=args.convention)
