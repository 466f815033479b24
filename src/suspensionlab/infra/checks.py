"""Argument checks and the one-line messages they raise.

Every public entry point of suspensionlab refuses bad input with a message that names the
argument and its allowed range. These helpers are that rule's one source: a bool or a string
is never taken as a number, NaN and infinities are named, long values are cut.
"""

from __future__ import annotations

import difflib
import math
import numbers
import os
import reprlib
from typing import Any

import numpy as np

MAX_MESSAGE = 990
"""A refusal (e.g. :class:`~suspensionlab.model.params.ParameterError`) is one line of at most
this many characters."""


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother, _REPR.maxlong = 2, 40, 40, 40
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 4


def cut(text: str, limit: int) -> str:
    """``text`` shortened to at most ``limit`` characters, marked with ``...``."""
    return text if len(text) <= limit else text[:max(limit - 3, 0)] + "..."


def one_line(text: str, limit: int = MAX_MESSAGE) -> str:
    """``text`` on one line (line breaks become spaces), cut to ``limit`` characters."""
    if "\n" in text or "\r" in text:
        text = " ".join(text.splitlines())
    return cut(text, limit)


def show(value: Any, limit: int = 60) -> str:
    """A short, one-line, bounded repr of a user's value (never the whole of a huge one)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f"an integer of {value.bit_length()} bits"
    try:
        text = _REPR.repr(value)
    except Exception:  # a repr that fails must not hide the real error
        text = f"<{type(value).__name__}>"
    return one_line(text, limit)


def did_you_mean(name: object, choices) -> str:
    """`` (did you mean 'x'?)`` for the choice closest to an unknown name (case first, then
    spelling), or "" when none is close or the name is not a short string."""
    choices = list(choices)
    if not isinstance(name, str) or len(name) >= 100:
        return ""
    lower = {c.lower(): c for c in choices}
    close = ([lower[name.lower()]] if name.lower() in lower
             else difflib.get_close_matches(name, choices, n=1))
    return f" (did you mean {close[0]!r}?)" if close else ""


def show_path(path: str | os.PathLike[str]) -> str:
    """A file name for a message: printable and at most 200 characters (keeps the end)."""
    text = os.fspath(path)
    text = text if text.isprintable() else repr(text)
    return text if len(text) <= 200 else "..." + text[-197:]


def shown(v: Any, n: int = 60) -> str:
    """A value as the messages show it: type and repr, cut to n characters."""
    r = repr(v)
    if len(r) > n:
        r = r[:n - 3] + "..."
    return f"{type(v).__name__} {r}"


def check_real(name: str, v: Any, unit: str = "") -> float:
    """``v`` as a float if it is a real number (numpy scalars included, bool excluded) that is
    finite and > 0; otherwise TypeError / ValueError naming ``name``."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise TypeError(f"{name} must be a number (got {shown(v)})")
    f = float(v)
    if not (math.isfinite(f) and f > 0):
        raise ValueError(f"{name} must be a finite number > 0{' ' + unit if unit else ''} "
                         f"(got {v!r})")
    return f


def check_int(name: str, v: Any, lo: int, hi: int) -> int:
    """``v`` as an int if it is an integer (numpy integers included, bool excluded) in
    [lo, hi]; otherwise TypeError / ValueError naming ``name``."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral):
        raise TypeError(f"{name} must be an integer (got {shown(v)})")
    i = int(v)
    if not lo <= i <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi:.3g}] (got {i})")
    return i


def check_choice(name: str, v: Any, choices: tuple[str, ...]) -> str:
    if not isinstance(v, str):
        raise TypeError(f"{name} must be one of {', '.join(map(repr, choices))} "
                        f"(got {shown(v)})")
    if v not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))} (got {v!r})")
    return v


def check_range(name: str, value: object, *, gt: float | None = None, ge: float | None = None,
          le: float | None = None) -> float:
    """A finite real number (never a bool or a string), within the stated bounds."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number (got {value!r})")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite (got {value!r})")
    if gt is not None and not v > gt:
        raise ValueError(f"{name} must be > {gt:g} (got {v:g})")
    if ge is not None and not v >= ge:
        raise ValueError(f"{name} must be >= {ge:g} (got {v:g})")
    if le is not None and not v <= le:
        raise ValueError(f"{name} must be <= {le:g} (got {v:g})")
    return v


def check_count(name: str, value: object, *, ge: int = 0) -> int:
    """A non-negative integer (never a bool, a float or a string)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer (got {value!r})")
    v = int(value)
    if v < ge:
        raise ValueError(f"{name} must be >= {ge} (got {v})")
    return v


class SpecError(ValueError):
    """A study spec (``sweep``, ``tune``) that cannot start: the spec, its roads, its size, the
    scheduler or the output folder. Raised before any work starts; the message is one line
    naming the culprit."""


MAX_RUNS = 1_000_000
"""Runs one command may be asked to do (a sweep, a league): about 14 core-hours of 3-s runs."""
MAX_SIMULATED_S = 1e7
"""Simulated seconds one command may be asked for (runs x their length): about 4 core-days
of the quarter car's fastest loops, the most a user would wait for (``sweep``, ``compare``)."""


def check_work_size(size: str, runs: int, simulated_s: float, per: str, each: str = "",
                    max_runs: int = MAX_RUNS, max_simulated_s: float = MAX_SIMULATED_S) -> None:
    """Refuse up front work too large to finish, with its size: the one rule of ``sweep``
    and ``compare``.

    Parameters
    ----------
    size : str
        How the runs were counted, ending in "= N runs" (the start of the message).
    runs : int
        The number of runs.
    simulated_s : float
        Their simulated seconds in all, s.
    per : str
        The command ("sweep", "league") the limits are per.
    each : str
        Inserted before the simulated seconds (e.g. " of sweep.t_end = 3 s").
    max_runs : int
        The most runs.
    max_simulated_s : float
        The most simulated seconds, s.

    Raises
    ------
    SpecError
        The work exceeds a limit (the message gives its size and the limit).
    """
    if runs > max_runs:
        raise SpecError(f"{size}: at most {max_runs} runs per {per}")
    if simulated_s > max_simulated_s:
        raise SpecError(f"{size}{each} = {simulated_s:.3g} simulated seconds: at most "
                        f"{max_simulated_s:g} per {per}")
