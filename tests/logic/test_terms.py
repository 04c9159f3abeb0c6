"""Terms and unification."""

from __future__ import annotations

from teleor.logic.terms import (NIL, Atom, Struct, Var, deref, is_ground, list_items, make_list,
                                resolve, term_text, undo, unify)


def test_atoms_are_interned() -> None:
    assert Atom("a") is Atom("a")
    assert Atom("a") is not Atom("b")


def test_unify_binds_and_undo_unbinds() -> None:
    trail: list[Var] = []
    x, y = Var("X"), Var("Y")
    f1 = Struct("f", (x, Atom("b")))
    f2 = Struct("f", (Atom("a"), y))
    assert unify(f1, f2, trail)
    assert deref(x) is Atom("a") and deref(y) is Atom("b")
    undo(trail, 0)
    assert deref(x) is x and deref(y) is y


def test_unify_failures() -> None:
    trail: list[Var] = []
    assert not unify(Atom("a"), Atom("b"), trail)
    assert not unify(Struct("f", (1,)), Struct("f", (1, 2)), trail)
    assert not unify(Struct("f", (1,)), Struct("g", (1,)), trail)
    assert not unify(1, 1.0, trail)  # int and float are different terms
    assert not unify("a", Atom("a"), trail)
    assert unify(2**100, 2**100, trail)


def test_shared_variables() -> None:
    trail: list[Var] = []
    x = Var("X")
    assert unify(Struct("f", (x, x)), Struct("f", (Atom("a"), Atom("a"))), trail)
    undo(trail, 0)
    assert not unify(Struct("f", (x, x)), Struct("f", (Atom("a"), Atom("b"))), trail)


def test_deep_terms_unify_print_and_hash_without_recursion_errors() -> None:
    n = 200_000
    a: object = Atom("z")
    b: object = Atom("z")
    for _ in range(n):
        a = Struct("s", (a,))
        b = Struct("s", (b,))
    trail: list[Var] = []
    assert unify(a, b, trail)  # type: ignore[arg-type]
    assert a == b and hash(a) == hash(b)
    long = make_list(range(n))
    assert list_items(long) == list(range(n))
    assert is_ground(long)
    assert term_text(make_list([1, 2])) == "[1, 2]"
    assert len(term_text(a)) > n  # type: ignore[arg-type]
    v = Var("T")
    partial = make_list([1], v)
    assert unify(v, make_list(range(n)), trail)
    assert len(list_items(resolve(partial)) or []) == n + 1


def test_term_text() -> None:
    x = Var("X")
    assert term_text(Struct("f", (Atom("a b"), "s", 1.0, -2, NIL))) == "f('a b', \"s\", 1.0, -2, [])"
    assert term_text(make_list([1], x)) == "[1, .._G0]"
    assert term_text(Struct("()", (1, 2))) == "(1, 2)"
    assert term_text(Atom("ag@bill.phone")) == "ag@bill.phone"
