"""The controller registry: every controller a run can close the loop with, read when used.

:func:`register` adds a controller, built in or defined outside the package; every runner
(``simulate``, ``simulate_batch``, ``simulate_sampled`` and the hardware presets, ``compare``,
``sweep``, ``tune``, the full car per corner, the gymnasium policies) looks the name up at call
time, so a controller registered after import is found everywhere. A pip-installed plugin
registers itself through the entry-point group :data:`ENTRY_POINT_GROUP`, loaded the first
time a name is looked up (like ``gymnasium.register``'s plugins).

Work sent to other processes carries the controllers registered outside the package with it
(:func:`snapshot`, :func:`run_registered`), so a pool started with ``spawn`` or a Dask
cluster knows them too.

The law's calling convention (docs/controllers.md has a worked example)::

    u = law(t, y, xc, p, dxc, wk)       # valve current, mA; writes dxc = d xc / dt

- ``t``: time, s;
- ``y``: the eight measurable signals ``xs, vs, xu, vu, PL, Av, xr, vr`` (SI: m, m/s, Pa,
  m^2); those the controller does not declare in ``measures`` are NaN;
- ``xc``: the controller's own states (read only), ``dxc``: their derivatives (write all);
- ``p``: the parameter vector: the plant's entries (:mod:`suspensionlab.model.layout`) and
  the controller's own gains at ``p[MyGains.index(name)]`` (``MyGains`` its
  :class:`~suspensionlab.model.gains.GainSet`);
- ``wk``: scratch of ``n_work`` floats (the hot path allocates nothing).
"""

from __future__ import annotations

import dis
import hashlib
import importlib
import importlib.metadata
import os
import sys
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from functools import partial
from pathlib import Path
from types import ModuleType
from typing import Any

import cloudpickle
import numpy as np
from numba.core.registry import CPUDispatcher

from ..infra.checks import did_you_mean, shown
from ..model.gains import GainError, GainSet, declare, withdraw
from ..model.layout import pack as plant_pack
from ..model.params import Params
from .base import BASE_OUTPUTS, MEASURABLE, Controller, Law, no_projection, no_signals

__all__ = ["register", "unregister", "get", "names", "CONTROLLERS", "ENTRY_POINT_GROUP",
           "snapshot", "restore", "run_registered", "is_builtin", "load_module",
           "load_plugins", "check_law", "undeclared_reads", "require_available"]

#: The entry-point group of controller plugins. Each entry point names a :class:`Controller`,
#: or a callable that registers its controllers (and may return one to register).
ENTRY_POINT_GROUP = "suspensionlab.controllers"

_REGISTRY: dict[str, Controller] = {}
_BUILTIN: set[str] = set()
_PLUGINS_LOADED = False
_RESERVED = ("passive", "skyhook_modal", "nac_modal", "mpc_wheelbase")


def _check_name(name: Any) -> str:
    if not isinstance(name, str) or not name.isidentifier() or name != name.lower():
        raise ValueError(f"controller name must be a lower-case identifier such as "
                         f"'pressure_skyhook' (got {shown(name)})")
    if name in _RESERVED:
        raise ValueError(f"controller name {name!r} is taken by a built-in system")
    return name


def _zeros(n: int, prm: Params) -> np.ndarray:
    return np.zeros(n)


def _ones(n: int, prm: Params) -> np.ndarray:
    return np.ones(n)


def register(controller: Controller | str, law: Any = None, *, measures: tuple[str, ...] = (),
             description: str = "", source: str = "", tuning: str = "",
             gains: type[GainSet] | None = None, states: tuple[str, ...] = (),
             signals: tuple[str, ...] = (), signal_law: Any = None, n_work: int = 0,
             initial_state: Callable[[Params], np.ndarray] | None = None,
             state_scale: Callable[[Params], np.ndarray] | None = None,
             pack: Callable[[Params], np.ndarray] | None = None, project: Any = None,
             fixed: Mapping[str, Any] | None = None, needs_tire_damping: bool = False,
             replace: bool = False, builtin: bool = False) -> Controller:
    """Register a controller under its name; return it.

    Parameters
    ----------
    controller : Controller or str
        A :class:`Controller`, or the name of the one the other arguments describe (a
        lower-case identifier, e.g. ``"pressure_skyhook"``).
    law : numba dispatcher
        The compiled law ``u = law(t, y, xc, p, dxc, wk)`` (module docstring): valve
        current in mA. Compile it with ``numba.njit`` or :func:`suspensionlab.numerics.jit.jit`.
    measures : tuple of str
        The signals the law reads, from ``xs, vs, xu, vu, PL, Av, xr, vr``; the others reach
        it as NaN, so a law that computes with an undeclared signal fails loudly.
    description : str
        One line for tables and ``--help``.
    source : str
        The reference of the law's equations.
    tuning : str
        How the gains were chosen.
    gains : GainSet subclass, optional
        The controller's own gains (:mod:`suspensionlab.model.gains`), overridable with
        ``params={"name": value}`` like any parameter. Their names may not be fields of
        :class:`~suspensionlab.model.params.Params`.
    states : tuple of str
        Names of the controller's own states ``xc``.
    signals : tuple of str
        Names of the extra signals ``signal_law`` writes into each run's results.
    signal_law : numba dispatcher, optional
        ``signal_law(t, y, xc, dxc, p, wk, out)`` writes ``len(signals)`` values into
        ``out``; required when ``signals`` is not empty.
    n_work : int
        Floats of scratch the law needs in ``wk``.
    initial_state, state_scale : callable(Params) -> ndarray, optional
        The states at rest (default zeros) and their typical magnitude (for tolerances and
        divergence limits; default 1 per state).
    pack : callable(Params) -> ndarray, optional
        The parameter vector before the gains (default
        :func:`suspensionlab.model.layout.pack`).
    project : numba dispatcher, optional
        ``project(xc, p)``: keeps the states in their set after a discrete-time update.
    fixed : mapping, optional
        Parameter values the controller imposes (an ablation).
    needs_tire_damping : bool
        The law divides by the tire damping Ct (the landing tire, eq. 13): Ct = 0 is refused.
    replace : bool
        Allow replacing a controller registered under the same name.
    builtin : bool
        For the package's own controllers: not sent to other processes (they register on
        import there too).

    Returns
    -------
    Controller
        The registered controller.

    Raises
    ------
    ValueError
        A bad name, a name already taken (without ``replace``), an unknown signal, or gains
        whose names clash with the plant's parameters.
    TypeError
        A law that is not a compiled function.
    """
    if isinstance(controller, Controller):
        if law is not None:
            raise TypeError("register(Controller) takes no law: it is in the Controller")
        ctrl = controller
    else:
        name = _check_name(controller)
        if law is None or not hasattr(law, "py_func"):
            raise TypeError(f"{name}: law must be a compiled function (numba.njit), got "
                            f"{shown(law)}")
        for what, fn in (("signal_law", signal_law), ("project", project)):
            if fn is not None and not hasattr(fn, "py_func"):
                raise TypeError(f"{name}: {what} must be a compiled function (numba.njit), "
                                f"got {shown(fn)}")
        if signals and signal_law is None:
            raise ValueError(f"{name}: signals {signals} need a signal_law that writes them")
        n_states = len(states)
        # partials of module functions, not lambdas: a controller must pickle to a worker
        x0 = initial_state or partial(_zeros, n_states)
        scale = state_scale or partial(_ones, n_states)
        ctrl = Controller(
            name, description or name, Law(name, tuple(measures), law,
                                           signal_law or no_signals, int(n_work),
                                           project or no_projection),
            tuple(states), tuple(signals), pack or plant_pack, x0, scale, source, tuning,
            dict(fixed or {}), gains, bool(needs_tire_damping))
    name = _check_name(ctrl.name)
    bad = [m for m in ctrl.measures if m not in MEASURABLE]
    if bad:
        raise ValueError(f"{name}: cannot measure {bad}; choose from {MEASURABLE}")
    own = ctrl.state_names + ctrl.signal_names
    taken = sorted({n for n in own if n in MEASURABLE or n in BASE_OUTPUTS}
                   | {n for n in own if own.count(n) > 1})
    if taken:  # a result's columns are looked up by name: a clash would read the wrong one
        raise ValueError(f"{name}: state or signal names {taken} are taken (by the plant's "
                         f"states and outputs {MEASURABLE + BASE_OUTPUTS}, or twice); rename "
                         "them")
    if name in _REGISTRY and not replace and _REGISTRY[name] is not ctrl:
        raise ValueError(f"a controller {name!r} is registered already; pass replace=True "
                         "to replace it")
    if name in _BUILTIN and not builtin and _REGISTRY[name] is not ctrl:
        warnings.warn(f"suspensionlab: the built-in controller {name!r} is replaced by "
                      f"{ctrl.description!r} (register(..., replace=True))", RuntimeWarning,
                      stacklevel=2)
    if ctrl.gains is not None:
        clash = sorted(g for g in ctrl.gains.model_fields
                       if g in Params.model_fields or hasattr(Params, g))
        if clash:  # a field, or a derived quantity such as W or b3: its name would win
            raise ValueError(f"{name}: gain names {clash} are parameters of the plant; "
                             "rename them (e.g. prefix the controller's name)")
    if not builtin:
        check_law(ctrl)
    if ctrl.gains is not None:
        try:
            declare(name, ctrl.gains)
        except GainError as exc:
            raise ValueError(f"{name}: {exc}") from None
    else:
        withdraw(name)
    _REGISTRY[name] = ctrl
    if builtin:
        _BUILTIN.add(name)
    else:
        _BUILTIN.discard(name)
    return ctrl


# the law's arguments, in order: the measurements are the 2nd of the law and of signals
_ARITY = {"law": 6, "signals": 7, "project": 2}


def _compiled_or_refuse(name: str, what: str, fn: Any) -> None:
    if not isinstance(fn, CPUDispatcher):
        raise TypeError(f"{name}: {what} must be a compiled function (numba.njit), got "
                        f"{shown(fn)}")
    n = fn.py_func.__code__.co_argcount
    if n != _ARITY[what]:
        raise TypeError(f"{name}: {what} takes {n} arguments; the calling convention is "
                        f"{_ARITY[what]} (docs/controllers.md)")


def undeclared_reads(fn: Any, measures: tuple[str, ...]) -> list[str]:
    """The measurements a compiled law reads by a constant index (``y[3]``, ``y[VU]`` with
    ``VU`` an int of its module) without declaring them in ``measures``.

    A static look at the law's bytecode, every branch included: an undeclared signal reaches
    the law as NaN, and a law that only compares it (NaN compares false) would take one
    branch for ever. An index computed at run time is not seen.

    Parameters
    ----------
    fn : numba dispatcher
        The law, or the signal law (the measurements are their 2nd argument).
    measures : tuple of str
        The signals declared.

    Returns
    -------
    list of str
        The undeclared signals it reads, in the order of :data:`MEASURABLE`.
    """
    py = getattr(fn, "py_func", fn)
    code = py.__code__
    if code.co_argcount < 2:
        return []
    y = code.co_varnames[1]
    ins = [i for i in dis.get_instructions(code) if i.opname not in ("CACHE", "EXTENDED_ARG")]
    read = set()
    for a, b, c in zip(ins, ins[1:], ins[2:]):
        if a.opname != "LOAD_FAST" or a.argval != y or c.opname != "BINARY_SUBSCR":
            continue
        k = (b.argval if b.opname == "LOAD_CONST" else
             py.__globals__.get(b.argval) if b.opname == "LOAD_GLOBAL" else None)
        if isinstance(k, (int, np.integer)) and not isinstance(k, bool) and \
                -len(MEASURABLE) <= int(k) < len(MEASURABLE):
            read.add(MEASURABLE[int(k)])
    return [m for m in MEASURABLE if m in read and m not in measures]


def check_law(ctrl: Controller) -> None:
    """Refuse, with its reason, a user's controller the loop would run wrongly: a law, signal
    law or projection that is not compiled or has the wrong number of arguments; a law named
    like a built-in's law (compiled loops are named after the law) that is not that law; a
    law that reads a signal it does not declare (it would read NaN).

    Parameters
    ----------
    ctrl : Controller
        The controller being registered.

    Raises
    ------
    TypeError
        A function that is not compiled, or with the wrong arguments.
    ValueError
        A built-in's law name, or an undeclared signal read.
    """
    name = ctrl.name
    lw = ctrl.law
    for what, fn in (("law", lw.law), ("signals", lw.signals), ("project", lw.project)):
        _compiled_or_refuse(name, what, fn)
    builtin_laws = {_REGISTRY[b].law.name: _REGISTRY[b].law for b in _BUILTIN
                    if b in _REGISTRY}
    # (replacing the built-in controller of that very name, replace=True, is allowed: warned)
    if lw.name in builtin_laws and lw.name != name and lw.law is not builtin_laws[lw.name].law:
        raise ValueError(f"{name}: its law is named {lw.name!r}, the name of a built-in "
                         "controller's law (compiled loops are named after it); name the Law "
                         f"after the controller, e.g. Law({name!r}, ...)")
    for what, fn in (("law", lw.law), ("signal law", lw.signals)):
        bad = undeclared_reads(fn, lw.measures)
        if bad:
            raise ValueError(f"{name}: the {what} reads {', '.join(bad)} (y[...]) but measures "
                             f"declares only ({', '.join(lw.measures)}); an undeclared signal "
                             "reaches the law as NaN: add it to measures")


def unregister(name: str) -> None:
    """Remove a controller registered outside the package (built-ins stay).

    Parameters
    ----------
    name : str
        The controller's name, as registered.

    Raises
    ------
    ValueError
        ``name`` is a built-in controller, or no controller is registered under it.
    """
    if name in _BUILTIN:
        raise ValueError(f"{name!r} is a built-in controller and cannot be removed")
    if name not in _REGISTRY:
        raise ValueError(f"no controller {name!r} is registered")
    del _REGISTRY[name]
    withdraw(name)


def load_plugins() -> None:
    """Register the controllers of the installed plugins (the entry-point group
    :data:`ENTRY_POINT_GROUP`), once per process; ``import suspensionlab`` calls it, as
    gymnasium loads its plugins on import. A plugin that fails to load, or whose controller's
    name is taken, is named in a :class:`RuntimeWarning` and skipped."""
    global _PLUGINS_LOADED
    if _PLUGINS_LOADED:
        return
    _PLUGINS_LOADED = True
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            obj = ep.load()
            if callable(obj) and not isinstance(obj, Controller):
                obj = obj()
            if isinstance(obj, Controller):
                register(obj)  # a name already taken is refused, never silently replaced
        except Exception as exc:  # a broken plugin is named, not fatal to the others
            warnings.warn(f"suspensionlab: controller plugin {ep.name!r} ({ep.value}) "
                          f"failed to load: {type(exc).__name__}: {exc}", RuntimeWarning,
                          stacklevel=2)


def load_module(target: str) -> ModuleType:
    """Import ``target`` for the controllers it registers: a module name (``my_controllers``,
    found on ``sys.path`` and in the current folder) or the path of a ``.py`` file, whose
    folder is then put on ``sys.path`` so that worker processes import it by name too.

    Parameters
    ----------
    target : str
        A module name (e.g. ``"my_controllers"``) or the path of a ``.py`` file.

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    ValueError
        The module cannot be found or fails on import; the message names it and the cause.
    """
    if not isinstance(target, str) or not target.strip():
        raise ValueError(f"a controller module is a module name or a .py file (got "
                         f"{shown(target)})")
    path = Path(target).expanduser()
    if target.endswith(".py") or os.sep in target:
        if not path.is_file():
            raise ValueError(f"controller module {target!r}: no such .py file")
        folder, name = str(path.resolve().parent), path.stem
    else:
        folder, name = os.getcwd(), target
    if folder not in sys.path:
        sys.path.insert(0, folder)
    try:
        return importlib.import_module(name)
    except Exception as exc:  # anything the user's module raises is named in one line
        raise ValueError(f"controller module {target!r} cannot be imported: "
                         f"{type(exc).__name__}: {exc}") from None


def names() -> tuple[str, ...]:
    """The registered controllers' names, built-ins first, in registration order."""
    load_plugins()
    return tuple(_REGISTRY)


def get(name: str) -> Controller:
    """The registered controller ``name`` (case-insensitive); a clear error for an unknown
    one.

    Parameters
    ----------
    name : str
        The controller's name (``"nac"``, ``"skyhook"``, ...); plugins are loaded on the
        first look-up of a name not registered yet.

    Returns
    -------
    Controller
        The registered controller.

    Raises
    ------
    TypeError
        ``name`` is not a string.
    ValueError
        No controller is registered under ``name`` (the message suggests close names).

    Examples
    --------
    >>> from suspensionlab.controllers import get
    >>> get("Skyhook").measures
    ('vs', 'vu', 'PL', 'Av')
    """
    if not isinstance(name, str):
        raise TypeError(f"controller name must be a string (got {type(name).__name__})")
    key = name.lower()
    load_plugins()  # on the first look-up of any name: the same registry whatever is asked
    try:
        return _REGISTRY[key]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}{did_you_mean(name, _REGISTRY)}; "
                         f"choose one of {', '.join(sorted(_REGISTRY))}") from None


def require_available(names: Iterable[str]) -> None:
    """Refuse up front, with the controller's one-line message, a run of a controller whose
    optional dependency is missing (the H-infinity design without slycot): every runner
    calls it before any work, so a league or a study never runs to a row of NaN.

    Parameters
    ----------
    names : iterable of str
        The systems to run (``"passive"`` and unknown names are skipped: they are refused
        elsewhere).

    Raises
    ------
    ImportError
        The controller's own message (a ValueError too for ``hinf``), e.g. ``the hinf
        controller needs slycot (GPL, an optional extra): pip install "suspensionlab[hinf]"``.
    """
    load_plugins()
    for n in names:
        c = _REGISTRY.get(n.lower()) if isinstance(n, str) else None
        if c is not None and c.requires is not None:
            c.requires()


def is_builtin(name: str) -> bool:
    """Whether ``name`` is one of the package's own controllers.

    Parameters
    ----------
    name : str
        A controller's name (exact, lower case).

    Returns
    -------
    bool
        True for a built-in controller (registered with ``builtin=True``).
    """
    return name in _BUILTIN


class _Registered(Mapping[str, Controller]):
    """The registry as a read-only mapping, read at each access (register() to add)."""

    def __getitem__(self, name: str) -> Controller:
        if not isinstance(name, str) or name.lower() not in names():
            raise KeyError(name)
        return _REGISTRY[name.lower()]

    def __iter__(self) -> Iterator[str]:
        return iter(names())

    def __len__(self) -> int:
        return len(names())

    def __repr__(self) -> str:
        return f"CONTROLLERS({', '.join(names())})"


#: Every registered controller by name, read when used (a live, read-only view).
CONTROLLERS: Mapping[str, Controller] = _Registered()


def snapshot(names: Iterable[str] | None = None) -> bytes:
    """The controllers registered outside the package, pickled for work sent to other
    processes (a pool started with spawn or forkserver, a Dask cluster).

    cloudpickle carries a law and a GainSet defined in ``__main__`` or a notebook by value;
    those of an importable module travel by reference (the worker imports the module).

    Parameters
    ----------
    names : iterable of str, optional
        The systems the work runs: only their controllers travel (default: every controller
        registered outside the package).

    Returns
    -------
    bytes
        For :func:`restore` / :func:`run_registered` in the worker.

    Raises
    ------
    ValueError
        A controller that cannot be pickled, named with the cause.
    """
    load_plugins()
    wanted = None if names is None else {n.lower() for n in names}
    out = []
    for n, c in _REGISTRY.items():
        if n in _BUILTIN or (wanted is not None and n not in wanted):
            continue
        try:
            out.append(cloudpickle.dumps(c))
        except Exception as exc:
            raise ValueError(f"controller {n!r} cannot be sent to a worker process "
                             f"({type(exc).__name__}: {exc}); define its law, gains and "
                             "functions at the top level of a module, or use workers=1") from None
    return cloudpickle.dumps(out)


_RESTORED: dict[bytes, bool] = {}


def restore(blob: bytes) -> None:
    """Register in this process the controllers of a :func:`snapshot` (once per snapshot: a
    worker that runs many jobs of one study registers them once).

    Parameters
    ----------
    blob : bytes
        What :func:`snapshot` returned in the parent process.
    """
    key = hashlib.sha256(blob).digest()
    if key in _RESTORED:
        return
    for one in cloudpickle.loads(blob):
        c = cloudpickle.loads(one)
        if _REGISTRY.get(c.name) is not c:
            register(c, replace=True)
    _RESTORED[key] = True


def run_registered(blob: bytes, fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` after :func:`restore` of ``blob``: what a worker process runs.

    Parameters
    ----------
    blob : bytes
        The parent's :func:`snapshot`.
    fn : callable
        The work to run (picklable: a module-level function or a partial of one).
    *args
        Its arguments.

    Returns
    -------
    object
        What ``fn(*args)`` returns.
    """
    restore(blob)
    return fn(*args)

