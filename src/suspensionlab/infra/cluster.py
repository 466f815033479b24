"""A local Dask cluster that serves no HTTP at all.

``LocalCluster(dashboard_address=None)`` still starts the scheduler's HTTP server (on
127.0.0.1:8787, or a random port if that is taken) with its JSON, Prometheus, health and proxy
routes, and an HTTP server on a random port in every worker: distributed starts them
unconditionally (dask/distributed#7207, #8136), and no setting turns them off. Here the
scheduler and the workers are subclasses whose HTTP server is created but never listens, so
the only sockets are the Dask comms (scheduler, workers, nannies) on 127.0.0.1.

The cluster is also quiet and leaves nothing behind: its workers ignore Ctrl-C (the driver
handles it: :mod:`suspensionlab.infra.interrupt`), they get time to shut down before a
nanny would kill them
(distributed's 4-s default logs "Worker process still alive after 4.0 seconds, killing" on a
loaded machine), and their scratch space is a private temporary folder removed on close
(not ``$TMPDIR/dask-scratch-space``).

A module of its own, so that ``import suspensionlab`` does not import distributed.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import signal
import tempfile
from typing import Any

import dask
from distributed import Nanny, Scheduler, SpecCluster, Worker
from distributed.http.routing import RoutingApplication
from tornado.httpserver import HTTPServer

__all__ = ["local_cluster", "NoHTTPScheduler", "NoHTTPWorker", "PatientNanny", "LocalCluster"]

CLOSE_TIMEOUT = 30.0
"""Seconds a worker is given to shut down before its nanny kills it."""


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


class PatientNanny(Nanny):
    """A nanny that gives its worker :data:`CLOSE_TIMEOUT` s to shut down."""

    patience = CLOSE_TIMEOUT

    async def close(self, timeout: float = CLOSE_TIMEOUT, reason: str = "nanny-close"):
        """Close the worker, waiting up to ``patience`` s before killing it.

        Parameters
        ----------
        timeout : float
            Ignored below ``patience`` (distributed's default is 5 s).
        reason : str
            Logged by distributed.
        """
        return await super().close(timeout=self.patience, reason=reason)


class LocalCluster(SpecCluster):
    """A SpecCluster that removes its scratch folder once closed."""

    scratch: str | None = None

    def abort(self) -> None:
        """Close at once, after Ctrl-C: workers still computing are killed without a word
        (the driver says what was kept)."""
        for w in list(self.workers.values()):
            if isinstance(w, PatientNanny):
                w.patience = 1.0
            # killed first: a worker asked to close logs a warning per task it cancels
            with contextlib.suppress(AttributeError):
                w.close_gracefully(reason="interrupted")  # no restart of the killed worker
            pid = getattr(w, "pid", None)
            if pid:
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
        quiet = [logging.getLogger(n) for n in ("distributed", "distributed.nanny")]
        levels = [lg.level for lg in quiet]
        for lg in quiet:
            lg.setLevel(logging.CRITICAL + 1)
        try:
            self.close()
        finally:
            for lg, lv in zip(quiet, levels):
                lg.setLevel(lv)

    async def _close(self) -> None:
        try:
            await super()._close()
        finally:
            if self.scratch:
                shutil.rmtree(self.scratch, ignore_errors=True)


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
    scratch = tempfile.mkdtemp(prefix="suspensionlab-dask-")
    scheduler = {"cls": NoHTTPScheduler,
                 "options": {"host": host, "port": 0, "protocol": "tcp://",
                             "dashboard": False, "dashboard_address": None}}
    worker = {"cls": PatientNanny,
              "options": {"host": host, "protocol": "tcp://", "nthreads": 1,
                          "worker_class": NoHTTPWorker, "dashboard": False,
                          "dashboard_address": None, "silence_logs": silence_logs,
                          "local_directory": scratch,
                          # Ctrl-C is the driver's: the workers ignore it from the start
                          "preload": ["suspensionlab.infra.interrupt"],
                          "memory_limit": parse_memory_limit(
                              "auto", 1, workers, logger=logging.getLogger(__name__))}}
    try:
        # every Dask server makes its scratch space in temporary-directory: the scheduler too
        with dask.config.set({"temporary-directory": scratch}):
            cluster = LocalCluster(scheduler=scheduler,
                                   workers={i: worker for i in range(workers)},
                                   worker=worker, silence_logs=silence_logs)
    except BaseException:
        shutil.rmtree(scratch, ignore_errors=True)
        raise
    cluster.scratch = scratch
    return cluster
