"""The lab's engine room, free of any web framework: the state of a page as URL query keys,
each field checked by the library's own checks, and the runs, cached by their input.

The page (:mod:`.page`) only lays out widgets and draws; everything it runs goes through
here, and everything here goes through the library's public API (``simulate``,
``simulate_sampled``, ``compare``, the road specs, the presets, the parameters, the
controller registry), so a change there flows into the lab.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import tempfile
import threading
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlencode

from pydantic import ValidationError

from ... import presets
from ...api import simulate
from ...controllers import registry
from ...figures import run as paper_figs
from ...hardware.options import Hardware
from ...infra.checks import check_choice, check_int, check_range, one_line
from ...model.gains import declared
from ...model.params import ParameterError, Params, format_validation_error, make_params
from ...model.valve import rated_current_mA
from ...road.events import parse_road_spec
from ...road.profile import Road, from_csv
from ...scoring.scores import SCORE_KEYS, scores
from ...sim.results import SimulationError
from ...sim.sampled import simulate_sampled
from ...sim.systems import SYSTEMS
from ...studies.compare.league import league
from ...studies.compare.run import BUDGETS, DEFAULT_CONTROLLERS, DEFAULT_ROADS, compare
from ...vehicle.comfort import vehicle_scores
from ...vehicle.simulate import SYSTEM_NAMES

__all__ = ["QUERY_KEYS", "DEFAULTS", "Setup", "LeagueCancelled", "LeagueJob", "RunCache",
           "validate", "to_query", "from_query", "road_from_upload", "run_scores",
           "gain_fields", "controller_names", "python_command", "cli_command", "MAX_UPLOAD_BYTES",
           "CSV_ROAD", "split_overrides", "SCORES_SHOWN", "params_toml", "finite",
           "PAPER_FIGURES", "PAPER_SYSTEMS", "paper_setup", "paper_figure", "FigureCache"]

#: The URL query keys (a contract, docs/lab.md): every state of the page is in them.
QUERY_KEYS = ("vehicle", "road", "ctrl", "params", "set", "budget", "t_end", "hw", "hw_rate",
              "hw_delay", "hw_umax", "hw_noise", "corner", "view", "league_ctrl",
              "league_roads", "league_budgets")
#: The value of every key when the URL does not give it.
DEFAULTS: dict[str, str] = {
    "vehicle": "quarter", "road": "case2", "ctrl": "passive,nac", "params": "default",
    "set": "", "budget": "ideal", "t_end": "", "hw": "off", "hw_rate": "1000",
    "hw_delay": "0", "hw_umax": "", "hw_noise": "off", "corner": "fl", "view": "run",
    "league_ctrl": ",".join(DEFAULT_CONTROLLERS), "league_roads": ",".join(DEFAULT_ROADS),
    "league_budgets": ",".join(BUDGETS),
}
#: ``road=csv``: the road is the uploaded CSV (the file itself is never in the URL).
CSV_ROAD = "csv"
#: The largest road CSV the page accepts (the library's own limit is larger).
MAX_UPLOAD_BYTES = 2 * 2**20
VIEWS = ("run", "league", "paper")
CORNERS = ("fl", "fr", "rl", "rr")
#: the scores the scores table shows, in order
SCORES_SHOWN = SCORE_KEYS
#: a run of the lab lasts at most this long (s): the arena's own limit
MAX_T_END = 600.0
#: the systems the paper compares on each Case
PAPER_SYSTEMS = ("passive", "annc", "nac")
#: the paper's result figures each Case reproduces: (figure number, what it shows), drawn
#: by :mod:`suspensionlab.figures.run` as ``suspensionlab reproduce`` draws them. Figures 1-4
#: are diagrams; Figure 12 is the frequency sweep (90 runs), not a Case: the report draws it.
PAPER_FIGURES: dict[int, tuple[tuple[int, str], ...]] = {
    1: ((5, "tracking position"), (6, "tracking velocity"), (7, "tire force"),
        (8, "sprung-mass position"), (9, "suspension travel")),
    2: ((10, "tire force"), (11, "sprung-mass position"), (13, "suspension travel")),
    3: ((14, "sprung-mass position"), (15, "suspension travel")),
    4: ((16, "sprung-mass position"), (17, "suspension travel")),
}
_FIGURE_LOCK = threading.Lock()  # pyplot's state is global: one figure drawn at a time


def controller_names(vehicle: str = "quarter") -> tuple[str, ...]:
    """The systems a run can use: ``passive`` and every registered controller (plugins
    included; the full car adds its own).

    Parameters
    ----------
    vehicle : {"quarter", "full"}
        The vehicle.
    """
    registry.load_plugins()
    return tuple(SYSTEM_NAMES) if vehicle == "full" else tuple(SYSTEMS)


def gain_fields(controller: str) -> list[dict[str, Any]]:
    """The editable gains of a controller (its :class:`~suspensionlab.model.gains.GainSet`):
    one dict per gain with ``name`` (qualified ``owner.gain``), ``unit``, ``low``, ``high``,
    ``default`` and ``description``; empty for a controller without own gains.

    Parameters
    ----------
    controller : str
        A registered controller's name.
    """
    gs = declared().get(controller)
    if gs is None:
        return []
    out = []
    for row in gs.table():
        name = row["name"]
        lo, hi = gs.bounds(name)
        out.append({"name": f"{controller}.{name}", "unit": gs.unit(name), "low": lo,
                    "high": hi, "default": float(gs.model_fields[name].default),
                    "description": row.get("description", "")})
    return out


def split_overrides(text: str) -> dict[str, Any]:
    """``name=value,name=value`` (the ``set`` key) as a dict of numbers; one-line error
    naming the entry that is not ``name=number``.

    Parameters
    ----------
    text : str
        The overrides, comma-separated.
    """
    out: dict[str, Any] = {}
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        name, eq, value = item.partition("=")
        name, value = name.strip(), value.strip()
        if not eq or not name:
            raise ParameterError(f"overrides: {item!r} is not name=value")
        if value.lower() in ("none", ""):
            out[name] = None
            continue
        try:
            out[name] = int(value) if value.lstrip("+-").isdigit() else float(value)
        except ValueError:
            raise ParameterError(f"overrides: {name}: {value!r} is not a number") from None
    return out


@dataclass(frozen=True)
class Setup:
    """A checked run set-up: what :func:`run_scores` runs, and its cache key.

    Parameters
    ----------
    vehicle : str
        "quarter" or "full".
    road : Road
        The road.
    road_key : str
        The road spec, or ``csv:<sha256>`` of an uploaded file.
    controllers : tuple of str
        The systems, in the order given.
    params : Params
        The parameters, with the budget's current limit applied.
    budget : str
        "ideal" or "rated".
    t_end : float
        Run length, s.
    hardware : Hardware or None
        The sampled ECU loop, or None for the continuous loop.
    key : tuple
        Everything the runs depend on (the cache key, without the controller).
    """

    vehicle: str
    road: Road
    road_key: str
    controllers: tuple[str, ...]
    params: Params
    budget: str
    t_end: float
    hardware: Hardware | None
    key: tuple = field(repr=False)


def _message(exc: BaseException) -> str:
    if isinstance(exc, ValidationError):
        return one_line(format_validation_error(exc))
    return one_line(str(exc))


def _number(name: str, text: str, lo: float, hi: float, unit: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{name} must be a number of {unit} (got {text!r})") from None
    return check_range(name, v, gt=lo, le=hi)


def validate(fields: Mapping[str, str], upload: tuple[str, Road] | None = None
             ) -> tuple[Setup | None, dict[str, str]]:
    """Check every field of the page with the library's checks.

    Parameters
    ----------
    fields : mapping of str to str
        The page's fields, keyed by their URL query key (missing keys take :data:`DEFAULTS`).
    upload : (sha256, Road), optional
        The road of the uploaded CSV (``road=csv``), already read by :func:`road_from_upload`.

    Returns
    -------
    (Setup or None, dict)
        The set-up (None when a field is wrong) and the one-line message of each wrong field.
    """
    f = {**DEFAULTS, **{k: str(v) for k, v in fields.items() if v is not None}}
    err: dict[str, str] = {}
    vehicle = road = road_key = prm = hw = None
    ctrls: tuple[str, ...] = ()
    t_end = 0.0
    try:
        vehicle = check_choice("vehicle", f["vehicle"], ("quarter", "full"))
    except ValueError as exc:
        err["vehicle"] = _message(exc)
    spec_end = None
    try:
        text = f["road"].strip()
        if text == CSV_ROAD:
            if upload is None:
                raise ValueError("road: upload a road CSV (columns t, xr) first")
            road_key, road = f"csv:{upload[0]}", upload[1]
            spec_end = road.end_time()
        else:
            spec = parse_road_spec(text)
            road, road_key, spec_end = spec.build(), spec.text, spec.default_t_end()
    except ValueError as exc:
        err["road"] = _message(exc)
    try:
        names = [c.strip().lower() for c in f["ctrl"].split(",") if c.strip()]
        if not names:
            raise ValueError("ctrl: choose at least one controller")
        have = controller_names(vehicle or "quarter")
        for c in names:
            if c not in have:
                raise ValueError(f"ctrl: unknown controller {c!r}; choose from "
                                 f"{', '.join(have)}")
        if len(set(names)) != len(names):
            raise ValueError("ctrl: a controller is given twice")
        if len(names) > 8:
            raise ValueError(f"ctrl: at most 8 controllers at once (got {len(names)})")
        ctrls = tuple(names)
    except ValueError as exc:
        err["ctrl"] = _message(exc)
    try:
        # a preset name only: a path would read a file of the server's
        if f["params"] not in ("", "default") and f["params"] not in presets.names():
            raise ParameterError(f"params: unknown preset {f['params']!r}; choose from "
                                 f"default, {', '.join(presets.names())}")
        base = Params() if f["params"] in ("", "default") else presets.load(f["params"])
        try:
            prm = make_params(split_overrides(f["set"]), base=base)
        except (ValueError, ValidationError) as exc:
            err["set"] = _message(exc)
    except (ValueError, ValidationError) as exc:
        err["params"] = _message(exc)
    try:
        budget = check_choice("budget", f["budget"], BUDGETS)
    except ValueError as exc:
        err["budget"] = _message(exc)
        budget = "ideal"
    try:
        t_end = (float(spec_end) if f["t_end"].strip() == "" and spec_end is not None else
                 _number("t_end", f["t_end"], 0.0, MAX_T_END, "seconds"))
        if t_end > MAX_T_END:
            raise ValueError(f"t_end: the road lasts {t_end:g} s; the lab runs at most "
                             f"{MAX_T_END:g} s (give t_end, or shorten the road with :len=)")
        if road is not None:
            road.check_t_end(t_end)
    except ValueError as exc:
        err["t_end"] = _message(exc)
    try:
        check_choice("hw", f["hw"], ("off", "on"))
    except ValueError as exc:
        err["hw"] = _message(exc)
    if f["hw"] == "on":
        kw: dict[str, Any] = {}
        try:
            kw["rate_hz"] = _number("hw_rate", f["hw_rate"], 0.0, 1e7, "Hz")
        except ValueError as exc:
            err["hw_rate"] = _message(exc)
        try:
            kw["delay_samples"] = check_int("hw_delay", _int(f["hw_delay"], "hw_delay"), 0,
                                            1000)
        except ValueError as exc:
            err["hw_delay"] = _message(exc)
        try:
            if f["hw_umax"].strip():
                kw["u_max_mA"] = _number("hw_umax", f["hw_umax"], 0.0, 1e6, "mA")
        except ValueError as exc:
            err["hw_umax"] = _message(exc)
        try:
            kw["noise"] = {"off": None, "realistic": "realistic"}[
                check_choice("hw_noise", f["hw_noise"], ("off", "realistic"))]
            if kw["noise"] is not None:  # noisy sensors are read through the Kalman filter
                kw["estimator"] = "kalman"
        except ValueError as exc:
            err["hw_noise"] = _message(exc)
        if vehicle == "full":
            err["hw"] = "hw: the hardware loop runs the quarter car; set vehicle=quarter"
        if not any(k in err for k in ("hw_rate", "hw_delay", "hw_umax", "hw_noise", "hw")):
            try:
                hw = Hardware(**kw)
            except (ValueError, ValidationError) as exc:
                err["hw"] = _message(exc)
    try:
        check_choice("corner", f["corner"], CORNERS)
    except ValueError as exc:
        err["corner"] = _message(exc)
    if err or prm is None or road is None:
        return None, err
    # the budget owns the current limit, as in the arena (studies.compare.run.run_job)
    prm = prm.replace(u_max_mA=rated_current_mA(prm) if budget == "rated" else None)
    key = (vehicle, road_key, f["params"], tuple(sorted(split_overrides(f["set"]).items())),
           budget, t_end, None if hw is None else hw.model_dump_json())
    return Setup(vehicle, road, road_key, ctrls, prm, budget, t_end, hw, key), err


def _int(text: str, name: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"{name} must be a whole number (got {text!r})") from None


def road_from_upload(filename: str, data: bytes) -> tuple[str, Road]:
    """The road of an uploaded CSV, checked exactly as :func:`~suspensionlab.road.from_csv`
    checks a file (its messages name the uploaded file's name, never a server path).

    Parameters
    ----------
    filename : str
        The name the browser gave (only its last part is used).
    data : bytes
        The file's bytes, at most :data:`MAX_UPLOAD_BYTES`.

    Returns
    -------
    (str, Road)
        The file's SHA-256 and its road.
    """
    if len(data) > MAX_UPLOAD_BYTES:
        raise ValueError(f"road CSV: the upload is {len(data)} bytes; the lab takes at most "
                         f"{MAX_UPLOAD_BYTES // 2**20} MiB")
    base = os.path.basename(str(filename).replace("\\", "/")) or "road.csv"
    safe = "".join(c if c.isalnum() or c in "._-" else "_" for c in base)[:80] or "road.csv"
    with tempfile.TemporaryDirectory(prefix="suspensionlab-lab-") as tmp:
        path = Path(tmp) / safe
        path.write_bytes(data)
        try:
            road = from_csv(path)
        except ValueError as exc:
            raise ValueError(str(exc).replace(str(path), safe).replace(tmp + os.sep, "")
                             ) from None
    return hashlib.sha256(data).hexdigest(), road


def run_scores(res: Any, vehicle: str) -> dict[str, float]:
    """The scores of a run: :func:`suspensionlab.scoring.scores.scores` for the quarter car,
    :func:`suspensionlab.vehicle.comfort.vehicle_scores` for the full car.

    Parameters
    ----------
    res : Result or FullCarResult
        The run.
    vehicle : {"quarter", "full"}
        Which car ran.
    """
    sc = vehicle_scores(res) if vehicle == "full" else scores(res)
    return {k: float(sc[k]) for k in SCORES_SHOWN}


class RunCache:
    """The runs, by input: a run already computed is not computed again (a plot option
    changes nothing here). Bounded (least recently used out), shared by the sessions of one
    server: an entry is immutable and keyed by everything it depends on, so two sessions
    never see each other's runs under a different input.

    Parameters
    ----------
    size : int
        The most runs kept.
    """

    def __init__(self, size: int = 64) -> None:
        self._d: OrderedDict[tuple, Any] = OrderedDict()
        self._lock = threading.Lock()
        self.size = size
        self.hits = 0
        self.misses = 0

    def get(self, setup: Setup, controller: str) -> tuple[Any, dict[str, float] | None, str]:
        """The run of ``controller`` on ``setup``: (result or None, scores or None, status)
        where status is "ok" or the one-line reason the run failed.

        Parameters
        ----------
        setup : Setup
            The checked set-up.
        controller : str
            One of its controllers.
        """
        key = (*setup.key, controller)
        with self._lock:
            if key in self._d:
                self._d.move_to_end(key)
                self.hits += 1
                return self._d[key]
            self.misses += 1
        entry = self._run(setup, controller)
        with self._lock:
            self._d[key] = entry
            while len(self._d) > self.size:
                self._d.popitem(last=False)
        return entry

    @staticmethod
    def _run(setup: Setup, controller: str) -> tuple[Any, dict[str, float] | None, str]:
        try:
            if setup.hardware is not None:
                res = simulate_sampled(controller, road=setup.road, t_end=setup.t_end,
                                       params=setup.params, dt_out=1e-3,
                                       hardware=setup.hardware)
            else:
                res = simulate(controller, road=setup.road, t_end=setup.t_end,
                               params=setup.params, dt_out=1e-3, vehicle=setup.vehicle)
        except (SimulationError, ValueError) as exc:
            return None, None, one_line(str(exc))
        return res, run_scores(res, setup.vehicle), "ok"


class LeagueCancelled(Exception):
    """Raised inside a league's progress callback when the user cancels it."""


@dataclass
class LeagueJob:
    """A league run by :func:`suspensionlab.compare` in a worker thread, with its progress
    and a cancel flag that the next finished run honours.

    Parameters
    ----------
    controllers, roads, budgets : str
        Comma-separated, as the ``league_*`` query keys.
    params : Params
        The parameters.
    vehicle : str
        "quarter" or "full".
    """

    controllers: str
    roads: str
    budgets: str
    params: Params
    vehicle: str = "quarter"
    done: int = 0
    total: int = 0
    cancel: threading.Event = field(default_factory=threading.Event)
    result: Any = None
    error: str = ""
    state: str = "new"  # running, done, cancelled, failed

    def progress(self, done: int, total: int) -> None:
        """compare's progress callback: records it, and stops the league if cancelled.

        Parameters
        ----------
        done, total : int
            Runs finished and planned.
        """
        self.done, self.total = done, total
        if self.cancel.is_set():
            raise LeagueCancelled()

    def run(self) -> None:
        """Run the league (in this thread; one worker, so a cancel stops it at the next run)."""
        self.state = "running"
        try:
            df = compare(self.controllers, self.roads, budgets=self.budgets,
                         params=self.params, workers=1, progress=self.progress,
                         vehicle=self.vehicle)
            self.result = (df, league(df))
            self.state = "done"
        except LeagueCancelled:
            self.state = "cancelled"
        except (ValueError, ParameterError) as exc:
            self.error, self.state = one_line(str(exc)), "failed"


def to_query(fields: Mapping[str, str]) -> str:
    """The URL query of a page state: only the keys that differ from :data:`DEFAULTS`, in
    the order of :data:`QUERY_KEYS`.

    Parameters
    ----------
    fields : mapping of str to str
        The page's fields.
    """
    return urlencode([(k, str(fields[k])) for k in QUERY_KEYS
                      if k in fields and str(fields[k]) != DEFAULTS[k]])


def from_query(query: Mapping[str, Any]) -> dict[str, str]:
    """The page's fields from a URL query (unknown keys ignored; a key given twice: its
    last value; bytes decoded as UTF-8).

    Parameters
    ----------
    query : mapping
        Query key to value (or list of values, as a server's request arguments).
    """
    out = dict(DEFAULTS)
    for k in QUERY_KEYS:
        if k not in query:
            continue
        v = query[k]
        if isinstance(v, (list, tuple)):
            v = v[-1] if v else ""
        if isinstance(v, bytes):
            v = v.decode("utf-8", "replace")
        out[k] = str(v)[:2000]
    return out


def python_command(fields: Mapping[str, str]) -> str:
    """The Python that computes the same runs as the page.

    Parameters
    ----------
    fields : mapping of str to str
        The page's fields.
    """
    f = {**DEFAULTS, **fields}
    road = ("road.from_csv('road.csv')" if f["road"] == CSV_ROAD
            else f"road.parse_road_spec({f['road']!r}).build()")
    over = split_overrides(f["set"]) if f["set"] else {}
    prm = f"presets.load({f['params']!r})" if f["params"] not in ("", "default") else "Params()"
    lines = ["from suspensionlab import Params, presets, road, simulate",
             "from suspensionlab.model.params import make_params",
             "from suspensionlab.model.valve import rated_current_mA",
             f"prm = make_params({over!r}, base={prm})"]
    lines.append("prm = prm.replace(u_max_mA=" + ("rated_current_mA(prm))" if f["budget"] ==
                                                 "rated" else "None)"))
    lines.append(f"rd = {road}")
    t = f["t_end"].strip() or ("rd.end_time()" if f["road"] == CSV_ROAD else
                               f"road.parse_road_spec({f['road']!r}).default_t_end()")
    for c in (s.strip() for s in f["ctrl"].split(",") if s.strip()):
        if f["hw"] == "on":
            hw = {"rate_hz": f["hw_rate"], "delay_samples": f["hw_delay"]}
            if f["hw_umax"]:
                hw["u_max_mA"] = f["hw_umax"]
            if f["hw_noise"] != "off":
                hw["noise"] = f["hw_noise"]
                hw["estimator"] = "kalman"
            lines.append("from suspensionlab.sim.sampled import simulate_sampled")
            lines.append(f"res_{c} = simulate_sampled({c!r}, road=rd, t_end={t}, params=prm, "
                         f"dt_out=1e-3, hardware={hw!r})")
        else:
            lines.append(f"res_{c} = simulate({c!r}, road=rd, t_end={t}, params=prm, "
                         f"dt_out=1e-3, vehicle={f['vehicle']!r})")
    return "\n".join(dict.fromkeys(lines))


def cli_command(fields: Mapping[str, str]) -> str:
    """The ``suspensionlab compare`` line that scores the same controllers on the same road.

    Parameters
    ----------
    fields : mapping of str to str
        The page's fields.
    """
    f = {**DEFAULTS, **fields}
    road = "ROAD.csv" if f["road"] == CSV_ROAD else f["road"]
    # --gains hand: the lab runs the gains on the page, not the league's tuned presets
    parts = ["suspensionlab compare", f"--controllers {f['ctrl']}", f"--roads {road}",
             f"--budgets {f['budget']}", "--gains hand"]
    if f["vehicle"] != "quarter":
        parts.append(f"--vehicle {f['vehicle']}")
    if f["params"] not in ("", "default"):
        parts.append(f"--params {f['params']}")
    return " ".join(parts)


def params_toml(prm: Params) -> str:
    """The parameter file of ``prm``: every value that differs from the defaults, as TOML
    that :func:`~suspensionlab.load_params` reads back to ``prm``.

    Parameters
    ----------
    prm : Params
        The parameters.
    """
    base = Params().model_dump()
    lines = ["# suspensionlab parameter file written by `suspensionlab lab`: the values that",
             "# differ from the defaults (read it with --params FILE or load_params)"]
    for name, value in prm.model_dump().items():
        if name == "gains":
            for q, v in sorted(dict(value).items()):
                lines.append(f'"{q}" = {float(v)!r}')
            continue
        if value == base.get(name) or value is None:
            continue
        lines.append(f"{name} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v) if isinstance(v, int) or math.isfinite(v) else f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def finite(v: float) -> bool:
    """Whether a score is a finite number (a NaN score is shown as "-").

    Parameters
    ----------
    v : float
        The score.
    """
    return isinstance(v, float) and math.isfinite(v)



def _paper_case(case: Any) -> int:
    if isinstance(case, bool) or case not in PAPER_FIGURES:
        raise ValueError(f"case must be one of 1, 2, 3, 4 (got {case!r})")
    return int(case)


def paper_setup(case: int, fields: Mapping[str, str] | None = None) -> tuple[Setup | None,
                                                                               dict[str, str]]:
    """The set-up of the paper's Case ``case`` with the three systems it compares
    (:data:`PAPER_SYSTEMS`), the other fields as given (parameters, budget): what the Paper
    view's button runs, checked by :func:`validate`.

    Parameters
    ----------
    case : int
        The paper's Case, 1-4.
    fields : mapping of str to str, optional
        The page's other fields (default: :data:`DEFAULTS`).
    """
    case = _paper_case(case)
    return validate({**(fields or {}), "vehicle": "quarter", "road": f"case{case}",
                     "ctrl": ",".join(PAPER_SYSTEMS), "t_end": "", "hw": "off"})


def paper_figure(number: int, case: int, runs: Mapping[str, Any]) -> tuple[bytes, str]:
    """The reproduction of the paper's Figure ``number`` drawn from the runs of Case
    ``case`` (the Results of :data:`PAPER_SYSTEMS`, keyed by system), as a PNG and its
    caption naming the paper's figure.

    Parameters
    ----------
    number : int
        A figure of ``PAPER_FIGURES[case]``.
    case : int
        The paper's Case the runs are of.
    runs : mapping of str to Result
        The quarter-car runs of passive, ANNC and NAC on that Case.
    """
    shows = dict(PAPER_FIGURES[_paper_case(case)])
    if number not in shows:
        raise ValueError(f"figure: Case {case} reproduces the paper's Figures "
                         f"{', '.join(map(str, shows))}; got {number!r}")
    by_case = {(s, case): runs[s] for s in PAPER_SYSTEMS}
    with _FIGURE_LOCK:
        if number in (5, 6):
            fig = paper_figs.fig_tracking(runs["nac"], "position" if number == 5 else "velocity")
        elif number in (7, 10):
            fig = paper_figs.fig_tire_force(by_case, case)
        elif "position" in shows[number]:
            fig = paper_figs.fig_position(by_case, case)
        else:
            fig = paper_figs.fig_travel(by_case, case)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
        paper_figs.plt.close(fig)
    who = "NAC" if number in (5, 6) else "passive, ANNC and NAC"
    caption = (f"Paper's Figure {number} (Case {case}, {shows[number]}, {who}): the "
               f"reproduction's, drawn from the runs of this Case's button.")
    return buf.getvalue(), caption


class FigureCache:
    """The Paper view's figures, by input (the runs' set-up key and the figure number):
    drawn once per set-up, shared by the sessions of one server. Bounded.

    Parameters
    ----------
    size : int
        The most figures kept.
    """

    def __init__(self, size: int = 64) -> None:
        self._d: OrderedDict[tuple, tuple[bytes, str]] = OrderedDict()
        self._lock = threading.Lock()
        self.size = size

    def get(self, setup: Setup, number: int, case: int,
            runs: Mapping[str, Any]) -> tuple[bytes, str]:
        """The PNG and caption of :func:`paper_figure`, drawn only if not already drawn for
        this set-up.

        Parameters
        ----------
        setup : Setup
            The set-up the runs are of (its key is the cache key).
        number : int
            The paper's figure number.
        case : int
            The paper's Case.
        runs : mapping of str to Result
            The runs of :data:`PAPER_SYSTEMS` on that set-up.
        """
        key = (*setup.key, number)
        with self._lock:
            if key in self._d:
                self._d.move_to_end(key)
                return self._d[key]
        entry = paper_figure(number, case, runs)
        with self._lock:
            self._d[key] = entry
            while len(self._d) > self.size:
                self._d.popitem(last=False)
        return entry
