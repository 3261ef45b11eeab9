"""Compiled loops for the numerical kernels, where numba (the ``fast`` extra) is installed.

A kernel that numpy can only do in several passes over its inputs (convert, then check,
then scale; integrate, then difference, then take the maximum) can be one loop when it is
compiled. Such a kernel is kept in two forms: its numpy expression, the reference, which
every install has; and a plain Python loop, decorated with :func:`kernel`, which numba
compiles the first time it is wanted. The loop does the same IEEE operations in the same
order as the reference (numba is run without ``fastmath``, so nothing is reassociated or
contracted into fused multiply-adds): results are identical bit for bit, and the tests
compare the two forms on every kernel.

Importing numba costs about 0.4 s and loading a cached kernel a few ms, so a kernel is
compiled and used only where the work is large enough to repay it (:func:`worth`), or
repays it whatever its size (:func:`wanted`: a monitor's steps); a command scoring one small
log never imports numba. The environment variable
``INJURYCLI_JIT`` overrides the choice: ``0`` never compiles, ``1`` compiles whatever the
size (how the tests run each kernel both ways), unset or ``auto`` decides by size.
Compiled kernels release the GIL, so the streamed scorer's threads run them at once.

Examples
--------
>>> import numpy as np
>>> @kernel
... def _total(a):
...     s = a[0]  # as numpy.cumsum: the first sum is the first value itself
...     for i in range(1, a.size):
...         s += a[i]
...     return s
>>> def total(a):
...     loop = _total.compiled(a.size)
...     return float(np.cumsum(a)[-1]) if loop is None else float(loop(a))
>>> total(np.array([1.0, 2.0, 3.5]))
6.5
"""

from __future__ import annotations

import os
import threading
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any, Callable, Iterator

MIN_VALUES = 1 << 25
"""A kernel over this many values is work enough to repay loading numba by itself (auto mode).

Loading numba and the first compiled kernel costs about 0.6 s in a process with its disk
cache warm (the first run after an install or an upgrade also compiles each kernel, some
seconds each, once); a value costs a numpy form about 20 ns, a compiled loop a few. So one
score of a log of about 2,000,000 samples (17 measures) loads numba; a 4 s log at 10 kHz
does not, and neither does a bundled sample. A kernel whose numpy form costs much more per
value than that (parsing a CSV cell) weighs its values accordingly."""

LOAD_AFTER = 1 << 28
"""Values already run by numpy forms in this process (auto mode) after which numba is loaded
for the kernels still to come: many calls each too small to repay the load (an optimiser
scoring 4 s rollouts one by one) repay it together. Loading then costs at most about what
was spent so far, so such a loop runs at worst about twice as slow as the better choice
made in hindsight, and at full speed after that."""

MIN_LOADED = 1 << 15
"""Once numba is loaded (by work that repaid it), a kernel runs compiled from this many values:
what is left to repay is the kernel's own load from the disk cache, 5-15 ms once per process
(auto mode). A 4 s log at 10 kHz scored once numba is loaded has its row lengths
(40,000 x 4 values) compiled too."""

OPTIONS = {"nogil": True, "cache": True, "fastmath": False, "error_model": "numpy"}
"""How every kernel is compiled: without the GIL, cached on disk, strict IEEE arithmetic,
and numpy's rules for division by zero (inf or nan, never an exception)."""

_lock = threading.Lock()
_parts: ContextVar[float] = ContextVar("injurycli_jit_parts", default=1.0)
_numba: Any = None
_missing = False
_spent = 0
"""Values run by numpy forms in auto mode before numba was loaded (see :data:`LOAD_AFTER`)."""


def mode() -> str:
    """``"never"``, ``"always"`` or ``"auto"``, from ``INJURYCLI_JIT`` (read at each call)."""
    value = os.environ.get("INJURYCLI_JIT", "auto").strip().lower()
    return {"0": "never", "1": "always"}.get(value, "auto")


def available() -> bool:
    """Whether numba can be imported (it is then imported, once, here)."""
    global _numba, _missing
    if _numba is not None:
        return True
    if _missing:
        return False
    with _lock:
        if _numba is None and not _missing:
            try:
                import numba
            except ImportError:
                _missing = True
            else:
                _numba = numba
    return _numba is not None


def worth(values: int) -> bool:
    """Whether a kernel over ``values`` values should run compiled.

    False whatever the size when ``INJURYCLI_JIT=0`` or numba is not installed; true
    whatever the size with ``INJURYCLI_JIT=1``; otherwise (auto) true from :data:`MIN_VALUES`,
    or from :data:`MIN_LOADED` once numba is loaded, which happens at the first kernel of
    :data:`MIN_VALUES` or once :data:`LOAD_AFTER` values have been run by numpy forms.
    """
    global _spent
    m = mode()
    if m == "never":
        return False
    if m == "always" or values >= MIN_VALUES:
        return available()
    if _numba is None and not _missing:
        _spent += values  # unlocked: an estimate, off by at most the values of racing calls
        if _spent < LOAD_AFTER:
            return False
    return values >= MIN_LOADED and available()


def wanted() -> bool:
    """Whether work that repays loading numba whatever its size runs compiled: false when
    ``INJURYCLI_JIT=0`` or numba is not installed, else true (numba is then loaded). For work
    whose size says nothing of its cost when it starts: a :class:`~injurycli.core.monitor.Monitor`
    takes a game's many steps, each a short loop, for as long as the game runs. It is what
    :func:`worth` says of a kernel over :data:`MIN_VALUES` values, in every mode."""
    return mode() != "never" and available()


@contextmanager
def parts(count: float) -> Iterator[None]:
    """Kernels called within (in this context: a thread started in a copy of it too) each run
    over one of ``count`` like parts of a larger whole, a chunk of a log scored in chunks: each
    decides whether it is :func:`worth` compiling by the values it would have over the whole
    (``values * count``), as if the log were scored in memory."""
    token = _parts.set(max(1.0, float(count)))
    try:
        yield
    finally:
        _parts.reset(token)


class Kernel:
    """A loop compiled by numba on first use; see :func:`kernel`."""

    def __init__(self, fn: Callable[..., Any], options: dict[str, Any]) -> None:
        self.fn = fn
        self.options = options
        self._compiled: Any = None
        self.__doc__ = fn.__doc__
        self.__name__ = fn.__name__

    def compiled(self, values: int) -> Callable[..., Any] | None:
        """The compiled loop if a kernel over ``values`` values is :func:`worth` it, else None
        (the caller then runs its numpy reference); within :func:`parts`, ``values`` are
        those of one part."""
        return self.loop() if worth(int(values * _parts.get())) else None

    def loop(self) -> Callable[..., Any]:
        """The compiled loop, compiled on the first call, for a caller that has found it
        :func:`wanted` (or :func:`worth` it): numba is loaded."""
        assert _numba is not None, "numba is not loaded: ask jit.wanted() or jit.worth() first"
        if self._compiled is None:
            with _lock:
                if self._compiled is None:
                    self._compiled = _numba.njit(**self.options)(self.fn)
        return self._compiled


def kernel(fn: Callable[..., Any] | None = None, **options: Any) -> Any:
    """Mark a plain-Python loop as a kernel numba compiles when it is wanted.

    Use as ``@kernel`` or ``@kernel(parallel=True)``; ``options`` add to or override
    :data:`OPTIONS`. The loop itself is never run by the interpreter in production
    (it would be far slower than the numpy reference); ``Kernel.fn`` is still callable
    for tests.
    """
    def wrap(f: Callable[..., Any]) -> Kernel:
        return Kernel(f, {**OPTIONS, **options})

    return wrap if fn is None else wrap(fn)
