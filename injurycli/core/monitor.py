"""An online injury monitor: the scores of a running simulation, step by step.

A :class:`Monitor` takes each step's channels as the engine produces them and
keeps, per character, every measure's running value: at any time it equals
what :func:`injurycli.score_arrays` gives on the log recorded so far (the
same candidates, evaluated with the same arithmetic; see
:mod:`injurycli.core.online`). Memory is bounded by the longest window, not
the episode. A batch of B characters (a leading axis on every input) is
scored in one vectorised update, which is how vector environments and
controller optimisers use it.

The signals are the measures' own (:mod:`injurycli.core.catalogue`), and so are
their needs and reasons, so every measure means here exactly what it means offline.
Of the reductions, the two built in (the windowed average and the HIC) run online.

Each update copies the inputs into preallocated buffers and computes every
signal with a few stacked calls (:mod:`injurycli.core.stacked`), or in one
compiled loop where numba (the ``fast`` extra) is installed: a monitor then
loads numba when it is made (about 1-2 s once per process, the kernels cached
on disk; ``INJURYCLI_JIT=0`` keeps to numpy); the running
maxima of all measures and characters are updated together
(:mod:`injurycli.core.online`), on the uniform-step fast path while the steps
allow it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from injurycli.core import catalogue, jit
from injurycli.core.aggregate import AGGREGATES
from injurycli.core.catalogue import Measure, axis_frame_segment
from injurycli.core.character import Character, JointArrays, SegmentArrays
from injurycli.core.criteria import Criterion, apply_overrides
from injurycli.core.errors import InjuryError, InputArrayError
from injurycli.core.inputs import (JOINT_ROLES, SEGMENT_ROLES, AccelerationKind, Joint,
                                   QuaternionOrder, Segment, as_joint, as_segment)
from injurycli.core.online import Ring, RunningHic, Steady, UniformWindows
from injurycli.core.reasons import DISABLED, Reason
from injurycli.core.reduction import HIC, WINDOW_AVERAGE, HicMode
from injurycli.core.report import Report
from injurycli.core.rotation import to_wxyz
from injurycli.core.stacked import Frame, family, signal_order
from injurycli.core.scoring import (build_report, check_options, empty_result, fill_result,
                                    joint_constants, known_role, one_sided_notes, one_sided_warnings,
                                    segment_constants, short_log_warning, unit_rows)

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from numpy.typing import ArrayLike

SEGMENT_CHANNELS = ("acceleration", "orientation")
JOINT_CHANNELS = ("force_on_parent", "force_on_child", "axis_world")


@dataclass(frozen=True)
class Event:
    """A measure or region that has just reached a level for the first time.

    Attributes
    ----------
    character : int
        Index in the batch (0 for a single character).
    kind : {"measure", "region"}
    id : str
        The measure id (``"D_AL"``) or region name (``"legs"``).
    level : float
        The level reached, in IARVs (1.0 is the IARV).
    value : float
        The value when it was noticed (>= ``level``).
    time : float, s
        The character's time at the end of the update that noticed it.
    """

    character: int
    kind: str
    id: str
    level: float
    value: float
    time: float


@dataclass
class MonitorState:
    """Every character's scores on its samples so far.

    Arrays have the batch on axis 0 (absent for a single-character monitor);
    NaN where a value is not available (or fewer than two samples were seen).

    Attributes
    ----------
    ids : tuple of str
        The measure ids, in table order (the last axis of the measure arrays).
    value : (B, M) float
        Each measure's normalised value D (1.0 is the IARV).
    peak : (B, M) float
        Peak window average in the measure's unit (g or kN), or the HIC.
    window : (B, M, 2) float, s
        Where the peak is.
    short : (B, M) bool
        The log so far is shorter than the measure's window.
    regions : dict of region -> (B,) float
    aggregates : dict of method -> (B,) float
    time : (B,) float, s
        Each character's latest sample time.
    samples : (B,) int
        Samples since each character's (re)start.
    """

    ids: tuple[str, ...]
    value: np.ndarray
    peak: np.ndarray
    window: np.ndarray
    short: np.ndarray
    regions: dict[str, np.ndarray]
    aggregates: dict[str, np.ndarray]
    time: np.ndarray
    samples: np.ndarray


@dataclass(frozen=True)
class StepInputs:
    """One step's inputs of a single-character monitor, stacked as it keeps them.

    Write the step's values into the arrays in place, then call
    :meth:`Monitor.update_inputs`. Units, frames and conventions are those of
    :meth:`Monitor.update` (the monitor's ``acceleration`` kind and ``quaternion``
    order).

    Attributes
    ----------
    acceleration_roles : tuple of str
        The segment roles of ``acceleration``'s rows.
    acceleration : (K, 3) float, m/s²
    orientation_roles : tuple of str
        The segment roles of ``orientation``'s columns.
    orientation : (4, Q) float
        Quaternions, components first: ``orientation[:, q]`` is role q's.
    joint_roles : tuple of str
        The joint roles of ``force``'s second axis.
    force : (2, J, 3) float, N
        ``force_on_parent`` (``force[0]``) and ``force_on_child`` (``force[1]``).
    """

    acceleration_roles: tuple[str, ...]
    acceleration: np.ndarray
    orientation_roles: tuple[str, ...]
    orientation: np.ndarray
    joint_roles: tuple[str, ...]
    force: np.ndarray


Levels = float | Sequence[float] | Mapping[str, float | Sequence[float]] | None


class Monitor:
    """Running injury scores of one character, or of a batch of B characters.

    Parameters
    ----------
    segments : mapping of role -> Segment or dict
        The character's segment roles with their constants: ``mass`` (kg) and
        ``long_axis`` (3,) where the femur and tibia measures need them. Arrays
        are not given here but to :meth:`update`.
    joints : mapping of role -> Joint or dict, optional
        Joint roles with ``axis`` and ``axis_frame`` (the neck).
    batch : int, optional
        B: score B characters at once (every input then has B on axis 0).
        None (default) for one character.
    acceleration, gravity, quaternion, criteria, hic, aggregate
        As for :func:`injurycli.score_arrays`.
    levels : float, sequence of float, or mapping, optional
        Levels (in IARVs) at which to report an :class:`Event` for a measure
        or region the first time it reaches them: one level, several, or a
        mapping from measure id or region name to its levels (others get
        none). Default 1.0 for everything: the IARV.
    on_event : callable, optional
        Called with each :class:`Event` as it happens (they are also returned
        by :meth:`update`).

    Examples
    --------
    A chest at 30 g for 10 ms, fed one 0.1 ms step at a time, reaches half its IARV:

    >>> m = Monitor({"chest": {}})
    >>> for i in range(500):
    ...     a = 30 * 9.80665 if 100 <= i <= 200 else 0.0
    ...     _ = m.update(i * 1e-4, {"chest": {"acceleration": [0.0, 0.0, a]}})
    >>> round(float(m.state().value[m.ids.index("D_C")]), 9)
    0.5
    """

    def __init__(
        self,
        segments: Mapping[str, Segment | Mapping[str, Any]],
        joints: Mapping[str, Joint | Mapping[str, Any]] | None = None,
        *,
        batch: int | None = None,
        acceleration: AccelerationKind = "proper",
        gravity: ArrayLike = (0.0, 0.0, -9.80665),
        quaternion: QuaternionOrder = "wxyz",
        criteria: Mapping[str, Mapping[str, Any]] | None = None,
        hic: HicMode = "standard",
        aggregate: str = "mean",
        levels: Levels = 1.0,
        on_event: Callable[[Event], Any] | None = None,
    ) -> None:
        check_options(aggregate, hic)
        if acceleration not in ("proper", "kinematic"):
            raise InputArrayError(f"must be 'proper' or 'kinematic', found {acceleration!r}",
                                  key="acceleration")
        if batch is not None and not (isinstance(batch, int) and batch >= 1):
            raise InputArrayError(f"must be a whole number >= 1, found {batch!r}", key="batch")
        self.single = batch is None
        self.batch = 1 if batch is None else batch
        self.gravity = np.asarray(gravity, dtype=float)
        if self.gravity.shape != (3,):
            raise InputArrayError(f"expected shape (3,), found {self.gravity.shape}", key="gravity")
        self.kinematic = acceleration == "kinematic"
        self.quaternion, self.hic, self.aggregate = quaternion, hic, aggregate
        self.table = apply_overrides(criteria)
        self.ids = tuple(c.id for c in self.table)
        filtered = [c.id for c in self.table if c.enabled and c.filter is not None]
        if filtered:  # a two-pass (zero-phase) filter needs the samples after each one
            raise InjuryError("CFC filtering cannot be applied online (it is zero-phase, two-pass); "
                              "the monitor scores raw signals", key=f"criteria.{filtered[0]}.filter")
        self.segments = {role: segment_constants(role, as_segment(s)) for role, s in segments.items()
                         if known_role(role, SEGMENT_ROLES, "segment") is None}
        self.joints = {role: joint_constants(role, as_joint(j), JointArrays(None, None).axis)
                       for role, j in (joints or {}).items()
                       if known_role(role, JOINT_ROLES, "joint") is None}
        self.on_event = on_event
        online = (WINDOW_AVERAGE, HIC)
        offline = [c.id for c in self.table if c.enabled and catalogue.get(c.id).reduction not in online]
        if offline:
            raise InjuryError(f"measure {offline[0]}'s reduction "
                              f"{catalogue.get(offline[0]).reduction.name!r} cannot run online",
                              key=f"criteria.{offline[0]}")
        self.regions = catalogue.regions()
        self._levels = _levels(levels, self.ids, self.regions)
        self._started = False
        self._checking = False
        self._compiled = jit.wanted()  # a game's many steps repay loading numba, however short
        self._cache: tuple[np.ndarray, ...] | None = None

    # -- the first update fixes which channels are fed and which measures exist --

    def _start(self, fed: frozenset[tuple[str, str]], character: Character) -> None:
        self._fed = fed
        self._reasons: dict[str, Reason] = {}
        live: list[Criterion] = []
        for c in self.table:
            why = DISABLED if not c.enabled else catalogue.get(c.id).needs.missing(character)
            if why is not None:
                self._reasons[c.id] = why
            else:
                live.append(c)
        # Signals in the order they are computed together (:func:`signal_order`).
        order = signal_order([catalogue.get(c.id) for c in live])
        live = [live[i] for i in order]
        self._live = live
        self._measures = [catalogue.get(c.id) for c in live]
        self._first = character
        self._frames: dict[int, Frame] = {}
        # The channels the live measures read: convert only those.
        self._reads = {r for m in self._measures for r in _reads(m, character)}
        self._notes = {c.id: one_sided_notes(character, m) for c, m in zip(live, self._measures)}
        self._warn_assumed = one_sided_warnings(character)
        self.ring = Ring(self.batch, max(1, len(live)))
        hic_std = [k for k, m in enumerate(self._measures) if m.reduction is HIC and self.hic == "standard"]
        windowed = [k for k in range(len(live)) if k not in hic_std]
        self._windowed = np.array(windowed, dtype=np.int64)
        self._windows: Any = UniformWindows(self.ring, self._windowed,
                                            np.array([live[k].window for k in windowed]))
        self._hics = [(k, RunningHic(self.ring, k, live[k].window)) for k in hic_std]
        self._banks = [self._windows] + [h for _, h in self._hics]
        self._steady = Steady.make() if self._compiled else None
        self._pending = 0  # samples in the ring the running maxima have not taken in yet
        self._block = 0
        self._families_only = all(family(m) is not None for m in self._measures)
        self._cols = np.array([self.ids.index(c.id) for c in live], dtype=np.int64)
        self._length = np.array([c.window for c in live])
        self._iarv = np.array([c.iarv for c in live])
        self._is_hic = np.array([m.reduction is HIC for m in self._measures], dtype=bool)
        self._region_of = np.array([self.regions.index(c.region) for c in live], dtype=np.int64)
        self._member = np.array([[c.region == r for c in live] for r in self.regions], dtype=bool)
        self._crossed_m = np.zeros((self.batch, len(self.ids), self._levels[0].shape[1]), dtype=bool)
        self._crossed_r = np.zeros((self.batch, len(self.regions), self._levels[1].shape[1]), dtype=bool)
        self._next_levels()
        self._settle()
        self._started = True

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Start characters afresh (a new episode): all, or those where ``mask`` (B,) is true."""
        if not self._started:
            return
        m = np.ones(self.batch, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        if m.shape != (self.batch,):
            raise InputArrayError(f"expected shape ({self.batch},), found {m.shape}", key="mask")
        self._catch_up()
        self.ring.restart(m)
        for bank in self._banks:
            bank.restart(m)
        self._crossed_m[m] = self._crossed_r[m] = False
        self._next_levels()
        self._settle()
        self._cache = None

    # -- updates --

    def update(self, t: ArrayLike, segments: Mapping[str, Mapping[str, ArrayLike]],
               joints: Mapping[str, Mapping[str, ArrayLike]] | None = None) -> list[Event]:
        """Take in one step (or a block of steps) of every character.

        Parameters
        ----------
        t : float, (n,), (B,) or (B, n) float, s
            The samples' times: one step (a float, or (B,) for a batch), or a
            block of n steps ((n,), or (B, n) for a batch). A batch may give
            one time for all its characters.
        segments : mapping of role -> {"acceleration": ..., "orientation": ...}
            Per role, arrays of shape (3,) / (4,) for one step, (n, 3) for a
            block, with B in front for a batch; m/s², world frame.
        joints : mapping of role -> {"force_on_parent": ..., "force_on_child": ...}
            Forces (N) shaped the same way; ``axis_world`` optionally.

        Returns
        -------
        list of Event
            Measures and regions that reached a level in this update.

        Raises
        ------
        InputArrayError
            Naming the role and channel of a bad input (shape, not finite,
            time not increasing, a channel not fed as in the first update).
        """
        times = self._times(t)
        n = times.shape[1]
        joints = joints or {}
        if not self._started:
            character, fed = self._character(segments, joints, n, None)
            self._seg_keys = {r: frozenset(ch) for r, ch in segments.items()}
            self._joint_keys = {r: frozenset(ch) for r, ch in joints.items()}
            self._start(fed, character)
        elif not self._same_channels(segments, joints):
            _, fed = self._character(segments, joints, n, self._reads)
            raise InputArrayError(f"channels differ from the first update's: expected "
                                  f"{_listing(self._fed)}, found {_listing(fed)}", key="update")
        if self._live:
            frame = self._frames.get(n) or self._frame(n)
            frame.fill(segments, joints)
            values = frame.signals(self.gravity if self.kinematic else None, self.quaternion == "xyzw")
            # Inputs are checked here, through the signals they feed (a NaN or an infinity
            # in a channel reaches its signal): once per update instead of once per channel.
            if values is None:
                self._blame(segments, joints, n)
        else:
            values = np.zeros((1, self.batch * n))
        return self._take(times, values)

    def step_inputs(self) -> StepInputs | None:
        """The arrays one step's inputs are kept in, to be written in place (single character).

        An engine that has its samples in arrays can write each step straight into
        these and call :meth:`update_inputs`, instead of building the mappings
        :meth:`update` takes: the same step, without building and copying them.
        Only the roles and channels the live measures read have rows; write all of
        them every step (the update normalises quaternions in place). Ask after the
        first :meth:`update` (which fixes the channels fed); the arrays stay the same
        for the monitor's life (also across :meth:`reset`).

        Returns
        -------
        StepInputs or None
            None before the first update, for a batch, when no measure is live, or
            when a joint's ``axis_world`` is fed (use :meth:`update` then).
        """
        if not (self._started and self.single and self._live):
            return None
        frame = self._frames.get(1) or self._frame(1)
        if frame.axis_world.shape[0]:
            return None
        return StepInputs(tuple(frame.acc_roles), frame.acc[:, 0], tuple(frame.quat_roles), frame.quat[:, :, 0],
                          tuple(frame.joint_roles), frame.force[:, :, 0])

    def update_inputs(self, t: float) -> list[Event]:
        """Take in the step at ``t`` (s) written into :meth:`step_inputs`' arrays.

        The same as :meth:`update` with those values (same checks of the time and
        of finite values; a side of a joint that was not fed is derived again).

        Returns
        -------
        list of Event
            As :meth:`update`.
        """
        frame = self._frames[1]
        for src, dst in frame.negate:
            np.negative(src, out=dst)
        values = frame.signals(self.gravity if self.kinematic else None, self.quaternion == "xyzw")
        if values is None:
            self._blame(*frame.inputs(), 1)
        return self._take(self._times(t), values)

    def _take(self, times: np.ndarray, values: np.ndarray) -> list[Event]:
        """Push one update's times (B, n) and signals (M, B * n) into the ring; its events."""
        n = times.shape[1]
        self._cache = None
        ring = self.ring
        for i in range(n):  # a block's steps, too, are taken in together while they may wait
            if self._fast and self._room >= 2:
                self._room -= 2  # (see :meth:`_reserve`)
            else:
                self._reserve()
            if self._fast and self._steady is not None:  # compiled: each step taken in at once
                self._step(times[:, i].copy() if n > 1 else times[:, 0],
                           np.ascontiguousarray(values[:, i::n]) if n > 1 else values)
                continue
            ring.push(times[:, i], values[:, i::n] if n > 1 else values)
            self._pending += 1
            if not self._fast or self._pending >= self._block:
                self._catch_up()
        return self._events(n)

    def _step(self, t: np.ndarray, values: np.ndarray) -> None:
        """Take in one step, times (B,) and signals (M, B), in the steady state, compiled
        (:class:`~injurycli.core.online.Steady`); note whether an event may have happened."""
        ring, w, steady = self.ring, self._windows, self._steady
        if self._pending:
            self._catch_up()
        if self._thresholds is None or self._thresholds[0] != (id(w), w.whole):
            self._maxima_quiet()  # the bounds of the levels not yet reached
        windowed, hics = self._thresholds[1]
        if ring.young or not steady.push(ring, t, values):
            ring.push(t, values)  # (numpy: a character's first samples, or the error)
        self._calm = self._loose = None
        reached = steady.windows(w, windowed)
        if reached == Steady.BROKEN:  # numpy finds where, and the general form takes over
            self._pending = 1
            self._catch_up()
            return
        quiet = not reached
        for (_, h), bound in zip(self._hics, hics):
            quiet = not steady.hic(h, bound) and quiet
        self._calm = quiet

    def _reserve(self) -> None:
        """Make room in the ring for the next sample, and note how long the room lasts.

        While the steps may wait (:attr:`_fast`) the oldest sample the maxima need moves
        back by at most one per step (the waiting steps) as the newest moves on by one,
        so the ring has room for ``(capacity - need) // 2`` more steps without a look.
        """
        ring = self.ring
        oldest = min(b.oldest() for b in self._banks) - self._pending
        ring.reserve(oldest)
        self._room = ring.capacity - (ring.last + 2 - oldest)
        # Steps wait in blocks of at most this many (the block's arrays stay small).
        self._block = min(32, (1 << 18) // (self.batch * (ring.capacity + 32)))

    def _settle(self) -> None:
        """Whether later steps may wait (:attr:`_fast`) and be taken in together, in a block.

        On uniform steps, once every window is full, the steps can wait until a result
        is asked for, an event may have happened (:meth:`_quiet` bounds what they
        could add) or a block of them is due; all signals must be of the measures'
        own kinds (never negative, which the bounds need).
        """
        w = self._windows
        self._fast = isinstance(w, UniformWindows) and w.settled and self._families_only
        self._room = 0
        self._calm = self._loose = None

    def _catch_up(self) -> None:
        """Let the running maxima take in the samples they have not taken in yet."""
        pending, self._pending = self._pending, 0
        if not pending:
            return
        r, w = self.ring, self._windows
        lo, hi = r.last - pending + 1, r.last
        self._calm = self._loose = None  # the maxima change
        if isinstance(w, UniformWindows):
            settled = w.settled
            w.push() if pending == 1 else w.push_block(lo, hi)
            if w.broken:  # a step off the uniform case: the general form, for good
                self._windows = self._banks[0] = g = w.general()
                for j in range(w.broken_at, hi + 1):
                    with r.as_of(j):
                        g.push()
                self._settle()
            elif w.settled != settled:
                self._settle()
        else:
            w.push()  # (never deferred)
        for _, h in self._hics:
            h.push_block(lo, hi)

    def _frame(self, n: int) -> Frame:
        """The buffers for updates of ``n`` steps (kept for the few block sizes used)."""
        if len(self._frames) >= 4:  # the one-step frame stays (:meth:`step_inputs` hands it out)
            self._frames = {k: f for k, f in self._frames.items() if k == 1}
        self._frames[n] = Frame(self._measures, self._first, self._reads, (self.batch, n), self.single,
                                self._compiled)
        return self._frames[n]

    def _same_channels(self, segments: Mapping[str, Mapping[str, Any]],
                       joints: Mapping[str, Mapping[str, Any]]) -> bool:
        """Whether the roles and channels are the first update's."""
        seg, jnt = self._seg_keys, self._joint_keys
        if segments.keys() != seg.keys() or joints.keys() != jnt.keys():
            return False
        return (all(ch.keys() == seg[r] for r, ch in segments.items())
                and all(ch.keys() == jnt[r] for r, ch in joints.items()))

    def _times(self, t: ArrayLike) -> np.ndarray:
        """Times as (B, n)."""
        if t.__class__ is float and math.isfinite(t):  # one step at one time: the usual case
            return np.full((self.batch, 1), t)
        arr = np.asarray(t, dtype=float)
        if self.single:
            arr = arr.reshape(1, -1) if arr.ndim <= 1 else arr
        elif arr.ndim == 0:
            arr = np.full((self.batch, 1), float(arr))
        elif arr.ndim == 1:
            arr = arr.reshape(self.batch, 1) if arr.shape == (self.batch,) else arr
        if arr.ndim != 2 or arr.shape[0] != self.batch or arr.shape[1] < 1:
            raise InputArrayError(f"wrong shape {np.shape(t)} for a batch of {self.batch}", key="time")
        if not np.all(np.isfinite(arr)):
            raise InputArrayError("not finite", key="time")
        if arr.shape[1] > 1 and (np.diff(arr, axis=1) <= 0).any():
            raise InputArrayError("not strictly increasing within the block", key="time")
        return arr

    def _rows(self, value: ArrayLike, width: int, n: int, key: str) -> np.ndarray:
        """One channel as (B * n, width), character-major."""
        arr = np.asarray(value, dtype=float)
        want = ((n, width) if n > 1 else (width,)) if self.single else \
            ((self.batch, n, width) if n > 1 else (self.batch, width))
        if arr.shape != want and not (arr.shape == (self.batch, n, width) or
                                      (self.single and arr.shape == (n, width))):
            raise InputArrayError(f"expected shape {want}, found {arr.shape}", key=key)
        arr = arr.reshape(self.batch * n, width)
        if self._checking and not np.all(np.isfinite(arr)):
            raise InputArrayError("not finite", key=key)
        return arr

    def _blame(self, segments: Mapping[str, Any], joints: Mapping[str, Any], n: int) -> None:
        """Raise the error naming the input channel that made a signal not finite."""
        self._checking = True
        try:
            self._character(segments, joints, n, self._reads)
        finally:
            self._checking = False
        raise InputArrayError("a measure's signal is not finite", key="update")

    def _character(self, segments: Mapping[str, Mapping[str, ArrayLike]],
                   joints: Mapping[str, Mapping[str, ArrayLike]], n: int,
                   reads: set[tuple[str, str]] | None) -> tuple[Character, frozenset[tuple[str, str]]]:
        """The block's arrays as a :class:`Character` (rows: character-major, then time).

        With ``reads``, only those (role, channel) pairs are converted.
        """
        def wanted(role: str, kind: str) -> bool:
            return reads is None or (role, kind) in reads

        fed = frozenset([(r, k) for r, ch in segments.items() for k in ch]
                        + [(r, k) for r, ch in joints.items() for k in ch])
        if reads is None or fed != self._fed:  # check the names once, and whenever they change
            for role, channels in segments.items():
                _known(role, self.segments, "segment")
                _channels(channels, SEGMENT_CHANNELS, f"segments.{role}")
            for role, channels in joints.items():
                _known(role, self.joints, "joint")
                _channels(channels, JOINT_CHANNELS, f"joints.{role}")
        segs: dict[str, SegmentArrays] = {}
        for role, (mass, axis) in self.segments.items():
            given = segments.get(role, {})
            out = SegmentArrays(mass=mass, long_axis=axis)
            if "acceleration" in given and wanted(role, "acceleration"):
                a = self._rows(given["acceleration"], 3, n, f"segments.{role}.acceleration")
                out.acceleration = a - self.gravity if self.kinematic else a
            if "orientation" in given and wanted(role, "orientation"):
                out.orientation = to_wxyz(self._rows(given["orientation"], 4, n,
                                                     f"segments.{role}.orientation"), self.quaternion)
            segs[role] = out
        jnts: dict[str, JointArrays] = {}
        for role, (axis, frame) in self.joints.items():
            given = joints.get(role, {}) if wanted(role, "joint") else {}
            fp, fc = (self._rows(given[k], 3, n, f"joints.{role}.{k}") if k in given else None
                      for k in ("force_on_parent", "force_on_child"))
            if fp is None and fc is None:
                continue
            assumed = "force_on_parent" if fp is None else "force_on_child" if fc is None else None
            j = JointArrays(-fc if fp is None else fp, -fp if fc is None else fc, assumed, axis, frame)
            if "axis_world" in given:
                key = f"joints.{role}.axis_world"
                j.axis_world = unit_rows(self._rows(given["axis_world"], 3, n, key), key)
            jnts[role] = j
        return Character(np.empty(0), segs, jnts), fed

    # -- results --

    def _current(self) -> tuple[np.ndarray, ...]:
        """(value, peak, window, short) arrays over all ids, (B, M...); kept until the next update."""
        if self._cache is not None:
            return self._cache
        self._catch_up()
        b, m = self.batch, len(self.ids)
        value, peak = np.full((b, m), np.nan), np.full((b, m), np.nan)
        window, short = np.full((b, m, 2), np.nan), np.zeros((b, m), dtype=bool)
        if not self._started:
            return value, peak, window, short
        live = self._windows.columns  # the windowed signals, in the order the windows keep them
        cols = self._cols[live]
        if cols.size:
            avg, t0, sh = self._windows.current()  # (K, B)
            w = self._length[live][:, None]
            hic = self._is_hic[live]  # a HIC among the windowed signals is the fixed form
            wide = np.where(hic[:, None], w * np.abs(avg) ** 2.5, avg) if hic.any() else avg
            peak[:, cols], window[:, cols, 0], window[:, cols, 1], short[:, cols] = wide.T, t0.T, (t0 + w).T, sh.T
        for live_k, h in self._hics:
            i = self._cols[live_k]
            peak[:, i], window[:, i, 0], window[:, i, 1] = h.current()
        value[:, self._cols] = peak[:, self._cols] / self._iarv
        self._cache = value, peak, window, short
        return self._cache

    def _regions(self, value: np.ndarray) -> np.ndarray:
        """The largest available measure of each region, (B, R); NaN where a region has none."""
        live = value[:, None, self._cols]
        out = np.max(np.where(self._member, live, -np.inf), axis=2)
        return np.where(out == -np.inf, np.nan, out)

    def state(self) -> MonitorState:
        """Every character's measures, regions and aggregates on its samples so far."""
        return self.state_later()()

    def state_later(self) -> Callable[[], MonitorState]:
        """:meth:`state` as of now, to be worked out when (and if) it is called.

        Only the running maxima are looked at now (the cost of a :meth:`state` less
        the regions, the aggregates and the record); later updates do not change
        what the returned function gives.
        """
        value, peak, window, short = self._current()  # (new arrays each update, never changed)
        if self._started:
            samples, time = self.ring.count(), self.ring.t_last.copy()
        else:
            samples, time = np.zeros(self.batch, dtype=np.int64), np.full(self.batch, np.nan)
        return lambda: self._state(value, peak, window, short, time, samples)

    def _state(self, value: np.ndarray, peak: np.ndarray, window: np.ndarray, short: np.ndarray,
               time: np.ndarray, samples: np.ndarray) -> MonitorState:
        live = sorted(self.ids.index(c.id) for c in self._live) if self._started else []
        by_region = self._regions(value) if self._started else np.full((self.batch, len(self.regions)), np.nan)
        regions = {r: by_region[:, k] for k, r in enumerate(self.regions)}
        aggs = {name: (fn(value[:, live]) if live else np.full(self.batch, np.nan))
                for name, fn in AGGREGATES.items()}
        state = MonitorState(self.ids, value, peak, window, short, regions, aggs, time, samples)
        if self.single:
            for name in ("value", "peak", "window", "short", "time", "samples"):
                setattr(state, name, getattr(state, name)[0])
            state.regions = {k: v[0] for k, v in regions.items()}
            state.aggregates = {k: v[0] for k, v in aggs.items()}
        return state

    def report(self, character: int = 0, *, file: str | None = None,
               schema: str | None = None) -> Report:
        """One character's scores as the :class:`Report` that :func:`injurycli.score_arrays` gives.

        Raises
        ------
        InjuryError
            Fewer than two samples since the character's (re)start.
        """
        if not self._started or self.ring.count()[character] < 2:
            raise InjuryError("needs at least 2 samples", key="time")
        value, peak, window, short = self._current()
        duration = float(self.ring.t_last[character] - self.ring.t_first[character])
        warnings: list[str] = []
        results = {}
        for i, c in enumerate(self.table):
            r = empty_result(c, catalogue.get(c.id).reduction)
            if c.id in self._reasons:
                r.why = self._reasons[c.id]
            else:
                if short[character, i]:
                    warnings.append(short_log_warning(c, duration))
                fill_result(r, c, float(peak[character, i]), tuple(window[character, i]))
                r.remarks = list(self._notes[c.id])
            results[c.id] = r
        return build_report(results, self.table, self.aggregate, warnings + self._warn_assumed,
                            file, schema)

    def _next_levels(self) -> None:
        """The lowest level not yet reached, per character and measure / region (+inf if none)."""
        self._thresholds = self._calm = self._loose = None
        self._next = tuple(np.where(crossed, np.inf, table[None]).min(axis=2)
                           for crossed, table in ((self._crossed_m, self._levels[0]),
                                                  (self._crossed_r, self._levels[1])))

    def _quiet(self, fresh: int) -> bool:
        """Whether surely no measure or region has reached a new level (checked on the
        running maxima against each one's lowest level not yet reached, as an integral,
        and on the ``fresh`` newest samples if they wait)."""
        if self._calm is None:  # the maxima and levels are as at the last look until a catch-up
            self._calm = self._maxima_quiet()
        return self._calm and (not self._pending or self._pending_quiet(fresh))

    def _maxima_quiet(self) -> bool:
        """Whether no running maximum has reached its bound (:meth:`_bounds`)."""
        w = self._windows
        if not isinstance(w, UniformWindows) or not w.settled:
            return False
        key = (id(w), w.whole)  # the order of the windowed signals is fixed once whole is known
        if self._thresholds is None or self._thresholds[0] != key:
            self._thresholds = (key, self._bounds(w.columns))
        windowed, hics = self._thresholds[1]
        if (w.best_e >= windowed).any() or (w.best_s >= windowed).any():
            return False
        return not any((h.best >= bound).any() for (_, h), bound in zip(self._hics, hics))

    def _pending_quiet(self, fresh: int) -> bool:
        """Whether the ``fresh`` newest samples, not yet taken in, surely add no window reaching a level.

        Signals are never negative here, so a window's integral is at most the integral
        since the earliest sample any window of the newest sample starts in, and a HIC
        window's at most that integral times its largest sample to the power 1.5. Those
        earliest samples only move on with later samples, so the bounds of one sample
        hold for the next ones too, looser: checked first, as two comparisons
        (:meth:`_loose_bounds`), and only where they fail, exactly (one sample; a block
        of them is taken in instead).
        """
        r = self.ring
        if self._loose is not None:
            ceiling, largest = self._loose
            if fresh == 1:
                top = r.v_last
            else:  # integrals only grow: the newest's bounds the block's; its largest values
                lo = (r.last + 1 - fresh) % r.capacity
                top = r.v[lo:lo + fresh].max(axis=0)
            if not ((r.c_last >= ceiling).any() or (top > largest).any()):
                return True
        if fresh > 1:
            return False
        w, (windowed, hics) = self._windows, self._thresholds[1]
        j, cap = r.last, r.capacity
        slot = ((j - 1 - w.lag) % cap)[None]
        if (r.c_last[w.columns] - w._rows(r.c, slot, w.columns[:, None])[0] >= windowed).any():
            return False
        for (k, h), bound in zip(self._hics, hics):
            lags = j - int(h.first.min())
            lo = (j - lags) % cap
            largest = r.v[lo:lo + lags + 1, k].max(axis=0)
            integral = r.c_last[k] - r.c[h.first % cap, k, h.rows]
            if (largest ** 1.5 * integral >= bound).any():
                return False
        self._loose = self._loose_bounds(w, windowed, hics)
        return True

    def _loose_bounds(self, w: UniformWindows, windowed: np.ndarray,
                      hics: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Bounds for every sample after the newest: (ceiling, largest), (M, B) each.

        A later sample surely adds no window reaching a level while its integral is below
        ``ceiling`` and its value at most ``largest`` (+inf where a signal has no bound).
        """
        r = self.ring
        j, cap = r.last, r.capacity
        ceiling = np.full(r.c_last.shape, np.inf)
        largest = np.full(r.c_last.shape, np.inf)
        slot = ((j - w.lag) % cap)[None]  # the earliest start of any later sample's window
        ceiling[w.columns] = w._rows(r.c, slot, w.columns[:, None])[0] + windowed
        for (k, h), bound in zip(self._hics, hics):
            lo = int(h.first.min())
            top = r.v[lo % cap:lo % cap + j - lo + 1, k].max(axis=0)
            base = r.c[h.first % cap, k, h.rows]
            with np.errstate(all="ignore"):
                # A HIC window is at most largest ** 1.5 * (c - base): the values may grow by
                # room ** (2/3) and the integral by room, room the square root of how far below
                # its bound the samples so far are (at least 1: never below what was seen).
                spent = top ** 1.5 * (r.c_last[k] - base)
                room = np.where(spent > 0, np.sqrt(np.maximum(bound / spent, 1.0)), 1.0)
                top = np.where(bound == np.inf, np.inf, top * room ** (2.0 / 3.0))
                ceiling[k] = np.where(bound == np.inf, np.inf, base + bound / top ** 1.5)
            largest[k] = top
        return ceiling, largest

    def _bounds(self, columns: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """The running maxima (window integrals, HICs) at which a new level may be reached."""
        cols, regions = self._cols, self._region_of
        # The lowest level a measure or its region has yet to reach, in IARVs, (B, K).
        level = np.minimum(self._next[0][:, cols], self._next[1][:, regions])
        peak = level * self._iarv  # in the measure's unit
        length = self._length
        with np.errstate(all="ignore"):
            # Fixed HIC: w * mean ** 2.5 >= peak where the integral >= w * (peak / w) ** 0.4.
            integral = np.where(self._is_hic, length * (peak / length) ** 0.4, peak * length)
            bound = np.where(level > 0, integral * (1.0 - 1e-9), -np.inf)  # rounding slack
        hics = [np.where(level[:, k] > 0, peak[:, k] * (1.0 - 1e-9), -np.inf) for k, _ in self._hics]
        return np.ascontiguousarray(bound[:, columns].T), hics

    def _events(self, fresh: int) -> list[Event]:
        """The events of an update that took in ``fresh`` samples."""
        if self._quiet(fresh):
            return []
        if self._pending:  # the bound on the waiting steps was not enough: take them in, look again
            self._catch_up()
            if self._quiet(fresh):
                return []
        value = self._current()[0]
        by_region = self._regions(value)
        if not ((value >= self._next[0]).any() or (by_region >= self._next[1]).any()):
            return []
        levels = self._levels
        events: list[Event] = []
        for kind, names, vals, crossed, table in (
                ("measure", self.ids, value, self._crossed_m, levels[0]),
                ("region", self.regions, by_region, self._crossed_r, levels[1])):
            hit = (vals[:, :, None] >= table[None, :, :]) & ~crossed
            if not hit.any():
                continue
            crossed |= hit
            for b, i, k in zip(*np.nonzero(hit)):
                events.append(Event(int(b), kind, names[i], float(table[i, k]), float(vals[b, i]),
                                    float(self.ring.t_last[b])))
        self._next_levels()
        if self.on_event is not None:
            for e in events:
                self.on_event(e)
        return events


def _reads(measure: Measure, character: Character) -> set[tuple[str, str]]:
    """The (role, channel) pairs a measure whose needs ``character`` meets reads."""
    needs = measure.needs
    out = {(role, "acceleration") for role in needs.acceleration}
    out |= {(role, "orientation") for role in needs.orientation}
    out |= {(role, "joint") for role in needs.joints + needs.joint_axis}
    for role in needs.joint_axis:
        joint = character.joints[role]
        if joint.axis_world is None:
            out.add((axis_frame_segment(role, joint.axis_frame), "orientation"))
    return out


def _levels(levels: Levels, ids: Sequence[str], regions: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Levels as two (M, L) and (R, L) tables, padded with +inf (never reached)."""
    names = list(ids) + list(regions)
    if levels is None:
        per = {k: [] for k in names}
    elif isinstance(levels, Mapping):
        unknown = [k for k in levels if k not in names]
        if unknown:
            raise InputArrayError(f"unknown measure or region {unknown[0]!r}", key="levels")
        per = {k: list(np.atleast_1d(levels.get(k, []))) for k in names}
    else:
        per = {k: list(np.atleast_1d(levels)) for k in names}
    width = max(1, max(len(v) for v in per.values()))
    table = np.full((len(names), width), np.inf)
    for i, k in enumerate(names):
        table[i, :len(per[k])] = per[k]
    if not np.all(np.isfinite(table) | (table == np.inf)):
        raise InputArrayError("levels must be finite numbers", key="levels")
    return table[:len(ids)], table[len(ids):]


def _known(role: str, declared: Mapping[str, Any], kind: str) -> None:
    if role not in declared:
        raise InputArrayError(f"not declared when the monitor was made (declared: "
                              f"{', '.join(declared) or 'none'})", key=f"{kind}s.{role}")


def _channels(channels: Mapping[str, Any], known: Iterable[str], key: str) -> list[str]:
    names = list(channels)
    for name in names:
        if name not in known:
            raise InputArrayError(f"unknown channel {name!r} (known: {', '.join(known)})", key=key)
    return names


def _listing(fed: Iterable[tuple[str, str]]) -> str:
    return ", ".join(f"{r}.{k}" for r, k in sorted(fed)) or "nothing"
