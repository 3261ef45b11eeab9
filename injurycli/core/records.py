"""``@record``: a dataclass whose methods are shared functions, not compiled when it is declared.

:func:`dataclasses.dataclass` writes each class's ``__init__``, ``__repr__``, ``__eq__`` (and,
frozen, ``__setattr__``, ``__delattr__``, ``__hash__``) as source text and compiles it when the
class is declared: about a millisecond a class, which for the few dozen classes a one-log run
imports was a sixth of ``injury-score``'s start-up. ``@record`` makes the same dataclass
(:func:`dataclasses.fields`, :func:`dataclasses.replace` and :func:`dataclasses.asdict` work
on it as on any) and gives it methods that behave as the generated ones: the same positional
and keyword arguments, defaults and ``default_factory``, ``init=False`` fields, ``repr=False``
and ``compare=False`` fields, equality only with the same class, hashing when frozen (and none
when not), :class:`dataclasses.FrozenInstanceError` on assignment to a frozen one, and
``__post_init__``. Not supported (refused when declared): ``InitVar`` and ``kw_only`` fields.

Nor does it have :func:`dataclasses.dataclass` find the fields: with string annotations
(``from __future__ import annotations``) it matches each one's text against ``ClassVar``,
``InitVar`` and ``KW_ONLY``, which cost more than the rest of declaring a record. A class whose
annotations name none of them, and that has no dataclass base, gets the same
``__dataclass_fields__`` (the :class:`dataclasses.Field` given as a default, else one made by
:func:`dataclasses.field`), ``__dataclass_params__`` and ``__match_args__`` from :func:`_declare`;
any other is declared by :func:`dataclasses.dataclass`. tests/test_records.py compares the two.
"""

from __future__ import annotations

import dataclasses
from dataclasses import MISSING, FrozenInstanceError
from typing import Any, Callable, TypeVar, dataclass_transform

T = TypeVar("T")


@dataclass_transform(field_specifiers=(dataclasses.field, dataclasses.Field))
def record(cls: type[T] | None = None, /, *, frozen: bool = False) -> Any:
    """Declare ``cls`` a dataclass (``@record`` or ``@record(frozen=True)``), as
    ``@dataclasses.dataclass`` with the same arguments would, at a fraction of its cost."""
    def wrap(cls: type[T]) -> type[T]:
        return _make(cls, frozen)

    return wrap if cls is None else wrap(cls)


def _make(cls: type[T], frozen: bool) -> type[T]:
    own = cls.__dict__
    if not _WRITTEN.isdisjoint(own):
        raise TypeError(f"@record {cls.__qualname__}: defines a method @record writes")
    annotations = own.get("__annotations__", {})
    text = "\n".join(map(str, annotations.values()))
    if hasattr(cls, "__dataclass_fields__") or any(word in text for word in PSEUDO):  # a dataclass base
        cls = dataclasses.dataclass(cls, init=False, repr=False, eq=False, frozen=frozen)  # type: ignore[call-overload]
        if any(f._field_type is not _FIELD and "InitVar" in str(f.type)  # type: ignore[attr-defined]
               for f in cls.__dataclass_fields__.values()):  # type: ignore[attr-defined]
            raise TypeError(f"@record {cls.__qualname__}: InitVar fields are not supported")
    else:
        _declare(cls, annotations, frozen)
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    if any(f.kw_only is True for f in fields):
        raise TypeError(f"@record {cls.__qualname__}: kw_only fields are not supported")
    shown = tuple(f.name for f in fields if f.repr)
    compared = tuple(f.name for f in fields if f.compare)
    cls.__init__ = _init(cls, fields, frozen)  # type: ignore[misc]
    cls.__repr__ = _repr(shown)  # type: ignore[assignment, method-assign]
    cls.__eq__ = _eq(compared)  # type: ignore[assignment, method-assign]
    if frozen:
        cls.__hash__ = _hash(compared)  # type: ignore[assignment, method-assign]
        cls.__setattr__ = _frozen_setattr(cls, fields)  # type: ignore[assignment, method-assign]
        cls.__delattr__ = _frozen_delattr(cls, fields)  # type: ignore[assignment, method-assign]
    else:
        cls.__hash__ = None  # type: ignore[assignment]  # as a dataclass with eq and not frozen
    return cls


_WRITTEN = frozenset(("__init__", "__repr__", "__eq__", "__hash__", "__setattr__", "__delattr__"))
"""The methods @record writes: a class may not define them."""
PSEUDO = ("ClassVar", "InitVar", "KW_ONLY")
"""Annotations that do not declare a field. A class whose annotations mention one, or that has a
dataclass base, is declared by :func:`dataclasses.dataclass` itself, which finds out what each
annotation's text names; any other by :func:`_declare`."""


@dataclasses.dataclass(init=False, repr=False, eq=False)
class _Plain:
    """A dataclass declared by :func:`dataclasses.dataclass`, to take from it what it records."""

    field: Any = None


@dataclasses.dataclass(init=False, repr=False, eq=False, frozen=True)
class _Frozen:
    """A frozen one."""


_FIELD = _Plain.__dataclass_fields__["field"]._field_type  # type: ignore[attr-defined]
"""What marks a field as a field (not a class variable) for :func:`dataclasses.fields`, taken
from one that :func:`dataclasses.dataclass` declared."""
_PARAMS = {False: _Plain.__dataclass_params__, True: _Frozen.__dataclass_params__}  # type: ignore[attr-defined]


def _declare(cls: type, annotations: dict[str, Any], frozen: bool) -> None:
    """What ``dataclasses.dataclass(cls, init=False, repr=False, eq=False, frozen=frozen)`` records
    of a class without pseudo-fields or dataclass bases: ``__dataclass_fields__`` (a
    :class:`dataclasses.Field` per annotation: the one given as its default, else one made by
    :func:`dataclasses.field`), ``__dataclass_params__``, ``__match_args__``, each default as a class
    attribute, and the same errors for a mutable default or a field without an annotation;
    without matching each annotation's text against ``ClassVar``, ``InitVar`` and ``KW_ONLY``
    (most of the cost of :func:`dataclasses.dataclass` for string annotations)."""
    own = cls.__dict__
    fields = {}
    for name, kind in annotations.items():
        value = getattr(cls, name, MISSING)  # as dataclasses reads it: a descriptor gives its __get__
        f = value if isinstance(value, dataclasses.Field) else dataclasses.field(default=value)
        f.name, f.type, f._field_type = name, kind, _FIELD  # type: ignore[attr-defined]
        if f.kw_only is MISSING:
            f.kw_only = False  # type: ignore[assignment]
        if f.default is not MISSING and f.default.__class__.__hash__ is None:
            raise ValueError(f"mutable default {type(f.default)} for field {name} is not allowed: "
                             "use default_factory")
        if value is f:
            if f.default is MISSING:
                delattr(cls, name)
            else:
                setattr(cls, name, f.default)
        fields[name] = f
    stray = [name for name, value in own.items() if isinstance(value, dataclasses.Field) and name not in fields]
    if stray:
        raise TypeError(f"{stray[0]!r} is a field but has no type annotation")
    cls.__dataclass_fields__ = fields  # type: ignore[attr-defined]
    cls.__dataclass_params__ = _PARAMS[frozen]  # type: ignore[attr-defined]
    if "__match_args__" not in own:
        cls.__match_args__ = tuple(f.name for f in fields.values() if f.init)  # type: ignore[attr-defined]


def _init(cls: type, fields: tuple[dataclasses.Field, ...], frozen: bool) -> Callable[..., None]:
    args = [f for f in fields if f.init]
    names = tuple(f.name for f in args)
    where = {name: k for k, name in enumerate(names)}
    fill = [(f.name, f.default, f.default_factory) for f in args]
    later = [(f.name, f.default, f.default_factory) for f in fields if not f.init]
    post = getattr(cls, "__post_init__", None) is not None
    store = object.__setattr__ if frozen else setattr
    title = f"{cls.__qualname__}.__init__()"
    count = len(names)
    least = 1 + sum(f.default is MISSING and f.default_factory is MISSING for f in args)
    takes = f"{count + 1}" if least == count + 1 else f"from {least} to {count + 1}"
    takes += f" positional argument{'s' * (count > 0)}"

    def __init__(self: Any, *given: Any, **named: Any) -> None:
        if len(given) > count:
            raise TypeError(f"{title} takes {takes} but {len(given) + 1} were given")
        values = [*given, *(MISSING,) * (count - len(given))]
        for key, value in named.items():
            k = where.get(key)
            if k is None:
                raise TypeError(f"{title} got an unexpected keyword argument '{key}'")
            if values[k] is not MISSING:
                raise TypeError(f"{title} got multiple values for argument '{key}'")
            values[k] = value
        for (name, default, factory), value in zip(fill, values):
            if value is MISSING:
                if default is not MISSING:
                    value = default
                elif factory is not MISSING:
                    value = factory()
                else:
                    raise TypeError(_missing(title, [n for (n, d, f), v in zip(fill, values)
                                                     if v is MISSING and d is MISSING and f is MISSING]))
            store(self, name, value)
        for name, default, factory in later:
            if default is not MISSING:
                store(self, name, default)
            elif factory is not MISSING:
                store(self, name, factory())
        if post:
            self.__post_init__()

    __init__.__qualname__ = f"{cls.__qualname__}.__init__"
    return __init__


def _missing(title: str, names: list[str]) -> str:
    """Python's own words for arguments not given."""
    quoted = [repr(n) for n in names]
    listed = quoted[0] if len(quoted) == 1 else f"{quoted[0]} and {quoted[1]}" if len(quoted) == 2 \
        else f"{', '.join(quoted[:-1])}, and {quoted[-1]}"
    return f"{title} missing {len(names)} required positional argument{'s' * (len(names) > 1)}: {listed}"


def _repr(shown: tuple[str, ...]) -> Callable[[Any], str]:
    busy: set[int] = set()

    def __repr__(self: Any) -> str:
        key = id(self)
        if key in busy:  # a record that holds itself, as reprlib.recursive_repr says it
            return "..."
        busy.add(key)
        try:
            inner = ", ".join(f"{name}={getattr(self, name)!r}" for name in shown)
        finally:
            busy.discard(key)
        return f"{self.__class__.__qualname__}({inner})"

    return __repr__


def _eq(compared: tuple[str, ...]) -> Callable[[Any, Any], Any]:
    def __eq__(self: Any, other: Any) -> Any:
        if other.__class__ is not self.__class__:
            return NotImplemented
        return tuple(getattr(self, n) for n in compared) == tuple(getattr(other, n) for n in compared)

    return __eq__


def _hash(compared: tuple[str, ...]) -> Callable[[Any], int]:
    def __hash__(self: Any) -> int:
        return hash(tuple(getattr(self, n) for n in compared))

    return __hash__


def _frozen_setattr(cls: type, fields: tuple[dataclasses.Field, ...]) -> Callable[[Any, str, Any], None]:
    names = frozenset(f.name for f in fields)

    def __setattr__(self: Any, name: str, value: Any) -> None:
        if type(self) is cls or name in names:
            raise FrozenInstanceError(f"cannot assign to field {name!r}")
        super(cls, self).__setattr__(name, value)

    return __setattr__


def _frozen_delattr(cls: type, fields: tuple[dataclasses.Field, ...]) -> Callable[[Any, str], None]:
    names = frozenset(f.name for f in fields)

    def __delattr__(self: Any, name: str) -> None:
        if type(self) is cls or name in names:
            raise FrozenInstanceError(f"cannot delete field {name!r}")
        super(cls, self).__delattr__(name)

    return __delattr__
