"""The built-in registry: every built-in relation, function and action of TeleoR 1.0's
listing (its ``builtin_decls.qlg``, and the goal forms of its loader: ``ground/1``,
``nonvar/1``), with its name, arity, declared types and modes (written as QuLog
declarations and read by teleor's own parser, so that the name, type and mode checks treat
a built-in exactly like a declared definition), and the stage that implements it
(:class:`Runs`).  An argument with a ``default`` may be left out:
``start_task(Call, Name)`` is ``start_task(Call, Name, task)``.

Every built-in of the 1.0 listing is here, so that a program 1.0 accepts never meets an
"undefined" error.  One this implementation does not provide is named in
:data:`UNSUPPORTED` with the reason: the checker accepts a call of it with an
``unsupported-builtin`` warning, and running it stops with an ``unsupported`` error that
gives the reason.  The coverage table (docs/coverage.md) gives each one's status.

The hooks a program defines and the agent calls (``handle_message``,
``overlapping_resources``, ...) are not built-ins; 1.0 declares them itself
(:data:`HOOK_SIGNATURES`), and a program that defines one without declaring it gets that
declaration (:func:`hook_decls`).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, Iterator

from teleor.lang import ast as A
from teleor.model.keys import Key

SIGNATURES = r'''
rel append(!list(T), !list(T), ?list(T))
rel between(Start: !int, End: !int, N: ?int)
rel call(C: ??term)
rel copy_term(T: ??term, Copy: ??term)
rel delete(X: ??term, Xs: !list(term), R: ?list(term))
rel get_active_resources(?list(term))
rel get_waiting_resources(?list(term))
rel last(!list(term), ?term)
rel length(!list(??term), ?nat)
rel member(?T, !list(T))
rel msort(!list(term), ?list(term))
rel nth(?int, !list(term), ?term)
rel range(N: ?int, Start: !int, End: !int, Step: !int default 1)
rel re_match(RE: !string, S: !string, Match: ?list((nat, nat)))
rel reverse(!list(T), ?list(T))
rel running(Task: ?atom)
rel sort(!list(term), ?list(term))
rel string2term(S: !string, T: ??term)
rel sub_string(S: !string, Start: ?nat, Length: ?int, After: ?nat, Sub: ?string)
rel sum(!list(num), ?num)
rel task(?atom, ?tel_term)
rel term2list(!term, ?list(term))
rel term2string(T: ??term, S: ?string)
rel time_(?num)
rel var(??term)
rel waiting(Task: ?atom)
rel write_list_to_string(Items: !list(??term), S: ?string)
rel seen_(?term, ?term)
rel resources_(?term, ?term, ?term)
rel running_(?term)
rel resources(Task: ?atom, Resources: ?list(resource))
rel this_process_name(Name: ?atom)
rel isa(?term, !typeE(T))
rel template(??term)
rel ground(??term)
rel nonvar(??term)
rel allowed_dyn_call(??term)
rel allowed_rel_call(??term)
rel allowed_act_call(??term)
rel type_info(!typeE(T), ?term)
rel sort(!list(!T), ?list(T), !rel(!T, !T))
rel transform_subterms(rel(??term, ??term), ??term, ??term)
rel collect_simple_terms(rel(??term, ??term, ??term), ??term, ??term, ??term)
rel writeDebug(!list(??term))
rel this_agent_name(?atom)
rel this_task_name(?atom)
rel this_thread_name(Name: ?atom)
rel same_agent_handle(!agent_handle, ?agent_handle)
rel same_thread_handle(!handle, ?handle)
rel is_thread(Th: !atom)
rel peek_messages(Msg: ??term, Addr: ?thread_handle, Timeout: !int default -1)
rel remote_query_call(!handle)
rel hash_table_lookup(Table: !atom, Key: !atomic, Value: ?term)
rel hash_table_search(Table: ?atom, Key: ?atomic, Value: ?term)
rel received_message(?term, ?agent_handle, ?num)
fun abs(num) -> num
fun acos(num) -> num
fun asin(num) -> num
fun atan(num) -> num
fun atan2(Y: num, X: num) -> num
fun ceiling(num) -> int
fun cos(num) -> num
fun e() -> num
fun exec_time() -> num
fun exp(num) -> num
fun filter(Test: term, List: list(term)) -> list(term)
fun filter_map(Test: term, F: term, List: list(term)) -> list(term)
fun float(num) -> num
fun floor(num) -> int
fun log(num) -> num
fun map(F: term, List: list(term)) -> list(term)
fun max(num, num) -> num
fun min(num, num) -> num
fun mod(M: int, N: int) -> int
fun now() -> num
fun pi() -> num
fun prod(list(num)) -> num
fun random_int(M: int, N: int) -> int
fun random_num() -> num
fun round(num) -> int
fun sin(num) -> num
fun sqrt(num) -> num
fun start_time() -> num
fun str(term) -> string
fun sum(list(num)) -> num
fun tan(num) -> num
fun tolist(term) -> list(term)
fun toset(term) -> set(term)
fun truncate(num) -> int
act close(Stream: !stream_type)
act exit()
act flush_output(Stream: !stream_type default stdout)
act forget(Facts: !list(??term))
act forget_remember(Forget: !list(??term), Remember: !list(term))
act fork(Act: !act_term, Name: ?atom, Sizes: !list(term) default [])
act fork_light(Act: !act_term, Name: ?atom)
act get_line(Line: ?string, Stream: !stream_type default stdin)
act kill_agent()
act kill_task(!atom)
act log_list(!list(??term))
act put_line(Line: !string, Stream: !stream_type default stdout)
act raise(E: !term)
act random_seed(S: ?nat)
act remember(Facts: !list(term))
act remember_for(Facts: !list(!dyn_term), Secs: !num)
act start_agent(!term, !atom)
act start_named_task(TR: !tel_term, Name: !atom)
act start_task(TR: !tel_term, Name: ?atom, Root: !atom default task)
act subscribe(Subscription: !string, ID: ?nat)
act thread_sleep(!num)
act unsubscribe(ID: !nat)
act write_list(Items: !list(??term), Stream: !stream_type default stdout)
act open(FileName: !atom, RW: !atom, Stream: ?stream_type)
act read_term(??term, Stream: !stream_type default stdin)
act read_op_term(??term, Stream: !stream_type default stdin)
act peek(?atom, Stream: !stream_type default stdin)
act write_op_term(Term: ??term, Stream: !stream_type default stdout)
act set_default_message_thread(!atom)
act respond_remote_query(!string, !thread_handle)
act do(A: ??act_term)
act start_embedded_agent(!num)
act exit_thread(!atom)
act connect_to_pedro(Host: !atom default localhost, Port: !int default 4550)
act register_with_pedro(!atom)
act deregister_from_pedro()
act disconnect_from_pedro()
act send_robotic_message(!term)
act hash_table_insert(Table: !atom, Key: !atomic, Value: !term)
act hash_table_remove(Table: !atom, Key: !atomic)
act actions(!term)
act refresh_bs()
'''
"""The built-ins, one declaration each.  Where TeleoR 1.0 declares several alternatives
(an intersection type), the one here is what the type check reads and
:data:`ALTERNATIVES` holds the others, for the mode check.  Types teleor does not define
are the ones the type lattice reads as "any term" (``typeE(T)``, the stream, handle and
call-term types); an argument of a call-term type (``tel_term``, ``dyn_term``,
``act_term``) is checked as a call by :mod:`teleor.check.types`.  Not in TeleoR 1.0 but
teleor's own: the relations ``last/2``, ``length/2``, ``msort/2``, ``nth/3``, ``sort/2``,
``sum/2`` and the functions ``exp``, ``float``, ``truncate``."""

ALTERNATIVES = r'''
rel append(?list(T), ?list(T), !list(T))
rel append(!list(??T), !list(??T), ?list(??T))
rel append(?list(??T), ?list(??T), !list(??T))
rel append(?list(??T), ??list(T), ??list(T))
rel member(??T, ??list(T))
rel reverse(?list(T), !list(T))
rel reverse(!list(??T), ?list(??T))
rel reverse(?list(??T), !list(??T))
rel term2list(?term, !list(term))
rel term2list(??term, ??list(term))
rel length(??list(term), !nat)
rel sort(!list(??T), ?list(??T), !rel(??T, ??T))
'''
"""The further mode alternatives of built-ins that 1.0 declares with several (a call must
fit one; the mode check tries each, :data:`SIGNATURES`' first)."""

HOOK_SIGNATURES = r'''
act handle_message(!message, !agent_handle)
act handle_invalid_message(!string, !agent_handle)
act handle_template_message(??message, !agent_handle)
act resources_hook()
act init_message_handler()
act init_percept_handler()
act post_process_percepts(!list(tel_percept_term), !list(tel_percept_term))
act poll_sensors(?list(tel_percept_term))
act control_device(!list(!tel_action_term), !list(tel_action_term))
act handle_robotic_actions()
act qmain(!list(string))
rel overlapping_resources(!list(resource), !list(resource))
'''
"""TeleoR 1.0's own declarations of the hooks a program may define (its listing's
"system declared, user defined" actions and relation): a program that defines one without
declaring it is checked against these (``overlapping_resources``' arguments are ground
lists, so ``R in Res1`` binds R)."""

BUILTIN_TYPE_DEFS = r'''
def write_type_nl__ ::= nl_
def write_type_other__ ::= sp_(int) | q_(string) | uq_(atom) | wr_(term)
def stream_enum_type_ ::= stdin | stdout | stderr
def stream_num_type_ ::= stream_(nat)
def builtin_exception ::= read_term_syntax_error() | input_term_type_error(atom, string)
    | read_op_term_syntax_error(string) | input_term_error(atom, string)
    | string2term_syntax_error(string) | stream_not_writeable(string)
    | stream_not_readable(string) | stream_not_open(string) | prolog_call_type_error(string)
    | action_failure(string) | no_matching_action_rule(string)
    | no_matching_function_rule(string) | no_matching_tr_rule(term)
    | arithmetic_function_domain_error(term) | remote_query_ontology_mismatch(string)
    | remote_query_exception(term) | pedro_not_connected(atom)
    | pedro_name_already_registered(atom) | fork_thread_name_exists(atom)
    | qp_exception(string) | qulog2qp_type_exception(string) | no_agent_to_kill()
    | no_matching_task_to_kill(atom) | not_start_task_TR_procedure(string)
    | task_name_in_use(atom)
def default_user_exception_ ::= default_exception_()
def thread_sizes_t ::= choice_size(nat) | env_size(nat) | heap_size(nat)
    | binding_trail_size(nat) | other_trail_size(nat) | scratchpad_size(nat)
    | name_table_size(nat) | ip_table_size(nat)
def type_kind_ ::= enumT_(list(atomic)) | constrT_(list(term)) | unionT_(list(term))
    | tupleT_(list(term)) | rangeT_(int, int)
def remote_query_t_ ::= remote_query(string)
def remote_answer_t_ ::= ans(term)
def hand_shake_ ::= initialise_ | finalise_
def resource_info_ ::= res_(atom, list(term))
def wait_repeat_ ::= wait(num, repeat_) 
def repeat_ ::= repeat(nat)
'''
"""The constructor types of TeleoR 1.0's listing that a program uses without defining
them: a term built with one of these constructors is a term of a declared type.  (The last
two are the paper's: the runtime's ``error(Action, wait(T, repeat(N)))`` belief.)"""


def _expand(decl: A.Decl) -> list[A.Decl]:
    """The declaration, and one shorter one for each trailing ``default`` argument."""
    out = [decl]
    params = decl.params or ()
    while params and params[-1].default is not None:
        params = params[:-1]
        out.append(A.Decl(decl.kind, decl.name, params, decl.result, span=decl.span))
    return out


def _read(text: str, where: str) -> Iterator[A.Decl]:
    from teleor.lang.parser import parse
    for it in parse(text, where).items:
        assert isinstance(it, A.Decl) and it.params is not None, it
        yield from _expand(it)


@lru_cache(maxsize=1)
def builtin_decls() -> dict[Key, A.Decl]:
    out: dict[Key, A.Decl] = {}
    for d in _read(SIGNATURES, "<built-ins>"):
        out.setdefault((d.name, len(d.params or ())), d)
    return out


@lru_cache(maxsize=1)
def builtin_alternatives() -> dict[Key, tuple[A.Decl, ...]]:
    """Every mode alternative of each built-in that has several, its main one first."""
    main = builtin_decls()
    out: dict[Key, list[A.Decl]] = {}
    for d in _read(ALTERNATIVES, "<built-in alternatives>"):
        key = (d.name, len(d.params or ()))
        assert key in main, key
        out.setdefault(key, [main[key]]).append(d)
    return {k: tuple(v) for k, v in out.items()}


@lru_cache(maxsize=1)
def hook_decls() -> dict[Key, A.Decl]:
    """TeleoR 1.0's declarations of the program-defined hooks, by key."""
    return {(d.name, len(d.params or ())): d for d in _read(HOOK_SIGNATURES, "<hooks>")}


def keys_of(kind: str) -> frozenset[Key]:
    return frozenset(k for k, d in builtin_decls().items() if d.kind == kind)


class BuiltinKind(enum.Enum):
    RELATION = "rel"
    FUNCTION = "fun"
    ACTION = "act"


class Runs(enum.Enum):
    """The stage that implements a built-in."""
    ENGINE = "the inference engine (teleor.logic: builtins, qulog, Database)"
    AGENT = "the agent, as facts it writes into the BeliefStore every cycle"
    EVALUATOR = "the evaluator's own task and belief actions"
    ACTIONS = "teleor.runtime.actions.BUILTIN_ACTIONS"
    BELIEFS = ("beliefs the agent remembers itself: received_message/3, 1.0's default "
               "message handler's (teleor.runtime.agent.deliver)")


Modes = tuple[tuple[int, ...], tuple[int, ...]]
"""(argument positions that must be ground, positions bound afterwards)."""


@dataclass(frozen=True)
class Builtin:
    name: str
    arity: int
    kind: BuiltinKind
    runs: Runs
    decl: A.Decl | None = None       # declared types and modes (built-in listing)
    modes: Modes | None = None       # how the relation binds, where no declaration says it
    numeric: bool = False            # a function from numbers to numbers
    unsupported: str | None = None   # why the runtime stops with an error when it is done
    alternatives: tuple[A.Decl, ...] = ()   # every mode alternative, if it has several

    @property
    def key(self) -> Key:
        return (self.name, self.arity)


COORDINATION_RELATIONS: frozenset[Key] = frozenset({
    ("time_", 1), ("seen_", 2), ("running_", 1), ("resources_", 3), ("task", 2),
    ("running", 1), ("waiting", 1), ("get_active_resources", 1),
    ("get_waiting_resources", 1), ("resources", 2), ("this_process_name", 1)})
"""The multi-task agent's coordination relations: facts the agent writes each cycle (and
``this_process_name/1``, the agent's name, which the driver writes when it is named:
:meth:`teleor.runtime.driver.Driver.name_process`)."""

AGENT_BELIEFS: frozenset[Key] = frozenset({("received_message", 3)})
"""Relations whose facts the agent remembers itself (ordinary beliefs, not coordination)."""

LIST_MODES: dict[Key, Modes] = {
    ("type", 2): ((), (0,)), ("true", 0): ((), ()), ("false", 0): ((), ()),
}
"""How the engine's own relations bind where no declaration says it (these take
precedence over the listing's modes)."""

NUMERIC_FUNCTIONS: frozenset[Key] = frozenset({
    ("abs", 1), ("min", 2), ("max", 2), ("sqrt", 1), ("exp", 1), ("log", 1), ("sin", 1),
    ("cos", 1), ("tan", 1), ("atan2", 2), ("round", 1), ("floor", 1), ("ceiling", 1),
    ("truncate", 1), ("float", 1), ("asin", 1), ("acos", 1), ("atan", 1),
})
"""Built-in functions from numbers to numbers."""

EVALUATOR_ACTIONS: frozenset[Key] = frozenset({
    ("remember", 1), ("forget", 1), ("remember_for", 2), ("start_task", 3),
    ("start_task", 2), ("start_named_task", 2), ("kill_task", 1), ("do", 1),
    ("start_embedded_agent", 1)})
"""The built-in actions the evaluator does itself (task requests, belief updates, ``do``,
and ``start_embedded_agent``, which asks the entry action's runner for an agent whose
percepts and controls are the program's own hooks: teleor/runtime/embedded.py)."""

_THREADS = "threads are not provided: an agent here runs its tasks in one evaluation loop"
_PEDRO = ("not provided to programs: `teleor agent --broker URL --name NAME` connects the "
          "process and registers its name when it starts, and disconnects it when it stops")
_ROBOT = ("the robot interface is teleor's (the simulator, a percept script, or a robot "
          "process: `teleor agent --robot`), not messages a program sends")

_STDIN = ("reading standard input would block the agent's evaluation loop: read from a "
          "file opened with open/3")

UNSUPPORTED_ACTIONS: dict[Key, str] = {
    ("fork", 3): _THREADS + "; start a task instead",
    ("fork", 2): _THREADS + "; start a task instead",
    ("fork_light", 2): _THREADS + "; start a task instead",
    ("exit_thread", 1): _THREADS,
    ("get_line", 1): _STDIN,
    ("read_term", 1): _STDIN,
    ("read_op_term", 1): _STDIN,
    ("peek", 1): _STDIN,
    ("start_agent", 2): "an agent here cannot start another agent process",
    ("connect_to_pedro", 2): _PEDRO,
    ("connect_to_pedro", 1): _PEDRO,
    ("connect_to_pedro", 0): _PEDRO,
    ("register_with_pedro", 1): _PEDRO,
    ("deregister_from_pedro", 0): _PEDRO,
    ("disconnect_from_pedro", 0): _PEDRO,
    ("send_robotic_message", 1): _ROBOT,
    ("actions", 1): _ROBOT,
    ("refresh_bs", 0): "the BeliefStore is replaced by percept updates, not by a command",
}
"""Built-in actions of the TeleoR 1.0 listing that the checker accepts (an
``unsupported-builtin`` warning) but the runtime stops at with a clear error
(``unsupported``), and why.  (``get_line/2`` and the other stream actions read and write
files opened with ``open/3``; given ``stdin`` they stop in the same way.)"""

_MAILBOX = ("a relation cannot see the agent's mailbox: look for a message in an action "
            "with `receive { ... timeout 0 ~> ... }`")

UNSUPPORTED_RELATIONS: dict[Key, str] = {
    ("is_thread", 1): _THREADS,
    ("peek_messages", 3): _MAILBOX,
    ("peek_messages", 2): _MAILBOX,
    ("remote_query_call", 1): "remote queries within remote queries are not provided",
}
"""Built-in relations of the listing that are accepted but not provided, in the same way."""

UNSUPPORTED: dict[Key, str] = {**UNSUPPORTED_ACTIONS, **UNSUPPORTED_RELATIONS}
"""Every built-in accepted with an ``unsupported-builtin`` warning, and why."""

_EXTRA_RELATIONS: tuple[Key, ...] = (
    ("true", 0), ("false", 0), ("type", 2), ("not", 1), ("once", 1), ("call", 2),
    ("call", 3))
"""Built-in relations the listing (:data:`SIGNATURES`) does not declare: the engine
solves them itself."""


class Registry:
    """Every built-in relation, function and action, by key (built from the listing on
    first use: the listing is read by teleor's own parser)."""

    def __init__(self, build: Callable[[], dict[Key, Builtin]]) -> None:
        self._build = build
        self._entries: dict[Key, Builtin] | None = None

    @property
    def entries(self) -> dict[Key, Builtin]:
        if self._entries is None:
            self._entries = self._build()
        return self._entries

    def __contains__(self, key: object) -> bool:
        return key in self.entries

    def __iter__(self) -> Iterator[Builtin]:
        return iter(self.entries.values())

    def get(self, key: Key) -> Builtin | None:
        return self.entries.get(key)

    def keys(self, kind: BuiltinKind, runs: Runs | None = None) -> frozenset[Key]:
        return frozenset(k for k, b in self.entries.items()
                         if b.kind is kind and (runs is None or b.runs is runs))

    def is_relation(self, key: Key) -> bool:
        b = self.entries.get(key)
        return b is not None and b.kind is BuiltinKind.RELATION

    def is_function(self, key: Key) -> bool:
        b = self.entries.get(key)
        return b is not None and b.kind is BuiltinKind.FUNCTION

    def is_action(self, key: Key) -> bool:
        b = self.entries.get(key)
        return b is not None and b.kind is BuiltinKind.ACTION

    def engine_relation(self, key: Key) -> bool:
        """Does the inference engine solve ``key`` itself?  (``Database.knows`` asks this;
        the coordination relations are facts, known when the agent has written them.)"""
        b = self.entries.get(key)
        return b is not None and b.kind is BuiltinKind.RELATION and b.runs is Runs.ENGINE

    def modes(self, key: Key) -> Modes | None:
        b = self.entries.get(key)
        return b.modes if b is not None else None

    def decl(self, key: Key) -> A.Decl | None:
        b = self.entries.get(key)
        return b.decl if b is not None else None

    def alternatives(self, key: Key) -> tuple[A.Decl, ...]:
        """Every declaration of ``key``'s modes: its alternatives, or its one declaration."""
        b = self.entries.get(key)
        if b is None:
            return ()
        return b.alternatives or ((b.decl,) if b.decl is not None else ())

    def unsupported(self, key: Key) -> str | None:
        b = self.entries.get(key)
        return b.unsupported if b is not None else None

    @property
    def relations(self) -> frozenset[Key]:
        return self.keys(BuiltinKind.RELATION)

    @property
    def functions(self) -> frozenset[Key]:
        return self.keys(BuiltinKind.FUNCTION)

    @property
    def actions(self) -> frozenset[Key]:
        return self.keys(BuiltinKind.ACTION)


def _build_registry() -> dict[Key, Builtin]:
    out: dict[Key, Builtin] = {}
    kinds = {"rel": BuiltinKind.RELATION, "fun": BuiltinKind.FUNCTION,
             "act": BuiltinKind.ACTION}
    alts = builtin_alternatives()
    for key, decl in builtin_decls().items():
        kind = kinds[decl.kind]
        runs = (Runs.AGENT if key in COORDINATION_RELATIONS else
                Runs.BELIEFS if key in AGENT_BELIEFS else
                Runs.EVALUATOR if key in EVALUATOR_ACTIONS else
                Runs.ACTIONS if kind is BuiltinKind.ACTION else Runs.ENGINE)
        out[key] = Builtin(key[0], key[1], kind, runs, decl, LIST_MODES.get(key),
                           key in NUMERIC_FUNCTIONS, UNSUPPORTED.get(key), alts.get(key, ()))
    extra = [(k, BuiltinKind.RELATION, Runs.ENGINE) for k in _EXTRA_RELATIONS]
    extra += [(k, BuiltinKind.RELATION, Runs.AGENT) for k in sorted(COORDINATION_RELATIONS)]
    extra += [(k, BuiltinKind.FUNCTION, Runs.ENGINE) for k in sorted(NUMERIC_FUNCTIONS)]
    extra += [(k, BuiltinKind.ACTION, Runs.EVALUATOR) for k in sorted(EVALUATOR_ACTIONS)]
    for key, kind, runs in extra:
        if key not in out:
            out[key] = Builtin(key[0], key[1], kind, runs, None, LIST_MODES.get(key),
                               key in NUMERIC_FUNCTIONS, UNSUPPORTED.get(key))
        assert out[key].kind is kind and out[key].runs is runs, key
    assert set(UNSUPPORTED) <= set(out), sorted(set(UNSUPPORTED) - set(out))
    assert all(out[k].kind is BuiltinKind.ACTION for k in UNSUPPORTED_ACTIONS)
    return out


BUILTINS = Registry(_build_registry)
"""The built-in registry (one for every program: built-ins do not depend on it)."""
