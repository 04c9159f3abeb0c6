"""The types and modes of TeleoR 1.0's built-in relations, functions and actions, written
as QuLog declarations and read by teleor's own parser, so that the name, type and mode
checks treat a built-in exactly like a declared definition.  An argument with a
``default`` may be left out: ``start_task(Call, Name)`` is ``start_task(Call, Name, task)``.

An action listed here but not run by this implementation is named in
``RUNTIME_UNSUPPORTED`` and stops with a clear error when it is done; relations of the 1.0
listing that cannot run here are not listed (so the checker reports a call of one), and the
coverage table (docs/coverage.md) gives the reason for each.
"""

from __future__ import annotations

from functools import lru_cache

from teleor.lang import ast as A

Key = tuple[str, int]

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
act thread_sleep(!num)
act write_list(Items: !list(??term), Stream: !term default stdout)
'''

RUNTIME_UNSUPPORTED: dict[Key, str] = {
    ("fork", 3): "threads: an agent here runs its tasks in one evaluation loop",
    ("fork", 2): "threads: an agent here runs its tasks in one evaluation loop",
    ("fork_light", 2): "threads: an agent here runs its tasks in one evaluation loop",
    ("get_line", 1): "reading standard input would block the agent's evaluation loop",
    ("get_line", 2): "reading standard input would block the agent's evaluation loop",
    ("close", 1): "streams other than stdout/stderr are not provided",
}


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


def defaults_of(key: Key) -> tuple[A.Expr, ...]:
    """The default values that fill a shorter call of built-in ``key`` up to its full arity."""
    full = [d for k, d in builtin_decls().items() if k[0] == key[0] and d.kind == "act"
            and len(d.params or ()) > key[1]]
    if not full:
        return ()
    longest = max(full, key=lambda d: len(d.params or ()))
    rest = (longest.params or ())[key[1]:]
    return tuple(p.default for p in rest if p.default is not None)
