"""injury-score report: the HTML page (read back with an HTML parser), decimation, batches, PNGs."""

from __future__ import annotations

import csv
import json
import struct
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from injurycli.core.criteria import default_criteria
from injurycli.views.decimate import minmax_decimate
from injurycli.views.figures import score_colour
from injurycli.views.html import PIXELS
from conftest import errors
from logmaker import EXPECTED, G, const, hand_checked_log, small_log, write_h5

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "docs" / "study" / "trials.csv"
REGION_OF = {c.id: c.region for c in default_criteria()}


class Page(HTMLParser):
    """Every element with its attributes, its parent and the text inside it."""

    VOID = {"meta", "br", "img", "input", "link"}

    def __init__(self, text: str):
        super().__init__()
        self.elements: list[dict] = []
        self._open: list[dict] = []
        self.feed(text)

    def _element(self, tag, attrs) -> dict:
        el = {"tag": tag, **{k: (v or "") for k, v in attrs}, "text": "",
              "parent": self._open[-1] if self._open else None}
        self.elements.append(el)
        return el

    def handle_starttag(self, tag, attrs):
        el = self._element(tag, attrs)
        if tag not in self.VOID:
            self._open.append(el)

    def handle_startendtag(self, tag, attrs):
        self._element(tag, attrs)

    def handle_endtag(self, tag):
        while self._open:
            if self._open.pop()["tag"] == tag:
                break

    def handle_data(self, data):
        for el in self._open:
            el["text"] += data

    def find(self, tag: str, **attrs) -> list[dict]:
        return [el for el in self.elements
                if el["tag"] == tag and all(el.get(k.replace("_", "-")) == v for k, v in attrs.items())]

    def inside(self, parent: dict, cls: str) -> list[dict]:
        return [el for el in self.elements if el["parent"] is parent and has_class(el, cls)]


def has_class(el: dict, cls: str) -> bool:
    return cls in el.get("class", "").split()


def _report(run, tmp_path, *sources, args=()) -> tuple[object, Page, str]:
    out = tmp_path / "report.html"
    result = run("report", *sources, "-o", out, *args)
    text = out.read_text()
    return result, Page(text), text


@pytest.fixture(scope="module")
def fall(tmp_path_factory) -> Path:
    log = hand_checked_log()
    log["attrs"] = {"engine": "hand <b>engine</b>", "timestep": 0.0005}
    return write_h5(tmp_path_factory.mktemp("fall") / "fall.h5", log)


def test_minmax_decimation_keeps_every_pixels_extremes():
    rng = np.random.default_rng(12)
    t = np.cumsum(rng.uniform(0.5, 1.5, 100_003)) * 1e-4  # uneven steps
    v = rng.standard_normal(t.size).cumsum()
    v[54_321] += 500.0  # a one-sample spike
    pixels = 300
    td, vd = minmax_decimate(t, v, pixels)
    assert td.size <= 2 * pixels + 2
    assert np.all(np.diff(td) > 0)
    index = np.searchsorted(t, td)
    np.testing.assert_array_equal(t[index], td)  # samples of the input, never averages
    np.testing.assert_array_equal(v[index], vd)
    assert (td[0], td[-1]) == (t[0], t[-1])
    assert vd.max() == v.max() and td[np.argmax(vd)] == t[54_321]
    assert vd.min() == v.min()
    # per pixel column (equal spans of time), the same range of values as the full signal
    edges = np.linspace(t[0], t[-1], pixels + 1)
    full = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, pixels - 1)
    kept = np.clip(np.searchsorted(edges, td, side="right") - 1, 0, pixels - 1)
    for col in rng.choice(pixels, 40, replace=False):
        assert vd[kept == col].max() == v[full == col].max()
        assert vd[kept == col].min() == v[full == col].min()


def test_short_signals_are_drawn_whole():
    t, v = np.arange(10.0), np.arange(10.0) ** 2
    td, vd = minmax_decimate(t, v, 5)
    np.testing.assert_array_equal(td, t)
    np.testing.assert_array_equal(vd, v)
    with pytest.raises(ValueError):
        minmax_decimate(t, v, 0)


def test_score_colours_run_green_to_red_at_the_iarv():
    def rgb(c):
        return tuple(int(c[k:k + 2], 16) for k in (1, 3, 5))
    r0, g0, _ = rgb(score_colour(0.0))
    r1, g1, _ = rgb(score_colour(1.0))
    assert g0 > 2 * r0 and r1 > 2 * g1
    reds = [rgb(score_colour(s))[0] - rgb(score_colour(s))[1] for s in np.linspace(0, 1, 11)]
    assert reds == sorted(reds)  # redder all the way to the IARV
    assert score_colour(1.0) == score_colour(7.5)


def test_one_log_page_shows_body_map_timelines_provenance(run, tmp_path, fall):
    result, page, text = _report(run, tmp_path, fall)
    assert result.exit_code == 0, result.stderr
    # the body map: every region, coloured by its score (the largest of its measures, by hand)
    shapes = [el for el in page.elements if has_class(el, "region")]
    assert len(shapes) == 10
    for el in shapes:
        expected = max(v for mid, v in EXPECTED.items() if REGION_OF[mid] == el["data-region"])
        assert float(el["data-score"]) == pytest.approx(expected, rel=1e-6)
        assert el["fill"] == score_colour(float(el["data-score"]))
    # a timeline per measure, each with its peak window where the table says
    svgs = [el for el in page.find("svg") if has_class(el, "timeline")]
    assert sorted(el["data-measure"] for el in svgs) == sorted(EXPECTED)
    rows = {el["data-measure"]: el for el in page.find("tr") if el.get("data-measure")}
    windows = [el for el in page.elements if has_class(el, "peak-window")]
    assert len(windows) == 17
    for svg_el, rect in zip(svgs, windows):
        t_min, t_max = float(svg_el["data-t-min"]), float(svg_el["data-t-max"])
        x_min, x_max = float(svg_el["data-x-min"]), float(svg_el["data-x-max"])
        t0 = t_min + (float(rect["x"]) - x_min) / (x_max - x_min) * (t_max - t_min)
        shown = page.inside(rows[svg_el["data-measure"]], "window")[0]["text"]  # "0.2000–0.2030"
        start = float(shown.split("\u2013")[0])
        assert t0 == pytest.approx(start, abs=5e-5 + (t_max - t_min) / (x_max - x_min))
    # the chest's IARV level is 60 g, drawn at 60 on its axis
    chest_level = [el for el in page.elements if has_class(el, "iarv-level")][3]
    assert float(chest_level["data-value"]) == 60.0
    # provenance: the log's attributes, escaped
    assert "hand &lt;b&gt;engine&lt;/b&gt;" in text and "<b>engine</b>" not in text
    provenance = {el["text"] for el in page.find("td")}
    assert {"timestep", "0.0005", "engine"} <= provenance
    # self-contained: nothing fetched
    assert not [el for el in page.elements if el.get("src") or el["tag"] == "link"]
    assert not [el for el in page.find("a") if not el.get("href", "#").startswith("#")]
    assert "http" not in text.replace('xmlns="http://www.w3.org/2000/svg"', "")


def test_notes_and_warnings_are_listed(run, tmp_path, fall):
    result, page, text = _report(run, tmp_path, fall)
    record = json.loads(run("-f", "json", fall).stdout)
    items = [el["text"] for el in page.find("li")]
    notes = [f"{mid}: {n}" for mid, m in record["measures"].items() for n in m.get("notes", [])]
    assert record["warnings"] and notes  # the hand-checked log has both
    assert items == record["warnings"] + notes
    assert any("wrist_r" in i and "Newton" in i for i in items)


def test_large_logs_are_decimated_without_hiding_the_peak(run, tmp_path):
    n, dt = 200_001, 1e-5  # 2 s at 100 kHz
    t = np.arange(n) * dt
    a = const(n, (0, 0, 2 * G))
    a[123_457, 2] = 900 * G  # one sample
    log = {"time": t, "bodies": {"chest": {"acceleration": a}}, "joints": {}, "attrs": {}}
    result, page, _ = _report(run, tmp_path, write_h5(tmp_path / "long.h5", log))
    assert result.exit_code == 0, result.stderr
    line = next(el for el in page.find("polyline") if has_class(el, "signal"))
    points = np.array([[float(c) for c in p.split(",")] for p in line["points"].split()])
    assert len(points) <= 2 * PIXELS + 2
    svg_el = next(el for el in page.find("svg") if el.get("data-measure") == "D_C")
    lowest_y = points[:, 1].min()  # y grows downwards: the drawn peak
    x_min, x_max = float(svg_el["data-x-min"]), float(svg_el["data-x-max"])
    t_peak = float(points[np.argmin(points[:, 1]), 0] - x_min) / (x_max - x_min) * 2.0
    assert t_peak == pytest.approx(t[123_457], abs=2.0 / PIXELS)
    assert lowest_y < points[0, 1] - 100  # far above the 2 g baseline


def test_batch_report_links_every_log_and_the_study(run, tmp_path, fall):
    small = write_h5(tmp_path / "small.h5", small_log())
    result, page, _ = _report(run, tmp_path, fall, small, STUDY)
    assert result.exit_code == 0, result.stderr
    with STUDY.open() as fh:
        trials = list(csv.DictReader(fh))
    links = [el for el in page.find("a")]
    assert len(links) == 2 + len(trials) == 32
    ids = {el["id"] for el in page.find("section")}
    assert {el["href"][1:] for el in links} == ids
    summary = next(el for el in page.find("table") if has_class(el, "summary"))
    assert "sortable" in summary["class"]
    # the study's falls, with their D_AVG (mean) and neck (max of D_NC, D_NT) from trials.csv
    sections = {el["data-file"]: el for el in page.find("section")}
    for trial in trials[:5]:
        section = sections[f"trial {trial['trial']}"]
        assert trial["height_m"] in section["text"]
        neck = max(float(trial["D_NC"]), float(trial["D_NT"]))
        assert f"{neck:.3f}" in section["text"]
    dists = [el for el in page.find("svg") if has_class(el, "distribution")]
    assert len(dists) == 17
    assert {int(el["data-count"]) for el in dists if el["data-measure"] == "D_H"} == {32}
    assert {int(el["data-count"]) for el in dists if el["data-measure"] == "D_NC"} == {31}  # not in small


def test_a_directory_of_runs_and_saved_results(run, tmp_path, fall):
    runs = tmp_path / "runs"
    runs.mkdir()
    write_h5(runs / "a.h5", small_log())
    write_h5(runs / "b.h5", small_log())
    (runs / "notes.txt").write_text("not a run")
    saved = tmp_path / "saved.json"
    saved.write_text(run("-f", "json", fall).stdout)
    result, page, text = _report(run, tmp_path, runs, saved)
    assert result.exit_code == 0, result.stderr
    assert [el["data-file"] for el in page.find("section")] == [str(runs / "a.h5"), str(runs / "b.h5"), str(fall)]
    assert "No timelines: these scores come from saved results" in text


def test_a_bad_log_is_marked_and_exits_2(run, tmp_path, fall):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,bodies/head/acceleration.x\n0,1\n0,2\n")
    result, page, _ = _report(run, tmp_path, fall, bad)
    assert result.exit_code == 2
    assert "bad.csv: time: not strictly increasing" in result.stderr
    section = next(el for el in page.find("section") if el["data-file"] == str(bad))
    assert "not scored" in section["text"]


def test_two_runs_overlaid(run, tmp_path, fall):
    log = hand_checked_log()
    for body in log["bodies"].values():
        body["acceleration"] = body["acceleration"] * 0.5
    base = write_h5(tmp_path / "base.h5", log)
    result, page, _ = _report(run, tmp_path, fall, args=("--base", base))
    assert result.exit_code == 0, result.stderr
    assert len([el for el in page.find("polyline") if has_class(el, "base-signal")]) == 17
    row = next(el for el in page.find("tr") if el.get("data-measure") == "D_C")
    assert "0.500" in row["text"] and "+0.500" in row["text"]  # chest 60 g -> 30 g in the base
    assert run("report", fall, fall, "--base", base, "-o", tmp_path / "x.html").exit_code == 2


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_png_figures_are_written_and_not_blank(run, tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib.image

    figures = tmp_path / "figures"
    result, _, _ = _report(run, tmp_path, write_h5(tmp_path / "small.h5", small_log()), args=("--png", figures))
    assert result.exit_code == 0, result.stderr
    names = sorted(p.name for p in figures.iterdir())
    assert names == ["small-D_C.png", "small-D_H.png", "small-body.png"]
    for name in names:
        width, height = _png_size(figures / name)
        assert width >= 200 and height >= 200
        pixels = matplotlib.image.imread(figures / name)[..., :3]
        ink = np.any(pixels < 0.9, axis=2).mean()  # share of pixels that are not (near) white
        assert 0.01 < ink < 0.9, name
        assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 20  # drawn, not a flat fill
    # the body map is coloured by score: the chest's D_C = 30 g / 60 g, the head's
    # D_H = 0.015 * 20**2.5 / 700, grey where nothing is available
    body = matplotlib.image.imread(figures / "small-body.png")[..., :3]
    for score in (0.5, 0.015 * 20 ** 2.5 / 700, None):
        rgb = np.array([int(score_colour(score)[k:k + 2], 16) for k in (1, 3, 5)]) / 255
        assert np.all(np.abs(body - rgb) < 0.01, axis=2).mean() > 0.005, score


def test_report_help_and_usage(run):
    result = run("report", "--help")
    assert result.exit_code == 0 and "--png" in result.stdout and "--base" in result.stdout
    assert run("report", "x.h5").exit_code == 2  # no -o


def test_readme_shows_a_screenshot_of_a_bundled_sample():
    readme = (ROOT / "README.md").read_text()
    shot = ROOT / "docs" / "report-head_first.png"
    assert "](docs/report-head_first.png)" in readme
    width, height = _png_size(shot)
    assert width >= 600 and height >= 400 and shot.stat().st_size < 300_000


def test_scoring_options_reach_the_scores(run, tmp_path, fall):
    from injurycli.api import score_file

    _, page, _ = _report(run, tmp_path, fall, args=("--hic", "fixed", "--aggregate", "max"))
    row = next(el for el in page.find("tr") if el.get("data-measure") == "D_H")
    fixed = score_file(fall, hic="fixed").measures["D_H"]
    assert f"{fixed.value:.3f}" in row["text"]
    assert "max (chosen)" in {el["text"] for el in page.find("th")}


def test_crash_criteria_get_rows_and_timelines_but_leave_regions_and_aggregates(run, tmp_path, fall):
    from injurycli.api import score_file
    from injurycli.core.catalogue import of_sets

    crash_ids = [m.id for m in of_sets(["crash"])]
    plain, crash = (_report(run, tmp_path, fall, args=args)[1] for args in ((), ("--crash",)))
    rows = {el["data-measure"]: el for el in crash.find("tr") if el.get("data-measure")}
    scored = score_file(fall, extra=("crash",)).to_dict()["measures"]
    assert set(rows) == set(EXPECTED) | set(crash_ids)
    assert not {el["data-measure"] for el in plain.find("tr") if el.get("data-measure")} & set(crash_ids)
    for mid in crash_ids:  # the value the library gives, or why it has none
        m = scored[mid]
        assert (f"{m['value']:.3f}" if m["available"] else m["reason"]) in rows[mid]["text"]
    timelines = {el["data-measure"] for el in crash.find("svg") if has_class(el, "timeline")}
    available = {mid for mid in crash_ids if scored[mid]["available"]}
    assert available and available <= timelines
    for cls in ("region", "regions", "aggregates"):  # body map, regions' and aggregates' tables
        shown = [[(el.get("data-score"), el["text"]) for el in page.elements
                  if has_class(el, cls) or (el["parent"] and el["parent"]["parent"]
                                            and has_class(el["parent"]["parent"]["parent"] or {}, cls))]
                 for page in (plain, crash)]
        assert shown[0] and shown[0] == shown[1]


def test_names_from_the_user_are_escaped(run, tmp_path):
    hostile = tmp_path / '<img src=x onerror="alert(1)">.h5'
    write_h5(hostile, small_log())
    other = write_h5(tmp_path / "plain.h5", small_log())
    result, page, text = _report(run, tmp_path, hostile, other)
    assert result.exit_code == 0, result.stderr
    assert not page.find("img") and "<img" not in text
    assert [el["data-file"] for el in page.find("section")][0] == str(hostile)  # the parser unescapes


def test_an_unwritable_output_is_one_line_and_status_2(run, tmp_path, fall):
    target = tmp_path / "missing" / "report.html"
    result = run("report", fall, "-o", target)
    assert result.exit_code == 2
    assert errors(result) == [f"injury-score: {target}: cannot write: No such file or directory"]


def test_a_batch_writes_its_distributions_as_png(run, tmp_path, fall):
    pytest.importorskip("matplotlib")
    import matplotlib.image

    scores = tmp_path / "scores.csv"  # a -f csv table of two logs: scores only, no signals
    scores.write_text(run("-f", "csv", fall, write_h5(tmp_path / "small.h5", small_log())).stdout)
    figures = tmp_path / "figures"
    result, page, _ = _report(run, tmp_path, scores, args=("--png", figures))
    assert result.exit_code == 0, result.stderr
    assert [el["data-file"] for el in page.find("section")] == [str(fall), str(tmp_path / "small.h5")]
    assert sorted(p.name for p in figures.iterdir()) == ["distributions.png", "fall-body.png", "small-body.png"]
    pixels = matplotlib.image.imread(figures / "distributions.png")[..., :3]
    assert 0.01 < np.any(pixels < 0.9, axis=2).mean() < 0.9
    # the hand-checked fall's D_FPL (5/3.9) is a red dot right of the IARV line
    red = np.array([int(score_colour(1.0)[k:k + 2], 16) for k in (1, 3, 5)]) / 255
    assert np.all(np.abs(pixels - red) < 0.02, axis=2).sum() > 20
