"""The harness itself: its readers, its handling of the updates convention, and that it
fails when the two sides differ (a planted difference is never explained away)."""

from __future__ import annotations

import copy
import json

import pytest

from tests.differential import compare, harness, ours, terms
from tests.differential.case import CASES, load
from tests.differential.oracle import parse_log
from tests.differential.script import CaseArgs, ScriptError, read_args, read_script


@pytest.mark.parametrize("text, want", [
    ("[spot(1), holding()]", "[spot(1), holding()]"),
    ("makeTower([2,5])", "makeTower([2, 5])"),
    ("f(- 1, 2.0, 1e+20)", "f(-1, 2.0, 1.0e+20)"),
    ("robo@localhost", "robo@localhost"),
    ("note(X, _G12)", "note(_, _)"),
    ("f('Foo', \"a b\")", "f('Foo', \"a b\")"),
    ("u_(dist(!(a), 5))", "u_(dist('!'(a), 5))"),
])
def test_terms_are_read_and_printed_one_way(text: str, want: str) -> None:
    assert terms.canon(text) == want


def test_the_script_reader_is_run1s() -> None:
    steps = read_script("# a comment\nspot(a)\n\n% another\n[spot(b)]\n@sleep 2.5\n@raw []\n")
    assert [(s.kind, s.text, s.seconds) for s in steps] == [
        ("percepts", "[spot(a)]", 0.0), ("percepts", "[spot(b)]", 0.0), ("sleep", "", 2.5),
        ("percepts", "[]", 0.0)]
    with pytest.raises(ScriptError):
        read_script("@sleep 1\nspot(a)\n")
    assert read_args("--task 'main()' --convention updates") == CaseArgs(
        task="main()", convention="updates")
    with pytest.raises(ScriptError):
        read_args("--task 'main()' --go 'go()'")


PROGRAM = """\
def thing ::= a | b | c
tel_percept spot(thing), dist(thing, int)
tel_action goto(thing), rest()
tel_start top()
top() {
  spot(T) ~> goto(T)
  true ~> rest()
}
"""


def _beliefs(script: str, **kw: bool) -> list[str]:
    run = ours.run(PROGRAM, read_script(script), CaseArgs(task="top()", convention="updates"),
                   emulate=ours.Emulate(**kw))
    return [r["beliefs"] for r in run.records]


def test_the_updates_convention_is_consumed_as_teleor1_consumes_it() -> None:
    # u_ replaces the first match of its pattern (arguments marked ! kept); f_ forgets the
    # first current match (none: nothing); a fact both remembered and forgotten in one
    # message is neither; fa_ forgets every match
    got = _beliefs("r_(dist(a, 1)), r_(dist(b, 2))\n"
                   "u_(dist(!(b), 5))\n"
                   "u_(dist(c, 7))\n"
                   "r_(spot(a)), f_(spot(a))\n"
                   "r_(spot(a)), f_(spot(a))\n"
                   "r_(spot(b)), r_(spot(c))\n"
                   "fa_(spot(_))\n", percept_order=True)
    assert got == ["[dist(a, 1), dist(b, 2)]", "[dist(a, 1), dist(b, 5)]",
                   "[dist(a, 1), dist(c, 7)]", "[dist(a, 1), dist(c, 7), spot(a)]",
                   "[dist(a, 1), dist(c, 7), spot(a)]",
                   "[dist(a, 1), dist(c, 7), spot(a), spot(b), spot(c)]",
                   "[dist(a, 1), dist(c, 7)]"]


def _stored(name: str) -> tuple[harness.Verdict, list[dict[str, object]]]:
    case = load(CASES / name)
    assert case.oracle is not None
    records = parse_log(case.oracle).records
    return harness.explain(case.program, case.steps, case.args, records), records


@pytest.mark.parametrize("field, value", [
    ("current", {"task1": ["grab(c)"]}),
    ("messages", ["found(a)"]),
    ("beliefs", "[spot(z)]"),
    ("call_stacks", [{"task": "task1", "stack": ["****", "top() - 1 fired"]}]),
])
def test_a_planted_difference_fails(field: str, value: object) -> None:
    """Change one field of one step of a stored log that agrees: the harness must report
    an unexplained difference at that step, never a listed one."""
    name = "guard-order" if field != "messages" else "messages"
    verdict, records = _stored(name)
    assert verdict.kind == "agree"
    planted = copy.deepcopy(records)
    planted[3][field] = value
    case = load(CASES / name)
    v = harness.explain(case.program, case.steps, case.args, planted)
    assert v.kind == "unexplained" and v.diff is not None and v.diff.step == 3, v.text()
    assert "step 3" in compare.side_by_side(v.diff)


def test_a_difference_after_a_listed_one_still_fails() -> None:
    """pending-percept-order is explained by emulating 1.0's percept order, and the
    comparison goes on: a difference planted later is unexplained."""
    verdict, records = _stored("pending-percept-order")
    assert verdict.names() == ["percept-order"]
    planted = copy.deepcopy(records)
    planted[-1]["current"] = {"task1": ["rest()"]}
    case = load(CASES / "pending-percept-order")
    v = harness.explain(case.program, case.steps, case.args, planted)
    assert v.kind == "unexplained" and v.names() == ["percept-order"], v.text()


def test_teleors_side_logs_in_run1s_shape() -> None:
    run = ours.run(PROGRAM, read_script("spot(a)\n@sleep 1\n@raw []\n"), CaseArgs(task="top()"))
    assert [r["percepts"] for r in run.records] == ["[spot(a)]", "@sleep 1", "[]"]
    assert run.records[0]["current"] == {"task1": ["goto(a)"]}
    assert run.records[0]["call_stacks"] == [{"task": "task1", "stack": ["top() - 1 fired"]}]
    assert run.records[2]["current"] == {"task1": ["rest()"]}
    assert [r["time"] for r in run.records] == [0.0, 1.05, 1.12]
    json.dumps(run.records)   # plain data, like run1's
