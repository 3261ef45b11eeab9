from __future__ import annotations

import json
import signal
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from injurycli.cli import main
from logmaker import hand_checked_log, small_log, write_csv, write_h5


class Run:
    """Invoke injury-score in-process; stdout and stderr kept apart (click >= 8.2)."""

    def __init__(self) -> None:
        self.runner = CliRunner()

    def __call__(self, *args: Any, input: bytes | str | None = None, env: dict | None = None):
        result = self.runner.invoke(main, [str(a) for a in args], input=input, env=env,
                                    catch_exceptions=False)
        assert "Traceback" not in result.stderr
        return result

    def json(self, *args: Any, **kw: Any) -> Any:
        result = self("-f", "json", *args, **kw)
        return result, json.loads(result.stdout)


@pytest.fixture
def run() -> Run:
    return Run()


@pytest.fixture(params=["foreground", "background"])
def launched(request) -> str:
    """How the suite was started, as SIGINT's disposition in this process (restored after the
    test): by a shell in the foreground, Python's handler raising KeyboardInterrupt; or as a
    background job (``pytest &``, a script's ``... &``), which a shell starts with SIGINT
    ignored, and Python keeps that."""
    handler = signal.default_int_handler if request.param == "foreground" else signal.SIG_IGN
    previous = signal.signal(signal.SIGINT, handler)
    yield request.param
    signal.signal(signal.SIGINT, previous)


@pytest.fixture
def ctrl_c(launched) -> None:
    """SIGINT in this process is Ctrl-C at a terminal while the test runs (KeyboardInterrupt, the
    handler a command started by a user finds), however the suite was started: a test that
    sends itself SIGINT must not pass or fail by that (each runs as if started both ways)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def logs(tmp_path_factory) -> dict[str, Path]:
    """The hand-checked character written once as HDF5, CSV and gzipped CSV, and a small log."""
    d = tmp_path_factory.mktemp("logs")
    log = hand_checked_log()
    return {
        "h5": write_h5(d / "fall.h5", log),
        "csv": write_csv(d / "fall.csv", log),
        "gz": write_csv(d / "fall.csv.gz", log),
        "small": write_h5(d / "small.h5", small_log()),
        "small_csv": write_csv(d / "small.csv", small_log()),
    }


def stderr_lines(result) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.strip()]


def errors(result) -> list[str]:
    """stderr lines that are not warnings or the batch summary."""
    return [line for line in stderr_lines(result)
            if ": warning: " not in line and " logs: " not in line]


# The engine and plotting tests skip where an extra is not installed, but CI
# installs every extra (`.[all]`): there a missing one must fail, not skip.
OPTIONAL = ("mujoco", "pybullet", "matplotlib", "selenium", "gymnasium", "pandas", "dask", "distributed",
            "pyarrow", "numba")
BROWSER = ("chromium", "chromedriver")
"""The programs of the browser test (Debian's chromium and chromium-driver; tools/setup-tests.sh
installs them), required under CI like the extras."""


def pytest_sessionstart(session: pytest.Session) -> None:
    import importlib.util
    import os

    if os.environ.get("CI"):
        missing = [m for m in OPTIONAL if importlib.util.find_spec(m) is None]
        if missing:
            raise pytest.UsageError(f"CI needs the extras installed; missing: {', '.join(missing)}")
        import shutil
        absent = [p for p in BROWSER if shutil.which(p) is None]
        if absent:
            raise pytest.UsageError(f"CI needs the browser test's programs; missing: {', '.join(absent)} "
                                    "(tools/setup-tests.sh installs them)")


@pytest.fixture(params=["numpy", "numba"])
def jit_mode(request, monkeypatch) -> str:
    """A kernel test run twice: with the numpy references alone (``INJURYCLI_JIT=0``, as
    without the ``fast`` extra) and with every kernel compiled by numba whatever the size
    (``INJURYCLI_JIT=1``; numba is installed wherever the extra is: always under CI)."""
    if request.param == "numba":
        pytest.importorskip("numba", reason="the fast extra (numba) is not installed")
    monkeypatch.setenv("INJURYCLI_JIT", "1" if request.param == "numba" else "0")
    return request.param


@pytest.fixture(params=["numpy", "pyarrow", "numba"])
def csv_engine(request, monkeypatch) -> str:
    """A CSV test run three times: with numpy's reader alone, as without the ``csv`` and
    ``fast`` extras; with pyarrow's parsing every block it can of every log, however small;
    and with the compiled parser doing so, numpy's reading what it stops at (where the extras
    are installed: always under CI)."""
    from injurycli.files.readers import csv as reader

    extra = {"pyarrow": "csv", "numba": "fast"}.get(request.param)
    if extra is not None:
        pytest.importorskip(request.param, reason=f"the {extra} extra ({request.param}) is not installed")
    monkeypatch.setattr(reader, "ARROW_BYTES", 0 if request.param == "pyarrow" else 1 << 62)
    monkeypatch.setattr(reader, "FAST_BYTES", 0 if request.param == "numba" else 1 << 62)
    if request.param == "numba":
        monkeypatch.setenv("INJURYCLI_JIT", "1")
    return request.param
