"""The TOML spec of ``suspensionlab tune`` (docs/tune.md is the reference).

::

    [study]
    name = "nac-1kHz"          # letters, digits, . _ -
    controller = "nac"         # any of suspensionlab.controllers.CONTROLLERS
    trials = 400               # finished trials wanted (a rerun continues up to this)
    sampler = "nsga2"          # or "tpe"
    population = 40            # NSGA-II population (nsga2 only; default 50)
    seed = 0

    [parameters.c1]            # one table per tuned Params field
    low = 1.0
    high = 400.0
    log = true

    [roads]
    specs = ["case1", "case3", "iso:C@20:len=100"]   # suspensionlab.road.events road specs
    seeds = [0, 1]             # ISO roads run once per seed; the others with seeds[0]
    no_liftoff = ["case1", "case3"]                   # default: case1, case3, case4 given
    [roads.t_end]              # s, per road; default the arena's (3 s, length / speed, ...)
    case1 = 3.0

    [hardware]                 # suspensionlab.hardware.Hardware fields
    profile = "ecu"            # optional: start from Hardware.ecu(rate_hz)
    rate_hz = 1000.0
    u_max_mA = "rated"         # or a number, or "unlimited"
    preview_m = 5.0            # optional: the road preview sensor (docs/predictive.md), m;
    preview_speed_mps = 20.0   # 0.25 s ahead at 20 m/s (at most PV_MAX samples)

    [objectives]
    keys = ["aw_rms", "tire_load_rms", "travel_use"]   # arena score keys
    roads = ["iso:C@20:len=100"]                       # default: the ISO roads

    [constraints]              # every one on by default
    current = true             # peak sampled current <= current_limit_mA
    current_limit_mA = "rated" # or a number
    current_of = "applied"     # the current the valve received, or "commanded" (before the
                               # hardware's limit: with u_max_mA = the rating, "applied" is
                               # always met, "commanded" keeps the controller off the limit)
    pl = true                  # max |PL| / Ps < 1
    travel = true              # travel use < 1 (inside ST_C and ST_E)
    liftoff = true             # no time in the air on roads.no_liftoff
    limit_cycle = true         # metrics.detect_limit_cycle on the valve current

    [uncertainty]              # optional: score each trial on uncertain true plants too
    roads = ["case1", "case2", "case3", "case4"]   # what each corner runs (default: all)
    objectives = "nominal"     # or "worst" / "mean" over the plants that run objective roads
    [[uncertainty.corners]]    # one true plant: factors on the trial's nominal values
    name = "stiff-light"
    Ku = "max"                 # a factor, or "min" / "max": Ku_min / Ku_max
    beta_e = 1.2
    Ps = 1.1
    ms = 0.85
    friction = 0.0             # x Fc0, Fs0 and sigma_f (eq. 5)

Every value is checked before any work starts (the size of the work too: at most
:data:`MAX_SIMULATED_S` simulated seconds and :data:`MAX_SAMPLES` controller samples); an
error is one line naming the key
(``spec.parameters.c1.low: must be > 0 for a log range``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ...controllers import CONTROLLERS
from ...controllers.registry import require_available
from ...hardware import PROFILES, Hardware
from ...hardware.preview import pack_preview
from ...infra.checks import SpecError, did_you_mean, show, show_path
from ...model.gains import GainError, owner_of, qualify, running
from ...model.params import ParameterError, Params, is_parameter, read_toml
from ...model.valve import rated_current_mA
from ...road.events import parse_road_spec
from ...scoring.scores import SCORE_KEYS

#: Trials one study may ask for.
MAX_TRIALS = 100_000
#: Simulated seconds per study (trials x roads x seeds x t_end): about 10 core-days at 1 kHz.
MAX_SIMULATED_S = 2e7
#: Controller samples per study (simulated seconds x rate_hz): about 40 us each at 1 kHz
#: with the plant's integration between samples, so about 10 core-days too.
MAX_SAMPLES = 2e10
#: Longest run of one road, s (as the arena).
MAX_T_END = 600.0
#: Shortest run, s: the MTVV of the scores is a 1-s running r.m.s. (ISO 2631-1, 6.3.3).
MIN_T_END = 1.0
DEFAULT_OBJECTIVES = ("aw_rms", "tire_load_rms", "travel_use")
#: Scores taken relative to the passive suspension on the same road and seed (the others are
#: zero for the passive car: current, pressure, power, time in the air; they stay absolute).
RATIO_KEYS = ("aw_rms", "vdv", "mtvv", "crest_factor", "rms_accel", "tire_load_rms",
              "st_peak", "st_rms", "travel_use")
CONSTRAINTS = ("current", "pl", "travel", "liftoff", "limit_cycle")
#: The roads on which the paper claims zero liftoff (Cases 1, 3 and 4).
LIFTOFF_CASES = ("case1", "case3", "case4")
#: The fields of the true plant a corner of ``[uncertainty]`` changes (as the robustness study).
PLANT_FIELDS = ("ms", "Ku", "beta_e", "Ps", "Fc0", "Fs0", "sigma_f")
#: The only Params field a spec may not tune: the valve current limit is [hardware] u_max_mA.
NOT_TUNABLE = ("u_max_mA",)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class StudySection(_Strict):
    """The ``[study]`` table.

    Parameters
    ----------
    name : str
        The study's name (letters, digits, ``.``, ``_``, ``-``).
    controller : str
        A controller of :data:`suspensionlab.controllers.CONTROLLERS`.
    trials : int
        Finished trials wanted (a rerun continues up to this).
    sampler : {"nsga2", "tpe"}
        Optuna's sampler.
    population : int, optional
        NSGA-II population (nsga2 only; default 50).
    seed : int
        The sampler's seed.
    """
    name: str = Field(min_length=1, max_length=80, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")
    controller: str
    trials: int = Field(ge=1, le=MAX_TRIALS)
    sampler: Literal["nsga2", "tpe"] = "nsga2"
    population: int | None = Field(None, ge=2, le=10_000)
    seed: int = Field(0, ge=0, le=2**32 - 1)


class ParamRange(_Strict):
    """One ``[parameters.NAME]`` table: the range of a tuned field.

    Parameters
    ----------
    low, high : float
        The range of a tuned :class:`~suspensionlab.model.params.Params` field, in its unit.
    log : bool
        Sample on a log scale (then low > 0).
    """
    low: float
    high: float
    log: bool = False


class RoadsSection(_Strict):
    """The ``[roads]`` table.

    Parameters
    ----------
    specs : list of str
        Road specs (:func:`suspensionlab.road.parse_road_spec`), 1 to 50.
    seeds : list of int
        ISO roads run once per seed; the others with ``seeds[0]``.
    t_end : dict of str to float
        Run length per road, s (default: the arena's).
    no_liftoff : list of str, optional
        The roads the ``liftoff`` constraint applies to.
    """
    specs: list[str] = Field(min_length=1, max_length=50)
    seeds: list[int] = Field(default_factory=lambda: [0], min_length=1, max_length=100)
    t_end: dict[str, float] = Field(default_factory=dict)
    no_liftoff: list[str] | None = None


class ObjectivesSection(_Strict):
    """The ``[objectives]`` table.

    Parameters
    ----------
    keys : list of str
        Score keys minimised (:data:`~suspensionlab.scoring.scores.SCORE_KEYS`).
    roads : list of str, optional
        The roads they are averaged over (default: the ISO roads).
    """
    keys: list[str] = Field(default_factory=lambda: list(DEFAULT_OBJECTIVES), min_length=1,
                            max_length=len(SCORE_KEYS))
    roads: list[str] | None = None


class ConstraintsSection(_Strict):
    """The ``[constraints]`` table (every constraint on by default; a value <= 0 is met).

    Parameters
    ----------
    current : bool
        Peak sampled current <= ``current_limit_mA``.
    current_limit_mA : float or "rated"
        The limit, mA ("rated": the valve's rated current).
    current_of : {"applied", "commanded"}
        The current the valve received, or the command before the hardware's limit.
    pl : bool
        max |PL| / Ps < 1.
    travel : bool
        Travel use < 1 (inside ST_C and ST_E).
    liftoff : bool
        No time in the air on ``roads.no_liftoff``.
    limit_cycle : bool
        No limit cycle of the valve current (``metrics.detect_limit_cycle``).
    """
    current: bool = True
    # a limit <= 0 would make every trial infeasible (or divide by zero): refused
    current_limit_mA: Annotated[float, Field(gt=0, le=1e6)] | Literal["rated"] = "rated"
    current_of: Literal["applied", "commanded"] = "applied"
    pl: bool = True
    travel: bool = True
    liftoff: bool = True
    limit_cycle: bool = True


class Corner(_Strict):
    """One ``[[uncertainty.corners]]`` table: a true plant the trial's design also runs on.

    Each value scales the trial's own (nominal) value, as the ranges of
    :mod:`suspensionlab.studies.robustness` do (ms x [0.85, 1.15], Ku on [Ku_min, Ku_max],
    beta_e x [0.8, 1.2], Ps x [0.9, 1.1], friction x [0, 3]); a factor outside them is allowed
    (a wider study), a plant that is not a valid :class:`Params` is refused.

    Parameters
    ----------
    name : str
        The plant's name in the runs and the reasons (letters, digits, ``._-``; not
        "nominal").
    ms : float
        Factor on the body mass (> 0).
    Ku : float or {"min", "max"}
        Factor on the valve gain (> 0), or ``"min"`` / ``"max"``: ``Ku_min`` / ``Ku_max``.
    beta_e : float
        Factor on the bulk modulus (> 0).
    Ps : float
        Factor on the supply pressure (> 0).
    friction : float
        Factor on the three friction terms ``Fc0``, ``Fs0``, ``sigma_f`` of eq. 5 (>= 0).
    """
    name: str = Field(min_length=1, max_length=40, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")
    ms: float = Field(1.0, gt=0, le=10)
    Ku: float | Literal["min", "max"] = 1.0
    beta_e: float = Field(1.0, gt=0, le=10)
    Ps: float = Field(1.0, gt=0, le=10)
    friction: float = Field(1.0, ge=0, le=100)

    def plant(self, prm: Params) -> Params:
        """The true plant of this corner around the nominal ``prm``.

        Parameters
        ----------
        prm : Params
            The trial's parameters (the design, and the nominal plant).
        """
        ku = (prm.Ku_min if self.Ku == "min" else prm.Ku_max if self.Ku == "max"
              else prm.Ku * self.Ku)
        k = self.friction
        return prm.replace(ms=prm.ms * self.ms, Ku=ku, beta_e=prm.beta_e * self.beta_e,
                           Ps=prm.Ps * self.Ps, Fc0=prm.Fc0 * k, Fs0=prm.Fs0 * k,
                           sigma_f=prm.sigma_f * k)


class UncertaintySection(_Strict):
    """The ``[uncertainty]`` table: the trial's design run on true plants besides the nominal.

    Parameters
    ----------
    corners : list of Corner
        The true plants (1 to 64), each run on ``roads`` with the trial's design
        (``simulate_sampled(params=design, plant_params=corner)``).
    roads : list of str, optional
        The roads every corner runs (default: every road of ``[roads]``).
    objectives : {"nominal", "worst", "mean"}
        The objectives: the nominal plant's; or the worst (largest) or the mean over the
        nominal plant and the corners that run every objective road. Constraints are always
        taken over every plant.
    """
    corners: list[Corner] = Field(min_length=1, max_length=64)
    roads: list[str] | None = None
    objectives: Literal["nominal", "worst", "mean"] = "nominal"


class TuneSpec(_Strict):
    """A validated tuning spec (module docstring); build it with :func:`load_spec`.

    Parameters
    ----------
    study : StudySection
        The ``[study]`` table.
    parameters : dict of str to ParamRange
        The tuned fields (``[parameters.NAME]``), 1 to 60.
    roads : RoadsSection
        The ``[roads]`` table.
    hardware : dict
        The ``[hardware]`` table: :class:`~suspensionlab.hardware.Hardware` fields, and an
        optional ``profile``.
    objectives : ObjectivesSection
        The ``[objectives]`` table.
    constraints : ConstraintsSection
        The ``[constraints]`` table.
    uncertainty : UncertaintySection, optional
        The ``[uncertainty]`` table: true plants the design also runs on (default: none).
    """

    study: StudySection
    parameters: dict[str, ParamRange] = Field(min_length=1, max_length=60)
    roads: RoadsSection
    hardware: dict[str, Any] = Field(default_factory=dict)
    objectives: ObjectivesSection = Field(default_factory=ObjectivesSection)
    constraints: ConstraintsSection = Field(default_factory=ConstraintsSection)
    uncertainty: UncertaintySection | None = None

    # --- derived (filled by check_spec; not part of the spec's identity) -----------------
    @property
    def objective_keys(self) -> list[str]:
        return list(self.objectives.keys)

    @property
    def objective_roads(self) -> list[str]:
        if self.objectives.roads is not None:
            return list(self.objectives.roads)
        iso = [r for r in self.roads.specs if _parse(r).kind == "iso"]
        return iso or list(self.roads.specs)

    @property
    def no_liftoff_roads(self) -> list[str]:
        if self.roads.no_liftoff is not None:
            return list(self.roads.no_liftoff)
        cases = {_parse(r).text.lower(): r for r in self.roads.specs}
        return [cases[c] for c in LIFTOFF_CASES if c in cases]

    @property
    def constraint_names(self) -> list[str]:
        """The constraints in force, in order; "diverged" is always one."""
        c = self.constraints
        return [n for n in CONSTRAINTS if getattr(c, n)] + ["diverged"]

    def t_end(self, road: str) -> float:
        """The run length of ``road``, s.

        Parameters
        ----------
        road : str
            One of ``roads.specs``.
        """

        return float(self.roads.t_end.get(road, _parse(road).default_t_end()))

    def runs(self) -> list[tuple[str, int]]:
        """Every (road, seed) a trial runs: seeded roads once per seed, the others with the
        first seed (which also seeds their sensor noise)."""
        out = []
        for r in self.roads.specs:
            sp = _parse(r)
            seeds = self.roads.seeds if sp.seeded and not sp.seed_given else self.roads.seeds[:1]
            out += [(r, s) for s in seeds]
        return out

    def plant_runs(self) -> list[tuple[str | None, str, int]]:
        """Every (corner name or None for the nominal plant, road, seed) a trial runs: the
        nominal plant on :meth:`runs`, then each corner on the ``[uncertainty]`` roads."""
        out: list[tuple[str | None, str, int]] = [(None, r, s) for r, s in self.runs()]
        u = self.uncertainty
        if u is not None:
            roads = set(u.roads if u.roads is not None else self.roads.specs)
            for c in u.corners:
                out += [(c.name, r, s) for r, s in self.runs() if r in roads]
        return out

    def corner(self, name: str) -> Corner:
        """The corner called ``name``.

        Parameters
        ----------
        name : str
            A name of ``[[uncertainty.corners]]``.
        """
        assert self.uncertainty is not None
        return next(c for c in self.uncertainty.corners if c.name == name)

    def canonical(self) -> str:
        """The spec as canonical JSON."""
        return json.dumps(self.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))

    def identity(self) -> dict[str, Any]:
        """What a study in a directory must share with a spec that resumes it: everything
        but ``study.trials`` (raise it to continue a finished study)."""
        doc = self.model_dump(mode="json")
        del doc["study"]["trials"]
        return doc

    def digest(self) -> str:
        """SHA-256 (hex) of :meth:`identity`."""
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def _parse(road: str):

    return parse_road_spec(road)


# --- the checks pydantic cannot express -------------------------------------------------------

def _tunable(name: str) -> bool:
    if name not in Params.model_fields:
        return is_parameter(name)  # a registered controller's own gain (a float)
    f = Params.model_fields[name]
    return f.annotation in (float, float | None) and name not in NOT_TUNABLE and name != "gains"


def _check_parameters(spec: TuneSpec) -> None:
    fixed = CONTROLLERS[spec.study.controller].fixed
    for name, r in spec.parameters.items():
        where = f"parameters.{name}"
        if not is_parameter(name):
            hint = did_you_mean(name, Params.model_fields)
            raise SpecError(f"{where}: unknown parameter{hint}; see `suspensionlab params`")
        if name not in Params.model_fields:  # a gain: the tuned controller's own only
            ctrl = spec.study.controller
            try:
                with running(ctrl):
                    owner = owner_of(qualify(name) or name)
            except GainError as exc:
                raise SpecError(f"{where}: {exc}") from None
            if owner != ctrl:
                raise SpecError(f"{where}: a gain of {owner}, not of {ctrl}; tuning it "
                                "would change nothing")
        if not _tunable(name):
            why = ("the valve current limit is set by [hardware] u_max_mA"
                   if name in NOT_TUNABLE else "not a numeric parameter")
            raise SpecError(f"{where}: cannot be tuned ({why})")
        if name in fixed:
            raise SpecError(f"{where}: the controller {spec.study.controller!r} fixes it at "
                            f"{fixed[name]!r}; tuning it would change nothing")
        if r.log and not r.low > 0:
            raise SpecError(f"{where}.low: must be > 0 for a log range (got {r.low!r})")
        if not r.low < r.high:
            raise SpecError(f"{where}.high: must be > low ({r.low!r}) (got {r.high!r})")
        if not math.isfinite(r.high - r.low):
            raise SpecError(f"{where}: high - low overflows ({r.low!r} .. {r.high!r})")
        for end in ("low", "high"):
            try:
                # a bare gain two controllers share (mpc_* of mpc and mpc_preview) is the
                # tuned controller's, as in the run
                with running(spec.study.controller):
                    Params().replace(**{name: getattr(r, end)})
            except ParameterError as exc:
                raise SpecError(f"{where}.{end}: not a valid {name} ({exc})") from None


def _check_roads(spec: TuneSpec) -> None:
    rs = spec.roads
    given = set()
    for i, text in enumerate(rs.specs):
        try:
            sp = _parse(text)
        except ValueError as exc:
            raise SpecError(f"roads.specs[{i}]: {exc}") from None
        key = sp.key  # case1 and CASE1 are one road
        if key in given:
            raise SpecError(f"roads.specs[{i}]: {sp.text!r} given twice (road specs are "
                            "case-insensitive)")
        given.add(key)
    if any(s < 0 for s in rs.seeds):
        raise SpecError(f"roads.seeds: seeds must be >= 0 (got {rs.seeds})")
    if len(set(rs.seeds)) != len(rs.seeds):
        raise SpecError(f"roads.seeds: a seed repeats (got {rs.seeds}); each run would be "
                        "done twice")
    for road, t in rs.t_end.items():
        if road not in rs.specs:
            raise SpecError(f"roads.t_end.{road}: not one of roads.specs ({', '.join(rs.specs)})")
        if not MIN_T_END <= t <= MAX_T_END:
            raise SpecError(f"roads.t_end.{road}: must be in [{MIN_T_END:g}, {MAX_T_END:g}] s "
                            f"(got {t!r}; the scores' MTVV is a 1-s running r.m.s.)")
    for road in rs.specs:
        t = spec.t_end(road)
        sp = _parse(road)
        if sp.kind == "iso" and t > sp.input_end + 1e-9:
            raise SpecError(f"roads.t_end.{road}: {t:g} s runs past the end of the road "
                            f"({sp.input_end:g} s, length / speed): lengthen it with :len= "
                            "or shorten t_end")
        if not MIN_T_END <= t <= MAX_T_END:
            raise SpecError(f"roads.t_end.{road}: the road lasts {t:g} s; give a t_end in "
                            f"[{MIN_T_END:g}, {MAX_T_END:g}] s (or change the road's :len=)")
    for name, lst in (("roads.no_liftoff", rs.no_liftoff),
                      ("objectives.roads", spec.objectives.roads)):
        if lst is None:
            continue
        for i, r in enumerate(lst):
            if r not in rs.specs:
                raise SpecError(f"{name}[{i}]: {r!r} is not one of roads.specs "
                                f"({', '.join(rs.specs)})")
        if len(set(lst)) != len(lst):
            raise SpecError(f"{name}: a road repeats ({lst})")
    if spec.objectives.roads is not None and not spec.objectives.roads:
        raise SpecError("objectives.roads: give at least one road (or leave it out: the ISO "
                        "roads)")


def _check_objectives(spec: TuneSpec) -> None:
    keys = spec.objectives.keys
    for i, k in enumerate(keys):
        if k not in SCORE_KEYS:
            raise SpecError(f"objectives.keys[{i}]: unknown score {show(k)}; choose from "
                            f"{', '.join(SCORE_KEYS)}")
    if len(set(keys)) != len(keys):
        raise SpecError(f"objectives.keys: a score repeats ({keys})")


def _check_uncertainty(spec: TuneSpec) -> None:
    u = spec.uncertainty
    if u is None:
        return
    seen = set()
    for i, c in enumerate(u.corners):
        where = f"uncertainty.corners[{i}]"
        if c.name in seen or c.name == "nominal":
            raise SpecError(f"{where}.name: {c.name!r} " + (
                "is the name of the nominal plant" if c.name == "nominal" else "given twice"))
        seen.add(c.name)
        if not isinstance(c.Ku, str) and not 0 < c.Ku <= 10:
            raise SpecError(f"{where}.Ku: a factor must be in (0, 10], or 'min' / 'max' "
                            f"(got {c.Ku!r})")
        try:
            c.plant(Params())
        except ParameterError as exc:
            raise SpecError(f"{where}: not a valid plant ({exc})") from None
    if u.roads is not None:
        if not u.roads:
            raise SpecError("uncertainty.roads: give at least one road (or leave it out: "
                            "every road)")
        for i, r in enumerate(u.roads):
            if r not in spec.roads.specs:
                raise SpecError(f"uncertainty.roads[{i}]: {r!r} is not one of roads.specs "
                                f"({', '.join(spec.roads.specs)})")
        if len(set(u.roads)) != len(u.roads):
            raise SpecError(f"uncertainty.roads: a road repeats ({u.roads})")
    if u.objectives != "nominal":
        roads = set(u.roads if u.roads is not None else spec.roads.specs)
        if not set(spec.objective_roads) <= roads:
            raise SpecError(f"uncertainty.objectives: {u.objectives!r} needs the corners to "
                            f"run every objective road ({', '.join(spec.objective_roads)}); "
                            "add them to uncertainty.roads or use 'nominal'")


def _check_study(spec: TuneSpec) -> None:

    s = spec.study
    if s.controller not in CONTROLLERS:
        raise SpecError(f"study.controller: unknown controller {show(s.controller)}; choose "
                        f"from {', '.join(sorted(CONTROLLERS))}")
    try:
        require_available([s.controller])  # a missing optional extra: before study.db exists
    except ImportError as exc:
        raise SpecError(f"study.controller: {exc}") from None
    if s.population is not None and s.sampler != "nsga2":
        raise SpecError("study.population: only the nsga2 sampler has a population "
                        f"(sampler = {s.sampler!r})")


def _check_size(spec: TuneSpec, rate_hz: float) -> None:
    per_trial = sum(spec.t_end(r) for _, r, _ in spec.plant_runs())
    total = per_trial * spec.study.trials
    if total > MAX_SIMULATED_S:
        raise SpecError(f"study.trials: {spec.study.trials} trials x {per_trial:g} simulated s "
                        f"each is {total:.3g} s, more than the {MAX_SIMULATED_S:.0e} s a study "
                        "may take; lower trials or shorten the roads")
    if total * rate_hz > MAX_SAMPLES:
        raise SpecError(f"study.trials: {spec.study.trials} trials x {per_trial:g} simulated s "
                        f"x {rate_hz:g} Hz is {total * rate_hz:.3g} controller samples, more "
                        f"than the {MAX_SAMPLES:.0e} a study may take; lower trials, shorten "
                        "the roads or lower hardware.rate_hz")


def check_spec(spec: TuneSpec) -> None:
    """Every check of a spec that pydantic's types do not make (raises SpecError).

    Parameters
    ----------
    spec : TuneSpec
        The validated spec.
    """
    _check_study(spec)
    _check_parameters(spec)
    _check_roads(spec)
    _check_objectives(spec)
    _check_uncertainty(spec)
    hw = hardware_for(spec, Params())  # the [hardware] table, built as the run will build it
    try:  # a preview the loop would refuse in every trial is refused here, once
        pack_preview(hw)
    except ValueError as exc:
        raise SpecError(f"hardware.preview_m: {exc}") from None
    _check_size(spec, float(hw.rate_hz))


def _format(err: ValidationError) -> str:
    e = err.errors(include_url=False)[0]
    loc = ".".join(str(x) for x in e["loc"])
    # pydantic names the branch of a union it tried ("float", "literal['rated']"): drop it
    loc = re.sub(r"\.(float|int|str|bool|literal\[[^\]]*\]|function-[a-z\-]+\[[^\]]*\])",
                 "", loc)
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        msg = "unknown key"
    elif e["type"] == "missing":
        msg = "required key missing"
    elif "input" in e:
        msg += f" (got {show(e['input'])})"
    more = len(err.errors()) - 1
    return f"{loc or '(spec)'}: {msg}" + (f" (and {more} more problem{'s' * (more > 1)})"
                                          if more else "")


def spec_from_dict(data: dict[str, Any]) -> TuneSpec:
    """A validated TuneSpec from the TOML's dict; SpecError names the key (``spec.<key>``).

    Parameters
    ----------
    data : dict
        The parsed TOML.
    """
    try:
        spec = TuneSpec.model_validate(data)
    except ValidationError as err:
        raise SpecError(f"spec.{_format(err)}") from None
    try:
        check_spec(spec)
    except SpecError as exc:
        raise SpecError(f"spec.{exc}") from None
    return spec


def load_spec(path: str | Path) -> TuneSpec:
    """Read and validate a tuning spec (TOML).

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Raises
    ------
    SpecError
        One line naming the file and the key, e.g.
        ``tune.toml: spec.parameters.c1.low: must be > 0 for a log range (got 0.0)``.
    """
    path = Path(path)
    data = read_toml(path, SpecError, "tuning spec")
    try:
        return spec_from_dict(data)
    except SpecError as exc:
        raise SpecError(f"{show_path(path)}: {exc}") from None


_NONE_WORDS = ("none", "unlimited", "off")


def hardware_for(spec: TuneSpec, prm: Params):
    """The :class:`~suspensionlab.hardware.Hardware` of ``spec`` for parameters ``prm``
    (``u_max_mA = "rated"`` is :func:`suspensionlab.model.valve.rated_current_mA` of ``prm``).

    Raises SpecError naming ``hardware.<field>``.

    Parameters
    ----------
    spec : TuneSpec
        The validated spec.
    prm : Params
        The parameters of the trial (a rated current depends on them).
    """
    return hardware_from_table(spec.hardware, prm)


def hardware_from_table(table: dict[str, Any], prm: Params):
    """The :class:`~suspensionlab.hardware.Hardware` of a ``[hardware]`` table (module
    docstring: an optional ``profile``, ``"ecu"`` or a name of
    :data:`~suspensionlab.hardware.PROFILES`, then Hardware fields over it; ``u_max_mA =
    "rated"`` is :func:`suspensionlab.model.valve.rated_current_mA` of ``prm``, ``"none"``
    unsets a field): how a tuning spec and the league (``compare(hardware=...)``) make
    their loop.

    Raises SpecError naming ``hardware.<field>``.

    Parameters
    ----------
    table : dict
        The ``[hardware]`` table.
    prm : Params
        The parameters of the run (a rated current depends on them).
    """
    from pydantic import ValidationError


    table = dict(table)
    profile = table.pop("profile", None)
    base: dict[str, Any] = {}
    if profile is not None:
        try:
            if profile == "ecu":
                rate = table.get("rate_hz", 1000.0)
                if isinstance(rate, bool) or not isinstance(rate, (int, float)):
                    raise SpecError(f"hardware.rate_hz: must be a number of Hz (got {rate!r})")
                base = Hardware.ecu(float(rate), params=prm).model_dump()
            elif isinstance(profile, str) and profile in PROFILES:
                base = Hardware.profile(profile, params=prm).model_dump()
            else:
                raise SpecError(f"hardware.profile: must be 'ecu' (Hardware.ecu(rate_hz)) or "
                                f"one of {', '.join(PROFILES)} (got {profile!r})")
        except (ValidationError, ValueError, TypeError) as exc:
            if isinstance(exc, SpecError):
                raise
            raise SpecError(f"hardware.rate_hz: {first_error(exc)}") from None
    fields = getattr(Hardware, "model_fields", {})
    for key, value in table.items():
        if fields and key not in fields:
            raise SpecError(f"hardware.{key}: unknown key; the Hardware fields are "
                            f"{', '.join(fields)} (and profile)")
        if isinstance(value, str) and value.lower() in _NONE_WORDS:
            value = None
        elif key == "u_max_mA" and value == "rated":
            value = rated_current_mA(prm)
        base[key] = value
    try:
        return Hardware(**base)
    except ValidationError as exc:
        e = exc.errors(include_url=False)[0]
        loc = ".".join(str(x) for x in e["loc"])
        raise SpecError(f"hardware.{loc}: {e['msg']} (got {show(e.get('input'))})") from None
    except (ValueError, TypeError) as exc:
        raise SpecError(f"hardware: {first_error(exc)}") from None


def first_error(exc: Exception) -> str:
    """The first error of an exception as one line (pydantic's first message).

    Parameters
    ----------
    exc : Exception
        A pydantic ValidationError or any other exception.
    """
    errs = getattr(exc, "errors", None)
    if callable(errs):
        with contextlib.suppress(Exception):
            return str(errs(include_url=False)[0]["msg"])
    return " ".join(str(exc).split())[:300]
