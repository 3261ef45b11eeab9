"""The HTML report as a person sees it: opened offline in headless Chromium, driven by selenium.

Needs the ``browser`` extra and Debian's ``chromium`` and ``chromium-driver``
(``tools/setup-tests.sh`` installs them). Under CI a missing one fails the run
(tests/conftest.py); elsewhere these tests are skipped with the reason.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from injurycli.api import score_file

ROOT = Path(__file__).resolve().parents[1]
HEAD = ROOT / "samples" / "head_first.h5"
BACK = ROOT / "samples" / "back_first.h5"
STUDY = ROOT / "docs" / "study" / "trials.csv"


@pytest.fixture(scope="module")
def browser():
    webdriver = pytest.importorskip("selenium.webdriver")
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if not (chromium and driver):
        reason = "Debian's chromium and chromium-driver are not installed (tools/setup-tests.sh)"
        if os.environ.get("CI"):
            pytest.fail(reason)
        pytest.skip(reason)
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for arg in ("--headless=new", "--disable-gpu", "--window-size=1200,1000", "--disable-dev-shm-usage"):
        options.add_argument(arg)
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        options.add_argument("--no-sandbox")  # Chromium refuses to run as root with its sandbox
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(driver), options=options)
    yield drv
    drv.quit()


def _open(browser, run, tmp_path, *sources):
    page = tmp_path / "report.html"
    result = run("report", *sources, "-o", page)
    assert result.exit_code == 0, result.stderr
    browser.get(page.as_uri())
    return page


def _console_errors(browser) -> list[str]:
    return [e["message"] for e in browser.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]


def _non_blank_png(path: Path) -> None:
    import matplotlib.image

    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = matplotlib.image.imread(path)[..., :3]
    assert pixels.shape[0] >= 500 and pixels.shape[1] >= 800
    assert 0.02 < np.any(pixels < 0.9, axis=2).mean() < 0.9


def test_head_first_report_renders_without_errors(browser, run, tmp_path):
    _open(browser, run, tmp_path, HEAD)
    assert _console_errors(browser) == []
    by = pytest.importorskip("selenium.webdriver.common.by").By
    body_map = browser.find_elements(by.CSS_SELECTOR, "svg.body-map")
    assert len(body_map) == 1 and body_map[0].is_displayed()
    assert body_map[0].size["height"] > 200
    regions = {el.get_attribute("data-region") for el in browser.find_elements(by.CSS_SELECTOR, "svg.body-map .region")}
    assert regions == {"head", "neck", "chest", "pelvis", "arms", "legs", "feet"}
    available = [m for m, v in score_file(HEAD).measures.items() if v.available]
    timelines = browser.find_elements(by.CSS_SELECTOR, "svg.timeline")
    assert [t.get_attribute("data-measure") for t in timelines] == available
    for t in timelines:
        assert t.size["width"] > 500 and t.size["height"] > 100
        for part in ("polyline.signal", "rect.peak-window", "line.iarv-level", "line.window-average"):
            assert t.find_elements(by.CSS_SELECTOR, part), part
    shot = tmp_path / "shot.png"
    assert browser.save_screenshot(str(shot))
    _non_blank_png(shot)


def test_neck_compression_peak_is_drawn_at_the_time_the_table_reports(browser, run, tmp_path):
    _open(browser, run, tmp_path, HEAD)
    # the CLI's table for the same log: "D_NC  neck  3.405*  13.619  kN  0.6099-0.6399"
    row = next(line.split() for line in run(HEAD).stdout.splitlines() if line.split()[:1] == ["D_NC"])
    t0, t1 = (float(x) for x in row[-1].split("-"))
    shown = browser.execute_script(
        "return document.querySelector('tr[data-measure=D_NC] td.window').textContent")
    assert [float(x) for x in shown.split("\u2013")] == [t0, t1]
    # where the shaded window and the drawn peak of the signal are, read off the rendered figure
    drawn = browser.execute_script("""
        const svg = document.querySelector('svg.timeline[data-measure=D_NC]');
        const box = svg.getBoundingClientRect(), k = box.width / svg.viewBox.baseVal.width;
        const tmin = +svg.dataset.tMin, tmax = +svg.dataset.tMax, xmin = +svg.dataset.xMin, xmax = +svg.dataset.xMax;
        const time = (px) => tmin + ((px - box.left) / k - xmin) / (xmax - xmin) * (tmax - tmin);
        const win = svg.querySelector('rect.peak-window').getBoundingClientRect();
        const pts = svg.querySelector('polyline.signal').points;
        let top = 0;
        for (let i = 1; i < pts.numberOfItems; i++) if (pts.getItem(i).y < pts.getItem(top).y) top = i;
        return {start: time(win.left), end: time(win.right), peak: time(box.left + pts.getItem(top).x * k),
                pixel: (tmax - tmin) / (xmax - xmin)};
    """)
    assert drawn["start"] == pytest.approx(t0, abs=5e-5 + drawn["pixel"])
    assert drawn["end"] == pytest.approx(t1, abs=5e-5 + drawn["pixel"])
    assert t0 - drawn["pixel"] <= drawn["peak"] <= t1 + drawn["pixel"]


def test_two_runs_overlaid_render(browser, run, tmp_path):
    page = tmp_path / "overlay.html"
    assert run("report", HEAD, "--base", BACK, "-o", page).exit_code == 0
    browser.get(page.as_uri())
    assert _console_errors(browser) == []
    assert browser.execute_script("return document.querySelectorAll('polyline.base-signal').length") == 17


def test_study_batch_renders_sorts_and_links_each_fall(browser, run, tmp_path):
    _open(browser, run, tmp_path, STUDY)
    assert _console_errors(browser) == []
    links = browser.execute_script(
        "return Array.from(document.querySelectorAll('table.summary a')).map(a => a.getAttribute('href'))")
    assert len(links) == 30
    assert browser.execute_script(
        "return arguments[0].every(h => document.getElementById(h.slice(1)) !== null)", links)
    assert browser.execute_script("return document.querySelectorAll('svg.distribution').length") == 17

    def column(name: str) -> list[float]:
        return browser.execute_script("""
            const table = document.querySelector('table.summary');
            const col = Array.from(table.tHead.rows[0].cells).findIndex(c => c.textContent === arguments[0]);
            return Array.from(table.tBodies[0].rows).map(r => parseFloat(r.cells[col].textContent));
        """, name)

    header = browser.execute_script("""
        return Array.from(document.querySelectorAll('table.summary th')).find(c => c.textContent === 'neck');""")
    header.click()
    assert column("neck") == sorted(column("neck"))
    header.click()
    assert column("neck") == sorted(column("neck"), reverse=True)
    link = browser.execute_script("return document.querySelector('table.summary a')")
    target = link.get_attribute("href").split("#")[1]
    link.click()
    assert browser.execute_script("return location.hash") == f"#{target}"
    top = browser.execute_script(f"return document.getElementById('{target}').getBoundingClientRect().top")
    assert abs(top) < 5  # scrolled to the fall's section
    shot = tmp_path / "study.png"
    assert browser.save_screenshot(str(shot))
    _non_blank_png(shot)
