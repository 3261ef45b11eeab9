"""ISO-MME test folders: read from the folder or its .mme, channel codes mapped through a
schema, metadata kept, and the bundled sample scored from its folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from injurycli.core.errors import LogError
from injurycli.core.hic import hic
from injurycli.core.window import window_max
from injurycli.files.readers import read_log
from injurycli.files.readers.isomme import write_isomme

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "samples" / "iso-mme" / "SLED01"


def channel_values(path: Path) -> np.ndarray:
    """A channel file's values, read here by splitting lines: every line without ':' is a value."""
    lines = path.read_text("latin-1").splitlines()
    return np.array([float(x) for x in lines if x.strip() and ":" not in x])


def small_test(tmp_path: Path, **changes) -> Path:
    t_first, step, n = -0.01, 1e-4, 301
    chans = {
        "11HEAD0000H3ACXP": {"name": "Head X", "Unit": "g", "values": np.linspace(0, 30, n)},
        "11HEAD0000H3ACYP": {"name": "Head Y", "Unit": "g", "values": np.zeros(n)},
        "11HEAD0000H3ACZP": {"name": "Head Z", "Unit": "g", "values": np.full(n, 40.0)},
    }
    chans.update(changes)
    write_isomme(tmp_path / "T1", "T1", chans, first=t_first, step=step,
                 meta={"Name of test object 1": "Hybrid III 50th male"})
    return tmp_path / "T1"


def test_folder_and_mme_read_the_same(tmp_path):
    folder = small_test(tmp_path)
    a, b = read_log(folder), read_log(folder / "T1.mme")
    assert a.format == b.format == "iso-mme"
    assert set(a.arrays) == {"time", "11HEAD0000H3ACXP", "11HEAD0000H3ACYP", "11HEAD0000H3ACZP"}
    np.testing.assert_allclose(a.arrays["time"], -0.01 + 1e-4 * np.arange(301), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(a.arrays["11HEAD0000H3ACXP"], b.arrays["11HEAD0000H3ACXP"])
    assert a.attr("", "Name of test object 1") == "Hybrid III 50th male"
    assert a.attr("11HEAD0000H3ACXP", "Unit") == "g"
    assert a.attr("11HEAD0000H3ACXP", "Sampling interval") == pytest.approx(1e-4)


def test_codes_map_through_a_schema(run, tmp_path):
    folder = small_test(tmp_path)
    result, record = run.json("--schema", "iso-mme-hybrid3", folder)
    assert result.exit_code == 0, result.stderr
    t = -0.01 + 1e-4 * np.arange(301)
    g = np.sqrt(np.linspace(0, 30, 301) ** 2 + 40.0 ** 2)
    assert record["measures"]["D_H"]["peak"] == pytest.approx(hic(t, g, 0.015).value, rel=1e-6)


@pytest.mark.parametrize("change, message", [
    ({"11HEAD0000H3ACYP": {"Unit": "g", "values": np.zeros(300)}}, "on another time base"),
    ({"11HEAD0000H3ACYP": {"Unit": "g", "values": np.array(["1"] * 300 + ["x"])}}, "value 300 is not a number"),
])
def test_bad_channel_files_are_one_line(run, tmp_path, change, message):
    if isinstance(change["11HEAD0000H3ACYP"]["values"][0], str):
        folder = small_test(tmp_path)
        f = folder / "Channel" / "T1.002"
        f.write_text(f.read_text("latin-1").rstrip("\n").rsplit("\n", 1)[0] + "\nx\n", "latin-1")
    else:
        folder = small_test(tmp_path, **change)
    result = run("--schema", "iso-mme-hybrid3", folder)
    assert result.exit_code == 2
    assert message in result.stderr and str(folder) in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_an_mme_without_its_channels(tmp_path):
    folder = small_test(tmp_path)
    for f in (folder / "Channel").iterdir():
        f.unlink()
    (folder / "Channel").rmdir()
    with pytest.raises(LogError, match="no Channel folder beside the .mme file"):
        read_log(folder)
    with pytest.raises(LogError, match="needs its Channel folder"):
        read_log("-", stdin=__import__("io").BytesIO((folder / "T1.mme").read_bytes()))


def test_a_plain_folder_is_still_an_error(run, tmp_path):
    result = run(tmp_path)
    assert result.exit_code == 2 and "is a directory, not a log file" in result.stderr


def test_the_bundled_sample_scores_from_its_folder(run):
    codes = {p.name: p for p in (SAMPLE / "Channel").iterdir() if p.suffix != ".chn"}
    assert len(codes) == 12
    by_code = {}
    for p in codes.values():
        code = next(x.split(":", 1)[1].strip() for x in p.read_text("latin-1").splitlines()
                    if x.startswith("Channel code"))
        by_code[code] = channel_values(p)
    t = -0.02 + 1e-4 * np.arange(by_code["11HEAD0000H3ACXP"].size)
    head = np.linalg.norm([by_code[f"11HEAD0000H3AC{c}P"] for c in "XYZ"], axis=0)
    chest = np.linalg.norm([by_code[f"11CHST0000H3AC{c}P"] for c in "XYZ"], axis=0)
    result, record = run.json("--schema", "iso-mme-hybrid3", SAMPLE)
    assert result.exit_code == 0, result.stderr
    assert record["measures"]["D_H"]["peak"] == pytest.approx(hic(t, head, 0.015).value, rel=1e-9)
    assert record["measures"]["D_C"]["peak"] == pytest.approx(window_max(t, chest, 0.003).average, rel=1e-9)
    # an 80 g / 10 ms half-sine with a little noise: HIC15 near the sampled 237.25
    assert 225 < record["measures"]["D_H"]["peak"] < 250
    result, filtered = run.json("--schema", "iso-mme-hybrid3", "--filter", "j211", SAMPLE)
    assert result.exit_code == 0 and "inputs filtered with CFC 1000 (SAE J211-1)" in filtered["measures"]["D_H"]["notes"]
