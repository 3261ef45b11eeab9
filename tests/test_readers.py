"""Readers: HDF5 and CSV of the same log score identically; gzip, stdin, content
sniffing; engine layouts through the schema's channels and columns; lazy h5py."""

from __future__ import annotations

import gzip
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest

from injurycli.files.readers import read_log
from logmaker import csv_text, small_log, write_h5


def available(rec):
    return {k: m for k, m in rec["measures"].items() if m["available"]}


def without_file(rec):
    return {k: v for k, v in rec.items() if k != "file"}


@pytest.mark.usefixtures("csv_engine")
def test_hdf5_and_csv_of_the_same_log_give_identical_json(run, logs):
    _, from_h5 = run.json(logs["h5"])
    _, from_csv = run.json(logs["csv"])
    _, from_gz = run.json(logs["gz"])
    assert from_h5["file"].endswith("fall.h5") and from_csv["file"].endswith("fall.csv")
    assert without_file(from_h5) == without_file(from_csv) == without_file(from_gz)
    assert from_h5["measures"]["D_FPL"]["available"]  # masses and long axes came through both


@pytest.mark.usefixtures("csv_engine")
def test_stdin(run, logs):
    _, from_file = run.json(logs["csv"])
    result, from_stdin = run.json("-", input=logs["csv"].read_bytes())
    assert result.exit_code == 0
    assert from_stdin["file"] == "<stdin>"
    assert without_file(from_stdin) == without_file(from_file)


@pytest.mark.usefixtures("csv_engine")
def test_stdin_gzip_and_hdf5_are_sniffed(run, logs):
    _, from_file = run.json(logs["small"])
    _, gz = run.json("-", input=gzip.compress(csv_text(small_log()).encode()))
    _, h5 = run.json("-", input=logs["small"].read_bytes())
    assert without_file(gz) == without_file(h5) == without_file(from_file)


@pytest.mark.usefixtures("csv_engine")
def test_format_is_found_by_content_not_extension(run, logs, tmp_path):
    shutil.copy(logs["small"], tmp_path / "run.dat")
    shutil.copy(logs["small_csv"], tmp_path / "run.txt")
    _, a = run.json(tmp_path / "run.dat")
    _, b = run.json(tmp_path / "run.txt")
    assert without_file(a) == without_file(b)
    assert read_log(tmp_path / "run.dat").format == "hdf5"
    assert read_log(tmp_path / "run.txt").format == "csv"


ENGINE_CSV_SCHEMA = """\
name: engine-export
channels: {time: frame_time, acceleration: ["{body}Ax", "{body}Ay", "{body}Az"]}
segments:
  head: {body: Head, columns: {orientation: [HeadQw, HeadQx, HeadQy, HeadQz]}}
  chest: {body: Chest}
"""


@pytest.mark.usefixtures("csv_engine")
def test_custom_named_csv_export_is_read_through_a_schema(run, logs, tmp_path):
    log = small_log()
    head, chest = log["bodies"]["head"], log["bodies"]["chest"]
    table = np.column_stack([log["time"], chest["acceleration"], head["acceleration"], head["orientation"]])
    header = "frame_time,ChestAx,ChestAy,ChestAz,HeadAx,HeadAy,HeadAz,HeadQw,HeadQx,HeadQy,HeadQz"
    export = tmp_path / "export.csv"
    np.savetxt(export, table, fmt="%.17g", delimiter=",", header=header, comments="")
    schema = tmp_path / "engine.yaml"
    schema.write_text(ENGINE_CSV_SCHEMA)
    result, rec = run.json("--schema", schema, export)
    assert result.exit_code == 0, result.stderr
    _, canonical = run.json(logs["small"])
    assert rec["schema"] == "engine-export"
    assert available(rec) == available(canonical) and set(available(rec)) == {"D_H", "D_C"}
    assert rec["measures"]["D_C"]["value"] == pytest.approx(0.5)


def test_other_hdf5_layout_through_channel_templates(run, logs, tmp_path):
    log = small_log()
    path = tmp_path / "engine.h5"
    with h5py.File(path, "w") as f:
        f["sim/t"] = log["time"]
        for name, body in log["bodies"].items():
            acc = body["acceleration"]
            for i, c in enumerate("xyz"):  # one dataset per component
                f[f"sim/{name}/acc_{c}"] = acc[:, i]
            if "orientation" in body:
                f[f"sim/{name}/quat"] = body["orientation"][:, [1, 2, 3, 0]]  # xyzw, as PyBullet
    schema = tmp_path / "engine.yaml"
    schema.write_text("quaternion: xyzw\n"
                      "channels:\n  time: sim/t\n"
                      "  acceleration: ['sim/{body}/acc_x', 'sim/{body}/acc_y', 'sim/{body}/acc_z']\n"
                      "  orientation: sim/{body}/quat\n"
                      "segments: {head: {body: head}, chest: {body: chest}}\n")
    _, rec = run.json("--schema", schema, path)
    _, canonical = run.json(logs["small"])
    assert available(rec) == available(canonical) and set(available(rec)) == {"D_H", "D_C"}


def test_schema_mass_wins_over_the_log_attribute(run, tmp_path):
    from logmaker import hand_checked_log
    path = write_h5(tmp_path / "fall.h5", hand_checked_log())
    schema = tmp_path / "heavy.yaml"
    text = open(__import__("injurycli.files.schema", fromlist=["x"]).bundled_schemas()["canonical"]).read()
    schema.write_text(text.replace("upper_leg_l: {body: upper_leg_l}",
                                   "upper_leg_l: {body: upper_leg_l, mass: 20}"))
    _, rec = run.json("--schema", schema, path)
    assert rec["measures"]["D_FAL"]["value"] == pytest.approx(20 * 455 / 1000 / 9.1)  # log says 10 kg
    assert rec["measures"]["D_FAR"]["value"] == pytest.approx(10 * 273 / 1000 / 9.1)


@pytest.mark.usefixtures("csv_engine")
def test_csv_attributes_come_from_leading_comment_lines(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("# schema: canonical\n# bodies/upper_leg_l/long_axis: [0, 0, 1]\n"
                    "# bodies/upper_leg_l/mass: 7.5\n# just a remark\ntime,a.x\n0,1\n1,2\n")
    log = read_log(path)
    assert log.attr("", "schema") == "canonical"
    assert log.attr("bodies/upper_leg_l", "mass") == 7.5
    assert log.attr("bodies/upper_leg_l", "long_axis") == [0, 0, 1]
    assert log.names() == ["time", "a"]


def test_reading_csv_does_not_import_h5py_and_the_library_does_not_import_click(logs):
    code = (
        "import sys\n"
        "from injurycli.api import score_file\n"
        f"r = score_file({str(logs['small_csv'])!r})\n"
        "assert r.measures['D_C'].available\n"
        "assert 'h5py' not in sys.modules, 'h5py imported'\n"
        "assert 'click' not in sys.modules, 'click imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_scoring_an_hdf5_log_imports_only_its_reader_and_no_yaml(logs):
    code = (
        "import sys\n"
        "from injurycli.api import score_file\n"
        f"r = score_file({str(logs['small'])!r}, schema='canonical')\n"
        "assert r.measures['D_C'].available\n"
        "found = [m for m in ('injurycli.files.readers.csv', 'injurycli.files.readers.isomme', 'yaml',\n"
        "                     'jsonschema', 'importlib.resources') if m in sys.modules]\n"
        "assert not found, found\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays


@pytest.mark.usefixtures("csv_engine")
@settings(max_examples=25, deadline=None)
@given(arrays(np.float64, (7, 3), elements=st.floats(-1e6, 1e6, allow_nan=False, width=64)))
def test_csv_and_hdf5_hold_the_same_numbers(tmp_path_factory, values):
    from injurycli.files.readers import read_bytes
    from injurycli.files.assemble import find, VECTOR
    log = {"time": np.arange(7) * 0.001, "bodies": {"head": {"acceleration": values}}, "joints": {}}
    d = tmp_path_factory.mktemp("prop")
    from_csv = read_bytes(csv_text(log).encode(), "x.csv")
    from_h5 = read_log(write_h5(d / "x.h5", log))
    a, _ = find(from_csv, "bodies/head/acceleration", VECTOR)
    b, _ = find(from_h5, "bodies/head/acceleration", VECTOR)
    assert np.array_equal(a, values) and np.array_equal(b, values)


@pytest.mark.usefixtures("csv_engine")
def test_csv_attribute_lines_read_exponent_numbers():
    from injurycli.files.readers.csv import read_csv_bytes

    log = read_csv_bytes(b"# bodies/upper_leg_l/mass: 7e0\n# bodies/upper_leg_l/long_axis: [0, 1e0, 0]\n"
                         b"time,a.x\n0,1\n0.1,2\n", "x.csv")
    assert log.attr("bodies/upper_leg_l", "mass") == 7.0
    assert log.attr("bodies/upper_leg_l", "long_axis") == [0, 1.0, 0]


NPZ_READER_MODULE = '''
import io, zipfile
import numpy as np
from injurycli.files.readers import LogData, Reader

def sniff(fh, size):
    return fh.read(4) == b"PK\\x03\\x04"

def read_npz(data, name):
    with np.load(io.BytesIO(data)) as npz:
        arrays = {key.replace("__", "/"): npz[key] for key in npz.files}
    return LogData(file=name, format="npz", arrays=arrays, attrs={"": {"schema": "canonical"}})

READER = Reader(name="npz", read_bytes=read_npz, sniff=sniff, suffixes=(".npz",))
'''


def test_a_reader_added_from_outside_is_one_module_and_one_line(tmp_path, monkeypatch, logs):
    """A new format (numpy's .npz) registered with one line scores like the same log as HDF5."""
    import injurycli.files.readers as readers
    from injurycli.api import score_file

    (tmp_path / "npz_reader.py").write_text(NPZ_READER_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(readers, "READERS", ["npz_reader:READER", *readers.READERS])
    readers.readers.cache_clear()
    try:
        with h5py.File(logs["small"], "r") as f:
            arrays = {}
            f.visititems(lambda path, obj: arrays.__setitem__(path.replace("/", "__"), obj[()])
                         if isinstance(obj, h5py.Dataset) else None)
        np.savez(tmp_path / "small.npz", **arrays)
        (tmp_path / "not.npz").write_text("time,a.x\n0,1\n")
        log = read_log(tmp_path / "small.npz")
        assert log.format == "npz"
        assert score_file(tmp_path / "small.npz").to_dict()["measures"] == \
            score_file(logs["small"]).to_dict()["measures"]
        with pytest.raises(Exception, match="not.npz: not an NPZ file"):
            read_log(tmp_path / "not.npz")
    finally:
        monkeypatch.undo()
        readers.readers.cache_clear()
    assert read_log(logs["small"]).format == "hdf5"


SEEN_READER_MODULE = '''
from injurycli.files.readers import LogData, Reader

SEEN = []

def sniff(fh, size):
    return fh.read(4) == b"SEEN"

def read_path(path, name):
    SEEN.append(("read_path", path))
    return LogData(file=name, format="seen")

def chunks(path, name):
    SEEN.append(("chunks", path))
    return None  # not streamed: read whole (read_path)

READER = Reader(name="seen", read_bytes=lambda data, name: LogData(file=name, format="seen"), sniff=sniff,
                read_path=read_path, chunks=chunks)
'''


def test_a_reader_is_given_the_path_as_a_str_whatever_path_object_the_caller_passed(tmp_path, monkeypatch):
    import injurycli.files.readers as readers
    from injurycli.files.chunks import open_source

    (tmp_path / "seen_reader.py").write_text(SEEN_READER_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(readers, "READERS", ["seen_reader:READER", *readers.READERS])
    readers._reader.cache_clear()
    readers.readers.cache_clear()
    try:
        log = tmp_path / "a.seen"
        log.write_bytes(b"SEEN and more")
        assert read_log(log).format == "seen"
        assert open_source(log).log().format == "seen"
        seen = __import__("seen_reader").SEEN
        assert seen == [("read_path", str(log)), ("chunks", str(log)), ("read_path", str(log))]
        assert all(type(path) is str for _, path in seen)
    finally:
        monkeypatch.undo()
        readers._reader.cache_clear()
        readers.readers.cache_clear()


def test_hdf5_signature_after_a_user_block_is_found_in_memory_and_on_disk(tmp_path, logs):
    from injurycli.files.readers import read_bytes

    with h5py.File(tmp_path / "ub.h5", "w", userblock_size=1024) as f:
        with h5py.File(logs["small"], "r") as src:
            for key in src:
                src.copy(key, f)
            f.attrs.update(src.attrs)
    plain = tmp_path / "ub.log"   # no HDF5 suffix: found by content alone
    plain.write_bytes((tmp_path / "ub.h5").read_bytes())
    for log in (read_log(plain), read_bytes(plain.read_bytes(), "ub"),
                read_bytes(gzip.compress(plain.read_bytes()), "ub.gz")):
        assert log.format == "hdf5"
        assert np.array_equal(log.arrays["time"], read_log(logs["small"]).arrays["time"])


def test_an_hdf5_log_reads_only_the_datasets_its_schema_maps(tmp_path, monkeypatch):
    import h5py
    from logmaker import hand_checked_log
    from injurycli.api import score_file
    from injurycli.files.readers import hdf5
    from injurycli.files.schema import load_schema

    path = write_h5(tmp_path / "fall.h5", hand_checked_log())
    with h5py.File(path, "a") as fh:
        fh["bodies/head/angular_velocity"] = np.zeros((len(fh["time"]), 3))
        fh["camera/frames"] = np.zeros((len(fh["time"]), 8))
    read: list[str] = []
    original = hdf5.Datasets.__getitem__
    monkeypatch.setattr(hdf5.Datasets, "__getitem__", lambda self, p: read.append(p) or original(self, p))
    score_file(path)
    schema = load_schema("canonical")
    mapped = {"time"} | {schema.segment_channel(r, k) for r in schema.segments
                         for k in ("acceleration", "orientation")}
    mapped |= {schema.joint_channel(r, k) for r in schema.joints for k in ("force_on_parent", "force_on_child")}
    assert read and set(read) <= mapped
    assert len(read) == len(set(read))  # each dataset read once
    assert "bodies/head/angular_velocity" not in read and "camera/frames" not in read


def test_a_lazily_read_hdf5_log_closes_its_file(tmp_path):
    from logmaker import small_log

    path = write_h5(tmp_path / "x.h5", small_log())
    with read_log(path) as log:
        assert log.arrays["time"].shape == (401,)
        assert "time" in log.arrays and "nothing/here" not in log.arrays
    with pytest.raises(Exception):
        log.arrays["time"]


@pytest.mark.parametrize("dtype", ["<f4", ">f8", "<f2", "<i2", ">u4", "<i8"])
def test_an_hdf5_dataset_reads_as_stored_in_every_numeric_dtype(tmp_path, dtype):
    """The straight read gives what h5py's own ``ds[()]`` gives: values, dtype and byte order,
    chunked and compressed or not; a scalar, an empty or a string dataset too."""
    rng = np.random.default_rng(3)
    values = (rng.normal(0, 100, (57, 3))).astype(dtype)
    path = tmp_path / "dtypes.h5"
    with h5py.File(path, "w") as fh:
        fh["plain"] = values
        fh.create_dataset("packed", data=values, chunks=(10, 3), compression="gzip", shuffle=True)
        fh["scalar"] = values[0, 0]
        fh["empty"] = values[:0]
        fh["text"] = np.array([b"a", b"bc"])
    with read_log(path) as log, h5py.File(path, "r") as fh:
        for name in ("plain", "packed", "scalar", "empty", "text"):
            ours, theirs = log.arrays[name], fh[name][()]
            assert ours.dtype == np.asarray(theirs).dtype and ours.shape == np.shape(theirs)
            assert np.array_equal(ours, theirs)


@pytest.mark.parametrize("dtype", ["<f8", ">f4", "<i2", ">u8", "<u1"])
def test_hdf5_attributes_read_as_h5py_reads_them(tmp_path, dtype):
    """Each attribute, read when looked up (numbers straight from the file), is the value h5py's
    own ``attrs[key]`` gives, as a Python value: scalars, vectors, matrices, text; on the root, a
    dataset, a group behind hard links and one behind a soft link alike."""
    rng = np.random.default_rng(5)
    values = {"scalar": np.asarray(rng.normal(0, 50)).astype(dtype)[()],
              "vector": rng.normal(0, 50, 3).astype(dtype), "matrix": rng.normal(0, 50, (2, 3)).astype(dtype),
              "text": "mujoco", "texts": np.array([b"a", b"bc"]), "flag": np.bool_(True)}
    path = tmp_path / "attrs.h5"
    with h5py.File(path, "w") as fh:
        for where in (fh, fh.create_group("bodies/head"), fh.create_dataset("time", data=np.arange(4.0))):
            for key, value in values.items():
                where.attrs[key] = value
        fh["soft"] = h5py.SoftLink("/bodies/head")
    with read_log(path) as log, h5py.File(path, "r") as fh:
        for where in ("", "bodies/head", "soft", "time"):
            stored = fh[where or "/"].attrs
            assert sorted(log.attrs[where]) == sorted(stored)
            for key in values:
                ours, theirs = log.attr(where, key), stored[key]
                expected = theirs.tolist() if hasattr(theirs, "tolist") else theirs
                expected = [v.decode() if isinstance(v, bytes) else v for v in expected] \
                    if isinstance(expected, list) and key == "texts" else expected
                assert ours == expected and type(ours) is type(expected), (where, key, ours, expected)
        assert log.attr("bodies/head", "missing") is None and log.attr("nowhere", "scalar") is None
