"""Why a measure is not available, and remarks on one that is: values, not prose.

A :class:`Reason` (unavailability) or a :class:`Note` (a remark on an available
measure) carries a ``code`` and the fields its message needs. Code decides on
the code and the fields; the text is rendered only where people read it (the
report's JSON, the table), by :meth:`Reason.message` / :meth:`Note.message`.

Codes (docs/model.md §10):

====================  ========================================================
``missing-segment``   the character has no segment ``role``
``missing-joint``     the character has no joint ``role``
``no-acceleration``   segment ``role`` has no acceleration
``no-orientation``    segment ``role`` has no orientation
``no-mass``           segment ``role`` has no mass
``no-long-axis``      segment ``role`` has no long axis
``no-angular-velocity`` segment ``role`` has no angular velocity
``no-moment``         joint ``role`` has no moments
``disabled``          the measure is disabled in the criteria
``one-sided-joint``   (note) joint ``role`` had one force side; the other assumed
``coarse-sampling``   (note) the longest step is more than half the window
``filtered``          (note) the inputs were filtered with CFC ``cfc``
``not-filtered``      (note) the sampling is too coarse to filter with CFC ``cfc``
``peak-support``      (note) how many samples the peak window holds and carry it
``peak-artefact``     (note) the peak is held up by one or two samples
``undersampled``      (note) sampled below 10 x the measure's channel class
====================  ========================================================
"""

from __future__ import annotations

from typing import Literal

from injurycli.core.records import record

Source = Literal["schema", "log"]

_REASONS = {
    "missing-segment": "no segment {role} in {where}",
    "missing-joint": "no joint {role} in {where}",
    "no-acceleration": "no acceleration for segment {role}",
    "no-orientation": "no orientation for segment {role}",
    "no-mass": "no mass for segment {role}",
    "no-long-axis": "no long axis for segment {role}",
    "no-angular-velocity": "no angular velocity for segment {role}",
    "no-moment": "no moments for joint {role}",
    "disabled": "disabled in criteria",
}

_NOTES = {
    "one-sided-joint": "joint {role}: no {side}; assumed -{other} (Newton's third law)",
    "coarse-sampling": "sampled coarsely: longest step {max_step:.6g} s is more than half "
                       "the {window:g} s window",
    "filtered": "inputs filtered with CFC {cfc:g} (SAE J211-1)",
    "not-filtered": "not filtered: the sampling is too coarse for CFC {cfc:g}",
    "peak-support": "peak window holds {samples} samples; {held} carry half of it, the largest {share:.0%}",
    "peak-artefact": "peak held up by {held} of its {samples} samples (the largest carries {share:.0%}): "
                     "likely a rigid contact or a coarse step; try compliant contacts, a smaller step "
                     "or --filter j211",
    "undersampled": "sampled at {rate:.6g} Hz, below the {need:.6g} Hz (10 x CFC {cfc:g}) SAE J211-1 asks for",
}

_WHERE = {"schema": "schema", "log": "the log"}


@record(frozen=True)
class Reason:
    """Why a measure is not available.

    Attributes
    ----------
    code : str
        One of the codes of this module (or a code a registered measure uses).
    role : str or None
        The segment or joint role concerned.
    where : {"schema", "log"}
        For ``missing-*``: whether the schema does not map the role or the log
        lacks it although the schema maps it.
    axis_of : str or None
        Set when the segment is needed to rotate that joint's axis into the world.

    Examples
    --------
    >>> Reason("missing-segment", "head").message()
    'no segment head in schema'
    >>> Reason("no-orientation", "head", axis_of="neck").message()
    'no orientation for segment head (needed to rotate the neck axis)'
    """

    code: str
    role: str | None = None
    where: Source = "schema"
    axis_of: str | None = None

    def message(self) -> str:
        """The reason as people read it."""
        text = _REASONS.get(self.code, self.code).format(role=self.role, where=_WHERE[self.where])
        if self.axis_of is not None:
            text += f" (needed to rotate the {self.axis_of} axis)"
        return text


DISABLED = Reason("disabled")
"""The reason of a measure disabled in the criteria."""


@record(frozen=True)
class Note:
    """A remark on an available measure (or, rendered, a report warning).

    Attributes
    ----------
    code : str
        ``"one-sided-joint"`` or ``"coarse-sampling"``.
    role : str or None
        The joint concerned (``one-sided-joint``).
    side : str or None
        The missing force side, ``"force_on_parent"`` or ``"force_on_child"``.
    max_step, window : float or None, s
        The longest sampling step and the measure's window (``coarse-sampling``).
    cfc : float or None, Hz
        The channel frequency class (``filtered``, ``not-filtered``, ``undersampled``).
    samples, held, share : int, int, float or None
        The peak window's samples, how few carry half of it, the largest one's part
        (``peak-support``, ``peak-artefact``).
    rate : float or None, Hz
        The sampling rate (``undersampled``).

    Examples
    --------
    >>> Note("one-sided-joint", "neck", side="force_on_parent").message()
    "joint neck: no force_on_parent; assumed -force_on_child (Newton's third law)"
    >>> Note("coarse-sampling", max_step=0.002, window=0.003).message()
    'sampled coarsely: longest step 0.002 s is more than half the 0.003 s window'
    """

    code: str
    role: str | None = None
    side: str | None = None
    max_step: float | None = None
    window: float | None = None
    cfc: float | None = None
    samples: int | None = None
    held: int | None = None
    share: float | None = None
    rate: float | None = None

    def message(self) -> str:
        """The note as people read it."""
        other = "force_on_child" if self.side == "force_on_parent" else "force_on_parent"
        need = None if self.cfc is None else 10 * self.cfc
        return _NOTES.get(self.code, self.code).format(
            role=self.role, side=self.side, other=other, max_step=self.max_step, window=self.window,
            cfc=self.cfc, samples=self.samples, held=self.held, share=self.share, rate=self.rate, need=need)
