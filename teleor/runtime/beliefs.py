"""The BeliefStore: what the agent currently perceives and believes.

It holds percept facts (replaced whole per batch with the ``all`` convention, or changed by
``add``/``remove`` deltas with ``updates``), belief facts (told by messages, remembered and
forgotten by actions, facts of ``dyn`` relations), global numbers, and the coordination
facts ``time_``, ``seen_``, ``resources_`` and ``running_`` that make multi-tasking
observable.

Every :meth:`BeliefStore.apply` is atomic: it builds a new immutable :class:`Snapshot` and
publishes it with one reference assignment, under a writers' lock.  Readers take
:meth:`BeliefStore.snapshot` and query it for as long as they like; they never see half an
update.  Each update returns a :class:`ChangeSet` naming the predicates whose facts changed
(what step 7 of the evaluation cycle needs) and every fact that was rejected, with the
reason: a non-ground or ill-typed percept is never stored, and never dropped silently.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator, Mapping, Sequence

from teleor.lang import ast as A
from teleor.logic.builtins import TypeTable
from teleor.logic.compile import FactTable, Key
from teleor.logic.terms import Atom, Struct, Term, Var, deref, is_ground, resolve, term_text, \
    undo, unify

Fact = Term
Row = tuple[Term, ...]

def fact_key(fact: Term) -> Key | None:
    fact = deref(fact)
    if type(fact) is Atom:
        return (fact.name, 0)
    if type(fact) is Struct:
        return (fact.name, len(fact.args))
    return None


def fact_row(fact: Term) -> Row:
    fact = deref(fact)
    return tuple(resolve(a) for a in fact.args) if type(fact) is Struct else ()


def row_fact(key: Key, row: Row) -> Term:
    return Struct(key[0], row) if key[1] else Atom(key[0])


@dataclass(frozen=True)
class Rejected:
    fact: str
    reason: str


@dataclass(frozen=True)
class ChangeSet:
    """What one update did: its number, the predicates that changed, what was refused."""

    update: int
    time: float
    changed: frozenset[Key]
    rejected: tuple[Rejected, ...] = ()

    def touches(self, keys: Iterable[Key]) -> bool:
        return any(k in self.changed for k in keys)


class Snapshot(Mapping[Key, FactTable]):
    """An immutable view of the store: a fact source for queries, plus the globals."""

    __slots__ = ("_tables", "tables", "globals", "update", "time")

    def __init__(self, tables: dict[Key, FactTable], globals: dict[str, int | float],
                 update: int, time: float) -> None:
        self._tables = tables
        self.tables: Mapping[Key, FactTable] = tables   # read-only: the tables as a dict
        self.globals = globals
        self.update = update
        self.time = time

    def __getitem__(self, key: Key) -> FactTable:
        return self._tables[key]

    def get(self, key: Key, default: FactTable | None = None) -> FactTable | None:  # type: ignore[override]
        return self._tables.get(key, default)

    def __iter__(self) -> Iterator[Key]:
        return iter(self._tables)

    def __len__(self) -> int:
        return len(self._tables)

    def facts(self, key: Key) -> list[Term]:
        table = self._tables.get(key)
        return [] if table is None else [row_fact(key, r) for r in table.rows]

    def all_facts(self) -> list[Term]:
        return [row_fact(k, r) for k, t in self._tables.items() for r in t.rows]


@dataclass
class Update:
    """One atomic change.  ``percepts`` (if given) replaces every percept fact; ``add`` and
    ``remove`` change them; ``remember``/``forget`` change beliefs (``forget`` patterns may
    contain variables: every matching belief goes); ``coordination`` replaces the facts of
    the coordination predicates it names; ``globals`` sets global numbers."""

    percepts: Sequence[Fact] | None = None
    add: Sequence[Fact] = ()
    remove: Sequence[Fact] = ()
    remember: Sequence[Fact] = ()
    forget: Sequence[Fact] = ()
    coordination: Mapping[Key, Sequence[Row]] = field(default_factory=dict)
    globals: Mapping[str, int | float] = field(default_factory=dict)
    time: float | None = None
    new_percepts: bool = False  # counts as a percept batch (advances time_) even if empty


class BeliefStore:
    """The agent's beliefs: percept facts, remembered facts, coordination facts and the
    globals.  ``beliefs`` and ``percepts`` are its initial facts: the program text's facts
    of its dyn and percept relations (``Database.initial_facts``), so that ``forget``
    removes them and a percept batch replaces the percept ones.  An initial fact the store
    refuses is reported in the next update's ``rejected``, never dropped in silence."""

    def __init__(self, program: A.Program | None = None, beliefs: Sequence[Fact] = (),
                 percepts: Sequence[Fact] = ()) -> None:
        self._lock = threading.Lock()
        self.types = TypeTable.from_program(program) if program is not None else TypeTable({})
        self.percept_decls: dict[Key, A.Decl] = {}
        # per percept, per argument: the Python types of a built-in scalar type, or the
        # declared type with the answers for the scalars asked so far (a scalar's
        # membership of a declared type never changes)
        self._row_tests: dict[Key, tuple[tuple[object, dict[object, bool] | None], ...]] = {}
        self.globals_decl: dict[str, str] = {}
        globals_: dict[str, int | float] = {}
        if program is not None:
            for it in program.items:
                if isinstance(it, A.Decl) and it.kind == "percept" and it.params is not None:
                    self.percept_decls[(it.name, len(it.params))] = it
                elif isinstance(it, A.GlobalDecl) and isinstance(it.init, A.Num):
                    globals_[it.name] = it.init.value
                    self.globals_decl[it.name] = it.type
        self._percepts: dict[Key, list[Row]] = {}
        self._beliefs: dict[Key, list[Row]] = {}
        self._coord: dict[Key, list[Row]] = {}
        self._update = 0
        rejected: list[Rejected] = []
        _add_checked(self._beliefs, beliefs, self._check_belief, rejected, set())
        _add_checked(self._percepts, percepts, self.check_percept, rejected, set(),
                     self._percept_row_ok)
        self._pending = tuple(rejected)
        tables = {key: FactTable(self._percepts.get(key, []) + self._beliefs.get(key, []))
                  for key in set(self._percepts) | set(self._beliefs)}
        self._snap = Snapshot(tables, globals_, 0, 0.0)

    # ---- reading
    def snapshot(self) -> Snapshot:
        return self._snap

    # ---- checking
    def check_percept(self, fact: Term) -> str | None:
        """Why ``fact`` cannot be a percept, or ``None`` if it can."""
        key = fact_key(fact)
        if key is None:
            return "a percept must be an atom or a compound term"
        if not is_ground(fact):
            return "a percept must be ground (it has unbound variables)"
        if self.percept_decls:
            decl = self.percept_decls.get(key)
            if decl is None:
                names = sorted(f"{k[0]}/{k[1]}" for k in self.percept_decls)
                return f"{key[0]}/{key[1]} is not a declared percept (declared: {', '.join(names)})"
            assert decl.params is not None
            for i, (arg, p) in enumerate(zip(fact_row(fact), decl.params), start=1):
                if not self.types.member(arg, p.type):
                    from teleor.lang.printer import Printer
                    return (f"argument {i} `{term_text(arg)}` is not of type "
                            f"`{Printer('teleor1').type(p.type)}`")
        return None

    def _percept_row_ok(self, key: Key, row: Row) -> bool:
        """The fast test of a percept whose arguments are all numbers, atoms or strings:
        True if it is certainly acceptable (else :meth:`check_percept` says why not)."""
        if not self.percept_decls:
            return True
        tests = self._row_tests.get(key)
        if tests is None:
            decl = self.percept_decls.get(key)
            if decl is None:
                return False
            assert decl.params is not None
            tests = self._row_tests[key] = tuple(
                (t, None if type(t) is frozenset else {}) for t in (_SCALAR_TYPES.get(
                    p.type.name if isinstance(p.type, A.TypeName) else "", p.type)
                    for p in decl.params))
        for arg, (test, seen) in zip(row, tests):
            if seen is None:
                if type(arg) not in test:  # type: ignore[operator]
                    return False
                continue
            k = (type(arg), arg)     # (1 and 1.0 apart)
            ok = seen.get(k)
            if ok is None:
                ok = self.types.member(arg, test)  # type: ignore[arg-type]
                if len(seen) < 10_000:
                    seen[k] = ok
            if not ok:
                return False
        return True

    def _check_belief(self, fact: Term) -> str | None:
        if fact_key(fact) is None:
            return "a belief must be an atom or a compound term"
        if not is_ground(fact):
            return "a remembered fact must be ground (it has unbound variables)"
        return None

    # ---- writing
    def apply(self, upd: Update) -> ChangeSet:
        with self._lock:
            rejected: list[Rejected] = []
            changed: set[Key] = set()
            old = self._snap
            percepts = self._percepts
            if upd.percepts is not None:
                fresh: dict[Key, list[Row]] = {}
                _add_checked(fresh, upd.percepts, self.check_percept, rejected, set(),
                             self._percept_row_ok)
                changed.update(k for k in set(fresh) | set(percepts)
                               if fresh.get(k) != percepts.get(k))
                percepts = fresh
            if upd.add or upd.remove:
                percepts = {k: list(v) for k, v in percepts.items()}
                for f in upd.remove:
                    key = fact_key(f)
                    if key is None:
                        rejected.append(Rejected(term_text(f), "not a fact"))
                        continue
                    if _remove_matching(percepts, key, f):
                        changed.add(key)
                _add_checked(percepts, upd.add, self.check_percept, rejected, changed,
                             self._percept_row_ok)
            beliefs = self._beliefs
            if upd.remember or upd.forget:
                beliefs = {k: list(v) for k, v in beliefs.items()}
                for f in upd.forget:
                    key = fact_key(f)
                    if key is not None and _remove_matching(beliefs, key, f):
                        changed.add(key)
                _add_checked(beliefs, upd.remember, self._check_belief, rejected, changed,
                             _any_row)
            coord = self._coord
            update_no = self._update
            is_batch = upd.percepts is not None or bool(upd.add or upd.remove) or upd.new_percepts
            if is_batch or upd.coordination:
                coord = dict(coord)
                if is_batch:
                    update_no += 1
                    coord[("time_", 1)] = [(update_no,)]
                    changed.add(("time_", 1))
                for key, coord_rows in upd.coordination.items():
                    new_rows = [tuple(r) for r in coord_rows]
                    if coord.get(key, []) != new_rows:
                        coord[key] = new_rows
                        changed.add(key)
            globals_ = old.globals
            if upd.globals:
                globals_ = dict(globals_)
                for name, value in upd.globals.items():
                    if type(value) not in (int, float):
                        rejected.append(Rejected(f"${name}", f"{value!r} is not a number"))
                        continue
                    if globals_.get(name) != value:
                        globals_[name] = value
                        changed.add(("$" + name, 0))
            tables = dict(old._tables)
            for key in changed:
                rows = (percepts.get(key, []) + beliefs.get(key, []) + coord.get(key, []))
                if rows:
                    tables[key] = FactTable(rows)
                else:
                    tables.pop(key, None)
            time = upd.time if upd.time is not None else old.time
            self._percepts, self._beliefs, self._coord, self._update = (
                percepts, beliefs, coord, update_no)
            self._snap = Snapshot(tables, globals_, update_no, time)
            pending, self._pending = self._pending, ()
            return ChangeSet(update_no, time, frozenset(changed), pending + tuple(rejected))

    # ---- conveniences
    def perceive(self, facts: Sequence[Fact], time: float | None = None) -> ChangeSet:
        """A percept batch with the ``all`` convention."""
        return self.apply(Update(percepts=facts, time=time, new_percepts=True))

    def perceive_delta(self, add: Sequence[Fact], remove: Sequence[Fact],
                       time: float | None = None) -> ChangeSet:
        """A percept batch with the ``updates`` convention."""
        return self.apply(Update(add=add, remove=remove, time=time, new_percepts=True))

    def remember(self, facts: Sequence[Fact]) -> ChangeSet:
        return self.apply(Update(remember=facts))

    def forget(self, patterns: Sequence[Fact]) -> ChangeSet:
        return self.apply(Update(forget=patterns))


_SCALARS = (int, float, str, Atom)
_SCALAR_TYPES: dict[str, object] = {
    "num": frozenset((int, float)), "int": frozenset((int,)), "atom": frozenset((Atom,)),
    "string": frozenset((str,)), "term": frozenset(_SCALARS)}
"""Built-in types whose scalar members are just the values of some Python types."""


def _any_row(key: Key, row: Row) -> bool:
    return True


def _add_checked(store: dict[Key, list[Row]], facts: Sequence[Fact],
                 check: Callable[[Term], str | None], rejected: list[Rejected],
                 changed: set[Key], row_ok: Callable[[Key, Row], bool] = _any_row) -> None:
    """Add each fact that passes ``check`` (once: no duplicates), noting what changed and
    what was refused and why.  Duplicates are found with a set per predicate, so a batch
    of n facts takes time linear in n (not a scan of the rows for each fact).  A fact
    whose arguments are all scalars takes a fast path: its arguments are its row, and
    ``row_ok`` (True: certainly acceptable) stands in for ``check``."""
    present: dict[Key, set[Row]] = {}
    for f in facts:
        key = None
        if type(f) is Struct:
            row = f.args
            for a in row:
                if type(a) not in _SCALARS:
                    break
            else:
                key = (f.name, len(row))
                if not row_ok(key, row):
                    key = None
        if key is None:
            why = check(f)
            if why is not None:
                rejected.append(Rejected(term_text(f), why))
                continue
            key = fact_key(f)
            assert key is not None
            row = fact_row(f)
        rows = store.setdefault(key, [])
        seen = present.get(key)
        if seen is None:
            seen = present[key] = set(rows)
        if row not in seen:
            seen.add(row)
            rows.append(row)
            changed.add(key)


def _remove_matching(store: dict[Key, list[Row]], key: Key, pattern: Term) -> bool:
    rows = store.get(key)
    if not rows:
        return False
    pargs = fact_row(pattern)
    trail: list[Var] = []
    keep = []
    for row in rows:
        mark = len(trail)
        if all(unify(p, v, trail) for p, v in zip(pargs, row)):
            undo(trail, mark)
            continue
        undo(trail, mark)
        keep.append(row)
    if len(keep) == len(rows):
        return False
    if keep:
        store[key] = keep
    else:
        del store[key]
    return True
