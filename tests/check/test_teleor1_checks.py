"""False alarms `teleor check` gave on correct TeleoR 1.0 programs (each one a regression
test), and the real errors in the same constructs that it must still report."""

from __future__ import annotations

from pathlib import Path

from teleor.check import check_program
from teleor.lang import consult, parser


def codes(text: str) -> list[str]:
    result = parser.parse_text(text, "t.qlg")
    assert result.ok, [d.message for d in result.diagnostics]
    return [d.code.code for d in check_program(result.program, "t.qlg", z3=False).diagnostics]


def errors(text: str) -> list[str]:
    result = parser.parse_text(text, "t.qlg")
    assert result.ok, [d.message for d in result.diagnostics]
    return [d.code.code for d in check_program(result.program, "t.qlg", z3=False).errors]


def test_in_generates_its_left_side() -> None:
    prog = "rel small(?int)\nsmall(X) <= X in [1, 2, 3] & X < 3\n"
    assert "unbound-input" not in codes(prog)


def test_in_still_needs_a_ground_list() -> None:
    prog = "rel small(?int)\nsmall(X) <= X in L & L = [1]\n"
    assert "unbound-input" in errors(prog)


def test_the_task_name_start_task_binds_is_bound_afterwards() -> None:
    prog = ("tel_start work(int)\nwork(N) {\n  true ~> ()\n}\n"
            "act go()\ngo() ~> start_task(work(1), T, job) ; kill_task(T)\n")
    assert errors(prog) == []


def test_start_task_still_needs_a_ground_call() -> None:
    prog = ("tel_start work(int)\nwork(N) {\n  true ~> ()\n}\n"
            "act go(!int)\ngo(_) ~> start_task(work(N), T, job) ; kill_task(T) ; note(N)\n"
            "act note(!int)\nnote(_) ~> {}\n")
    assert "unbound-action-var" in errors(prog)


def test_outputs_of_declared_actions_are_bound_afterwards() -> None:
    prog = ("act pick_one(?int)\npick_one(X) ~> ?(X = 3)\n"
            "act show(!int)\nshow(X) ~> write_list([X])\n"
            "act go()\ngo() ~> pick_one(Y) ; show(Y)\n")
    assert errors(prog) == []


def test_a_global_reads_as_a_relation_with_one_fact() -> None:
    prog = "int count := 0\nrel many()\nmany() <= count(C) & C > 3\n"
    assert errors(prog) == []


def test_a_global_read_as_a_relation_is_typed() -> None:
    prog = 'int count := 0\nrel odd()\nodd() <= count(C) & C = "three"\n'
    assert "type-mismatch" in errors(prog)


def test_a_global_relation_has_one_argument() -> None:
    prog = "int count := 0\nrel odd()\nodd() <= count(C, D) & C = D\n"
    assert "arity-mismatch" in errors(prog)


def test_go_and_the_system_hooks_are_not_unused() -> None:
    prog = ("act go()\ngo() ~> {}\n"
            "act handle_template_message(??term, !agent_handle)\n"
            "handle_template_message(_, _) ~> {}\n"
            "act init_message_handler()\ninit_message_handler() ~> {}\n"
            "act helper()\nhelper() ~> {}\n")
    found = codes(prog)
    assert found.count("unused-definition") == 1       # helper/0 only


def test_qmain_is_an_entry_point_this_runtime_never_calls() -> None:
    found = codes("act qmain(!list(string))\nqmain(_) ~> write_list([\"up\", nl_])\n")
    assert found == ["ignored-hook"]


def test_a_directive_of_actions_is_not_run_and_the_checker_says_so() -> None:
    found = codes("dyn told(atom)\n?- remember([told(start)])\n")
    assert found == ["ignored-directive"]
    assert codes("dyn told(atom)\n") == []


def test_an_unsupported_builtin_action_is_a_warning_unless_the_program_defines_it() -> None:
    call = "act go()\ngo() ~> exit_thread(worker)\n"
    assert codes(call) == ["unsupported-builtin"]
    rel = "rel busy()\nbusy() <= is_thread(worker)\nact go()\ngo() ~> ?(busy())\n"
    assert codes(rel) == ["unsupported-builtin"]
    stdin = 'act go()\ngo() ~> get_line(L, stdin) ; write_list([L])\n'
    assert codes(stdin) == ["unsupported-builtin"]
    assert "unsupported-builtin" not in codes(
        'act go(!term)\ngo(S) ~> get_line(L, S) ; write_list([L])\n')
    own = ("act close(atom)\nclose(X) ~> write_list([X, nl_])\n"
           "act go()\ngo() ~> close(door)\n")
    assert "unsupported-builtin" not in codes(own)


def test_a_relation_passed_by_name_is_not_unused() -> None:
    prog = ("rel even(!int)\neven(N) <= N mod 2 = 0\n"
            "rel evens(?list(int))\nevens(L) <= L = filter(even, [1, 2])\n"
            "act go()\ngo() ~> ?(evens(_))\n")
    assert "unused-definition" not in codes(prog)


def test_append_and_concatenation_are_typed_as_list_and_string_operators() -> None:
    ok = ('rel join(?list(int), ?string)\n'
          'join(L, S) <= L = [1] <> [2] & S = "a" ++ "b"\n')
    assert errors(ok) == []
    bad = 'rel join(?int)\njoin(N) <= N = [1] <> [2]\n'
    assert "type-mismatch" in errors(bad)


def test_pattern_segments_take_the_type_of_the_list() -> None:
    prog = ("rel first(!list(int), ?list(int))\n"
            "first(L, F) <= L =? F :: (#F = 1) <> _\n")
    assert errors(prog) == []
    bad = ('rel first(!list(int), ?string)\nfirst(L, F) <= L =? F <> _ & F = "x"\n')
    assert "type-mismatch" in errors(bad)


def test_a_pattern_match_needs_a_ground_subject() -> None:
    prog = "rel split(?list(int))\nsplit(A) <= L =? A <> _ & L = [1]\n"
    assert "unbound-input" in errors(prog)


def test_builtins_of_the_listing_are_known_with_their_types() -> None:
    prog = ('rel part(?string)\npart(S) <= sub_string("teleor", 0, 4, _, S)\n'
            'act go()\ngo() ~> write_list(["x", nl_]) ; forget_remember([], []) ; '
            "kill_agent() ; ?(T = now()) ; write_list([T])\n")
    assert errors(prog) == []
    bad = 'rel part(?int)\npart(S) <= sub_string("teleor", 0, 4, _, S)\n'
    assert "type-mismatch" in errors(bad)


def test_a_default_argument_gives_the_shorter_call(tmp_path: Path) -> None:
    f = tmp_path / "d.qlg"
    f.write_text("rel step(N: ?int, To: !int, By: !int default 2)\n"
                 "step(N, To, By) <= range(N, 0, To, By)\n"
                 "act go()\ngo() ~> ?(step(_, 5))\n")
    result = consult.load_file(str(f))
    assert result.ok
    out = check_program(result.program, str(f), z3=False)
    assert [d.code.code for d in out.diagnostics] == []


def test_a_missing_consulted_file_is_an_error_and_pconsult_a_warning(tmp_path: Path) -> None:
    f = tmp_path / "main.qlg"
    f.write_text("?- [nowhere]\n?- pconsult(lib)\n")
    result = consult.load_file(str(f))
    got = [(d.code.code, d.severity.value, d.span.line) for d in result.diagnostics]
    assert got == [("consult-failed", "error", 0), ("prolog-code", "warning", 1)]
    assert "Qu-Prolog code (lib.ql, not found next to the program)" in \
        result.diagnostics[1].message


def test_a_consulted_file_s_definitions_are_loaded(tmp_path: Path) -> None:
    (tmp_path / "lib.qlg").write_text("rel base(?int)\nbase(1)\n")
    f = tmp_path / "main.qlg"
    f.write_text("?- [lib]\nrel top(?int)\ntop(X) <= base(X)\nact go()\ngo() ~> ?(top(_))\n")
    result = consult.load_file(str(f))
    assert result.ok
    assert check_program(result.program, str(f), z3=False).errors == []
    # without the consulted file, base/1 is undefined
    assert "undefined-relation" in codes(f.read_text())


def test_a_query_at_condition_is_the_other_agent_s_to_define() -> None:
    prog = "rel ask(?atom)\nask(I) <= have(I) query_at shop@lab\n"
    assert errors(prog) == []
