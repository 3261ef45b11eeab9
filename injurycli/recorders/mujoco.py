"""Alias of :mod:`injurycli.engines.mujoco`, kept for earlier import paths."""

from injurycli.engines import mujoco as _module

def __getattr__(name: str):
    return getattr(_module, name)
