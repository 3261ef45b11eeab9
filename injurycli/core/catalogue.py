"""The measure catalogue: every injury measure declares itself here, once.

A :class:`Measure` says what it needs from a character (:class:`Needs`), how
its signal v(t) is computed (``signal``), how the signal is reduced to a peak
(``reduction``, a :class:`~injurycli.core.reduction.Reduction`), its region,
unit and default criteria (window, IARV, source). Everything else is derived
from the catalogue: the measure ids and their order, the regions, the JSON
Schema's ``criteria`` keys, availability and its reasons, the segments whose
orientation a log must carry, the criteria listing, the report's columns.

The seventeen measures of paper Table 1 are declared in
:mod:`injurycli.core.measures`; their default criteria are the bundled data
``injurycli/data/criteria.toml`` (read once, when first needed). Code outside
the package adds a measure with :func:`register`::

    from injurycli.core.catalogue import Defaults, Measure, Needs, register
    register(Measure("D_X", region="chest", unit="g", signal=my_signal,
                     needs=Needs(acceleration=("chest",)),
                     criteria=Defaults(window=0.003, iarv=60.0)))

after which it is scored, may be overridden in a schema's ``criteria``, is
listed by ``injury-score --criteria`` and appears in every output.

A measure may belong to a named *set* (``Measure(..., set="crash")``): it is then
scored only when the set is asked for (``extra=("crash",)``, ``--crash``), reported
beside the others with the same record shape and left out of the regions and the
aggregates. The crash-test criteria of :mod:`injurycli.core.crash` are the set
``crash``. :func:`measures`, :func:`ids` and :func:`regions` are the measures always
scored; :func:`every` and :func:`every_id` include the sets (a schema's ``criteria``
may override any of them).
"""

from __future__ import annotations

import math
from dataclasses import fields
from functools import lru_cache
from typing import TYPE_CHECKING, Callable, Iterable

from injurycli.core.records import record
from injurycli.core.errors import CriteriaError
from injurycli.core.roles import JOINT_ROLES
from injurycli.core.reasons import Reason
from injurycli.core.reduction import WINDOW_AVERAGE, Reduction

if TYPE_CHECKING:  # the catalogue imports without numpy; the measures import it when first used
    import numpy as np

    from injurycli.core.character import Character

Signal = Callable[["Character"], "np.ndarray"]
"""v(t): a function of a character whose needs are met, returning (N,) in the measure's unit."""


@record(frozen=True)
class Needs:
    """What a measure reads from a character (role names of docs/model.md §4).

    Attributes
    ----------
    acceleration, orientation, mass, long_axis : tuple of segment roles
        Segments whose acceleration, orientation, mass or long axis the signal reads.
    angular_velocity : tuple of segment roles
        Segments whose angular velocity the signal reads.
    joints : tuple of joint roles
        Joints whose forces the signal reads (a one-sided joint gets a note).
    moments : tuple of joint roles
        Joints whose moments (about the joint's anchor) the signal reads.
    joint_axis : tuple of joint roles
        Joints whose Y axis the signal needs in the world frame: either the
        joint's ``axis_world`` or the orientation of its ``axis_frame`` segment.
    joint_frame : tuple of joint roles
        Joints whose whole local frame (Y axis and forward X axis) the signal
        needs: the orientation of the ``axis_frame`` segment, always.
    """

    acceleration: tuple[str, ...] = ()
    orientation: tuple[str, ...] = ()
    mass: tuple[str, ...] = ()
    long_axis: tuple[str, ...] = ()
    angular_velocity: tuple[str, ...] = ()
    joints: tuple[str, ...] = ()
    moments: tuple[str, ...] = ()
    joint_axis: tuple[str, ...] = ()
    joint_frame: tuple[str, ...] = ()

    @property
    def segments(self) -> tuple[str, ...]:
        """Every segment role read, in order of first mention."""
        return tuple(dict.fromkeys(self.mass + self.long_axis + self.acceleration + self.orientation
                                   + self.angular_velocity))

    def missing(self, ch: "Character") -> Reason | None:
        """The first thing ``ch`` lacks for these needs, or None if it has all.

        Checked in this order: each joint (its two segments, then the joint),
        each segment, then masses, long axes, accelerations, orientations,
        angular velocities, joint moments, and last the segment that carries a
        joint's axis (or frame).
        """
        for role in dict.fromkeys(self.joints + self.moments + self.joint_axis + self.joint_frame):
            if role not in ch.joints:
                lacking = [s for s in JOINT_ROLES.get(role, ()) if s not in ch.segments]
                return Reason("missing-segment", lacking[0]) if lacking else Reason("missing-joint", role)
        for role in self.segments:
            if role not in ch.segments:
                return Reason("missing-segment", role)
        for code, attr in (("no-mass", "mass"), ("no-long-axis", "long_axis"),
                           ("no-acceleration", "acceleration"), ("no-orientation", "orientation"),
                           ("no-angular-velocity", "angular_velocity")):
            for role in getattr(self, attr):
                if not ch.segments[role].given(attr):  # a deferred orientation left so
                    return Reason(code, role)
        for role in self.moments:
            if ch.joints[role].moment_on_child is None:
                return Reason("no-moment", role)
        for role in dict.fromkeys(self.joint_axis + self.joint_frame):
            joint = ch.joints[role]
            if joint.axis_world is None or role in self.joint_frame:
                frame = axis_frame_segment(role, joint.axis_frame)
                if frame not in ch.segments:
                    return Reason("missing-segment", frame, axis_of=role)
                if not ch.segments[frame].given("orientation"):
                    return Reason("no-orientation", frame, axis_of=role)
        return None


def axis_frame_segment(joint: str, axis_frame: str) -> str:
    """The segment whose orientation carries ``joint``'s axis (``axis_frame`` child or parent)."""
    parent, child = JOINT_ROLES[joint]
    return child if axis_frame == "child" else parent


@record(frozen=True)
class Defaults:
    """A measure's default criteria (a schema or caller may override window and iarv).

    Attributes
    ----------
    window : float, s
        Window length w (for a HIC, its longest window W).
    iarv : float
        The injury assessment reference value c, in the measure's unit.
    window_estimated : bool
        The window was estimated (paper Table 1, ``*``).
    description, source : str
        What the measure is, and where its IARV comes from.
    cfc : float or None, Hz
        The channel frequency class of its inputs (SAE J211-1), used when
        filtering is asked for (docs/filtering.md).
    """

    window: float
    iarv: float
    window_estimated: bool = False
    description: str = ""
    source: str = ""
    cfc: float | None = None


@record(frozen=True)
class Measure:
    """One injury measure, declared once.

    Parameters
    ----------
    id : str
        The measure id (``"D_NC"``): the key in reports, schemas and options.
    region : str
        The body region it counts towards (regions are reported in order of
        first declaration).
    unit : str
        Unit of the signal, the peak and the IARV (``"g"``, ``"kN"``, ``"HIC"``).
    signal : callable (Character) -> (N,) float
        v(t), called only when ``needs`` are met.
    needs : Needs
        What the signal reads; decides availability and its reason.
    reduction : Reduction
        How v(t) becomes the peak; default the windowed average (paper eq. 1).
    criteria : Defaults, optional
        Default window and IARV; omitted for the bundled measures, whose
        defaults are the rows of ``injurycli/data/criteria.toml``.
    set : str or None
        The measure set it belongs to (``"crash"``): scored only when the set is
        asked for and left out of the regions and aggregates. None (the default):
        scored always and aggregated.
    """

    id: str
    region: str
    unit: str
    signal: Signal
    needs: Needs
    reduction: Reduction = WINDOW_AVERAGE
    criteria: Defaults | None = None
    set: str | None = None

    @property
    def defaults(self) -> Defaults:
        """The default criteria: the declared ones, else the bundled data's row."""
        if self.criteria is not None:
            return self.criteria
        bundled = bundled_criteria()
        if self.id not in bundled:
            raise CriteriaError(f"measure {self.id} has no default criteria (give criteria=Defaults(...))")
        return bundled[self.id]


_MEASURES: dict[str, Measure] = {}
_state = {"loaded": False, "version": 0}


def _catalogue() -> dict[str, Measure]:
    if not _state["loaded"]:
        _state["loaded"] = True
        from injurycli.core.crash import CRASH  # the crash-test criteria, the set "crash"
        from injurycli.core.measures import BUILTIN  # declares the measures of paper Table 1

        for m in BUILTIN + CRASH:
            _MEASURES[m.id] = m
    return _MEASURES


def register(measure: Measure, *, replace: bool = False) -> Measure:
    """Add a measure to the catalogue (after those already there), or replace one.

    Parameters
    ----------
    measure : Measure
    replace : bool
        Allow replacing a measure of the same id (kept in its place).

    Returns
    -------
    Measure
        ``measure``, so that the call can be used as an expression.

    Raises
    ------
    CriteriaError
        The id is taken (and ``replace`` is false) or the declaration is incomplete.
    """
    table = _catalogue()
    _check_declaration(measure)
    if measure.id in table and not replace:
        raise CriteriaError(f"measure {measure.id} is already in the catalogue")
    table[measure.id] = measure
    _state["version"] += 1
    return measure


def unregister(measure_id: str) -> None:
    """Remove a measure from the catalogue (KeyError if there is none of that id)."""
    del _catalogue()[measure_id]
    _state["version"] += 1


def _check_declaration(m: Measure) -> None:
    if not (isinstance(m.id, str) and m.id and m.id.isidentifier()):
        raise CriteriaError(f"measure id must be a name (letters, digits, _), found {m.id!r}")
    if not (isinstance(m.region, str) and m.region):
        raise CriteriaError(f"measure {m.id}: region must be a non-empty string, found {m.region!r}")
    if not callable(m.signal) or not isinstance(m.needs, Needs) or not isinstance(m.reduction, Reduction):
        raise CriteriaError(f"measure {m.id}: needs a callable signal, a Needs and a Reduction")
    d = m.defaults
    for name in ("window", "iarv"):
        value = getattr(d, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                value > 0 and math.isfinite(value)):
            raise CriteriaError(f"measure {m.id}: default {name} must be a finite number > 0, found {value!r}")


def version() -> int:
    """A number that changes whenever the catalogue does (for caches derived from it)."""
    _catalogue()
    return _state["version"]


def measures() -> tuple[Measure, ...]:
    """Every measure scored always, in report order (paper Table 1 first, then registered ones).

    Examples
    --------
    >>> [m.id for m in measures()][:3]
    ['D_H', 'D_NC', 'D_NT']
    """
    return tuple(m for m in _catalogue().values() if m.set is None)


def every() -> tuple[Measure, ...]:
    """Every measure, those of the sets included, in report order."""
    return tuple(_catalogue().values())


def sets() -> tuple[str, ...]:
    """The names of the measure sets (``("crash",)``), in order of first declaration."""
    return tuple(dict.fromkeys(m.set for m in _catalogue().values() if m.set is not None))


def of_sets(names: Iterable[str]) -> tuple[Measure, ...]:
    """The measures of the named sets, in report order.

    Raises
    ------
    CriteriaError
        For a set the catalogue does not have.

    Examples
    --------
    >>> [m.id for m in of_sets(["crash"])][:2]
    ['HIC15', 'HIC36']
    """
    names = tuple(dict.fromkeys(names))
    unknown = [n for n in names if n not in sets()]
    if unknown:
        raise CriteriaError(f"unknown measure set {unknown[0]!r} (known: {', '.join(sets())})", key="extra")
    return tuple(m for m in _catalogue().values() if m.set in names)


def get(measure_id: str) -> Measure:
    """The measure of that id, of any set (KeyError if unknown)."""
    return _catalogue()[measure_id]


def ids() -> tuple[str, ...]:
    """The id of every measure scored always, in report order."""
    return tuple(m.id for m in measures())


def every_id() -> tuple[str, ...]:
    """Every measure id, those of the sets included (what a schema's ``criteria`` may name)."""
    return tuple(_catalogue())


def regions() -> tuple[str, ...]:
    """The body regions, in order of their first measure.

    Examples
    --------
    >>> regions()[:7]
    ('head', 'neck', 'chest', 'pelvis', 'arms', 'legs', 'feet')
    """
    return tuple(dict.fromkeys(m.region for m in measures()))


def oriented_segments() -> tuple[str, ...]:
    """Segments whose orientation some measure reads (a log mapping one must carry it)."""
    return tuple(dict.fromkeys(r for m in measures() for r in m.needs.orientation))


def axis_joints() -> tuple[str, ...]:
    """Joints whose world-frame axis some measure reads."""
    return tuple(dict.fromkeys(r for m in measures() for r in m.needs.joint_axis))


@lru_cache(maxsize=1)
def bundled_criteria() -> dict[str, Defaults]:
    """The default criteria of the bundled measures, from ``injurycli/data/criteria.toml``.

    Read on first use, once.
    """
    from injurycli.core.packaged import data_toml

    known = {f.name for f in fields(Defaults)}
    out: dict[str, Defaults] = {}
    for row in data_toml("criteria.toml")["measure"]:
        row = dict(row)
        mid = row.pop("id")
        unknown = set(row) - known
        if unknown:
            raise CriteriaError(f"criteria.toml: {mid}: unknown keys {sorted(unknown)}")
        out[mid] = Defaults(**row)
    return out
