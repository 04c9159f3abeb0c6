"""Hypothesis strategies for canonical TeleoR ASTs (the shapes the parser produces)."""

from __future__ import annotations

from hypothesis import strategies as st

from teleor.lang import ast as A
from teleor.lang.printer import KEYWORDS

_lower = st.sampled_from(["a", "b", "on", "holding", "arm1", "table_2", "blockX", "go",
                          "true", "false", "p", "q", "move", "tower", "sub_tower", "x9"])
_keyword_functors = st.sampled_from(["min", "max", "wait", "repeat", "for", "to", "in"])
names = _lower.filter(lambda n: n not in KEYWORDS)
functor_names = st.one_of(names, _keyword_functors)
var_names = st.sampled_from(["X", "Y", "Blk", "Blks", "_Arm", "T1", "_"])
plain_var_names = var_names.filter(lambda v: v != "_")
text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=8)

vars_ = st.builds(A.Var, var_names)
atoms = st.one_of(st.builds(A.Atom, names), st.builds(A.Atom, text),
                  st.builds(A.Atom, st.sampled_from(sorted(KEYWORDS))))
ints = st.builds(A.Num, st.integers(-10**30, 10**30))
floats = st.builds(A.Num, st.floats(allow_nan=False, allow_infinity=False, width=64)
                   .filter(lambda f: not f.is_integer() or abs(f) < 1e300))
strings = st.builds(A.Str, text)
handles = st.builds(A.Handle, names, st.sampled_from(["host", "bill.phone", "a.b.c"]),
                    st.one_of(st.none(), names))
globals_ = st.builds(A.GlobalRef, names)

leaf_terms = st.one_of(vars_, atoms, ints, floats, strings, handles, globals_)


def _terms(children: st.SearchStrategy[A.Expr]) -> st.SearchStrategy[A.Expr]:
    small = st.lists(children, min_size=0, max_size=3).map(tuple)
    some = st.lists(children, min_size=1, max_size=3).map(tuple)
    return st.one_of(
        st.builds(A.Call, functor_names, small),
        st.builds(A.ListExpr, small, st.none()),
        st.builds(A.ListExpr, some, st.one_of(vars_, st.builds(A.ListExpr, some, st.none()))),
        st.builds(A.TupleExpr, st.lists(children, min_size=2, max_size=3).map(tuple)),
        st.builds(A.BinOp, st.sampled_from(["+", "-", "*", "/", "mod", "<>", "++"]), children,
                  children),
        st.builds(A.Neg, st.one_of(vars_, st.builds(A.Call, functor_names, small))),
        st.builds(A.BinOp, st.sampled_from(["**", "//", "rem", "<<", ">>", "/\\", "\\/",
                                            "union", "diff", "inter"]), children, children),
        st.builds(A.UnOp, st.sampled_from(["#", "\\"]), children),
        st.builds(A.SetExpr, small),
        st.builds(A.Apply, st.one_of(st.builds(A.Var, plain_var_names),
                                     st.builds(A.Call, functor_names, small)), small),
    )


terms: st.SearchStrategy[A.Expr] = st.recursive(leaf_terms, _terms, max_leaves=8)

cond_call_names = names.filter(lambda n: n not in ("not", "once"))
simple_conds = st.one_of(
    st.builds(A.Call, cond_call_names, st.lists(terms, max_size=3).map(tuple)),
    st.builds(A.Atom, names),
    vars_.filter(lambda v: v.name != "_"),
    st.builds(A.Compare, st.sampled_from(list(A.COMPARISON_OPS)), terms, terms),
)


def _conds(children: st.SearchStrategy[A.Cond]) -> st.SearchStrategy[A.Cond]:
    not_conj = children.filter(lambda c: not isinstance(c, A.Conj))
    var_tuple = st.lists(st.builds(A.Var, plain_var_names), min_size=1, max_size=2).map(tuple)
    return st.one_of(
        st.builds(A.Conj, st.lists(not_conj, min_size=2, max_size=3).map(tuple)),
        # `not exists X C` is NotExists (the parser never builds Not(Exists(...)))
        st.builds(A.Not, children.filter(lambda c: not isinstance(c, A.Exists))),
        st.builds(A.Once, children),
        st.builds(A.NotExists, var_tuple, children),
        st.builds(A.Forall, var_tuple, children, children),
        st.builds(A.Exists, var_tuple, children),
        st.builds(A.PatternMatch, terms, st.sampled_from(["<>", "++"]), st.lists(
            st.builds(A.PatSeg, terms, st.none(), st.one_of(st.none(), children)),
            min_size=2, max_size=3).map(tuple)),
    )


conds: st.SearchStrategy[A.Cond] = st.recursive(simple_conds, _conds, max_leaves=5)

with_comprehension = st.builds(A.Comprehension, terms, conds)
terms_all = st.one_of(terms, with_comprehension, st.builds(A.SetComprehension, terms, conds),
                      st.builds(A.Call, functor_names, st.tuples(with_comprehension)))

# ---- types
type_names = st.builds(A.TypeName, names)


def _types(children: st.SearchStrategy[A.TypeExpr]) -> st.SearchStrategy[A.TypeExpr]:
    return st.one_of(
        st.builds(A.TypeApp, st.just("list"), st.tuples(children)),
        st.builds(A.TypeApp, names, st.lists(children, min_size=1, max_size=2).map(tuple)),
        st.builds(A.TupleType, st.lists(children, min_size=2, max_size=3).map(tuple)),
    )


types: st.SearchStrategy[A.TypeExpr] = st.recursive(type_names, _types, max_leaves=4)
arg_types = st.one_of(
    st.builds(A.ArgType, types, st.just("!"), st.just(False)),
    st.builds(A.ArgType, types, st.sampled_from(A.MODES), st.just(True)),
)
params = st.lists(arg_types, max_size=3).map(tuple)

decls = st.one_of(
    st.builds(A.Decl, st.sampled_from([k for k in A.DECL_KINDS if k != "fun"]), names, params,
              st.none()),
    st.builds(A.Decl, st.just("fun"), names, params, types),
)
typedefs = st.builds(
    A.TypeDef, st.one_of(names, st.just("resource")),
    st.one_of(
        st.tuples(st.integers(-5, 5), st.integers(0, 20)).filter(lambda t: t[0] <= t[1])
        .map(lambda t: A.Range(t[0], t[1])),
        st.builds(A.Alternatives, st.lists(types, min_size=1, max_size=3).map(tuple)),
    ))
global_decls = st.builds(A.GlobalDecl, st.sampled_from(["int", "nat", "num"]), names, terms)

# ---- actions
act_terms = st.one_of(st.builds(A.Call, functor_names, st.lists(terms, max_size=3).map(tuple)),
                      st.builds(A.Atom, names), st.builds(A.Atom, text), vars_, handles)
sends = st.builds(A.Send, act_terms, act_terms, st.booleans())
# in a QuLog action sequence `wait(C)` is the wait-for-a-condition action
qulog_act_terms = act_terms.filter(lambda a: not (isinstance(a, A.Call) and a.name == "wait"
                                                  and len(a.args) == 1))
simple_actions = st.one_of(
    qulog_act_terms, sends,
    st.builds(A.GlobalUpdate, names, st.sampled_from(A.GLOBAL_OPS), terms),
    st.builds(A.WaitCond, conds), st.builds(A.QueryAct, conds))
_plain_vars = st.lists(st.builds(A.Var, plain_var_names), min_size=1, max_size=2).map(tuple)
_seq = st.lists(simple_actions, min_size=1, max_size=2).map(tuple)
actions = st.one_of(
    simple_actions,
    st.builds(A.ForallAct, _plain_vars, conds, _seq),
    st.builds(A.Block, st.lists(simple_actions, max_size=2).map(tuple)),
    st.builds(A.Case, st.sampled_from(["case", "wait_case"]),
              st.lists(st.builds(A.CaseAlt, conds, _seq), min_size=1, max_size=2).map(tuple)),
    st.builds(A.Repeat, simple_actions, st.one_of(st.none(), conds)),
    st.builds(A.AtomicAction, simple_actions),
    st.builds(A.Try, simple_actions, st.lists(
        st.builds(A.CaseAlt, qulog_act_terms.filter(lambda a: not isinstance(a, A.Handle)),
                  _seq), min_size=1, max_size=2).map(tuple)))
act_seqs = st.lists(actions, min_size=1, max_size=3).map(tuple)

times = st.one_of(st.builds(A.Num, st.integers(0, 10)), st.builds(A.Num, st.floats(0, 10)),
                  vars_, st.builds(A.BinOp, st.just("*"), vars_, ints),
                  st.builds(A.BinOp, st.just("+"), vars_, ints))
robot_acts = st.lists(act_terms, min_size=1, max_size=3).map(tuple)


@st.composite
def timed_seqs(draw: st.DrawFn) -> A.TimedSeq:
    n = draw(st.integers(1, 3))
    steps = [A.TimedStep(draw(robot_acts), draw(times)) for _ in range(n)]
    if draw(st.booleans()):
        steps.append(A.TimedStep(draw(robot_acts), None))
    return A.TimedSeq(tuple(steps))


rhss = st.one_of(
    st.builds(A.Actions, st.lists(act_terms, max_size=3).map(tuple)),
    timed_seqs(),
    st.builds(A.WaitRepeat, robot_acts, times,
              st.one_of(st.builds(A.Num, st.integers(1, 5)), vars_)),
)
inhibits = st.one_of(
    st.builds(A.Inhibit, conds, st.one_of(st.none(), times)),
    st.builds(A.Inhibit, st.none(), times),
)
until_inhibits = st.builds(A.Inhibit, conds, st.one_of(st.none(), times))


@st.composite
def tr_rules(draw: st.DrawFn) -> A.TRRule:
    guard = draw(conds)
    rhs = draw(rhss)
    aux = draw(st.one_of(st.just(()), act_seqs))
    if draw(st.booleans()):
        return A.TRRule(guard, rhs, aux, commit_while=draw(st.one_of(st.none(), inhibits)))
    return A.TRRule(guard, rhs, aux, draw(st.one_of(st.none(), inhibits)),
                    draw(st.one_of(st.none(), until_inhibits)))


heads = st.one_of(st.builds(A.Call, names, st.lists(terms, max_size=3).map(tuple)),
                  st.builds(A.Atom, names))
items = st.one_of(
    typedefs, decls, global_decls,
    st.builds(A.RelRule, heads, st.one_of(st.none(), conds), st.one_of(st.none(), conds)),
    st.builds(A.FunRule, heads, st.one_of(st.none(), conds), terms_all),
    st.builds(A.ActRule, heads, st.one_of(st.none(), conds), act_seqs),
    st.builds(A.Procedure, heads, st.lists(tr_rules(), max_size=3).map(tuple)),
    st.builds(A.Directive, act_seqs),
)
programs = st.builds(A.Program, st.lists(items, max_size=5).map(tuple))
