"""Ctrl-C: the driver handles it, the workers never see it, and a commit is never cut in half.

A terminal sends SIGINT to every process of the foreground group: the driver and each worker
it started. A worker that took it would print its own ``KeyboardInterrupt`` traceback while
the driver is already shutting the pool down; so workers ignore SIGINT
(:func:`ignore_in_children`, :func:`ignore_here`) and the driver alone stops the work, says so
in one line and exits 130.

:func:`deferred` holds a SIGINT (or SIGTERM) back for the few milliseconds of a commit (the
renames that put a finished output in place): the signal is acted on once the block is done,
so an output is either wholly the old or wholly the new.

Imports: nothing of the package.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["deferred", "ignore_here", "ignore_in_children", "dask_setup"]

_SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None))
                 if s is not None)


def ignore_here() -> None:
    """Ignore SIGINT in this process (a worker: its driver handles Ctrl-C)."""
    with contextlib.suppress(ValueError, OSError):  # not the main thread, or no such signal
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def dask_setup(worker: Any = None) -> None:
    """Dask's preload hook (this module is a worker preload of the local cluster,
    :mod:`.cluster`): the worker process ignores SIGINT.

    Parameters
    ----------
    worker : distributed.Worker, optional
        The worker being started (unused).
    """
    ignore_here()


@contextlib.contextmanager
def ignore_in_children() -> Iterator[None]:
    """Ignore SIGINT while worker processes are started in this block, so that they inherit
    the ignored disposition (kept across fork and exec; Python leaves an ignored SIGINT
    ignored at start-up); this process's own handler is restored at the end. A no-op outside
    the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back until the block is done, then act on the first one
    received (its previous handler runs: KeyboardInterrupt for SIGINT). A no-op outside the
    main thread (only it receives Python signal handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[tuple[int, Any]] = []

    def hold(signum: int, frame: Any) -> None:
        if not got:
            got.append((signum, frame))

    old = {}
    for s in _SIGNALS:
        with contextlib.suppress(ValueError, OSError):
            old[s] = signal.signal(s, hold)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if got:
            signum, frame = got[0]
            h = old.get(signum)
            if callable(h):
                h(signum, frame)
            elif h == signal.SIG_DFL:
                signal.raise_signal(signum)
