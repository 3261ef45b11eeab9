"""The CLI's output on the bundled samples is byte-identical to the stored output."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
from cases import CASES, render, stored  # noqa: E402


@pytest.mark.parametrize("case", sorted(CASES))
def test_output_on_the_bundled_samples_is_unchanged(case):
    assert render(case) == stored(case)
