"""Physical constants and unit conversion to SI.

Inside injurycli everything is SI (s, m/s², N, kg, N·m, rad/s); measures are reported in g
(standard gravity) and kN. A schema's ``units`` name these units; the boundary
(:class:`injurycli.core.character.CharacterCheck`) converts with the factors of :data:`UNITS`.
"""

from __future__ import annotations

STANDARD_GRAVITY = 9.80665
"""Standard gravity in m/s², used to express accelerations in g."""

LBF = 4.4482216152605
"""One pound-force in newtons."""

LB = 0.45359237
"""One pound (mass) in kilograms."""

DEGREE = 0.017453292519943295
"""One degree in radians (pi / 180)."""

UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3},
    "acceleration": {"m/s^2": 1.0, "mm/s^2": 1e-3, "g": STANDARD_GRAVITY},
    "force": {"N": 1.0, "kN": 1e3, "lbf": LBF},
    "mass": {"kg": 1.0, "g": 1e-3, "lb": LB},
    "moment": {"N*m": 1.0, "N*mm": 1e-3, "kN*m": 1e3},
    "angular_velocity": {"rad/s": 1.0, "deg/s": DEGREE},
}
"""For each quantity, the known unit names and the factor that converts to SI."""


def parse_quantity(value: object, quantity: str, default_unit: str) -> float:
    """A number in ``default_unit``, or a string ``"<number> <unit>"``, as SI.

    Parameters
    ----------
    value : int, float or str
        ``36`` (taken in ``default_unit``) or ``"36 ms"``.
    quantity : str
        A key of :data:`UNITS` (``"time"``, ``"force"``...).
    default_unit : str
        The unit of a bare number.

    Raises
    ------
    ValueError
        With a message saying what was expected and found.

    Examples
    --------
    >>> parse_quantity(36, "time", "ms"), parse_quantity("0.5 s", "time", "ms")
    (0.036, 0.5)
    """
    if isinstance(value, bool):
        raise ValueError(f"must be a number or '<number> <unit>', found {value!r}")
    if isinstance(value, (int, float)):
        number, unit = float(value), default_unit
    elif isinstance(value, str):
        text, _, unit = value.strip().partition(" ")
        unit = unit.strip()
        try:
            number = float(text)
        except ValueError:
            raise ValueError(f"must be a number or '<number> <unit>', found {value!r}") from None
        if unit not in UNITS[quantity]:
            raise ValueError(f"unknown {quantity} unit {unit!r} in {value!r} (known: {', '.join(UNITS[quantity])})")
    else:
        raise ValueError(f"must be a number or '<number> <unit>', found {value!r}")
    factor = UNITS[quantity][unit]
    return number / (1.0 / factor) if factor < 1 else number * factor  # 36 ms -> 0.036, not 0.036000000000000004
