"""Compilation helpers: one place decides how the physics is compiled and cached.

Numba's on-disk cache keys a function on its own source file only, so a change in a callee
defined in another module leaves a stale cached caller. Every compiled function of the package
is therefore cached under a directory named after a hash of the package's sources: any
edit to any of them gives a fresh cache, and an installed release reuses its cache across
processes (the cold-start cost is paid once per release).

`pure` turns a compiled function back into plain Python, recursively, so the SciPy reference
backend evaluates exactly the same equations without Numba.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import shutil
import stat
import sys
import time
import types
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba.core import caching as _nb_caching
from numba.core import config as _nb_config
from numba.core.registry import CPUDispatcher

_PKG_DIR = Path(__file__).resolve().parents[1]


def _source_hash() -> str:
    """The cache generation: Numba's version and every source file of the package (a
    constant such as ``gains.MAX_GAINS`` reaches compiled code through modules that import
    it, so no hand-kept list of "compiled modules" is complete)."""
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(_PKG_DIR.rglob("*.py")):
        h.update(str(path.relative_to(_PKG_DIR)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


class CacheDirWarning(UserWarning):
    """The on-disk compile cache is not used (a folder others could write to, or none)."""


def _cache_base() -> Path:
    base = os.environ.get("SUSPENSIONLAB_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        base = str(Path(xdg) / "suspensionlab")
    return Path(base).expanduser().absolute()


def _unsafe(path: Path, inside: bool = False) -> str | None:
    """Why ``path`` may not hold (or, ``inside`` the cache, be) a cache that is unpickled
    (None: it may)."""
    try:
        st = os.lstat(path) if inside else os.stat(path)
    except OSError as exc:
        return f"not usable ({exc.strerror or exc})"
    if stat.S_ISLNK(st.st_mode):
        return "a symbolic link"
    if not inside and not stat.S_ISDIR(st.st_mode):
        return "not a directory"
    if hasattr(os, "geteuid") and st.st_uid != os.geteuid():
        return f"owned by another user (uid {st.st_uid})"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"writable by group or others (mode {stat.S_IMODE(st.st_mode):04o})"
    return None


def _private_cache_dir(base: Path, leaf: str) -> tuple[Path | None, str | None]:
    """``base/leaf``, created with mode 0o700 (and any missing parent), if it is safe to load
    compiled code from: it and ``base`` (and every folder created here) owned by this user
    and not writable by group or others. Returns (path, None) or (None, the warning).

    Numba's cache files are pickles: anyone who can write to the folder can make this
    process run their code.
    """
    def refuse(d: Path, why: str, what: str = "folder") -> tuple[None, str]:
        if "writable" in why:
            fix = f"chmod go-w {d}" if what == "folder" else f"chmod -R go-w {target}"
        else:
            fix = f"use a folder of your own (set SUSPENSIONLAB_CACHE_DIR) or remove {d}"
        return None, (f"suspensionlab: the Numba cache {what} {d} is {why}; compiling "
                      f"without the on-disk cache (fix: {fix})")

    target = base / leaf
    missing = []
    p = target
    while not os.path.lexists(p) and p != p.parent:
        missing.append(p)
        p = p.parent
    if base not in missing and (why := _unsafe(base)):  # nothing is created in it then
        return refuse(base, why)
    for d in reversed(missing):
        try:
            os.mkdir(d, 0o700)
        except FileExistsError:
            pass
        except OSError as exc:
            return None, (f"suspensionlab: cannot create the Numba cache folder {d} "
                          f"({exc.strerror or exc}); compiling without the on-disk cache "
                          "(set SUSPENSIONLAB_CACHE_DIR to a private folder)")
    for d in [base, *[m for m in missing if m not in (base, target)], target]:
        if why := _unsafe(d):
            return refuse(d, why)
    # what an earlier process (another umask) wrote inside must be private too
    for root, dirs, files in os.walk(target):
        for name in dirs + files:
            if why := _unsafe(Path(root, name), inside=True):
                return refuse(Path(root, name), why, "entry")
    if stat.S_IMODE(os.stat(target).st_mode) & 0o077:
        # no one else may even enter it: Numba creates its subfolders with the umask's mode
        with contextlib.suppress(OSError):
            os.chmod(target, 0o700)
    return target, None


PRUNE_AFTER_S = 7 * 86400.0
"""A cache generation unused for longer than this (s) is removed when a new one is created."""
_GENERATION = re.compile(r"numba-[0-9a-f]{16}")


def _prune_generations(base: Path, current: Path, created: bool,
                       max_age_s: float = PRUNE_AFTER_S) -> list[Path]:
    """Mark ``current`` as used now; if it was just ``created``, remove the old generations.

    Every source edit or release makes a new ``numba-<hash>`` folder, so old ones pile up.
    Removed are only folders directly in ``base`` named ``numba-`` + 16 hex digits, other than
    ``current``, owned by this user, and not used (mtime, which this function refreshes on
    every use) for more than ``max_age_s``. A symbolic link is never followed nor removed.
    Call it only with a ``base`` that passed :func:`_private_cache_dir` (no one else can
    create or swap entries in it). Best effort: an error leaves the entry and is not raised.
    Returns the folders removed.
    """
    with contextlib.suppress(OSError):
        os.utime(current)  # folder mtime = last use (Numba does not touch it on a cache hit)
    if not created:
        return []
    removed = []
    now = time.time()
    try:
        entries = list(os.scandir(base))
    except OSError:
        return []
    for e in entries:
        try:
            if (not _GENERATION.fullmatch(e.name) or e.name == current.name
                    or not e.is_dir(follow_symlinks=False)):
                continue
            st = e.stat(follow_symlinks=False)
            if ((hasattr(os, "geteuid") and st.st_uid != os.geteuid())
                    or now - st.st_mtime <= max_age_s):
                continue
            # rmtree never follows a symlink inside (and refuses one at the top)
            shutil.rmtree(e.path)
            removed.append(Path(e.path))
        except OSError:
            continue
    return removed


def _cache_dir() -> str | None:
    base, leaf = _cache_base(), f"numba-{_source_hash()}"
    created = not os.path.lexists(base / leaf)
    path, warning = _private_cache_dir(base, leaf)
    if warning or path is None:
        # one line (no source line: the 'file' is not a real one), once per process
        warnings.warn_explicit(str(warning), CacheDirWarning, "suspensionlab", 0)
        return None  # an unsafe cache folder: nothing is read, written or removed there
    _prune_generations(base, path, created)
    return str(path)


# None: compile without the on-disk cache (never load pickles from an unsafe folder)
CACHE_DIR = _cache_dir()


def _own_subfolders() -> set[str]:
    """The subfolders of ``CACHE_DIR`` that hold this checkout's kernels: Numba files a
    kernel under its source folder's name and a hash of that folder's path, so another
    checkout of the same sources (a worktree, a CI clone, an installed copy) writes its own
    subfolders beside these (empty if Numba's locator is not where this expects it)."""
    subpath = getattr(getattr(_nb_caching, "_CacheLocator", None),
                      "get_suitable_cache_subpath", None)
    if subpath is None:
        return set()
    here = Path(os.path.abspath(__file__)).parents[1]
    dirs = {p.parent for p in here.rglob("*.py")} | {p.parent for p in _PKG_DIR.rglob("*.py")}
    return {subpath(str(d / "x.py")) for d in dirs}


# Numba's index file name: the kernel, its digest if specialised, its line, and this
# interpreter's version and ABI flags (numba.core.caching._CacheImpl.get_filename_base): a
# file another Python wrote in the same folder is not this one's cache
_INDEX = (r"(_[0-9a-f]{12})?-\d+"
          + re.escape(f".py{sys.version_info[0]}{sys.version_info[1]}"
                      f"{getattr(sys, 'abiflags', '')}.nbi"))


def on_disk(*names: str) -> bool:
    """Whether the on-disk cache of this version, in this checkout's folders, holds a
    compiled kernel of each of ``names`` (False without a usable cache folder).

    A name is Numba's ``module.function`` as the cache files are named (``sampled.hw_loop``);
    a specialised kernel matches with its digest (``sampled.ctrl_step_c_lqr`` matches
    ``sampled.ctrl_step_c_lqr_713e039adae9``, not ``..._lqr_preview_...``). It tells that
    some specialisation was compiled, not which argument types: enough to skip a warm-up
    that would only load what is there (a wrong guess costs time, never a result).

    Parameters
    ----------
    *names : str
        The kernels, as ``module.function``.

    Returns
    -------
    bool
        True if every name has an index file of this Python in this checkout's folders.
    """
    if CACHE_DIR is None:
        return False
    files = []
    for sub in _own_subfolders():
        with contextlib.suppress(OSError):
            files += [f for f in os.listdir(os.path.join(CACHE_DIR, sub)) if f.endswith(".nbi")]
    return all(any(re.fullmatch(re.escape(n) + _INDEX, f) for f in files) for n in names)


def jit(func: Callable | None = None, **kwargs: Any):
    """``numba.njit(cache=True)`` with the package's own, source-hashed cache directory
    (``numba.njit`` without a cache if that folder is not private, see ``CACHE_DIR``, or with
    ``cache=False``, for functions bound to code outside the package such as a test's).

    NumPy's error model: a float division by zero gives inf or NaN, which the integrators
    report as a non-finite state with its time, instead of Python's check on every division
    (10-20 % of a closed-loop right-hand side, measured; results are otherwise identical).

    Parameters
    ----------
    func : callable, optional
        The function to compile; without it (``@jit(inline="always")``), a decorator.
    **kwargs
        Options of ``numba.njit`` (``cache=False`` compiles without the on-disk cache;
        ``error_model`` defaults to ``"numpy"``).

    Returns
    -------
    numba dispatcher or callable
        The compiled function, or the decorator that compiles one.
    """
    kwargs = {"error_model": "numpy", **kwargs}
    cache = kwargs.pop("cache", True)

    def wrap(f: Callable):
        if CACHE_DIR is None or not cache:
            return numba.njit(cache=False, **kwargs)(f)
        old = _nb_config.CACHE_DIR
        _nb_config.CACHE_DIR = CACHE_DIR
        try:
            return numba.njit(cache=True, **kwargs)(f)
        finally:
            _nb_config.CACHE_DIR = old

    return wrap(func) if func is not None else wrap


#: modules read by name only: their contents are the installed library's (numba's version is
#: in the cache folder's name), not code the user edits
_LIBRARY_ROOTS = frozenset({"numpy", "math", "cmath", "numba", "scipy", "operator",
                            "builtins"})


class _Digest:
    """What a compiled function compiles to, fed to a hash: bytecode, constants, names,
    defaults, closures and, through the global names and module attributes it reads, every
    function, dispatcher and constant it depends on. ``complete`` turns False on an object it
    cannot hash by value (then the result must not be cached on disk)."""

    def __init__(self) -> None:
        self.h = hashlib.sha256()
        self.seen: set[int] = set()
        self.complete = True

    def add(self, obj: Any, names: tuple[str, ...] = ()) -> None:
        h = self.h
        if isinstance(obj, CPUDispatcher):
            h.update(repr(sorted(obj.targetoptions.items())).encode())
            obj = obj.py_func
        if isinstance(obj, types.FunctionType):
            if id(obj) in self.seen:
                h.update(b"<seen>" + obj.__qualname__.encode())
                return
            self.seen.add(id(obj))
            h.update(obj.__qualname__.encode())
            code_names = _names(obj.__code__)
            self.add(obj.__code__)
            self.add(obj.__defaults__)
            self.add(tuple(sorted((obj.__kwdefaults__ or {}).items())))
            g = obj.__globals__
            for name in code_names:
                if name in g:
                    h.update(b"g:" + name.encode())
                    self.add(g[name], code_names)
            for cell in obj.__closure__ or ():
                self.add(cell.cell_contents, code_names)
        elif isinstance(obj, types.CodeType):
            h.update(obj.co_code)
            h.update(repr((obj.co_names, obj.co_varnames, obj.co_freevars)).encode())
            for c in obj.co_consts:
                self.add(c)
        elif isinstance(obj, types.ModuleType):
            h.update(b"m:" + obj.__name__.encode())
            if obj.__name__.split(".")[0] in _LIBRARY_ROOTS or id(obj) in self.seen:
                return
            self.seen.add(id(obj))
            # a module of the user's or the package's: what the code reads from it (mod.CONST,
            # mod.helper) is followed like a global
            for name in names:
                if not name.startswith("__") and hasattr(obj, name):
                    h.update(b"a:" + name.encode())
                    self.add(getattr(obj, name), names)
        elif isinstance(obj, np.ndarray):
            h.update(str((obj.dtype, obj.shape)).encode() + obj.tobytes())
        elif isinstance(obj, np.generic):
            h.update(str(obj.dtype).encode() + obj.tobytes())
        elif isinstance(obj, (tuple, list, frozenset)):
            h.update(f"{type(obj).__name__}{len(obj)}".encode())
            for x in obj:
                self.add(x, names)
        elif isinstance(obj, (int, float, complex, str, bytes, bool, type(None))):
            h.update(repr(obj).encode())
        elif isinstance(obj, type):
            h.update(f"t:{obj.__module__}.{obj.__qualname__}".encode())
        elif type(obj).__module__.split(".")[0] in _LIBRARY_ROOTS:
            # a ufunc, a numba type, a builtin function: the library's, by name
            h.update(f"l:{type(obj).__qualname__}:{getattr(obj, '__name__', '')}".encode())
        else:
            h.update(f"?:{type(obj).__qualname__}".encode())
            self.complete = False


def _names(code: types.CodeType) -> tuple[str, ...]:
    names = list(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names += _names(c)
    return tuple(dict.fromkeys(names))


def code_digest(*objs: Any) -> str:
    """A short hash of the code ``objs`` compile to.

    Functions and dispatchers are followed through the globals, closure cells and module
    attributes they read (``mod.CONST``, ``helpers.h``), recursively; bytecode, names,
    constants and defaults enter by value, a dispatcher's compile options too; arrays and NumPy
    scalars by their bytes; NumPy, math and Numba by name. Two calls agree when the compiled
    code would be the same, up to hash collisions.

    Parameters
    ----------
    *objs
        Functions, dispatchers, arrays and constants.

    Returns
    -------
    str
        12 hexadecimal digits of a SHA-256; with a trailing ``"?"`` when an object could not
        be hashed by value (:func:`specialise` then compiles without the on-disk cache).
    """
    d = _Digest()
    for o in objs:
        d.add(o)
    return d.h.hexdigest()[:12] + ("" if d.complete else "?")


def _bound_copy(template: Callable, name: str, cache: bool,
                bindings: dict[str, Any]) -> tuple[types.FunctionType, bool]:
    """(A copy of ``template`` with ``bindings`` as globals, named ``name`` + the digest of the
    bindings; whether it may be cached on disk)."""
    g = dict(template.__globals__)
    g.update(bindings)
    digest = code_digest(*(bindings[k] for k in sorted(bindings)), tuple(sorted(bindings)))
    if digest.endswith("?"):  # something bound is not hashed by value: never cache it
        cache, digest = False, digest[:-1]
    name = f"{name}_{digest}"
    f = types.FunctionType(template.__code__, g, name, template.__defaults__, template.__closure__)
    f.__qualname__ = name
    f.__module__ = template.__module__
    return f, cache


def specialise(template: Callable, name: str, parallel: bool = False, cache: bool = True,
               inline: bool = False, **bindings: Any):
    """Compile a copy of ``template`` with some global names bound to other objects.

    This is how one integrator source serves every system: the integrator calls a global
    ``RHS``; each system gets its own cached copy with ``RHS`` bound to its right-hand side.
    A dispatcher passed as an argument would defeat Numba's cache (its type is the object).

    Numba's on-disk cache knows a function by its source file and qualified name, and its
    index checks only the template's own bytecode, not what the bound names compile to. The
    name therefore ends with :func:`code_digest` of the bindings: a changed law (a user's,
    from a file outside the package) or a changed gain layout is never served from a stale
    compile. The copy releases the GIL (``nogil``), so that
    :func:`suspensionlab.numerics.interrupt.call` can run it in a helper thread.

    Parameters
    ----------
    template : function
        The plain-Python template (its global names are looked up in its module).
    name : str
        The compiled copy's name (the digest of the bindings is appended).
    parallel : bool
        Compile with ``parallel=True``.
    cache : bool
        Use the on-disk cache.
    inline : bool
        Compile with ``inline="always"`` (a step of an integrator).
    **bindings
        Global name = object (a dispatcher, an array, a constant) bound in the copy.

    Returns
    -------
    numba dispatcher
        The compiled copy.
    """
    f, cache = _bound_copy(template, name, cache, bindings)
    # nogil: a kernel can run in a helper thread while the main thread waits for Ctrl-C
    # (numerics.interrupt); the compiled code itself is the same
    opts: dict[str, Any] = {"cache": cache, "nogil": True}
    if parallel:
        opts["parallel"] = True
    if inline:  # a step of an integrator: inlined into it at Numba IR level, like its body
        opts["inline"] = "always"
    return jit(f, **opts)


def specialise_cfunc(template: Callable, name: str, signature: Any, cache: bool = True,
                     **bindings: Any):
    """Compile a copy of ``template``, with global names bound as in :func:`specialise`, as a
    C callback of a fixed ``signature``.

    Numba types such a callback as a first-class function of its signature (not as its own
    object, as it types a dispatcher), so a kernel that takes it as an argument is compiled
    once for every callback of that signature: the ECU loop of
    :mod:`suspensionlab.sim.sampled` takes each controller law this way, instead of being
    compiled again, whole, per law (docs/numerics.md, "Cold start"). The call goes through a
    pointer: worth it only where it is rare next to the caller's own work. The error model and
    the on-disk cache are those of :func:`jit`; the arithmetic is the same as a dispatcher's.

    Parameters
    ----------
    template : function
        The plain-Python template (its global names are looked up in its module).
    name : str
        The compiled copy's name (the digest of the bindings is appended).
    signature : numba signature
        The callback's signature, e.g. ``float64(float64, float64[::1])``.
    cache : bool
        Use the on-disk cache.
    **bindings
        Global name = object (a dispatcher, an array, a constant) bound in the copy.

    Returns
    -------
    numba CFunc
        The compiled callback (pass it to a compiled kernel as an argument).
    """
    f, cache = _bound_copy(template, name, cache, bindings)
    if CACHE_DIR is None or not cache:
        return numba.cfunc(signature, cache=False, error_model="numpy")(f)
    old = _nb_config.CACHE_DIR
    _nb_config.CACHE_DIR = CACHE_DIR
    try:  # a cfunc compiles (or loads) at once, and finds its cache folder then
        return numba.cfunc(signature, cache=True, error_model="numpy")(f)
    finally:
        _nb_config.CACHE_DIR = old


_PURE: dict[int, Callable] = {}


def pure(fn: Callable) -> Callable:
    """Plain-Python copy of a compiled function whose compiled callees are plain Python too.

    Parameters
    ----------
    fn : numba dispatcher or function
        The compiled function (or its Python function).

    Returns
    -------
    function
        The plain-Python copy (one per ``fn``, cached).
    """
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
