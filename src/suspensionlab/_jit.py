"""Compilation helpers: one place decides how the physics is compiled and cached.

Numba's on-disk cache keys a function on its own source file only, so a change in a callee
defined in another module leaves a stale cached caller. Every compiled function of the package
is therefore cached under a directory named after a hash of the package's compiled sources:
any edit to any of them gives a fresh cache, and an installed release reuses its cache across
processes (the cold-start cost is paid once per release).

`pure` turns a compiled function back into plain Python, recursively, so the SciPy reference
backend evaluates exactly the same equations without Numba.
"""

from __future__ import annotations

import hashlib
import os
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from numba.core import config as _nb_config
from numba.core.registry import CPUDispatcher

_PKG_DIR = Path(__file__).resolve().parent
# Modules whose functions are compiled; their text defines the cache generation.
_COMPILED_MODULES = (
    "_jit.py",
    "layout.py",
    "road.py",
    "plant.py",
    "passive.py",
    "filter.py",
    "landing_tire.py",
    "rbf.py",
    "backstepping.py",
    "nac.py",
    "engine.py",
    "batch.py",
    "discrete.py",
)


def _source_hash() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    for name in _COMPILED_MODULES:
        path = _PKG_DIR / name
        if path.exists():
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _cache_dir() -> str:
    base = os.environ.get("SUSPENSIONLAB_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        base = str(Path(xdg) / "suspensionlab")
    return str(Path(base) / f"numba-{_source_hash()}")


CACHE_DIR = _cache_dir()


def jit(func: Callable | None = None, **kwargs: Any):
    """``numba.njit(cache=True)`` with the package's own, source-hashed cache directory."""

    def wrap(f: Callable):
        old = _nb_config.CACHE_DIR
        _nb_config.CACHE_DIR = CACHE_DIR
        try:
            return numba.njit(cache=True, **kwargs)(f)
        finally:
            _nb_config.CACHE_DIR = old

    return wrap(func) if func is not None else wrap


def specialise(template: Callable, name: str, parallel: bool = False, **bindings: Any):
    """Compile a copy of ``template`` with some global names bound to other objects.

    This is how one integrator source serves every system: the integrator calls a global
    ``RHS``; each system gets its own cached copy with ``RHS`` bound to its right-hand side.
    A dispatcher passed as an argument would defeat Numba's cache (its type is the object).
    """
    g = dict(template.__globals__)
    g.update(bindings)
    f = types.FunctionType(template.__code__, g, name, template.__defaults__, template.__closure__)
    f.__qualname__ = name
    f.__module__ = template.__module__
    return jit(f, parallel=True) if parallel else jit(f)


_PURE: dict[int, Callable] = {}


def pure(fn: Callable) -> Callable:
    """Plain-Python copy of a compiled function whose compiled callees are plain Python too."""
    key = id(fn)
    if key in _PURE:
        return _PURE[key]
    py = fn.py_func if isinstance(fn, CPUDispatcher) else fn
    g = dict(py.__globals__)
    out = types.FunctionType(py.__code__, g, py.__name__, py.__defaults__, py.__closure__)
    _PURE[key] = out
    for name in py.__code__.co_names:
        obj = g.get(name)
        if isinstance(obj, CPUDispatcher):
            g[name] = pure(obj)
    return out
