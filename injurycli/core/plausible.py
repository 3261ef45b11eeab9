"""Physical plausibility bounds on a log's values (the criteria data's ``[plausibility]``).

A finite but absurd value (an acceleration of 1e200 m/s², a unit error of 10^9) would
make resultants and the HIC overflow, or pass as a real injury score. Values past a
bound are rejected before anything is computed, naming the first bad sample. Pure numpy.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from injurycli.core.checks import at
from injurycli.core.errors import InputArrayError

UNITS = {"acceleration": "m/s²", "force": "N", "mass": "kg", "time": "s", "moment": "N·m",
         "angular_velocity": "rad/s"}


@lru_cache(maxsize=1)
def bounds() -> dict[str, float]:
    """The largest plausible magnitude of each quantity, in SI, from the criteria data.

    Examples
    --------
    >>> bounds()["acceleration"], bounds()["force"]
    (10000000.0, 1000000000.0)
    """
    from injurycli.core.packaged import data_toml

    return {k: float(v) for k, v in data_toml("criteria.toml")["plausibility"].items()}


def check_plausible(values: np.ndarray, quantity: str, *, time: np.ndarray | None = None,
                    key: str | None = None, offset: int = 0) -> None:
    """Raise if any value's magnitude is past the bound for ``quantity``.

    Parameters
    ----------
    values : (N,) or (N, k) float, SI
        Finite values (axis 0 is time).
    quantity : {"acceleration", "force", "mass", "time"}
    time : (N,) float, s, optional
        To name the first bad sample's time.
    key : str, optional
        The channel, for the message.
    offset : int
        The log's index of ``values[0]`` (a chunk of a streamed log), for the message.

    Raises
    ------
    InputArrayError
        Naming the value, the bound and the first bad sample.

    Examples
    --------
    >>> t = np.array([0.0, 0.001])
    >>> check_plausible(np.array([[0, 0, 9.8], [0, 3e9, 0]]), "acceleration", time=t,
    ...                 key="bodies/head/acceleration")
    Traceback (most recent call last):
    ...
    injurycli.core.errors.InputArrayError: bodies/head/acceleration: implausible acceleration 3e+09 m/s² at sample 1 (t = 0.001 s): beyond the bound of 1e+07 m/s² (criteria data, [plausibility])
    """
    limit = bounds()[quantity]
    arr = np.asarray(values, dtype=float)
    if arr.size == 0 or (arr.max() <= limit and arr.min() >= -limit):  # no |value| past it (no temporaries)
        return
    if not np.any(np.abs(arr) > limit):
        return
    flat = np.abs(arr).reshape(arr.shape[0], -1) if arr.ndim else np.abs(arr).reshape(1, 1)
    i = int(np.flatnonzero(np.any(flat > limit, axis=1))[0])
    row = arr.reshape(flat.shape)[i]
    value = float(row[np.argmax(np.abs(row))])
    where = ""
    if arr.ndim:
        where = f" at {at(time, i, offset)}"
    unit = UNITS[quantity]
    raise InputArrayError(f"implausible {quantity} {value:.6g} {unit}{where}: beyond the bound of "
                          f"{limit:g} {unit} (criteria data, [plausibility])", key=key)
