"""``@record`` against :func:`dataclasses.dataclass`: the same class, method by method."""

from __future__ import annotations

import dataclasses
import pickle
from dataclasses import dataclass, field
from typing import ClassVar

import pytest

from injurycli.core.records import record


def declare(make, frozen: bool):
    """The same class body, declared by ``make`` (``dataclass`` or ``record``)."""
    @make(frozen=frozen)
    class Thing:
        """A class with every kind of field a record has."""

        a: int
        b: str = "b"
        c: list[int] = field(default_factory=list)
        d: float = field(default=1.5, repr=False)
        e: int = field(default=0, compare=False)
        f: dict[str, int] = field(default_factory=dict, init=False, repr=False, compare=False)

        def total(self) -> int:
            return self.a + len(self.c)

    return Thing


@pytest.mark.parametrize("frozen", [False, True])
def test_a_record_behaves_as_the_dataclass(frozen):
    Ours, Theirs = declare(record, frozen), declare(dataclass, frozen)
    for args, kwargs in [((1,), {}), ((1, "x", [2, 3]), {"d": 2.0}), ((), {"a": 4, "e": 9}),
                         ((5, "y"), {"c": [1], "e": 3})]:
        ours, theirs = Ours(*args, **kwargs), Theirs(*args, **kwargs)
        assert repr(ours) == repr(theirs)
        assert [getattr(ours, f.name) for f in dataclasses.fields(ours)] == \
            [getattr(theirs, f.name) for f in dataclasses.fields(theirs)]
        assert dataclasses.asdict(ours) == dataclasses.asdict(theirs)
        assert ours.total() == theirs.total()
        assert ours.f == {} and ours.f is not Ours(1).f  # a factory per instance
        assert Ours(1).c is not Ours(1).c
    assert [f.name for f in dataclasses.fields(Ours)] == list("abcdef")
    assert Ours.__match_args__ == Theirs.__match_args__ == tuple("abcde")
    assert dataclasses.is_dataclass(Ours)


@pytest.mark.parametrize("frozen", [False, True])
def test_equality_and_hashing_as_the_dataclass(frozen):
    Ours, Theirs = declare(record, frozen), declare(dataclass, frozen)
    assert Ours(1, e=1) == Ours(1, e=2)  # e is not compared
    assert Ours(1) != Ours(2) and Ours(1, "x") != Ours(1, "y")
    assert Ours(1) != Theirs(1) and (Ours(1) == 1) is False
    assert Ours.__eq__(Ours(1), 1) is NotImplemented
    if frozen:  # hashed by the compared fields, of which c is a list here
        for C in (Ours, Theirs):
            with pytest.raises(TypeError, match="unhashable type: 'list'"):
                hash(C(1))
    else:
        assert Ours.__hash__ is None and Theirs.__hash__ is None
        with pytest.raises(TypeError):
            hash(Ours(1))


def test_frozen_hash_is_the_dataclass_hash():
    @record(frozen=True)
    class Ours:
        a: int
        b: tuple[int, ...] = ()
        c: str = field(default="x", compare=False)

    @dataclass(frozen=True)
    class Theirs:
        a: int
        b: tuple[int, ...] = ()
        c: str = field(default="x", compare=False)

    for args in [(1,), (2, (3, 4)), (2, (3, 4), "y")]:
        assert hash(Ours(*args)) == hash(Theirs(*args)) == hash(args[:2] if len(args) > 1 else (args[0], ()))
    assert {Ours(1), Ours(1, (), "other")} == {Ours(1)}


def test_frozen_refuses_assignment_and_deletion_as_the_dataclass():
    Ours, Theirs = declare(record, True), declare(dataclass, True)
    for obj in (Ours(1), Theirs(1)):
        with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'a'"):
            obj.a = 2
        with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'z'"):
            obj.z = 2
        with pytest.raises(dataclasses.FrozenInstanceError, match="cannot delete field 'b'"):
            del obj.b
    mutable = declare(record, False)(1)
    mutable.a = 5
    assert mutable.a == 5


def test_replace_and_pickle_work_on_a_record():
    Ours = declare(record, True)
    first = Ours(1, "x", [2])
    other = dataclasses.replace(first, b="y")
    assert (other.a, other.b, other.c) == (1, "y", [2]) and first.b == "x"
    with pytest.raises(ValueError):
        dataclasses.replace(first, f={})  # an init=False field, as for a dataclass
    Module = Point  # a module-level record pickles like any class
    assert pickle.loads(pickle.dumps(Module(1.0, 2.0))) == Module(1.0, 2.0)


@record(frozen=True)
class Point:
    x: float
    y: float = 0.0


@pytest.mark.parametrize("call, message", [
    (lambda C: C(), "missing 1 required positional argument: 'a'"),
    (lambda C: C(1, "b", [], 1.0, 0, 9), r"Thing.__init__\(\) takes from 2 to 6 positional arguments but 7 were given"),
    (lambda C: C(1, z=2), "got an unexpected keyword argument 'z'"),
    (lambda C: C(1, a=2), "got multiple values for argument 'a'"),
    (lambda C: C(1, f={}), "got an unexpected keyword argument 'f'"),
])
def test_wrong_arguments_are_refused_in_pythons_words(call, message):
    for make in (record, dataclass):
        with pytest.raises(TypeError, match=message):
            call(declare(make, False))


def test_missing_arguments_are_all_named():
    @record
    class Three:
        a: int
        b: int
        c: int

    with pytest.raises(TypeError, match=r"Three.__init__\(\) missing 3 required positional arguments: "
                                         r"'a', 'b', and 'c'"):
        Three()
    with pytest.raises(TypeError, match="missing 2 required positional arguments: 'b' and 'c'"):
        Three(1)
    with pytest.raises(TypeError, match=r"Three.__init__\(\) takes 4 positional arguments but 5 were given"):
        Three(1, 2, 3, 4)


def test_post_init_runs_after_the_fields_are_set():
    @record
    class Twice:
        a: int
        b: int = field(default=0, init=False)

        def __post_init__(self) -> None:
            self.b = 2 * self.a

    assert Twice(3).b == 6


def test_what_a_record_cannot_be_is_refused():
    with pytest.raises(TypeError, match="defines a method"):
        @record
        class Own:
            a: int

            def __repr__(self) -> str:
                return "own"
    with pytest.raises(TypeError, match="kw_only"):
        @record
        class Keyword:
            a: int = field(kw_only=True)
    with pytest.raises(TypeError, match="kw_only"):
        @record
        class AfterMarker:
            a: int
            _: dataclasses.KW_ONLY
            b: int = 0
    with pytest.raises(TypeError, match="InitVar"):
        @record
        class Initial:
            a: int
            b: dataclasses.InitVar[int] = 0


FIELD_OPTIONS = ("name", "type", "default", "default_factory", "init", "repr", "hash", "compare", "metadata", "kw_only")


@pytest.mark.parametrize("frozen", [False, True])
def test_a_record_is_declared_as_the_dataclass(frozen):
    """What dataclasses.dataclass records of a class, @record records too: each field and its
    options, the parameters dataclasses reads (frozen), __match_args__ and the class attributes."""
    Ours, Theirs = declare(record, frozen), declare(dataclass, frozen)
    ours, theirs = Ours.__dataclass_fields__, Theirs.__dataclass_fields__
    assert list(ours) == list(theirs) == list("abcdef")
    for name in ours:
        assert [getattr(ours[name], o) for o in FIELD_OPTIONS] == [getattr(theirs[name], o) for o in FIELD_OPTIONS]
    assert dataclasses.fields(Ours) == tuple(ours.values())
    assert Ours.__dataclass_params__.frozen is Theirs.__dataclass_params__.frozen is frozen
    for name in "abcdef":  # a default stays as a class attribute, a field() given as one does not
        assert getattr(Ours, name, "absent") == getattr(Theirs, name, "absent")
    assert dataclasses.replace(Ours(1, "x"), a=2) == Ours(2, "x")


def test_a_record_refuses_what_the_dataclass_refuses():
    for make in (record, dataclass):
        with pytest.raises(ValueError, match="mutable default <class 'list'> for field a is not allowed"):
            @make
            class Mutable:
                a: list[int] = []  # noqa: RUF012
        with pytest.raises(TypeError, match="'b' is a field but has no type annotation"):
            @make
            class Unannotated:
                a: int
                b = field(default=1)


def test_class_variables_and_dataclass_bases_are_as_the_dataclass_declares_them():
    @record
    class Counted:
        a: int
        made: ClassVar[int] = 0

    assert [f.name for f in dataclasses.fields(Counted)] == ["a"] and Counted.made == 0
    assert Counted(1) == Counted(1) and repr(Counted(1)).endswith("Counted(a=1)")

    @record(frozen=True)
    class Base:
        a: int
        b: int = 2

    @record(frozen=True)
    class Derived(Base):
        c: str = "c"

    assert [f.name for f in dataclasses.fields(Derived)] == ["a", "b", "c"]
    assert Derived(1, c="x") == Derived(1, 2, "x") and repr(Derived(1)).endswith("Derived(a=1, b=2, c='c')")
    with pytest.raises(TypeError, match="cannot inherit non-frozen dataclass from a frozen one"):
        @record
        class Thawed(Base):
            d: int = 0

    @dataclass(frozen=True)
    class Theirs(Base):  # a dataclass may extend a frozen record
        d: int = 4

    assert Theirs(1).d == 4 and Theirs(1).b == 2


class Described:
    """A descriptor as a field's class attribute: its ``__get__`` on the class is the default."""

    def __set_name__(self, owner, name):
        self.slot = "_" + name

    def __get__(self, obj, owner=None):
        return None if obj is None else obj.__dict__[self.slot]

    def __set__(self, obj, value):
        obj.__dict__[self.slot] = value


def test_a_descriptor_default_is_read_as_the_dataclass_reads_it():
    for make in (record, dataclass):
        @make
        class Held:
            a: int | None = Described()  # type: ignore[assignment]

        assert dataclasses.fields(Held)[0].default is None and isinstance(Held.__dict__["a"], Described)
        assert Held().a is None and Held(3).a == 3 and Held(3).__dict__ == {"_a": 3}
