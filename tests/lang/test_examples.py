"""Every example program parses cleanly, in the shape the paper describes."""

from __future__ import annotations

from teleor.lang import ast as A
from tests.conftest import EXAMPLES


def procs(prog: A.Program) -> dict[str, A.Procedure]:
    return {p.head.name: p for p in prog.items if isinstance(p, A.Procedure)}


def decls(prog: A.Program) -> dict[str, A.Decl]:
    return {d.name: d for d in prog.items if isinstance(d, A.Decl)}


def test_all_six_examples_are_there(example_programs: dict[str, A.Program]) -> None:
    assert set(example_programs) == {"towers_two_arm.tr", "towers_two_arm.qlg",
                                     "towers_one_arm.tr", "towers_one_arm.qlg",
                                     "task_wrapper.tr", "bottle.tr",
                                     # the sim2d worlds' TeleoR 1.0 programs (issue 17)
                                     "towers_one_arm_1.qlg", "bottle_collector.qlg"}
    assert len(EXAMPLES) == 8


def test_two_arm_program_has_the_papers_procedures(example_programs: dict[str, A.Program]) -> None:
    prog = example_programs["towers_two_arm.tr"]
    ds = decls(prog)
    assert ds["makeTower"].kind == "tel_start"
    assert ds["moveToLoc"].kind == "tel_atomic"
    assert ds["moveToLoc"].params is not None and len(ds["moveToLoc"].params) == 5
    assert ds["pickup"].kind == "durative" and ds["putdown"].kind == "durative"
    for name in ("can_reach_block", "can_reach_table", "some_where_on", "sub_tower", "tower",
                 "clear"):
        assert ds[name].kind == "rel", name
    ps = procs(prog)
    assert set(ps) == {"makeTower", "moveAcrossToLoc", "makeClear", "moveToLoc"}
    # rule 2 and 3 of moveAcrossToLoc keep a transfer going while the block is held
    mal = ps["moveAcrossToLoc"].rules
    assert mal[1].while_ is not None and mal[1].while_.cond == A.Call(
        "holding", (A.Var("Arm"), A.Var("Blk")))
    assert mal[2].rhs == A.Actions((A.Call("moveToLoc", (
        A.Var("OArm"), A.Var("Blk"), A.Var("BlkTab"), A.Atom("shared"), A.Atom("shared"))),))
    resource = [t for t in prog.items if isinstance(t, A.TypeDef) and t.name == "resource"]
    assert resource == [A.TypeDef("resource", A.Alternatives((A.TypeName("arm"),
                                                               A.TypeName("table"))))]


def test_one_arm_program_reads_the_same_in_both_dialects(
        example_programs: dict[str, A.Program]) -> None:
    assert example_programs["towers_one_arm.tr"] == example_programs["towers_one_arm.qlg"]


def test_task_wrapper_sends_help_and_handles_retry(example_programs: dict[str, A.Program]) -> None:
    prog = example_programs["task_wrapper.tr"]
    tw = procs(prog)["task_wrapper"]
    first = tw.rules[0]
    wait_term = A.Call("wait", (A.Var("T"), A.Call("repeat", (A.Var("N"),))))
    assert first.guard == A.Call("error", (A.Var("Action"), wait_term))
    assert first.aux == (A.Send(A.Call("help", (A.Var("Action"), wait_term)), A.Var("Help")),)
    assert tw.rules[1].rhs == A.Actions((A.Var("ProcCall"),))
    grab = procs(prog)["collect_bottle"].rules[1].rhs
    assert isinstance(grab, A.WaitRepeat) and grab.repeat == A.Num(3)
    handlers = [r for r in prog.items if isinstance(r, A.ActRule)]
    assert handlers[0].head.name == "handle_message"  # type: ignore[union-attr]
    assert decls(prog)["task_wrapper"].kind == "tel_start"


def test_bottle_program_searches_approaches_and_grabs(example_programs: dict[str, A.Program]) -> None:
    ps = procs(example_programs["bottle.tr"])
    search = ps["search"].rules[0].rhs
    assert isinstance(search, A.TimedSeq) and len(search.steps) == 4
    assert all(s.time is not None for s in search.steps)
    approach = ps["approach"].rules
    assert approach[1].while_ is not None and approach[1].while_.min_time == A.Num(0.5)
    assert approach[2].until is not None and approach[2].until.min_time == A.Num(1)
