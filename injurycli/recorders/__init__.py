"""Former home of the recorders, kept so that earlier import paths still work.

The recorders live in :mod:`injurycli.engines`; ``injurycli.recorders.mujoco`` and
``injurycli.recorders.pybullet`` re-export them.
"""
