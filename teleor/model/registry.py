"""The built-in registry: every built-in relation, function and action of TeleoR 1.0's
listing that teleor knows, with its name, arity, declared types and modes (written as QuLog
declarations and read by teleor's own parser, so that the name, type and mode checks treat
a built-in exactly like a declared definition), and the stage that implements it
(:class:`Runs`).  An argument with a ``default`` may be left out:
``start_task(Call, Name)`` is ``start_task(Call, Name, task)``.

An action listed here but not run by this implementation is named in
:data:`UNSUPPORTED_ACTIONS` and stops with a clear error when it is done; relations of the
1.0 listing that cannot run here are not listed (so the checker reports a call of one),
and the coverage table (docs/coverage.md) gives the reason for each.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, Iterator

from teleor.lang import ast as A
from teleor.model.keys import Key

SIGNATURES = r'''
rel append(??list(term), ??list(term), ??list(term))
rel between(Start: !int, End: !int, N: ?int)
rel call(C: ??term)
rel copy_term(T: ??term, Copy: ??term)
rel delete(X: ??term, Xs: !list(term), R: ?list(term))
rel get_active_resources(?list(term))
rel get_waiting_resources(?list(term))
rel last(!list(term), ?term)
rel length(??list(term), ?int)
rel member(??term, !list(term))
rel msort(!list(term), ?list(term))
rel nth(?int, !list(term), ?term)
rel range(N: ?int, Start: !int, End: !int, Step: !int default 1)
rel re_match(RE: !string, S: !string, Match: ?list((nat, nat)))
rel reverse(!list(term), ?list(term))
rel running(Task: ?atom)
rel sort(!list(term), ?list(term))
rel string2term(S: !string, T: ??term)
rel sub_string(S: !string, Start: ?nat, Length: ?nat, After: ?nat, Sub: ?string)
rel sum(!list(num), ?num)
rel task(?atom, ?term)
rel term2list(??term, ??list(term))
rel term2string(T: ??term, S: ?string)
rel time_(?num)
rel var(??term)
rel waiting(Task: ?atom)
rel write_list_to_string(Items: !list(??term), S: ?string)
rel seen_(?term, ?term)
rel resources_(?term, ?term, ?term)
rel running_(?term)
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
act close(Stream: !term)
act exit()
act flush_output(Stream: !term default stdout)
act forget(Facts: !list(??term))
act forget_remember(Forget: !list(??term), Remember: !list(term))
act fork(Act: !term, Name: ?atom, Sizes: !list(term) default [])
act fork_light(Act: !term, Name: ?atom)
act get_line(Line: ?string, Stream: !term default stdin)
act kill_agent()
act kill_task(!atom)
act log_list(!list(??term))
act put_line(Line: !string, Stream: !term default stdout)
act raise(E: !term)
act random_seed(S: ?nat)
act remember(Facts: !list(term))
act remember_for(Facts: !list(term), Secs: !num)
act start_agent(!term, !atom)
act start_named_task(TR: !term, Name: !atom)
act start_task(TR: !term, Name: ?atom, Root: !atom default task)
act subscribe(Subscription: !string, ID: ?nat)
act thread_sleep(!num)
act unsubscribe(ID: !nat)
act write_list(Items: !list(??term), Stream: !term default stdout)
'''


def _expand(decl: A.Decl) -> list[A.Decl]:
    """The declaration, and one shorter one for each trailing ``default`` argument."""
    out = [decl]
    params = decl.params or ()
    while params and params[-1].default is not None:
        params = params[:-1]
        out.append(A.Decl(decl.kind, decl.name, params, decl.result, span=decl.span))
    return out


@lru_cache(maxsize=1)
def builtin_decls() -> dict[Key, A.Decl]:
    from teleor.lang.parser import parse
    out: dict[Key, A.Decl] = {}
    for it in parse(SIGNATURES, "<built-ins>").items:
        assert isinstance(it, A.Decl) and it.params is not None
        for d in _expand(it):
            out.setdefault((d.name, len(d.params or ())), d)
    return out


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

    @property
    def key(self) -> Key:
        return (self.name, self.arity)


COORDINATION_RELATIONS: frozenset[Key] = frozenset({
    ("time_", 1), ("seen_", 2), ("running_", 1), ("resources_", 3), ("task", 2),
    ("running", 1), ("waiting", 1), ("get_active_resources", 1),
    ("get_waiting_resources", 1)})
"""The multi-task agent's coordination relations: facts the agent writes each cycle."""

LIST_MODES: dict[Key, Modes] = {
    ("type", 2): ((), (0,)), ("member", 2): ((1,), (0,)), ("length", 2): ((0,), (1,)),
    ("reverse", 2): ((0,), (1,)), ("sort", 2): ((0,), (1,)), ("msort", 2): ((0,), (1,)),
    ("sum", 2): ((0,), (1,)), ("last", 2): ((0,), (1,)), ("nth", 3): ((1,), (0, 2)),
    ("append", 3): ((), (0, 1, 2)), ("true", 0): ((), ()), ("false", 0): ((), ()),
}
"""How the engine's own relations bind (these take precedence over the listing's modes)."""

NUMERIC_FUNCTIONS: frozenset[Key] = frozenset({
    ("abs", 1), ("min", 2), ("max", 2), ("sqrt", 1), ("exp", 1), ("log", 1), ("sin", 1),
    ("cos", 1), ("tan", 1), ("atan2", 2), ("round", 1), ("floor", 1), ("ceiling", 1),
    ("truncate", 1), ("float", 1), ("asin", 1), ("acos", 1), ("atan", 1),
})
"""Built-in functions from numbers to numbers."""

EVALUATOR_ACTIONS: frozenset[Key] = frozenset({
    ("remember", 1), ("forget", 1), ("start_task", 3), ("start_task", 2),
    ("start_named_task", 2), ("kill_task", 1)})
"""The built-in actions the evaluator does itself (task requests and belief updates)."""

UNSUPPORTED_ACTIONS: dict[Key, str] = {
    ("fork", 3): "threads: an agent here runs its tasks in one evaluation loop",
    ("fork", 2): "threads: an agent here runs its tasks in one evaluation loop",
    ("fork_light", 2): "threads: an agent here runs its tasks in one evaluation loop",
    ("get_line", 1): "reading standard input would block the agent's evaluation loop",
    ("get_line", 2): "reading standard input would block the agent's evaluation loop",
    ("close", 1): "streams other than stdout/stderr are not provided",
    ("remember_for", 2): "a belief that expires is not provided",
    ("start_agent", 2): "an agent here cannot start another agent process",
}
"""Built-in actions of the TeleoR 1.0 listing that the checker accepts but the runtime
stops at with a clear error (``unsupported``), and why."""

_EXTRA_RELATIONS: tuple[Key, ...] = (
    ("true", 0), ("false", 0), ("type", 2), ("not", 1), ("once", 1), ("call", 2),
    ("call", 3))
"""Built-in relations the listing (:mod:`teleor.check.builtin_sigs`) does not declare:
the engine solves them itself."""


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
    for key, decl in builtin_decls().items():
        kind = kinds[decl.kind]
        runs = (Runs.AGENT if key in COORDINATION_RELATIONS else
                Runs.EVALUATOR if key in EVALUATOR_ACTIONS else
                Runs.ACTIONS if kind is BuiltinKind.ACTION else Runs.ENGINE)
        out[key] = Builtin(key[0], key[1], kind, runs, decl, LIST_MODES.get(key),
                           key in NUMERIC_FUNCTIONS, UNSUPPORTED_ACTIONS.get(key))
    extra = [(k, BuiltinKind.RELATION, Runs.ENGINE) for k in _EXTRA_RELATIONS]
    extra += [(k, BuiltinKind.RELATION, Runs.AGENT) for k in sorted(COORDINATION_RELATIONS)]
    extra += [(k, BuiltinKind.FUNCTION, Runs.ENGINE) for k in sorted(NUMERIC_FUNCTIONS)]
    extra += [(k, BuiltinKind.ACTION, Runs.EVALUATOR) for k in sorted(EVALUATOR_ACTIONS)]
    for key, kind, runs in extra:
        if key not in out:
            out[key] = Builtin(key[0], key[1], kind, runs, None, LIST_MODES.get(key),
                               key in NUMERIC_FUNCTIONS, UNSUPPORTED_ACTIONS.get(key))
        assert out[key].kind is kind and out[key].runs is runs, key
    return out


BUILTINS = Registry(_build_registry)
"""The built-in registry (one for every program: built-ins do not depend on it)."""
