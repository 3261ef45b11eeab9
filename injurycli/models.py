"""Alias of :mod:`injurycli.engines.models`, kept for earlier import paths."""

import sys

from injurycli.engines import models as _module

sys.modules[__name__] = _module
