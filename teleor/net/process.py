"""``teleor agent``: one agent as a long-running process on an MQTT broker.

The multi-task :class:`~teleor.runtime.realtime.RealTimeAgent` runs underneath, on the wall
clock.  Around it:

- the **message handler** (paho's network thread): a payload on the agent's inbox is read
  strictly (:mod:`teleor.net.wire`), its TeleoR text parsed with the program's database,
  checked ground and against the type of ``handle_message``'s first argument, dropped if
  its id was seen already (a QoS 1 redelivery), and queued for the agent, which runs
  ``handle_message(Msg, From)`` (or ``handle_invalid_message``) and then every task;
- the **router**: ``Msg to name@host`` publishes to that agent's inbox when its presence
  record says it is online; otherwise the agent gets the belief ``send_failed(Msg, To)``
  (and the log a ``net-send-failed`` line);
- **subscriptions** (``--subscribe PATTERN``, Pedro style): messages published ``to pedro``
  whose term matches a pattern are delivered like addressed ones;
- the **robot link** (``--robot mqtt:ROBOT``): controls out, percept batches in;
- the **allow-list** (``--allow ADDRESS``, ``*`` wildcards): a message from a sender
  outside it whose handling would start or kill a task is refused (``net-refused``);
- the **trace** (``--trace FILE.jsonl``): the rounds and arbiter events ``teleor trace``
  writes, plus ``sent``, ``received``, ``diagnostic``, ``presence`` and ``connection``
  events (docs/messaging.md);
- **shutdown** on SIGINT/SIGTERM: every task is ended (its robot actions stopped), the
  stops are acknowledged by the broker, the offline record is published, then the process
  exits 0.

Every fault in input from the network is a diagnostic on stderr (``teleor agent A: warning:
TOPIC: MESSAGE [net-…]``) and a trace event; the agent carries on.
"""

from __future__ import annotations

import argparse
import fnmatch
import signal
import sys
import threading
import time
from typing import IO, Any, Sequence

from teleor.lang import ast as A
from teleor.logic.builtins import EvalError
from teleor.logic.terms import Atom, Struct, Term, deref, is_ground, term_text, unify, undo
from teleor.net.address import Address, AddressError, Topics, default_host, robot_name
from teleor.net.mqtt import Broker, BrokerError, Link, MqttRouter, Presence, presence_record
from teleor.net.robot import MqttRobot, NoRobot
from teleor.net.options import MAX_BYTES
from teleor.net.wire import (BAD_PERCEPT, DUPLICATE, ILL_TYPED, REFUSED,
                             SEND_FAILED, UNPARSABLE, WRONG_ADDRESSEE, PerceptBatch, Seen,
                             WireError, decode_message, term_parser)
from teleor.runtime.evaluator import NoRuleApplies, Program, TaskError, run_action
from teleor.runtime.realtime import RealTimeAgent, _Item
from teleor.runtime.trace import TraceSink


class LockedSink:
    """A trace sink several threads write to (the agent's and the network's)."""

    def __init__(self, inner: TraceSink, tee: Any = None) -> None:
        self.inner = inner
        self.tee = tee
        self._lock = threading.Lock()

    def emit(self, event: dict[str, Any]) -> None:
        with self._lock:
            self.inner.emit(event)
        if self.tee is not None:
            self.tee(event)


class NetAgent(RealTimeAgent):
    """RealTimeAgent plus what the network needs: beliefs told by the runtime
    (``send_failed``), and the allow-list of senders that may start or kill tasks."""

    def __init__(self, *args: Any, allow: list[str] | None = None, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.allow = allow
        self.on_refused: Any = None
        self.on_batch_done: Any = None

    def tell(self, facts: list[Term]) -> None:
        """Add beliefs (remembered facts) as one update, then a round of every task."""
        self._put(_Item("remember", list(facts)))

    def allowed(self, sender: str) -> bool:
        return self.allow is None or any(fnmatch.fnmatchcase(sender, p) for p in self.allow)

    def _changes_tasks(self, msg: Term, sender: Term) -> bool:
        """Would handling this message start or kill a task?  (The handler's dry run.)"""
        prog = self.replay.program
        snap = self.replay.agent.store.snapshot()
        for hook in ("handle_message", "handle_invalid_message"):
            if (hook, 2) not in prog.act_rules:
                continue
            try:
                r = run_action(prog, Struct(hook, (msg, sender)), snap, snap.globals)
            except NoRuleApplies:
                continue
            except (TaskError, EvalError):
                return False
            return bool(r.tasks)
        return False

    def _handle_locked(self, items: list[_Item], now: float) -> None:
        rest: list[_Item] = []
        batch = any(i.kind in ("percepts", "delta") for i in items)
        for item in items:
            if item.kind == "remember":
                if rest:
                    super()._handle_locked(rest, now)
                    rest = []
                self._remember(item.facts, now)
            elif (item.kind == "message" and self.allow is not None
                  and item.message is not None and item.sender is not None
                  and not self.allowed(term_text(item.sender))
                  and self._changes_tasks(item.message, item.sender)):
                if self.on_refused is not None:
                    self.on_refused(item.message, item.sender)
            else:
                rest.append(item)
        if rest or not items:
            super()._handle_locked(rest, now)
        if batch and self.on_batch_done is not None:
            self.on_batch_done()

    def _remember(self, facts: list[Term], now: float) -> None:
        self.replay.remember(facts, now)
        self.rounds += 1


def _message_type(program: Program) -> A.TypeExpr | None:
    """The declared type of handle_message's first argument (None: any term)."""
    for it in program.ast.items:
        if isinstance(it, A.Decl) and it.name == "handle_message" and it.params \
                and len(it.params) == 2:
            t = it.params[0].type
            if isinstance(t, A.TypeName) and t.name in ("term", "tel_term"):
                return None
            return t
    return None


def matches(pattern: Term, term: Term) -> bool:
    trail: list[Any] = []
    ok = unify(pattern, term, trail)
    undo(trail, 0)
    return ok


class AgentProcess:
    """The pieces of one agent process, wired together; :meth:`run` until a signal."""

    def __init__(self, program: Program, tasks: list[tuple[str, Term]], me: Address,
                 broker: Broker, topics: Topics, robot: str | None = None,
                 subscribe: Sequence[str] = (), allow: list[str] | None = None,
                 trace: IO[str] | None = None, log: IO[str] = sys.stderr,
                 max_bytes: int = MAX_BYTES, monitor: bool = False,
                 reconnect_max: float = 5.0) -> None:
        from teleor.runtime.trace import JsonlSink, NullSink
        self.program = program
        self.me = me
        self.topics = topics
        self.log = log
        self.max_bytes = max_bytes
        self.parse = term_parser(program.db)
        self.msg_type = _message_type(program)
        self.seen = Seen()
        self.received = 0
        self.diagnostics = 0
        self._t0 = time.monotonic()
        self.sink = LockedSink(JsonlSink(trace) if trace is not None else NullSink(),
                               tee=self._tee)
        self.patterns = [self._pattern(p) for p in subscribe]
        self.presence = Presence(topics)
        self.presence.listeners.append(self._presence_changed)
        self.link = Link(f"agent:{me}", broker,
                         will=(topics.presence(me),
                               presence_record(str(me), False, "connection lost")),
                         online=(topics.presence(me), presence_record(str(me), True)),
                         reconnect_max=reconnect_max, on_event=self._link_event)
        self.router = MqttRouter(self.link, me, topics, self.presence, self._send_failed,
                                 self._sent)
        self.robot: MqttRobot | NoRobot
        if robot is not None:
            self.robot = MqttRobot(self.link, me, robot, topics, self._batch, self._wire_error,
                                   self._robot_presence)
        else:
            self.robot = NoRobot()
        self.agent = NetAgent(program, self.robot, tasks, self.sink, monitor=monitor,
                              allow=allow)
        self.agent.replay.name_process(me.name)     # this_process_name: the --name
        self.agent.replay.router = self.router
        self.agent.on_refused = self._refused
        if isinstance(self.robot, MqttRobot):
            self.agent.on_batch_done = self.robot.ack
        self.link.subscribe(topics.all_presence(), self.presence.on_record)
        self.link.subscribe(topics.inbox(me), self._inbox)
        for functor, arity in sorted({self._key(p) for p in self.patterns}):
            self.link.subscribe(topics.publication(functor, arity), self._publication)
        self._stop = threading.Event()
        self._errors_shown = 0

    # -- logging
    def now(self) -> float:
        return self.agent.clock.now()

    def _say(self, text: str) -> None:
        print(f"teleor agent {self.me}: {text}", file=self.log, flush=True)

    def diagnostic(self, code: str, where: str, message: str) -> None:
        self.diagnostics += 1
        self._say(f"warning: {where}: {message} [{code}]")
        self.sink.emit({"event": "diagnostic", "time": round(self.now(), 6), "code": code,
                        "where": where, "message": message})

    def _tee(self, event: dict[str, Any]) -> None:
        if event.get("event") == "note":
            self._say(f"note: {event.get('note')}")

    def _link_event(self, what: str, detail: str) -> None:
        self.sink.emit({"event": "connection", "time": round(self.now(), 6), "what": what,
                        "detail": detail})
        if what != "connected" or self.link.connects > 1:
            self._say(f"broker {what}: {detail}")

    def _presence_changed(self, address: str, online: bool, reason: str) -> None:
        self.sink.emit({"event": "presence", "time": round(self.now(), 6),
                        "address": address, "online": online, "reason": reason})

    def _robot_presence(self, online: bool, reason: str) -> None:
        assert isinstance(self.robot, MqttRobot)
        self.sink.emit({"event": "presence", "time": round(self.now(), 6),
                        "address": f"robot:{self.robot.robot}", "online": online,
                        "reason": reason})
        if not online:
            self._say(f"robot {self.robot.robot} is offline"
                      + (f" ({reason})" if reason else "") + "; its percepts have stopped")

    # -- subscriptions
    def _pattern(self, text: str) -> Term:
        try:
            t = self.parse(text)
        except WireError as err:
            raise ValueError(f"--subscribe `{text}`: {err.message}") from None
        if type(deref(t)) not in (Atom, Struct):
            raise ValueError(f"--subscribe `{text}`: a pattern is an atom or a compound term")
        return t

    @staticmethod
    def _key(p: Term) -> tuple[str, int]:
        t = deref(p)
        if type(t) is Struct:
            return (t.name, len(t.args))
        assert type(t) is Atom
        return (t.name, 0)

    # -- the router's reports
    def _send_failed(self, msg: Term, to: Term, why: str) -> None:
        self.diagnostic(SEND_FAILED, term_text(to), f"`{term_text(msg)}` not sent: {why}")
        self.agent.tell([Struct("send_failed", (msg, to))])

    def _sent(self, msg: Term, to: Term, mid: str) -> None:
        self.sink.emit({"event": "sent", "time": round(self.now(), 6),
                        "message": term_text(msg), "to": term_text(to), "id": mid})

    def _refused(self, msg: Term, sender: Term) -> None:
        self.diagnostic(REFUSED, term_text(sender),
                        f"`{term_text(msg)}` refused: {term_text(sender)} is not allowed to "
                        f"start or kill tasks (--allow)")

    # -- what arrives
    def _wire_error(self, topic: str, err: WireError) -> None:
        self.diagnostic(err.code, topic, err.message)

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
            if not publication and wm.to != self.me:
                raise WireError(WRONG_ADDRESSEE, f"addressed to {wm.to}, not to {self.me}: "
                                                 f"no agent of that name here")
            if not self.seen.first(wm.id):
                self.sink.emit({"event": "duplicate", "time": round(self.now(), 6),
                                "id": wm.id, "from": str(wm.sender)})
                return
            msg = self.parse(wm.text)
            if not is_ground(msg):
                raise WireError(UNPARSABLE, f"`{wm.text}` has variables: a message is ground")
            if self.msg_type is not None and \
                    not self.agent.replay.agent.store.types.member(msg, self.msg_type):
                from teleor.lang.printer import Printer
                raise WireError(ILL_TYPED, f"`{wm.text}` is not of type "
                                           f"`{Printer('teleor1').type(self.msg_type)}` "
                                           f"(handle_message's first argument)")
        except WireError as err:
            self.diagnostic(err.code, topic, err.message)
            return
        if publication and not any(matches(p, msg) for p in self.patterns):
            return
        self.received += 1
        self.sink.emit({"event": "received", "time": round(self.now(), 6),
                        "message": term_text(msg), "from": str(wm.sender), "id": wm.id,
                        "sent": wm.sent, "latency_ms": round((time.time() - wm.sent) * 1e3, 3)})
        self.agent.message(msg, Atom(str(wm.sender)))

    def _batch(self, batch: PerceptBatch) -> None:
        def terms(texts: list[str]) -> list[Term]:
            out = []
            for text in texts:
                try:
                    t = self.parse(text)
                except WireError as err:
                    self.diagnostic(BAD_PERCEPT, "percepts", err.message)
                    continue
                if not is_ground(t):
                    self.diagnostic(BAD_PERCEPT, "percepts", f"`{text}` is not ground")
                    continue
                out.append(t)
            return out
        if batch.kind == "percepts":
            self.agent.percepts(terms(batch.facts))
        else:
            self.agent.update(terms(batch.facts), terms(batch.remove))

    # -- life
    def start(self, timeout: float = 10.0, wait_for: Sequence[str] = (),
              wait_timeout: float | None = None) -> bool:
        """Connect, then (once every agent of ``wait_for`` is online) start the tasks;
        False if ``wait_timeout`` or a stop request came first."""
        self.link.start(timeout)
        self.link.wait_subscribed(timeout)
        time.sleep(0.1)     # retained presence records follow the subscription's ack
        end = None if wait_timeout is None else time.monotonic() + wait_timeout
        absent = [a for a in wait_for if self.presence.online(a) is not True]
        if absent:
            self._say(f"waiting for {', '.join(absent)}")
        while any(self.presence.online(a) is not True for a in wait_for):
            if self._stop.wait(0.02) or (end is not None and time.monotonic() > end):
                return False
        self.agent.start()
        self.agent.update()   # a first round: every task responds to what it knows
        return True

    def request_stop(self, *_: object) -> None:
        self._stop.set()

    def goals_hold(self) -> bool:
        """Every task (there is one at least) is done, and none failed: the innermost
        call of its fired stack fires its first rule (its goal) and no robot action runs
        (so a wrapper such as task_wrapper is done when the wrapped call is)."""
        with self.agent._lock:
            last = dict(self.agent.replay.last)
            names = list(self.agent.replay.agent.tasks)
        if not names or self.agent.failed:
            return False
        return all(n in last and last[n].error is None and bool(last[n].stack)
                   and last[n].stack[-1].firing.rule == 0 and not last[n].actions
                   for n in names)

    def report_errors(self) -> None:
        errs = self.agent.errors
        for e in errs[self._errors_shown:]:
            self._say(f"error: {e}")
        self._errors_shown = len(errs)

    def shutdown(self) -> None:
        """Robot actions stopped first (every task ended), then the offline record."""
        for name in list(self.agent.state()):
            self.agent.kill_task(name)
        self.agent.wait_idle(3.0)
        self.agent.stop()
        self.report_errors()
        self.link.stop(last=(self.topics.presence(self.me),
                             presence_record(str(self.me), False, "shut down")))


def status_table(p: AgentProcess) -> Any:
    from rich.table import Table
    st = p.agent.state()
    t = Table(title=f"{p.me}  t = {p.now():6.1f} s  "
                    f"{'connected' if p.link.connected else 'RECONNECTING'}")
    for col in ("task", "status", "holds", "waits for"):
        t.add_column(col)
    for name, s in st.items():
        t.add_row(name, str(s["status"]), ", ".join(s["holds"]),  # type: ignore[arg-type]
                  ", ".join(s["need"]) if s["status"] == "waiting" else "")  # type: ignore[arg-type]
    for name, why in p.agent.failed.items():
        t.add_row(name, "failed", why, "")
    t.caption = (f"rounds {p.agent.rounds}  sent {p.router.sent}  received {p.received}  "
                 f"controls {p.robot.sent}  diagnostics {p.diagnostics}")
    return t


def _fail(msg: str) -> int:
    print(f"teleor agent: error: {msg}", file=sys.stderr)
    return 2


def agent_command(args: argparse.Namespace, program: Program,
                  tasks: list[tuple[str, Term]]) -> int:
    try:
        me = Address.parse(f"{args.name}@{args.host or default_host()}")
        robot = None
        if args.robot is not None:
            if not args.robot.startswith("mqtt:"):
                return _fail(f"--robot `{args.robot}`: write mqtt:ROBOT")
            robot = robot_name(args.robot[len("mqtt:"):])
        broker = Broker.parse(args.broker, args.username, args.password, args.cafile,
                              args.certfile, args.keyfile, args.tls_insecure)
    except (AddressError, BrokerError) as err:
        return _fail(str(err))
    if args.max_message_bytes <= 0:
        return _fail("--max-message-bytes must be positive")
    trace = open(args.trace, "w", encoding="utf-8", buffering=1) if args.trace else None
    try:
        try:
            proc = AgentProcess(program, tasks, me, broker, Topics(args.topic_root), robot,
                                args.subscribe, args.allow, trace,
                                max_bytes=args.max_message_bytes, monitor=args.debug)
        except ValueError as err:
            return _fail(str(err))
        signal.signal(signal.SIGTERM, proc.request_stop)
        signal.signal(signal.SIGINT, proc.request_stop)
        try:
            waits = [str(Address.parse(a)) for a in args.wait_for]
        except AddressError as err:
            return _fail(f"--wait-for: {err}")
        try:
            started = proc.start(wait_for=waits, wait_timeout=args.max_time)
        except BrokerError as err:
            return _fail(str(err))
        if not started:
            proc.link.stop(last=(proc.topics.presence(me),
                                 presence_record(str(me), False, "shut down")))
            return _fail(f"stopped while waiting for {', '.join(waits)}")
        print(f"teleor agent {me}: online at {broker.url()}"
              + (f", robot {robot}" if robot else "")
              + f", {len(tasks)} task{'s' if len(tasks) != 1 else ''}", flush=True)
        end = None if args.max_time is None else time.monotonic() + args.max_time
        live = None
        if sys.stdout.isatty() and not args.quiet:
            from rich.console import Console
            from rich.live import Live
            live = Live(console=Console(file=sys.stdout), refresh_per_second=4)
            live.__enter__()
        done_since: float | None = None
        done = False
        try:
            while not proc._stop.wait(0.05):
                proc.report_errors()
                if live is not None:
                    live.update(status_table(proc))
                if args.until_done:
                    if proc.goals_hold():
                        done_since = done_since or time.monotonic()
                        if time.monotonic() - done_since >= args.settle:
                            done = True
                            break
                    else:
                        done_since = None
                if end is not None and time.monotonic() >= end:
                    break
        finally:
            if live is not None:
                live.update(status_table(proc))
                live.__exit__(None, None, None)
        proc.shutdown()
        print(f"teleor agent {me}: stopped after {proc.agent.rounds} rounds; sent "
              f"{proc.router.sent}, received {proc.received}, controls {proc.robot.sent}, "
              f"diagnostics {proc.diagnostics}", flush=True)
        for name, why in proc.agent.failed.items():
            print(f"teleor agent {me}: task {name} failed: {why}", file=sys.stderr)
        if args.until_done:
            print(f"teleor agent {me}: " + ("done: every task's goal holds" if done else
                                            "not done: stopped before every goal held"),
                  flush=True)
            return 0 if done else 1
        return 0
    finally:
        if trace is not None:
            trace.close()

