"""A controller's own gains: typed, validated, with names, units and ranges.

A controller declares its gains as a :class:`GainSet` subclass, one field per gain built with
:func:`gain`::

    class PressureSkyhookGains(GainSet):
        k_p: float = gain(2e-4, "mA/Pa", 0.0, 1.0, "pressure-error gain")
        c: float = gain(2500.0, "N s/m", 0.0, 1e5, "skyhook damping")

The gains reach the compiled law in the controller's own block of the parameter vector,
``p[GAINS:GAINS + n]`` (:data:`~suspensionlab.model.layout.GAINS`), in the order they are
declared: ``PressureSkyhookGains.index("k_p")`` is the index to read, a plain integer that
Numba folds into the compiled law as a constant. No other controller writes there.

Gains are overridden like any parameter, ``params={"k_p": 3e-4}`` (or
``"pressure_skyhook.k_p"`` where two registered controllers have a gain of that name):
:func:`~suspensionlab.model.params.make_params` finds the name in the catalogue of declared
gain sets kept here (:func:`declare`, called by :func:`suspensionlab.controllers.register`),
validates the value against the gain's range and
stores it in :attr:`Params.gains <suspensionlab.model.params.Params.gains>` under its
qualified name ``owner.gain``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..infra.checks import did_you_mean, shown

#: Where a controller's own gains start in the parameter vector: right after the built-in
#: entries of :mod:`suspensionlab.model.layout` (which checks that the two agree).
GAINS = 232
#: The most gains one controller may declare (the size of its block).
MAX_GAINS = 32

__all__ = ["GAINS", "MAX_GAINS", "GainSet", "gain", "declare", "withdraw", "declared",
           "qualify", "check_gain", "GainError", "gain_values", "default", "running",
           "owner_of"]


class GainError(ValueError):
    """A gain name or value that cannot be used (a :class:`ValueError`; the parameter layer
    turns it into its ``ParameterError``)."""


def gain(default: float, unit: str, low: float, high: float, description: str = "") -> Any:
    """One field of a :class:`GainSet`.

    Parameters
    ----------
    default : float
        The value used when none is given, in ``unit``.
    unit : str
        The gain's unit (SI; valve current in mA), e.g. ``"mA/Pa"``.
    low, high : float
        The allowed range, both ends included.
    description : str
        What the gain does, and where its equation comes from.

    Returns
    -------
    pydantic.fields.FieldInfo
        The field, for a class body of a :class:`GainSet` subclass.
    """
    if not (math.isfinite(low) and math.isfinite(high)):
        raise GainError(f"gain range [{low}, {high}] must be finite")
    if low > high:
        raise GainError(f"gain range [{low}, {high}]: low must not exceed high")
    if not low <= default <= high:
        raise GainError(f"gain default {default!r} must lie in its range [{low}, {high}]")
    return Field(default, ge=low, le=high, description=description,
                 json_schema_extra={"unit": unit})


class GainSet(BaseModel):
    """The gains a controller owns (subclass it, one :func:`gain` field per gain).

    Instances are immutable and validated: a bool or a string is never taken as a number, a
    value outside its range is refused with the gain's name and range.
    """

    # strict: a bool or a string is never a number (an int is a float)
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, strict=True)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The gains' names, in the order of the parameter vector."""
        return tuple(cls.model_fields)

    @classmethod
    def index(cls, name: str) -> int:
        """The index of gain ``name`` in the parameter vector ``p`` the law receives.

        Parameters
        ----------
        name : str
            A gain of this set (its field name).

        Returns
        -------
        int
            ``GAINS`` + the gain's position in :meth:`names`.

        Raises
        ------
        GainError
            The set has no gain ``name``.

        Examples
        --------
        >>> from suspensionlab.model.gains import GAINS, GainSet, gain
        >>> class PressureSkyhookGains(GainSet):
        ...     k_p: float = gain(2e-4, "mA/Pa", 0.0, 1.0, "pressure-error gain")
        ...     c: float = gain(2500.0, "N s/m", 0.0, 1e5, "skyhook damping")
        >>> PressureSkyhookGains.index("c") - GAINS
        1
        >>> PressureSkyhookGains.unit("k_p"), PressureSkyhookGains.bounds("k_p")
        ('mA/Pa', (0.0, 1.0))
        """
        try:
            return GAINS + cls.names().index(name)
        except ValueError:
            raise GainError(f"{cls.__name__} has no gain {name!r}"
                            f"{did_you_mean(name, cls.names())}; its gains: "
                            f"{', '.join(cls.names())}") from None

    @classmethod
    def unit(cls, name: str) -> str:
        """The unit of gain ``name``.

        Parameters
        ----------
        name : str
            A gain of this set (its field name).

        Returns
        -------
        str
            The unit given to :func:`gain` (SI; valve current in mA), e.g. ``"mA/Pa"``.
        """
        cls.index(name)  # GainError naming the set's gains for an unknown one
        return (cls.model_fields[name].json_schema_extra or {}).get("unit", "")

    @classmethod
    def bounds(cls, name: str) -> tuple[float, float]:
        """The allowed range [low, high] of gain ``name``.

        Parameters
        ----------
        name : str
            A gain of this set (its field name).

        Returns
        -------
        low, high : float
            The range, both ends included, in the gain's unit (-inf, inf where a field
            declares no bound).
        """
        cls.index(name)
        lo, hi = -math.inf, math.inf
        for m in cls.model_fields[name].metadata:
            lo = getattr(m, "ge", None) if getattr(m, "ge", None) is not None else lo
            hi = getattr(m, "le", None) if getattr(m, "le", None) is not None else hi
        return float(lo), float(hi)

    @classmethod
    def table(cls) -> list[dict[str, Any]]:
        """One row per gain: name, default, unit, range and description."""
        return [{"name": n, "default": f.default, "unit": cls.unit(n),
                 "range": "[{:g}, {:g}]".format(*cls.bounds(n)),
                 "description": f.description or ""} for n, f in cls.model_fields.items()]

    def vector(self) -> np.ndarray:
        """The gains as float64, in the order of :meth:`names`."""
        return np.array([float(getattr(self, n)) for n in self.names()])


def _check_set(cls: Any) -> None:
    if not (isinstance(cls, type) and issubclass(cls, GainSet)):
        raise GainError(f"gains must be a GainSet subclass (got {shown(cls)})")
    if len(cls.names()) > MAX_GAINS:
        raise GainError(f"{cls.__name__} has {len(cls.names())} gains; a controller's block "
                        f"of the parameter vector holds at most {MAX_GAINS}")
    for n, f in cls.model_fields.items():
        if f.annotation is not float:
            raise GainError(f"{cls.__name__}.{n}: a gain is a float (got {f.annotation!r})")
        lo, hi = cls.bounds(n)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise GainError(f"{cls.__name__}.{n}: declare it with gain(default, unit, low, "
                            "high) so that it has a finite range")


# owner (controller name) -> its gain set; written by suspensionlab.controllers.register
_CATALOGUE: dict[str, type[GainSet]] = {}


def declare(owner: str, gains: type[GainSet]) -> None:
    """Enter the gain set of controller ``owner`` in the catalogue (replacing its old one)."""
    _check_set(gains)
    _CATALOGUE[owner] = gains


def withdraw(owner: str) -> None:
    """Remove the gain set of controller ``owner`` from the catalogue (if any)."""
    _CATALOGUE.pop(owner, None)


def declared() -> dict[str, type[GainSet]]:
    """A copy of the catalogue: controller name -> gain set."""
    return dict(_CATALOGUE)


_RUNNING: ContextVar[str | None] = ContextVar("suspensionlab_running_controller",
                                              default=None)


@contextmanager
def running(owner: str | None) -> Iterator[None]:
    """Within the block, a bare gain name is first looked up in the gain set of controller
    ``owner`` (the controller a run is resolving its parameters for).

    Parameters
    ----------
    owner : str or None
        The controller being run (None: no preference).
    """
    token = _RUNNING.set(owner)
    try:
        yield
    finally:
        _RUNNING.reset(token)


def qualify(name: str) -> str | None:
    """The qualified name ``owner.gain`` of a gain given as ``owner.gain``, or as a bare name
    that the controller being run has (:func:`running`) or that exactly one declared set has;
    None if no declared set has it.

    Parameters
    ----------
    name : str
        A gain's name, bare (``k_pl``) or qualified (``pressure_skyhook.k_pl``).

    Raises
    ------
    GainError
        A bare name that several controllers' gain sets have (ambiguous).
    """
    if "." in name:
        owner, _, g = name.partition(".")
        cls = _CATALOGUE.get(owner)
        return name if cls is not None and g in cls.model_fields else None
    run = _RUNNING.get()
    if run is not None and run in _CATALOGUE and name in _CATALOGUE[run].model_fields:
        return f"{run}.{name}"
    owners = [o for o, cls in _CATALOGUE.items() if name in cls.model_fields]
    if len(owners) > 1:
        raise GainError(f"gain {name!r} belongs to {', '.join(sorted(owners))}; write "
                        f"{sorted(owners)[0]}.{name} (controller.gain)")
    return f"{owners[0]}.{name}" if owners else None


def check_gain(qualified: str, value: Any) -> float:
    """``value`` as the float of gain ``owner.gain``, validated against its range.

    Raises
    ------
    GainError
        An unknown gain, a value that is not a real number (bool and str included), or one
        outside the gain's range; the message names the gain and the range.
    """
    owner, _, g = qualified.partition(".")
    cls = _CATALOGUE.get(owner)
    if cls is None or g not in cls.model_fields:
        raise GainError(f"unknown gain {qualified!r}: no registered controller declares it "
                        "(register the controller before using its gains)")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise GainError(f"{qualified}: must be a number (got {shown(value)})")
    f = float(value)
    lo, hi = cls.bounds(g)
    if not (math.isfinite(f) and lo <= f <= hi):
        raise GainError(f"{qualified}: {f!r} is outside its allowed range [{lo:g}, {hi:g}] "
                        f"{cls.unit(g)}".rstrip())
    return f


def owner_of(qualified: str) -> str:
    """The controller that owns gain ``owner.gain`` (the part before the dot).

    Parameters
    ----------
    qualified : str
        A qualified gain name, as :attr:`Params.gains <suspensionlab.model.params.Params.gains>`
        holds it.
    """
    return qualified.partition(".")[0]


def default(qualified: str) -> float:
    """The default of gain ``owner.gain`` (GainError for an unknown one)."""
    owner, _, g = qualified.partition(".")
    cls = _CATALOGUE.get(owner)
    if cls is None or g not in cls.model_fields:
        raise GainError(f"unknown gain {qualified!r}")
    return float(cls.model_fields[g].default)


def gain_values(gains: type[GainSet], owner: str, overrides: Any) -> GainSet:
    """The gain set ``gains`` of controller ``owner`` with the values of ``overrides`` (pairs
    ``(owner.gain, value)``, as :attr:`Params.gains <suspensionlab.model.params.Params.gains>`
    holds them) that belong to ``owner``."""
    prefix = owner + "."
    mine = {k[len(prefix):]: v for k, v in overrides if k.startswith(prefix)}
    try:
        return gains(**mine)
    except ValidationError as exc:  # unreachable for values that passed check_gain
        raise GainError(f"{owner}: {exc.errors(include_url=False)[0]['msg']}") from None

