"""The package's data files (``injurycli/data/``), read from beside the modules.

Each TOML file is parsed once per process and shared: read-only for its callers.
(Found through ``__file__`` rather than :mod:`importlib.resources`, whose import alone,
with :mod:`tempfile` and :mod:`shutil` behind it, costs a one-log run more than the reading.)

``criteria.toml``, which every scored log reads, is also kept as a Python literal,
:mod:`injurycli.core.criteria_data`, written from it by ``python -m injurycli.core.packaged``:
importing it costs a one-log run a fraction of what :mod:`tomllib` (its import and the parse)
does. The TOML file stays the one to edit; tests/test_packaged.py fails while the literal is not
the file's parse.
"""

from __future__ import annotations

import os
import sys
from functools import lru_cache
from typing import Any

PACKAGE = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
"""The installed ``injurycli`` package's folder."""

AS_PYTHON = {"criteria.toml": "injurycli.core.criteria_data"}
"""Data files also kept as a module whose ``DATA`` is the file's parse (see the module doc)."""


def data_path(name: str) -> str:
    """The path of ``injurycli/data/<name>``."""
    return os.path.join(PACKAGE, "data", name)


@lru_cache(maxsize=None)
def data_toml(name: str) -> dict[str, Any]:
    """``injurycli/data/<name>`` parsed as TOML (once; do not modify the result).

    Examples
    --------
    >>> sorted(data_toml("criteria.toml"))[:2]
    ['measure', 'plausibility']
    """
    if name in AS_PYTHON:
        from importlib import import_module

        return import_module(AS_PYTHON[name]).DATA  # type: ignore[no-any-return]
    return parse_toml(name)


def parse_toml(name: str) -> dict[str, Any]:
    """``injurycli/data/<name>`` parsed by :mod:`tomllib`, now."""
    import tomllib

    with open(data_path(name), encoding="utf-8") as fh:
        return tomllib.loads(fh.read())


def as_python(name: str) -> str:
    """The source of :data:`AS_PYTHON`'s module for the data file ``name``."""
    import pprint

    return (f'"""injurycli/data/{name} as Python: written from it by ``python -m injurycli.core.packaged``;\n'
            f'edit the TOML file and run that (see :mod:`injurycli.core.packaged`)."""\n\n'
            f"DATA = {pprint.pformat(parse_toml(name), width=110, sort_dicts=False)}\n")


def main() -> None:
    """Write each module of :data:`AS_PYTHON` from its data file."""
    for name, module in AS_PYTHON.items():
        path = os.path.join(os.path.dirname(PACKAGE), *module.split(".")) + ".py"
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(as_python(name))
        print(f"wrote {path} from injurycli/data/{name}", file=sys.stderr)


if __name__ == "__main__":
    main()
