"""Where the work runs: a local process pool that dies with its owner, and the address of a
Dask scheduler checked and connected to (the local Dask cluster is :mod:`.cluster`).

distributed is imported only when a client is made, so that ``import suspensionlab`` stays
light.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing as mp
import os
import re
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor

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
