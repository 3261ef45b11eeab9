"""The package's data files, and the Python literal kept of criteria.toml."""

from __future__ import annotations

import importlib
import os
import tomllib

from injurycli.core import packaged


def test_each_literal_is_its_data_files_parse():
    """The TOML file is the one to edit: its literal must be rewritten with it
    (``python -m injurycli.core.packaged``)."""
    for name, module in packaged.AS_PYTHON.items():
        with open(os.path.join(packaged.PACKAGE, "data", name), "rb") as fh:
            parsed = tomllib.load(fh)
        literal = importlib.import_module(module).DATA
        assert repr(literal) == repr(parsed), f"{module} is not injurycli/data/{name}: run python -m injurycli.core.packaged"
        source = importlib.import_module(module).__file__
        with open(source, encoding="utf-8") as fh:
            assert fh.read() == packaged.as_python(name)


def test_data_toml_gives_the_literal_or_the_parse():
    assert packaged.data_toml("criteria.toml") is importlib.import_module(packaged.AS_PYTHON["criteria.toml"]).DATA
    risk = packaged.data_toml("risk.toml")
    with open(packaged.data_path("risk.toml"), "rb") as fh:
        assert risk == tomllib.load(fh)
    assert packaged.data_toml("risk.toml") is risk  # parsed once
