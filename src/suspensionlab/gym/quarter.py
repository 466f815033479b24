"""The quarter car as a gymnasium environment: the ECU loop of docs/hardware.md, one step per
sample, with the agent in the controller's place (docs/gym.md).

Observation (float32, SI): the four sensor readings of the ECU at t_k, with their noise and
ADC (:mod:`suspensionlab.hardware.options`): travel ST (m), body and wheel accelerations
as, au (m/s^2), load pressure PL (Pa). Action (float32): the valve current command (mA)
within +-u_max (the rated current by default); it goes through the DAC and reaches the valve
after ``delay_samples``, held over the sample (zero-order hold) while the plant (eqs. 1-10)
is integrated by the same compiled DP5(4) as every sampled run.

Reward per step (:class:`Reward`, configurable): minus the squared Wk-weighted body
acceleration (ISO 2631-1, streamed through the standard's filter) over its reference, minus
the squared dynamic tire load (F_contact - W) / W over its reference, minus a penalty while
the travel is beyond ST_C or ST_E and while the wheel is off the road. The sum over an
episode is thus a (negative) weighted mean square of the arena's comfort and road-holding
scores, with the same limits the tuner constrains.

An episode is a road (``"iso:C@20:len=100"`` by default, the seed drawn from the
environment's own generator at ``reset(seed=...)``; any road spec of
:func:`suspensionlab.road.parse_road_spec`) driven to its end; it terminates early only if
the plant integration fails (non-finite state).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from typing import Any

import gymnasium as gym
import numpy as np

from ..controllers.base import BASE_OUTPUTS
from ..hardware import Hardware
from ..hardware.ecu import quantise, sos_step
from ..hardware.options import ADC_RANGES
from ..infra.checks import shown
from ..model.layout import U_EXT, pack
from ..model.params import Params
from ..model.plant import N_PLANT, contact_force, tire_force
from ..numerics.engine import DP5_TABLEAU, OK
from ..numerics.jit import jit
from ..presets import resolve_params
from ..road.events import parse_road_spec
from ..road.profile import road_eval
from ..scoring import comfort
from ..sim.results import SolverStats
from ..sim.sampled import OPEN_LOOP, open_loop_rhs, resolve_hardware
from ..sim.simulate import build_result
from ..sim.systems import PLANT_STATES, plant_scale
from .checks import (
    MAX_T_END,
    check_action,
    check_can_step,
    check_no_preview,
    check_reset,
    check_t_end,
)

OBSERVATIONS = ("ST", "as", "au", "PL")


@jit
def _observe_kernel(t, x, p, road, sos, zi, noise, q, ranges, u_app, W, m, row):
    """The sensor readings m (ST, as, au, PL with noise and ADC) at t, the recorded row (t,
    the plant state, xr, vr, F_Dt, F_contact, Rh, ST, as, u) and the Wk-weighted body
    acceleration, streamed through the second-order sections sos (state zi, direct form II
    transposed; no sections: unweighted)."""
    dx = np.zeros(N_PLANT)
    p[U_EXT] = u_app
    open_loop_rhs(t, t, x, p, road, dx, np.zeros(1))
    xr, vr = road_eval(t, t, road[0], road[1], road[2], road[3])
    f_dt = tire_force(x[2], x[3], xr, vr, p)
    f_c = W + contact_force(f_dt, p)
    m[0] = x[0] - x[2]
    m[1] = dx[1]
    m[2] = dx[3]
    m[3] = x[4]
    for i in range(4):  # a sensor saturates at its range, with or without an ADC
        m[i] = quantise(min(max(m[i] + noise[i], -ranges[i]), ranges[i]), q[i], ranges[i])
    v = sos_step(sos, zi, dx[1])
    row[0] = t
    for i in range(N_PLANT):
        row[1 + i] = x[i]
    row[7] = xr
    row[8] = vr
    row[9] = f_dt
    row[10] = f_c
    row[11] = -f_dt / W
    row[12] = x[0] - x[2]
    row[13] = dx[1]
    row[14] = u_app
    return v


@dataclass(frozen=True)
class Reward:
    """Weights and references of the per-step reward (module docstring).

    Parameters
    ----------
    comfort_weight : float
        Weight of the comfort term.
    comfort_ref : float
        Reference of the Wk-weighted body acceleration (ISO 2631-1), m/s^2.
    holding_weight : float
        Weight of the road-holding term.
    holding_ref : float
        Reference of the dynamic tire load (F_contact - W) / W (dimensionless).
    travel_penalty : float
        Penalty per step with the travel beyond ST_C or ST_E.
    liftoff_penalty : float
        Penalty per step with the wheel off the road.
    """

    comfort_weight: float = 1.0
    comfort_ref: float = 1.0  # m/s^2, Wk-weighted
    holding_weight: float = 1.0
    holding_ref: float = 0.1  # dynamic tire load / W
    travel_penalty: float = 10.0  # per step beyond ST_C or ST_E
    liftoff_penalty: float = 10.0  # per step in the air

    def __post_init__(self) -> None:
        # the references divide: each must be > 0; weights and penalties >= 0, all finite
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
                raise TypeError(f"Reward.{f.name} must be a number (got {shown(v)})")
            ref = f.name.endswith("_ref")
            if not math.isfinite(float(v)) or (float(v) <= 0 if ref else float(v) < 0):
                raise ValueError(f"Reward.{f.name} must be a finite number "
                                 f"{'> 0 (it divides)' if ref else '>= 0'} (got {v!r})")

    def __call__(self, aw: float, tire: float, beyond: bool, air: bool) -> float:
        return -(self.comfort_weight * (aw / self.comfort_ref) ** 2
                 + self.holding_weight * (tire / self.holding_ref) ** 2
                 + self.travel_penalty * beyond + self.liftoff_penalty * air)


class QuarterCarEnv(gym.Env):
    """``suspensionlab/QuarterCar-v0``: the electrohydraulic quarter car behind an ECU.

    Parameters
    ----------
    road : str
        Road spec (:func:`suspensionlab.road.parse_road_spec`); a seeded road draws its
        seed from the environment's generator at each reset unless it gives ``:seed=``.
    params : Params, dict or preset name, optional
        The plant.
    hardware : Hardware or profile name
        Rate, delay, rated current, noise and converters (default ``"ecu-1kHz"``); the
        estimator field does not apply (the agent sees the sensors).
    t_end : float, optional
        Episode length, s (default: the road's input end, or 3 s for a Case).
    reward : Reward, optional
        The reward's references and penalties (default :class:`Reward`).

    Notes
    -----
    The observation is float32[4], in the order of :data:`OBSERVATIONS`, each reading as
    the ECU's ADC gives it (noise, quantisation, saturation at the range of
    :data:`suspensionlab.hardware.options.ADC_RANGES`):

    - ``obs[0]`` ST: suspension travel xs - xu, m (range +-0.1 m);
    - ``obs[1]`` as: body (sprung-mass) acceleration, m/s^2 (+-50 m/s^2);
    - ``obs[2]`` au: wheel (unsprung-mass) acceleration, m/s^2 (+-500 m/s^2);
    - ``obs[3]`` PL: actuator load pressure, Pa (+-25e6 Pa).

    The action is float32[1]: the valve current command u, mA, within +-u_max
    (``hardware.u_max_mA``).
    """

    metadata = {"render_modes": []}

    def __init__(self, road: str = "iso:C@20:len=100", params: Params | dict | str | None = None,
                 hardware: Hardware | str = "ecu-1kHz", t_end: float | None = None,
                 reward: Reward | None = None):

        self.params = resolve_params(params)
        self.hardware = resolve_hardware(hardware, self.params)
        check_no_preview(self.hardware)
        if self.hardware.u_max_mA is None:
            raise ValueError("hardware.u_max_mA: an environment needs a current rating (the "
                             "action space is bounded)")
        self.spec_text = road
        self._road_spec = parse_road_spec(road)
        end = self._road_spec.default_t_end() if t_end is None else check_t_end(t_end)
        if not (math.isfinite(end) and 0 < end <= MAX_T_END):
            raise ValueError(f"t_end must be in (0, {MAX_T_END:g}] s (got {end!r}: the road's "
                             "length; give t_end)")
        self._done: bool | None = None  # None before the first reset (check_can_step)
        self.ts = 1.0 / float(self.hardware.rate_hz)
        self.n_steps = max(1, int(round(end / self.ts)))
        self.reward_fn = reward or Reward()
        u = float(self.hardware.u_max_mA)
        self.action_space = gym.spaces.Box(-u, u, (1,), np.float32)
        hi = np.array(ADC_RANGES, dtype=np.float32)
        self.observation_space = gym.spaces.Box(-hi, hi, (4,), np.float32)
        self._p = pack(self.params)
        sc = plant_scale(self.params)
        self._atol = 1e-7 * sc
        self._xlim = 1e6 * sc
        hw = self.hardware
        self._sigma = (np.array(hw.noise.sigmas(hw.rate_hz)) if hw.noise is not None
                       else np.zeros(4))
        self._q = (2.0 * np.array(ADC_RANGES) / 2.0 ** hw.adc_bits if hw.adc_bits
                   else np.zeros(4))
        self._dac = 2.0 * u / 2.0 ** hw.dac_bits if hw.dac_bits else 0.0
        fs = float(hw.rate_hz)
        # Wk streamed through the standard's filter (none below its 800 Hz minimum rate)
        self._sos = (comfort.weighting_sos("Wk", fs) if fs >= comfort.min_sample_rate("Wk")
                     else np.zeros((0, 6)))
        self._ranges = np.array(ADC_RANGES)
        self._W = float(self.params.W)
        self.record = False

    # -- gymnasium API ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: a new road (seeded), the car at rest; returns (observation, info).

        Parameters
        ----------
        seed : int, optional
            Seeds the environment's generator (sensor noise, and the road's seed unless the road
            spec fixes one), as ``gymnasium.Env.reset``.
        options : dict, optional
            None or empty: the environment has no reset options (any option is refused).
        """
        check_reset(seed, options)
        super().reset(seed=seed)
        sp = self._road_spec
        road_seed = (sp.kwargs.get("seed", 0) if sp.seed_given else
                     int(self.np_random.integers(0, 2**31 - 1)))
        self.road_seed = road_seed
        self.road = sp.build(road_seed)
        self._ra = self.road.arrays
        self._bps = self.road.breakpoints(self.n_steps * self.ts)
        self._ibp = 0
        self.x = np.zeros(N_PLANT)
        self.k = 0
        self._buf = [0.0] * (self.hardware.delay_samples + 1)
        self.u_applied = 0.0
        self._zi = np.zeros((self._sos.shape[0], 2))
        self._trace: list[np.ndarray] = []
        obs, info = self._observe()
        if self.record:
            self._trace.append(info["row"])
        self._done = False
        return obs, {k: v for k, v in info.items() if k != "row"}

    def step(self, action):
        """One sample: the command through the DAC and the delay, the plant integrated over
        the sample; returns (observation, reward, terminated, truncated, info).

        Parameters
        ----------
        action : array_like of 1 float
            The valve current command, mA (clipped to +-u_max, then the DAC).
        """
        check_can_step(self)
        a = check_action(action, self.action_space.shape, "one finite valve current in mA")
        u_max = float(self.hardware.u_max_mA)
        cmd = quantise(min(max(float(a[0]), -u_max), u_max), self._dac, u_max)
        d = self.hardware.delay_samples
        self._buf[self.k % (d + 1)] = cmd
        self.u_applied = self._buf[(self.k - d) % (d + 1)] if self.k >= d else 0.0
        t0, t1 = self.k * self.ts, (self.k + 1) * self.ts
        while self._ibp < self._bps.shape[0] and self._bps[self._ibp] <= t0:
            self._ibp += 1
        j = self._ibp
        while j < self._bps.shape[0] and self._bps[j] < t1:
            j += 1
        self._p[U_EXT] = self.u_applied
        X, status, _, _, _ = OPEN_LOOP.dopri5(
            self.x, self._p, self._ra, np.array([t0, t1]), self._bps[self._ibp:j], 1e-7,
            self._atol, self._xlim, self.ts, 1e-14, 10**6, DP5_TABLEAU, 1)
        self.k += 1
        if status != OK:
            self._done = True
            obs = np.zeros(4, dtype=np.float32)
            return obs, -1e3, True, False, {"diverged": True, "t": t1}
        self.x = X[1].copy()
        obs, info = self._observe()
        if self.record:
            self._trace.append(info["row"])
        prm = self.params
        st = self.x[0] - self.x[2]
        reward = self.reward_fn(info["aw"], info["tire_load"],
                                st <= prm.ST_C or st >= prm.ST_E, info["F_contact"] <= 0.0)
        truncated = self.k >= self.n_steps
        self._done = truncated
        return obs, float(reward), False, truncated, {k: v for k, v in info.items()
                                                      if k != "row"}

    # -- internals --------------------------------------------------------------------------
    def _observe(self):
        m = np.empty(4)
        row = np.empty(15)
        aw = _observe_kernel(self.k * self.ts, self.x, self._p, self._ra, self._sos, self._zi,
                             self._sigma * self.np_random.standard_normal(4), self._q,
                             self._ranges, self.u_applied, self._W, m, row)
        info = {"t": row[0], "state": dict(zip(PLANT_STATES, map(float, self.x))),
                "u_applied": self.u_applied, "aw": aw, "tire_load": (row[10] - self._W)
                / self._W, "F_contact": row[10], "row": row}
        return m.astype(np.float32), info

    def result(self):
        """The episode so far as a :class:`~suspensionlab.sim.results.Result` (set ``record =
        True`` before ``reset``): the arena's scores apply to it."""
        from types import SimpleNamespace


        if not self._trace:
            raise ValueError("no recorded episode: set env.record = True before reset()")
        A = np.array(self._trace)
        # a row is observed at t_k with the current of [t_k-1, t_k); a Result's u at t_k is
        # the current from t_k on (as every simulation's): shift it by one sample
        A[:-1, 14] = A[1:, 14]
        sysm = SimpleNamespace(name="gym", state_names=PLANT_STATES, output_names=BASE_OUTPUTS,
                               is_controller=False)
        return build_result(sysm, self.road, self.params, A[:, 0], A[:, 1:7], A[:, 7:],
                            SolverStats(f"gym {self.ts:g} s", "numba", self.k, 0, 0))
