"""Alias of :mod:`injurycli.engines.models`, kept for earlier import paths."""

from injurycli.engines import models as _module

def __getattr__(name: str):
    return getattr(_module, name)
