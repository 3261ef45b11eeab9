"""The layers of docs/architecture.md, enforced by import-linter's contracts in pyproject.toml."""

from __future__ import annotations

import os
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import injurycli.core

ROOT = Path(__file__).resolve().parents[1]
LINT = str(Path(sys.executable).with_name("lint-imports"))


def _lint(tree: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(tree))
    return subprocess.run([LINT, "--config", str(tree / "pyproject.toml"), "--no-cache"],
                          cwd=tree, env=env, capture_output=True, text=True)


def test_the_contracts_hold():
    out = _lint(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0 broken" in out.stdout


@pytest.fixture
def tree(tmp_path):
    shutil.copytree(ROOT / "injurycli", tmp_path / "injurycli",
                    ignore=shutil.ignore_patterns("__pycache__", "models"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    return tmp_path


@pytest.mark.parametrize("line, contract", [
    ("import h5py", "The core needs numpy only"),
    ("import click", "The core needs numpy only"),
    ("from injurycli.files import schema", "Layers import downwards only"),
    ("from injurycli import api", "Layers import downwards only"),
])
def test_a_core_import_of_an_upper_layer_breaks_a_contract(tree, line, contract):
    window = tree / "injurycli" / "core" / "window.py"
    window.write_text(window.read_text() + f"\n{line}  # injected by the test\n")
    out = _lint(tree)
    assert out.returncode != 0
    assert f"{contract} BROKEN" in out.stdout


DASK = "Dask is imported in one module, the cluster backend (lazily: it is the dask extra)"


@pytest.mark.parametrize("module, line, contract", [
    ("cli/jobs.py", "import distributed", DASK),
    ("api.py", "from dask import config", DASK),
    ("cluster.py", "from injurycli.cli import exits", "Layers import downwards only"),
    ("cluster.py", "import click", "Files and the library API know nothing of the command line or the engines"),
])
def test_dask_stays_in_the_cluster_module_and_it_below_the_command_line(tree, module, line, contract):
    target = tree / "injurycli" / module
    target.write_text(target.read_text() + f"\n{line}  # injected by the test\n")
    out = _lint(tree)
    assert out.returncode != 0
    assert f"{contract} BROKEN" in " ".join(out.stdout.split())  # lint-imports wraps long names


def test_files_may_not_import_the_command_line(tree):
    target = tree / "injurycli" / "files" / "assemble.py"
    target.write_text(target.read_text() + "\nfrom injurycli.cli import render\n")
    out = _lint(tree)
    assert out.returncode != 0 and "Layers import downwards only BROKEN" in out.stdout


CORE = sorted(m.name for m in pkgutil.walk_packages(injurycli.core.__path__, "injurycli.core."))


@pytest.mark.parametrize("module", ["injurycli", *CORE])
def test_core_module_imports_neither_click_nor_h5py_at_run_time(module):
    code = (f"import sys, {module}; "
            "bad = [m for m in ('click', 'h5py', 'yaml', 'jsonschema') if m in sys.modules]; "
            "print(','.join(bad)); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, f"{module} pulled in {out.stdout.strip()} {out.stderr}"
