"""Where the work runs: a local process pool that dies with its owner, and the address of a
Dask scheduler checked and connected to (the local Dask cluster is :mod:`.cluster`).

distributed is imported only when a client is made, so that ``import suspensionlab`` stays
light.
"""

from __future__ import annotations

import contextlib
import ctypes
import heapq
import math
import multiprocessing as mp
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

from .checks import SpecError, one_line
from .interrupt import ignore_here

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _gone(parent: int, direct: bool) -> bool:
    """Whether the pool's owner has exited. A direct child sees its parent change (a dead
    parent's children are re-parented); a worker of the fork server is not its owner's child
    and asks whether the owner's process still exists."""
    if direct:
        return os.getppid() != parent
    try:
        os.kill(parent, 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # exists, another user's: the pid was reused, the owner is gone
        return True
    return False


def _watch_parent(parent: int, direct: bool = True) -> None:
    """Exit once the pool's owner is gone (the fallback where PR_SET_PDEATHSIG is missing,
    and the only watch of a fork server's workers)."""
    while True:
        time.sleep(0.5)
        if _gone(parent, direct):
            os._exit(1)


def _worker_init(parent: int, direct: bool = True) -> None:
    """Pool worker start-up: die with the owner, even if it is killed with SIGKILL (it then
    cannot shut its pool down, and the workers would compute on for minutes), and leave
    Ctrl-C to the owner (a worker's own KeyboardInterrupt would print a traceback each)."""
    ignore_here()
    if direct and sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # no usable libc: the watchdog still works
            pass
    if _gone(parent, direct):  # the owner died before prctl took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent, direct),
                     name="suspensionlab-parent", daemon=True).start()


START_METHODS = ("fork", "spawn", "forkserver")


class Pool(ProcessPoolExecutor):
    """A ProcessPoolExecutor that, left by Ctrl-C (or SystemExit), stops at once: the work not
    started is cancelled and the workers (which ignore SIGINT) are terminated, instead of
    finishing every queued task before the driver may exit."""

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and not issubclass(exc_type, Exception):
            procs = list((getattr(self, "_processes", None) or {}).values())
            self.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                with contextlib.suppress(OSError, AttributeError, ValueError):
                    p.terminate()  # SIGTERM: a worker dies without a traceback
            for p in procs:
                with contextlib.suppress(OSError, AttributeError, ValueError, AssertionError):
                    p.join(5.0)
            return False
        return super().__exit__(exc_type, exc, tb)


def process_pool(workers: int, start_method: str | None = None) -> ProcessPoolExecutor:
    """A process pool whose workers exit when this process dies.

    Parameters
    ----------
    workers : int
        Worker processes.
    start_method : {"fork", "spawn", "forkserver"}, optional
        How workers start; default ``$SUSPENSIONLAB_START_METHOD``, else fork on Linux and
        spawn elsewhere. Work sent to a spawned worker must carry what it needs (the
        registered controllers travel with it: :func:`suspensionlab.controllers.snapshot`).

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
        Use it in a ``with`` block: the workers are started from the calling thread (fork)
        or by it (spawn); PR_SET_PDEATHSIG fires when that thread exits.
    """
    method = start_method or os.environ.get("SUSPENSIONLAB_START_METHOD") or (
        "fork" if sys.platform.startswith("linux") else "spawn")
    if method not in START_METHODS:
        raise ValueError(f"start method must be one of {', '.join(START_METHODS)} (got "
                         f"{method!r}; from SUSPENSIONLAB_START_METHOD?)")
    ctx = mp.get_context(method)
    return Pool(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                initargs=(os.getpid(), method != "forkserver"))


MAX_WORKERS = 512
"""Worker processes a command may start (``--workers``): far above any machine's cores, far
below what would exhaust a machine's processes."""


def check_workers(workers: object, what: str = "workers") -> int:
    """``workers`` if it is a whole number from 1 to :data:`MAX_WORKERS`; else ValueError.

    Parameters
    ----------
    workers : int
        The number of worker processes asked for.
    what : str
        The argument's name in the message.
    """
    if isinstance(workers, bool) or not isinstance(workers, int):
        raise ValueError(f"{what} must be a whole number from 1 to {MAX_WORKERS} (got "
                         f"{one_line(repr(workers), 40)})")
    if workers < 1:
        raise ValueError(f"{what} must be >= 1 (got {workers})")
    if workers > MAX_WORKERS:
        raise ValueError(f"{what} must be at most {MAX_WORKERS}, a process each (got "
                         f"{workers}); fewer than that are started when there is less work")
    return workers


def pool_size(workers: int, tasks: int) -> int:
    """The processes to start for ``tasks`` pieces of work: never more than the pieces.

    Parameters
    ----------
    workers : int
        The processes asked for (:func:`check_workers`).
    tasks : int
        The pieces of work.
    """
    return max(1, min(check_workers(workers), int(tasks)))


@dataclass(frozen=True)
class Task:
    """One piece of work for :func:`run_tasks`.

    Parameters
    ----------
    key : hashable
        Its name: unique among the tasks; its result is returned under it.
    fn : callable
        What runs, as ``fn(*args, *results of inputs)`` (picklable for a process pool: a
        module-level function or a partial of one).
    args : tuple
        Its own arguments.
    after : tuple of hashable
        The keys of tasks that must have finished before it starts (their results are not
        passed), e.g. the compile whose kernels it loads from the on-disk cache.
    inputs : tuple of hashable
        The keys of tasks whose results are passed to ``fn`` after ``args``, in this order;
        each must finish first, as in ``after``.
    cost : float
        Its estimated CPU time, s (finite): of the tasks ready to start, the costliest starts
        first.
    """

    key: Hashable
    fn: Callable[..., Any]
    args: tuple = ()
    after: tuple = ()
    inputs: tuple = ()
    cost: float = 0.0

    def __post_init__(self) -> None:
        if (isinstance(self.cost, bool) or not isinstance(self.cost, (int, float))
                or not math.isfinite(self.cost)):
            raise ValueError(f"Task {self.key!r}: cost must be a finite number of seconds "
                             f"(got {self.cost!r})")


def run_tasks(tasks: Sequence[Task], executor: Executor | None = None, slots: int = 1,
              done: Callable[[Hashable, Any], None] | None = None) -> dict[Hashable, Any]:
    """Run tasks with prerequisites: each starts once those it comes after have finished, at
    most ``slots`` at a time, the costliest ready task first (ties in the given order).

    Only ``slots`` tasks are ever handed to the executor at once, so the order is decided here
    and not by the pool's queue: a long compile starts first, and a task that loads what
    another compiles waits for it instead of compiling it again at the same time (the point
    of the cold start's schedule, docs/numerics.md "Cold start"). The longest-first rule is
    Graham's list scheduling (R. L. Graham, SIAM J. Appl. Math. 17:416-429, 1969).

    Dask's local schedulers order a graph by its shape (``dask.order``, for memory) and take
    no cost or priority per task, which is the one thing this schedule needs; so the few
    lines here instead.

    Parameters
    ----------
    tasks : sequence of Task
        The work; keys unique, every ``after`` and ``inputs`` key among them, no cycle.
    executor : concurrent.futures.Executor, optional
        Where the tasks run (a :func:`process_pool`); None: in this process, one at a time.
    slots : int
        Tasks in the executor at once (its workers).
    done : callable(key, result), optional
        Called in this process as each task finishes, in the order they finish.

    Returns
    -------
    dict
        Every task's result, by key.

    Raises
    ------
    ValueError
        A repeated key, a prerequisite that is not a task, a cycle, or ``slots`` below 1
        (before anything runs).
    Exception
        The first failing task's own error, once it is collected; the tasks not yet started
        are cancelled.
    """
    if isinstance(slots, bool) or not isinstance(slots, int) or slots < 1:
        raise ValueError(f"run_tasks: slots must be a whole number >= 1 (got {slots!r})")
    by_key: dict[Hashable, Task] = {}
    for t in tasks:
        if t.key in by_key:
            raise ValueError(f"run_tasks: the key {t.key!r} is given twice")
        by_key[t.key] = t
    order = {t.key: i for i, t in enumerate(tasks)}
    # linear in the tasks and their links: a count of unfinished prerequisites per task, the
    # tasks waiting on each, and a heap of the ready ones (a league has up to 1e5 runs)
    left: dict[Hashable, int] = {}
    children: dict[Hashable, list[Hashable]] = {k: [] for k in by_key}
    for t in tasks:
        deps = set(t.after) | set(t.inputs)
        for d in deps:
            if d not in by_key:
                raise ValueError(f"run_tasks: task {t.key!r} waits for {d!r}, which is not "
                                 "a task")
            children[d].append(t.key)
        left[t.key] = len(deps)
    _check_acyclic(by_key, left, children, order)
    ready = [(-t.cost, order[t.key]) for t in tasks if not left[t.key]]
    heapq.heapify(ready)
    keys = [t.key for t in tasks]
    results: dict[Hashable, Any] = {}
    running: dict[Future, Hashable] = {}

    def start() -> Task:
        return by_key[keys[heapq.heappop(ready)[1]]]

    def finish(key: Hashable, value: Any) -> None:
        results[key] = value
        for c in children[key]:
            left[c] -= 1
            if not left[c]:
                heapq.heappush(ready, (-by_key[c].cost, order[c]))
        if done:
            done(key, value)

    def arguments(t: Task) -> tuple:
        return (*t.args, *(results[i] for i in t.inputs))

    try:
        while ready or running:
            if executor is None:  # acyclic: a task is always ready
                t = start()
                finish(t.key, t.fn(*arguments(t)))
                continue
            while ready and len(running) < slots:
                t = start()
                running[executor.submit(t.fn, *arguments(t))] = t.key
            finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for fut in sorted(finished, key=lambda f: order[running[f]]):
                finish(running.pop(fut), fut.result())
    except BaseException:
        # a task failed or Ctrl-C: what has not started never will (a task already running
        # in a caller's executor is the caller's to wait for or cancel)
        for fut in running:
            fut.cancel()
        raise
    return results


def run_in_pool(tasks: Sequence[Task], workers: int, executor: Executor | None = None,
                done: Callable[[Hashable, Any], None] | None = None,
                size: int | None = None) -> dict[Hashable, Any]:
    """:func:`run_tasks` on ``executor`` with ``workers`` slots, or on a :func:`process_pool`
    of ``workers`` processes (never more than ``size``) started and shut down here.

    Parameters
    ----------
    tasks : sequence of Task
        The work (:func:`run_tasks`).
    workers : int
        Worker processes (:func:`check_workers`), and the tasks handed out at once.
    executor : concurrent.futures.Executor, optional
        A pool of ``workers`` processes to run in (default: one started here).
    done : callable(key, result), optional
        Called in this process as each task finishes.
    size : int, optional
        The pieces of work that bound the pool started here (default: every task). A league
        passes its runs, so that the compile tasks in front of them start no extra worker.

    Returns
    -------
    dict
        Every task's result, by key.

    Raises
    ------
    ValueError
        ``workers`` out of range (:func:`check_workers`), or as :func:`run_tasks`.
    Exception
        A task's own error (:func:`run_tasks`); a pool started here is shut down first.
    """
    if executor is not None:
        return run_tasks(tasks, executor, check_workers(workers), done)
    n = pool_size(workers, len(tasks) if size is None else size)
    with process_pool(n) as ex:
        return run_tasks(tasks, ex, n, done)


def _check_acyclic(by_key: dict[Hashable, Task], left: dict[Hashable, int],
                   children: dict[Hashable, list[Hashable]], order: dict[Hashable, int]
                   ) -> None:
    """ValueError naming a task on a cycle, if there is one (Kahn's algorithm, linear)."""
    count = dict(left)
    free = [k for k, n in count.items() if not n]
    seen = 0
    while free:
        k = free.pop()
        seen += 1
        for c in children[k]:
            count[c] -= 1
            if not count[c]:
                free.append(c)
    if seen == len(count):
        return
    # every task left waits for another task left; walk back along them until one repeats:
    # that one is on a cycle (the first one left may only be downstream of it)
    k = min((k for k, n in count.items() if n), key=order.__getitem__)
    path: dict[Hashable, None] = {}
    while k not in path:
        path[k] = None
        t = by_key[k]
        k = next(d for d in (*t.after, *t.inputs) if count[d])
    raise ValueError(f"run_tasks: the tasks wait for each other in a cycle (task {k!r})")


CONNECT_TIMEOUT = 5.0
"""Seconds to reach a ``--scheduler`` before giving up."""


class SchedulerError(SpecError):
    """A ``--scheduler`` address that is invalid or cannot be reached."""


def check_scheduler(address: str | None) -> None:
    """Refuse, without connecting, an address that is not a Dask scheduler address."""
    if address is None or address == "inprocess":
        return
    from distributed.comm.addressing import parse_address, parse_host_port

    hint = "give tcp://HOST:PORT (or tls://, ws://, wss://, ucx://), or 'inprocess'"
    if not isinstance(address, str) or not address.strip():
        raise SchedulerError(f"--scheduler: empty address; {hint}")
    shown = one_line(repr(address), 80)
    try:
        scheme, loc = parse_address(address, strict=False)
    except ValueError as exc:
        raise SchedulerError(f"--scheduler {shown} is not an address ({exc}); {hint}") from None
    if scheme not in ("tcp", "tls", "ws", "wss", "ucx", "inproc"):
        raise SchedulerError(f"--scheduler {shown}: {scheme}:// is not a Dask scheme; {hint}")
    if scheme != "inproc":
        try:
            host, port = parse_host_port(loc)
        except (ValueError, TypeError) as exc:
            raise SchedulerError(f"--scheduler {shown} is not an address "
                                 f"({one_line(str(exc), 80)}); {hint}") from None
        if not re.fullmatch(r"[A-Za-z0-9._\-:\[\]%]+", host or "") or not 0 < port < 65536:
            raise SchedulerError(f"--scheduler {shown}: host {host!r} port {port} is not a "
                                 f"network address; {hint}")


def _handshake(address: str, timeout: float) -> None:
    """Open a Dask comm to ``address`` and close it, within ``timeout`` s: a port that
    accepts TCP but never answers Dask's handshake would otherwise hang Client() for good
    (distributed waits for the handshake without a deadline)."""
    import asyncio

    from distributed.comm import connect as comm_connect

    async def probe() -> None:
        comm = await asyncio.wait_for(comm_connect(address, timeout=timeout), timeout)
        await comm.close()

    err: list[BaseException] = []

    def go() -> None:
        try:
            asyncio.run(probe())
        except BaseException as exc:  # noqa: BLE001 - reported by the caller
            err.append(exc)

    # a thread of its own: the caller may already run an event loop (Jupyter)
    t = threading.Thread(target=go, name="suspensionlab-scheduler-probe", daemon=True)
    t.start()
    t.join(timeout + 1.0)
    if t.is_alive():
        raise TimeoutError(f"no Dask handshake within {timeout:g} s")
    if err:
        exc = err[0]
        if isinstance(exc, asyncio.TimeoutError):
            raise TimeoutError(f"no Dask handshake within {timeout:g} s") from None
        raise exc


def check_reachable(address: str | None, timeout: float | None = None) -> None:
    """Refuse, within ``timeout`` s (default :data:`CONNECT_TIMEOUT`), a scheduler address
    that is invalid or where no Dask server answers; None and "inprocess" pass. For a
    command to call before it writes anything.

    Parameters
    ----------
    address : str, optional
        The ``--scheduler`` value.
    timeout : float, optional
        Seconds to wait for the Dask handshake.
    """
    if address is None or address == "inprocess":
        return
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    check_scheduler(address)
    if address.startswith("inproc"):
        return
    try:
        _handshake(address, timeout)
    except Exception as exc:  # noqa: BLE001 - any failure to connect is one sentence
        raise _unreachable(address, timeout, exc) from None


def _unreachable(address: str, timeout: float, exc: BaseException) -> SchedulerError:
    return SchedulerError(f"cannot reach the Dask scheduler {address} within {timeout:g} s "
                          f"({type(exc).__name__}: {one_line(str(exc), 120)}); start it, "
                          "check the address, or use --scheduler inprocess")


def connect(address: str, timeout: float | None = None):
    """A client of the scheduler at ``address``, or SchedulerError within ``timeout`` s."""
    from dask.distributed import Client

    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    check_reachable(address, timeout)
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 - any failure to connect is one sentence
        raise _unreachable(address, timeout, exc) from None
