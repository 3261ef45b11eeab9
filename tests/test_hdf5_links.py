"""HDF5 logs as they come: links, virtual and external datasets, filters, locks, large objects.

Only the datasets the schema maps are read, through hard and soft links inside the file;
whatever would bring in data from elsewhere is refused with a line naming the channel."""

from __future__ import annotations

import subprocess
import sys

import h5py
import numpy as np
import pytest

from conftest import errors
from logmaker import small_log, write_h5

HEAD = "bodies/head/acceleration"


@pytest.fixture
def plain(tmp_path, run):
    path = write_h5(tmp_path / "plain.h5", small_log())
    _, rec = run.json(path)
    return path, rec


def _moved(path, how):
    """Store the head's acceleration elsewhere and leave a link of kind ``how`` at its path."""
    with h5py.File(path, "a") as f:
        f.move(HEAD, "store/head_acc")
        if how == "soft":
            f[HEAD] = h5py.SoftLink("/store/head_acc")
        else:
            f[HEAD] = f["store/head_acc"]  # a second hard link


@pytest.mark.parametrize("how", ["soft", "hard"])
def test_soft_and_hard_links_are_followed(run, plain, tmp_path, how):
    path = write_h5(tmp_path / f"{how}.h5", small_log())
    _moved(path, how)
    result, rec = run.json(path)
    assert result.exit_code == 0
    assert rec["measures"]["D_H"] == plain[1]["measures"]["D_H"]
    assert rec["measures"]["D_H"]["available"]


def test_a_body_group_behind_a_soft_link_gives_its_attributes(run, tmp_path):
    log = small_log()
    log["bodies"]["upper_leg_l"] = {"acceleration": np.zeros((401, 3)),
                                    "orientation": np.tile([1.0, 0, 0, 0], (401, 1))}
    path = write_h5(tmp_path / "group.h5", log)
    with h5py.File(path, "a") as f:
        f.move("bodies/upper_leg_l", "elsewhere/thigh")
        f["elsewhere/thigh"].attrs["mass"] = 9.0
        f["elsewhere/thigh"].attrs["long_axis"] = [0, 0, 1]
        f["bodies/upper_leg_l"] = h5py.SoftLink("/elsewhere/thigh")
    _, rec = run.json(path)
    assert rec["measures"]["D_FAL"]["available"], rec["measures"]["D_FAL"]


def test_an_external_link_is_refused_naming_the_channel(run, tmp_path):
    source = write_h5(tmp_path / "source.h5", small_log())
    path = write_h5(tmp_path / "ext.h5", small_log())
    with h5py.File(path, "a") as f:
        del f[HEAD]
        f[HEAD] = h5py.ExternalLink(str(source), "/" + HEAD)
    result = run(path)
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {path}: {HEAD}: an external link to {source}:/{HEAD}; external "
                              "links are not followed (export the data into the log itself)"]


def test_a_virtual_dataset_is_refused_even_when_its_source_exists(run, tmp_path):
    for present in (False, True):
        source = tmp_path / f"src{present}.h5"
        if present:
            write_h5(source, small_log())
        path = write_h5(tmp_path / f"vds{present}.h5", small_log())
        with h5py.File(path, "a") as f:
            del f[HEAD]
            layout = h5py.VirtualLayout(shape=(401, 3), dtype="f8")
            layout[...] = h5py.VirtualSource(str(source), "/" + HEAD, shape=(401, 3))
            f.create_virtual_dataset(HEAD, layout, fillvalue=0)  # a missing source reads as zeros
        result = run("--fail-above", "0", path)
        assert result.exit_code == 2
        assert errors(result) == [f"injury-score: {path}: {HEAD}: a virtual dataset (its data are in {source}); "
                                  "virtual datasets are not read, as a missing source reads as zeros (export "
                                  "the data into the log itself)"]


def test_a_dangling_soft_link_is_an_error_not_a_missing_channel(run, tmp_path):
    path = write_h5(tmp_path / "dangling.h5", small_log())
    with h5py.File(path, "a") as f:
        del f[HEAD]
        f[HEAD] = h5py.SoftLink("/gone/away")
    result = run(path)
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {path}: {HEAD}: a soft link to /gone/away, which is not in the file"]


def _unfiltered(f, name, shape):
    """A dataset stored with a filter (LZ4, id 32004) that this HDF5 has no plugin for."""
    d = f.create_dataset(name, shape=shape, dtype="f8", chunks=(min(shape[0], 1024),) + shape[1:],
                         compression=32004, allow_unknown_filter=True)
    d.id.write_direct_chunk((0,) * len(shape), b"\0" * 64)


def test_unmapped_datasets_are_never_read(run, plain, tmp_path):
    path = write_h5(tmp_path / "extra.h5", small_log())
    with h5py.File(path, "a") as f:
        _unfiltered(f, "debug/unreadable", (1000,))  # reading it would fail
        f.create_dataset("debug/huge", shape=(10 ** 9,), dtype="f8", chunks=(10 ** 6,), compression="gzip")
        source = tmp_path / "nowhere.h5"
        layout = h5py.VirtualLayout(shape=(401,), dtype="f8")
        layout[...] = h5py.VirtualSource(str(source), "/x", shape=(401,))
        f.create_virtual_dataset("debug/virtual", layout)
        f["debug/external"] = h5py.ExternalLink(str(source), "/x")
    assert path.stat().st_size < 200_000  # never written: a few KB on disk, 8 GB if read
    result, rec = run.json(path)
    assert result.exit_code == 0
    assert rec["measures"] == plain[1]["measures"]


def test_a_mapped_dataset_with_a_missing_filter_names_the_filter_problem(run, tmp_path):
    path = write_h5(tmp_path / "filter.h5", small_log())
    with h5py.File(path, "a") as f:
        del f[HEAD]
        _unfiltered(f, HEAD, (401, 3))
    result = run(path)
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {path}: {HEAD}: stored with a compression filter that is not "
                              "installed here (HDF5 found no plugin for it); install the filter (e.g. the "
                              "hdf5plugin package) or export without it"]


def test_a_file_locked_by_a_writer_says_so(run, tmp_path):
    path = write_h5(tmp_path / "busy.h5", small_log())
    holder = subprocess.Popen([sys.executable, "-c", (
        "import h5py, sys, time\n"
        f"f = h5py.File({str(path)!r}, 'a')\n"
        "print('open', flush=True)\n"
        "sys.stdin.read()\n")], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "open"
        result = run(path)
    finally:
        holder.communicate("", timeout=30)
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {path}: locked by another process (a writer still has it open); "
                              "wait for it to close the file, or read anyway with HDF5_USE_FILE_LOCKING=FALSE"]


def test_a_corrupt_file_is_called_corrupt(run, tmp_path):
    path = write_h5(tmp_path / "cut.h5", small_log())
    path.write_bytes(path.read_bytes()[:2000])
    result = run(path)
    assert result.exit_code == 2
    assert errors(result)[0].startswith(f"injury-score: {path}: truncated or corrupt HDF5 file (")


def test_an_oversized_schema_attribute_is_refused_unread(run, tmp_path):
    path = tmp_path / "bigattr.h5"
    log = small_log()
    with h5py.File(path, "w", libver="latest") as f:  # dense attribute storage: no 64 KB limit
        f.attrs.create("schema", np.zeros(300_000, dtype="f8"))  # 2.4 MB
        f["time"] = log["time"]
        for body, channels in log["bodies"].items():
            for kind, values in channels.items():
                f[f"bodies/{body}/{kind}"] = values
    result = run(path)
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {path} (schema attribute): must be a schema name or YAML text, "
                              "found an attribute of 2400000 bytes (more than the 1048576 read)"]


def test_many_links_cost_little(run, tmp_path):
    path = write_h5(tmp_path / "links.h5", small_log())
    with h5py.File(path, "a") as f:
        for k in range(3000):
            f[f"junk/l{k}"] = h5py.SoftLink(f"/junk/l{(k + 1) % 3000}")  # a ring of soft links
    assert run(path).exit_code == 0  # the ring is not walked (unbounded, this would not return)
    assert "not in the log" in run(path).stderr  # listing the log's names for a hint skips the ring
