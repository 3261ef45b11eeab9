"""Engine models shipped with injurycli.

``dm_control/humanoid_CMU.xml`` is dm_control's CMU humanoid (Apache-2.0, see
``dm_control/NOTICE``), the character that ``schemas/cmu-humanoid.yaml``
describes. It is bundled rather than read from an installed dm-control, whose
mujoco pin and dependency tree are far heavier than the four XML files.

Importing this module does not import mujoco.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from injurycli.core.errors import MissingDependencyError

MODELS_DIR = Path(__file__).resolve().parent
"""The directory holding the bundled models."""

CMU_HUMANOID_XML = MODELS_DIR / "dm_control" / "humanoid_CMU.xml"
"""Path of the bundled ``humanoid_CMU.xml`` (its includes sit next to it)."""


def load_cmu_humanoid() -> Any:
    """Compile the bundled CMU humanoid.

    Returns
    -------
    mujoco.MjModel
        The compiled model (32 bodies including the world).

    Raises
    ------
    MissingDependencyError
        If mujoco is not installed.
    """
    try:
        import mujoco
    except ImportError:
        raise MissingDependencyError("mujoco", "mujoco", "Loading the CMU humanoid") from None
    return mujoco.MjModel.from_xml_path(str(CMU_HUMANOID_XML))
