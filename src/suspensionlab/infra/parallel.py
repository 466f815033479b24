"""Where the work runs: a local process pool that dies with its parent, a Dask cluster.

A local Dask cluster that serves no HTTP at all:

``LocalCluster(dashboard_address=None)`` still starts the scheduler's HTTP server (on
127.0.0.1:8787, or a random port if that is taken) with its JSON, Prometheus, health and proxy
routes, and an HTTP server on a random port in every worker: distributed starts them
unconditionally (dask/distributed#7207, #8136), and no setting turns them off. Here the
scheduler and the workers are subclasses whose HTTP server is created but never listens, so
the only sockets are the Dask comms (scheduler, workers, nannies) on 127.0.0.1.
"""

from __future__ import annotations

import ctypes
import logging
import multiprocessing as mp
import os
import re
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from distributed import Nanny, Scheduler, SpecCluster, Worker
from distributed.http.routing import RoutingApplication
from tornado.httpserver import HTTPServer

from .checks import SpecError, one_line


class _NoHTTP:
    """Mixin: an HTTP server object for the code that expects one, bound to no port."""

    def start_http_server(self, routes: Any, dashboard_address: Any, default_port: int = 0,
                          ssl_options: Any = None) -> None:
        self.http_application = RoutingApplication([])
        self.http_server = HTTPServer(self.http_application)
        self.http_server.address, self.http_server.port = None, None


class NoHTTPScheduler(_NoHTTP, Scheduler):
    """A Dask scheduler without its HTTP server."""


class NoHTTPWorker(_NoHTTP, Worker):
    """A Dask worker without its HTTP server."""


def local_cluster(workers: int, silence_logs: int = logging.WARN) -> SpecCluster:
    """``workers`` single-threaded worker processes (each under a nanny) and a scheduler, all
    on 127.0.0.1, with no dashboard and no HTTP endpoint.

    Parameters
    ----------
    workers : int
        Number of worker processes.
    silence_logs : int
        Log level below which the cluster's log output is dropped.

    Returns
    -------
    distributed.SpecCluster
        Started; close it (or use it as a context manager) when done.
    """
    from distributed.worker_memory import parse_memory_limit

    host = "127.0.0.1"
    scheduler = {"cls": NoHTTPScheduler,
                 "options": {"host": host, "port": 0, "protocol": "tcp://",
                             "dashboard": False, "dashboard_address": None}}
    worker = {"cls": Nanny,
              "options": {"host": host, "protocol": "tcp://", "nthreads": 1,
                          "worker_class": NoHTTPWorker, "dashboard": False,
                          "dashboard_address": None, "silence_logs": silence_logs,
                          "memory_limit": parse_memory_limit(
                              "auto", 1, workers, logger=logging.getLogger(__name__))}}
    return SpecCluster(scheduler=scheduler, workers={i: worker for i in range(workers)},
                       worker=worker, silence_logs=silence_logs)


_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _watch_parent(parent: int) -> None:
    """Fallback where PR_SET_PDEATHSIG is missing: exit once the parent is gone (a dead
    parent's children are re-parented, so getppid changes)."""
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            os._exit(1)


def _worker_init(parent: int) -> None:
    """Pool worker start-up: die with the parent, even if it is killed with SIGKILL (it then
    cannot shut its pool down, and the workers would compute on for minutes)."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # no usable libc: the watchdog still works
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), name="suspensionlab-parent",
                     daemon=True).start()


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool whose workers exit when this process dies.

    The workers are started from the calling thread (fork) or by it (spawn); PR_SET_PDEATHSIG
    fires when that thread exits, so keep the pool inside the thread that made it (``with``).
    """
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                               initargs=(os.getpid(),))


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


def connect(address: str, timeout: float | None = None):
    """A client of the scheduler at ``address``, or SchedulerError within ``timeout`` s."""
    from dask.distributed import Client

    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    check_scheduler(address)
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 - any failure to connect is one sentence
        raise SchedulerError(f"cannot reach the Dask scheduler {address} within {timeout:g} "
                             f"s ({type(exc).__name__}: {one_line(str(exc), 120)}); start it, "
                             "check the address, or use --scheduler inprocess") from None
