"""Full-car systems and ``simulate(system, vehicle="full", ...)`` (docs/vehicle.md).

Every registered quarter-car controller runs per corner (decentralised): each corner has its
own controller states (the NAC: its own filter, landing tire, networks and beta_hat) and
measures its own corner (xs, vs the body point above it). ``skyhook_modal`` instead uses the
body's heave, pitch and roll rates (an inertial measurement unit) and distributes the modal
skyhook forces to the corners (docs/vehicle.md eq. V7).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers.base import MEASURABLE, Controller
from ..controllers.registry import get as get_controller
from ..controllers.registry import names as controller_names
from ..controllers.skyhook import SIGNAL_NAMES as SKY_SIGNALS
from ..infra.checks import check_choice
from ..model.gains import running
from ..model.layout import pack
from ..model.params import Params
from ..numerics import interrupt
from ..numerics.engine import (
    DP5_TABLEAU,
    INTERRUPTED,
    NONFINITE,
    OK,
    TOO_MANY,
    Compiled,
)
from ..road.profile import Road
from ..sim.checks import (
    BACKENDS,
    STATUS,
    check_gains_of,
    check_numbers,
    check_output_size,
    check_solver,
    check_tire_damping,
    check_work,
    output_grid,
    resolve_road,
)
from ..sim.checks import initial_state as quarter_x0
from ..sim.results import SimulationError, SimulationInterrupted, SolverStats
from ..sim.systems import effective_params, get_system, plant_scale
from .fullcar import (
    BODY_OUTPUTS,
    CORNER_OUTPUTS,
    FC_CMOD,
    FC_DELAY,
    FC_DIST,
    FC_HEADER,
    FC_IXX,
    FC_IYY,
    FC_M,
    FC_STRIDE,
    FC_X,
    FC_Y,
    N_PC,
    PASSIVE_CORNER_OUTPUTS,
    compiled_pair,
    distribution,
    modal_sky_signals,
    modal_sky_u,
)
from .modal import MODAL_NAC, modal_nac_signals, modal_nac_u
from .params import CORNERS, FullCarParams, resolve_fullcar_params
from .result import CORNER_COLUMNS, FullCarResult
from .road4 import Road4, in_phase
from .wheelbase import MPC_WHEELBASE, WHEELBASE_SIGNALS, corner_functions, wheelbase_preview

BODY_STATES = ("heave", "heave_rate", "pitch", "pitch_rate", "roll", "roll_rate")
MODAL_SKY = "skyhook_modal"
FULL_CAR_METHODS = ("dopri5", "rk4")
"""The integrators of the full car (``simulate``'s others are quarter-car only)."""
_SKY_MEASURES = ("vs", "vu", "PL", "Av")


@dataclass(frozen=True)
class FullCarSystem:
    """A full-car closed loop (or the passive car): its compiled right-hand side, how to pack
    a corner, start and scale it.

    Parameters
    ----------
    name : str
        The system's name ("passive", "nac", ..., "skyhook_modal").
    description : str
        One line.
    state_names, output_names : tuple of str
        The names of the states and of the derived signals.
    compiled : Compiled
        The compiled right-hand side and outputs (:mod:`suspensionlab.numerics.engine`).
    corner_pack : callable
        ``Params -> ndarray``: a corner's packed parameter vector.
    corner_x0 : callable
        ``Params -> ndarray``: a corner's controller states at rest.
    corner_scale : callable
        ``Params -> ndarray``: the typical size of each of them.
    n_corner : int
        Plant states per corner (2 passive, 4 active).
    nc : int
        Controller states per corner.
    n_work : int
        Work space of the compiled functions.
    quarter : str
        The quarter-car system whose loop the up-front step check linearises.
    controller : Controller, optional
        The registered controller at every corner (None: passive, modal skyhook).
    gains_of : str, optional
        The controller whose gain set a bare gain name belongs to (default: ``name``).
    wheelbase_preview : bool
        The rear corners' controllers read the front wheels' road wheelbase / speed earlier
        (:mod:`suspensionlab.vehicle.wheelbase`): the road must know its speed.
    """

    name: str
    description: str
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]
    compiled: Compiled
    corner_pack: Callable[[Params], np.ndarray]
    corner_x0: Callable[[Params], np.ndarray]
    corner_scale: Callable[[Params], np.ndarray]
    n_corner: int  # plant states per corner
    nc: int  # controller states per corner
    n_work: int
    quarter: str  # the quarter-car system whose loop the step check linearises
    controller: Controller | None = None
    gains_of: str | None = None
    wheelbase_preview: bool = False

    @property
    def is_controller(self) -> bool:
        return self.n_corner == 4

    def effective(self, fc: FullCarParams) -> FullCarParams:
        """``fc`` with every corner's values fixed by the controller (ablations).

        Parameters
        ----------
        fc : FullCarParams
            The car.
        """
        if self.controller is None or not self.controller.fixed:
            return fc
        return fc.replace(**{w: effective_params(self.controller, p)
                             for w, p in zip(CORNERS, fc.corners)})

    def pack(self, fc: FullCarParams, road: Road4 | None = None) -> np.ndarray:
        """The full car's parameter vector: header, then each corner's packed vector.

        A corner's slot is N_PC entries, or as long as the longest corner's vector where a
        predictive design's arrays are longer (the stride at ``FC_STRIDE``).

        Parameters
        ----------
        fc : FullCarParams
            The car.
        road : Road4, optional
            The road (the wheelbase preview's delay (a + b) / its speed; needed then).
        """
        pcs = [self.corner_pack(prm) for prm in fc.corners]
        stride = max(N_PC, *(pc.size for pc in pcs))
        p = np.zeros(FC_HEADER + 4 * stride)
        p[FC_STRIDE] = stride
        if self.wheelbase_preview:
            delay = None if road is None else road.rear_delay_s
            if delay is None:
                raise ValueError(f"{self.name}: the wheelbase preview needs rear wheels that "
                                 "follow the front ones (each rear road its side's front road "
                                 "wheelbase / speed later): give a four-wheel road built so "
                                 "(vehicle.road4: iso, on_wheels(..., speed=) on whole sides, "
                                 "a spec such as pothole:0.05x2.0@15:wheels=left), not a Case, "
                                 "one road in phase, or an event under front or rear wheels "
                                 "only")
            want = fc.wheelbase / road.speed_mps
            if abs(delay - want) > 1e-9 * max(1.0, want):
                raise ValueError(f"{self.name}: the road's rear wheels follow {delay:g} s "
                                 f"later but this car's wheelbase ({fc.wheelbase:g} m) at "
                                 f"{road.speed_mps:g} m/s takes {want:g} s: build the road "
                                 f"with wheelbase={fc.wheelbase:g}")
            p[FC_DELAY] = delay
        p[FC_M], p[FC_IYY], p[FC_IXX] = fc.body_mass, fc.I_yy, fc.I_xx
        for i, (x, y) in enumerate(fc.positions):
            p[FC_X + i] = x
            p[FC_Y + i] = y
        p[FC_DIST:FC_DIST + 12] = distribution(fc.positions).ravel()
        p[FC_CMOD:FC_CMOD + 3] = fc.modal_sky_gains()
        for i, pc in enumerate(pcs):
            p[FC_HEADER + i * stride:FC_HEADER + i * stride + pc.size] = pc
        return p

    def initial_state(self, fc: FullCarParams) -> np.ndarray:
        """Rest at static equilibrium; the controllers' own initial states.

        Parameters
        ----------
        fc : FullCarParams
            The car.
        """
        n = 6 + 4 * self.n_corner
        ctrl = [self.corner_x0(p) for p in fc.corners]
        return np.concatenate([np.zeros(n), *ctrl])

    def tolerances(self, fc: FullCarParams, rtol: float,
                   atol_scale: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(atol, xlim) per state, as the quarter car's (1e6 x scale; 1e9 for controller
        states).

        Parameters
        ----------
        fc : FullCarParams
            The car.
        rtol : float
            Relative tolerance.
        atol_scale : float, optional
            Absolute tolerance relative to each state's scale (default ``rtol``).
        """
        body = np.array([0.01, 0.1, 0.01, 0.1, 0.01, 0.1])
        plant = [plant_scale(p)[2:2 + self.n_corner] for p in fc.corners]
        ctrl = [self.corner_scale(p) for p in fc.corners]
        scale = np.concatenate([body, *plant, *ctrl])
        n_plant = 6 + 4 * self.n_corner
        atol = (rtol if atol_scale is None else atol_scale) * scale
        xlim = 1e6 * scale * np.where(np.arange(scale.size) < n_plant, 1.0, 1e3)
        return atol, xlim


def corner_names(per_corner: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(f"{n}_{w}" for w in CORNERS for n in per_corner)


def _passive() -> FullCarSystem:
    rhs, outputs, n_wk = compiled_pair("passive", passive=True)
    return FullCarSystem(
        "passive", "passive full car: spring, damper and tire at every corner",
        BODY_STATES + corner_names(("xu", "vu")),
        BODY_OUTPUTS + corner_names(PASSIVE_CORNER_OUTPUTS),
        Compiled("fullcar_passive", rhs, outputs), lambda prm: _pack_quarter(prm),
        lambda prm: np.zeros(0), lambda prm: np.zeros(0), 2, 0, n_wk, "passive")


def _pack_quarter(prm: Params) -> np.ndarray:

    return pack(prm)


def _controlled(ctrl: Controller) -> FullCarSystem:
    law = ctrl.law
    rhs, outputs, n_wk = compiled_pair(law.name, law=law.law, signals=law.signals,
                                       mask=law.mask, nc=len(ctrl.state_names),
                                       n_sig=len(ctrl.signal_names), n_work=law.n_work)
    name = "closed_loop" if law.name == "nac" else f"loop_{law.name}"
    return FullCarSystem(
        ctrl.name, ctrl.description + " (at every corner, decentralised)",
        BODY_STATES + corner_names(("xu", "vu", "PL", "Av")) + corner_names(ctrl.state_names),
        BODY_OUTPUTS + corner_names(CORNER_OUTPUTS + ctrl.signal_names),
        _compiled(f"fullcar_{name}", rhs, outputs),
        lambda prm, c=ctrl: c.parameter_vector(effective_params(c, prm)), ctrl.initial_state,
        ctrl.state_scale, 4, len(ctrl.state_names), n_wk, ctrl.name, ctrl)


def _modal_sky() -> FullCarSystem:
    mask = np.array([1.0 if m in _SKY_MEASURES else 0.0 for m in MEASURABLE])
    rhs, outputs, n_wk = compiled_pair(MODAL_SKY, corner_u=modal_sky_u,
                                       corner_signals=modal_sky_signals, mask=mask, nc=0,
                                       n_sig=len(SKY_SIGNALS), n_work=0)
    sky = get_controller("skyhook")
    return FullCarSystem(
        MODAL_SKY, "modal skyhook on heave, pitch and roll (body rates from an IMU), the "
        "corner forces tracked through PL as the quarter-car skyhook",
        BODY_STATES + corner_names(("xu", "vu", "PL", "Av")),
        BODY_OUTPUTS + corner_names(CORNER_OUTPUTS + SKY_SIGNALS),
        _compiled(f"fullcar_{MODAL_SKY}", rhs, outputs), sky.pack,
        lambda prm: np.zeros(0), lambda prm: np.zeros(0), 4, 0, n_wk, "skyhook", None)


def _modal_nac() -> FullCarSystem:
    ctrl = get_controller("nac")
    law = ctrl.law
    rhs, outputs, n_wk = compiled_pair(MODAL_NAC, corner_u=modal_nac_u,
                                       corner_signals=modal_nac_signals,
                                       mask=law.mask, nc=len(ctrl.state_names),
                                       n_sig=len(ctrl.signal_names), n_work=law.n_work)
    return FullCarSystem(
        MODAL_NAC, "warp-free NAC: the corners' targets split into heave, pitch and roll "
        "(vehicle/modal.py), the NAC at every corner",
        BODY_STATES + corner_names(("xu", "vu", "PL", "Av")) + corner_names(ctrl.state_names),
        BODY_OUTPUTS + corner_names(CORNER_OUTPUTS + ctrl.signal_names),
        _compiled(f"fullcar_{MODAL_NAC}", rhs, outputs),
        lambda prm, c=ctrl: c.parameter_vector(effective_params(c, prm)), ctrl.initial_state,
        ctrl.state_scale, 4, len(ctrl.state_names), n_wk, "nac", ctrl)


def _mpc_wheelbase() -> FullCarSystem:
    ctrl = get_controller("mpc_preview")
    law = ctrl.law
    u, sig = corner_functions(law.law, law.signals, len(ctrl.signal_names))
    rhs, outputs, n_wk = compiled_pair(MPC_WHEELBASE, corner_u=u, corner_signals=sig,
                                       mask=law.mask, nc=len(ctrl.state_names),
                                       n_sig=len(ctrl.signal_names) + len(WHEELBASE_SIGNALS),
                                       n_work=law.n_work, preview=wheelbase_preview)
    return FullCarSystem(
        MPC_WHEELBASE, "constrained MPC at every corner, the rear ones with wheelbase preview "
        "(the front wheels' road, wheelbase / speed earlier; vehicle/wheelbase.py)",
        BODY_STATES + corner_names(("xu", "vu", "PL", "Av")) + corner_names(ctrl.state_names),
        BODY_OUTPUTS + corner_names(CORNER_OUTPUTS + ctrl.signal_names + WHEELBASE_SIGNALS),
        _compiled(f"fullcar_{MPC_WHEELBASE}", rhs, outputs),
        lambda prm, c=ctrl: c.parameter_vector(effective_params(c, prm)), ctrl.initial_state,
        ctrl.state_scale, 4, len(ctrl.state_names), n_wk, ctrl.name, ctrl,
        gains_of=ctrl.name, wheelbase_preview=True)


_COMPILED: dict[tuple[str, Any], Compiled] = {}


def _compiled(name: str, rhs, outputs) -> Compiled:
    if (name, rhs) not in _COMPILED:
        _COMPILED[name, rhs] = Compiled(name, rhs, outputs)
    return _COMPILED[name, rhs]


_SYSTEMS: dict[Any, FullCarSystem] = {}


class _Names(Sequence[str]):
    """The full-car systems' names, read from the controller registry at each access."""

    def _names(self) -> tuple[str, ...]:
        return ("passive", *controller_names(), MODAL_SKY, MODAL_NAC, MPC_WHEELBASE)

    def __getitem__(self, i):
        return self._names()[i]

    def __len__(self) -> int:
        return len(self._names())

    def __contains__(self, name: object) -> bool:
        return name in self._names()

    def __repr__(self) -> str:
        return repr(self._names())


SYSTEM_NAMES: Sequence[str] = _Names()
"""Every full-car system: the passive car, each registered controller per corner, the
modal skyhook, the warp-free NAC and the MPC with wheelbase preview (a live, read-only view
of the registry)."""


def get_full_system(name: str) -> FullCarSystem:
    """The full-car system ``name`` (built on first use); a clear error for an unknown one.

    Parameters
    ----------
    name : str
        One of :data:`SYSTEM_NAMES` (case-insensitive).
    """
    if not isinstance(name, str):
        raise TypeError(f"system must be a string naming one of {', '.join(SYSTEM_NAMES)} "
                        f"(got {type(name).__name__})")
    key = name.lower()
    if key not in SYSTEM_NAMES:
        raise ValueError(f"unknown full-car system {name!r}; choose one of "
                         f"{', '.join(SYSTEM_NAMES)}")
    if key in ("passive", MODAL_SKY, MODAL_NAC, MPC_WHEELBASE):
        if key not in _SYSTEMS:
            _SYSTEMS[key] = {"passive": _passive, MODAL_SKY: _modal_sky,
                             MODAL_NAC: _modal_nac, MPC_WHEELBASE: _mpc_wheelbase}[key]()
        return _SYSTEMS[key]
    ctrl = get_controller(key)
    if ctrl not in _SYSTEMS:  # keyed by the controller: one registered again is rebuilt
        _SYSTEMS[ctrl] = _controlled(ctrl)
    return _SYSTEMS[ctrl]


def resolve_road4(case: int | None, road: Road | Road4 | None) -> Road4:
    """The four-wheel road: a Road4 as given, a Road (or Case n) under all four wheels in
    phase; neither: Case 1 in phase.

    Parameters
    ----------
    case : int or None
        The paper's Case 1-4.
    road : Road4, Road or None
        The road given.
    """

    if isinstance(road, Road4):
        if case is not None:
            raise ValueError("give either case= or road=, not both")
        return road
    if road is not None and not isinstance(road, Road):
        raise TypeError(f"road must be a Road4 (suspensionlab.vehicle.road4) or a Road (the "
                        f"same road under all four wheels) (got {type(road).__name__})")
    return in_phase(resolve_road(case, road))


def initial_state(sysm: FullCarSystem, fc: FullCarParams, x0: Any,
                   xlim: np.ndarray) -> np.ndarray:

    shim = type("S", (), {"initial_state": staticmethod(lambda prm: sysm.initial_state(fc)),
                          "state_names": sysm.state_names, "name": f"the full car {sysm.name}"})
    return quarter_x0(shim, fc, x0, xlim)


def simulate_full(system: str = "passive", case: int | None = None,
                  road: Road | Road4 | None = None, t_end: float = 3.0,
                  params: FullCarParams | Params | dict | None = None, dt_out: float = 1e-3,
                  method: str = "dopri5", rtol: float = 1e-6,
                  atol_scale: float | None = None, max_step: float = 1e-2,
                  dt: float | None = None, backend: str = "numba",
                  scipy_method: str | None = None, max_steps: int = 10_000_000,
                  x0: dict[str, float] | None = None) -> FullCarResult:
    """Simulate the full car: ``simulate(system, vehicle="full", ...)`` lands here.

    Arguments are those of :func:`suspensionlab.sim.simulate` (checked the same way), except:

    Parameters
    ----------
    system : str
        "passive", any registered controller (run at every corner), "skyhook_modal",
        "nac_modal" or "mpc_wheelbase" (:data:`SYSTEM_NAMES`).
    road : Road4 or Road, optional
        A four-wheel road (:mod:`suspensionlab.vehicle.road4`); a Road or ``case`` runs under
        all four wheels in phase (heave input). Default: Case 1 in phase.
    params : FullCarParams, Params or dict, optional
        The car; a quarter-car Params is used at every corner (default geometry); a dict
        holds FullCarParams fields.
    x0 : dict, optional
        Initial values of some states by name (``heave``, ``pitch_rate``, ``xu_fl``, ...).
    case, t_end, dt_out, method, rtol, atol_scale, max_step, dt, backend, scipy_method, max_steps
        As in :func:`suspensionlab.sim.simulate`.

    Returns
    -------
    FullCarResult
    """

    sysm = get_full_system(system)
    method = check_choice("method", method, FULL_CAR_METHODS)
    backend = check_choice("backend", backend, BACKENDS)
    t_end, dt_out, rtol, max_step, dt = check_numbers(t_end, dt_out, rtol, max_step, dt)
    atol_scale, max_steps, scipy_method = check_solver(atol_scale, max_steps, backend, method,
                                                       scipy_method)
    if method == "rk4" and dt is None:
        raise ValueError("method='rk4' on the full car needs an explicit dt (the passive "
                         "quarter car's 1e-4 s, 2e-5 s with a controller), or use dopri5")
    if method != "rk4" and dt is not None:
        raise ValueError("dt is the step of method='rk4'; dopri5 chooses its own steps "
                         "(bound them with max_step)")
    with running(sysm.gains_of or sysm.name):  # a bare gain name is the system's own
        fc = sysm.effective(resolve_fullcar_params(params))
    rd = resolve_road4(case, road)
    for w, p in zip(CORNERS, fc.corners):
        check_gains_of(sysm.name, p)
        check_tire_damping(sysm, [p], f"{w}: ")
    n_signals = len(sysm.state_names) + len(sysm.output_names)
    check_output_size(t_end, dt_out, n_signals)
    atol, xlim = sysm.tolerances(fc, rtol, atol_scale)
    x_init = initial_state(sysm, fc, x0, xlim)
    t_out = output_grid(t_end, dt_out)
    note = road_end_note(rd, float(t_out[-1]))
    bps = rd.breakpoints(float(t_out[-1]))
    explicit = backend == "numba" or scipy_method in ("RK45", "RK23", "DOP853")
    for prm in dict.fromkeys(fc.corners):  # the corners' loops, linearised at rest
        check_work(sysm.quarter, get_system(sysm.quarter).effective(prm), float(t_out[-1]),
                    t_out.size, bps.size, method, dt, max_step, max_steps, explicit)
    p = sysm.pack(fc, rd)
    ra = rd.arrays
    comp = sysm.compiled
    detail = ""
    if backend == "numba" and method == "dopri5":
        X, status, tf, xf, st = interrupt.call(comp.dopri5, x_init, p, ra, t_out, bps, rtol,
                                               atol, xlim, max_step, 1e-12, max_steps,
                                               DP5_TABLEAU, sysm.n_work)
    elif backend == "numba":
        X, status, tf, xf, st = interrupt.call(comp.rk4, x_init, p, ra, t_out, bps, xlim, dt,
                                               max_steps, sysm.n_work)
    else:
        X, status, tf, xf, st, detail = comp.scipy(x_init, p, ra, t_out, bps, rtol, atol,
                                                   xlim, max_step, scipy_method, max_steps)
    if status == INTERRUPTED:
        raise SimulationInterrupted(f"full car {system}", float(tf), float(t_out[-1]),
                                    dict(zip(sysm.state_names, map(float, xf))))
    if status != OK:
        state = dict(zip(sysm.state_names, map(float, xf)))
        if method == "rk4" and status == NONFINITE:
            msg = f"full car {system}: rk4 with dt = {dt:g} s diverged"
        elif status == TOO_MANY:
            msg = f"full car {system}: too many steps (max_steps = {max_steps})"
        else:
            msg = f"full car {system}: {STATUS.get(status, status)}"
            if detail:
                msg += f" ({detail})"
        raise SimulationError(msg, float(tf), state)
    stats = SolverStats(scipy_method if backend == "scipy" else method, backend, int(st[0]),
                        None if st[1] < 0 else int(st[1]), int(st[2]))
    Y = comp.outputs_on_grid(t_out, X, p, ra, len(sysm.output_names))
    return build_full_result(sysm, rd, fc, t_out, X, Y, stats,
                             {"road_held_after_s": note} if note is not None else {})


def road_end_note(rd: Road4, t_end: float) -> float | None:
    import warnings

    end = rd.end_time()
    if t_end > end + 1e-9 * max(1.0, abs(end)):
        warnings.warn(f"road {rd.name!r}: a wheel's table road ends at t = {end:g} s, before "
                      f"t_end = {t_end:g} s; past it that road holds its last value",
                      RuntimeWarning, stacklevel=3)
        return float(end)
    return None


def build_full_result(sysm: FullCarSystem, rd: Road4, fc: FullCarParams, t_out, X, Y,
                      stats, diagnostics: dict[str, Any]) -> FullCarResult:
    """A FullCarResult from the states X and outputs Y on the grid t_out."""
    sig: dict[str, np.ndarray] = {"t": t_out}
    for i, name in enumerate(sysm.state_names):
        sig[name] = X[:, i]
    for i, name in enumerate(sysm.output_names):
        sig[name] = Y[:, i]
    for w in CORNERS:
        for c in ("PL", "Av", "u"):
            sig.setdefault(f"{c}_{w}", np.zeros_like(t_out))
    known = {"t", *BODY_STATES, "heave_acc", "pitch_acc", "roll_acc",
             *(f"{c}_{w}" for w in CORNERS for c in CORNER_COLUMNS)}
    extra = tuple(n for n in sig if n not in known)
    return FullCarResult(sysm.name, rd, fc, sig, stats, extra, dict(diagnostics))


__all__ = ["FullCarSystem", "SYSTEM_NAMES", "get_full_system", "simulate_full",
           "resolve_road4"]
