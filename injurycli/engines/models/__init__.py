"""Engine models shipped with injurycli.

``dm_control/humanoid_CMU.xml`` is dm_control's CMU humanoid (Apache-2.0, see
``dm_control/NOTICE``), the character that ``schemas/cmu-humanoid.yaml``
describes. It is bundled rather than read from an installed dm-control, whose
mujoco pin and dependency tree are far heavier than the four XML files.

Importing this module does not import mujoco.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from injurycli.core.errors import InjuryError, MissingDependencyError

MODELS_DIR = Path(__file__).resolve().parent
"""The directory holding the bundled models."""

CMU_HUMANOID_XML = MODELS_DIR / "dm_control" / "humanoid_CMU.xml"
"""Path of the bundled ``humanoid_CMU.xml`` (its includes sit next to it)."""


def load_cmu_humanoid(path: str | os.PathLike[str] | None = None) -> Any:
    """Compile the bundled CMU humanoid (or a variant of it).

    Parameters
    ----------
    path : str or path, optional
        An MJCF file to compile instead of the bundled ``humanoid_CMU.xml``.

    Returns
    -------
    mujoco.MjModel
        The compiled model (32 bodies including the world, for the bundled one).

    Raises
    ------
    MissingDependencyError
        If mujoco is not installed.
    InjuryError
        If ``path`` does not compile, naming the file.
    """
    try:
        import mujoco
    except ImportError:
        raise MissingDependencyError("mujoco", "mujoco", "Loading the CMU humanoid") from None
    source = str(CMU_HUMANOID_XML if path is None else path)
    try:
        return mujoco.MjModel.from_xml_path(source)
    except ValueError as exc:
        raise InjuryError(f"not a MuJoCo model: {str(exc).splitlines()[0]}", file=source) from None
