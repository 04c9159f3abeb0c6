"""Security against a real mosquitto: user names and passwords, the example ACL
(examples/mosquitto/acl) confining each agent to its topics, and TLS (mqtts://)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Iterator

import pytest

from tests.net.broker import (PY, ROOT, BrokerProc, Peer, Proc, agent, free_port, trace_events,
                              which_broker)

pytestmark = pytest.mark.needs(shutil.which("mosquitto_passwd") is not None and
                               which_broker() == "mosquitto",
                               "mosquitto (its password file, ACL and TLS listener "
                               "configuration): apt-get install mosquitto")


@pytest.fixture
def secured(tmp_path: Path) -> Iterator[BrokerProc]:
    pw = tmp_path / "passwords"
    pw.write_text("rob:rob-secret\nbill:bill-secret\n")
    subprocess.run(["mosquitto_passwd", "-U", str(pw)], check=True)
    pw.chmod(0o600)
    b = BrokerProc(tmp_path / "broker", anonymous=False,
                   extra=f"password_file {pw}\nacl_file {ROOT}/examples/mosquitto/acl\n").start()
    yield b
    b.stop()


def test_wrong_password_is_refused(secured: BrokerProc) -> None:
    p = Proc([PY, "-m", "teleor", "agent", "examples/net/helper.tr", "--name", "bill", "--host",
              "phone.home", "--broker", secured.url, "--username", "bill",
              "--password", "wrong"], ready=None)
    assert p.wait(30) == 2
    assert "refused the connection" in p.err() and "Traceback" not in p.err()


def test_acl_confines_each_agent_to_its_topics(secured: BrokerProc, tmp_path: Path) -> None:
    bill = agent(secured, "examples/net/helper.tr", "bill", host="phone.home",
                 trace=tmp_path / "bill.jsonl",
                 *["--broker", f"mqtt://bill:bill-secret@127.0.0.1:{secured.port}"])
    rob = Peer(secured, address="rob@lab", user=("rob", "rob-secret"))
    try:
        rob.subscribe("teleor/agent/phone.home/bill/inbox")      # not rob's: the ACL denies it
        rob.send("bill@phone.home", "help(close_gripper(), wait(2, repeat(3)))")
        assert rob.wait(lambda: any(m["msg"] == "retry(close_gripper())"
                                    for m in rob.payloads("lab/rob/inbox")))
        # rob saw nothing of bill's inbox, and cannot fake bill's presence record
        assert not rob.payloads("bill/inbox")
        rob.publish("teleor/agent/phone.home/bill/presence", b'{"online": false}', True)
        watcher = Peer(secured, user=("bill", "bill-secret"))
        watcher.subscribe("teleor/agent/phone.home/bill/presence")
        assert watcher.wait(lambda: watcher.payloads("presence"))
        assert watcher.payloads("presence")[-1]["online"] is True
        watcher.close()
    finally:
        bill.stop()
        rob.close()
    assert [e["from"] for e in trace_events(tmp_path / "bill.jsonl", "received")] == ["rob@lab"]


def _certs(d: Path) -> tuple[Path, Path, Path]:
    d.mkdir()
    run = lambda *a: subprocess.run(["openssl", *a], check=True, cwd=d,  # noqa: E731
                                    capture_output=True)
    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.crt",
        "-days", "2", "-subj", "/CN=teleor test CA")
    run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "server.key", "-out", "server.csr",
        "-subj", "/CN=127.0.0.1")
    (d / "ext").write_text("subjectAltName=IP:127.0.0.1\n")
    run("x509", "-req", "-in", "server.csr", "-CA", "ca.crt", "-CAkey", "ca.key",
        "-CAcreateserial", "-out", "server.crt", "-days", "2", "-extfile", "ext")
    return d / "ca.crt", d / "server.crt", d / "server.key"


@pytest.mark.needs(shutil.which("openssl") is not None, "openssl, for test certificates")
def test_tls_connection(tmp_path: Path) -> None:
    ca, crt, key = _certs(tmp_path / "certs")
    tls_port = free_port()
    b = BrokerProc(tmp_path / "broker", extra=f"listener {tls_port} 127.0.0.1\ncafile {ca}\n"
                                              f"certfile {crt}\nkeyfile {key}\n").start()
    try:
        bad = Proc([PY, "-m", "teleor", "agent", "tests/net/programs/echo.tr", "--name", "e",
                    "--host", "lab", "--broker", f"mqtts://127.0.0.1:{tls_port}"], ready=None)
        assert bad.wait(30) == 2 and "Traceback" not in bad.err()   # no CA: not trusted
        assert "certificate verify failed" in bad.err(), bad.err()
        a = agent(b, "tests/net/programs/echo.tr", "secure",
                  *["--broker", f"mqtts://127.0.0.1:{tls_port}", "--cafile", str(ca)])
        peer = Peer(b, address="plain@test")             # on the plain listener
        try:
            peer.send("secure@lab", "ping(3)")
            assert peer.wait(lambda: any(m["msg"] == "pong(3)" for m in
                                         peer.payloads("/inbox")))
        finally:
            a.stop()
            peer.close()
    finally:
        b.stop()
