"""The network side of teleor: agents and robots as processes, over MQTT or Pedro.

A stage above :mod:`teleor.runtime` (the runtime never imports it).  ``transport`` is the
one interface (an agent's mailbox and its robot link); ``mqtt`` (paho-mqtt: topics from
``address``, JSON payloads from ``wire``, presence, QoS 1 persistent sessions, reconnect)
and ``pedro`` (teleor's own Pedro client; ``robot1``: TeleoR 1.0's robot-interface
protocol) implement it; ``transports`` picks one by the URL; ``process`` is the ``teleor
agent`` command, which never asks which it has.  docs/messaging.md describes both.
"""
