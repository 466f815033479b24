"""Output directories: the one rule every ``--out DIR`` follows, and atomic writes.

The rule (``run``, ``reproduce``, ``sweep``; later ``compare`` and ``tune``):

- ``DIR`` is created (parents too) if it is missing.
- An existing ``DIR`` is used only if it is empty or carries the marker file
  :data:`MARKER` of the same command; otherwise the command refuses, naming the directory and
  what is in it. An existing file, or a directory that cannot be written, is refused the same
  way (one line, no traceback).
- The marker lists every file the command wrote. A command replaces only files the marker
  lists: a file the user put in ``DIR`` is never deleted or overwritten.
- ``reproduce`` builds its report in a temporary sibling ``.DIR.tmp-PID-*`` and swaps it in;
  it replaces an existing report only if that holds nothing but what the marker lists.
- Leftovers of a killed earlier run (``.NAME.tmp-PID-*``, ``.NAME.old-PID-*`` whose process
  is gone) are removed by the next run that claims the directory; a live run's are left alone.
- One command at a time writes ``DIR`` (:func:`locked`): a lock file ``.NAME.lock`` next to
  it, created with O_EXCL semantics and holding the writer's pid, its start time and host.
  A second command is refused with one line naming that pid. A lock whose process is gone
  (or whose pid now belongs to a process started later: a reused pid) is stale and taken
  over; one from another host is never taken over (the message says which file to remove).
- Outputs are replaced as a whole or not at all. ``compare`` and ``reproduce`` build their
  outputs in a temporary sibling and swap it in (:func:`staged`): an interrupted or failed
  command leaves the previous outputs as they were, never a mix of two. ``run`` writes one
  run's files into a temporary sibling and moves them in with interrupts held back
  (:func:`publish`). ``sweep`` and ``tune`` are resumable: their chunks and study are
  checked against their spec, so one folder never holds two sweeps or two studies.
- A folder the command created and that holds nothing written when it fails or is
  interrupted is removed again (:func:`command_output`): no folder with only the marker.

Atomic writes go through a temporary file in the same directory and a rename, and end with
the permissions a plain write would give: ``0o666 & ~umask`` for a new file (an existing file
keeps its mode), ``0o777 & ~umask`` for a new directory.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
import shutil
import socket
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from . import interrupt
from .version import __version__

MARKER = ".suspensionlab.json"
MARKER_VERSION = 1
_SHOWN = 5  # foreign entries named in a refusal


class OutputDirError(ValueError):
    """An output directory that cannot be used; the message names it and the cause."""


# --- permissions ----------------------------------------------------------------------------

def current_umask() -> int:
    """The process umask, read without changing it (Linux: /proc/self/status).

    The fallback sets and restores the umask, which is racy only against another thread
    creating a file at that instant.
    """
    try:
        with open("/proc/self/status", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def file_mode() -> int:
    """Mode a plain ``open(path, "w")`` gives a new file."""
    return 0o666 & ~current_umask()


def dir_mode() -> int:
    """Mode a plain ``mkdir`` gives a new directory."""
    return 0o777 & ~current_umask()


def _target_mode(path: Path) -> int:
    try:
        return stat.S_IMODE(os.stat(path).st_mode) & 0o777  # an existing file keeps its mode
    except OSError:
        return file_mode()


def _fsync_dir(path: Path) -> None:
    """Make a rename in ``path`` durable (best effort; not every platform can)."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write(path: str | Path, writer: Callable[[IO[Any]], Any],
                 binary: bool = False) -> Path:
    """Write ``path`` through a temporary file in its directory, then rename over it.

    Parameters
    ----------
    path : str or Path
        The file to write; its parent directories are created if missing.
    writer : callable
        Called with the open temporary file (text, or binary if ``binary``).
    binary : bool
        Open the temporary file in binary mode.

    Returns
    -------
    Path
        ``path``. The file ends with the mode a plain write would give (``0o666 & ~umask``,
        or the mode of the file it replaces); on any error the temporary file is removed and
        ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # the pid in the name lets a later run tell a dead run's leftover from a live one's
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:80]}.tmp-{os.getpid()}-",
                               dir=path.parent)
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, _target_mode(path))
        with os.fdopen(fd, "wb" if binary else "w", newline=None if binary else "",
                       **({} if binary else {"encoding": "utf-8"})) as f:
            writer(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)
    return path


def make_temp_dir(out: Path) -> Path:
    """A fresh hidden sibling ``.NAME.tmp-PID-*`` of ``out``, with a plain mkdir's mode, to
    build ``out`` in and rename into place (:func:`swap_into_place`)."""
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-{os.getpid()}-", dir=out.parent))
        os.chmod(tmp, dir_mode())  # mkdtemp makes it 0o700
    except OSError as exc:
        raise _err(out, f"cannot create a temporary sibling in {out.parent}: "
                        f"{_why(exc)}") from None
    return tmp


def seal(d: str | Path, kind: str) -> None:
    """Write the marker of a directory built from scratch, listing every file in it."""
    d = Path(d)
    files = [Path(root, f).relative_to(d).as_posix()
             for root, _dirs, names in os.walk(d) for f in names]
    _write_marker(d, kind, [f for f in files if f != MARKER])


# --- the marker -----------------------------------------------------------------------------

def _err(out: Path | str, cause: str) -> OutputDirError:
    return OutputDirError(f"output directory {out}: {cause}")


def _why(exc: OSError) -> str:
    return exc.strerror.lower() if exc.strerror else str(exc)


def _read_marker(out: Path) -> dict[str, Any] | None:
    """The marker's content; None if there is none; OutputDirError if it is damaged."""
    p = out / MARKER
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise _err(out, f"cannot read {MARKER}: {_why(exc)}") from None
    try:
        data = json.loads(raw.decode("utf-8"))
        ok = (isinstance(data, dict) and isinstance(data.get("kind"), str)
              and isinstance(data.get("files"), list)
              and all(isinstance(f, str) for f in data["files"]))
    except (UnicodeDecodeError, ValueError, RecursionError):
        ok = False
    if not ok:
        raise _err(out, f"its marker {MARKER} is damaged (not suspensionlab's JSON); "
                        "remove the marker only if everything in the folder may be replaced")
    return data


def _write_marker(out: Path, kind: str, files: Iterable[str]) -> None:

    doc = {"kind": kind, "version": __version__, "marker_version": MARKER_VERSION,
           "files": sorted(set(files))}
    atomic_write(out / MARKER, lambda f: f.write(json.dumps(doc, indent=1) + "\n"))


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Serialise marker updates of concurrent processes (an flock on the directory)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    try:
        fd = os.open(out, os.O_RDONLY)
    except OSError:
        yield
        return
    try:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _clean_name(name: str) -> str:
    p = Path(name)
    if p.is_absolute() or ".." in p.parts or not p.parts or name in (MARKER, "."):
        raise ValueError(f"not a relative path inside the output directory: {name!r}")
    return p.as_posix()


def listed(out: str | Path) -> set[str]:
    """The relative paths the marker of ``out`` lists (empty if it has no marker)."""
    data = _read_marker(Path(out))
    return set(data["files"]) if data else set()


def record(out: str | Path, names: Iterable[str]) -> None:
    """Add relative paths to the marker's list of files the command wrote (atomic marker
    update). Record a name before writing it, so that a kill in between never leaves a
    file the next run would take for the user's."""
    out = Path(out)
    new = {_clean_name(str(n)) for n in names}
    with _locked(out):
        data = _read_marker(out)
        if data is None:
            raise _err(out, f"has no {MARKER}; claim it first")
        if not new <= set(data["files"]):
            _write_marker(out, data["kind"], set(data["files"]) | new)


def check_free(out: str | Path, names: Iterable[str]) -> None:
    """Refuse to write ``names`` into ``out`` if one exists and the marker does not list it
    (a file the user put there is never overwritten)."""
    out = Path(out)
    mine = listed(out)
    taken = [n for n in map(str, names)
             if os.path.lexists(out / n) and Path(n).as_posix() not in mine]
    if taken:
        one = len(taken) == 1
        raise _err(out, f"{_few(taken)} already {'exists' if one else 'exist'} and "
                        f"{'was' if one else 'were'} not written by suspensionlab; move "
                        f"{'it' if one else 'them'} or choose another --out")


def _few(names: list[str]) -> str:
    shown = ", ".join(names[:_SHOWN])
    return shown + (f" and {len(names) - _SHOWN} more" if len(names) > _SHOWN else "")


def foreign_entries(out: str | Path) -> list[str]:
    """Everything in ``out`` its marker does not list: files, links, and directories with
    nothing listed beneath them (relative paths, sorted; a foreign directory is named once,
    with a trailing ``/``)."""
    out = Path(out)
    mine = listed(out)
    parents = {p.as_posix() for f in mine for p in Path(f).parents if p != Path(".")}
    found: list[str] = []

    def walk(d: Path, rel: str) -> None:
        try:
            entries = sorted(os.scandir(d), key=lambda e: e.name)
        except OSError:
            found.append(rel + "/")
            return
        for e in entries:
            r = f"{rel}/{e.name}" if rel else e.name
            if not rel and e.name == MARKER:
                continue
            if e.is_dir(follow_symlinks=False):
                if r in parents:
                    walk(Path(e.path), r)
                else:
                    found.append(r + "/")
            elif r not in mine:
                found.append(r)

    walk(out, "")
    return found


# --- leftovers of killed runs ---------------------------------------------------------------

def _pid_alive(pid: int) -> bool:
    if pid <= 0 or pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: someone else's live process
        return True
    try:  # a zombie is dead for our purpose
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


_LEFTOVER = re.compile(r"^\.(?P<name>.+)\.(?P<kind>tmp|old)-(?P<pid>\d+)(?:-.*)?$")


def _remove_listed(d: Path) -> list[str]:
    """Remove from ``d`` exactly what its marker lists (and the marker), then the
    directories left empty; returns what remains (user files are kept)."""
    try:
        mine = listed(d)
    except OutputDirError:
        return [MARKER + " (damaged)"]
    for name in sorted(mine):
        with contextlib.suppress(FileNotFoundError, IsADirectoryError, NotADirectoryError):
            (d / name).unlink()
    for root, dirs, _files in os.walk(d, topdown=False):
        for sub in dirs:
            with contextlib.suppress(OSError):
                os.rmdir(Path(root) / sub)  # fails, as it should, if not empty
    rest = foreign_entries(d)
    if not rest:
        with contextlib.suppress(FileNotFoundError):
            (d / MARKER).unlink()
        with contextlib.suppress(OSError):
            d.rmdir()
    return rest


def clean_stale(out: str | Path) -> list[Path]:
    """Remove what a killed earlier run left: hidden siblings ``.NAME.tmp-PID-*`` (a report
    being built) and ``.NAME.old-PID-*`` (the report it was replacing), its stale lock
    ``.NAME.lock`` (:func:`locked`), and temporary files ``.FILE.tmp-PID-*`` of atomic writes
    inside ``out``, when process PID is gone.

    If ``out`` itself is missing and a dead run's ``.old`` sibling exists (killed between the
    two renames of a swap), that previous report is renamed back rather than removed.
    Returns what was removed or restored.
    """
    out = Path(out)
    done: list[Path] = []
    with contextlib.suppress(OSError):
        for e in sorted(os.scandir(out.parent), key=lambda e: e.name):
            m = _LEFTOVER.match(e.name)
            if not m or m["name"] != out.name or _pid_alive(int(m["pid"])):
                continue
            p = Path(e.path)
            if m["kind"] == "old" and not os.path.lexists(out) and p.is_dir():
                with contextlib.suppress(OSError):
                    os.replace(p, out)
                    done.append(p)
                    continue
            if p.is_dir() and not p.is_symlink():
                if m["kind"] == "tmp":
                    shutil.rmtree(p, ignore_errors=True)  # only ever written by suspensionlab
                else:
                    _remove_listed(p)
            else:
                with contextlib.suppress(OSError):
                    p.unlink()
            done.append(p)
    lp = lock_path(out)
    if os.path.lexists(lp) and lp not in _HELD:
        with _locked(lp.parent):  # a killed run's lock (same host, process gone)
            info = _read_lock(lp)
            if info and _lock_is_stale(info):
                with contextlib.suppress(OSError):
                    lp.unlink()
                    done.append(lp)
    if out.is_dir():
        dirs = [out] + sorted({(out / f).parent for f in _safe_listed(out)} - {out})
        for d in dirs:
            with contextlib.suppress(OSError):
                for e in os.scandir(d):
                    m = _LEFTOVER.match(e.name)
                    if (m and m["kind"] == "tmp" and e.is_file(follow_symlinks=False)
                            and not _pid_alive(int(m["pid"]))):
                        os.unlink(e.path)
                        done.append(Path(e.path))
    return done


def _safe_listed(out: Path) -> set[str]:
    try:
        return listed(out)
    except OutputDirError:
        return set()


# --- claiming a directory -------------------------------------------------------------------

def claim(out: str | Path, kind: str) -> Path:
    """Make ``out`` usable by command ``kind`` ("run", "reproduce", "sweep", "compare",
    "tune").

    Create it (parents too) if missing; accept it if it is empty or carries the marker of the
    same kind; otherwise raise :class:`OutputDirError` naming the directory and up to 5
    foreign entries. An existing non-directory, or a directory that cannot be written, is an
    OutputDirError too. Removes a dead earlier run's leftovers (:func:`clean_stale`).
    Writes (or keeps) the marker.

    Returns
    -------
    Path
        The resolved directory.
    """
    shown = str(out)
    try:
        p = Path(out).expanduser().resolve()
    except (OSError, RuntimeError, ValueError) as exc:
        raise _err(shown, f"cannot resolve the path ({exc})") from None
    if os.path.lexists(p) and not p.is_dir():
        raise _err(p, "exists and is not a directory")
    clean_stale(p)  # first: it may restore a report a killed swap had moved aside
    if not p.exists():
        try:
            p.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            raise _err(p, "cannot create it: a parent is not a directory") from None
        except OSError as exc:
            raise _err(p, f"cannot create it: {_why(exc)}") from None
    try:
        with _locked(p):
            data = _read_marker(p)
            if data is None:
                try:
                    entries = sorted(e.name + ("/" if e.is_dir(follow_symlinks=False) else "")
                                     for e in os.scandir(p))
                except OSError as exc:
                    raise _err(p, f"cannot be listed: {_why(exc)}") from None
                if entries:
                    raise _err(p, f"is not empty and is not a suspensionlab {kind} output "
                                  f"(it holds {_few(entries)}); give a new or empty directory")
                _write_marker(p, kind, [])
            elif data["kind"] != kind:
                raise _err(p, f"holds the output of `suspensionlab {data['kind']}`, not "
                              f"`{kind}`; give another directory")
            else:
                _write_marker(p, kind, data["files"])  # also proves it is writable
    except OSError as exc:
        raise _err(p, f"cannot be written: {_why(exc)}") from None
    return p


def check_replaceable(out: str | Path) -> None:
    """Refuse to replace ``out`` as a whole unless it holds only what its marker lists."""
    out = Path(out)
    if not out.exists():
        return
    foreign = foreign_entries(out)
    if foreign:
        raise _err(out, f"holds files suspensionlab did not write ({_few(foreign)}); the "
                        f"{_WHOLE.get(_kind_of(out), 'report')} replaces the whole directory: "
                        "move them out or choose another --out")


def swap_into_place(tmp: Path, out: Path) -> None:
    """Rename the finished directory ``tmp`` over ``out``.

    ``out`` is replaced only if it holds nothing but what its marker lists (checked again
    here: the user may have added a file while the report was built). The old directory is
    moved aside as ``.NAME.old-PID-*`` and its listed files removed after the swap.
    """
    with interrupt.deferred():  # both renames, or neither
        _swap(tmp, out)


def _swap(tmp: Path, out: Path) -> None:
    old = None
    if os.path.lexists(out):
        check_replaceable(out)
        with contextlib.suppress(OSError):  # keep the mode the user gave the directory
            os.chmod(tmp, stat.S_IMODE(os.stat(out).st_mode))
        old = out.with_name(f".{out.name}.old-{os.getpid()}-{secrets.token_hex(4)}")
        try:
            os.replace(out, old)
        except OSError as exc:
            raise _err(out, f"cannot be replaced: {_why(exc)}") from None
    try:
        os.replace(tmp, out)
    except OSError as exc:
        if old is not None:
            with contextlib.suppress(OSError):
                os.replace(old, out)
        raise _err(out, f"cannot be replaced: {_why(exc)}") from None
    _fsync_dir(out.parent)
    if old is not None:
        rest = _remove_listed(old)
        if rest:  # appeared between the check and the rename: keep them, say where
            print(f"suspensionlab: kept {_few(rest)} from the previous report in {old}",
                  file=sys.stderr)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically, with a plain write's mode."""
    return atomic_write(path, lambda f: f.write(text))


# --- one writer at a time, and whole-or-nothing outputs -------------------------------------

_WHOLE = {"compare": "league", "reproduce": "report"}


def _kind_of(out: Path) -> str | None:
    try:
        data = _read_marker(out)
    except OutputDirError:
        return None
    return data["kind"] if data else None


def lock_path(out: str | Path) -> Path:
    """The lock file of output directory ``out``: ``.NAME.lock`` next to it (outside it, so
    that it survives the swap of a whole directory and exists before the directory does)."""
    out = Path(out)
    return out.with_name(f".{out.name}.lock")


def _start_time(pid: int) -> str | None:
    """The start time of process ``pid`` (clock ticks since boot; Linux), to tell a live
    writer from an unrelated process that got its pid later; None where unknown."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as f:
            return f.read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


_HELD: dict[Path, list[Any]] = {}  # lock path -> [count, token]: re-entrant in one process


def _read_lock(lp: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(lp.read_text(encoding="utf-8"))
        return data if isinstance(data, dict) else {}
    except FileNotFoundError:
        return None
    except (OSError, ValueError, UnicodeDecodeError):
        return {}


def _lock_is_stale(info: dict[str, Any]) -> bool:
    if info.get("host") != socket.gethostname():
        return False  # another machine's process cannot be checked from here
    pid = info.get("pid")
    if not isinstance(pid, int) or isinstance(pid, bool):
        return False  # damaged: never taken over silently
    if not _pid_alive(pid):
        return True
    start = _start_time(pid)
    return start is not None and info.get("start") not in (None, start)


def _try_link(lp: Path, info: dict[str, Any]) -> bool:
    """Create ``lp`` holding ``info`` only if it does not exist (a link is atomic and
    exclusive, and the file is never seen half-written)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{lp.name}.tmp-{os.getpid()}-", dir=lp.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(json.dumps(info) + "\n")
        try:
            os.link(tmp, lp)
        except FileExistsError:
            return False
        except OSError:  # a filesystem without hard links: O_EXCL create instead
            try:
                fd2 = os.open(lp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, file_mode())
            except FileExistsError:
                return False
            with os.fdopen(fd2, "w", encoding="utf-8") as f:
                f.write(json.dumps(info) + "\n")
        return True
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def _acquire(out: Path, kind: str) -> None:
    lp = lock_path(out)
    held = _HELD.get(lp)
    if held is not None:
        held[0] += 1
        return
    try:
        lp.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _err(out, f"cannot create its parent folder: {_why(exc)}") from None
    token = secrets.token_hex(8)
    info = {"pid": os.getpid(), "start": _start_time(os.getpid()),
            "host": socket.gethostname(), "command": kind, "token": token}
    for _ in range(3):
        try:
            if _try_link(lp, info):
                _HELD[lp] = [1, token]
                return
        except OSError as exc:
            raise _err(out, f"cannot create its lock file {lp}: {_why(exc)}") from None
        with _locked(lp.parent):  # one process at a time decides that a lock is stale
            other = _read_lock(lp)
            if other is None:
                continue  # released meanwhile: try again
            if not other or not _lock_is_stale(other):
                who = (f"`suspensionlab {other.get('command', '?')}` (pid {other.get('pid')}"
                       + (f" on {other.get('host')}" if other.get("host") != socket.gethostname()
                          else "") + ")") if other else "another command"
                raise _err(out, f"{who} is writing it (lock {lp}); wait for it to finish or "
                                "choose another --out (remove the lock only if that command "
                                "is gone)")
            with contextlib.suppress(FileNotFoundError):
                lp.unlink()  # stale: its process is gone
    raise _err(out, f"cannot take its lock {lp}: other commands keep taking it")


def _release(out: Path) -> None:
    lp = lock_path(out)
    held = _HELD.get(lp)
    if held is None:
        return
    held[0] -= 1
    if held[0] > 0:
        return
    del _HELD[lp]
    info = _read_lock(lp)
    if info and info.get("token") == held[1]:
        with contextlib.suppress(OSError):
            lp.unlink()


def _resolve(out: str | Path) -> Path:
    try:
        return Path(out).expanduser().resolve()
    except (OSError, RuntimeError, ValueError) as exc:
        raise _err(str(out), f"cannot resolve the path ({exc})") from None


@contextlib.contextmanager
def locked(out: str | Path, kind: str) -> Iterator[Path]:
    """Hold the lock of output directory ``out`` for the block (re-entrant in one process).

    Parameters
    ----------
    out : str or Path
        The output directory (it need not exist yet).
    kind : str
        The command, named in the refusal another command gets.

    Yields
    ------
    Path
        The resolved directory.

    Raises
    ------
    OutputDirError
        Another live command holds the lock (the message names its pid).
    """
    p = _resolve(out)
    _acquire(p, kind)
    try:
        yield p
    finally:
        _release(p)


def _missing_ancestors(p: Path) -> list[Path]:
    """``p`` and its ancestors that do not exist, innermost first."""
    gone = []
    while not os.path.lexists(p) and p != p.parent:
        gone.append(p)
        p = p.parent
    return gone


def _holds_nothing(d: Path) -> bool:
    """Whether ``d`` holds nothing but its marker and empty folders."""
    for _root, _dirs, files in os.walk(d):
        if any(f != MARKER or Path(_root) != d for f in files):
            return False
    return True


def _undo_fresh(created: list[Path]) -> None:
    """Remove the folders a failed command created, if it wrote nothing in them."""
    if not created or not created[0].is_dir() or not _holds_nothing(created[0]):
        return
    with contextlib.suppress(FileNotFoundError):
        (created[0] / MARKER).unlink()
    for root, dirs, _files in os.walk(created[0], topdown=False):
        for sub in dirs:
            with contextlib.suppress(OSError):
                os.rmdir(Path(root) / sub)
    for d in created:
        with contextlib.suppress(OSError):
            d.rmdir()


@contextlib.contextmanager
def command_output(out: str | Path, kind: str, whole: bool = False) -> Iterator[Path]:
    """The output directory of one command, for the block: locked (:func:`locked`), claimed
    (:func:`claim`) and, if ``whole``, checked to be replaceable as a whole
    (:func:`check_replaceable`). If the block fails or is interrupted and the directory was
    created here with nothing written in it, it is removed again (with the parents created
    for it).

    Parameters
    ----------
    out : str or Path
        The output directory.
    kind : str
        The command ("run", "reproduce", "sweep", "compare", "tune").
    whole : bool
        The command replaces the directory as a whole (:func:`staged`).

    Yields
    ------
    Path
        The resolved, claimed directory.
    """
    created = _missing_ancestors(_resolve(out))
    try:
        with locked(out, kind) as p:
            try:
                p = claim(p, kind)
                if whole:
                    check_replaceable(p)
                yield p
            except BaseException:
                _undo_fresh(created[:1])  # under the lock: no other command writes it
                raise
    except BaseException:
        for d in created[1:]:  # the parents, now that the lock file is gone
            with contextlib.suppress(OSError):
                d.rmdir()
        raise


@contextlib.contextmanager
def staged(out: str | Path, kind: str) -> Iterator[Path]:
    """Build the whole output of a command in a fresh temporary sibling of ``out`` and, if
    the block succeeds, seal it (:func:`seal`) and swap it in (:func:`swap_into_place`, with
    interrupts held back); if the block fails or is interrupted, the sibling is removed and
    ``out`` is as it was. Use it inside :func:`command_output` (``whole=True``).

    Parameters
    ----------
    out : str or Path
        The (claimed) output directory.
    kind : str
        The command whose marker the new directory gets.

    Yields
    ------
    Path
        The temporary directory to write into.
    """
    out = Path(out)
    tmp = make_temp_dir(out)
    try:
        yield tmp
        seal(tmp, kind)
        swap_into_place(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def publish(stage: str | Path, out: str | Path, names: Iterable[str]) -> None:
    """Move the finished files ``names`` from ``stage`` into ``out`` as one set: each is
    checked free (:func:`check_free`) and recorded in the marker first, then all are renamed
    in with interrupts held back, so that ``out`` never holds some files of this run and
    some of an earlier one with the same names.

    Parameters
    ----------
    stage : str or Path
        A temporary directory on the same filesystem (:func:`make_temp_dir`).
    out : str or Path
        The claimed output directory.
    names : iterable of str
        Relative paths of the files, in ``stage`` and in ``out``.
    """
    stage, out = Path(stage), Path(out)
    names = [_clean_name(str(n)) for n in names]
    check_free(out, names)
    record(out, names)
    with interrupt.deferred():
        for n in names:
            (out / n).parent.mkdir(parents=True, exist_ok=True)
            os.replace(stage / n, out / n)
    _fsync_dir(out)
