"""Outputs replaced whole or not at all, one writer per folder, interrupts, bounded work
(issue 20, items 1, 12, 16 and 19)."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from suspensionlab.infra import outdir as O
from suspensionlab.infra.outdir import MARKER, OutputDirError

runner = CliRunner()


def invoke(*args):
    from suspensionlab.apps.cli import app

    return runner.invoke(app, [str(a) for a in args])


def files_of(d: Path) -> set[str]:
    return {p.relative_to(d).as_posix() for p in d.rglob("*") if p.is_file()} - {MARKER}


def consistent_league(d: Path) -> None:
    """One league: the marker lists exactly what is there, and every table and figure is of
    the same runs."""
    assert set(json.loads((d / MARKER).read_text())["files"]) == files_of(d)
    runs = pd.read_csv(d / "runs.csv")
    lg = pd.read_csv(d / "league.csv")
    assert set(lg.controller) == set(runs.controller)
    assert set(lg.road) == set(runs.road)
    iso = any(r.startswith("iso") for r in runs.road)
    assert (d / "figures" / "psd.png").exists() == iso
    assert (d / "figures" / "transmissibility.png").exists() == iso
    md = (d / "league.md").read_text()
    for r in set(runs.road):
        assert r in md


def dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


# --- item 1: a league written twice, or two at once, never mixes ----------------------------

def test_a_league_written_twice_into_one_folder_never_mixes(tmp_path):
    out = tmp_path / "league"
    r = invoke("compare", "--controllers", "passive", "--roads", "iso:C@20:len=10",
               "--budgets", "ideal", "--workers", "1", "--out", out)
    assert r.exit_code == 0, r.output
    assert (out / "figures" / "psd.png").exists()
    consistent_league(out)
    r = invoke("compare", "--controllers", "passive,skyhook", "--roads", "case1",
               "--budgets", "ideal", "--workers", "1", "--out", out)
    assert r.exit_code == 0, r.output
    consistent_league(out)  # the old league's psd.png and transmissibility.png are gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["league"]  # no lock, no temporary


def test_a_user_file_in_a_league_folder_is_refused_before_the_work(tmp_path, monkeypatch):
    out = tmp_path / "league"
    r = invoke("compare", "--controllers", "passive", "--roads", "case1", "--budgets",
               "ideal", "--workers", "1", "--out", out)
    assert r.exit_code == 0, r.output
    (out / "notes.txt").write_text("mine")
    monkeypatch.setattr("suspensionlab.apps.cli.run_compare",
                        lambda *a, **k: pytest.fail("ran before refusing"))
    r = invoke("compare", "--controllers", "passive", "--roads", "case1", "--out", out)
    assert r.exit_code == 2 and "notes.txt" in r.output and "Traceback" not in r.output
    assert (out / "notes.txt").read_text() == "mine"


HOLD = """
import sys, time
from suspensionlab.infra import outdir
with outdir.command_output(sys.argv[1], "compare", whole=True):
    print("locked", flush=True)
    time.sleep(60)
"""


def test_a_folder_another_command_is_writing_is_refused(tmp_path):
    out = tmp_path / "league"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(out)], stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        for cmd in (["compare", "--controllers", "passive", "--roads", "case1"],
                    ["run", "--case", "1", "--system", "passive"]):
            r = invoke(*cmd, "--out", out)
            text = " ".join(r.output.split())
            assert r.exit_code == 2, r.output
            assert text.count("error:") == 1 and "Traceback" not in text
            assert f"(pid {holder.pid})" in text and "is writing it" in text, text
    finally:
        holder.kill()
        holder.wait()
    # the holder is gone: its lock is stale and taken over
    r = invoke("compare", "--controllers", "passive", "--roads", "case1", "--budgets",
               "ideal", "--workers", "1", "--out", out)
    assert r.exit_code == 0, r.output
    assert not O.lock_path(out).exists()


def test_stale_and_foreign_locks(tmp_path):
    out = tmp_path / "d"
    lp = O.lock_path(out)
    host = socket.gethostname()
    lp.write_text(json.dumps({"pid": dead_pid(), "host": host, "command": "run"}))
    with O.locked(out, "run"):  # a dead writer's lock is taken over
        assert json.loads(lp.read_text())["pid"] == os.getpid()
        with O.locked(out, "run"):  # re-entrant in one process
            pass
        assert lp.exists()
    assert not lp.exists()
    # a live pid that started after the lock was written: a reused pid, stale
    lp.write_text(json.dumps({"pid": os.getppid(), "start": "1", "host": host,
                              "command": "run"}))
    with O.locked(out, "run"):
        pass
    # another machine's lock is never taken over
    lp.write_text(json.dumps({"pid": dead_pid(), "host": "elsewhere", "command": "sweep"}))
    with pytest.raises(OutputDirError, match="sweep.*on elsewhere.*is writing it"):
        with O.locked(out, "run"):
            pass
    assert lp.exists()


def compare_cmd(out: Path, controllers: str, roads: str) -> list[str]:
    return [sys.executable, "-m", "suspensionlab", "compare", "--controllers", controllers,
            "--roads", roads, "--budgets", "ideal", "--workers", "1", "--out", str(out)]


def test_two_leagues_at_once_never_mix(tmp_path):
    out = tmp_path / "league"
    a = subprocess.Popen(compare_cmd(out, "passive,skyhook", "iso:C@20:len=40"),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not O.lock_path(out).exists() and a.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    b = subprocess.run(compare_cmd(out, "passive", "case1"), capture_output=True, text=True,
                       timeout=180)
    a_err = a.communicate(timeout=180)[1]
    assert a.returncode == 0, a_err
    if b.returncode != 0:  # B ran while A held the folder: refused, A's league is whole
        assert b.returncode == 2 and "is writing it" in " ".join(b.stderr.split()), b.stderr
        assert "Traceback" not in b.stderr
        assert set(pd.read_csv(out / "runs.csv").controller) == {"passive", "skyhook"}
    consistent_league(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["league"]


# --- items 1, 12, 19: interrupted writes leave the old outputs or nothing --------------------

def interrupt_at_figure(monkeypatch, n: int = 2):
    import suspensionlab.studies.compare.league as L

    real, calls = L.save_both, []

    def save(fig, stem):
        calls.append(stem)
        if len(calls) == n:
            raise KeyboardInterrupt
        return real(fig, stem)

    monkeypatch.setattr(L, "save_both", save)


def league_df():
    from suspensionlab import compare

    return compare(["passive", "skyhook"], ["case1"], budgets="ideal", workers=1)


def test_interrupted_league_writes_leave_the_previous_league_or_nothing(tmp_path,
                                                                        monkeypatch):
    from suspensionlab.studies.compare.league import write_league

    df = league_df()
    fresh = tmp_path / "new" / "league"
    interrupt_at_figure(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        write_league(df, fresh)
    assert not (tmp_path / "new").exists()  # nothing left: no folder with only the marker
    monkeypatch.undo()
    old = tmp_path / "old"
    write_league(df.iloc[:1], old)
    before = {n: (old / n).read_bytes() for n in files_of(old) | {MARKER}}
    interrupt_at_figure(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        write_league(df, old)
    assert {n: (old / n).read_bytes() for n in files_of(old) | {MARKER}} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old"]


def test_interrupted_run_out_leaves_no_half_set(tmp_path, monkeypatch):
    out = tmp_path / "runs"
    r = invoke("run", "--case", "1", "--system", "passive", "--out", out)
    assert r.exit_code == 0, r.output
    before = {n: (out / n).read_bytes() for n in files_of(out)}

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("suspensionlab.apps.cli.plot_run", boom)
    r = invoke("run", "--case", "1", "--system", "passive", "--t-end", "2", "--out", out)
    assert r.exit_code == 130
    assert {n: (out / n).read_bytes() for n in files_of(out)} == before  # no new csv, old png
    r = invoke("run", "--case", "1", "--system", "passive", "--out", tmp_path / "fresh")
    assert r.exit_code == 130
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]


@pytest.mark.parametrize("command,target", [
    (["compare", "--controllers", "passive", "--roads", "case1"], "run_compare"),
    (["reproduce", "--quick"], "write_report"),
])
def test_ctrl_c_is_one_line_and_exit_130_and_a_fresh_out_is_removed(tmp_path, monkeypatch,
                                                                      command, target):
    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(f"suspensionlab.apps.cli.{target}", interrupted)
    out = tmp_path / "out"
    r = invoke(*command, "--out", out)
    assert r.exit_code == 130, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    # reproduce says what it is doing when no terminal is attached: those lines are progress
    lines = [ln for ln in lines if not ln.startswith("reproduce: ")]
    assert len(lines) == 1 and lines[0].startswith("interrupted:"), r.output
    assert not out.exists() and list(tmp_path.iterdir()) == []


SWEEP = """
[sweep]
systems = ["passive"]
cases = [1]
samples = {samples}
seed = 1
t_end = 1.0
chunk_size = 1
[params.ms]
dist = "uniform"
low = 250.0
high = 330.0
"""


def test_ctrl_c_of_a_sweep_is_one_line_and_the_resumed_sweep_is_quiet(tmp_path):
    """Ctrl-C as a terminal sends it (to the driver and its Dask workers): one line, exit
    130, no worker traceback; the rerun finishes with no warning, and neither leaves
    $TMPDIR/dask-scratch-space behind."""
    spec = tmp_path / "s.toml"
    # 200 one-run chunks: with 40, on a loaded machine the sweep could finish between the
    # first chunk and the signal (exit 0, not 130)
    spec.write_text(SWEEP.format(samples=200))
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    cmd = [sys.executable, "-m", "suspensionlab", "sweep", str(spec), "--out", str(out),
           "--workers", "2"]
    env = {**os.environ, "TMPDIR": str(tmp)}
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True, env=env)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and p.poll() is None and not any(
            (out / "chunks").glob("*.parquet")):
        time.sleep(0.1)
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "WARNING" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("interrupted:"), err
    assert not O.lock_path(out).exists() and list(tmp.iterdir()) == []
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr
    assert "WARNING" not in r.stderr and "still alive" not in r.stderr, r.stderr
    assert list(tmp.iterdir()) == []  # no dask-scratch-space
    assert len(pd.read_parquet(out / "runs.parquet")) == 200


# --- item 16: workers, size, scheduler ------------------------------------------------------

def test_compare_never_starts_more_workers_than_runs(monkeypatch):
    from concurrent.futures import ThreadPoolExecutor

    import suspensionlab.infra.parallel as P
    import suspensionlab.studies.compare.run as R

    asked = []

    def pool(n, *a, **k):
        asked.append(n)
        return ThreadPoolExecutor(n)

    monkeypatch.setattr(P, "process_pool", pool)  # the pool run_in_pool starts
    df = R.compare(["passive", "skyhook"], ["case1"], budgets="ideal", workers=512)
    assert len(df) == 2 and asked == [2]
    with pytest.raises(ValueError, match="workers must be at most 512"):
        R.compare(["passive", "skyhook"], ["case1"], budgets="ideal", workers=100_000)
    r = invoke("compare", "--controllers", "passive", "--roads", "case1", "--workers", "100000")
    assert r.exit_code == 2 and "--workers must be at most 512" in r.output


def test_a_league_too_large_to_finish_is_refused_with_its_size():
    from suspensionlab.studies.compare.run import plan

    # the league: 6 roads x 1000 seeds x 8 controllers x 2 budgets of 600 s each
    roads = ",".join(f"iso:{c}@20" for c in "ABCDEF")
    ctrls = "passive,skyhook,groundhook,hybrid,lqr,lk,nac,annc"
    with pytest.raises(ValueError, match=r"= 96000 runs of 600 s at most = 5\.76e\+07 "
                                         r"simulated seconds: at most 1e\+07 per league"):
        plan(ctrls, roads, seeds=1000, t_end=600.0)
    assert len(plan(ctrls, roads, seeds=10, t_end=600.0)) == 960  # 5.76e5 s: accepted
    r = invoke("compare", "--controllers", ctrls, "--seeds", "1000",
               "--roads", ",".join(f"iso:{c}@20:len=2600" for c in "ABCDEF"))
    assert r.exit_code == 2 and "1.25e+07 simulated seconds" in " ".join(r.output.split())


@pytest.fixture
def mute_port():
    """A port that accepts TCP connections and never says a word."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(16)
    held = []

    def accept():
        while True:
            try:
                held.append(srv.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    srv.close()
    for c in held:
        c.close()


def test_a_scheduler_that_does_not_speak_dask_is_refused_in_time(tmp_path, mute_port,
                                                                 monkeypatch):
    from suspensionlab.infra import parallel
    from suspensionlab.studies.tune import study as tn

    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT", 2.0)
    t0 = time.monotonic()
    with pytest.raises(parallel.SchedulerError, match="within 2 s"):
        parallel.connect(mute_port)
    assert time.monotonic() - t0 < 6
    out = tmp_path / "tune"
    with pytest.raises(parallel.SchedulerError):
        tn.run(Path(__file__).parents[1] / "examples" / "tune_tiny.toml", out,
               scheduler=mute_port)
    assert not out.exists() and list(tmp_path.iterdir()) == []  # no study.db, no folder
    r = invoke("compare", "--controllers", "passive", "--roads", "case1", "--scheduler",
               mute_port, "--out", tmp_path / "league")
    assert r.exit_code == 2 and "within 2 s" in " ".join(r.output.split())
    assert list(tmp_path.iterdir()) == []
