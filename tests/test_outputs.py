"""Output directories, atomic writes, leftovers and processes of killed runs, and the
security of the compile cache and the local Dask cluster (issue 8, items 1, 2, 22, 24, 25)."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from suspensionlab.infra import outdir as O
from suspensionlab.infra.outdir import MARKER, OutputDirError

runner = CliRunner()


def invoke(*args):
    from suspensionlab.apps.cli import app

    return runner.invoke(app, [str(a) for a in args])


def one_line_error(r, *needles: str) -> None:
    """Exit 2, a single message (Rich may wrap it) naming every needle, no traceback."""
    text = " ".join(r.output.split())
    assert r.exit_code == 2, r.output
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exception
    assert "Traceback" not in r.output, r.output
    assert text.count("error:") == 1, r.output
    for n in needles:
        assert n in text, (n, r.output)


def user_folder(d: Path) -> dict[str, bytes]:
    """A folder of the user's: thesis.txt and sub/data.csv; returns its content."""
    (d / "sub").mkdir(parents=True)
    (d / "thesis.txt").write_text("four years of work\n")
    (d / "sub" / "data.csv").write_text("t,xr\n0,0\n")
    return snapshot(d)


def snapshot(d: Path) -> dict[str, bytes]:
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*"))
            if p.is_file()}


@pytest.fixture
def no_work(monkeypatch):
    """write_report must refuse before it runs a single experiment."""

    def boom(*a, **k):
        raise AssertionError("the experiments ran before the output folder was checked")

    monkeypatch.setattr("suspensionlab.apps.report.run_in_pool", boom)


# --- item 1: nothing the user owns is deleted or overwritten -----------------------------

def test_reproduce_refuses_a_folder_of_user_files(tmp_path, no_work):
    from suspensionlab.apps.report import write_report

    before = user_folder(tmp_path / "mine")
    with pytest.raises(OutputDirError, match=r"mine: is not empty .*sub/, thesis\.txt"):
        write_report(tmp_path / "mine", quick=True)
    assert snapshot(tmp_path / "mine") == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]  # nothing beside it


def test_reproduce_cli_out_dot_with_user_files(tmp_path, monkeypatch, no_work):
    before = user_folder(tmp_path)
    monkeypatch.chdir(tmp_path)
    r = invoke("reproduce", "--quick", "--out", ".")
    one_line_error(r, str(tmp_path), "thesis.txt", "not empty")
    assert snapshot(tmp_path) == before and not (tmp_path / MARKER).exists()


def test_reproduce_refuses_a_previous_report_with_a_user_file_added(tmp_path, no_work):
    from suspensionlab.apps.report import write_report

    out = tmp_path / "rep"
    fake_report(out)
    (out / "figures" / "my_notes.txt").write_text("mine")
    before = snapshot(out)
    with pytest.raises(OutputDirError, match=r"figures/my_notes\.txt"):
        write_report(out, quick=True)
    assert snapshot(out) == before


def fake_report(out: Path, files=("report.md", "figures/figure05.png", "runs/a.parquet")):
    """A report as reproduce leaves it: built in a temporary sibling, sealed, swapped in."""
    O.claim(out, "reproduce")
    tmp = O.make_temp_dir(out)
    for f in files:
        (tmp / f).parent.mkdir(parents=True, exist_ok=True)
        (tmp / f).write_text(f"{f} {time.monotonic_ns()}")
    O.seal(tmp, "reproduce")
    O.swap_into_place(tmp, out)
    return out


def test_report_swap_replaces_only_its_own_files(tmp_path):
    out = fake_report(tmp_path / "rep")
    assert O.listed(out) == {"report.md", "figures/figure05.png", "runs/a.parquet"}
    first = snapshot(out)
    fake_report(out, files=("report.md", "figures/figure06.png"))
    assert set(snapshot(out)) == {MARKER, "report.md", "figures/figure06.png"}
    assert snapshot(out)["report.md"] != first["report.md"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # no .tmp / .old left


def test_interrupted_reproduce_leaves_the_previous_report_and_no_temporary(tmp_path,
                                                                           monkeypatch):
    from suspensionlab.apps.report import write_report

    out = fake_report(tmp_path / "rep")
    before = snapshot(out)

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("suspensionlab.apps.report.run_in_pool", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_report(out, quick=True)
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_user_file_slipped_in_during_the_build_is_kept(tmp_path):
    out = fake_report(tmp_path / "rep")
    tmp = O.make_temp_dir(out)
    (tmp / "report.md").write_text("new")
    O.seal(tmp, "reproduce")
    (out / "runs" / "added_meanwhile.csv").write_text("mine")
    with pytest.raises(OutputDirError, match="added_meanwhile.csv"):
        O.swap_into_place(tmp, out)
    assert (out / "runs" / "added_meanwhile.csv").read_text() == "mine"


paths = st.lists(st.lists(st.sampled_from(["a", "b", "c.txt", "d.csv"]), min_size=1,
                          max_size=3).map("/".join), min_size=1, max_size=8, unique=True)


@given(ours=paths, theirs=paths)
def test_replacing_a_report_never_removes_a_user_file(tmp_path_factory, ours, theirs):
    """Whatever mix of listed and unlisted files a report folder holds, the swap refuses
    exactly when something unlisted is there, and a removal keeps every unlisted file."""
    root = tmp_path_factory.mktemp("prop")
    out = root / "rep"
    O.claim(out, "reproduce")
    written = []
    for f in ours + theirs:
        p = out / f
        with contextlib.suppress(OSError):  # a path clashing with an earlier one is skipped
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_text(f)
            written.append(f)
    mine = [f for f in written if f in ours]
    O.record(out, mine)
    user = {f for f in written if f not in ours}
    foreign = O.foreign_entries(out)
    assert bool(foreign) == bool(user)
    if user:
        with pytest.raises(OutputDirError):
            O.check_replaceable(out)
    rest = O._remove_listed(out)
    assert {f for f in user if (out / f).is_file()} == user
    assert bool(rest) == bool(user)
    assert all(not (out / f).exists() for f in mine)


def test_claim_rules(tmp_path):
    new = O.claim(tmp_path / "a" / "b", "run")  # parents created
    assert json.loads((new / MARKER).read_text())["kind"] == "run"
    assert O.claim(new, "run") == new  # an earlier run folder is accepted
    (new / "notes.txt").write_text("mine")
    assert O.claim(new, "run") == new  # ... with the user's files in it
    with pytest.raises(OutputDirError, match="`suspensionlab run`, not `sweep`"):
        O.claim(new, "sweep")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert O.claim(empty, "sweep") == empty.resolve()
    crowded = tmp_path / "crowded"
    crowded.mkdir()
    for i in range(9):
        (crowded / f"f{i}").write_text("")
    with pytest.raises(OutputDirError, match=r"f0, f1, f2, f3, f4 and 4 more"):
        O.claim(crowded, "run")
    (new / MARKER).write_text("{not json")
    with pytest.raises(OutputDirError, match="damaged"):
        O.claim(new, "run")
    with pytest.raises(OutputDirError, match="is not a directory"):
        O.claim(new / "notes.txt", "run")
    with pytest.raises(OutputDirError, match="a parent is not a directory"):
        O.claim(new / "notes.txt" / "x", "run")


def test_run_out_refuses_before_simulating(tmp_path, monkeypatch):
    before = user_folder(tmp_path / "mine")

    def boom(*a, **k):
        raise AssertionError("simulated before the output folder was checked")

    monkeypatch.setattr("suspensionlab.apps.cli.simulate", boom)
    r = invoke("run", "--case", "1", "--system", "passive", "--out", tmp_path / "mine")
    one_line_error(r, "mine", "thesis.txt")
    assert snapshot(tmp_path / "mine") == before


def test_run_out_keeps_user_files_and_never_overwrites_them(tmp_path):
    out = tmp_path / "o"
    r = invoke("run", "--case", "1", "--system", "passive", "--t-end", "1", "--out", out)
    assert r.exit_code == 0, r.output
    names = {"passive_case1.csv", "passive_case1.parquet", "passive_case1_metrics.json",
             "passive_case1.png"}
    assert O.listed(out) == names
    (out / "notes.txt").write_text("mine")
    r = invoke("run", "--case", "1", "--system", "passive", "--t-end", "1", "--out", out)
    assert r.exit_code == 0, r.output  # its own files are replaced, the user's kept
    assert (out / "notes.txt").read_text() == "mine"
    # a same-named file the marker does not list is the user's: refused, untouched
    (out / "passive_case1.csv").unlink()
    data = json.loads((out / MARKER).read_text())
    data["files"].remove("passive_case1.csv")
    (out / MARKER).write_text(json.dumps(data))
    (out / "passive_case1.csv").write_text("the user's own")
    r = invoke("run", "--case", "1", "--system", "passive", "--t-end", "1", "--out", out)
    one_line_error(r, "passive_case1.csv", "not written by suspensionlab")
    assert (out / "passive_case1.csv").read_text() == "the user's own"


# --- item 22: --out that is a file or cannot be written -----------------------------------

@contextlib.contextmanager
def read_only_dir(d: Path):
    """A directory this process cannot write to (root: the immutable attribute)."""
    d.mkdir()
    if os.geteuid() == 0:
        if shutil.which("chattr") is None or subprocess.run(
                ["chattr", "+i", str(d)], capture_output=True).returncode != 0:
            pytest.skip("running as root without chattr +i: cannot make a read-only folder")
        try:
            yield d
        finally:
            subprocess.run(["chattr", "-i", str(d)], check=True)
    else:
        d.chmod(0o555)
        try:
            yield d
        finally:
            d.chmod(0o755)


@pytest.mark.parametrize("command", ["run", "reproduce"])
def test_out_is_a_file_or_read_only(tmp_path, command, no_work):
    f = tmp_path / "afile"
    f.write_text("x")
    args = ["--case", "1", "--system", "passive"] if command == "run" else ["--quick"]
    one_line_error(invoke(command, *args, "--out", f), "afile", "not a directory")
    assert f.read_text() == "x"
    with read_only_dir(tmp_path / "ro") as ro:
        one_line_error(invoke(command, *args, "--out", ro), "ro", "cannot")
        one_line_error(invoke(command, *args, "--out", ro / "sub"), "sub", "cannot")
        assert list(ro.iterdir()) == []


# --- item 2: permissions a plain write would give -----------------------------------------

@pytest.fixture(params=[0o022, 0o002, 0o077])
def umask(request):
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def mode(p: Path) -> int:
    return stat.S_IMODE(os.stat(p).st_mode)


def test_atomic_writes_honour_the_umask(tmp_path, umask):
    from suspensionlab.infra.outdir import atomic_write, atomic_write_text

    assert O.current_umask() == umask
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    atomic_write_text(tmp_path / "a.txt", "x")
    atomic_write(tmp_path / "b.bin", lambda f: f.write(b"x"), binary=True)
    assert mode(tmp_path / "a.txt") == mode(tmp_path / "b.bin") == mode(plain) == 0o666 & ~umask
    os.chmod(tmp_path / "a.txt", 0o640)  # an existing file keeps its mode
    atomic_write_text(tmp_path / "a.txt", "y")
    assert mode(tmp_path / "a.txt") == 0o640 and (tmp_path / "a.txt").read_text() == "y"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.bin", "plain.txt"]


def test_report_folder_has_a_plain_mkdir_mode(tmp_path, umask):
    plain = tmp_path / "plain"
    plain.mkdir()
    out = fake_report(tmp_path / "rep")
    assert mode(out) == mode(plain) == mode(O.make_temp_dir(out)) == 0o777 & ~umask
    assert mode(out / "report.md") == 0o666 & ~umask
    os.chmod(out, 0o750)  # a report folder the user restricted stays restricted
    fake_report(out)
    assert mode(out) == 0o750


def test_umask_fallback_without_proc(monkeypatch, umask):
    def no_proc(*a, **k):
        raise OSError("no /proc")

    monkeypatch.setattr(O, "open", no_proc, raising=False)
    assert O.current_umask() == umask
    assert O.current_umask() == umask  # and left unchanged


# --- item 24: a killed reproduce: its workers die, the next run cleans up -----------------

DRIVER = textwrap.dedent("""
    import os, sys, time
    from suspensionlab.studies.paper import experiments as E
    from suspensionlab.apps.report import write_report

    D = sys.argv[1]

    def slow(job):  # a pool task that would outlive its killed parent by minutes
        open(os.path.join(D, "pids", str(os.getpid())), "w").close()
        time.sleep(300)

    E._case_run = E._sweep_point = slow
    write_report(os.path.join(D, "rep"), quick=True)
""")


def _dead(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True


def _poll(cond, timeout: float = 60.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.05)
    return cond()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kill_9_of_reproduce_kills_its_workers_and_the_next_run_cleans_up(tmp_path):
    (tmp_path / "pids").mkdir()
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, str(tmp_path)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        assert _poll(lambda: len(os.listdir(tmp_path / "pids")) >= 2 or proc.poll() is not None)
        assert proc.poll() is None, proc.stderr.read().decode()
        workers = [int(p) for p in os.listdir(tmp_path / "pids")]
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        # generous: the bug kept them alive for minutes; the fix kills them at once
        assert _poll(lambda: all(_dead(p) for p in workers), 30.0), workers
    finally:
        proc.kill()
        proc.wait()
        for p in [int(p) for p in os.listdir(tmp_path / "pids")]:
            with contextlib.suppress(OSError):
                os.kill(p, signal.SIGKILL)
    left = [p.name for p in tmp_path.iterdir() if p.name.startswith(".rep.tmp-")]
    assert left and all(f".rep.tmp-{proc.pid}-" in n for n in left)
    O.claim(tmp_path / "rep", "reproduce")  # what the next reproduce does first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pids", "rep"]


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_leftovers_of_dead_runs_are_removed_and_a_live_runs_kept(tmp_path):
    out = fake_report(tmp_path / "rep")
    dead, live = _dead_pid(), os.getpid()
    for pid in (dead, live):
        (tmp_path / f".rep.tmp-{pid}-abc").mkdir()
        (tmp_path / f".rep.tmp-{pid}-abc" / "runs.parquet").write_text("half")
        shutil.copytree(out, tmp_path / f".rep.old-{pid}-def")
        (out / f".report.md.tmp-{pid}-xyz").write_text("half a file")
    (tmp_path / f".rep.old-{dead}-def" / "user.txt").write_text("mine")  # never removed
    (tmp_path / f".other.tmp-{dead}-abc").mkdir()  # another folder's: not ours to judge
    O.claim(out, "reproduce")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [".other.tmp-" f"{dead}-abc", f".rep.old-{dead}-def", f".rep.old-{live}-def",
         f".rep.tmp-{live}-abc", "rep"])
    assert set(snapshot(tmp_path / f".rep.old-{dead}-def")) == {MARKER, "user.txt"}
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".report")) == [
        f".report.md.tmp-{live}-xyz"]


def test_a_swap_killed_between_its_renames_gets_the_old_report_back(tmp_path):
    out = fake_report(tmp_path / "rep")
    before = snapshot(out)
    dead = _dead_pid()
    os.replace(out, tmp_path / f".rep.old-{dead}-0a1b")
    O.claim(tmp_path / "rep", "reproduce")
    assert snapshot(out) == before


# --- item 25: the compile cache and the local cluster -------------------------------------

def test_cache_folder_must_be_private(tmp_path):
    from suspensionlab.numerics.jit import _private_cache_dir

    fresh = tmp_path / "a" / "b"
    path, warning = _private_cache_dir(fresh, "numba-x")
    assert warning is None and path == fresh / "numba-x"
    assert mode(tmp_path / "a") == mode(fresh) == mode(path) == 0o700

    for d, m in ((tmp_path / "shared", 0o777), (tmp_path / "group", 0o770)):
        d.mkdir()
        d.chmod(m)
        path, warning = _private_cache_dir(d, "numba-x")
        assert path is None and str(d) in warning and "chmod go-w" in warning
        assert "\n" not in warning and not (d / "numba-x").exists()

    base = tmp_path / "ok"
    (base / "numba-x").mkdir(parents=True)
    base.chmod(0o755)
    (base / "numba-x").chmod(0o757)  # the leaf itself writable by others
    path, warning = _private_cache_dir(base, "numba-x")
    assert path is None and str(base / "numba-x") in warning

    (base / "numba-x").chmod(0o755)  # an earlier process's umask-002 subfolder inside
    (base / "numba-x" / "src_dir").mkdir(mode=0o775)
    (base / "numba-x" / "src_dir").chmod(0o775)
    path, warning = _private_cache_dir(base, "numba-x")
    assert path is None and "src_dir" in warning and "chmod -R go-w" in warning
    (base / "numba-x" / "src_dir").chmod(0o755)
    (base / "numba-x" / "f.nbi").symlink_to("/etc/passwd")
    path, warning = _private_cache_dir(base, "numba-x")
    assert path is None and "symbolic link" in warning
    (base / "numba-x" / "f.nbi").unlink()
    path, warning = _private_cache_dir(base, "numba-x")
    assert warning is None and mode(path) == 0o700  # private from now on


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0,
                    reason="needs root to give a folder to another user")
def test_cache_folder_of_another_user_is_not_used(tmp_path):
    from suspensionlab.numerics.jit import _private_cache_dir

    d = tmp_path / "theirs"
    d.mkdir(mode=0o700)
    os.chown(d, 65534, 65534)
    path, warning = _private_cache_dir(d, "numba-x")
    assert path is None and "another user" in warning and str(d) in warning


def test_unsafe_cache_folder_warns_once_and_compiles_without_it(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    code = ("from suspensionlab.numerics import jit as _jit\n"
            "f = _jit.jit(lambda x: x + 1)\n"
            "print(_jit.CACHE_DIR, type(f._cache).__name__, f(1))\n")
    env = {**os.environ, "SUSPENSIONLAB_CACHE_DIR": str(shared)}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["None", "NullCache", "2"]
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and str(shared) in lines[0] and "chmod go-w" in lines[0], r.stderr
    assert list(shared.iterdir()) == []  # nothing written, nothing read


def _listening(pids: set[int]) -> set[int]:
    import psutil

    return {c.laddr.port for c in psutil.net_connections("tcp")
            if c.status == psutil.CONN_LISTEN and c.pid in pids}


def test_local_cluster_serves_no_http(tmp_path):
    """Only the Dask comms listen: no dashboard, no /json, /metrics or /health routes (the
    old LocalCluster(dashboard_address=None) still listened on 8787 and on a port per
    worker)."""
    import psutil
    from distributed import Client

    from suspensionlab.infra.cluster import local_cluster

    with local_cluster(1) as cluster, Client(cluster) as client:
        info = client.scheduler_info()
        comms = {int(a.rsplit(":", 1)[1]) for a in
                 [cluster.scheduler_address, *info["workers"],
                  *(w["nanny"] for w in info["workers"].values())]}
        me = psutil.Process()
        ports = _listening({me.pid} | {p.pid for p in me.children(recursive=True)})
        assert client.submit(sum, [1, 2]).result() == 3
    assert ports == comms, (ports, comms)
    assert 8787 not in ports


def test_old_cache_generations_are_pruned_safely(tmp_path):
    """A new cache generation removes the old ``numba-<16 hex>`` folders unused for more than
    7 days, and nothing else: not a recent one, not other names, not a symlink (nor what it
    points to), not a file; and nothing at all in a cache folder that fails the safety checks
    (the old code kept every generation forever)."""
    old = time.time() - 8 * 86400
    base = tmp_path / "cache"
    base.mkdir(mode=0o700)
    outside = tmp_path / "outside"
    (outside / "keep").mkdir(parents=True)
    gone = base / "numba-0123456789abcdef"
    (gone / "sub").mkdir(parents=True)
    (gone / "sub" / "f.nbi").write_text("x")
    (gone / "escape").symlink_to(outside)  # a link inside: removed, never followed
    kept = {
        "recent": base / "numba-fedcba9876543210",
        "short": base / "numba-0123456789abcde",
        "upper": base / "numba-0123456789ABCDEF",
        "other": base / "mydata",
    }
    for d in kept.values():
        d.mkdir()
    link = base / "numba-aaaaaaaaaaaaaaaa"
    link.symlink_to(outside, target_is_directory=True)
    file = base / "numba-bbbbbbbbbbbbbbbb"
    file.write_text("not a folder")
    for p in [gone / "sub" / "f.nbi", gone / "sub", gone, *kept.values(), file, outside]:
        os.utime(p, (old, old))
    os.utime(link, (old, old), follow_symlinks=False)
    os.utime(kept["recent"], (time.time() - 6 * 86400,) * 2)

    # _jit on its own (the cache is set up when it is imported), without the whole package
    import suspensionlab.numerics.jit as jit_mod

    code = ("import importlib.util as u\n"
            f"s = u.spec_from_file_location('sl_jit', {jit_mod.__file__!r})\n"
            "m = u.module_from_spec(s)\ns.loader.exec_module(m)\nprint(m.CACHE_DIR)\n")

    def run(cache: Path) -> subprocess.CompletedProcess:
        env = {**os.environ, "SUSPENSIONLAB_CACHE_DIR": str(cache)}
        r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        return r

    current = Path(run(base).stdout.strip())
    assert current.parent == base and current.is_dir() and current != gone
    assert not gone.exists()
    assert all(d.is_dir() for d in kept.values())
    assert link.is_symlink() and (outside / "keep").is_dir()
    assert file.read_text() == "not a folder"

    # an existing generation is reused: marked as used, nothing is pruned
    os.utime(current, (old, old))
    again = base / "numba-1111111111111111"
    again.mkdir()
    os.utime(again, (old, old))
    run(base)
    assert again.is_dir() and time.time() - current.stat().st_mtime < 86400

    # an unsafe cache folder: no pruning there (nor any use)
    shared = tmp_path / "shared"
    shared.mkdir()
    stale = shared / "numba-2222222222222222"
    stale.mkdir()
    os.utime(stale, (old, old))
    shared.chmod(0o777)
    r = run(shared)
    assert r.stdout.split() == ["None"] and "chmod go-w" in r.stderr
    assert sorted(p.name for p in shared.iterdir()) == [stale.name]
