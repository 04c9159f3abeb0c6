"""``teleor agent``: one agent as a long-running process on a message router.

The multi-task :class:`~teleor.runtime.realtime.RealTimeAgent` runs underneath, on the wall
clock.  Around it, a :class:`~teleor.net.transport.Transport` (MQTT or Pedro: this module
never asks which; :mod:`teleor.net.transports` opens the one ``--broker`` names) and:

- the **message handler** (the transport's thread): a message the transport decoded is
  checked ground and against the type of ``handle_message``'s first argument, dropped if
  its id was seen already (a redelivery), and queued for the agent, which runs
  ``handle_message(Msg, From)`` (or ``handle_invalid_message``) and then every task;
- the **router** is the transport: a message that cannot go (the addressee is offline,
  the router refused it, no connection) is the belief ``send_failed(Msg, To)`` (and the
  log a ``net-send-failed`` line);
- **subscriptions** (``subscribe/2`` in the program, ``--subscribe PATTERN``): Pedro
  subscriptions, ``Pattern`` or ``Pattern :: Condition``; messages published ``to pedro``
  that one reaches are delivered like addressed ones, from ``pedro``;
- the **robot link** (``--robot mqtt:ROBOT``, ``--robot pedro:ROBOT``): controls out,
  percept batches in;
- the **allow-list** (``--allow ADDRESS``, ``*`` wildcards): a message from a sender
  outside it whose handling would start or kill a task is refused (``net-refused``);
- the **trace** (``--trace FILE.jsonl``): the rounds and arbiter events ``teleor trace``
  writes, plus ``sent``, ``received``, ``diagnostic``, ``presence`` and ``connection``
  events (docs/messaging.md);
- **shutdown** on SIGINT/SIGTERM: every task is ended (its robot actions stopped), the
  robot is told (``finish`` on Pedro), the transport says goodbye (the offline record,
  the deregistration), then the process exits 0.

Every fault in input from the network is a diagnostic on stderr (``teleor agent A: warning:
WHERE: MESSAGE [net-…]``) and a trace event; the agent carries on.
"""

from __future__ import annotations

import argparse
import fnmatch
import signal
import sys
import threading
import time
from typing import IO, Any, Callable, Protocol, Sequence

from teleor.lang import ast as A
from teleor.logic.builtins import EvalError
from teleor.logic.terms import Atom, Struct, Term, is_ground, term_text
from teleor.net.address import Address, AddressError
from teleor.net.transport import Batch, Incoming, NoRobot, RobotLink, TransportError
from teleor.net.transports import Spec, robot_of, spec_of
from teleor.net.wire import (BAD_PERCEPT, ILL_TYPED, REFUSED, SEND_FAILED, UNPARSABLE, Seen,
                             term_parser)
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


class Watcher(Protocol):
    """What watches an agent process from outside (the browser view, teleor.view.agent):
    it is given every trace event, then the running process, and is closed at the end."""

    def emit(self, event: dict[str, object]) -> None: ...

    def attach(self, proc: "AgentProcess") -> str: ...

    def close(self) -> None: ...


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

    def _changes_tasks(self, msg: Term, sender: Term, invalid: bool = False) -> bool:
        """Would handling this message start or kill a task?  (The handler's dry run; a
        refused message, ``invalid``, goes to handle_invalid_message only.)"""
        prog = self.replay.program
        snap = self.replay.agent.store.snapshot()
        hooks = ("handle_invalid_message",) if invalid else \
            ("handle_message", "handle_invalid_message")
        for hook in hooks:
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
            elif (item.kind in ("message", "invalid") and self.allow is not None
                  and item.message is not None and item.sender is not None
                  and not self.allowed(term_text(item.sender))
                  and self._changes_tasks(item.message, item.sender,
                                          item.kind == "invalid")):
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


def _invalid_arg(program: Program) -> str | None:
    """What a refused message is handed to handle_invalid_message as: None (the program has
    no rule of it), "string" (the message's text: TeleoR 1.0's system declaration,
    ``handle_invalid_message(!string, !agent_handle)``, which an undeclared hook gets) or
    "term" (the message itself, where the program declares the argument otherwise)."""
    if ("handle_invalid_message", 2) not in program.act_rules:
        return None
    for it in program.ast.items:
        if isinstance(it, A.Decl) and it.name == "handle_invalid_message" and it.params \
                and len(it.params) == 2:
            t = it.params[0].type
            return "string" if isinstance(t, A.TypeName) and t.name == "string" else "term"
    return "string"


def _message_type(program: Program) -> A.TypeExpr | None:
    """The type of handle_message's first argument: as declared, else (TeleoR 1.0's
    system declaration, ``handle_message(!message, !agent_handle)``) the program's type
    ``message`` when it defines one; None: any term."""
    for it in program.ast.items:
        if isinstance(it, A.Decl) and it.name == "handle_message" and it.params \
                and len(it.params) == 2:
            t = it.params[0].type
            if isinstance(t, A.TypeName) and t.name in ("term", "tel_term"):
                return None
            return t
    if ("handle_message", 2) in program.act_rules and any(
            isinstance(it, A.TypeDef) and it.name == "message" for it in program.ast.items):
        return A.TypeName("message")
    return None


class AgentProcess:
    """The pieces of one agent process, wired together; :meth:`run` until a signal.  The
    transport comes from ``spec`` (teleor.net.transports): MQTT or Pedro, this class never
    asks which."""

    def __init__(self, program: Program, tasks: list[tuple[str, Term]], spec: Spec,
                 robot: str | None = None, subscribe: Sequence[str] = (),
                 allow: list[str] | None = None, trace: IO[str] | None = None,
                 log: IO[str] = sys.stderr, monitor: bool = False,
                 watch: Callable[[dict[str, object]], None] | None = None) -> None:
        from teleor.runtime.trace import JsonlSink, NullSink
        self.program = program
        self.spec = spec
        self.watch = watch
        self.log = log
        self.parse = term_parser(program.db)
        self.msg_type = _message_type(program)
        self.invalid_arg = _invalid_arg(program)
        self.seen = Seen()
        self.received = 0
        self.sends = 0
        self.diagnostics = 0
        self._t0 = time.monotonic()
        self._agent: NetAgent | None = None
        self.sink = LockedSink(JsonlSink(trace) if trace is not None else NullSink(),
                               tee=self._tee)
        self.transport = spec.open(self, self.parse)
        self.robot: RobotLink = (self.transport.robot(robot) if robot is not None
                                 else NoRobot())
        self.agent = NetAgent(program, self.robot, tasks, self.sink, monitor=monitor,
                              allow=allow)
        self._agent = self.agent
        self.agent.replay.name_process(self.transport.me.name)  # this_process_name: the --name
        self.agent.replay.router = self.transport
        self.agent.on_refused = self._refused
        if robot is not None:
            self.agent.on_batch_done = self.robot.ack
        subs = self.agent.replay.agent.threads.subscriptions
        for text in subscribe:
            if subs.add(text) == 0:
                raise ValueError(f"--subscribe `{text}`: {subs.refused[-1].split(': ', 1)[1]}")
        self.transport.follow(subs)
        self._stop = threading.Event()
        self._errors_shown = 0

    @property
    def me(self) -> Address:
        return self.transport.me

    # -- logging
    def now(self) -> float:
        return self._agent.clock.now() if self._agent is not None else \
            time.monotonic() - self._t0

    def _say(self, text: str) -> None:
        print(f"teleor agent {self.me}: {text}", file=self.log, flush=True)

    def diagnostic(self, code: str, where: str, message: str) -> None:
        self.diagnostics += 1
        self._say(f"warning: {where}: {message} [{code}]")
        self.sink.emit({"event": "diagnostic", "time": round(self.now(), 6), "code": code,
                        "where": where, "message": message})

    def _tee(self, event: dict[str, Any]) -> None:
        if self.watch is not None:
            self.watch(event)
        if event.get("event") == "note":
            self._say(f"note: {event.get('note')}")

    # -- what the transport reports (teleor.net.transport.Events; its threads)
    def connection(self, what: str, detail: str) -> None:
        self.sink.emit({"event": "connection", "time": round(self.now(), 6), "what": what,
                        "detail": detail})
        if what != "connected" or self.transport.connects > 1:
            self._say(f"{self.transport.noun} {what}: {detail}")

    def presence(self, address: str, online: bool, reason: str) -> None:
        self.sink.emit({"event": "presence", "time": round(self.now(), 6),
                        "address": address, "online": online, "reason": reason})

    def robot_presence(self, online: bool, reason: str) -> None:
        self.sink.emit({"event": "presence", "time": round(self.now(), 6),
                        "address": f"robot:{self.robot.name}", "online": online,
                        "reason": reason})
        if not online:
            self._say(f"robot {self.robot.name} is offline"
                      + (f" ({reason})" if reason else "") + "; its percepts have stopped")

    def fault(self, code: str, where: str, message: str) -> None:
        self.diagnostic(code, where, message)

    def send_failed(self, msg: Term, to: Term, why: str) -> None:
        self.diagnostic(SEND_FAILED, term_text(to), f"`{term_text(msg)}` not sent: {why}")
        self.agent.tell([Struct("send_failed", (msg, to))])

    def sent(self, msg: Term, to: Term, mid: str) -> None:
        self.sends += 1
        self.sink.emit({"event": "sent", "time": round(self.now(), 6),
                        "message": term_text(msg), "to": term_text(to), "id": mid})

    def message(self, m: Incoming) -> None:
        msg = m.message
        if not self.seen.first(m.id):
            self.sink.emit({"event": "duplicate", "time": round(self.now(), 6),
                            "id": m.id, "from": m.origin})
            return
        text = term_text(msg)
        if not is_ground(msg):
            self.diagnostic(UNPARSABLE, m.where, f"`{text}` has variables: a message is "
                                                 f"ground")
            return
        if self.msg_type is not None and \
                not self.agent.replay.agent.store.types.member(msg, self.msg_type):
            from teleor.lang.printer import Printer
            invalid = self.invalid_arg
            self.diagnostic(ILL_TYPED, m.where,
                            f"`{text}` is not of type "
                            f"`{Printer('teleor1').type(self.msg_type)}` (handle_message's "
                            f"first argument): refused"
                            + (", handed to handle_invalid_message" if invalid is not None
                               else ""))
            if invalid is not None:   # as TeleoR 1.0 does; with the text, where declared so
                self.agent.invalid_message(text if invalid == "string" else msg,
                                           Atom(m.sender))
            return
        self.received += 1
        ev: dict[str, Any] = {"event": "received", "time": round(self.now(), 6),
                              "message": text, "from": m.origin, "id": m.id}
        if m.sent is not None:
            ev["sent"] = m.sent
            ev["latency_ms"] = round((time.time() - m.sent) * 1e3, 3)
        self.sink.emit(ev)
        self.agent.message(msg, Atom(m.sender))

    def batch(self, b: Batch) -> None:
        def ground(ts: list[Term]) -> list[Term]:
            out = []
            for t in ts:
                if not is_ground(t):
                    self.diagnostic(BAD_PERCEPT, b.where, f"`{term_text(t)}` is not ground")
                    continue
                out.append(t)
            return out
        if b.kind == "percepts":
            self.agent.percepts(ground(b.facts))
        else:
            self.agent.update(ground(b.facts), b.remove)

    def _refused(self, msg: Term, sender: Term) -> None:
        self.diagnostic(REFUSED, term_text(sender),
                        f"`{term_text(msg)}` refused: {term_text(sender)} is not allowed to "
                        f"start or kill tasks (--allow)")

    # -- life
    def start(self, timeout: float = 10.0, wait_for: Sequence[str] = (),
              wait_timeout: float | None = None) -> bool:
        """Connect, then (once every agent of ``wait_for`` is online) start the tasks;
        False if ``wait_timeout`` or a stop request came first."""
        self.transport.start(timeout)
        end = None if wait_timeout is None else time.monotonic() + wait_timeout
        absent = [a for a in wait_for if self.transport.online(a) is not True]
        if absent:
            self._say(f"waiting for {', '.join(absent)}")
        while any(self.transport.online(a) is not True for a in wait_for):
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
        """Robot actions stopped first (every task ended), the robot told, then goodbye."""
        for name in list(self.agent.state()):
            self.agent.kill_task(name)
        self.agent.wait_idle(3.0)
        self.agent.stop()
        self.report_errors()
        try:
            self.robot.finish()
        except (OSError, TransportError) as err:
            self._say(f"robot {self.robot.name}: {err}")
        self.transport.stop()


def status_table(p: AgentProcess) -> Any:
    from rich.table import Table
    st = p.agent.state()
    t = Table(title=f"{p.me}  t = {p.now():6.1f} s  "
                    f"{'connected' if p.transport.connected else 'RECONNECTING'}")
    for col in ("task", "status", "holds", "waits for"):
        t.add_column(col)
    for name, s in st.items():
        holds = s["holds"]
        need = s["need"]
        t.add_row(name, str(s["status"]),
                  ", ".join(map(str, holds)) if isinstance(holds, (list, tuple, set)) else "",
                  ", ".join(map(str, need)) if s["status"] == "waiting"
                  and isinstance(need, (list, tuple, set)) else "")
    for name, why in p.agent.failed.items():
        t.add_row(name, "failed", why, "")
    t.caption = (f"rounds {p.agent.rounds}  sent {p.sends}  received {p.received}  "
                 f"controls {p.robot.sent}  diagnostics {p.diagnostics}")
    return t


def _fail(msg: str) -> int:
    print(f"teleor agent: error: {msg}", file=sys.stderr)
    return 2


def agent_command(args: argparse.Namespace, program: Program,
                  tasks: list[tuple[str, Term]], watcher: Watcher | None = None) -> int:
    """``teleor agent``; ``watcher`` (the browser view of ``--web``) sees it run."""
    spec = spec_of(args)
    try:
        spec.check()
        robot = robot_of(args.robot, spec.kind) if args.robot is not None else None
        waits = [str(Address.parse(a)) for a in args.wait_for]
    except (AddressError, TransportError) as err:
        return _fail(str(err))
    trace = open(args.trace, "w", encoding="utf-8", buffering=1) if args.trace else None
    try:
        try:
            proc = AgentProcess(program, tasks, spec, robot, args.subscribe, args.allow,
                                trace, monitor=args.debug,
                                watch=watcher.emit if watcher is not None else None)
        except (ValueError, TransportError) as err:
            return _fail(str(err))
        signal.signal(signal.SIGTERM, proc.request_stop)
        signal.signal(signal.SIGINT, proc.request_stop)
        try:
            started = proc.start(wait_for=waits, wait_timeout=args.max_time)
        except TransportError as err:
            return _fail(str(err))
        if not started:
            proc.transport.stop()
            return _fail(f"stopped while waiting for {', '.join(waits)}")
        me = proc.me
        print(f"teleor agent {me}: online at {proc.transport.url()}"
              + (f", robot {robot}" if robot else "")
              + f", {len(tasks)} task{'s' if len(tasks) != 1 else ''}", flush=True)
        if watcher is not None:
            try:
                print(f"teleor agent {me}: {watcher.attach(proc)}", flush=True)
            except OSError as err:
                proc.shutdown()
                return _fail(str(err))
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
              f"{proc.sends}, received {proc.received}, controls {proc.robot.sent}, "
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
        if watcher is not None:
            watcher.close()

