"""ISO-MME crash-test data (ISO/TS 13499): a test folder holding ``<test>.mme`` and
``Channel/`` with one text file per channel.

Layout read here::

    <test>/<test>.mme                test and test-object metadata, "key :value" lines
    <test>/Channel/<test>.chn        the channel list (optional)
    <test>/Channel/<test>.001 ...    one channel each: "key :value" header lines, then one
                                     value per line

Each channel becomes an (N,) array named by its channel code
(``11HEAD0000H3ACXA``), so a schema maps codes as any other names (one code per
component). ``time`` is built from the channels' common ``Time of first sample`` and
``Sampling interval``; channels on different time bases are an error. The ``.mme``
keys are kept as the log's root attributes and each channel's header as the attributes
of its code (``Unit``, ``Channel frequency class``, ...). Values stay in the channel's
unit: the schema's ``units`` say what they are.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np

from injurycli.core.errors import LogError
from injurycli.files.readers import LogData, Reader

if TYPE_CHECKING:  # pragma: no cover - pathlib is imported by the functions that walk a test folder
    from pathlib import Path

SIGNATURE = b"Data format edition number"
_KEY = re.compile(r"^([^:]*?)\s*:(.*)$")
_CHANNEL_FILE = re.compile(r"\.\d{3}$")


def sniff(fh: BinaryIO, size: int) -> bool:
    """An ``.mme`` file starts with its format edition line."""
    return fh.read(len(SIGNATURE) + 3).lstrip(b"\xef\xbb\xbf").startswith(SIGNATURE)


def find_in_dir(folder: str) -> str | None:
    """The ``.mme`` file of a test folder, or None if it holds none."""
    from pathlib import Path

    found = sorted(p for p in Path(folder).iterdir() if p.suffix.lower() == ".mme" and p.is_file())
    return str(found[0]) if len(found) == 1 else None


def read_mme_bytes(data: bytes, name: str) -> LogData:
    """An ``.mme`` alone (standard input, a gzipped copy) has no channels to read."""
    raise LogError("an ISO-MME .mme file needs its Channel folder: give the .mme file or its test "
                   "folder on disk", file=name)


def read_mme_path(path: str, name: str) -> LogData:
    """Read an ISO-MME test from its ``.mme`` file and the channel files beside it.

    Raises
    ------
    LogError
        Naming the file (and the channel) that cannot be read.
    """
    from pathlib import Path

    mme = Path(path)
    meta = _header(_lines(mme, name), mme.name, name)[0]
    files = _channel_files(mme, name)
    log = LogData(file=name, format="iso-mme", attrs={"": {k: _scalar(v) for k, v in meta.items()}})
    base: tuple[float, float, int] | None = None
    for file in files:
        head, values = _header(_lines(file, name), file.name, name)
        code = head.get("Channel code") or head.get("Name of the channel") or file.name
        if code in log.arrays:
            raise LogError("channel code appears in two channel files", file=name, key=code)
        here = _time_base(head, values, file, name)
        if base is not None and not np.allclose(here[:2], base[:2], rtol=1e-9, atol=1e-12) or \
                base is not None and here[2] != base[2]:
            raise LogError(f"channel {file.name} is on another time base (first sample, interval, samples "
                           f"{here} against {base}): resample the channels to one base", file=name, key=code)
        base = here
        log.arrays[code] = values
        log.attrs[code] = {k: _scalar(v) for k, v in head.items()}
    if base is None:
        raise LogError("the ISO-MME test has no channel files", file=name)
    first, step, n = base
    log.arrays["time"] = first + step * np.arange(n)
    return log


def _lines(path: Path, name: str) -> list[str]:
    try:
        return path.read_bytes().decode("latin-1").lstrip("\ufeff").splitlines()
    except OSError as exc:
        raise LogError(f"cannot read {path.name}: {exc.strerror or exc}", file=name) from None


def _header(lines: list[str], where: str, name: str) -> tuple[dict[str, str], np.ndarray]:
    """The ``key :value`` lines and the numbers after them."""
    head: dict[str, str] = {}
    k = 0
    while k < len(lines):
        line = lines[k].strip()
        if line and _is_number(line):
            break
        m = _KEY.match(line)
        if m:
            head.setdefault(m.group(1).strip(), m.group(2).strip())
        k += 1
    body = [x.strip() for x in lines[k:] if x.strip()]
    try:
        values = np.array(body, dtype=float)
    except ValueError:
        bad = next(i for i, x in enumerate(body) if not _is_number(x))
        raise LogError(f"{where}: value {bad} is not a number: {body[bad][:40]!r}", file=name) from None
    return head, values


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _channel_files(mme: Path, name: str) -> list[Path]:
    folders = [p for p in mme.parent.iterdir() if p.is_dir() and p.name.lower() == "channel"]
    if not folders:
        raise LogError("no Channel folder beside the .mme file", file=name)
    stem = mme.stem.lower()
    files = sorted(p for p in folders[0].iterdir()
                   if p.is_file() and _CHANNEL_FILE.search(p.name) and p.stem.lower() == stem)
    if not files:
        raise LogError(f"no channel files {mme.stem}.001 ... in {folders[0].name}/", file=name)
    return files


def _time_base(head: dict[str, str], values: np.ndarray, file: Path, name: str) -> tuple[float, float, int]:
    try:
        first = float(head.get("Time of first sample", "0"))
        step = float(head["Sampling interval"])
    except (KeyError, ValueError):
        raise LogError(f"{file.name}: needs a numeric 'Sampling interval' (and 'Time of first sample')",
                       file=name) from None
    declared = head.get("Number of samples")
    if declared is not None and declared.isdigit() and int(declared) != values.size:
        raise LogError(f"{file.name}: declares {declared} samples and holds {values.size}", file=name)
    if not step > 0:
        raise LogError(f"{file.name}: sampling interval must be > 0, found {step}", file=name)
    return first, step, int(values.size)


def _scalar(text: str) -> Any:
    """A header value: a number where it is one, else the text (``NOVALUE`` kept as text)."""
    try:
        return float(text) if _is_number(text) else text
    except OverflowError:  # pragma: no cover - float() does not overflow on text
        return text


def write_isomme(folder: Path, test: str, channels: dict[str, dict[str, Any]], *, first: float,
                 step: float, meta: dict[str, Any] | None = None) -> Path:
    """Write an ISO-MME-style test folder that :func:`read_mme_path` reads.

    Parameters
    ----------
    folder : Path
        Created if missing; ``<test>.mme`` and ``Channel/`` go in it.
    test : str
        The test's name (the file stem).
    channels : dict of code -> {"values": (N,) float, "name": str, "unit": str, ...}
        In order; keys other than ``values`` become header lines of the channel file.
    first, step : float, s
        Time of the first sample and the sampling interval (all channels share them).
    meta : dict, optional
        Further ``.mme`` lines (test object, laboratory...).

    Returns
    -------
    Path
        The ``.mme`` file.
    """
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "Channel").mkdir(exist_ok=True)
    mme = folder / f"{test}.mme"
    lines = {"Data format edition number": "1.6", "Title": test, **(meta or {}),
             "Number of channels": len(channels)}
    mme.write_text("".join(f"{k:<28}:{v}\n" for k, v in lines.items()), "latin-1")
    chn = {"Instrumentation standard": "ISO 6487", "Number of channels": len(channels)}
    chn.update({f"Name of channel {i:03d}": f"{code} / {ch.get('name', code)}"
                for i, (code, ch) in enumerate(channels.items(), 1)})
    (folder / "Channel" / f"{test}.chn").write_text("".join(f"{k:<28}:{v}\n" for k, v in chn.items()), "latin-1")
    for i, (code, ch) in enumerate(channels.items(), 1):
        values = np.asarray(ch["values"], dtype=float)
        head = {"Name of the channel": ch.get("name", code), "Channel code": code,
                **{k: v for k, v in ch.items() if k not in ("values", "name")},
                "Time of first sample": f"{first:.6g}", "Sampling interval": f"{step:.9g}",
                "Number of samples": values.size}
        text = "".join(f"{k:<28}:{v}\n" for k, v in head.items()) + "".join(f"{v:.7g}\n" for v in values)
        (folder / "Channel" / f"{test}.{i:03d}").write_text(text, "latin-1")
    return mme


READER = Reader(name="iso-mme", read_bytes=read_mme_bytes, sniff=sniff, read_path=read_mme_path,
                suffixes=(".mme",), find_in_dir=find_in_dir)
