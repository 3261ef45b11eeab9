"""Recorders that log a running simulation in the canonical layout (README, "Logs").

Each engine's recorder lives in its own module and imports its engine only when used, so
importing this package needs no engine. Every recorder implements the protocol of
:mod:`injurycli.engines.recorder`; a new one is one module and one line in
:data:`RECORDERS`.
"""

RECORDERS: dict[str, str] = {
    "mujoco": "injurycli.engines.mujoco:MujocoRecorder",
    "pybullet": "injurycli.engines.pybullet:PyBulletRecorder",
}
"""The recorders, by engine: name -> ``module:class`` of a
:class:`~injurycli.engines.recorder.Recorder` subclass (the protocol tests run on each)."""
