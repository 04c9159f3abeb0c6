"""The type lattice (docs/architecture.md): a type denotes a set of values, kept as a set
of *shapes* -- single values (``('i', 3)``, ``('a', 'arm1')``, ``('s', "text")``), integer
ranges, the base kinds ``nat`` < ``int`` < ``num`` (ints and floats), ``atom``, ``string``,
lists of a type, constructor terms and tuples of types, and ``term`` (anything).
Enumerations and unions are unions of shapes.  Two types are compatible when their
:func:`meet` is not empty; a type is a resource type when it lies inside the resource
types (:meth:`Types.is_resource`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, assert_never

from teleor.lang import ast as A
from teleor.model.keys import Key
from teleor.model.registry import BUILTINS

# ---------------------------------------------------------------- built-in type names
BASE_TYPES = ("nat", "int", "num", "atom", "string", "bool", "list")
"""Built-in types whose values the checker and the runtime enumerate or test themselves."""
OPEN_TYPES = frozenset("term trcall tel_term pedro_handle agent_handle set atomic exception "
                       "message handle thread_handle stream_type tel_action_term "
                       "tel_percept_term dyn_term rel_term act_term".split())
"""Built-in types checked as "anything" (their values are not enumerated)."""
CODE_NAMING_TYPES = frozenset({"typeE", "term_naming", "atom_naming"})
"""Built-in type constructors whose values name types or code (``typeE(T)``: a type;
``term_naming(rel(?nat))``: a relation's name or a partial call of one): "anything" to the
lattice; :mod:`teleor.check.types` checks a code name against the code type."""
BUILTIN_TYPE_NAMES = frozenset(BASE_TYPES) | OPEN_TYPES | {"resource"}
"""Every type name a program may use without defining it."""


# ---------------------------------------------------------------- the type lattice
Shape = tuple[Any, ...]
Shapes = frozenset[Shape]

ANY: Shape = ("any",)
INT: Shape = ("int",)
NAT: Shape = ("nat",)
FLOAT: Shape = ("float",)
ATOM: Shape = ("atom",)
STRING: Shape = ("string",)
NUM: Shapes = frozenset({INT, FLOAT})
TOP: Shapes = frozenset({ANY})
EMPTY: Shapes = frozenset()


def _int_in(n: int, s: Shape) -> bool:
    if s == INT:
        return True
    if s == NAT:
        return n >= 0
    if s[0] == "range":
        return bool(s[1] <= n <= s[2])
    return s == ("i", n)


def _meet1(x: Shape, y: Shape) -> Shapes:
    if x == ANY:
        return frozenset({y})
    if y == ANY or x == y:
        return frozenset({x})
    kx, ky = x[0], y[0]
    if kx == "i":
        return frozenset({x}) if _int_in(x[1], y) else EMPTY
    if ky == "i":
        return frozenset({y}) if _int_in(y[1], x) else EMPTY
    ints = {"int": (-10**18, 10**18), "nat": (0, 10**18)}
    if kx in ("int", "nat", "range") and ky in ("int", "nat", "range"):
        lo1, hi1 = ints[kx] if kx in ints else (x[1], x[2])
        lo2, hi2 = ints[ky] if ky in ints else (y[1], y[2])
        lo, hi = max(lo1, lo2), min(hi1, hi2)
        if lo > hi:
            return EMPTY
        if (lo, hi) == (-10**18, 10**18):
            return frozenset({INT})
        if (lo, hi) == (0, 10**18):
            return frozenset({NAT})
        return frozenset({("range", lo, hi)})
    if kx == "a" and y == ATOM or ky == "a" and x == ATOM:
        return frozenset({x if kx == "a" else y})
    if kx == "s" and y == STRING or ky == "s" and x == STRING:
        return frozenset({x if kx == "s" else y})
    if kx == ky == "list":
        return frozenset({("list", meet(x[1], y[1]))})
    if kx == ky == "struct" and x[1] == y[1] and len(x[2]) == len(y[2]):
        parts = tuple(meet(a, b) for a, b in zip(x[2], y[2]))
        return EMPTY if any(not p for p in parts) else frozenset({("struct", x[1], parts)})
    if kx == ky == "tuple" and len(x[1]) == len(y[1]):
        parts = tuple(meet(a, b) for a, b in zip(x[1], y[1]))
        return EMPTY if any(not p for p in parts) else frozenset({("tuple", parts)})
    return EMPTY


def meet(a: Shapes, b: Shapes) -> Shapes:
    """The values two types have in common (empty: the types are incompatible)."""
    if a == TOP:
        return b
    if b == TOP:
        return a
    out: set[Shape] = set()
    for x in a:
        for y in b:
            out |= _meet1(x, y)
    return frozenset(out)


def global_decl(g: A.GlobalDecl) -> A.Decl:
    """A global ``$count`` reads as the dynamic relation ``count/1`` with one fact."""
    return A.Decl("dyn", g.name, (A.ArgType(A.TypeName(g.type), "?", True),), span=g.span)


@dataclass
class Types:
    """The program's types: definitions (``resource`` apart), declarations by key, and the
    resource types."""

    defs: dict[str, A.TypeDef] = field(default_factory=dict)
    decls: dict[Key, A.Decl] = field(default_factory=dict)
    resource_types: set[str] = field(default_factory=set)
    _cache: dict[str, Shapes] = field(default_factory=dict)
    _constructors: dict[Key, Shapes] | None = None

    @staticmethod
    def of(prog: A.Program) -> "Types":
        """The types of ``prog`` (the model's, built once per program)."""
        from teleor.model import Model
        return Model.of(prog).types

    @staticmethod
    def build(prog: A.Program) -> "Types":
        t = Types()
        for it in prog.items:
            if isinstance(it, A.TypeDef):
                if it.name == "resource" and isinstance(it.body, A.Alternatives):
                    t.resource_types |= {x.name for x in it.body.items
                                         if isinstance(x, A.TypeName)}
                else:
                    t.defs[it.name] = it
            elif isinstance(it, A.Decl) and it.params is not None:
                t.decls.setdefault((it.name, len(it.params)), it)
            elif isinstance(it, A.GlobalDecl):
                t.decls.setdefault((it.name, 1), global_decl(it))
        return t

    def lookup(self, key: Key) -> A.Decl | None:
        """The program's declaration of ``key``, else the built-in one (none for the
        numeric functions, checked as numbers to numbers)."""
        decl = self.decls.get(key)
        if decl is None:
            b = BUILTINS.get(key)
            if b is not None and not b.numeric:
                decl = b.decl
        return decl

    def head_decl(self, key: Key) -> A.Decl | None:
        """The declaration a definition with this head is checked against: the program's,
        else, for a hook the agent calls (``overlapping_resources``, ``handle_message``,
        ...), TeleoR 1.0's own declaration of it."""
        decl = self.decls.get(key)
        if decl is None:
            from teleor.model.registry import hook_decls
            decl = hook_decls().get(key)
        return decl

    def constructor(self, key: Key) -> Shapes | None:
        """The values of the constructor ``name/arity`` of the declared types (the
        program's, then the built-in ones of TeleoR 1.0: ``sp_(int)``, ``res_(...)``,
        the exceptions, ...), or None when no type has it."""
        if self._constructors is None:
            index: dict[Key, set[Shape]] = {}
            for types in (self, builtin_types()):
                for name in types.defs:
                    for s in types.named(name):
                        if s[0] == "struct":
                            index.setdefault((s[1], len(s[2])), set()).add(s)
                        elif s[0] == "a":
                            index.setdefault((s[1], 0), set()).add(s)
            self._constructors = {k: frozenset(v) for k, v in index.items()}
        return self._constructors.get(key)

    def expand(self, t: A.TypeExpr, depth: int = 0) -> Shapes:
        if depth > 40:
            return TOP
        match t:
            case A.TypeName():
                return self.named(t.name, depth)
            case A.TypeVar() | A.CodeType():
                return TOP
            case A.TypeConst():
                v = t.value
                return frozenset({("s", v) if isinstance(v, str) else ("i", v)
                                  if isinstance(v, int) else FLOAT})
            case A.TypeApp():
                if t.name == "list" and len(t.args) == 1:
                    return frozenset({("list", self.expand(t.args[0], depth + 1))})
                if t.name in CODE_NAMING_TYPES and t.name not in self.defs:
                    return TOP
                if t.name == "set" or (t.name in self.defs and self.defs[t.name].params):
                    # sets, and instances of polymorphic types (their parameters: anything)
                    return TOP if t.name == "set" else self.named(t.name, depth)
                return frozenset({("struct", t.name, tuple(self.expand(a, depth + 1)
                                                           for a in t.args))})
            case A.TupleType():
                return frozenset({("tuple", tuple(self.expand(a, depth + 1)
                                                  for a in t.items))})
            case _:
                assert_never(t)

    def named(self, name: str, depth: int = 0) -> Shapes:
        if name in self._cache:
            return self._cache[name]
        if name == "resource":
            return self._resources(depth)
        base = {"nat": frozenset({NAT}), "int": frozenset({INT}), "num": NUM,
                "atom": frozenset({ATOM}), "string": frozenset({STRING}),
                "bool": frozenset({("a", "true"), ("a", "false")}),
                "list": frozenset({("list", TOP)})}
        if name in base:
            return base[name]
        td = self.defs.get(name)
        if td is None and self is not builtin_types() and name in builtin_types().defs:
            return builtin_types().named(name, depth)      # 1.0's own (type_kind_, ...)
        if td is None:
            # term, trcall, handles, ...: anything; in an enumeration, an atom constant
            return TOP if name in OPEN_TYPES else frozenset({("a", name)})
        self._cache[name] = TOP          # a cycle reads as anything
        body = td.body
        match body:
            case A.Range():
                out: Shapes = frozenset({("range", body.lo, body.hi)})
            case A.Alternatives():
                acc: set[Shape] = set()
                for alt in body.items:
                    acc |= self.expand(alt, depth + 1)
                out = frozenset(acc)
            case _:
                assert_never(body)
        self._cache[name] = out
        return out

    def _resources(self, depth: int) -> Shapes:
        acc: set[Shape] = set()
        for r in self.resource_types:
            acc |= self.named(r, depth + 1)
        return frozenset(acc) if acc else TOP

    def is_resource(self, t: A.TypeExpr) -> bool:
        """Is every value of ``t`` a resource (``t`` a resource type or a subtype of one)?"""
        if not self.resource_types:
            return False
        s = self.expand(t)
        res = self._resources(0)
        return s != TOP and bool(s) and meet(s, res) == s


_BUILTIN_TYPES: list[Types] = []


def builtin_types() -> Types:
    """The types of TeleoR 1.0's listing that programs use without defining them (the
    layout terms of ``write_list``, the exceptions, ``res_(Task, Resources)``, ...)."""
    if not _BUILTIN_TYPES:
        from teleor.lang.parser import parse
        from teleor.model.registry import BUILTIN_TYPE_DEFS
        _BUILTIN_TYPES.append(Types.build(parse(BUILTIN_TYPE_DEFS, "<built-in types>")))
    return _BUILTIN_TYPES[0]
