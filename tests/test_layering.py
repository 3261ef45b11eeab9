"""The computation modules stay pure: they import neither click nor h5py."""

from __future__ import annotations

import subprocess
import sys

import pytest

CORE = ["injurycli", "injurycli.window", "injurycli.hic", "injurycli.measures",
        "injurycli.scoring", "injurycli.aggregate", "injurycli.criteria", "injurycli.report",
        "injurycli.rotation"]


@pytest.mark.parametrize("module", CORE)
def test_core_module_imports_neither_click_nor_h5py(module):
    code = (f"import sys, {module}; "
            "bad = [m for m in ('click', 'h5py') if m in sys.modules]; "
            "print(','.join(bad)); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, f"{module} pulled in {out.stdout.strip()} {out.stderr}"
