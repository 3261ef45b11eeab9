"""Streamed scoring: the chunk-source interface, and chunked scoring equal to in-memory bit for bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from injurycli.files.chunks import ChunkSource, LogSource, open_source
from injurycli.files.readers import read_log
from logmaker import hand_checked_log, write_csv, write_h5


def check_source(source: ChunkSource, reference: LogSource, names: list[str], rows: int) -> None:
    """A chunk source agrees with :class:`LogSource` of the whole log: names, layouts (as the
    log would read them) and every block, value and dtype, twice (blocks restart at sample 0)."""
    assert sorted(source.names()) == sorted(reference.names())
    for name in names:
        assert source.layout(name) == reference.layout(name), name
    assert source.layout("no/such/channel") is None
    for _ in range(2):
        got, want = list(source.blocks(names, rows)), list(reference.blocks(names, rows))
        assert len(got) == len(want)
        for a, b in zip(got, want):
            assert set(a) == set(names)
            for name in names:
                assert a[name].dtype == b[name].dtype and np.array_equal(a[name], b[name]), name


def test_log_source_blocks_are_the_rows_of_each_channel() -> None:
    from injurycli.files.readers import LogData

    t = np.arange(7) * 0.5
    x = np.arange(21, dtype=np.float32).reshape(7, 3)
    src = LogSource(LogData("x", "csv", {"time": t, "a": x}))
    blocks = list(src.blocks(["time", "a"], 3))
    assert [b["time"].tolist() for b in blocks] == [[0, 0.5, 1.0], [1.5, 2.0, 2.5], [3.0]]
    assert np.array_equal(np.concatenate([b["a"] for b in blocks]), x)
    assert blocks[0]["a"].dtype == np.float32
    assert src.layout("a") == (np.dtype(np.float32), (7, 3)) and src.layout("b") is None


def test_hdf5_source_slices_the_file(tmp_path: Path) -> None:
    path = write_h5(tmp_path / "fall.h5", hand_checked_log(n=101))
    source = open_source(path)
    assert source.format == "hdf5" and source.attrs[""] == {}
    names = ["time", "bodies/head/acceleration", "joints/neck/force_on_child"]
    with LogSource(read_log(path)) as reference:
        for rows in (1, 7, 101, 500):
            check_source(source, reference, names, rows)
    source.close()


@pytest.mark.usefixtures("csv_engine")
def test_the_csv_chunk_source_keeps_the_contract(tmp_path: Path) -> None:
    for name in ("fall.csv", "fall.csv.gz"):
        path = write_csv(tmp_path / name, hand_checked_log(n=11))
        source = open_source(path)
        names = [n for n in source.names() if n.startswith(("time", "bodies/head", "joints/neck"))]
        with LogSource(read_log(path)) as reference:
            for rows in (1, 4, 11, 50):
                check_source(source, reference, names, rows)
        source.close()



@pytest.mark.parametrize("layout", [
    {"dtype": "<f4"}, {"dtype": ">f8"}, {"dtype": "<i2"}, {"dtype": "<f8"},
    {"dtype": "<f4", "userblock": 1024}, {"dtype": "<f4", "chunks": (7, 3)},
    {"dtype": "<f4", "chunks": (16, 3), "compression": "gzip"},
])
def test_blocks_read_straight_from_the_file_or_through_hdf5(tmp_path: Path, layout: dict) -> None:
    """A contiguous dataset is read from the file's bytes (FileRows), a chunked or compressed one
    through HDF5: the same blocks as h5py's slices either way, and as float64 the same values
    as the checks' conversion."""
    import h5py

    from injurycli.files.chunks import FileRows

    x = (np.arange(303) * 7 % 101 - 50).reshape(101, 3).astype(layout["dtype"])
    path = tmp_path / "rows.h5"
    with h5py.File(path, "w", userblock_size=layout.get("userblock", 0)) as f:
        f["time"] = np.arange(101) * 1e-3
        f.create_dataset("a", data=x, chunks=layout.get("chunks"), compression=layout.get("compression"))
    source = open_source(path)
    with h5py.File(path, "r") as f:
        raw = FileRows.of(f["a"])
        assert (raw is None) == ("chunks" in layout)
        if raw is not None:
            assert raw(5, 9).dtype == x.dtype and np.array_equal(raw(5, 9), x[5:9])
            raw.close()
    for rows in (1, 10, 101):
        blocks = list(source.blocks(["time", "a"], rows))
        assert np.array_equal(np.concatenate([b["a"] for b in blocks]), x)
        assert all(b["a"].dtype == x.dtype for b in blocks)
    source.close()


def test_blocks_given_back_are_read_into_again_and_hold_the_later_rows(tmp_path: Path) -> None:
    """An HDF5 source reads a block into the arrays of a block given back (``release``) when it
    has their shape: the rows read are the later ones; float64 arrays, which the checks may keep
    as the checked ones, are never read into again."""
    import h5py

    x = (np.arange(3030) * 7 % 101 - 50).reshape(1010, 3).astype("<f4")
    path = tmp_path / "rows.h5"
    with h5py.File(path, "w") as f:
        f["time"] = np.arange(1010) * 1e-3
        f["a"] = x
    source = open_source(path)
    seen, got = [], []
    for block in source.blocks(["time", "a"], 100):
        assert not any(np.shares_memory(block["time"], t) for t, _ in seen)
        seen.append((block["time"], block["a"]))
        got.append(block["a"].copy())  # as read, before the next block may be read into it
        source.release(block)
    assert np.array_equal(np.concatenate(got), x)
    assert any(np.shares_memory(seen[0][1], a) for _, a in seen[1:])  # read into again
    assert not any(np.shares_memory(seen[-1][1], a) for _, a in seen[:-1])  # the last, shorter: new
    source.close()


def test_read_ahead_hands_on_items_in_order_and_errors_where_they_fall() -> None:
    import threading

    from injurycli.core.stream import read_ahead

    def made(n: int, fail_at: int | None = None):  # noqa: ANN202
        for k in range(n):
            if k == fail_at:
                raise LogError("bad value at sample 7", file="x.h5", key="a")
            yield k

    assert list(read_ahead(made(50))) == list(range(50))
    got = []
    with pytest.raises(LogError, match="sample 7"):
        for k in read_ahead(made(50, fail_at=5)):
            got.append(k)
    assert got == [0, 1, 2, 3, 4]
    before = threading.active_count()
    ahead = read_ahead(made(10 ** 6))
    assert next(ahead) == 0
    ahead.close()  # the consumer stops early: the thread ends too
    assert threading.active_count() == before


def test_read_ahead_makes_items_in_the_consumers_context() -> None:
    import contextvars

    from injurycli.core.stream import read_ahead

    var: contextvars.ContextVar[str] = contextvars.ContextVar("var", default="unset")
    var.set("consumer's")
    assert list(read_ahead(var.get() for _ in range(3))) == ["consumer's"] * 3

# --- the scans: the whole-log kernels over chunks ---------------------------------------

from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

from injurycli.core.hic import hic_checked  # noqa: E402
from injurycli.core.stream import HicScan, LagScan, TimeScan, TimeSummary, WindowScan  # noqa: E402
from injurycli.core.window import window_max_checked  # noqa: E402


def split(n: int, sizes: list[int]) -> list[slice]:
    """Consecutive slices of ``n`` samples, of the sizes drawn (cycled), the last what is left."""
    out, start, k = [], 0, 0
    while start < n:
        out.append(slice(start, start + sizes[k % len(sizes)]))
        start, k = start + sizes[k % len(sizes)], k + 1
    return out


@st.composite
def signals(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, float, list[slice]]:
    """A time channel (uniform or uneven steps), a signal >= 0 with flat and zero stretches
    (ties), a window (whole steps or not, longer than the log or not) and a chunking."""
    n = draw(st.integers(2, 160))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    if draw(st.booleans()):
        t = np.arange(n) * 1e-3 + draw(st.sampled_from([0.0, 0.25]))
    else:
        t = rng.uniform(0, 1) + np.concatenate([[0.0], np.cumsum(rng.uniform(2e-4, 2e-3, n - 1))])
    v = np.abs(rng.normal(0, 50, n)) * (rng.uniform(size=n) > 0.2)
    if draw(st.booleans()):
        v[: n // 2] = draw(st.sampled_from([0.0, 3.0]))
    window = draw(st.sampled_from([0.001, 0.003, 0.0035, 0.015, 0.036, 0.5]))
    sizes = draw(st.lists(st.integers(1, n), min_size=1, max_size=4))
    return t, v, window, split(n, sizes)


def summarised(t: np.ndarray, window: float, chunks: list[slice]) -> "TimeSummary":
    """The two passes over a time channel's chunks: its summary, with the window's lag."""
    scan = TimeScan()
    for s in chunks:
        scan.push(t[s])
    lags = LagScan(scan.summary, [window], [])
    for s in chunks:
        lags.push(t[s])
    return lags.finish()


@settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(signals())
def test_scans_equal_the_whole_log_kernels_bit_for_bit(jit_mode: str, case: tuple) -> None:
    t, v, window, chunks = case
    summary = summarised(t, window, chunks)
    assert summary.n == t.size and summary.t0 == t[0] and summary.t1 == t[1] and summary.end == t[-1]
    steps = np.diff(t)
    assert summary.max_step == steps.max() and summary.at == int(np.argmax(steps))
    windows, hics = WindowScan(window, summary, rows=2), HicScan(window, summary)
    rows = np.stack([v, v[::-1]])  # two signals sharing the time: one scan
    for s in chunks:
        windows.push(t[s], rows[:, s])
        hics.push(t[s], v[s])
    assert windows.result() == [window_max_checked(t, v, window), window_max_checked(t, v[::-1], window)]
    assert hics.result() == hic_checked(t, v, window)


@st.composite
def impacts(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, float, list[slice]]:
    """A long log (uniform or uneven steps) of impact-like signals: noise, a few bursts,
    flat and repeated stretches (ties), sometimes below zero; a window and a chunking."""
    n = draw(st.integers(500, 4000))
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    if draw(st.booleans()):
        t = np.arange(n) * 3e-4 + 0.35
    else:
        t = np.concatenate([[0.0], np.cumsum(rng.uniform(1e-4, 6e-4, n - 1))])
    v = np.abs(rng.normal(0, 1, n))
    for _ in range(int(rng.integers(1, 4))):
        at, width = int(rng.integers(0, n)), int(rng.integers(5, 80))
        v[at:at + width] += rng.uniform(5, 100) * np.hanning(len(v[at:at + width]) + 2)[1:-1]
    if draw(st.booleans()):
        v[n // 3: n // 3 + 700] = np.tile(v[:100], 7)[: len(v[n // 3: n // 3 + 700])]  # repeats: equal windows
    if draw(st.booleans()):
        v -= draw(st.sampled_from([0.5, 50.0]))  # below zero: no bounds, every window evaluated
    window = draw(st.sampled_from([0.003, 0.0035, 0.01, 0.015, 0.036]))
    sizes = draw(st.lists(st.integers(1, n), min_size=1, max_size=4))
    return t, v, window, split(n, sizes)


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(impacts())
def test_window_scans_skip_blocks_and_still_equal_the_whole_log(jit_mode: str, monkeypatch, case: tuple) -> None:
    """With the numpy kernels (blocks bounded and skipped) and with the compiled ones (every
    window evaluated), against the whole log's numpy kernels."""
    t, v, window, chunks = case
    summary = summarised(t, window, chunks)
    rows = np.stack([v, v[::-1], np.roll(v, 7)])
    windows = WindowScan(window, summary, rows=3)
    for s in chunks:
        windows.push(t[s], rows[:, s])
    got = windows.result()
    monkeypatch.setenv("INJURYCLI_JIT", "0")
    expected = [window_max_checked(t, r, window) for r in rows]
    monkeypatch.setenv("INJURYCLI_JIT", "1" if jit_mode == "numba" else "0")  # for the next example
    assert got == expected


def test_window_scans_skip_the_blocks_below_the_peak(monkeypatch) -> None:
    """A burst early, then noise far below it and a lower burst: most later windows are never
    evaluated, and the peak is still the whole log's (the numpy kernels: compiled ones evaluate
    every window, which costs them less than the bounds)."""
    monkeypatch.setenv("INJURYCLI_JIT", "0")
    rng = np.random.default_rng(11)
    n = 6000
    t = np.arange(n) * 3e-4
    v = np.abs(rng.normal(0, 1, n))
    v[300:340] += 80.0
    v[4000:4040] += 79.0  # a second burst, a little lower
    for window, every in ((0.01, 2 * n), (0.015, n)):  # a window of no whole steps (two sets), and of 50
        summary = summarised(t, window, [slice(0, n)])
        windows = WindowScan(window, summary, rows=1)
        for start in range(0, n, 500):
            windows.push(t[start:start + 500], v[None, start:start + 500])
        whole = window_max_checked(t, v, window)
        assert windows.result() == [whole] and whole.t0 < t[340]
        assert windows.evaluated < every / 4


# --- whole logs: streamed equals in memory ----------------------------------------------

import json  # noqa: E402

from injurycli.api import check_file, score_file  # noqa: E402
from injurycli.core.errors import InjuryError, LogError  # noqa: E402
from injurycli.core.roles import JOINT_ROLES, SEGMENT_ROLES  # noqa: E402
from injurycli.files.readers import LogData  # noqa: E402
from injurycli.files.schema import load_schema  # noqa: E402
from injurycli.files.stream import CHUNK_FACTOR, block_log, row_bytes, stream_score  # noqa: E402
from injurycli.api import _load_and_score  # noqa: E402

LEGS = ("upper_leg_l", "upper_leg_r", "lower_leg_l", "lower_leg_r")


def random_log(rng: np.random.Generator, n: int, uniform: bool) -> dict:
    """Every channel of the canonical layout (all seventeen measures available), random:
    impact-like bursts on noise, unit quaternions, one joint given on one side only."""
    dt = 5e-4
    t = np.arange(n) * dt if uniform else np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 1.4, n - 1) * dt)])
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    arrays: dict[str, np.ndarray] = {"time": t}
    attrs: dict[str, dict] = {"": {}}
    for role in SEGMENT_ROLES:
        a = rng.normal(0, 30, (n, 3))
        burst = slice(int(rng.integers(0, n)), None)
        a[burst] *= rng.uniform(1, 20)
        arrays[f"bodies/{role}/acceleration"] = a
        arrays[f"bodies/{role}/orientation"] = q.copy() if role != "chest" else q[:, [1, 0, 3, 2]]
        if role in LEGS:
            attrs[f"bodies/{role}"] = {"mass": float(rng.uniform(2, 12)), "long_axis": [0.0, 0.1, 1.0]}
    for k, role in enumerate(JOINT_ROLES):
        arrays[f"joints/{role}/force_on_child"] = rng.normal(0, 800, (n, 3))
        if k != 1:
            arrays[f"joints/{role}/force_on_parent"] = rng.normal(0, 800, (n, 3))
    return {"arrays": arrays, "attrs": attrs}


def in_memory(log: dict, name: str = "x.h5") -> LogData:
    """A log read whole: arrays of its own, as a reader gives (the checks convert them in place)."""
    return LogData(name, "hdf5", {k: v.copy() for k, v in log["arrays"].items()}, log["attrs"])


def exact(report) -> str:  # noqa: ANN001
    """Every figure of a report, as repr (equal strings: equal bits)."""
    return json.dumps(report.to_dict(), sort_keys=True)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(n=st.integers(2, 90), seed=st.integers(0, 2 ** 32 - 1), uniform=st.booleans(),
       hic=st.sampled_from(["standard", "fixed"]), sizes=st.lists(st.integers(1, 130), min_size=1, max_size=3),
       guard=st.sampled_from([None, True, False]))
def test_streamed_report_equals_in_memory_bit_for_bit(n: int, seed: int, uniform: bool, hic: str,
                                                      sizes: list[int], guard: bool | None) -> None:
    from injurycli.core.scoring import score_character
    from injurycli.files.assemble import assemble

    log = random_log(np.random.default_rng(seed), n, uniform)
    schema = load_schema("canonical")
    try:
        data = assemble(in_memory(log), schema)
        whole = score_character(data.character, criteria=schema.criteria, hic=hic, aggregate="top3",  # type: ignore[arg-type]
                                file="x.h5", schema="canonical", warnings=data.warnings, guard=guard)
    except InjuryError as exc:
        with pytest.raises(InjuryError) as streamed_error:
            stream_score(LogSource(in_memory(log)), schema, rows=sizes[0], hic=hic, aggregate="top3", guard=guard)
        assert str(streamed_error.value) == str(exc)
        return
    for rows in sizes + [1]:
        streamed = stream_score(LogSource(in_memory(log)), schema, rows=rows, hic=hic, aggregate="top3", guard=guard)
        assert exact(streamed.report) == exact(whole), rows
    assert len([m for m in whole.measures.values() if m.available]) == 17


def write_log(path: Path, log: dict) -> Path:
    import h5py

    with h5py.File(path, "w") as f:
        for name, arr in log["arrays"].items():
            f[name] = arr
        for group, values in log["attrs"].items():
            for key, value in values.items():
                (f[group] if group else f).attrs[key] = value
    return path


def budget_for(path: Path, rows: int) -> int:
    """The memory budget that scores ``path`` in chunks of ``rows`` samples."""
    from injurycli.files.stream import CHUNK_FACTOR, block_log, row_bytes

    source = open_source(path)
    per_row = row_bytes(block_log(source, {}), load_schema("canonical"))
    source.close()
    return rows * per_row * CHUNK_FACTOR


def test_score_file_beyond_the_budget_streams_the_hdf5_file(tmp_path: Path) -> None:
    log = random_log(np.random.default_rng(7), 400, uniform=True)
    path = write_log(tmp_path / "big.h5", log)
    whole = score_file(path, memory_budget=None)
    for rows in (3, 37, 399):
        streamed = score_file(path, memory_budget=budget_for(path, rows))
        assert exact(streamed) == exact(whole)
    _, _, data, _ = _load_and_score(path, schema=None, allow_coarse=False, stdin=None,
                                    memory_budget=budget_for(path, 37))
    assert type(data).__name__ == "Streamed"
    assert check_file(path, memory_budget=budget_for(path, 5)) == check_file(path, memory_budget=None)


def bad(log: dict, name: str, row: int, value: float, column: int = 0) -> dict:
    arrays = dict(log["arrays"])
    arrays[name] = arrays[name].copy()
    arrays[name][row, column] = value
    return {"arrays": arrays, "attrs": log["attrs"]}


@pytest.mark.parametrize("name,row,value", [
    ("bodies/pelvis/acceleration", 271, np.nan),
    ("joints/ankle_r/force_on_child", 5, 3e12),
    ("bodies/upper_leg_l/orientation", 300, 4.0),
])
def test_a_bad_value_gets_the_whole_logs_message(tmp_path: Path, name: str, row: int, value: float) -> None:
    path = write_log(tmp_path / "bad.h5", bad(random_log(np.random.default_rng(3), 400, True), name, row, value))
    assert f"sample {row} (t = " in streamed_error(path, (7, 50, 128))


def streamed_error(path: Path, chunk_rows: tuple[int, ...]) -> str:
    """The LogError scoring ``path`` whole raises, checked to be word for word the one it
    raises streamed in chunks of each of ``chunk_rows`` samples."""
    with pytest.raises(LogError) as whole:
        score_file(path, memory_budget=None)
    for rows in chunk_rows:
        with pytest.raises(LogError) as streamed:
            score_file(path, memory_budget=budget_for(path, rows))
        assert str(streamed.value) == str(whole.value)
    return str(whole.value)


def test_an_hdf5_logs_time_is_read_once_before_the_scoring_pass(tmp_path: Path, monkeypatch) -> None:
    """Its ends read first, the lags are found in the time's first pass: one pass, the same
    report; with a bad first or last time, the whole log's error."""
    from injurycli.files import stream

    passes, before_scoring = [], []
    times, characters = stream._Reader.times, stream._Reader.characters
    monkeypatch.setattr(stream._Reader, "times", lambda self: (passes.append(1), times(self))[1])
    monkeypatch.setattr(stream._Reader, "characters",
                        lambda self, *a: (before_scoring.append(len(passes)), characters(self, *a))[1])
    log = random_log(np.random.default_rng(8), 300, uniform=True)
    path = write_log(tmp_path / "once.h5", log)
    whole = score_file(path, memory_budget=None)
    assert exact(score_file(path, memory_budget=budget_for(path, 41))) == exact(whole)
    assert before_scoring == [1]  # (the artefact guard reads the time again, to find its windows)
    for row, value in ((0, np.nan), (299, np.nan), (299, 0.0), (0, 1e300)):
        broken = {"arrays": dict(log["arrays"], time=log["arrays"]["time"].copy()), "attrs": log["attrs"]}
        broken["arrays"]["time"][row] = value
        assert "time" in streamed_error(write_log(tmp_path / "t.h5", broken), (41, 299))


def test_time_errors_across_a_chunk_boundary(tmp_path: Path) -> None:
    log = random_log(np.random.default_rng(4), 400, True)
    for t_bad in (log["arrays"]["time"][99], np.inf):
        broken = {"arrays": dict(log["arrays"], time=log["arrays"]["time"].copy()), "attrs": log["attrs"]}
        broken["arrays"]["time"][100] = t_bad
        path = write_log(tmp_path / "t.h5", broken)
        with pytest.raises(LogError) as whole:
            score_file(path, memory_budget=None)
        assert "sample 100" in str(whole.value)
        for rows in (100, 33):
            with pytest.raises(LogError) as streamed:
                score_file(path, memory_budget=budget_for(path, rows))
            assert str(streamed.value) == str(whole.value)


def test_layout_errors_name_the_whole_shape(tmp_path: Path) -> None:
    log = random_log(np.random.default_rng(5), 400, True)
    short = {"arrays": dict(log["arrays"]), "attrs": log["attrs"]}
    short["arrays"]["joints/neck/force_on_child"] = log["arrays"]["joints/neck/force_on_child"][:390]
    wide = {"arrays": dict(log["arrays"]), "attrs": log["attrs"]}
    wide["arrays"]["bodies/head/acceleration"] = np.zeros((400, 4))
    for case, text in ((short, "has 390 samples, time has 400"), (wide, "expected (400, 3), found (400, 4)")):
        path = write_log(tmp_path / "l.h5", case)
        with pytest.raises(LogError) as whole:
            score_file(path, memory_budget=None)
        with pytest.raises(LogError) as streamed:
            score_file(path, memory_budget=budget_for(path, 10))
        assert text in str(whole.value) and str(streamed.value) == str(whole.value)


@pytest.mark.parametrize("options,needle", [
    ({"filter": "j211"}, "filtering (CFC"),
    ({"extra": ("crash",)}, "the extra measure sets"),
])
def test_what_is_not_streamed_is_an_error_naming_the_budget(tmp_path: Path, options: dict, needle: str) -> None:
    path = write_log(tmp_path / "f.h5", random_log(np.random.default_rng(6), 400, True))
    score_file(path, memory_budget=None, **options)  # fine in memory
    with pytest.raises(InjuryError) as exc:
        score_file(path, memory_budget=budget_for(path, 10), **options)
    assert needle in str(exc.value) and "--memory-budget" in str(exc.value) and str(path) in str(exc.value)


def test_coarse_sampling_gets_the_same_error_and_warning(tmp_path: Path) -> None:
    log = random_log(np.random.default_rng(8), 400, True)
    t = log["arrays"]["time"].copy()
    t[250:] += 0.004  # one step of 4.5 ms at sample 250
    path = write_log(tmp_path / "c.h5", {"arrays": dict(log["arrays"], time=t), "attrs": log["attrs"]})
    with pytest.raises(LogError) as whole:
        score_file(path, memory_budget=None)
    with pytest.raises(LogError) as streamed:
        score_file(path, memory_budget=budget_for(path, 16))
    assert "sample 250" in str(whole.value) and str(streamed.value) == str(whole.value)
    allowed = score_file(path, memory_budget=None, allow_coarse=True)
    assert exact(score_file(path, memory_budget=budget_for(path, 16), allow_coarse=True)) == exact(allowed)


def test_the_command_line_takes_a_memory_budget(tmp_path: Path) -> None:
    import subprocess
    import sys

    path = write_log(tmp_path / "cli.h5", random_log(np.random.default_rng(9), 400, True))

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "injurycli", "-f", "ndjson", *args, str(path)],
                              capture_output=True, text=True)

    whole = run("--memory-budget", "none")
    assert whole.returncode in (0, 1) and json.loads(whole.stdout)["file"] == str(path)
    for budget in ("0", "20K", "1.5m"):
        assert run("--memory-budget", budget).stdout == whole.stdout
    assert run("--memory-budget", "20K", "--guard").stdout == run("--memory-budget", "none", "--guard").stdout
    refused = run("--memory-budget", "20K", "--filter", "j211")
    assert refused.returncode == 2 and "--memory-budget" in refused.stderr
    assert run("--memory-budget", "5 apples").returncode == 2


@pytest.mark.usefixtures("csv_engine")
def test_a_csv_log_beyond_the_budget_streams_from_its_chunk_source(tmp_path: Path) -> None:
    log = random_log(np.random.default_rng(10), 300, uniform=False)
    names, columns = [], []
    for name, arr in log["arrays"].items():
        if arr.ndim == 1:
            names.append(name)
            columns.append(arr[:, None])
        else:
            names += [f"{name}.{c}" for c in ("wxyz" if arr.shape[1] == 4 else "xyz")]
            columns.append(arr)
    lines = [f"# {group}/{key}: {value}" for group, values in log["attrs"].items() if group
             for key, value in values.items()]
    path = tmp_path / "big.csv"
    with path.open("w") as fh:
        fh.write("\n".join(lines) + "\n" + ",".join(names) + "\n")
        np.savetxt(fh, np.hstack(columns), fmt="%.17g", delimiter=",")
    whole = score_file(path, memory_budget=None, guard=True)
    source = open_source(path)
    per_row = row_bytes(block_log(source, {}), load_schema("canonical"))
    source.close()
    for rows in (1, 64):
        assert exact(score_file(path, memory_budget=rows * per_row * CHUNK_FACTOR, guard=True)) == exact(whole)


def test_a_csv_is_never_read_in_blocks_larger_than_its_chunks(tmp_path: Path, monkeypatch) -> None:
    """A CSV block is every column of its rows, so the passes over its time channel read
    blocks of the scoring pass's rows; an HDF5 log's time channel alone is read in larger
    blocks (the same bytes as a chunk of every channel). Both score as in memory."""
    from injurycli.files.readers.csv import CsvSource

    log = hand_checked_log(n=400)
    asked: dict[str, list[tuple[int, int]]] = {"csv": [], "hdf5": []}

    def spy(kind: str, blocks):
        def recorded(self, names, rows):
            asked[kind].append((len(names), rows))
            return blocks(self, names, rows)
        return recorded

    monkeypatch.setattr(CsvSource, "blocks", spy("csv", CsvSource.blocks))
    monkeypatch.setattr(LogSource, "blocks", spy("hdf5", LogSource.blocks))
    for kind, path in (("csv", write_csv(tmp_path / "big.csv", log)), ("hdf5", write_h5(tmp_path / "big.h5", log))):
        whole = score_file(path, memory_budget=None)
        assert exact(score_file(path, memory_budget=budget_for(path, 37))) == exact(whole)
        time_only = [rows for width, rows in asked[kind] if width == 1]
        assert time_only and max(rows for _, rows in asked[kind]) >= 37
        if kind == "csv":
            assert max(rows for _, rows in asked[kind]) == 37
        else:
            assert min(time_only) > 37


def test_float32_chunks_checked_into_reused_arrays_equal_in_memory(jit_mode: str) -> None:
    """A log stored as float32 (as recorders write): each later chunk is converted into the
    arrays of the one before it (core/workspace.py Arena), and a measure whose signal is
    a view of those arrays is copied before the next chunk overwrites them."""
    from injurycli.core import catalogue
    from injurycli.core.catalogue import Defaults, Measure, Needs
    from injurycli.core.scoring import score_character
    from injurycli.files.assemble import assemble

    log = random_log(np.random.default_rng(11), 400, True)
    log["arrays"] = {k: v if k == "time" else v.astype(np.float32) for k, v in log["arrays"].items()}
    view = Measure("D_XV", region="torso", unit="m/s2", signal=lambda ch: ch.segments["chest"].acceleration[:, 2],
                   needs=Needs(acceleration=("chest",)), criteria=Defaults(window=0.003, iarv=1e9))
    catalogue.register(view)
    try:
        schema = load_schema("canonical")
        data = assemble(in_memory(log), schema)
        whole = score_character(data.character, criteria=schema.criteria, file="x.h5", schema="canonical",
                                warnings=data.warnings)
        for rows in (7, 64, 399):
            streamed = stream_score(LogSource(in_memory(log)), schema, rows=rows)
            assert exact(streamed.report) == exact(whole), rows
        a = log["arrays"]["bodies/chest/acceleration"][:, 2].astype(float)  # the view's 3 ms window by hand
        t = log["arrays"]["time"]
        best = max(float(np.sum((a[i:i + 6] + a[i + 1:i + 7]) * np.diff(t[i:i + 7]))) / 2 for i in range(t.size - 6)) / 0.003
        assert whole.measures["D_XV"].peak == pytest.approx(best, rel=1e-9)
    finally:
        catalogue.unregister("D_XV")


def test_the_guards_sample_counts_by_bisection_equal_searchsorted_over_the_whole_time(tmp_path: Path) -> None:
    """The samples before (and at or before) each time: bisected a sample at a time from a source
    with rows, counted in a pass over the blocks from one without, both numpy's searchsorted
    over the whole time (uneven steps)."""
    from injurycli.files.stream import _Reader

    log = random_log(np.random.default_rng(5), 300, False)
    schema = load_schema("canonical")
    checked = log["arrays"]["time"]
    times = [checked[0] - 1.0, checked[0], checked[7], (checked[7] + checked[8]) / 2, checked[-1], checked[-1] + 1.0]
    expected = (np.searchsorted(checked, times, side="left").tolist(),
                np.searchsorted(checked, times, side="right").tolist())
    source = LogSource(in_memory(log))
    reader = _Reader(source, schema, 16)
    assert reader.counts(times, times, 300) == expected
    source.rows = None  # as a source without rows: one pass over its blocks
    assert reader.counts(times, times, 300) == expected
    assert expected[0][2] == 7 and expected[1][2] == 8
