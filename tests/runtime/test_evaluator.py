"""The TR evaluator, one scripted scenario per rule of docs/semantics.md sections 1-5."""

from __future__ import annotations

from teleor.logic.terms import term_text
from teleor.runtime.beliefs import Update
from tests.runtime.scenario import actions, controls, scenario

DECLS = """
    dir ::= left | centre | right
    percept see: (dir, num), holding: (), near: (), at: (atom), g: (), u: (), w: ()
    durative move: (num), turn: (dir), carry: (), wander: (), spin: (), a: (), b: (), c: ()
    discrete close: (), beep: ()
"""


def test_first_fireable_rule_and_controls_start_stop_modify() -> None:
    sc = scenario(DECLS + """
    seek() {
      holding() ~> ()
      see(_, D) ~> move(D)
      true ~> turn(left)
    }
    """, "seek()")
    assert controls(sc.at(0)) == ["start(turn(left))"]
    assert controls(sc.at(1, "see(left, 3)")) == ["stop(turn(left))", "start(move(3))"]
    r = sc.at(2, "see(left, 2)")
    assert controls(r) == ["modify(move(3), move(2))"]
    assert controls(sc.at(3, "see(left, 2)")) == []          # continued: nothing re-sent
    assert controls(sc.at(4, "holding()")) == ["stop(move(2))"]


def test_procedure_calls_build_the_stack_and_a_change_below_rebuilds_it() -> None:
    sc = scenario(DECLS + """
    top() {
      at(home) ~> ()
      true ~> go(home)
    }
    go(P) {
      see(centre, _) ~> move(1)
      true ~> turn(right)
    }
    """, "top()")
    r = sc.at(0)
    assert [term_text(e.call) for e in r.stack] == ["top()", "go(home)"]
    assert actions(r) == ["turn(right)"]
    r = sc.at(1, "see(centre, 4)")
    assert [e.new for e in r.stack] == [False, True] and actions(r) == ["move(1)"]
    r = sc.at(2, "at(home)")
    assert len(r.stack) == 1 and controls(r) == ["stop(move(1))"]


def test_while_keeps_a_rule_after_its_guard_fails_and_earlier_rules_still_win() -> None:
    # the paper's moveAcrossToLoc: once the block is held its guard fails, `while` holds
    sc = scenario(DECLS + """
    fetch() {
      at(goal) ~> ()
      see(centre, _) while holding() ~> carry()
      true ~> wander()
    }
    """, "fetch()")
    assert actions(sc.at(0, "see(centre, 1)")) == ["carry()"]
    r = sc.at(1, "holding()")                       # guard gone, while condition holds
    assert actions(r) == ["carry()"] and controls(r) == []
    assert actions(sc.at(2)) == ["wander()"]        # neither holds: rules below take over
    sc.at(3, "see(centre, 1)")
    assert actions(sc.at(4, "holding()", "at(goal)")) == []   # an earlier rule wins


def test_commit_while_stops_fluttering_between_two_rules() -> None:
    src = DECLS + """
    approach() {
      see(centre, D) & D < 1 ~> close()
      see(centre, _) RULE2 ~> move(0.5)
      see(Dir, _) ~> turn(Dir)
    }
    """
    flutter = [("see(centre, 5)",), ("see(left, 5)",), ("see(centre, 5)",), ("see(left, 5)",)]
    plain = scenario(src.replace("RULE2", ""), "approach()")
    seen = [actions(plain.at(i, *p)) for i, p in enumerate(flutter)]
    assert seen == [["move(0.5)"], ["turn(left)"], ["move(0.5)"], ["turn(left)"]]
    calm = scenario(src.replace("RULE2", "commit_while see(_, _)"), "approach()")
    seen = [actions(calm.at(i, *p)) for i, p in enumerate(flutter)]
    assert seen == [["move(0.5)"]] * 4
    # commit_while is checked ahead of every rule, earlier ones included
    assert actions(calm.at(5, "see(centre, 0.5)")) == ["move(0.5)"]
    assert actions(calm.at(6)) == []  and calm.evaluator.failed is not None


def test_until_inhibits_earlier_rules_until_its_condition_holds() -> None:
    sc = scenario(DECLS + """
    p() {
      g() ~> a()
      true until u() ~> b()
    }
    """, "p()")
    assert actions(sc.at(0)) == ["b()"]
    assert actions(sc.at(1, "g()")) == ["b()"]       # rule 1's guard holds, but until inhibits
    assert actions(sc.at(2, "g()", "u()")) == ["a()"]


def test_min_time_keeps_a_rule_for_its_time_and_says_when_to_wake() -> None:
    sc = scenario(DECLS + """
    p() {
      g() or_while min_time 2 ~> a()
      true ~> b()
    }
    """, "p()")
    assert actions(sc.at(0, "g()")) == ["a()"]
    r = sc.at(1)
    assert actions(r) == ["a()"] and r.wakeup == 2.0
    assert actions(sc.tick(2.0)) == ["b()"]


def test_timed_sequence_cycles_and_an_untimed_last_step_persists() -> None:
    cyc = scenario(DECLS + """
    walk() {
      true ~> move(1) for 2; turn(left) for 1
    }
    """, "walk()")
    seen = []
    for t in (0, 1, 2, 2.5, 3, 4.9, 5.0):
        seen.append(actions(cyc.tick(t)))
    assert seen == [["move(1)"], ["move(1)"], ["turn(left)"], ["turn(left)"], ["move(1)"],
                    ["move(1)"], ["turn(left)"]]
    once = scenario(DECLS + """
    go() {
      true ~> [move(1):2, spin()]
    }
    """, "go()")
    assert [actions(once.tick(t)) for t in (0, 1.9, 2, 10)] == [
        ["move(1)"], ["move(1)"], ["spin()"], ["spin()"]]
    assert once.tick(10).wakeup is None


def test_wait_repeat_resends_and_then_adds_the_error_belief() -> None:
    sc = scenario(DECLS + """
    dyn error(term, term)
    grab() {
      holding() ~> ()
      true ~> close() wait 2 repeat 2
    }
    """, "grab()")
    assert controls(sc.at(0)) == ["do(close())"]
    assert controls(sc.tick(1)) == []
    assert controls(sc.tick(2)) == ["do(close())"]
    assert controls(sc.tick(4)) == ["do(close())"]
    r = sc.tick(6)
    assert controls(r) == [] and [term_text(f) for f in r.remember] == [
        "error(close(), wait(2, repeat(2)))"]
    assert sc.store.snapshot().facts(("error", 2))
    assert sc.tick(8).remember == []                  # added once


def test_task_wrapper_sends_help_when_the_error_belief_appears() -> None:
    sc = scenario(DECLS + """
    dyn error(term, term)
    task_wrapper(ProcCall, Help) {
      error(Action, wait T repeat N) ~> help(Action, wait T repeat N) to Help
      true ~> ProcCall
    }
    grab() {
      holding() ~> ()
      true ~> close() wait 1 repeat 1
    }
    """, "task_wrapper(grab(), bill@phone.home)")
    sc.at(0)
    sc.tick(1)
    r = sc.tick(2)                                   # the error belief is added now
    assert r.remember
    r = sc.tick(2.1)                                 # the next round sees it
    assert [(term_text(m), term_text(to)) for m, to in r.messages] == [
        ("help(close(), wait(1, repeat(1)))", "bill@phone.home")]
    assert sc.tick(2.2).messages == []               # sent once per firing
    sc.store.forget([sc.pattern("error(close(), _)")])  # what handling retry(...) does
    r = sc.tick(3)
    assert [term_text(e.call) for e in r.stack] == ["task_wrapper(grab(), bill@phone.home)",
                                                    "grab()"]
    assert controls(r) == ["do(close())"]


def test_aux_actions_run_once_per_new_firing() -> None:
    sc = scenario(DECLS + """
    dyn seen_it(num)
    int count := 0
    p() {
      see(_, D) ~> move(D) ++ remember([seen_it(D)]) ; count +:= 1
      true ~> turn(left)
    }
    """, "p()")
    r = sc.at(0, "see(left, 3)")
    assert [term_text(f) for f in r.remember] == ["seen_it(3)"] and r.globals == {"count": 1}
    r = sc.at(1, "see(left, 3)")
    assert r.remember == [] and r.globals == {}
    r = sc.at(2, "see(left, 4)")
    assert r.globals == {"count": 2}


def test_no_fireable_rule_and_call_depth_are_errors_naming_the_call() -> None:
    sc = scenario(DECLS + """
    p() {
      g() ~> a()
    }
    """, "p()")
    r = sc.at(0)
    assert r.error is not None and r.error.code == "no-fireable-rule"
    assert "p()" in r.error.message
    deep = scenario(DECLS + """
    down(N) {
      true ~> down(N + 1)
    }
    """, "down(0)")
    r = deep.at(0)
    assert r.error is not None and r.error.code == "call-depth-reached"
    assert "down(100)" in r.error.message


def test_a_failing_task_stops_its_actions() -> None:
    sc = scenario(DECLS + """
    p() {
      g() ~> a()
    }
    """, "p()")
    sc.at(0, "g()")
    r = sc.at(1)
    assert r.error is not None and controls(r) == ["stop(a())"]


def test_discrete_actions_are_done_once_per_firing_not_per_round() -> None:
    sc = scenario(DECLS + """
    p() {
      g() ~> beep(), move(1)
      true ~> ()
    }
    """, "p()")
    assert controls(sc.at(0, "g()")) == ["start(move(1))", "do(beep())"]
    assert controls(sc.at(1, "g()")) == []
    assert controls(sc.at(2)) == ["stop(move(1))"]
    assert controls(sc.at(3, "g()")) == ["start(move(1))", "do(beep())"]


def test_aux_calls_qulog_action_rules_and_forall() -> None:
    sc = scenario(DECLS + """
    dyn mark(num)
    note(X) :: X > 1 ~> remember([mark(X)])
    note(_) ~> remember([mark(0)])
    p() {
      see(_, D) ~+> note(D) ; forall X {X in [7, 8] ~> remember([mark(X)])}
      true ~> ()
    }
    """, "p()")
    r = sc.at(0, "see(left, 3)")
    assert [term_text(f) for f in r.remember] == ["mark(3)", "mark(7)", "mark(8)"]
    r = sc.at(1, "see(left, 0.5)")
    assert [term_text(f) for f in r.remember][0] == "mark(0)"


def test_globals_are_read_in_guards_and_step7_notices_them_change() -> None:
    sc = scenario(DECLS + """
    int level := 0
    p() {
      $level > 2 ~> a()
      true ~> b() ++ level +:= 1
    }
    """, "p()")
    assert actions(sc.at(0)) == ["b()"]
    change = sc.store.apply(Update(globals={"level": 5}))
    r = sc.evaluator.step(sc.store.snapshot(), 1.0, changed=change.changed)
    assert actions(r) == ["a()"]


def test_or_while_with_a_condition_and_a_min_time() -> None:
    sc = scenario(DECLS + """
    p() {
      g() or_while w() min_time 1 ~> a()
      true ~> b()
    }
    """, "p()")
    assert actions(sc.at(0, "g()")) == ["a()"]
    assert actions(sc.at(0.5)) == ["a()"]        # the min time
    assert actions(sc.at(2, "w()")) == ["a()"]   # the condition
    assert actions(sc.at(3)) == ["b()"]


def test_commit_while_with_only_a_min_time_holds_off_every_rule() -> None:
    sc = scenario(DECLS + """
    p() {
      g() ~> a()
      true commit_while min_time 2 ~> b()
    }
    """, "p()")
    assert actions(sc.at(0)) == ["b()"]
    assert actions(sc.at(1, "g()")) == ["b()"]
    assert actions(sc.at(2.5, "g()")) == ["a()"]


def test_a_variable_action_calls_the_procedure_it_is_bound_to() -> None:
    sc = scenario(DECLS + """
    run(P) {
      true ~> P
    }
    spin_it() {
      true ~> spin()
    }
    """, "run(spin_it())")
    r = sc.at(0)
    assert [term_text(e.call) for e in r.stack] == ["run(spin_it())", "spin_it()"]
    assert actions(r) == ["spin()"]
