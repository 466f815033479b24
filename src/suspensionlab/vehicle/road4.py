"""Roads for the four wheels of the full car (docs/vehicle.md, section 5).

A :class:`Road4` is four :class:`~suspensionlab.road.Road` objects, one per wheel in the order
fl, fr, rl, rr; each runs through the same compiled ``road_eval`` as the quarter car, and the
integrators land on the union of their breakpoints.

- The rear wheels see the front road delayed by wheelbase / speed (:func:`delayed`).
- Left and right ISO 8608 tracks (:func:`iso`) have a coherence model between them: fully
  correlated, independent, a constant coherence, or the isotropic road of Kamash and Robson
  (J. Sound Vib. 57(1):89-100, 1978; Robson, Int. J. Vehicle Design 1(1):25-35, 1979), whose
  two parallel tracks a distance B apart have, for the ISO waviness w = 2, the real
  cross-to-auto spectral ratio ``rho(n) = 2 pi n B K1(2 pi n B)`` (K1 the modified Bessel
  function of the second kind; coherence rho^2).
- Discrete events and the quarter-car Cases on any set of wheels (:func:`on_wheels`), e.g. a
  pothole under the left front wheel only.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..infra.checks import check_range
from ..road import iso as _iso
from ..road.events import parse_road_spec
from ..road.profile import Road, flat
from ..road.profile import case as _case
from .params import CORNERS

WHEEL_SETS = {"all": CORNERS, "left": ("fl", "rl"), "right": ("fr", "rr"),
              "front": ("fl", "fr"), "rear": ("rl", "rr"), "fl": ("fl",), "fr": ("fr",),
              "rl": ("rl",), "rr": ("rr",)}
"""Named sets of wheels for :func:`on_wheels` and :func:`from_spec`."""
COHERENCE = ("full", "independent", "isotropic")
"""Named left/right coherence models of :func:`iso` (or a number rho in [0, 1])."""


@dataclass(frozen=True)
class Road4:
    """Four roads, one under each wheel (fl, fr, rl, rr).

    Parameters
    ----------
    name : str
        Short name.
    roads : tuple of 4 Road
        The roads under fl, fr, rl, rr.
    description : str
        One line saying what the road is.
    speed_mps : float, optional
        The vehicle speed the road is driven at (m/s), when it has one (an ISO road, an event
        at a speed). None: not known.
    rear_delay_s : float, optional
        When each rear wheel's road is its side's front road that much later (s: the
        wheelbase / speed the road was built with), that delay: what the wheelbase preview
        (vehicle/wheelbase.py) may read ahead. None: a rear road is not its front road
        delayed (a pothole under the front wheels only, under one rear wheel, or no speed).
    """

    name: str
    roads: tuple[Road, Road, Road, Road]
    description: str = ""
    speed_mps: float | None = None
    rear_delay_s: float | None = None

    def __post_init__(self) -> None:
        if (not isinstance(self.roads, tuple) or len(self.roads) != 4
                or not all(isinstance(r, Road) for r in self.roads)):
            raise ValueError(f"road4 {self.name!r}: needs four Road objects (fl, fr, rl, rr)")
        if self.speed_mps is not None:
            object.__setattr__(self, "speed_mps",
                               _iso.speed_value("speed_mps (m/s)", self.speed_mps))
        if self.rear_delay_s is not None:
            if self.speed_mps is None:
                raise ValueError(f"road4 {self.name!r}: rear_delay_s needs speed_mps (the "
                                 "speed the rear wheels follow the front ones at)")
            object.__setattr__(self, "rear_delay_s",
                               check_range("rear_delay_s (s)", self.rear_delay_s, gt=0.0,
                                           le=1e6))

    def __getitem__(self, wheel: str) -> Road:
        """The road under ``wheel`` ("fl", "fr", "rl" or "rr")."""
        if wheel not in CORNERS:
            raise KeyError(f"wheel must be one of {', '.join(CORNERS)} (got {wheel!r})")
        return self.roads[CORNERS.index(wheel)]

    @property
    def arrays(self) -> tuple:
        """The tuple of four road tuples the compiled full car takes."""
        return tuple(r.arrays for r in self.roads)

    def breakpoints(self, t_end: float) -> np.ndarray:
        """Sorted times in (0, t_end) where any wheel's road changes its formula.

        Parameters
        ----------
        t_end : float
            Final time of the run, s.
        """
        return np.unique(np.concatenate([r.breakpoints(t_end) for r in self.roads]))

    def end_time(self) -> float:
        """The earliest time (s) at which a wheel's table road ends (inf if none does)."""
        return min(r.end_time() for r in self.roads)

    def amplitude_windows(self, wheel: str) -> list[tuple[float, float]]:
        """The compensation windows of one wheel's road.

        Parameters
        ----------
        wheel : {"fl", "fr", "rl", "rr"}
            The wheel.
        """
        return self[wheel].amplitude_windows()

    def __call__(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """xr, vr (4 x len(t), m and m/s) of the four wheels at the times t."""
        xv = [r(t) for r in self.roads]
        return np.array([x for x, _ in xv]), np.array([v for _, v in xv])


def _check_delay(delay: float) -> float:
    if isinstance(delay, bool) or not isinstance(delay, (int, float, np.floating)):
        raise ValueError(f"delay must be a number of seconds (got {delay!r})")
    d = float(delay)
    if not (math.isfinite(d) and 0.0 <= d <= 1e6):
        raise ValueError(f"delay must be in [0, 1e6] s (got {delay!r})")
    return d


def delayed(road: Road, delay: float, name: str | None = None) -> Road:
    """``road`` shifted later by ``delay`` (s, >= 0): xr_d(t) = xr(t - delay).

    Raised-cosine windows ``a (1 - cos(w t))`` use the absolute time, so they become sine
    rows (a constant a and ``a sin(w (t - t0') + w t0 - pi/2)``); sine rows and tables keep
    their shape with shifted times. Before the shift the road holds its value at t = 0 (0 for
    every analytic road; a table's first sample).

    >>> from suspensionlab.road import case
    >>> r = delayed(case(1), 0.13)
    >>> float(abs(r(0.63)[0][0] - case(1)(0.5)[0][0])) < 1e-15
    True

    Parameters
    ----------
    road : Road
        The road.
    delay : float
        The shift, s, >= 0.
    name : str, optional
        The new road's name (default: ``<name>+<delay>s``).
    """
    d = _check_delay(delay)
    if d == 0.0:
        return road
    sines = [list(r) for r in road.sines]
    for s in sines:
        s[0] += d
        s[1] += d
    for t0, t1, a, w in road.windows:
        sines.append([t0 + d, t1 + d, a, 0.0, math.pi / 2])
        sines.append([t0 + d, t1 + d, a, w, w * t0 - math.pi / 2])
    return Road(name or f"{road.name}+{d:g}s", windows=np.zeros((0, 4)),
                sines=np.array(sines, dtype=float).reshape(-1, 5),
                table_t=road.table_t + d if road.table_t.size else road.table_t,
                table_c=road.table_c, description=f"{road.description} delayed by {d:g} s")


def rear_delay(wheelbase: float, speed: float) -> float:
    """Time (s) from the front to the rear axle: wheelbase (m) / speed (m/s).

    Parameters
    ----------
    wheelbase : float
        a + b, m.
    speed : float
        Vehicle speed, m/s, 0 < speed <= 100.
    """
    v = _iso.speed_value("speed (m/s)", speed)
    return float(wheelbase) / v


def in_phase(road: Road) -> Road4:
    """The same road under all four wheels at the same time (heave input only).

    Parameters
    ----------
    road : Road
        The road under every wheel.
    """
    return Road4(f"{road.name}@all", (road,) * 4, f"{road.description}, all four wheels in "
                 "phase")


def on_wheels(road: Road, wheels: str | Sequence[str] = "all", speed: float | None = None,
              wheelbase: float = 2.6) -> Road4:
    """``road`` under some wheels, flat under the others.

    Parameters
    ----------
    road : Road
        The road of the front wheels (a Case, an event, a table...).
    wheels : str or sequence of str
        A named set of :data:`WHEEL_SETS` ("all", "left", "fl", ...) or wheel names.
    speed : float, optional
        Vehicle speed (m/s): the rear wheels of the set see the road wheelbase / speed later.
        None: the rear wheels see it at the same time as the front ones.
    wheelbase : float
        a + b, m (with ``speed``).

    Examples
    --------
    >>> r4 = on_wheels(flat(), "fl")
    >>> [r.name for r in r4.roads]
    ['flat', 'flat', 'flat', 'flat']
    """
    if isinstance(wheels, str):
        if wheels not in WHEEL_SETS:
            raise ValueError(f"wheels must be one of {', '.join(WHEEL_SETS)} or a list of "
                             f"wheel names (got {wheels!r})")
        chosen = WHEEL_SETS[wheels]
        label = wheels
    else:
        chosen = tuple(wheels)
        bad = [w for w in chosen if w not in CORNERS]
        if bad or not chosen:
            raise ValueError(f"wheels: unknown wheel {bad[0] if bad else '(none)'!r}; choose "
                             f"from {', '.join(CORNERS)}")
        label = "+".join(chosen)
    d = 0.0 if speed is None else rear_delay(wheelbase, speed)
    rear = delayed(road, d)
    roads = tuple((road if w[0] == "f" else rear) if w in chosen else flat() for w in CORNERS)
    when = f", rear {d:g} s later" if d else ""
    # each rear road is its front road d later only where a side has both wheels or neither
    follows = d > 0.0 and all(("f" + side in chosen) == ("r" + side in chosen)
                              for side in ("l", "r"))
    return Road4(f"{road.name}@{label}", roads, f"{road.description} under {label}{when}",
                 None if speed is None else float(speed), d if follows else None)


def case4(n: int, wheels: str | Sequence[str] = "all", speed: float | None = None,
          wheelbase: float = 2.6) -> Road4:
    """Road Case n (1-4) of the paper under some wheels (see :func:`on_wheels`).

    Parameters
    ----------
    n : int
        The Case, 1-4.
    wheels : str or sequence of str
        A named set of :data:`WHEEL_SETS` ("all", "left", "fl", ...) or wheel names.
    speed : float, optional
        Vehicle speed, m/s: the rear wheels see the road wheelbase / speed later (None: at the
        same time as the front ones).
    wheelbase : float
        a + b, m.
    """
    return on_wheels(_case(n), wheels, speed, wheelbase)


def isotropic_ratio(n: np.ndarray | float, separation: float) -> np.ndarray:
    """rho(n) = x K1(x), x = 2 pi n B: the cross-to-auto spectral ratio of two parallel
    tracks B (m) apart on an isotropic road with waviness w = 2 (Kamash and Robson 1978).

    It follows from the 2-D isotropic spectrum S(n, m) ~ (n^2 + m^2)^(-3/2), whose
    integral over m is the 1-D Gd ~ n^-2 (B = 0), and int cos(2 pi m B) (n^2 + m^2)^(-3/2)
    dm = 2 (2 pi B / n) K1(2 pi n B).

    >>> float(isotropic_ratio(0.0, 1.5)), round(float(isotropic_ratio(0.1, 1.5)), 4)
    (1.0, 0.6264)

    Parameters
    ----------
    n : float or ndarray
        Spatial frequency, cycles/m.
    separation : float
        Distance B between the tracks, m.
    """
    from scipy.special import k1

    x = 2.0 * math.pi * np.asarray(n, dtype=float) * float(separation)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(x > 0, x * k1(np.where(x > 0, x, 1.0)), 1.0)
    return r


def _coherence(coherence: object, n: np.ndarray, track: float) -> np.ndarray:
    if isinstance(coherence, str):
        if coherence == "full":
            return np.ones_like(n)
        if coherence == "independent":
            return np.zeros_like(n)
        if coherence == "isotropic":
            return isotropic_ratio(n, track)
        raise ValueError(f"coherence must be one of {', '.join(COHERENCE)} or a number in "
                         f"[0, 1] (got {coherence!r})")
    rho = check_range("coherence", coherence, ge=0.0, le=1.0)
    return np.full_like(n, rho)


def _table(nf, amp, ph, h, m, speed, t0, name, desc) -> Road:
    """The time road of a harmonic sum, built exactly as :func:`suspensionlab.road.iso8608`
    builds it (C2 cubic spline clamped to the exact end slopes, xr starting at 0)."""
    from scipy.interpolate import CubicSpline

    z = _iso.synthesize(nf, amp, ph, h, m)
    t = t0 + np.arange(m) * (h / speed)
    ends = ((1, speed * _iso.slope(nf, amp, ph, 0.0)),
            (1, speed * _iso.slope(nf, amp, ph, (m - 1) * h)))
    spline = CubicSpline(t, z - z[0], bc_type=ends)
    return Road(name, table_t=t, table_c=np.ascontiguousarray(spline.c), description=desc)


def iso(road_class: str, speed: float, length: float, seed: int = 0,
        coherence: str | float = "isotropic", track: float = 1.5, wheelbase: float = 2.6,
        n_min: float = _iso.N_MIN, n_max: float = _iso.N_MAX,
        n_components: int | None = None, t0: float = 0.0) -> Road4:
    """Left and right ISO 8608 tracks, the rear wheels on the front ones' tracks later.

    The left track is :func:`suspensionlab.road.iso8608` with the same arguments (the
    same samples). The right track's component i is
    ``a_i [rho_i e^{i phi_i} + sqrt(1 - rho_i^2) e^{i psi_i}]``, psi_i drawn from the seed
    ``seed + 1`` stream: its expected power is a_i^2 / 2 (the ISO spectrum) and its
    cross-spectrum with the left track rho_i a_i^2 / 2, so rho(n) is the cross-to-auto
    spectral ratio (rho = 1: the same track; 0: an independent one, exact amplitudes).

    Parameters
    ----------
    road_class, speed, length, seed, n_min, n_max, n_components, t0
        As :func:`suspensionlab.road.iso8608`.
    coherence : {"full", "independent", "isotropic"} or float
        The left/right model; a number is a constant rho in [0, 1].
    track : float
        Distance between the two tracks, m (the car's track width).
    wheelbase : float
        a + b, m: the rear wheels run wheelbase / speed later.
    """
    cls = _iso.class_name(road_class)
    v = _iso.speed_value("speed (m/s)", speed)
    t0 = check_range("t0 (s)", t0, ge=0.0, le=1e6)
    track = check_range("track (m)", track, gt=0.0, le=10.0)
    wheelbase = check_range("wheelbase (m)", wheelbase, gt=0.0, le=20.0)
    nf, amp, ph, h, m = _iso.plan_profile(cls, length, seed, n_min, n_max, n_components, None,
                                   None, 2.0)
    rho = _coherence(coherence, nf, track)
    psi = np.random.Generator(np.random.PCG64(int(seed) + 1)).uniform(0.0, 2 * math.pi,
                                                                        nf.size)
    c = amp * (rho * np.exp(1j * ph) + np.sqrt(1.0 - rho * rho) * np.exp(1j * psi))
    coh = coherence if isinstance(coherence, str) else f"rho={float(coherence):g}"
    base = f"iso8608-{cls}-{v:g}mps-{float(length):g}m-seed{int(seed)}"
    left = _table(nf, amp, ph, h, m, v, t0, base + "-L",
                  f"ISO 8608 class {cls}, left track, {v:g} m/s, seed {int(seed)}")
    right = _table(nf, np.abs(c), np.angle(c), h, m, v, t0, base + f"-R-{coh}",
                   f"ISO 8608 class {cls}, right track ({coh} coherence, B = {track:g} m)")
    d = wheelbase / v
    roads = (left, right, delayed(left, d), delayed(right, d))
    return Road4(f"{base}-{coh}", roads,
                 f"ISO 8608 class {cls} at {v:g} m/s over {float(length):g} m, left/right "
                 f"{coh} coherence (track {track:g} m), rear {d:g} s later", v, d)


def from_spec(text: str, wheels: str | Sequence[str] = "all", coherence: str | float =
              "isotropic", track: float = 1.5, wheelbase: float = 2.6,
              seed: int | None = None) -> Road4:
    """A four-wheel road from a quarter-car road spec (``case1``, ``iso:C@20``,
    ``pothole:0.04x1.0@15``, ...; :func:`suspensionlab.road.parse_road_spec`).

    ``iso`` specs give two tracks (:func:`iso`, ``wheels`` ignored); an event with a speed
    is put under ``wheels``, its rear wheels wheelbase / speed later; a Case, ``sine`` or
    ``flat`` (no speed) under ``wheels`` at the same time.

    Parameters
    ----------
    text : str
        The quarter-car road spec.
    wheels : str or sequence of str
        Where an event or a Case goes (:data:`WHEEL_SETS` or wheel names; ignored for ``iso``).
    coherence : str or float
        Of the two ISO tracks, as :func:`iso`.
    track : float
        Distance between the left and right wheels, m (for ``iso``).
    wheelbase : float
        a + b, m.
    seed : int, optional
        The seed of an ``iso`` spec that gives none.
    """

    spec = parse_road_spec(text)
    kw = spec.kwargs
    if spec.kind == "iso":
        if seed is not None and not spec.seed_given:
            kw["seed"] = seed
        return iso(coherence=coherence, track=track, wheelbase=wheelbase, **kw)
    return on_wheels(spec.build(seed), wheels, kw.get("speed"), wheelbase)


_WHEELS = re.compile(r":(wheels|side)=([A-Za-z+]+)$", re.IGNORECASE)


def split_wheels(text: str) -> tuple[str, str | tuple[str, ...] | None]:
    """(the quarter-car spec, the wheels) of a full-car road spec; wheels None: not given.

    >>> split_wheels("pothole:0.04x1.0@15:wheels=fl")
    ('pothole:0.04x1.0@15', 'fl')
    >>> split_wheels("bump:0.05x2.5@20:wheels=fl+rr")
    ('bump:0.05x2.5@20', ('fl', 'rr'))
    >>> split_wheels("iso:C@20")
    ('iso:C@20', None)

    Parameters
    ----------
    text : str
        A full-car road spec: a quarter-car spec, optionally ending in ``:wheels=...``.
    """
    if not isinstance(text, str):
        raise ValueError(f"road spec must be a string (got {text!r})")
    m = _WHEELS.search(text.strip())
    if m is None:
        if re.search(r":(wheels|side)=", text, re.IGNORECASE):
            raise ValueError(f"road {text!r}: :wheels= (or :side=) must be the last option and "
                             f"name {', '.join(WHEEL_SETS)} or wheels joined by '+'")
        return text.strip(), None
    key, val = m.group(1).lower(), m.group(2).lower()
    base = text.strip()[:m.start()]
    if key == "side" and val not in ("left", "right"):
        raise ValueError(f"road {text!r}: side must be left or right (got {val!r})")
    if val in WHEEL_SETS:
        return base, val
    wheels = tuple(val.split("+"))
    bad = [w for w in wheels if w not in CORNERS]
    if bad or len(set(wheels)) != len(wheels):
        raise ValueError(f"road {text!r}: wheels must be one of {', '.join(WHEEL_SETS)} or "
                         f"distinct wheels of {', '.join(CORNERS)} joined by '+' (got {val!r})")
    return base, wheels


def parse_full_spec(text: str):
    """The quarter-car RoadSpec of a full-car road spec (validated; see :func:`split_wheels`);
    ``:wheels=`` on an ISO road is refused (its two tracks cover all four wheels).

    Parameters
    ----------
    text : str
        A full-car road spec: a quarter-car spec, optionally ending in ``:wheels=...``.
    """

    base, wheels = split_wheels(text)
    sp = parse_road_spec(base)
    if wheels is not None and sp.kind == "iso":
        raise ValueError(f"road {text!r}: an ISO 8608 road has left and right tracks under all "
                         "four wheels; :wheels= applies to events and Cases")
    return sp


def full_road(text: str, seed: int, wheelbase: float = 2.6, track: float = 1.5) -> Road4:
    """The four-wheel road of a full-car road spec with the seed of a seeded road.

    Parameters
    ----------
    text : str
        A full-car road spec: a quarter-car spec, optionally ending in ``:wheels=...``.
    seed : int
        The seed of a seeded road whose spec gives none.
    wheelbase : float
        a + b, m.
    track : float
        Distance between the left and right wheels, m.
    """
    base, wheels = split_wheels(text)
    parse_full_spec(text)
    return from_spec(base, wheels="all" if wheels is None else wheels, track=track,
                     wheelbase=wheelbase, seed=seed)
