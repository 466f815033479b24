"""Discrete road events and the road spec strings of ``suspensionlab compare`` (docs/roads.md).

Every event is built from ``sines`` rows of :class:`~suspensionlab.road.Road`, whose time is
relative to the row's start, so an event starts at exactly zero displacement whatever its t0
(a ``windows`` row a (1 - cos(w t)) uses absolute t and starts at 0 only when w t0 is a multiple
of 2 pi). A row with w = 0 and phase pi/2 is the constant a.

- :func:`bump`: xr = H/2 (1 - cos(2 pi v (t - t0) / L)) on [t0, t0 + L/v); H is the peak height.
- :func:`pothole`: the same shape, negative; D is the peak depth.
- :func:`step`: a half-cosine ramp H/2 (1 - cos(pi v (t - t0) / Lr)) over Lr = ``ramp_length``,
  then H for ever: a sharp step would need an infinite vr, and a tyre rolling onto a step
  envelopes it over about sqrt(2 R H) (0.1 m for a 0.3 m tyre and a 2 cm step).

This module imports :mod:`suspensionlab.road` only inside functions, so ``road.py`` may import
it at any point.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from .iso import (
    N_MAX,
    N_MIN,
    check_count,
    check_range,
    class_name,
    iso8608,
    plan_profile,
    speed_value,
)
from .profile import Road, case, flat, sinusoid

#: The end time (s) of a row that lasts "for ever" (as ``road.sinusoid``).
FOREVER = 1e9
#: Default start time of an event (s), as the paper's Cases.
T0 = 0.5
#: Default ramp length of a step (m): the envelope of a 2 cm step by a 0.3 m tyre.
RAMP_LENGTH = 0.1
#: Time after an event road's input ends that a run goes on by default, s (settling is scored).
SETTLE_S = 2.0
#: Default length of an ``iso:`` road spec (m): the same piece of road at every speed.
ISO_LENGTH = 200.0


def _event_args(what: str, size: tuple[tuple[str, object], ...], speed: object,
                t0: object) -> tuple[list[float], float, float]:
    vals = [check_range(f"{what} {name} (m)", v, gt=0.0) for name, v in size]
    v = speed_value(f"{what} speed (m/s)", speed)
    t = check_range(f"{what} t0 (s)", t0, ge=0.0, le=1e6)
    return vals, v, t


def _raised_cosine(a: float, omega: float, t0: float, t1: float) -> list[list[float]]:
    """Rows giving a (1 - cos(omega (t - t0))) on [t0, t1): a constant a plus a sin(. - pi/2)."""
    return [[t0, t1, a, 0.0, math.pi / 2], [t0, t1, a, omega, -math.pi / 2]]


def _tag(t0: float) -> str:
    return "" if t0 == T0 else f"-t{t0:g}s"


def bump(height: float, length: float, speed: float, *, t0: float = T0) -> Road:
    """A (1 - cos) bump of peak height H (m) and length L (m) crossed at speed v (m/s).

    xr = H/2 (1 - cos(2 pi v (t - t0) / L)) on [t0, t0 + L/v), 0 elsewhere; xr and vr are 0
    at both edges (vr peaks at pi H v / L a quarter of the way in). The paper's Case 2
    bump (a = 2.5 cm, 16 pi rad/s from 0.5 s) is ``bump(0.05, 2.5, 20.0)``.

    Parameters
    ----------
    height : float
        Peak height H, m, > 0.
    length : float
        Length L along the road, m, > 0.
    speed : float
        Vehicle speed, m/s, 0 < speed <= 100.
    t0 : float
        When the wheel reaches the event, s, >= 0.
    """

    (h, ln), v, t0 = _event_args("bump", (("height", height), ("length", length)), speed, t0)
    t1 = t0 + ln / v
    return Road(f"bump-{h:g}x{ln:g}m-{v:g}mps{_tag(t0)}",
                sines=np.array(_raised_cosine(h / 2, 2 * math.pi * v / ln, t0, t1)),
                description=f"(1 - cos) bump {h:g} m high, {ln:g} m long at {v:g} m/s "
                            f"({t0:g}-{t1:g} s)")


def pothole(depth: float, length: float, speed: float, *, t0: float = T0) -> Road:
    """A (1 - cos) pothole of peak depth D (m, > 0) and length L (m) at speed v (m/s).

    xr = -D/2 (1 - cos(2 pi v (t - t0) / L)) on [t0, t0 + L/v), 0 elsewhere; the wheel is
    assumed to follow the pothole's floor (no bridging of a short hole by the tyre).

    Parameters
    ----------
    depth : float
        Peak depth D, m, > 0.
    length : float
        Length L along the road, m, > 0.
    speed : float
        Vehicle speed, m/s, 0 < speed <= 100.
    t0 : float
        When the wheel reaches the event, s, >= 0.
    """

    (d, ln), v, t0 = _event_args("pothole", (("depth", depth), ("length", length)), speed, t0)
    t1 = t0 + ln / v
    return Road(f"pothole-{d:g}x{ln:g}m-{v:g}mps{_tag(t0)}",
                sines=np.array(_raised_cosine(-d / 2, 2 * math.pi * v / ln, t0, t1)),
                description=f"(1 - cos) pothole {d:g} m deep, {ln:g} m long at {v:g} m/s "
                            f"({t0:g}-{t1:g} s)")


def step(height: float, speed: float, t0: float = T0, ramp_length: float = RAMP_LENGTH) -> Road:
    """A step of height H (m; < 0 for a step down) at speed v (m/s), ramped over Lr (m).

    xr = H/2 (1 - cos(pi v (t - t0) / Lr)) on [t0, t0 + Lr/v), then H for ever; xr and vr are
    continuous at both ends of the ramp and vr peaks at pi H v / (2 Lr) half-way up.

    Parameters
    ----------
    height : float
        Step height H, m (> 0 up, < 0 down, nonzero).
    speed : float
        Vehicle speed, m/s, 0 < speed <= 100.
    t0 : float
        When the wheel reaches the event, s, >= 0.
    ramp_length : float
        Length Lr of the half-cosine ramp, m, > 0.
    """

    h = check_range("step height (m)", height)
    if h == 0.0:
        raise ValueError("step height (m) must be nonzero (> 0 up, < 0 down)")
    (lr,), v, t0 = _event_args("step", (("ramp_length", ramp_length),), speed, t0)
    t1 = t0 + lr / v
    rows = _raised_cosine(h / 2, math.pi * v / lr, t0, t1) + [[t1, FOREVER, h, 0.0, math.pi / 2]]
    return Road(f"step{h:+g}m-{v:g}mps{_tag(t0)}" + ("" if lr == RAMP_LENGTH else f"-r{lr:g}m"),
                sines=np.array(rows),
                description=f"step {h:g} m at {v:g} m/s, half-cosine ramp over {lr:g} m "
                            f"({t0:g}-{t1:g} s)")


# --------------------------------------------------------------------------- road specs

_NUM = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_HEADS = {
    "iso": (re.compile(rf"(?P<cls>[A-Za-z])@(?P<speed>{_NUM})"), "iso:C@20"),
    "bump": (re.compile(rf"(?P<a>{_NUM})[xX](?P<b>{_NUM})@(?P<speed>{_NUM})"), "bump:0.05x2.5@20"),
    "pothole": (re.compile(rf"(?P<a>{_NUM})[xX](?P<b>{_NUM})@(?P<speed>{_NUM})"),
                "pothole:0.04x1.0@15"),
    "step": (re.compile(rf"(?P<a>{_NUM})@(?P<speed>{_NUM})"), "step:0.02@10"),
    "sine": (re.compile(rf"(?P<a>{_NUM})@(?P<f>{_NUM})[Hh][Zz]"), "sine:0.01@2Hz"),
}
# option name -> (keyword, kind) per road kind
_OPTIONS = {
    "iso": {"len": ("length", float), "seed": ("seed", int), "t0": ("t0", float),
            "nmin": ("n_min", float), "nmax": ("n_max", float), "n": ("n_components", int)},
    "bump": {"t0": ("t0", float)},
    "pothole": {"t0": ("t0", float)},
    "step": {"t0": ("t0", float), "ramp": ("ramp_length", float)},
    "sine": {"t0": ("t0", float)},
}
_KINDS = "case1..case4, flat, iso:C@20, bump:0.05x2.5@20, pothole:0.04x1.0@15, step:0.02@10, " \
         "sine:0.01@2Hz"


@dataclass(frozen=True)
class RoadSpec:
    """A parsed road spec: what it is, its arguments, and how to build it.

    Attributes
    ----------
    text : str
        The spec as given (stripped).
    kind : str
        "case", "flat", "iso", "bump", "pothole", "step" or "sine".
    args : tuple of (str, value)
        The keyword arguments of the builder (e.g. ``iso8608``), in order.
    seeded : bool
        True when the road depends on a seed (``iso``).
    seed_given : bool
        True when the spec fixes the seed itself (``:seed=N``).
    input_end : float
        When the road input is over (s): after it the road is constant (inf for ``sine``).
    """

    text: str
    kind: str
    args: tuple[tuple[str, Any], ...]
    seeded: bool
    seed_given: bool
    input_end: float

    @property
    def kwargs(self) -> dict[str, Any]:
        """The builder's keyword arguments as a dict."""
        return dict(self.args)

    @property
    def key(self) -> str:
        """What the spec builds, whatever the case and order of its text: two specs with one
        key are one road (``case1`` and ``CASE1``)."""
        return repr((self.kind, sorted(self.args, key=lambda kv: kv[0])))

    def build(self, seed: int | None = None) -> Road:
        """The Road. ``seed`` is used by a seeded spec that does not fix its own seed.

        Parameters
        ----------
        seed : int, optional
            The random seed of an ISO road whose spec gives none (``:seed=``); ignored otherwise.
        """
        kw = self.kwargs
        if self.seeded and not self.seed_given and seed is not None:
            kw["seed"] = seed
        try:
            return _BUILDERS[self.kind](**kw)
        except ValueError as exc:
            raise ValueError(f"road spec {self.text!r}: {exc}") from None

    def default_t_end(self) -> float:
        """The run length (s) this road asks for when none is given: 3 s for the paper's
        Cases, length / speed for an ISO road, the input's end + :data:`SETTLE_S` (at least
        1 s) for an event, 10 s for a road that never ends (``sine``)."""
        if self.kind == "case":
            return 3.0
        if self.kind == "iso":
            return self.input_end
        if math.isinf(self.input_end):
            return 10.0
        return max(self.input_end + SETTLE_S, 1.0)


def _build_case(n: int) -> Road:

    return case(n)


def _build_flat() -> Road:

    return flat()


def _build_iso(**kw: Any) -> Road:

    return iso8608(**kw)


def _build_sine(amplitude: float, frequency: float, t0: float = 0.0) -> Road:

    a = check_range("sine amplitude (m)", amplitude, gt=0.0)
    f = check_range("sine frequency (Hz)", frequency, gt=0.0, le=1000.0)
    t0 = check_range("sine t0 (s)", t0, ge=0.0, le=1e6)
    return sinusoid(a, 2 * math.pi * f, t0=t0, t1=FOREVER)


_BUILDERS = {"case": _build_case, "flat": _build_flat, "iso": _build_iso, "bump": bump,
             "pothole": pothole, "step": step, "sine": _build_sine}


def _fail(text: str, msg: str) -> ValueError:
    return ValueError(f"road spec {text!r}: {msg}")


def _options(text: str, kind: str, parts: list[str]) -> dict[str, Any]:
    allowed = _OPTIONS[kind]
    out: dict[str, Any] = {}
    for part in parts:
        key, eq, val = part.partition("=")
        key = key.strip().lower()
        val = val.strip()
        if not eq or not key:
            raise _fail(text, f"option {part!r} is not key=value (options for {kind}: "
                              f"{', '.join(allowed)})")
        if key not in allowed:
            raise _fail(text, f"unknown option {key!r} for {kind} (options: "
                              f"{', '.join(allowed)})")
        name, typ = allowed[key]
        if name in out:
            raise _fail(text, f"option {key!r} given twice")
        if typ is int:
            if not re.fullmatch(r"\d+", val):
                raise _fail(text, f"option {key}={val!r} must be a non-negative integer")
            out[name] = int(val)
        else:
            if not re.fullmatch(_NUM, val):
                raise _fail(text, f"option {key}={val!r} is not a number")
            out[name] = float(val)
    return out


def parse_road_spec(text: str) -> RoadSpec:
    """Parse a road spec string of ``suspensionlab compare``.

    Forms (case-insensitive kinds; numbers in SI units):

    - ``case1`` ... ``case4``: the paper's Cases; ``flat``: no road input;
    - ``iso:C@20``: ISO 8608 class C at 20 m/s, with options ``:len=200`` (m, default 200),
      ``:seed=3``, ``:t0=0``, ``:nmin=0.011``, ``:nmax=2.83`` (cycles/m), ``:n=564``
      (components);
    - ``bump:0.05x2.5@20``: height x length (m) at speed (m/s), option ``:t0=0.5``;
    - ``pothole:0.04x1.0@15``: depth x length (m) at speed (m/s), option ``:t0``;
    - ``step:0.02@10``: height (m) at speed (m/s), options ``:t0``, ``:ramp=0.1`` (m);
    - ``sine:0.01@2Hz``: amplitude (m) at a frequency (Hz, the unit is required), ``:t0=0``.

    Every argument is checked here, so a bad spec fails before any simulation; the error is
    one line naming the malformed part.

    >>> parse_road_spec("bump:0.05x2.5@20").build().name
    'bump-0.05x2.5m-20mps'

    Parameters
    ----------
    text : str
        The spec, e.g. ``"iso:C@20:seed=3"`` or ``"bump:0.05x2.5@20"``.
    """
    if not isinstance(text, str):
        raise ValueError(f"road spec must be a string (got {text!r})")
    t = text.strip()
    if not t:
        raise ValueError(f"road spec is empty; expected one of {_KINDS}")
    low = t.lower()
    if low.startswith("case"):
        m = re.fullmatch(r"case([1-4])", low)
        if not m:
            raise _fail(t, f"unknown case {t[4:]!r}; the paper's cases are case1..case4")
        n = int(m.group(1))

        end = float(np.max(case(n).windows[:, 1]))
        return RoadSpec(t, "case", (("n", n),), False, False, end)
    if low == "flat":
        return RoadSpec(t, "flat", (), False, False, 0.0)
    kind, colon, rest = t.partition(":")
    kind = kind.strip().lower()
    if kind not in _HEADS:
        raise _fail(t, f"unknown road kind {t.partition(':')[0]!r}; expected one of {_KINDS}")
    parts = rest.split(":")
    head = parts[0].strip()
    pattern, example = _HEADS[kind]
    m = pattern.fullmatch(head)
    if not colon or not m:
        raise _fail(t, f"{head!r} is not of the form {example.partition(':')[2]!r} "
                       f"(e.g. {example})")
    opts = _options(t, kind, parts[1:])
    g = m.groupdict()
    try:
        if kind == "iso":
            kw = {"road_class": class_name(g["cls"]), "speed": float(g["speed"]),
                  "length": ISO_LENGTH, **opts}
            speed_value("speed (m/s)", kw["speed"])
            check_range("t0 (s)", kw.get("t0", 0.0), ge=0.0, le=1e6)
            check_count("seed", kw.get("seed", 0))
            plan_profile(kw["road_class"], kw["length"], kw.get("seed", 0), kw.get("n_min", N_MIN),
                  kw.get("n_max", N_MAX), kw.get("n_components"), None, None, 2.0)
            end = kw.get("t0", 0.0) + kw["length"] / kw["speed"]
            return RoadSpec(t, "iso", tuple(kw.items()), True, "seed" in opts, end)
        if kind in ("bump", "pothole"):
            first = "height" if kind == "bump" else "depth"
            kw = {first: float(g["a"]), "length": float(g["b"]), "speed": float(g["speed"]),
                  **opts}
            road = _BUILDERS[kind](**kw)
        elif kind == "step":
            kw = {"height": float(g["a"]), "speed": float(g["speed"]), **opts}
            road = step(**kw)
        else:
            kw = {"amplitude": float(g["a"]), "frequency": float(g["f"]), **opts}
            road = _build_sine(**kw)
    except ValueError as exc:
        raise _fail(t, str(exc)) from None
    end = math.inf if kind == "sine" else float(np.max(road.sines[:, 1]))
    if kind == "step":
        end = float(road.sines[0, 1])
    return RoadSpec(t, kind, tuple(kw.items()), False, False, end)
