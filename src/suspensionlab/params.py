"""Validated, immutable parameters of the quarter car, its filter and its controller.

Every field carries a unit and an evidence label (MODEL.md, "Evidence labels"):

- ``paper``: Table 2 of the paper, used as printed;
- ``corrected``: printed, but replaced (see ``docs/errata.md``);
- ``assumed``: not in the paper, chosen with the reasoning in the field's description;
- ``calibrated``: not in the paper, fitted by ``scripts/calibrate.py`` to the paper's claims.

Displacements are measured from static equilibrium, upward positive (MODEL.md).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

LABELS = ("paper", "corrected", "assumed", "calibrated")


def _p(default: Any, unit: str, label: str, desc: str, **constraints: Any) -> Any:
    assert label in LABELS
    return Field(default, description=desc, json_schema_extra={"unit": unit, "label": label},
                 **constraints)


# Literature stand-in ranges for the RBF inputs zeta = (X1..X9) (eq. 22), in scaled units.
# Centres are spread uniformly over [-r, r] and every width equals r, so neighbouring nodes
# overlap at exp(-1/8) and every input in range excites at least two nodes.
DEFAULT_RBF_RANGE = (0.05, 0.5, 5.0, 1.0, 0.05, 0.05, 1.0, 0.01, 1.0)


class Params(BaseModel):
    """All model parameters. Immutable; build a changed copy with :meth:`replace`."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False,
                              validate_default=True)

    # --- quarter car (eqs. 1-4, Table 2) ---
    ms: float = _p(290.0, "kg", "paper", "sprung (body) mass", gt=0, le=1e5)
    mu: float = _p(59.0, "kg", "paper", "unsprung (wheel) mass", gt=0, le=1e4)
    Ks: float = _p(16812.0, "N/m", "paper", "suspension spring stiffness", ge=0, le=1e8)
    Cs: float = _p(1000.0, "N s/m", "paper", "suspension damping", ge=0, le=1e7)
    Kt: float = _p(190000.0, "N/m", "paper", "tire stiffness", gt=0, le=1e9)
    Ct: float = _p(800.0, "N s/m", "corrected",
                   "tire damping; Table 2 prints the unit N/m, a damper is N s/m", ge=0, le=1e7)
    g: float = _p(9.81, "m/s^2", "assumed", "gravitational acceleration (standard value)",
                  gt=0, le=100)
    # --- electrohydraulic actuator (eqs. 9-10) ---
    Ps: float = _p(10.34e6, "Pa", "paper", "supply pressure", gt=0, le=1e9)
    beta_e: float = _p(7.995e8, "Pa", "paper", "effective bulk modulus", gt=0, le=1e11)
    Cd: float = _p(0.63, "-", "paper", "discharge coefficient", gt=0, le=1)
    Vt: float = _p(135.4e-6, "m^3", "corrected",
                   "actuator volume; Table 2 prints 135.4e-13 (see errata E1)", gt=0, le=1)
    Ap: float = _p(3.35e-4, "m^2", "paper", "piston area", gt=0, le=1)
    Ctp: float = _p(9.047e-13, "m^5/(N s)", "paper", "leakage coefficient", ge=0, le=1e-6)
    rho: float = _p(867.0, "kg/m^3", "paper", "oil density", gt=0, le=1e4)
    tau_v: float = _p(0.01, "s", "paper", "servovalve time constant", gt=0, le=10)
    Ku: float = _p(3.0e-6, "m^2/mA", "assumed",
                   "plant valve gain, a value inside Table 2's uncertainty range", gt=0, le=1e-3)
    Ku_min: float = _p(2.72e-6, "m^2/mA", "paper", "lower bound of the valve gain", gt=0)
    Ku_max: float = _p(3.33e-6, "m^2/mA", "paper", "upper bound of the valve gain", gt=0)
    # --- actuator friction (eq. 5); not in Table 2 ---
    sigma_f: float = _p(50.0, "N s/m", "assumed",
                        "viscous seal friction of the piston (order of hydraulic-cylinder "
                        "data sheets: tens to hundreds of N s/m)", ge=0, le=1e6)
    Fc0: float = _p(20.0, "N", "assumed", "Coulomb friction of the piston seals", ge=0, le=1e5)
    Fs0: float = _p(10.0, "N", "assumed", "static (stiction) friction excess over Coulomb",
                    ge=0, le=1e5)
    Csf: float = _p(0.01, "m/s", "assumed", "Stribeck velocity", gt=0, le=10)
    v_eps: float = _p(5e-3, "m/s", "assumed",
                      "velocity scale of the smoothed sign tanh(v/v_eps) in eq. 5", gt=0, le=1)
    dp_eps: float = _p(1e4, "Pa", "assumed",
                       "pressure scale (0.1 % of Ps) that smooths sgn(dP) sqrt(|dP|) of eq. 9 "
                       "near dP = 0; metrics change < 1e-3 between 1e4 and 1e5 Pa",
                       gt=0, le=1e6)
    P_relief: float | None = _p(None, "Pa", "assumed",
                                "cross-port relief cracking pressure; None: no relief valve",
                                gt=0)
    K_relief: float = _p(1e-9, "m^3/(s Pa)", "assumed",
                         "relief-valve flow gain above its cracking pressure (1 L/s at 10 bar "
                         "over cracking)", gt=0, le=1e-3)
    u_max_mA: float | None = _p(None, "mA", "assumed",
                                "valve current saturation; None: unsaturated, as in the paper",
                                gt=0)
    # --- road-holding and travel limits (eqs. 6-8) ---
    ST_C: float = _p(-0.06, "m", "paper", "suspension contraction limit", lt=0, ge=-10)
    ST_E: float = _p(0.08, "m", "paper", "suspension expansion limit", gt=0, le=10)
    # --- nonlinear control filter (eqs. 15-17) ---
    delta0: float = _p(1.27, "1/s", "paper", "filter bandwidth in its dead band", gt=0, le=1e4)
    m1: float = _p(0.02, "m", "paper", "psi scale below the dead band", gt=0, le=10)
    m2: float = _p(-0.0375, "m", "paper", "lower edge of the travel dead band", le=0, ge=-10)
    m3: float = _p(0.035, "m", "paper", "upper edge of the travel dead band", ge=0, le=10)
    m4: float = _p(0.045, "m", "paper", "psi scale above the dead band", gt=0, le=10)
    n1: float = _p(0.004, "m", "paper", "phi scale", gt=0, le=10)
    n2: float = _p(1e-5, "m", "paper", "phi offset", ge=-10, le=10)
    kappa_w: float = _p(0.7, "-", "paper", "landing-tire activation ratio", gt=0, lt=1)
    kappa_st: float = _p(3.5, "1/s", "calibrated",
                         "filter gain on psi(ST) (scripts/calibrate.py, docs/calibration.json)",
                         ge=0, le=1e4)
    kappa_Rh: float = _p(2.0, "1/s", "calibrated",
                         "filter gain on phi(XL) (scripts/calibrate.py, docs/calibration.json)",
                         ge=0, le=1e4)
    # --- adaptive backstepping (eqs. 26-50) ---
    c1: float = _p(200.0, "1/s", "paper", "backstepping gain, step 1", gt=0, le=1e6)
    c2: float = _p(201.0, "1/s", "paper", "backstepping gain, step 2", gt=0, le=1e6)
    c3: float = _p(203.0, "1/s", "paper", "backstepping gain, step 3", gt=0, le=1e6)
    c4: float = _p(202.0, "1/s", "paper", "backstepping gain, step 4", gt=0, le=1e6)
    Gamma2: float = _p(27.773, "-", "paper", "RBF adaptation gain, step 2", ge=0, le=1e9)
    Gamma3: float = _p(88.33, "-", "paper", "RBF adaptation gain, step 3", ge=0, le=1e9)
    Gamma4: float = _p(117.01, "-", "paper", "RBF adaptation gain, step 4", ge=0, le=1e9)
    sigma2: float = _p(0.000108, "-", "paper", "sigma-modification, step 2", ge=0, le=1e6)
    sigma3: float = _p(0.00095, "-", "paper", "sigma-modification, step 3", ge=0, le=1e6)
    sigma4: float = _p(0.0097, "-", "paper", "sigma-modification, step 4", ge=0, le=1e6)
    mu_beta: float = _p(1e-3, "-", "calibrated",
                        "adaptation gain of beta_hat (eq. 50); no claim depends on it",
                        ge=0, le=1e9)
    Ch: float = _p(1e-6, "1/Pa", "paper", "pressure scaling X3 = Ch PL", gt=0)
    Cv: float = _p(1e5, "1/m^2", "paper", "valve-area scaling X4 = Cv Av", gt=0)
    design_gains: Literal["nominal", "printed"] = _p(
        "nominal", "-", "corrected",
        "design model of eq. 19: 'nominal' uses the known input gains b2, b3; 'printed' the "
        "paper's unit gains (errata E14)")
    rbf_range: tuple[float, float, float, float, float, float, float, float, float] = _p(
        DEFAULT_RBF_RANGE, "scaled", "assumed",
        "range of each RBF input X1..X9; centres uniform on [-r, r], widths r (eq. 22)")
    rbf_centers: tuple[tuple[float, ...], ...] | None = _p(
        None, "scaled", "assumed", "explicit 5x9 RBF centres, overriding rbf_range")
    rbf_widths: tuple[float, ...] | None = _p(
        None, "scaled", "assumed", "explicit 9 RBF widths, overriding rbf_range")

    @model_validator(mode="after")
    def _check_relations(self) -> Params:
        if not self.Ku_min <= self.Ku_max:
            raise ValueError(f"Ku_min ({self.Ku_min}) must be <= Ku_max ({self.Ku_max})")
        if not self.ST_C < self.m2 <= 0 <= self.m3 < self.ST_E:
            raise ValueError("filter dead band must satisfy ST_C < m2 <= 0 <= m3 < ST_E "
                             f"(got ST_C={self.ST_C}, m2={self.m2}, m3={self.m3}, "
                             f"ST_E={self.ST_E})")
        if any(r <= 0 or not math.isfinite(r) for r in self.rbf_range):
            raise ValueError("rbf_range: every entry must be a finite number > 0")
        if self.rbf_centers is not None:
            if len(self.rbf_centers) != 5 or any(len(r) != 9 for r in self.rbf_centers):
                raise ValueError("rbf_centers must be 5 rows (nodes) of 9 values (inputs)")
        if self.rbf_widths is not None:
            if len(self.rbf_widths) != 9 or any(w <= 0 for w in self.rbf_widths):
                raise ValueError("rbf_widths must be 9 values, each > 0")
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
        """Input gain of X4 in dX3 at PL = 0: 2 beta_e Cd sqrt(Ps/rho) Ch / (Vt Cv)."""
        if self.design_gains == "printed":
            return 1.0
        return 2 * self.beta_e * self.Cd * math.sqrt(self.Ps / self.rho) * self.Ch / (
            self.Vt * self.Cv)

    def replace(self, **changes: Any) -> Params:
        """A validated copy with some fields changed."""
        return type(self).model_validate({**self.model_dump(), **changes})

    @classmethod
    def field_table(cls) -> list[dict[str, Any]]:
        """One row per field: name, default, unit, label, description."""
        rows = []
        for name, f in cls.model_fields.items():
            extra = f.json_schema_extra or {}
            rows.append({"name": name, "default": f.default, "unit": extra.get("unit", ""),
                         "label": extra.get("label", ""), "description": f.description or ""})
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


class ParameterError(ValueError):
    """A parameter set or file that cannot be used; the message names the field."""


def allowed_range(name: str) -> str:
    """The allowed range of a field, e.g. ``(0, 1e+05]``, from its constraints."""
    f = Params.model_fields.get(name)
    if f is None:
        return ""
    lo, lo_b, hi, hi_b = "-inf", "(", "inf", ")"
    for m in f.metadata:
        for attr, side, br in (("gt", "lo", "("), ("ge", "lo", "["), ("lt", "hi", ")"),
                               ("le", "hi", "]")):
            v = getattr(m, attr, None)
            if v is not None:
                if side == "lo":
                    lo, lo_b = f"{v:g}", br
                else:
                    hi, hi_b = f"{v:g}", br
    return f"{lo_b}{lo}, {hi}{hi_b}"


def format_validation_error(err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        loc = ".".join(str(x) for x in e["loc"]) or "(parameters)"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown parameter (see `suspensionlab params` for the valid names)"
        else:
            rng = allowed_range(str(e["loc"][0])) if e["loc"] else ""
            if rng:
                msg += f"; allowed range {rng}"
        lines.append(f"{loc}: {msg} (got {e.get('input')!r})")
    return "; ".join(lines)


def make_params(overrides: dict[str, Any] | None = None, base: Params | None = None) -> Params:
    """Build a validated :class:`Params` from overrides; raise :class:`ParameterError`."""
    data = (base or Params()).model_dump()
    data.update(overrides or {})
    try:
        return Params.model_validate(data)
    except ValidationError as err:
        raise ParameterError(format_validation_error(err)) from None


def read_toml(path: Path, error: type[ValueError], what: str) -> dict[str, Any]:
    """A TOML file as a dict; a missing or malformed file raises ``error`` naming it."""
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise error(f"{what} not found: {path}") from None
    except tomllib.TOMLDecodeError as err:
        raise error(f"{path}: not valid TOML: {err}") from None


def load_params(path: str | Path, base: Params | None = None) -> Params:
    """Read overrides from a TOML file: top-level keys or a ``[params]`` table."""
    path = Path(path)
    data = read_toml(path, ParameterError, "parameter file")
    if "params" in data:
        if set(data) != {"params"}:
            raise ParameterError(f"{path}: put every key under [params] or none")
        data = data["params"]
    try:
        return make_params(data, base)
    except ParameterError as err:
        raise ParameterError(f"{path}: {err}") from None
