"""Each construct of docs/language.md sections 1-8, read into the AST it means."""

from __future__ import annotations

import pytest

from teleor.lang import ast as A
from teleor.lang.parser import parse


def item(text: str) -> A.Item:
    prog = parse(text)
    assert len(prog.items) == 1, prog.items
    return prog.items[0]


def rule(text: str) -> A.TRRule:
    proc = item("p {\n  " + text + "\n}")
    assert isinstance(proc, A.Procedure) and len(proc.rules) == 1
    return proc.rules[0]


def body(text: str) -> A.Cond:
    r = item("p <= " + text)
    assert isinstance(r, A.RelRule) and r.body is not None
    return r.body


def term(text: str) -> A.Expr:
    r = item("f(" + text + ")")
    assert isinstance(r, A.RelRule) and isinstance(r.head, A.Call)
    return r.head.args[0]


X, Y, T, L = A.Var("X"), A.Var("Y"), A.Var("T"), A.Var("L")


# ---- 1. lexical structure and layout
def test_comments_of_both_kinds_are_kept_but_ignored() -> None:
    prog = parse("% one\np. /* two\nlines */ q\n")
    assert prog.items == (A.RelRule(A.Atom("p"), None, None), A.RelRule(A.Atom("q"), None, None))
    assert [c.text for c in prog.comments] == ["% one", "/* two\nlines */"]


def test_items_start_in_column_zero_and_continue_indented() -> None:
    prog = parse("p(X) <=\n   q(X) &\n   r(X)\ns(a)\n")
    assert len(prog.items) == 2
    assert prog.items[0] == A.RelRule(A.Call("p", (X,)), None,
                                      A.Conj((A.Call("q", (X,)), A.Call("r", (X,)))))


def test_full_stops_are_optional_and_may_separate_items_on_one_line() -> None:
    assert parse("p. q.\nr\n").items == parse("p\nq\nr").items


def test_rules_inside_braces_may_start_in_any_column() -> None:
    proc = item("p {\na ~> b\n      c ~> d\n}")
    assert isinstance(proc, A.Procedure) and len(proc.rules) == 2


def test_markers_are_ignored() -> None:
    proc = item("p {\n  >>>\n  a ~> b\n  <<<\n}")
    assert isinstance(proc, A.Procedure) and len(proc.rules) == 1


def test_variables_atoms_strings_numbers() -> None:
    assert term("_") == A.Var("_")
    assert term("_Arm") == A.Var("_Arm")
    assert term("'Hello world'") == A.Atom("Hello world")
    assert term('"a\\"b\\n"') == A.Str('a"b\n')
    assert term("-2") == A.Num(-2)
    assert term("0.5") == A.Num(0.5)
    assert term("1.5e3") == A.Num(1500.0)
    assert term("123456789012345678901234567890") == A.Num(123456789012345678901234567890)


def test_list_forms() -> None:
    a, b = A.Atom("a"), A.Atom("b")
    assert term("[]") == A.ListExpr(())
    assert term("[a, b]") == A.ListExpr((a, b))
    assert term("[a, ..T]") == A.ListExpr((a,), T)
    assert term("[a | T]") == A.ListExpr((a,), T)
    assert term("[a, ..]") == A.ListExpr((a,), A.Var("_"))
    assert term("[a, b, ..[c]]") == A.ListExpr((a, b), A.ListExpr((A.Atom("c"),)))


# ---- 2. types
def test_ranges_in_three_spellings() -> None:
    r = A.TypeDef("block", A.Range(1, 10))
    assert item("def block ::= 1..10") == r
    assert item("block ::= 1..10") == r
    assert item("def block ::= (1 .. 10)") == r


def test_enumerations_unions_and_constructor_types() -> None:
    assert item("def arm ::= arm1 | arm2") == item("arm ::= arm1|arm2")
    assert item("def loc == table || block") == A.TypeDef(
        "loc", A.Alternatives((A.TypeName("table"), A.TypeName("block"))))
    assert item("loc ::= table1 | block") == A.TypeDef(
        "loc", A.Alternatives((A.TypeName("table1"), A.TypeName("block"))))
    assert item("def msg ::= newTower(list(block)) | kill(atom)") == A.TypeDef(
        "msg", A.Alternatives((A.TypeApp("newTower", (A.TypeApp("list", (A.TypeName("block"),)),)),
                               A.TypeApp("kill", (A.TypeName("atom"),)))))


def test_resource_types_in_both_spellings() -> None:
    assert item("resource arm | tab") == item("def resource == arm || tab") == A.TypeDef(
        "resource", A.Alternatives((A.TypeName("arm"), A.TypeName("tab"))))


def test_paper_list_type_is_list_of() -> None:
    assert item("p: ([block])") == item("tel p(list(block))")


# ---- 3. declarations (the section 3 table and the section 8 dialect map)
@pytest.mark.parametrize("paper, teleor1", [
    ("percept on: (block, loc), holding: (arm, block)",
     "tel_percept on(block, loc), holding(arm, block)"),
    ("durative pickup: (arm, block, tab)", "tel_action pickup(arm, block, tab)"),
    ("makeClear: (arm, block, tab)", "tel makeClear(arm, block, tab)"),
    ("task_start makeTower: (arm, [block], table)", "tel_start makeTower(arm, list(block), table)"),
    ("task_atomic moveToLoc\nmoveToLoc: (arm, block, table, loc, table)",
     "tel_atomic moveToLoc(arm, block, table, loc, table)"),
    ("task_start w\nw: trcall, pedro_handle", "tel_start w(trcall, pedro_handle)"),
    ("rel sub_tower: ([block], table)", "rel sub_tower(list(block), table)"),
])
def test_declarations_read_the_same_in_both_dialects(paper: str, teleor1: str) -> None:
    assert parse(paper).items == parse(teleor1).items


def test_declaration_kinds() -> None:
    assert item("discrete beep: ()") == A.Decl("discrete", "beep", ())
    f = item("fun home_table(arm) -> table")
    assert f == A.Decl("fun", "home_table", (A.ArgType(A.TypeName("arm")),), A.TypeName("table"))
    assert isinstance(item("act go()"), A.Decl)
    assert item("dyn told_fact(atom)") == A.Decl("dyn", "told_fact", (A.ArgType(A.TypeName("atom")),))
    assert item("int collected := 0") == A.GlobalDecl("int", "collected", A.Num(0))


def test_modes_on_argument_types() -> None:
    d = item("rel stack(?list(block), !table, ??term)")
    assert isinstance(d, A.Decl) and d.params is not None
    assert [(p.mode, p.explicit_mode) for p in d.params] == [("?", True), ("!", True), ("??", True)]
    d2 = item("rel r(block)")
    assert isinstance(d2, A.Decl) and d2.params is not None and d2.params[0].mode == "!"


# ---- 4. relations, functions, actions
def test_facts_rules_and_commit() -> None:
    assert item("can_reach_table(_Arm, shared)") == A.RelRule(
        A.Call("can_reach_table", (A.Var("_Arm"), A.Atom("shared"))), None, None)
    r = item("p(X) :: q(X) <= r(X) & s")
    assert r == A.RelRule(A.Call("p", (X,)), A.Call("q", (X,)),
                          A.Conj((A.Call("r", (X,)), A.Atom("s"))))
    assert item("p(X) :: q(X)") == A.RelRule(A.Call("p", (X,)), A.Call("q", (X,)), None)


def test_every_condition_form() -> None:
    assert body("not q(X)") == A.Not(A.Call("q", (X,)))
    assert body("not exists X (q(X))") == A.NotExists((X,), A.Call("q", (X,)))
    assert body("once q(X)") == A.Once(A.Call("q", (X,)))
    assert body("forall X (q(X) => r(X))") == A.Forall((X,), A.Call("q", (X,)), A.Call("r", (X,)))
    assert body("X in L") == A.Compare("in", X, L)
    for op in ("=", "\\=", "==", "\\==", "<", "=<", ">", ">="):
        assert body(f"X {op} Y") == A.Compare(op, X, Y)
    assert body("type(X, block)") == A.Call("type", (X, A.Atom("block")))
    assert body("true") == A.Atom("true") and body("false") == A.Atom("false")
    assert body("D \\= op_dir(Dir)") == A.Compare("\\=", A.Var("D"),
                                                 A.Call("op_dir", (A.Var("Dir"),)))
    assert body("not(q)") == A.Not(A.Atom("q"))


def test_not_binds_tighter_than_and() -> None:
    assert body("not a & b") == A.Conj((A.Not(A.Atom("a")), A.Atom("b")))
    assert body("not (a & b)") == A.Not(A.Conj((A.Atom("a"), A.Atom("b"))))


def test_arithmetic_precedence_and_operators() -> None:
    one, two, three = A.Num(1), A.Num(2), A.Num(3)
    assert body("X = 1 + 2 * 3") == A.Compare("=", X, A.BinOp("+", one, A.BinOp("*", two, three)))
    assert body("X = 1 - 2 - 3") == A.Compare("=", X, A.BinOp("-", A.BinOp("-", one, two), three))
    assert body("X = Y mod 2") == A.Compare("=", X, A.BinOp("mod", Y, two))
    assert body("L = [a] <> T") == A.Compare("=", L, A.BinOp("<>", A.ListExpr((A.Atom("a"),)), T))
    assert body('S = "a" ++ T') == A.Compare("=", A.Var("S"), A.BinOp("++", A.Str("a"), T))
    assert body("X = -Y") == A.Compare("=", X, A.Neg(Y))
    assert body("X = $collected") == A.Compare("=", X, A.GlobalRef("collected"))


def test_list_comprehension() -> None:
    assert body("L = [X :: on(X, table1)]") == A.Compare(
        "=", L, A.Comprehension(X, A.Call("on", (X, A.Atom("table1")))))


def test_functions() -> None:
    assert item("home_table(arm1) -> table1") == A.FunRule(
        A.Call("home_table", (A.Atom("arm1"),)), None, A.Atom("table1"))
    assert item("f(X) :: X > 0 -> X * 2") == A.FunRule(
        A.Call("f", (X,)), A.Compare(">", X, A.Num(0)), A.BinOp("*", X, A.Num(2)))


def test_action_rules() -> None:
    r = item("go() :: ready ~> remember([a]) ; forget([b]) ; n +:= 1 ; hi to ag@bill.phone ; "
             "forall X {q(X) ~> forget([q(X)])} ; start_task(t(X), N, root)")
    assert isinstance(r, A.ActRule) and r.guard == A.Atom("ready")
    kinds = [type(a).__name__ for a in r.actions]
    assert kinds == ["Call", "Call", "GlobalUpdate", "Send", "ForallAct", "Call"]
    assert r.actions[3] == A.Send(A.Atom("hi"), A.Handle("ag", "bill.phone"))
    assert item("go ~> x := $x + 1") == A.ActRule(
        A.Atom("go"), None, (A.GlobalUpdate("x", ":=", A.BinOp("+", A.GlobalRef("x"), A.Num(1))),))


def test_agent_handles() -> None:
    assert term("ag@bill.phone") == A.Handle("ag", "bill.phone")
    assert term("th:ag@host") == A.Handle("ag", "host", "th")


# ---- 5. procedures
def test_procedure_with_head_patterns() -> None:
    p = item("makeTower(Arm, [Blk, ..Blks], T) {\n  tower([Blk, ..Blks], T) ~> ()\n"
             "  true ~> makeTower(Arm, Blks, T)\n}")
    assert isinstance(p, A.Procedure)
    assert p.head.args[1] == A.ListExpr((A.Var("Blk"),), A.Var("Blks"))  # type: ignore[union-attr]
    assert p.rules[0].rhs == A.Actions(())


def test_lhs_forms_of_the_paper() -> None:
    r = rule("g while w min 3 until u min 2 ~> a")
    assert r.while_ == A.Inhibit(A.Atom("w"), A.Num(3))
    assert r.until == A.Inhibit(A.Atom("u"), A.Num(2))
    assert rule("g while w ~> a").while_ == A.Inhibit(A.Atom("w"), None)
    assert rule("g until u ~> a").until == A.Inhibit(A.Atom("u"), None)


def test_lhs_forms_of_teleor1() -> None:
    assert rule("g or_while w min_time 3 ~> a") == rule("g while w min 3 ~> a")
    assert rule("g commit_while c min_time 2 ~> a").commit_while == A.Inhibit(A.Atom("c"), A.Num(2))
    assert rule("g commit_while min_time 2 ~> a").commit_while == A.Inhibit(None, A.Num(2))
    assert rule("g or_while min_time 2 ~> a").while_ == A.Inhibit(None, A.Num(2))


def test_rhs_forms() -> None:
    mv, tn = A.Call("move", (A.Num(4.5),)), A.Call("turn", (A.Atom("left"), A.Num(0.5)))
    assert rule("g ~> ()").rhs == A.Actions(())
    assert rule("g ~> move(4.5), turn(left, 0.5)").rhs == A.Actions((mv, tn))
    assert rule("g ~> (move(4.5), turn(left, 0.5))").rhs == A.Actions((mv, tn))
    assert rule("g ~> ProcCall").rhs == A.Actions((A.Var("ProcCall"),))
    seq = A.TimedSeq((A.TimedStep((mv,), A.Num(2)), A.TimedStep((tn,), A.Num(3))))
    assert rule("g ~> move(4.5) for 2; turn(left, 0.5) for 3").rhs == seq
    assert rule("g ~> [move(4.5):2, turn(left, 0.5):3]").rhs == seq
    untimed = A.TimedSeq((A.TimedStep((mv,), A.Num(2)), A.TimedStep((tn,), None)))
    assert rule("g ~> [move(4.5):2, turn(left, 0.5)]").rhs == untimed
    assert rule("g ~> move(4.5) for 2; turn(left, 0.5)").rhs == untimed
    assert rule("g ~> [(move(4.5), turn(left, 0.5)):2, stop]").rhs == A.TimedSeq(
        (A.TimedStep((mv, tn), A.Num(2)), A.TimedStep((A.Atom("stop"),), None)))
    assert rule("g ~> beep() wait 2 repeat 3").rhs == A.WaitRepeat(
        (A.Call("beep", ()),), A.Num(2), A.Num(3))


def test_auxiliary_actions() -> None:
    r = rule("g ~> move(1) ++ remember([x]) ; m to ag@h")
    assert r.rhs == A.Actions((A.Call("move", (A.Num(1),)),))
    assert r.aux == (A.Call("remember", (A.ListExpr((A.Atom("x"),)),)),
                     A.Send(A.Atom("m"), A.Handle("ag", "h")))
    assert rule("g ~+> remember([x])") == rule("g ~> () ++ remember([x])")
    # a message send among the actions is an auxiliary action (the paper's task_wrapper)
    assert rule("g ~> help(A) to H") == rule("g ~+> help(A) to H")


def test_directives() -> None:
    d = item("?- start_task(makeTower(arm1, [1], table1), T, root)")
    assert isinstance(d, A.Directive) and len(d.actions) == 1


def test_crlf_tabs_and_a_byte_order_mark_read_like_plain_text() -> None:
    plain = "p {\n  a ~> b\n}\nq(X) <= r(X)\n"
    assert parse(plain.replace("\n", "\r\n")).items == parse(plain).items
    assert parse("\ufeff" + plain.replace("  ", "\t")).items == parse(plain).items


def test_spans_point_at_the_source() -> None:
    prog = parse("% c\np(X) {\n  q(X) ~> r(X)\n}\n")
    proc = prog.items[0]
    assert isinstance(proc, A.Procedure)
    r = proc.rules[0]
    assert (r.span.line, r.span.column) == (2, 2)
    assert (r.guard.span.line, r.guard.span.column, r.guard.span.end_column) == (2, 2, 6)
    assert (proc.span.line, proc.span.end_line) == (1, 3)
