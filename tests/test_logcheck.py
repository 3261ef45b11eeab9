"""Every kind of bad log (issue point 3) exits 2 with one stderr line naming the
file, the channel and, where it applies, the first bad sample and its time."""

from __future__ import annotations

import gzip

import h5py
import numpy as np
import pytest

from conftest import errors
from logmaker import IDENTITY, const, small_log, write_csv, write_h5


def one_error(result, *parts: str) -> str:
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = errors(result)
    assert len(lines) == 1, result.stderr
    line = lines[0]
    assert line.startswith("injury-score: ")
    for part in parts:
        assert part in line, line
    return line


def h5(tmp_path, edit, name="bad.h5"):
    log = small_log()
    edit(log)
    return write_h5(tmp_path / name, log)


def test_missing_channel_lists_what_the_log_has(run, tmp_path):
    # The canonical schema needs an upper leg's orientation (femur measures).
    def edit(log):
        log["bodies"]["upper_leg_l"] = {"acceleration": const(401, (0, 0, 0))}
    one_error(run(h5(tmp_path, edit)), "bad.h5: bodies/upper_leg_l/orientation: missing channel",
                     "the log has: ", "bodies/chest/acceleration", "time")


def test_missing_channel_of_a_custom_schema(run, tmp_path):
    schema = tmp_path / "torso.yaml"
    schema.write_text("name: torso\nsegments: {chest: {body: torso}}\n")
    one_error(run("--schema", schema, h5(tmp_path, lambda log: None)),
              "bad.h5: bodies/torso/acceleration: missing channel (the log has: ", "bodies/head/orientation")


def test_missing_time(run, tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,bodies/head/acceleration.x\n0,1\n")
    one_error(run(path), "bad.csv: time: missing channel (the log has: t, bodies/head/acceleration)")


def test_missing_csv_component(run, tmp_path):
    path = write_csv(tmp_path / "bad.csv", small_log())
    text = path.read_text().replace("bodies/chest/acceleration.y", "bodies/chest/acceleration.q")
    path.write_text(text)
    one_error(run(path), "bad.csv: bodies/chest/acceleration.y: missing channel")


def test_wrong_shape(run, tmp_path):
    def edit(log):
        log["bodies"]["chest"]["acceleration"] = np.zeros((401, 2))
    one_error(run(h5(tmp_path, edit)), "bodies/chest/acceleration: wrong shape: expected (401, 3), found (401, 2)")


def test_wrong_dtype(run, tmp_path):
    path = write_h5(tmp_path / "bad.h5", small_log())
    with h5py.File(path, "a") as f:
        del f["bodies/chest/acceleration"]
        f["bodies/chest/acceleration"] = np.full((401, 3), b"x")
    one_error(run(path), "bad.h5: bodies/chest/acceleration: wrong dtype: expected numbers, found |S1")


def test_csv_cell_not_a_number(run, tmp_path):
    path = write_csv(tmp_path / "bad.csv", small_log())
    lines = path.read_text().splitlines()
    lines[5] = lines[5].rsplit(",", 1)[0] + ",abc"   # sample 4, last column
    path.write_text("\n".join(lines) + "\n")
    one_error(run(path), "bad.csv: bodies/chest/acceleration.z: not a number at sample 4: 'abc'")


def test_lengths_disagree(run, tmp_path):
    def edit(log):
        log["bodies"]["head"]["acceleration"] = log["bodies"]["head"]["acceleration"][:-3]
    one_error(run(h5(tmp_path, edit)), "bad.h5: bodies/head/acceleration: has 398 samples, time has 401")


def test_time_not_strictly_increasing(run, tmp_path):
    def edit(log):
        log["time"][7] = log["time"][6]
    one_error(run(h5(tmp_path, edit)), "bad.h5: time: not strictly increasing at sample 7 (t = 0.003 s")


@pytest.mark.parametrize("value, shown", [(np.nan, "nan"), (np.inf, "inf"), (-np.inf, "-inf")])
def test_not_finite(run, tmp_path, value, shown):
    def edit(log):
        log["bodies"]["chest"]["acceleration"][41, 1] = value
    one_error(run(h5(tmp_path, edit)),
              f"bad.h5: bodies/chest/acceleration: not finite ({shown}) at sample 41 (t = 0.0205 s)")


def test_time_not_finite(run, tmp_path):
    def edit(log):
        log["time"][3] = np.nan
    one_error(run(h5(tmp_path, edit)), "bad.h5: time: not finite (nan) at sample 3")


def test_quaternion_far_from_unit(run, tmp_path):
    def edit(log):
        log["bodies"]["head"]["orientation"][9] = (0.5, 0, 0, 0)
    one_error(run(h5(tmp_path, edit)),
              "bad.h5: bodies/head/orientation: quaternion far from unit length (|q| = 0.5) at sample 9 (t = 0.0045 s)")


def test_small_quaternion_drift_is_accepted(run, tmp_path):
    def edit(log):
        log["bodies"]["head"]["orientation"][9] = (1.001, 0, 0, 0)
    assert run(h5(tmp_path, edit)).exit_code == 0


def coarse(tmp_path):
    return write_h5(tmp_path / "coarse.h5", small_log(n=101, dt=0.002))


def test_sampling_too_coarse_fails(run, tmp_path):
    one_error(run(coarse(tmp_path)), "coarse.h5: time: sampling too coarse: a step of 0.002 s at sample 1",
              "(D_C, 0.003 s)", "--allow-coarse")


def test_allow_coarse_warns_and_marks_measures(run, tmp_path):
    result, rec = run.json("--allow-coarse", coarse(tmp_path))
    assert result.exit_code == 0
    assert any("sampling coarser than half the window of D_C" in w for w in rec["warnings"])
    assert any("sampled coarsely" in n for n in rec["measures"]["D_C"]["notes"])
    assert "notes" not in rec["measures"]["D_H"]  # a 15 ms window is fine at 2 ms
    assert "warning" in result.stderr


def test_disabling_the_short_window_measures_allows_coarse_logs(run, tmp_path):
    schema = tmp_path / "s.yaml"
    schema.write_text("segments: {head: {body: head}, chest: {body: chest}}\n"
                      "criteria: {D_C: {enabled: false}, D_PE: {enabled: false},"
                      " D_FPL: {enabled: false}, D_FPR: {enabled: false}}\n")
    assert run("--schema", schema, coarse(tmp_path)).exit_code == 0


def test_empty_file(run, tmp_path):
    path = tmp_path / "empty.h5"
    path.write_bytes(b"")
    one_error(run(path), "empty.h5: empty file")


def test_truncated_hdf5(run, tmp_path):
    path = write_h5(tmp_path / "cut.h5", small_log())
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    one_error(run(path), "cut.h5: truncated or corrupt HDF5 file")


def test_truncated_csv(run, tmp_path):
    path = write_csv(tmp_path / "cut.csv", small_log())
    text = path.read_text().rstrip("\n")
    path.write_text(text[: text.rindex(",")])
    one_error(run(path), "cut.csv: truncated: the last row (sample 400) has 10 of 11 fields")


def test_truncated_gzip(run, tmp_path):
    path = tmp_path / "cut.csv.gz"
    data = gzip.compress(write_csv(tmp_path / "x.csv", small_log()).read_bytes())
    path.write_bytes(data[:-20])
    one_error(run(path), "cut.csv.gz: truncated or corrupt gzip file")


def test_csv_with_no_rows(run, tmp_path):
    path = tmp_path / "head.csv"
    path.write_text("time,bodies/head/acceleration.x\n")
    one_error(run(path), "head.csv: no samples")


def test_single_sample(run, tmp_path):
    one_error(run(write_h5(tmp_path / "one.h5", small_log(n=1))), "one.h5: time: needs at least 2 samples")


@pytest.mark.parametrize("name, content", [
    ("image.png", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR"),
    ("notes.txt", b"just some words\nwithout any columns\n"),
    ("latin1.csv", "time,caf\xe9\n".encode("latin-1")),
])
def test_not_hdf5_or_csv(run, tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    one_error(run(path), f"{name}: not an HDF5 or CSV")


def test_hdf5_name_without_signature(run, tmp_path):
    path = tmp_path / "fake.h5"
    path.write_bytes(b"\x00\x01\x02 binary garbage")
    one_error(run(path), "fake.h5: not an HDF5 file")


def test_missing_file(run, tmp_path):
    one_error(run(tmp_path / "nope.h5"), "nope.h5: no such file")


def test_directory(run, tmp_path):
    one_error(run(tmp_path), "is a directory")


def test_bad_mass_attribute(run, tmp_path):
    def edit(log):
        log["bodies"]["upper_leg_l"] = {"acceleration": const(401, (0, 0, 0)),
                                        "orientation": const(401, IDENTITY), "attrs": {"mass": -3.0}}
    one_error(run(h5(tmp_path, edit)), "bad.h5: bodies/upper_leg_l: attribute mass must be a number > 0")


def test_joint_without_forces_in_a_custom_schema(run, tmp_path):
    schema = tmp_path / "s.yaml"
    schema.write_text("segments: {chest: {body: chest}, head: {body: head}}\njoints: {neck: {joint: neck}}\n")
    one_error(run("--schema", schema, h5(tmp_path, lambda log: None)),
              "bad.h5: joints/neck/force_on_child: missing channel")


def test_check_mode_reports_the_same_errors(run, tmp_path):
    def edit(log):
        log["time"][7] = log["time"][6]
    one_error(run("--check", h5(tmp_path, edit)), "bad.h5: time: not strictly increasing at sample 7")
