"""Alias of :mod:`injurycli.engines.pybullet`, kept for earlier import paths."""

from injurycli.engines import pybullet as _module

def __getattr__(name: str):
    return getattr(_module, name)
