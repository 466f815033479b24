"""``suspensionlab lab`` driven end to end in a real browser (Debian's Chromium, Playwright).

The server is the real command (``python -m suspensionlab --plugin ... lab --port 0``) in its
own process; the numbers the page shows are compared with the library's own run of the same
input. Skipped only where Chromium is absent (CI installs it: .ci/run).
"""

from __future__ import annotations

import math
import os
import queue
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import pytest

from suspensionlab import road, simulate
from suspensionlab.scoring.scores import scores

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed "
                                "(apt-get install chromium; .ci/run does it)")
ROOT = Path(__file__).resolve().parents[1]
PLUGIN = ROOT / "examples" / "pressure_skyhook.py"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: the first run in the server compiles its controllers (tens of seconds on a busy machine)
RUN_TIMEOUT_MS = 240_000


@pytest.fixture(scope="module")
def server():
    proc = subprocess.Popen([sys.executable, "-m", "suspensionlab", "--plugin", str(PLUGIN),
                             "lab", "--port", "0"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, cwd=ROOT,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    url, seen, end = None, [], time.monotonic() + 180
    while url is None and time.monotonic() < end and proc.poll() is None:
        try:
            line = lines.get(timeout=1)
        except queue.Empty:
            continue
        seen.append(line)
        m = re.search(r"suspensionlab lab: (http://127\.0\.0\.1:\d+/)", line)
        url = m.group(1) if m else None
    if url is None:
        proc.kill()
        pytest.fail("the lab did not print its address: " + "".join(seen)[-2000:])
    yield url
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        # Playwright gives the browser a fresh temporary --user-data-dir of its own
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def _page(browser, url):
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = ctx.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    page.locator(".lab-run button").wait_for(timeout=60_000)
    return page, errors


def _wait_done(page, road_key=None):
    sel = '.lab-state[data-state="done"]' + (f'[data-road="{road_key}"]' if road_key else "")
    page.locator(sel).wait_for(timeout=RUN_TIMEOUT_MS)


def _score(page, controller, key):
    cell = page.locator(f'tr[data-controller="{controller}"] td[data-key="{key}"]')
    return float(cell.get_attribute("data-value"))


def _library(controller, spec, t_end=None):
    sp = road.parse_road_spec(spec)
    res = simulate(controller, road=sp.build(), t_end=t_end or sp.default_t_end(), dt_out=1e-3)
    return scores(res)


def _choose_controllers(page, names):
    box = page.locator(".lab-ctrl")
    for _ in range(box.locator(".choices__button").count()):
        box.locator(".choices__button").first.click()
    field = box.locator("input.choices__input--cloned")
    for n in names:
        field.click()
        box.locator(f'.choices__list--dropdown .choices__item[data-value="{n}"]').click()
    page.keyboard.press("Escape")


def test_the_page_loads_with_every_field_and_the_registry(browser, server):
    page, errors = _page(browser, server)
    for cls in ("lab-vehicle", "lab-road-kind", "lab-ctrl", "lab-params", "lab-budget",
                "lab-t-end", "lab-hw", "lab-run", "lab-tabs"):
        assert page.locator(f".{cls}").count() >= 1, cls
    # a controller registered by --plugin is offered, with its gains' units and ranges
    _choose_controllers(page, ["pressure_skyhook"])
    gain = page.locator(".lab-gain-pressure_skyhook-c_body")
    gain.wait_for(timeout=10_000)
    assert "(N s/m) in [0, 100000]" in gain.locator("label").inner_text()
    assert errors == []
    page.context.close()


def test_road_and_controller_changed_run_equals_the_library(browser, server):
    page, errors = _page(browser, server)
    page.locator(".lab-road-kind select").select_option("bump")
    page.locator(".lab-height input").fill("0.04")
    page.locator(".lab-ev-length input").fill("2")
    page.locator(".lab-speed input").fill("15")
    page.locator(".lab-speed input").press("Enter")
    _choose_controllers(page, ["passive", "skyhook"])
    page.locator(".lab-run button").click()
    _wait_done(page, "bump:0.04x2@15")
    for c in ("passive", "skyhook"):
        ref = _library(c, "bump:0.04x2@15")
        for key in ("aw_rms", "st_peak"):
            got = _score(page, c, key)
            assert math.isclose(got, ref[key], rel_tol=0, abs_tol=1e-12), (c, key, got)
    # the state is in the URL
    q = parse_qs(urlparse(page.url).query)
    assert q["road"] == ["bump:0.04x2@15"] and q["ctrl"] == ["passive,skyhook"]
    # a plot option redraws from the cache: no run again
    stats = page.locator(".lab-cache-stats")
    misses = stats.get_attribute("data-misses")
    page.locator(".lab-plots button", has_text="pressure").click()
    page.wait_for_timeout(1500)
    assert stats.get_attribute("data-misses") == misses
    assert errors == []
    page.context.close()


def test_a_bad_csv_upload_shows_the_librarys_message_beside_the_field(browser, server):
    page, _ = _page(browser, server)
    page.locator(".lab-road-kind select").select_option("csv")
    with tempfile.TemporaryDirectory() as tmp:
        bad = Path(tmp) / "my road.csv"
        bad.write_text("t,xr\n0,0\n0.5,abc\n")
        page.locator(".lab-csv input[type=file]").set_input_files(str(bad))
        msg = page.locator(".lab-error-road [data-field=road]")
        msg.wait_for(timeout=30_000)
        text = msg.inner_text()
    assert "row 3, column xr: 'abc' is not a number" in text
    assert "my_road.csv" in text and "/tmp" not in text and tmp not in text
    # nothing the user typed is lost, and Run refuses with the message kept
    page.locator(".lab-run button").click()
    page.locator('.lab-state[data-state="invalid"]').wait_for(timeout=30_000)
    page.context.close()


def test_a_league_shows_progress_and_can_be_cancelled(browser, server):
    page, _ = _page(browser, server)
    page.locator(".lab-tabs .bk-tab", has_text="League").click()
    page.locator(".lab-league-ctrl input").fill("passive,skyhook")
    # long roads (about a second a run), so that the league is still running when cancelled
    roads = ",".join(f"iso:{c}@20:len=1500" for c in "ABCDEF")
    page.locator(".lab-league-roads input").fill(roads)
    page.locator(".lab-league-roads input").press("Enter")
    page.locator(".lab-league-run button").click()
    page.locator('.lab-league-state[data-state="running"]:not([data-done="0"])').wait_for(
        timeout=RUN_TIMEOUT_MS)
    page.locator(".lab-league-cancel button").click()
    state = page.locator('.lab-league-state[data-state="cancelled"]')
    state.wait_for(timeout=60_000)
    done, total = int(state.get_attribute("data-done")), int(state.get_attribute("data-total"))
    assert 1 <= done < total == 24
    page.context.close()


def test_a_shared_url_reproduces_the_run(browser, server):
    spec = "iso:B@15:len=20:seed=4"
    page, _ = _page(browser, f"{server}?road={spec}&ctrl=skyhook,passive&t_end=1.2")
    _wait_done(page, spec)
    ref = _library("skyhook", spec, 1.2)
    assert _score(page, "skyhook", "aw_rms") == pytest.approx(ref["aw_rms"], abs=1e-12)
    assert _score(page, "skyhook", "st_peak") == pytest.approx(ref["st_peak"], abs=1e-12)
    assert page.locator(".lab-spec input").input_value() == spec
    page.context.close()


def test_two_sessions_at_once_do_not_mix(browser, server):
    # both links run on load, at the same time in the one server, on different roads
    a, _ = _page(browser, f"{server}?road=case1&ctrl=skyhook&t_end=1.5")
    b, _ = _page(browser, f"{server}?road=case3&ctrl=skyhook&t_end=1.5")
    _wait_done(a, "case1")
    _wait_done(b, "case3")
    for page, spec in ((a, "case1"), (b, "case3")):
        ref = _library("skyhook", spec, 1.5)
        assert _score(page, "skyhook", "aw_rms") == pytest.approx(ref["aw_rms"], abs=1e-12)
        assert _score(page, "skyhook", "st_peak") == pytest.approx(ref["st_peak"], abs=1e-12)
    assert _score(a, "skyhook", "aw_rms") != _score(b, "skyhook", "aw_rms")
    a.context.close()
    b.context.close()


def test_the_paper_view_draws_each_figure_beside_its_case(browser, server):
    page, errors = _page(browser, server)
    page.locator(".lab-tabs .bk-tab", has_text="Paper").click()
    page.locator(".lab-paper-case3 button").click()
    for num in (14, 15):  # Case 3's figures, drawn from the runs the button made
        page.locator(f".lab-paper-figs3 .lab-paper-fig{num} img").wait_for(
            timeout=RUN_TIMEOUT_MS)
    page.locator(".lab-paper-figs3").get_by_text("Paper's Figure 14 (Case 3").wait_for(
        timeout=10_000)
    assert errors == []
    page.context.close()
