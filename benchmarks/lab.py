"""The lab's targets as a user feels them (issue 18). Prints figures; asserts nothing.

    python benchmarks/lab.py [--cold-cache] [--screenshots docs/img] [--no-league]

Starts ``suspensionlab lab --port 0`` in a fresh process, drives it with Debian's Chromium
(Playwright) and times, from the user's side:

- the server's start (command to address printed) and the page's first load (goto to the
  Run button shown);
- the first run (passive and NAC on Case 2, 3 s), which compiles the engine unless the
  on-disk cache is warm (``--cold-cache``: an empty cache folder, the cold start);
- once compiled: press Run to the plots drawn, for a 3-s paper Case (Case 1) and for a
  10-s ISO 8608 road (``iso:C@20:len=200``);
- the default league (``compare``'s defaults: 8 controllers, 6 roads, 2 budgets) from
  pressing "Run league" to its bars drawn, twice (the first compiles the controllers that
  have not run yet);
- the Paper view: press "run Case 1" to the reproduction's Figures 5-9 drawn under it.

With ``--screenshots DIR`` it writes lab_run.png, lab_schematic.png, lab_league.png,
lab_paper.png and lab_bad_input.png there (docs/lab.md shows them).
"""

from __future__ import annotations

import argparse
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

from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
LONG = 600_000


def start(env: dict) -> tuple[subprocess.Popen, str, float]:
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "suspensionlab", "lab", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**env, "PYTHONUNBUFFERED": "1"})
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    while True:
        line = lines.get(timeout=300)
        m = re.search(r"(http://127\.0\.0\.1:\d+/)", line)
        if m:
            return proc, m.group(1), time.perf_counter() - t0


def run_and_wait(page, road_key: str) -> float:
    t0 = time.perf_counter()
    page.locator(".lab-run button").click()
    page.locator(f'.lab-state[data-state="done"][data-road="{road_key}"]').wait_for(
        timeout=LONG)
    page.locator(".lab-scores table").wait_for(timeout=LONG)
    page.locator(".bk-Canvas").first.wait_for(timeout=LONG)
    return time.perf_counter() - t0


def set_road(page, spec: str) -> None:
    page.locator(".lab-road-kind select").select_option("spec")
    page.locator(".lab-spec input").fill(spec)
    page.locator(".lab-spec input").press("Enter")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cold-cache", action="store_true", help="an empty on-disk cache")
    ap.add_argument("--screenshots", type=Path, default=None)
    ap.add_argument("--no-league", action="store_true")
    a = ap.parse_args()
    env = dict(os.environ)
    tmp = tempfile.mkdtemp(prefix="lab-bench-")
    if a.cold_cache:
        env["SUSPENSIONLAB_CACHE_DIR"] = tmp
    proc, url, t_start = start(env)
    print(f"server start (command to address printed): {t_start:.2f} s")
    try:
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=shutil.which("chromium"), args=ARGS)
            page = b.new_page(viewport={"width": 1400, "height": 1000})
            t0 = time.perf_counter()
            page.goto(url)
            page.locator(".lab-run button").wait_for(timeout=LONG)
            t_load = time.perf_counter() - t0
            print(f"first page load: {t_load:.2f} s")
            t = run_and_wait(page, "case2")
            print(f"first run, passive + NAC on Case 2 (compiles unless cached): {t:.2f} s; "
                  f"cold start, command to first plot: {t_start + t_load + t:.2f} s")
            set_road(page, "case1")
            print(f"once compiled, Case 1 (3 s), press Run to plots: "
                  f"{run_and_wait(page, 'case1'):.2f} s")
            set_road(page, "iso:C@20:len=200")
            print(f"once compiled, ISO C 10 s, press Run to plots: "
                  f"{run_and_wait(page, 'iso:C@20:len=200'):.2f} s")
            set_road(page, "case2")
            print(f"again Case 2 (from the cache): {run_and_wait(page, 'case2'):.2f} s")
            if a.screenshots:
                a.screenshots.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(a.screenshots / "lab_run.png"), full_page=False)
                page.locator(".lab-player").scroll_into_view_if_needed()
                page.locator(".lab-player button").nth(5).click()  # play
                page.wait_for_timeout(2500)
                page.screenshot(path=str(a.screenshots / "lab_schematic.png"))
            if not a.no_league:
                page.locator(".lab-tabs .bk-tab", has_text="League").click()
                for i in (1, 2):
                    t0 = time.perf_counter()
                    page.locator(".lab-league-run button").click()
                    page.locator('.lab-league-state[data-state="running"]').wait_for(
                        timeout=LONG)
                    page.locator('.lab-league-state[data-state="done"]').wait_for(
                        timeout=LONG)
                    page.locator(".lab-league-table").wait_for(timeout=LONG)
                    print(f"default league ({'compiles the rest' if i == 1 else 'compiled'}),"
                          f" press to bars: {time.perf_counter() - t0:.2f} s")
                if a.screenshots:
                    page.screenshot(path=str(a.screenshots / "lab_league.png"))
            page.locator(".lab-tabs .bk-tab", has_text="Paper").click()
            t0 = time.perf_counter()
            page.locator(".lab-paper-case1 button").click()
            page.locator(".lab-paper-figs1 .lab-paper-fig9 img").wait_for(timeout=LONG)
            print(f"Paper view, Case 1 (passive, ANNC, NAC; Figures 5-9), press to figures: "
                  f"{time.perf_counter() - t0:.2f} s")
            if a.screenshots:
                page.wait_for_timeout(1500)
                page.screenshot(path=str(a.screenshots / "lab_paper.png"))
                page.locator(".lab-tabs .bk-tab", has_text="Run").click()
                page.wait_for_timeout(1500)
                page.locator(".lab-road-kind select").select_option("csv")
                bad = Path(tmp) / "measured road.csv"
                bad.write_text("t,xr\n0,0\n0.5,abc\n")
                page.locator(".lab-csv input[type=file]").set_input_files(str(bad))
                page.locator(".lab-error-road [data-field=road]").wait_for(timeout=LONG)
                page.locator(".lab-t-end input").fill("-1")
                page.locator(".lab-run button").click()
                page.locator('.lab-state[data-state="invalid"]').wait_for(timeout=LONG)
                page.wait_for_timeout(1500)
                page.screenshot(path=str(a.screenshots / "lab_bad_input.png"),
                                clip={"x": 0, "y": 0, "width": 1400, "height": 900})
            b.close()
    finally:
        proc.terminate()
        proc.wait(10)


if __name__ == "__main__":
    main()
