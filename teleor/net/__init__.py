"""The network side of teleor: agents and robots as processes that talk over MQTT.

A stage above :mod:`teleor.runtime` (the runtime never imports it).  ``address`` maps agent
addresses ``name@host`` to topics, ``wire`` reads and writes the JSON payloads, ``mqtt``
is the paho-mqtt link (presence, QoS 1 persistent sessions, reconnect) and the agent's
Router, ``robot`` a RobotInterface over the broker, ``process`` the ``teleor agent``
command.  docs/messaging.md describes the topics and payloads.
"""
