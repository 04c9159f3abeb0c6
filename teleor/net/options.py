"""The options of ``teleor agent`` (free of heavy imports: every ``teleor`` command builds
its argument parser)."""

from __future__ import annotations

import argparse

from teleor.validate import web_address

MAX_BYTES = 64 * 1024


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="PROGRAM")
    p.add_argument("--name", required=True, help="the agent's name: its address is NAME@HOST")
    p.add_argument("--host", help="the address's host part (default: this machine's name; "
                                  "on Pedro, the address the router sees it at)")
    p.add_argument("--broker", default="mqtt://127.0.0.1:1883", metavar="URL",
                   help="mqtt://[USER:PASSWORD@]HOST:PORT, mqtts:// for TLS, or "
                        "pedro://HOST:PORT for a Pedro router, TeleoR 1.0's (default "
                        "mqtt://127.0.0.1:1883)")
    p.add_argument("--task", action="append", default=[], metavar="[NAME=]CALL",
                   help="a task to start, e.g. \"collect()\"; repeatable")
    p.add_argument("--robot", metavar="mqtt:ROBOT | pedro:ROBOT",
                   help="send controls to, and take percept batches from, robot ROBOT: "
                        "its topics (mqtt:), or the Pedro process of that name, speaking "
                        "TeleoR 1.0's robot interface (pedro:, e.g. pedro:twoArmSim)")
    p.add_argument("--convention", choices=("all", "updates"),
                   help="a Pedro robot's percept convention (TeleoR 1.0's start_agent: all "
                        "or updates; default: taken from its first percept message)")
    p.add_argument("--subscribe", action="append", default=[], metavar="PATTERN",
                   help="a Pedro subscription for the whole run, PATTERN or \"PATTERN :: "
                        "CONDITION\": messages published `to pedro` that it reaches, e.g. "
                        "\"news(weather, T) :: T > 20\"; repeatable")
    p.add_argument("--allow", action="append", metavar="ADDRESS",
                   help="a sender whose messages may start or kill tasks (* wildcards, e.g. "
                        "\"*@lab\"); repeatable; without it every sender may")
    p.add_argument("--wait-for", action="append", default=[], metavar="ADDRESS",
                   help="start the tasks only once the agent ADDRESS is online (its presence "
                        "record); repeatable")
    p.add_argument("--trace", metavar="FILE.jsonl", help="write the JSONL trace")
    p.add_argument("--username", help="the broker user name")
    p.add_argument("--password", help="the broker password (or TELEOR_MQTT_PASSWORD)")
    p.add_argument("--cafile", help="TLS: the CA certificate to trust (mqtts://)")
    p.add_argument("--certfile", help="TLS: this client's certificate")
    p.add_argument("--keyfile", help="TLS: this client's private key")
    p.add_argument("--tls-insecure", action="store_true",
                   help="TLS: do not check the broker's host name (testing only)")
    p.add_argument("--topic-root", default="teleor", help="the first level of every topic")
    p.add_argument("--max-message-bytes", type=int, default=MAX_BYTES, metavar="N",
                   help=f"refuse larger payloads (default {MAX_BYTES})")
    p.add_argument("--max-time", type=float, metavar="S", help="stop after S seconds")
    p.add_argument("--until-done", action="store_true",
                   help="stop once every task's goal has held for --settle seconds "
                        "(exit 0; exit 1 if --max-time comes first)")
    p.add_argument("--settle", type=float, default=1.0, metavar="S",
                   help="with --until-done: how long the goals must hold (default 1 s)")
    p.add_argument("--quiet", action="store_true", help="no live status")
    p.add_argument("--web", type=web_address, metavar="[HOST:]PORT",
                   help="serve a live view of the agent in the browser at http://HOST:PORT/ "
                        "(HOST defaults to 127.0.0.1, this machine only; port 0: any free "
                        "port); docs/view.md")
    p.add_argument("--web-control", action="store_true",
                   help="let the page start and kill tasks and send messages (off by "
                        "default; anyone who can reach the page can then do so)")
    p.add_argument("--debug", action="store_true",
                   help="assert the arbiter's invariants after every round")
