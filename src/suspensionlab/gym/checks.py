"""The checks both environments make, with Gymnasium's conventions as the bar.

- an action must be real numbers of the action space's shape: a string, a bool, a complex
  number or an array of another shape is refused (``gymnasium.spaces.Box.contains`` would not
  hold it either), never converted; values beyond the bounds are clipped (the valve's rating);
- ``step`` before ``reset``, or after the episode ended (terminated or truncated), raises
  ``gymnasium.error.ResetNeeded``, as gymnasium's ``OrderEnforcing`` does for the first;
- ``reset(seed=...)`` takes None or an integer >= 0 (``True`` is not a seed); ``options``
  takes None or an empty dict (the environments have no reset options);
- ``t_end`` at ``make()`` is a number of seconds in (0, 600], never a bool or a string.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded

from ..infra.checks import shown

#: the longest episode, s
MAX_T_END = 600.0


def check_action(action: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    """The action as a float64 vector, or a one-line error.

    Parameters
    ----------
    action : array_like
        What the agent passed to ``step``.
    shape : tuple of int
        The action space's shape.
    what : str
        What the action is, for the message ("one valve current in mA").

    Returns
    -------
    ndarray
        The action, float64, flattened.

    Raises
    ------
    TypeError
        A string, bool, complex or object action.
    ValueError
        Another shape, or a non-finite value.
    """
    if isinstance(action, (str, bytes, bool, np.bool_, complex)):
        raise TypeError(f"action must be {what} (got {shown(action)})")
    a = np.asarray(action)
    if a.dtype.kind not in "iuf":  # b (bool), c (complex), U/S (str), O (object)
        raise TypeError(f"action must be {what}: real numbers of shape {shape} (got an array "
                        f"of dtype {a.dtype})")
    if a.shape != tuple(shape):
        raise ValueError(f"action must be {what}: shape {shape} (got shape {a.shape}: "
                         f"{shown(action)})")
    a = a.astype(np.float64).reshape(-1)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be {what} (got {action!r})")
    return a


def check_can_step(env: Any) -> None:
    """Refuse a step before ``reset`` or after the episode ended.

    Parameters
    ----------
    env : QuarterCarEnv or FullCarEnv
        The environment (its ``_done`` is None before the first reset).

    Raises
    ------
    gymnasium.error.ResetNeeded
        No episode is running.
    """
    done = getattr(env, "_done", None)
    if done is None:
        raise ResetNeeded("call reset() before step(): no episode is running")
    if done:
        raise ResetNeeded("the episode is over (terminated or truncated): call reset() "
                          "before step()")


def check_reset(seed: Any, options: Any) -> None:
    """The arguments of ``reset``, checked.

    Parameters
    ----------
    seed : int or None
        The seed: None or an integer >= 0.
    options : dict or None
        None or an empty dict: the environments have no reset options.

    Raises
    ------
    TypeError
        A seed that is not an integer (a bool included), or options that are not a dict.
    ValueError
        A negative seed, or any option.
    """
    if seed is not None:
        if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, numbers.Integral):
            raise TypeError(f"seed must be None or an integer >= 0 (got {shown(seed)})")
        if int(seed) < 0:
            raise ValueError(f"seed must be None or an integer >= 0 (got {seed})")
    if options is not None:
        if not isinstance(options, dict):
            raise TypeError(f"options must be None or a dict (got {shown(options)})")
        if options:
            raise ValueError(f"unknown reset option(s) {', '.join(map(repr, options))}: the "
                             "environment has none")


def check_t_end(t_end: Any) -> float:
    """The episode length, s, checked.

    Parameters
    ----------
    t_end : float
        A number of seconds in (0, :data:`MAX_T_END`].

    Returns
    -------
    float
        It, as a float.

    Raises
    ------
    ValueError
        A bool, a string or anything not a real number (never converted), or outside
        (0, 600] s, or not finite.
    """
    if isinstance(t_end, (bool, np.bool_)) or not isinstance(t_end, numbers.Real):
        raise ValueError(f"t_end must be a number of seconds in (0, {MAX_T_END:g}] (got "
                        f"{shown(t_end)})")
    end = float(t_end)
    if not (math.isfinite(end) and 0 < end <= MAX_T_END):
        raise ValueError(f"t_end must be a number of seconds in (0, {MAX_T_END:g}] (got "
                         f"{t_end!r})")
    return end


__all__ = ["check_action", "check_can_step", "check_reset", "check_t_end", "MAX_T_END"]


def check_no_preview(hardware: Any) -> None:
    """Refuse a road preview sensor: the environments have none (the preview runs in
    :func:`suspensionlab.sim.sampled.simulate_sampled`), and an option that would be ignored
    is refused, as :class:`~suspensionlab.hardware.Hardware` does.

    Parameters
    ----------
    hardware : Hardware
        The environment's ECU.

    Raises
    ------
    ValueError
        ``preview_m`` > 0.
    """
    if getattr(hardware, "preview_m", 0.0) > 0:
        raise ValueError(f"hardware.preview_m = {hardware.preview_m:g} m: the gym environments "
                         "have no road preview sensor (it runs in simulate_sampled); give "
                         "preview_m = 0")
