"""Ctrl-C inside a compiled run: the kernel notices it and returns with the time reached.

Why a plain call cannot do it. While compiled code runs, CPython's SIGINT handler only marks
the signal as pending; the Python-level handler (which raises KeyboardInterrupt) runs at the
next bytecode the main thread executes. The first bytecode after a long Numba kernel is the
one Numba's own boxing of the returned arrays calls (``numba.core.serialize._numba_unpickle``,
to rebuild the arrays' types): KeyboardInterrupt is raised inside it, Numba's generated code
does not check that call's NULL result, and the process dies with a segmentation fault
(SIGSEGV, exit -11) after the whole run, printing nothing (numba issues #2324, #5551).

What :func:`call` does instead. The kernel is compiled ``nogil`` and run in a helper thread;
the main thread waits for it, so the KeyboardInterrupt is raised in the main thread's wait,
never inside Numba's boxing (signal handlers run only in the main thread). On it, the main
thread sets a one-element flag array the kernel polls every few thousand steps
(``engine.POLL_MASK``); the kernel returns status ``INTERRUPTED`` with the time and state it
reached, and marks the flag as seen (2). Polling a flag costs nothing measurable
(benchmarks/compare_sources.py) and leaves every result bit-identical: no arithmetic changes,
and a run that is not interrupted is the very same loop. Chunked integration that returns to
Python every so often was the alternative; it would have to carry the step controller's
whole state across chunks to stay bit-identical, in every kernel.

The compile (first call, tens of seconds) is done in the main thread beforehand, where Ctrl-C
interrupts it as any Python code.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

#: flag values: 0 run on, 1 asked to stop, 2 the kernel stopped on it
RUN, ASKED, STOPPED = 0, 1, 2


def new_flag() -> np.ndarray:
    """A stop flag for a kernel: one int64, 0 (run on).

    Returns
    -------
    ndarray of int64, shape (1,)
        0: run on; set to 1 to ask the kernel to stop; the kernel sets 2 when it stopped.
    """
    return np.zeros(1, dtype=np.int64)


def _compile_here(fn: Any, args: tuple) -> None:
    """Compile (or load from the cache) ``fn`` for ``args`` in this thread, the first time
    (typing the arguments on every call would cost more than the thread; a second signature
    of the same kernel, which the package never makes, would compile in the helper thread:
    Ctrl-C then waits for that compile)."""
    if getattr(fn, "overloads", True):
        return  # compiled already, or a plain-Python function
    fn.compile(tuple(fn.typeof_pyval(a) for a in args))


def call(fn: Callable, *args: Any) -> Any:
    """``fn(*args, stop)`` so that Ctrl-C stops it cleanly: the kernel returns early with its
    status ``INTERRUPTED`` and the time it reached (its own return value), instead of being
    ignored until it ends and then crashing the process.

    From the main thread the kernel (compiled with ``nogil``, as :func:`~.jit.specialise`
    compiles) runs in a helper thread while this thread waits; elsewhere (a worker thread,
    where no signal arrives) it is called directly.

    Parameters
    ----------
    fn : numba dispatcher
        A kernel whose last argument is a stop flag (:func:`new_flag`) it polls.
    *args
        Its arguments before the flag.

    Returns
    -------
    object
        What ``fn`` returned (on an interrupt, its INTERRUPTED status and the time reached).

    Raises
    ------
    KeyboardInterrupt
        Ctrl-C came while the kernel was finishing and it returned without seeing it (it had
        no step left to poll at): the interrupt is not lost.
    """
    stop = new_flag()
    if threading.current_thread() is not threading.main_thread():
        return fn(*args, stop)
    _compile_here(fn, (*args, stop))
    box: dict[str, Any] = {}
    done = threading.Event()
    n_threads = numba.get_num_threads()  # thread-local in Numba: the caller's, for prange

    def target() -> None:
        try:
            numba.set_num_threads(n_threads)
            box["value"] = fn(*args, stop)
        except BaseException as exc:  # handed to the caller's thread
            box["error"] = exc
        finally:
            done.set()

    worker = threading.Thread(target=target, name="suspensionlab-kernel", daemon=True)
    worker.start()
    interrupt: BaseException | None = None
    while not done.is_set():
        try:
            done.wait()
        except KeyboardInterrupt as exc:  # Ctrl-C (again): ask the kernel to stop, wait
            interrupt = interrupt or exc
            stop[0] = ASKED
    worker.join()
    if "error" in box:
        raise box["error"]
    if interrupt is not None and stop[0] != STOPPED:
        raise interrupt
    return box["value"]
