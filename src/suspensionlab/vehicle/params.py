"""Validated, immutable parameters of the full car: geometry, body inertias and four corners.

Every corner is a quarter car of :class:`~suspensionlab.model.params.Params` (default: the paper's,
Table 2). The body's mass is not a field: it is the sum of the corners' sprung masses, and
the corners' positions must balance their static loads (force and moment), so that every
corner's spring carries its own quarter car's preload ``ms_i g`` and its tire ``W_i =
(ms_i + mu_i) g`` (eq. 6): the full car, like the quarter car, works about static equilibrium
(docs/vehicle.md, section 2).

Evidence labels: ``paper`` (Table 2 of the paper, through the corners), ``assumed`` (chosen,
with the reasoning in the description) and ``derived`` (computed from other fields).

Examples
--------
>>> fc = FullCarParams()
>>> fc.body_mass, fc.I_yy, fc.I_xx
(1160.0, 1960.4, 652.5)
>>> FullCarParams(a=1.0)
Traceback (most recent call last):
...
suspensionlab.model.params.ParameterError: full car: static balance: the front corners' sprung \
masses (580 kg) at a = 1 m and the rear ones (580 kg) at b = 1.3 m do not balance (580 x 1 != \
580 x 1.3 kg m); set a / b = (ms_rl + ms_rr) / (ms_fl + ms_fr) = 1
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from ..infra.checks import cut, show
from ..model.params import (
    ParameterError,
    Params,
    is_parameter,
    make_params,
    optional_number,
    strict_number,
)

LABELS = ("paper", "assumed", "derived")
CORNERS = ("fl", "fr", "rl", "rr")
"""Corner names and order: front left, front right, rear left, rear right."""

Num = Annotated[float, BeforeValidator(strict_number)]
OptNum = Annotated[float | None, BeforeValidator(optional_number)]

_REL_TOL = 1e-9  # static balance (relative)


def _f(default: Any, unit: str, label: str, desc: str, **constraints: Any) -> Any:
    assert label in LABELS
    return Field(default, description=desc, json_schema_extra={"unit": unit, "label": label},
                 **constraints)


def _corner(v: Any) -> Params:
    if isinstance(v, Params):
        return v
    if v is None:
        return Params()
    if isinstance(v, Mapping):
        return make_params(v)
    raise ValueError(f"must be a Params or a dict of quarter-car overrides, not "
                     f"{type(v).__name__}")


Corner = Annotated[Params, BeforeValidator(_corner)]


class FullCarParams(BaseModel):
    """The full car (7 degrees of freedom, four electrohydraulic corners).

    Geometry (ISO 8855 axes: x forward, y left, z up, origin at the body's centre of gravity):
    corner i is at (x_i, y_i) = (+a, +t_f/2) fl, (+a, -t_f/2) fr, (-b, +t_r/2) rl,
    (-b, -t_r/2) rr.

    The default car is four paper quarter cars (ms = 290 kg each: a 1160 kg body) on a
    2.6 m wheelbase and 1.5 m tracks, with Iyy = M a b and Ixx = M (t/2)^2: the body's mass
    matrix then equals that of four point masses ms_i at the corners (dynamic index
    Iyy / (M a b) = 1, Gillespie, Fundamentals of Vehicle Dynamics, SAE 1992, ch. 5), so that
    for any warp-free motion each corner is exactly the paper's quarter car
    (docs/vehicle.md, section 3).

    Raises
    ------
    ParameterError
        A value out of range or of the wrong type, an unknown name, corners whose static
        loads the geometry does not balance, or corners with different gravity.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False,
                              validate_default=True, arbitrary_types_allowed=True)

    a: Num = _f(1.3, "m", "assumed",
                "CG to front axle; with equal corner loads the static balance needs a = b "
                "(a 2.6 m wheelbase, a mid-size car)", gt=0.05, le=10)
    b: Num = _f(1.3, "m", "assumed", "CG to rear axle (see a)", gt=0.05, le=10)
    track_f: Num = _f(1.5, "m", "assumed", "front track width (a mid-size car)", gt=0.1,
                      le=10)
    track_r: Num = _f(1.5, "m", "assumed", "rear track width", gt=0.1, le=10)
    Iyy: OptNum = _f(None, "kg m^2", "derived",
                     "body pitch inertia about the CG; None: M a b (dynamic index 1, the "
                     "front and rear corners decouple)", gt=0, le=1e7)
    Ixx: OptNum = _f(None, "kg m^2", "derived",
                     "body roll inertia about the CG; None: sum ms_i y_i^2 (= M (t/2)^2 for "
                     "equal tracks: left and right decouple)", gt=0, le=1e7)
    fl: Corner = _f(Params(), "-", "paper", "front-left quarter car (default: the paper's)")
    fr: Corner = _f(Params(), "-", "paper", "front-right quarter car")
    rl: Corner = _f(Params(), "-", "paper", "rear-left quarter car")
    rr: Corner = _f(Params(), "-", "paper", "rear-right quarter car")
    # modal skyhook (controller "skyhook_modal"); None: the decoupled equivalent of the
    # corners' c_sky
    c_heave: OptNum = _f(None, "N s/m", "derived",
                         "modal skyhook heave damping; None: sum of the corners' c_sky",
                         ge=0, le=1e7)
    c_pitch: OptNum = _f(None, "N m s/rad", "derived",
                         "modal skyhook pitch damping; None: sum c_sky_i x_i^2", ge=0, le=1e8)
    c_roll: OptNum = _f(None, "N m s/rad", "derived",
                        "modal skyhook roll damping; None: sum c_sky_i y_i^2", ge=0, le=1e8)

    def __init__(self, /, **data: Any) -> None:
        unknown = sorted(set(map(str, data)) - set(type(self).model_fields))
        if unknown:
            raise ParameterError(f"{show(unknown[0], 40)}: unknown full-car parameter; "
                                 f"valid: {', '.join(type(self).model_fields)}")
        try:
            super().__init__(**data)
        except ValidationError as err:
            raise ParameterError(_format(err)) from None
        except ParameterError as err:  # a corner's own message
            raise ParameterError(str(err)) from None

    @field_validator("fl", "fr", "rl", "rr", mode="before")
    @classmethod
    def _check_corner(cls, v: Any, info: Any) -> Any:
        try:
            return _corner(v)
        except ParameterError as err:
            raise ValueError(str(err)) from None

    @model_validator(mode="after")
    def _check_balance(self) -> FullCarParams:
        c = self.corners
        gs = {p.g for p in c}
        if len(gs) > 1:
            raise ValueError(f"corners: one gravity for the car (got g = {sorted(gs)})")
        mf, mr = c[0].ms + c[1].ms, c[2].ms + c[3].ms
        if not math.isclose(mf * self.a, mr * self.b, rel_tol=_REL_TOL):
            raise ValueError(
                f"static balance: the front corners' sprung masses ({mf:g} kg) at a = "
                f"{self.a:g} m and the rear ones ({mr:g} kg) at b = {self.b:g} m do not "
                f"balance ({mf:g} x {self.a:g} != {mr:g} x {self.b:g} kg m); set a / b = "
                f"(ms_rl + ms_rr) / (ms_fl + ms_fr) = {mr / mf:.6g}")
        left = c[0].ms * self.track_f + c[2].ms * self.track_r
        right = c[1].ms * self.track_f + c[3].ms * self.track_r
        if not math.isclose(left, right, rel_tol=_REL_TOL):
            raise ValueError(
                f"static balance: the left corners' moment ({left / 2:g} kg m) differs from "
                f"the right ones' ({right / 2:g} kg m); the CG is on the centre line, so "
                "ms_fl t_f + ms_rl t_r must equal ms_fr t_f + ms_rr t_r")
        return self

    # --- derived ---
    @property
    def corners(self) -> tuple[Params, Params, Params, Params]:
        """The four quarter cars in the order fl, fr, rl, rr."""
        return (self.fl, self.fr, self.rl, self.rr)

    @property
    def positions(self) -> tuple[tuple[float, float], ...]:
        """(x_i, y_i) of each corner from the CG, m (x forward, y left)."""
        return ((self.a, self.track_f / 2), (self.a, -self.track_f / 2),
                (-self.b, self.track_r / 2), (-self.b, -self.track_r / 2))

    @property
    def body_mass(self) -> float:
        """M = sum of the corners' sprung masses, kg (derived)."""
        return float(sum(p.ms for p in self.corners))

    @property
    def I_yy(self) -> float:
        """Pitch inertia in use, kg m^2: Iyy, or sum ms_i x_i^2 (= M a b) when None."""
        if self.Iyy is not None:
            return self.Iyy
        return float(sum(p.ms * x * x for p, (x, _) in zip(self.corners, self.positions)))

    @property
    def I_xx(self) -> float:
        """Roll inertia in use, kg m^2: Ixx, or sum ms_i y_i^2 when None."""
        if self.Ixx is not None:
            return self.Ixx
        return float(sum(p.ms * y * y for p, (_, y) in zip(self.corners, self.positions)))

    @property
    def wheelbase(self) -> float:
        """a + b, m."""
        return self.a + self.b

    @property
    def decoupled(self) -> bool:
        """True when the body's mass matrix equals the four corner point masses' (then every
        warp-free motion is four independent quarter cars; docs/vehicle.md section 3)."""
        pts = self.positions
        iyy = sum(p.ms * x * x for p, (x, _) in zip(self.corners, pts))
        ixx = sum(p.ms * y * y for p, (_, y) in zip(self.corners, pts))
        ixy = sum(p.ms * x * y for p, (x, y) in zip(self.corners, pts))
        return (math.isclose(self.I_yy, iyy, rel_tol=1e-9)
                and math.isclose(self.I_xx, ixx, rel_tol=1e-9)
                and abs(ixy) <= 1e-9 * max(iyy, ixx))

    def modal_sky_gains(self) -> tuple[float, float, float]:
        """(c_heave N s/m, c_pitch N m s/rad, c_roll N m s/rad) of the modal skyhook."""
        pts = self.positions
        cs = [p.c_sky for p in self.corners]
        ch = sum(cs) if self.c_heave is None else self.c_heave
        cp = (sum(c * x * x for c, (x, _) in zip(cs, pts)) if self.c_pitch is None
              else self.c_pitch)
        cr = (sum(c * y * y for c, (_, y) in zip(cs, pts)) if self.c_roll is None
              else self.c_roll)
        return float(ch), float(cp), float(cr)

    @classmethod
    def uniform(cls, corner: Params | Mapping[str, Any] | None = None,
                **geometry: Any) -> FullCarParams:
        """A car whose four corners are the same quarter car (``Params`` or overrides).

        Parameters
        ----------
        corner : Params or mapping, optional
            The quarter car of every corner, or overrides of the default one.
        **geometry
            Other fields of :class:`FullCarParams` (a, b, track_f, ...).
        """
        p = _corner(corner)
        return cls(fl=p, fr=p, rl=p, rr=p, **geometry)

    def replace(self, **changes: Any) -> FullCarParams:
        """A validated copy with some fields changed (a corner: a Params or a dict of
        overrides applied to that corner).

        Parameters
        ----------
        **changes
            Field = new value; a corner (fl, fr, rl, rr) takes a Params or a dict of overrides.
        """
        data = {k: getattr(self, k) for k in type(self).model_fields}
        for k, v in changes.items():
            if k in CORNERS and isinstance(v, Mapping):
                v = getattr(self, k).replace(**v)
            data[k] = v
        return type(self)(**data)

    @classmethod
    def field_table(cls) -> list[dict[str, Any]]:
        """One row per field: name, default, unit, label, description."""
        rows = []
        for name, f in cls.model_fields.items():
            extra = f.json_schema_extra or {}
            rows.append({"name": name, "default": f.default, "unit": extra.get("unit", ""),
                         "label": extra.get("label", ""), "description": f.description or ""})
        return rows


def _range(f: Any) -> str:
    """'; allowed range (lo, hi]' from a field's bounds ('' if it has none)."""
    lo, hi, lb, hb = None, None, "[", "]"
    for m in f.metadata:
        for name, br in (("gt", "("), ("ge", "[")):
            if getattr(m, name, None) is not None:
                lo, lb = getattr(m, name), br
        for name, br in (("lt", ")"), ("le", "]")):
            if getattr(m, name, None) is not None:
                hi, hb = getattr(m, name), br
    if lo is None and hi is None:
        return ""
    return f"; allowed range {lb}{'-inf' if lo is None else f'{lo:g}'}, " \
           f"{'inf' if hi is None else f'{hi:g}'}{hb}"


def _format(err: ValidationError) -> str:
    parts = []
    for e in err.errors(include_url=False)[:4]:
        loc = ".".join(str(x) for x in e["loc"]) or "full car"
        msg = e["msg"].removeprefix("Value error, ")
        f = FullCarParams.model_fields.get(str(e["loc"][0])) if e["loc"] else None
        if f is not None and e["type"] != "value_error":
            msg += f"{_range(f)} (got {show(e.get('input'))})"
        parts.append(cut(f"{loc}: {msg}", 300))
    return "; ".join(parts)


def resolve_fullcar_params(params: Any) -> FullCarParams:
    """FullCarParams from None (defaults), a FullCarParams, a quarter-car Params (the same
    corner four times, default geometry) or a dict of FullCarParams fields.

    Parameters
    ----------
    params : FullCarParams, Params, dict or None
        What the caller gave.
    """
    if params is None:
        return FullCarParams()
    if isinstance(params, FullCarParams):
        return params
    if isinstance(params, Params):
        return FullCarParams.uniform(params)
    if isinstance(params, Mapping):
        # quarter-car parameters (and controllers' gains) apply to every corner
        own = {k: v for k, v in params.items() if k in FullCarParams.model_fields}
        corner = {k: v for k, v in params.items() if k not in own}
        clash = sorted(k for k in own if is_parameter(k) and k not in Params.model_fields)
        if clash:
            raise ParameterError(f"{clash[0]!r} is both a full-car field and a controller's "
                                 "gain: write the gain as controller.gain")
        if corner and all(is_parameter(k) for k in corner):
            return FullCarParams.uniform(make_params(corner)).replace(**own)
        return FullCarParams(**dict(params))
    raise TypeError(f"params for vehicle='full' must be a FullCarParams, a Params (every "
                    f"corner) or a dict of full-car fields (got {type(params).__name__})")
