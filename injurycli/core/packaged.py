"""The package's data files (``injurycli/data/``), read from beside the modules.

Each TOML file is parsed once per process and shared: read-only for its callers.
(Found through ``__file__`` rather than :mod:`importlib.resources`, whose import alone,
with :mod:`tempfile` and :mod:`shutil` behind it, costs a one-log run more than the reading.)
"""

from __future__ import annotations

import tomllib
from functools import lru_cache
from pathlib import Path
from typing import Any

PACKAGE = Path(__file__).resolve().parent.parent
"""The installed ``injurycli`` package's folder."""


@lru_cache(maxsize=None)
def data_toml(name: str) -> dict[str, Any]:
    """``injurycli/data/<name>`` parsed as TOML (once; do not modify the result).

    Examples
    --------
    >>> sorted(data_toml("criteria.toml"))[:2]
    ['measure', 'plausibility']
    """
    return tomllib.loads((PACKAGE / "data" / name).read_text("utf-8"))
