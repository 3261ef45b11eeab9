"""Alias of :mod:`injurycli.engines.mujoco`, kept for earlier import paths."""

import sys

from injurycli.engines import mujoco as _module

sys.modules[__name__] = _module
