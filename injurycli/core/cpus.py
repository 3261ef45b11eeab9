"""The cores this process may run on: how many worker processes score logs by default
(``injury-score -j``, the study) and how many threads score a batch of rollouts
(:func:`injurycli.core.batch.score_batch`)."""

from __future__ import annotations

import os


def cores() -> int:
    """The number of cores this process may run on (``os.sched_getaffinity``; elsewhere
    ``os.cpu_count``), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)
