"""YAML as injurycli reads it: safe (no Python objects), with YAML 1.2 floats."""

from __future__ import annotations

import re
from typing import Any

import yaml


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, reading floats as YAML 1.2 does.

    YAML 1.1 (PyYAML's default) takes ``1e-3`` and ``7e0`` for strings, as its
    floats need a dot; schema and log authors write them as numbers.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)(?:[eE][-+]?[0-9]+)$
                   |^[-+]?(?:[0-9][0-9_]*)?\.[0-9_]+$|^[-+]?[0-9][0-9_]*\.$
                   |^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$""", re.X),
    list("-+0123456789."))


def load_yaml(text: str) -> Any:
    """Parse YAML text safely (no Python objects), with YAML 1.2 floats.

    Examples
    --------
    >>> load_yaml("window: 1e-3\\nmass: 7E0\\nname: 1e")
    {'window': 0.001, 'mass': 7.0, 'name': '1e'}
    """
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
