"""Validated, immutable parameters of the quarter car, its filter and its controller.

Every field carries a unit and an evidence label (docs/model.md, "Evidence labels"):

- ``paper``: Table 2 of the paper, used as printed;
- ``corrected``: printed, but replaced (see ``docs/errata.md``);
- ``assumed``: not in the paper, chosen with the reasoning in the field's description;
- ``calibrated``: not in the paper, fitted by ``scripts/calibrate.py`` to the paper's claims.

Displacements are measured from static equilibrium, upward positive (docs/model.md).

Every way of building parameters (``Params(...)``, :meth:`Params.replace`,
:func:`make_params`, :func:`load_params`) goes through one validation and raises one
:class:`ParameterError`, a single line that names the field and its allowed range. Numbers
are strict: a bool or a string is never taken as a number. Each field's bounds are physically
sensible (wide enough for any road vehicle or laboratory rig) and keep every derived quantity
and the linearised loop finite, so a value such as ``Ch = 1e300`` or ``tau_v = 1e-300`` is
refused here rather than failing later for an unrelated-looking reason.
"""

from __future__ import annotations

import math
import numbers
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from ..infra.checks import MAX_MESSAGE, cut, did_you_mean, one_line, show, show_path
from .gains import GainError, check_gain, qualify
from .gains import default as gain_default

LABELS = ("paper", "corrected", "assumed", "calibrated")

MAX_ERRORS = 4
"""At most this many problems are listed in one message (then "and N more")."""
MAX_FILE_BYTES = 8 * 2**20
"""A parameter (or sweep spec) TOML file larger than this is refused up front."""


class ParameterError(ValueError):
    """A parameter set or file that cannot be used; the message names the field.

    The message is always one line of at most :data:`MAX_MESSAGE` characters, whatever the
    input (a 10 MB value or 700 000 unknown keys included).

    Parameters
    ----------
    message : object
        What is wrong; made one line of at most :data:`MAX_MESSAGE` characters.
    """

    def __init__(self, message: object = "") -> None:
        super().__init__(one_line(str(message), MAX_MESSAGE))





# --- strict numbers ---------------------------------------------------------------------------

def _kind(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "a bool"
    if isinstance(v, str):
        return "a string"
    return f"a {type(v).__name__}"


def strict_number(v: Any) -> float:
    """A real number as float; a bool, string or anything else is refused (never coerced)."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise PydanticCustomError("number_type", "must be a number, not {kind}", {"kind": _kind(v)})
    try:
        return float(v)
    except (OverflowError, ValueError, TypeError):
        raise PydanticCustomError("number_type", "must be a number in the range of a float") \
            from None


def optional_number(v: Any) -> float | None:
    return None if v is None else strict_number(v)


Num = Annotated[float, BeforeValidator(strict_number)]
OptNum = Annotated[float | None, BeforeValidator(optional_number)]


def _vector(v: Any, n: int, lo: float, hi: float, what: str) -> tuple[float, ...]:
    """n numbers in [lo, hi] from a list or tuple; the size is checked before any entry."""
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if not isinstance(v, (list, tuple)):
        raise PydanticCustomError("shape", "must be a list of {n} {what}, not {kind}",
                                  {"n": n, "what": what, "kind": _kind(v)})
    if len(v) != n:
        raise PydanticCustomError("shape", "must be a list of {n} {what} (got {m} entries)",
                                  {"n": n, "what": what, "m": len(v)})
    out = []
    for i, x in enumerate(v):
        ok = not isinstance(x, (bool, np.bool_)) and isinstance(x, numbers.Real)
        try:
            f = float(x) if ok else math.nan
        except (OverflowError, ValueError, TypeError):
            f = math.nan
        if not lo <= f <= hi:
            raise PydanticCustomError(
                "entry", "entry {i} must be a number in {rng}, not {got}",
                {"i": i + 1, "rng": f"[{lo:g}, {hi:g}]", "got": show(x, 40)})
        out.append(f)
    return tuple(out)


def _p(default: Any, unit: str, label: str, desc: str, **constraints: Any) -> Any:
    assert label in LABELS
    return Field(default, description=desc, json_schema_extra={"unit": unit, "label": label},
                 **constraints)


# Literature stand-in ranges for the RBF inputs zeta = (X1..X9) (eq. 22), in scaled units.
# Centres are spread uniformly over [-r, r] and every width equals r, so neighbouring nodes
# overlap at exp(-1/8) and every input in range excites at least two nodes.
DEFAULT_RBF_RANGE = (0.05, 0.5, 5.0, 1.0, 0.05, 0.05, 1.0, 0.01, 1.0)
RBF_BOUNDS = (1e-6, 1e6)
"""Allowed range of every RBF range, width and |centre| (scaled units): a width below 1e-6
would overflow 1 / b^2 in eq. 22."""

_FIELD_SHAPES = {"rbf_range": (9, "numbers"), "rbf_widths": (9, "numbers")}


class Params(BaseModel):
    """All model parameters. Immutable; build a changed copy with :meth:`replace`.

    Raises
    ------
    ParameterError
        A value out of its allowed range, of the wrong type (a bool or a string is never a
        number), an unknown name, or a broken relation between fields; the message names them.

    Examples
    --------
    >>> Params().replace(ms=320.0).ms
    320.0
    >>> Params().replace(ms=-1.0)
    Traceback (most recent call last):
    ...
    suspensionlab.model.params.ParameterError: ms: Input should be greater than or equal to 1; \
allowed range [1, 100000] (got -1.0)
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False,
                              validate_default=True)

    # Bounds: physically sensible for a road vehicle or a laboratory rig, and such that every
    # derived quantity (W, Xus, b2, b3, beta bounds) and the linearised loop stay finite.
    # --- quarter car (eqs. 1-4, Table 2) ---
    ms: Num = _p(290.0, "kg", "paper", "sprung (body) mass", ge=1, le=1e5)
    mu: Num = _p(59.0, "kg", "paper", "unsprung (wheel) mass", ge=0.1, le=1e4)
    Ks: Num = _p(16812.0, "N/m", "paper", "suspension spring stiffness", ge=0, le=1e8)
    Cs: Num = _p(1000.0, "N s/m", "paper", "suspension damping", ge=0, le=1e6)
    Kt: Num = _p(190000.0, "N/m", "paper", "tire stiffness", ge=1e3, le=1e9)
    Ct: Num = _p(800.0, "N s/m", "corrected",
                 "tire damping; Table 2 prints the unit N/m, a damper is N s/m", ge=0, le=1e5)
    g: Num = _p(9.81, "m/s^2", "assumed", "gravitational acceleration (standard value)",
                ge=0.1, le=100)
    # --- electrohydraulic actuator (eqs. 9-10) ---
    Ps: Num = _p(10.34e6, "Pa", "paper", "supply pressure", ge=1e5, le=1e9)
    beta_e: Num = _p(7.995e8, "Pa", "paper", "effective bulk modulus", ge=1e6, le=1e11)
    Cd: Num = _p(0.63, "-", "paper", "discharge coefficient", ge=0.01, le=1)
    Vt: Num = _p(135.4e-6, "m^3", "corrected",
                 "actuator volume; Table 2 prints 135.4e-13 (see errata E1)", ge=1e-12, le=1)
    Ap: Num = _p(3.35e-4, "m^2", "paper", "piston area", ge=1e-6, le=1)
    Ctp: Num = _p(9.047e-13, "m^5/(N s)", "paper", "leakage coefficient", ge=0, le=1e-9)
    rho: Num = _p(867.0, "kg/m^3", "paper", "oil density", ge=100, le=1e4)
    tau_v: Num = _p(0.01, "s", "paper", "servovalve time constant", ge=1e-4, le=10)
    Ku: Num = _p(3.0e-6, "m^2/mA", "assumed",
                 "plant valve gain, a value inside Table 2's uncertainty range", ge=1e-9,
                 le=1e-3)
    Ku_min: Num = _p(2.72e-6, "m^2/mA", "paper", "lower bound of the valve gain", ge=1e-9,
                     le=1e-3)
    Ku_max: Num = _p(3.33e-6, "m^2/mA", "paper", "upper bound of the valve gain", ge=1e-9,
                     le=1e-3)
    # --- actuator friction (eq. 5); not in Table 2 ---
    sigma_f: Num = _p(50.0, "N s/m", "assumed",
                      "viscous seal friction of the piston (order of hydraulic-cylinder "
                      "data sheets: tens to hundreds of N s/m)", ge=0, le=1e6)
    Fc0: Num = _p(20.0, "N", "assumed", "Coulomb friction of the piston seals", ge=0, le=1e5)
    Fs0: Num = _p(10.0, "N", "assumed", "static (stiction) friction excess over Coulomb",
                  ge=0, le=1e5)
    Csf: Num = _p(0.01, "m/s", "assumed", "Stribeck velocity", ge=1e-6, le=10)
    v_eps: Num = _p(5e-3, "m/s", "assumed",
                    "velocity scale of the smoothed sign tanh(v/v_eps) in eq. 5", ge=1e-6, le=1)
    dp_eps: Num = _p(1e4, "Pa", "assumed",
                     "pressure scale (0.1 % of Ps) that smooths sgn(dP) sqrt(|dP|) of eq. 9 "
                     "near dP = 0; metrics change < 1e-3 between 1e4 and 1e5 Pa",
                     ge=1, le=1e6)
    P_relief: OptNum = _p(None, "Pa", "assumed",
                          "cross-port relief cracking pressure; None: no relief valve",
                          ge=1e4, le=1e9)
    K_relief: Num = _p(1e-9, "m^3/(s Pa)", "assumed",
                       "relief-valve flow gain above its cracking pressure (1 L/s at 10 bar "
                       "over cracking)", ge=1e-15, le=1e-3)
    u_max_mA: OptNum = _p(None, "mA", "assumed",
                          "valve current saturation; None: unsaturated, as in the paper",
                          ge=1e-3, le=1e6)
    # --- road-holding and travel limits (eqs. 6-8) ---
    ST_C: Num = _p(-0.06, "m", "paper", "suspension contraction limit", lt=0, ge=-1)
    ST_E: Num = _p(0.08, "m", "paper", "suspension expansion limit", gt=0, le=1)
    # --- nonlinear control filter (eqs. 15-17) ---
    delta0: Num = _p(1.27, "1/s", "paper", "filter bandwidth in its dead band", gt=0, le=1e4)
    m1: Num = _p(0.02, "m", "paper", "psi scale below the dead band", ge=1e-4, le=1)
    m2: Num = _p(-0.0375, "m", "paper", "lower edge of the travel dead band", le=0, ge=-1)
    m3: Num = _p(0.035, "m", "paper", "upper edge of the travel dead band", ge=0, le=1)
    m4: Num = _p(0.045, "m", "paper", "psi scale above the dead band", ge=1e-4, le=1)
    n1: Num = _p(0.004, "m", "paper", "phi scale", ge=1e-5, le=1)
    n2: Num = _p(1e-5, "m", "paper", "phi offset", ge=-0.1, le=0.1)
    kappa_w: Num = _p(0.7, "-", "paper", "landing-tire activation ratio", ge=0.01, lt=1)
    kappa_st: Num = _p(3.5, "1/s", "calibrated",
                       "filter gain on psi(ST) (scripts/calibrate.py, docs/calibration.json)",
                       ge=0, le=1e4)
    kappa_Rh: Num = _p(2.0, "1/s", "calibrated",
                       "filter gain on phi(XL) (scripts/calibrate.py, docs/calibration.json)",
                       ge=0, le=1e4)
    # --- adaptive backstepping (eqs. 26-50) ---
    c1: Num = _p(200.0, "1/s", "paper", "backstepping gain, step 1", gt=0, le=1e6)
    c2: Num = _p(201.0, "1/s", "paper", "backstepping gain, step 2", gt=0, le=1e6)
    c3: Num = _p(203.0, "1/s", "paper", "backstepping gain, step 3", gt=0, le=1e6)
    c4: Num = _p(202.0, "1/s", "paper", "backstepping gain, step 4", gt=0, le=1e6)
    Gamma2: Num = _p(27.773, "-", "paper", "RBF adaptation gain, step 2", ge=0, le=1e6)
    Gamma3: Num = _p(88.33, "-", "paper", "RBF adaptation gain, step 3", ge=0, le=1e6)
    Gamma4: Num = _p(117.01, "-", "paper", "RBF adaptation gain, step 4", ge=0, le=1e6)
    sigma2: Num = _p(0.000108, "-", "paper", "sigma-modification, step 2", ge=0, le=1e3)
    sigma3: Num = _p(0.00095, "-", "paper", "sigma-modification, step 3", ge=0, le=1e3)
    sigma4: Num = _p(0.0097, "-", "paper", "sigma-modification, step 4", ge=0, le=1e3)
    mu_beta: Num = _p(1e-3, "-", "calibrated",
                      "adaptation gain of beta_hat (eq. 50); no claim depends on it",
                      ge=0, le=1e6)
    Ch: Num = _p(1e-6, "1/Pa", "paper", "pressure scaling X3 = Ch PL (X3 of order 1 for PL "
                 "of order 1/Ch)", ge=1e-10, le=1e-3)
    Cv: Num = _p(1e5, "1/m^2", "paper", "valve-area scaling X4 = Cv Av (X4 of order 1 for Av "
                 "of order 1/Cv)", ge=1e2, le=1e9)
    design_gains: Literal["nominal", "printed"] = _p(
        "nominal", "-", "corrected",
        "design model of eq. 19: 'nominal' uses the known input gains b2, b3; 'printed' the "
        "paper's unit gains (errata E14)")
    b3_scale: Num = _p(1.0, "-", "assumed",
                       "factor on the design pressure gain b3 of eq. 19 (1: as design_gains "
                       "gives it); below 1 the z3-z4 coupling b3 of eqs. 42-48 slows down, "
                       "which a sampled controller needs (docs/hardware.md)", ge=1e-6, le=1)
    rbf_range: tuple[float, float, float, float, float, float, float, float, float] = _p(
        DEFAULT_RBF_RANGE, "scaled", "assumed",
        "range of each RBF input X1..X9, each in [1e-6, 1e6]; centres uniform on [-r, r], "
        "widths r (eq. 22)")
    rbf_centers: tuple[tuple[float, ...], ...] | None = _p(
        None, "scaled", "assumed", "explicit 5x9 RBF centres, overriding rbf_range; each "
        "in [-1e6, 1e6]")
    rbf_widths: tuple[float, ...] | None = _p(
        None, "scaled", "assumed", "explicit 9 RBF widths, overriding rbf_range; each in "
        "[1e-6, 1e6]")
    # --- tire contact (eq. 2); a plant option for every system ---
    tire_contact: Literal["unilateral", "linear"] = _p(
        "unilateral", "-", "assumed",
        "'unilateral': the tire pushes but never pulls, contact force W + max(F_Dt, -W) >= 0 "
        "(errata E4); 'linear': F_Dt acts in full, the tire may pull (the model most peers "
        "use, and possibly the paper's own); with it, liftoff means Rh > 1")
    # --- baseline controllers (suspensionlab.controllers; not in the paper) ---
    c_sky: Num = _p(2500.0, "N s/m", "assumed",
                      "skyhook damping (skyhook, hybrid): about 0.6 of the body mode's critical "
                      "damping 2 sqrt(Ks ms) = 4416 N s/m", ge=0, le=1e6)
    c_gnd: Num = _p(1500.0, "N s/m", "assumed",
                      "groundhook damping (groundhook, hybrid): about 0.25 of the wheel mode's "
                      "critical damping 2 sqrt((Ks + Kt) mu) = 6970 N s/m", ge=0, le=1e6)
    k_p: Num = _p(3000.0, "1/s", "assumed",
                    "pressure-error decay rate of the force-tracking loop (Alleyne-Hedrick); "
                    "at 3000 1/s the skyhook force is tracked to 1.6 % r.m.s. on Case 1 (200: "
                    "150 %)",
                    gt=0, le=1e5)
    k_a: Num = _p(1000.0, "1/s", "assumed",
                    "spool-area error decay rate added to 1/tau_v by the force-tracking loop",
                    ge=0, le=1e5)
    # Bryson's weights are 1 / max^2: the lower bounds keep them finite
    lqr_accel_max: Num = _p(1.0, "m/s^2", "assumed",
                            "LQR (Bryson's rule): acceptable body acceleration", ge=1e-2,
                            le=1e3)
    lqr_travel_max: Num = _p(0.06, "m", "assumed",
                             "LQR (Bryson's rule): acceptable suspension travel (|ST_C|)",
                             ge=1e-4, le=10)
    lqr_tire_max: Num = _p(0.0172, "m", "assumed",
                           "LQR (Bryson's rule): acceptable tire deflection (Xus = W/Kt)",
                           ge=1e-5, le=10)
    lqr_u_ref_mA: Num = _p(40.0, "mA", "assumed",
                           "LQR (Bryson's rule): acceptable valve current", ge=1e-3, le=1e6)
    # H-infinity (controllers/hinf.py; also uses the lqr_* maxima as its constant weights)
    hinf_accel_hz: Num = _p(20.0, "Hz", "assumed",
                            "H-infinity: corner of the first-order low-pass weight on the body "
                            "acceleration (chosen on the arena's Cases 1, 2 and an ISO C road)",
                            ge=0.1, le=1e3)
    hinf_road_velocity: Num = _p(0.03, "m/s", "assumed",
                                 "H-infinity: road velocity of one unit of the disturbance "
                                 "input, its weight against sensor noise and uncertainty",
                                 ge=1e-4, le=10)
    hinf_noise: Num = _p(0.03, "-", "assumed",
                         "H-infinity: sensor noise as a fraction of each measurement's scale "
                         "(1 cm travel, 0.1 m/s body velocity, 10 bar PL)", ge=1e-4, le=10)
    hinf_flow_uncertainty: Num = _p(0.3, "-", "assumed",
                                    "H-infinity: relative valve-flow-gain uncertainty the "
                                    "design is robust to (eq. 9: the gain falls as PL rises)",
                                    ge=0, le=0.9)
    # --- the gains of registered controllers that declare their own (model/gains.py) ---
    gains: tuple[tuple[str, float], ...] = Field(
        (), description="overrides of registered controllers' own gains, as sorted "
        "(controller.gain, value) pairs; set them by name like any parameter")

    def __init__(self, /, **data: Any) -> None:
        refuse_unknown(data)
        try:
            super().__init__(**data)
        except ValidationError as err:
            raise ParameterError(format_validation_error(err)) from None

    @field_validator("gains", mode="before")
    @classmethod
    def _check_gains(cls, v: Any) -> Any:
        items = v.items() if isinstance(v, Mapping) else v
        if not isinstance(items, (list, tuple, type({}.items()))):
            raise PydanticCustomError("gains", "must be (controller.gain, value) pairs, not "
                                      "{kind}", {"kind": _kind(v)})
        out = {}
        for item in items:
            if not (isinstance(item, (list, tuple)) and len(item) == 2
                    and isinstance(item[0], str)):
                raise PydanticCustomError("gains", "must be (controller.gain, value) pairs "
                                          "(got {got})", {"got": show(item, 40)})
            try:
                name = qualify(item[0])
                if name is None:
                    raise GainError(f"unknown gain {item[0]!r}")
                out[name] = check_gain(name, item[1])
            except GainError as exc:
                raise PydanticCustomError("gains", "{msg}", {"msg": str(exc)}) from None
        return tuple(sorted(out.items()))

    @field_validator("rbf_range", "rbf_widths", mode="before")
    @classmethod
    def _check_vector(cls, v: Any, info: Any) -> Any:
        if v is None and info.field_name == "rbf_widths":
            return None
        n, what = _FIELD_SHAPES[info.field_name]
        return _vector(v, n, *RBF_BOUNDS, what)

    @field_validator("rbf_centers", mode="before")
    @classmethod
    def _check_centers(cls, v: Any) -> Any:
        if v is None:
            return None
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if not isinstance(v, (list, tuple)) or len(v) != 5:
            got = f"{len(v)} rows" if isinstance(v, (list, tuple)) else _kind(v)
            raise PydanticCustomError("shape", "must be 5 rows (nodes) of 9 values (inputs), "
                                      "not {got}", {"got": got})
        rows = []
        for j, row in enumerate(v):
            try:
                rows.append(_vector(row, 9, -RBF_BOUNDS[1], RBF_BOUNDS[1], "values (inputs)"))
            except PydanticCustomError as err:
                raise PydanticCustomError("shape", "row {j}: {msg}",
                                          {"j": j + 1, "msg": err.message()}) from None
        return tuple(rows)

    @model_validator(mode="after")
    def _check_relations(self) -> Params:
        if not self.Ku_min <= self.Ku_max:
            raise ValueError(f"Ku_min ({self.Ku_min}) must be <= Ku_max ({self.Ku_max})")
        if not self.ST_C < self.m2 <= 0 <= self.m3 < self.ST_E:
            raise ValueError("filter dead band must satisfy ST_C < m2 <= 0 <= m3 < ST_E "
                             f"(got ST_C={self.ST_C}, m2={self.m2}, m3={self.m3}, "
                             f"ST_E={self.ST_E})")
        return self

    # --- derived quantities ---
    @property
    def W(self) -> float:
        """Static tire load W = (ms + mu) g, N (eq. 6)."""
        return (self.ms + self.mu) * self.g

    @property
    def Xus(self) -> float:
        """Static tire deflection Xus = W / Kt, m (section 3.3)."""
        return self.W / self.Kt

    @property
    def beta_bounds(self) -> tuple[float, float]:
        """[beta_min, beta_max] = Cv [Ku_min, Ku_max] / tau_v (eqs. 20, 50, corrected)."""
        return self.Cv * self.Ku_min / self.tau_v, self.Cv * self.Ku_max / self.tau_v

    @property
    def b2(self) -> float:
        """Input gain of X3 in dX2 (design model, errata E14): Ap / (ms Ch)."""
        return 1.0 if self.design_gains == "printed" else self.Ap / (self.ms * self.Ch)

    @property
    def b3(self) -> float:
        """Input gain of X4 in dX3 at PL = 0: 2 beta_e Cd sqrt(Ps/rho) Ch / (Vt Cv), times
        ``b3_scale``."""
        if self.design_gains == "printed":
            return self.b3_scale
        # the nominal product in its original order (bit-identical runs at b3_scale = 1)
        return self.b3_scale * (2 * self.beta_e * self.Cd * math.sqrt(self.Ps / self.rho)
                                * self.Ch / (self.Vt * self.Cv))

    def value(self, name: str) -> Any:
        """The value of parameter ``name``: a field, or a registered controller's gain (bare
        or ``controller.gain``: its override here, else its default).

        Parameters
        ----------
        name : str
            A field of :class:`Params` (e.g. ``"kappa_Rh"``), or a gain as ``"k_p"`` (the one
            registered controller that has it) or ``"pressure_skyhook.k_p"``.

        Returns
        -------
        object
            The value, in the unit :class:`Params` or the gain set lists.

        Raises
        ------
        ParameterError
            An unknown name.
        """
        if name in type(self).model_fields:
            return getattr(self, name)
        try:
            q = qualify(name)
            if q is None:
                raise GainError(f"unknown parameter {name!r}")
            return dict(self.gains).get(q, gain_default(q))
        except GainError as exc:
            raise ParameterError(str(exc)) from None

    def replace(self, **changes: Any) -> Params:
        """A validated copy with some fields changed.

        Parameters
        ----------
        **changes
            Field name = new value (the field's unit, as :class:`Params` lists it); validated
            like ``Params(...)``.

        Raises
        ------
        ParameterError
            As :func:`make_params`: the same one-line message naming the field and range.
        """
        return make_params(changes, base=self)

    @classmethod
    def field_table(cls) -> list[dict[str, Any]]:
        """One row per field: name, default, unit, label, description, allowed range."""
        rows = []
        for name, f in cls.model_fields.items():
            if name == "gains":  # the controllers' own gains: their GainSet has the table
                continue
            extra = f.json_schema_extra or {}
            rows.append({"name": name, "default": f.default, "unit": extra.get("unit", ""),
                         "label": extra.get("label", ""), "description": f.description or "",
                         "range": allowed_range(name)})
        return rows

    def table(self) -> list[dict[str, Any]]:
        """The parameters in force: name, value, unit, evidence label (``overridden`` if the
        value differs from the default), description."""
        rows = []
        for row in self.field_table():
            value = getattr(self, row["name"])
            label = row["label"] if value == row["default"] else "overridden"
            rows.append({**row, "value": value, "label": label})
        return rows


def allowed_range(name: str) -> str:
    """The allowed range of a field, e.g. ``[1, 100000]``, from its constraints ("" if none)."""
    f = Params.model_fields.get(name)
    if f is None:
        return ""
    lo, lo_b, hi, hi_b, found = "-inf", "(", "inf", ")", False
    for m in f.metadata:
        for attr, side, br in (("gt", "lo", "("), ("ge", "lo", "["), ("lt", "hi", ")"),
                               ("le", "hi", "]")):
            v = getattr(m, attr, None)
            if v is not None:
                found = True
                if side == "lo":
                    lo, lo_b = f"{v:g}", br
                else:
                    hi, hi_b = f"{v:g}", br
    return f"{lo_b}{lo}, {hi}{hi_b}" if found else ""


def refuse_unknown(data: Mapping[Any, Any]) -> None:
    """Raise :class:`ParameterError` naming (a few of) the keys that are not parameters.

    Checked before validation so that a mapping of 700 000 unknown keys costs one pass, and
    the message lists at most :data:`MAX_ERRORS` of them."""
    fields = Params.model_fields
    unknown = [k for k in data if not (isinstance(k, str) and k in fields)]
    if not unknown:
        return
    unknown = [k for k in unknown if not (isinstance(k, str) and _is_gain(k))]
    if not unknown:
        return
    shown = []
    for k in unknown[:MAX_ERRORS]:
        shown.append(show(k, 60) + did_you_mean(k, fields))
    more = f" and {len(unknown) - MAX_ERRORS} more" if len(unknown) > MAX_ERRORS else ""
    s = "s" if len(unknown) > 1 else ""
    raise ParameterError(f"unknown parameter{s} {', '.join(shown)}{more} (see "
                         "`suspensionlab params` for the valid names)")


def format_validation_error(err: ValidationError) -> str:
    """One line naming each failed field (at most :data:`MAX_ERRORS`), its allowed range and
    a bounded echo of the value given."""
    lines = []
    errors = err.errors(include_url=False)
    for e in errors[:MAX_ERRORS]:
        loc = e["loc"]
        if not loc:  # a relation between fields: the message names them and their values
            lines.append(cut(e["msg"].removeprefix("Value error, "), 300))
            continue
        where = str(loc[0]) + "".join(f"[{x}]" for x in loc[1:] if isinstance(x, int))
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "gains":  # the message names the gain, its range and the value
            lines.append(cut(msg, 300))
            continue
        if e["type"] == "extra_forbidden":  # Params() guards this; kept for model_validate
            msg = "unknown parameter (see `suspensionlab params` for the valid names)"
        else:
            rng = allowed_range(str(loc[0]))
            if rng:
                msg += f"; allowed range {rng}"
        if e["type"] not in ("shape", "entry"):  # those messages say what was given
            msg += f" (got {show(e.get('input'))})"
        lines.append(cut(f"{where}: {msg}", 200))
    if len(errors) > MAX_ERRORS:
        lines.append(f"and {len(errors) - MAX_ERRORS} more")
    return "; ".join(lines)


def make_params(overrides: Mapping[str, Any] | None = None,
                base: Params | Mapping[str, Any] | None = None) -> Params:
    """Build a validated :class:`Params` from overrides; raise :class:`ParameterError`.

    Parameters
    ----------
    overrides : mapping of name to value, optional
        Values replacing those of ``base``. Numbers must be int or float (not bool, not str).
    base : Params or dict, optional
        The parameters changed (default: the defaults); a dict is overrides of the defaults.

    Raises
    ------
    ParameterError
        One line naming the field(s), the allowed range and the value given.
    TypeError
        ``base`` is neither a Params nor a dict.
    """
    if overrides is not None and not isinstance(overrides, Mapping):
        raise ParameterError("parameter overrides must be a dict of name: value "
                             f"(got {_kind(overrides)})")
    overrides = overrides or {}
    refuse_unknown(overrides)
    if isinstance(base, Mapping):  # a dict base: overrides of the defaults, validated first
        base = make_params(base)
    elif base is not None and not isinstance(getattr(type(base), "model_fields", None), dict):
        raise TypeError(f"base must be a Params or a dict of overrides (got {_kind(base)})")
    base = base or Params()
    fields = type(base).model_fields
    own = {k: v for k, v in overrides.items() if k not in fields}
    if not own and "gains" not in overrides:
        return type(base)(**{**base.model_dump(), **overrides})
    # a controller's own gain (model/gains.py): merged over the gains of base
    try:
        named = {qualify(k): v for k, v in own.items()}
    except GainError as exc:
        raise ParameterError(str(exc)) from None
    rest = {k: v for k, v in overrides.items() if k in fields}
    gains = {**dict(base.gains), **_qualified(rest.pop("gains", ())), **named}
    return type(base)(**{**base.model_dump(), **rest, "gains": gains})


def _qualified(gains: Any) -> dict[Any, Any]:
    """``gains=`` given to :func:`make_params` (a mapping or pairs) with its names qualified,
    to merge over the base's: an unknown or malformed entry is left for the field's check."""
    items = gains.items() if isinstance(gains, Mapping) else gains
    out = {}
    try:
        for k, v in items:
            q = qualify(k) if isinstance(k, str) else None
            out[q or k] = v
    except GainError as exc:
        raise ParameterError(str(exc)) from None
    except (TypeError, ValueError):
        raise ParameterError(f"gains: must be (controller.gain, value) pairs (got "
                             f"{show(gains, 60)})") from None
    return out


def is_parameter(name: object) -> bool:
    """Whether ``name`` can be set like a parameter: a field of :class:`Params`, or a gain of
    a registered controller (bare or ``controller.gain``)."""
    return isinstance(name, str) and (name in Params.model_fields or _is_gain(name))


def _is_gain(name: str) -> bool:
    """Whether ``name`` is a gain of a registered controller (an ambiguous bare name counts:
    :func:`make_params` then says which controllers have it)."""
    try:
        return qualify(name) is not None
    except GainError:
        return True


def read_toml(path: Path, error: type[ValueError], what: str,
              max_bytes: int = MAX_FILE_BYTES) -> dict[str, Any]:
    """A TOML file as a dict; anything that stops it being read raises ``error`` naming it.

    Missing, a folder, unreadable, larger than ``max_bytes``, not UTF-8 (a UTF-8 byte-order
    mark is accepted), not TOML, or nested too deeply to parse: each is one line.
    """
    name = show_path(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise error(f"{what} not found: {name}") from None
    except IsADirectoryError:
        raise error(f"{name}: is a folder, not a {what}") from None
    except OSError as exc:
        raise error(f"{name}: cannot read the {what} ({exc.strerror or exc})") from None
    if len(raw) > max_bytes:
        raise error(f"{name}: larger than {max_bytes} bytes; a {what} is a short text file")
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise error(f"{name}: the {what} is UTF-16 text; save it as UTF-8")
    try:
        text = raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise error(f"{name}: not UTF-8 text (byte 0x{raw[exc.start]:02x} on line {line}); "
                    f"a {what} is a UTF-8 TOML file") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise error(f"{name}: not valid TOML: {one_line(str(err), 200)}") from None
    except RecursionError:
        raise error(f"{name}: nested too deeply to be a {what}") from None


def load_params(path: str | os.PathLike[str], base: Params | None = None) -> Params:
    """Read overrides from a TOML file: top-level keys or a ``[params]`` table.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file (at most :data:`MAX_FILE_BYTES`).
    base : Params, optional
        The parameters the file's values override (default: the defaults).

    Raises
    ------
    ParameterError
        The file cannot be read or parsed, or holds a bad value; the message names the file
        and the field.
    """
    if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
        raise ParameterError(f"a parameter file must be a path (got {_kind(path)})")
    path = Path(path)
    data = read_toml(path, ParameterError, "parameter file")
    if "params" in data:
        if set(data) != {"params"}:
            raise ParameterError(f"{show_path(path)}: put every key under [params] or none")
        data = data["params"]
        if not isinstance(data, dict):
            raise ParameterError(f"{show_path(path)}: params must be a table [params] of "
                                 f"name = value (got {_kind(data)})")
    try:
        return make_params(data, base)
    except ParameterError as err:
        raise ParameterError(f"{show_path(path)}: {err}") from None
