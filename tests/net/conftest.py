"""The broker fixture: one real broker for the tests of this directory (mosquitto, or the
embedded amqtt broker as the fallback); the tests skip, saying why, only if neither is
installed."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import pytest

from tests.net.broker import BrokerProc, which_broker
from tests.needs import needs


@pytest.fixture(scope="session")
def broker(tmp_path_factory: pytest.TempPathFactory) -> Iterator[BrokerProc]:
    if which_broker() is None:
        needs(False, "an MQTT broker: install mosquitto (apt-get install mosquitto) or "
                     "pip install 'teleor[broker]' (amqtt)")
    b = BrokerProc(tmp_path_factory.mktemp("broker")).start()
    print(f"\nMQTT broker for tests/net: {b.kind} on 127.0.0.1:{b.port}")
    yield b
    b.stop()


@pytest.fixture
def own_broker(tmp_path: Path) -> Iterator[BrokerProc]:
    """A broker of the test's own (for tests that restart or reconfigure it)."""
    if which_broker() is None:
        needs(False, "an MQTT broker: install mosquitto (apt-get install mosquitto) or "
                     "pip install 'teleor[broker]' (amqtt)")
    b = BrokerProc(tmp_path / "broker").start()
    yield b
    b.stop()


_ran: list[str] = []


@pytest.fixture(scope="session", autouse=True)
def _which(request: pytest.FixtureRequest) -> None:
    kind = which_broker()
    _ran.append(kind or "none")


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    if _ran:
        kind = _ran[0]
        terminalreporter.write_line(
            "tests/net: MQTT broker: " + (kind if kind != "none" else
                                           "none found (tests skipped)")
            + (" (the embedded fallback)" if kind == "amqtt" else ""))
