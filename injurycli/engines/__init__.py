"""Recorders that log a running simulation in the layout of SPEC §7.

Each engine's recorder lives in its own module (``injurycli.engines.mujoco``,
``injurycli.engines.pybullet``)
and imports its engine only when used, so importing this package needs no
engine.
"""
