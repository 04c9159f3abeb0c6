"""The broker fixture: one real broker for the tests of this directory (mosquitto, or the
embedded amqtt broker as the fallback); the tests skip, saying why, only if neither is
installed."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import pytest

from tests.net.broker import BrokerProc, which_broker
from tests.net.nets import Net
from tests.net.pedro_router import PEDRO_MISSING, PedroProc, pedro_binary
from tests.needs import needs

# The shared behaviour runs against both: over MQTT in the default suite (as it always
# has), over Pedro in the slow one (.ci/run), which keeps make test's time where it was.
TRANSPORTS = ("mqtt", pytest.param("pedro", marks=pytest.mark.slow))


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


@pytest.fixture(scope="session")
def pedro_router(tmp_path_factory: pytest.TempPathFactory) -> Iterator[PedroProc]:
    """One Pedro router (the TeleoR 1.0 build's) for the tests of this directory."""
    needs(pedro_binary() is not None, PEDRO_MISSING)
    r = PedroProc(tmp_path_factory.mktemp("pedro")).start()
    yield r
    r.stop()


@pytest.fixture(params=TRANSPORTS)
def net(request: pytest.FixtureRequest) -> Net:
    """The shared router of each transport in turn: a test of what both do alike."""
    if request.param == "mqtt":
        return Net("mqtt", request.getfixturevalue("broker"))
    return Net("pedro", request.getfixturevalue("pedro_router"))


@pytest.fixture(params=TRANSPORTS)
def own_net(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Net]:
    """A router of the test's own, of each transport in turn (a test that restarts it)."""
    if request.param == "mqtt":
        yield Net("mqtt", request.getfixturevalue("own_broker"))
        return
    needs(pedro_binary() is not None, PEDRO_MISSING)
    r = PedroProc(tmp_path / "pedro").start()
    yield Net("pedro", r)
    r.stop()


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
