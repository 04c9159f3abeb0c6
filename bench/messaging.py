"""Messaging between agent processes over a real MQTT broker (mosquitto on loopback).

1. Round trip: two `teleor agent` processes, a pinger (tests/net/programs/pinger.tr) and an
   echo agent (echo.tr); ping(N) -> pong(N) -> ping(N + 1) ... ; each round trip is timed
   from the pinger's trace (its `sent` ping(N) to its `received` pong(N), one clock), so it
   includes both agents' handling (handle_message, a round of every task) and the trace.
   Targets: p50 <= 5 ms, p99 <= 20 ms.
2. Throughput: 50 echo agents (each its own MQTT client, session and RealTimeAgent; ten to
   a process) on one broker; a driver sends ping(I) to them round-robin at 1,000 messages/s
   in total for 5 s and counts the distinct pong(I) replies.  Target: none lost.

Prints the figures and `target ...: met` / `NOT met` (bench/summary.py collects them).
"""

from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

ECHO = ROOT / "tests/net/programs/echo.tr"
PINGER = ROOT / "tests/net/programs/pinger.tr"
PER_PROCESS = 10


def host(first: int, count: int, url: str) -> int:
    """Run echo agents e{first}..e{first+count-1}@bench in this process until SIGTERM."""
    from teleor.lang.parser import parse_file
    from teleor.net.process import AgentProcess
    from teleor.net.transports import Spec
    from teleor.runtime.evaluator import Program
    program = Program(parse_file(str(ECHO)).program)
    procs = [AgentProcess(program, [], Spec(url, f"e{i}", "bench"))
             for i in range(first, first + count)]
    for p in procs:
        p.start()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    print("ready", flush=True)
    stop.wait()
    for p in procs:
        p.shutdown()
    return 0


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def round_trips(broker_url: str, tmp: Path, k: int = 1000) -> list[float]:
    from tests.net.broker import Proc
    py = sys.executable
    base = [py, "-m", "teleor", "agent", "--host", "bench", "--broker", broker_url, "--quiet"]
    echo = Proc(base + [str(ECHO), "--name", "echo"])
    trace = tmp / "pinger.jsonl"
    pinger = Proc(base + [str(PINGER), "--name", "pinger", "--task", f"go(echo@bench, {k})",
                          "--trace", str(trace)])
    end = time.monotonic() + 120
    sent: dict[str, float] = {}
    rtts: list[float] = []
    try:
        while time.monotonic() < end:
            time.sleep(0.5)
            got = sum(1 for line in trace.read_text().splitlines() if '"received"' in line)
            if got >= k + 1:
                break
    finally:
        pinger.stop()
        echo.stop()
    for line in trace.read_text().splitlines():
        e = json.loads(line)
        if e["event"] == "sent" and e["message"].startswith("ping("):
            sent[e["message"][5:-1]] = e["time"]
        elif e["event"] == "received" and e["message"].startswith("pong("):
            n = e["message"][5:-1]
            if n in sent:
                rtts.append((e["time"] - sent[n]) * 1e3)
    return rtts[10:]          # the first few include connection warm-up


def throughput(broker_url: str, port: int, agents: int = 50, rate: float = 1000.0,
               seconds: float = 5.0) -> tuple[int, int, float]:
    import paho.mqtt.client as paho
    from paho.mqtt.enums import CallbackAPIVersion
    hosts = []
    for first in range(0, agents, PER_PROCESS):
        hosts.append(subprocess.Popen(
            [sys.executable, __file__, "--host", str(first), str(min(PER_PROCESS,
                                                                     agents - first)),
             broker_url], stdout=subprocess.PIPE, text=True, cwd=ROOT))
    for h in hosts:
        assert h.stdout is not None and h.stdout.readline().strip() == "ready"
    got: set[str] = set()
    lock = threading.Lock()

    def on(c: object, u: object, m: paho.MQTTMessage) -> None:
        with lock:
            got.add(json.loads(m.payload)["msg"])
    c = paho.Client(CallbackAPIVersion.VERSION2, client_id="load@bench", clean_session=False)
    c.on_message = on
    c.max_inflight_messages_set(1000)
    c.connect("127.0.0.1", port)
    c.loop_start()
    c.subscribe("teleor/agent/bench/load/inbox", 1)
    c.publish("teleor/agent/bench/load/presence",
              json.dumps({"address": "load@bench", "online": True}), qos=1,
              retain=True).wait_for_publish(5)
    time.sleep(0.5)
    n = int(rate * seconds)
    t0 = time.perf_counter()
    for i in range(n):
        due = t0 + i / rate
        delay = due - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        to = f"e{i % agents}"
        c.publish(f"teleor/agent/bench/{to}/inbox", json.dumps(
            {"from": "load@bench", "to": f"{to}@bench", "msg": f"ping({i})",
             "id": f"load/{i}", "sent": time.time()}), qos=1)
    send_time = time.perf_counter() - t0
    end = time.monotonic() + 20
    while time.monotonic() < end:
        with lock:
            if len(got) >= n:
                break
        time.sleep(0.05)
    elapsed = time.perf_counter() - t0
    c.loop_stop()
    c.disconnect()
    for h in hosts:
        h.send_signal(signal.SIGTERM)
    for h in hosts:
        h.wait(30)
    del send_time
    return n, len(got), elapsed


def main() -> int:
    if len(sys.argv) == 5 and sys.argv[1] == "--host":
        return host(int(sys.argv[2]), int(sys.argv[3]), sys.argv[4])
    from tests.net.broker import BrokerProc, which_broker
    if which_broker() is None:
        print("messaging: no MQTT broker (install mosquitto): skipped")
        return 0
    with tempfile.TemporaryDirectory() as d:
        b = BrokerProc(Path(d) / "broker").start()
        try:
            print(f"messaging: broker {b.kind} on 127.0.0.1:{b.port}; "
                  f"{os.cpu_count()} CPUs")
            rtts = round_trips(b.url, Path(d))
            p50, p99 = pct(rtts, 0.5), pct(rtts, 0.99)
            print(f"messaging: round trip between two agent processes over {len(rtts)} "
                  f"pings: p50 {p50:.2f} ms, p99 {p99:.2f} ms, max {max(rtts):.2f} ms, "
                  f"mean {statistics.mean(rtts):.2f} ms")
            print(f"messaging: target round trip p50 <= 5 ms: "
                  f"{'met' if p50 <= 5 else 'NOT met'} ({p50:.2f} ms)")
            print(f"messaging: target round trip p99 <= 20 ms: "
                  f"{'met' if p99 <= 20 else 'NOT met'} ({p99:.2f} ms)")
            sent, answered, elapsed = throughput(b.url, b.port)
            print(f"messaging: 50 agents, {sent} pings at 1,000/s: {answered} answered in "
                  f"{elapsed:.1f} s ({answered / elapsed:.0f} replies/s), "
                  f"{sent - answered} lost")
            print(f"messaging: target no message lost at 1,000 messages/s: "
                  f"{'met' if answered == sent else 'NOT met'} ({sent - answered} lost)")
        finally:
            b.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
