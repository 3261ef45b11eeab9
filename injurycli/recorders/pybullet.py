"""Alias of :mod:`injurycli.engines.pybullet`, kept for earlier import paths."""

import sys

from injurycli.engines import pybullet as _module

sys.modules[__name__] = _module
