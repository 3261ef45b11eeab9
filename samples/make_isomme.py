"""Write the bundled ISO-MME-style sample: a synthetic frontal sled test of a Hybrid III 50M.

Run from the repository root::

    python samples/make_isomme.py

The pulses are made up for the sample (not copied from any test): head, chest and pelvis
acceleration, upper-neck forces and moment, at 10 kHz from -20 ms to 150 ms, with a little
seeded sensor noise so that filtering has something to do. The head's resultant is close
to an 80 g / 10 ms half-sine, whose HIC15 is about 237. ``injury-score
--schema iso-mme-hybrid3 samples/iso-mme/SLED01`` scores it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from injurycli.files.readers.isomme import write_isomme

HERE = Path(__file__).resolve().parent
STEP = 1e-4
FIRST = -0.020
N = 1701


def pulse(t: np.ndarray, peak: float, start: float, length: float, shape: str = "sine") -> np.ndarray:
    phase = np.clip((t - start) / length, 0.0, 1.0)
    inside = (t >= start) & (t <= start + length)
    base = np.sin(np.pi * phase) if shape == "sine" else 0.5 - 0.5 * np.cos(2 * np.pi * phase)
    return np.where(inside, peak * base, 0.0)


def channels() -> dict[str, dict]:
    t = FIRST + STEP * np.arange(N)
    rng = np.random.default_rng(13499)
    noise = lambda scale: rng.normal(0.0, scale, N)  # noqa: E731
    out: dict[str, dict] = {}

    def add(code: str, name: str, unit: str, cfc: int, values: np.ndarray) -> None:
        out[code] = {"name": name, "Unit": unit, "Channel frequency class": "NOVALUE",
                     "Reference channel": "implicit", "Comments": f"sample; J211 class {cfc}",
                     "values": values}

    add("11HEAD0000H3ACXP", "Head acceleration X", "g", 1000, -pulse(t, 80.0, 0.060, 0.010) + noise(0.8))
    add("11HEAD0000H3ACYP", "Head acceleration Y", "g", 1000, noise(0.8))
    add("11HEAD0000H3ACZP", "Head acceleration Z", "g", 1000, pulse(t, 6.0, 0.058, 0.014) + noise(0.8))
    add("11CHST0000H3ACXP", "Chest acceleration X", "g", 180, -pulse(t, 42.0, 0.030, 0.050, "haversine")
        + noise(1.0))
    add("11CHST0000H3ACYP", "Chest acceleration Y", "g", 180, noise(1.0))
    add("11CHST0000H3ACZP", "Chest acceleration Z", "g", 180, noise(1.0))
    add("11PELV0000H3ACXP", "Pelvis acceleration X", "g", 1000, -pulse(t, 38.0, 0.025, 0.045, "haversine")
        + noise(1.0))
    add("11PELV0000H3ACYP", "Pelvis acceleration Y", "g", 1000, noise(1.0))
    add("11PELV0000H3ACZP", "Pelvis acceleration Z", "g", 1000, noise(1.0))
    add("11NECKUP00H3FOXP", "Upper neck force X", "N", 1000, pulse(t, 900.0, 0.050, 0.040) + noise(10))
    add("11NECKUP00H3FOZP", "Upper neck force Z", "N", 1000, pulse(t, 2200.0, 0.055, 0.035) + noise(10))
    add("11NECKUP00H3MOYP", "Upper neck moment Y", "Nm", 600, pulse(t, 35.0, 0.050, 0.040) + noise(0.5))
    return out


def main() -> None:
    mme = write_isomme(HERE / "iso-mme" / "SLED01", "SLED01", channels(), first=FIRST, step=STEP,
                       meta={"Laboratory name": "injurycli (synthetic sample)",
                             "Type of the test": "Sled", "Number of test objects": 1,
                             "Name of test object 1": "Hybrid III 50th male, driver",
                             "Velocity test object 1": "15.6 m/s"})
    print(mme)


if __name__ == "__main__":
    main()
