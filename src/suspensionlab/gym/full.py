"""The full car as a gymnasium environment: four ECU corner loops and the agent in the four
controllers' place (docs/gym.md, "FullCar-v0").

Observation (float32, SI, :data:`FULL_OBSERVATIONS`): at every corner fl, fr, rl, rr the
four sensors of the hardware loop (docs/hardware.md), as :class:`~.quarter.QuarterCarEnv`
reads them: travel ST (m), the body-point acceleration as above the corner and the wheel
acceleration au (m/s^2), the load pressure PL (Pa); then (``gyros=True``, the default) the
body's pitch and roll rates (rad/s) from a two-axis MEMS gyro at the CG. Noise and the ADC
follow the hardware (:mod:`suspensionlab.hardware.options`); the gyro's noise density is
0.014 deg/s/sqrt(Hz) and its range +-250 deg/s (a Bosch BMI088-class part: assumed values,
:data:`GYRO_NOISE_DPS_RTHZ`, :data:`GYRO_RANGE`). A reading saturates at its range.

Action (float32[4]): the four valve current commands (mA) within +-u_max (the corners'
rated current), each through the DAC and ``delay_samples`` of delay, held over the sample
while the full car (docs/vehicle.md, eqs. V1-V5 on eqs. 1-10 at every corner) is integrated
by the compiled DP5(4) of the engine on the full car's open-loop plant
(:func:`suspensionlab.vehicle.fullcar.open_loop_pair`).

Reward per step (:class:`~.quarter.Reward`, the same fields as the quarter car's): minus the
squared ISO 2631-1 vibration total value at the seat point (Wk on the seat's vertical
acceleration, We on roll and pitch, streamed through the standard's filters, with the
multiplying factors of :mod:`suspensionlab.vehicle.comfort`) over ``comfort_ref``, minus
the mean over the four wheels of the squared dynamic tire load over ``holding_ref``, minus
``travel_penalty`` per corner beyond ST_C or ST_E and ``liftoff_penalty`` per wheel off the
road.

An episode is a full-car road spec (:mod:`suspensionlab.studies.compare.full`: ISO 8608 left and
right tracks with a seed drawn at ``reset(seed=...)`` unless the spec has ``:seed=``, events
and Cases with ``:wheels=``) driven to its end; it terminates early only if the integration
fails.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np

from ..hardware import Hardware
from ..hardware.ecu import sos_step
from ..hardware.options import ADC_RANGES
from ..model.layout import U_EXT
from ..numerics.engine import DP5_TABLEAU, OK, Compiled
from ..numerics.jit import jit
from ..scoring import comfort
from ..sim.results import SolverStats
from ..sim.sampled import resolve_hardware
from ..vehicle.comfort import K_FACTORS, SEAT_X, SEAT_Y, check_seat, vehicle_scores
from ..vehicle.fullcar import (
    BODY_OUTPUTS,
    CORNER_OUTPUTS,
    FC_HEADER,
    FC_STRIDE,
    N_ACTIVE,
    N_CO,
    open_loop_pair,
)
from ..vehicle.modal import MODAL_NAC
from ..vehicle.params import CORNERS, FullCarParams, resolve_fullcar_params
from ..vehicle.road4 import full_road, parse_full_spec, split_wheels
from ..vehicle.simulate import (
    BODY_STATES,
    MODAL_SKY,
    build_full_result,
    corner_names,
    get_full_system,
)
from ..vehicle.wheelbase import MPC_WHEELBASE
from .checks import (
    MAX_T_END,
    check_action,
    check_can_step,
    check_no_preview,
    check_reset,
    check_t_end,
)
from .policies import ControllerPolicy, episode
from .quarter import OBSERVATIONS, Reward

#: gyro noise density (deg/s/sqrt(Hz)) and range (rad/s, 250 deg/s): assumed, a Bosch
#: BMI088-class MEMS gyro
GYRO_NOISE_DPS_RTHZ = 0.014
GYRO_RANGE = math.radians(250.0)
#: The full-car systems that are not one controller per corner, and why a policy cannot run
#: them.
FULL_ONLY = {MODAL_SKY: " (the modal skyhook reads the body's rates)",
             MODAL_NAC: " (the warp-free NAC couples the corners' targets)",
             MPC_WHEELBASE: ", which do not give the front wheels' road the wheelbase preview "
                            "needs; FullCarPolicy('mpc', env) runs the MPC without it"}
FULL_OBSERVATIONS = tuple(f"{s}_{w}" for w in CORNERS for s in OBSERVATIONS)
"""The corners' sensors, corner by corner (ST_fl, as_fl, au_fl, PL_fl, ST_fr, ...)."""
GYROS = ("pitch_rate", "roll_rate")

_OPEN: list[Any] = []


def open_loop() -> tuple[Compiled, int]:
    """The full car's open-loop plant (held currents), compiled once per process."""
    if not _OPEN:
        rhs, outputs, n_wk = open_loop_pair()
        _OPEN.append((Compiled("fullcar_open_loop", rhs, outputs), n_wk))
    return _OPEN[0]


@jit
def _read(raw, noise, q, ranges, m):
    """m = the readings: raw + noise through a mid-tread converter of step q (q = 0: none),
    saturating at +-ranges (as hardware.ecu.quantise, then the sensor's range)."""
    for i in range(raw.shape[0]):
        v = min(max(raw[i] + noise[i], -ranges[i]), ranges[i])
        if q[i] > 0.0:
            v = q[i] * math.floor(v / q[i] + 0.5)
        m[i] = v


class FullCarEnv(gym.Env):
    """``suspensionlab/FullCar-v0``: the full car with four electrohydraulic corners behind
    their ECUs (module docstring).

    Parameters
    ----------
    road : str
        A full-car road spec (``iso:C@20:len=100``, ``pothole:0.04x1.0@15:wheels=fl``, ...).
    params : FullCarParams, Params or dict, optional
        The car (a quarter-car Params: every corner).
    hardware : Hardware or profile name
        Rate, delay, rated current, noise and converters (default ``"ecu-1kHz"``, rated from
        the front-left corner); the same at every corner.
    t_end : float, optional
        Episode length, s (default: the road's input end, 3 s for a Case).
    reward : Reward, optional
    gyros : bool
        Append the pitch and roll rate gyros to the observation.
    seat : (float, float)
        The seat point (m from the CG, x forward, y left) of the comfort reward.

    Notes
    -----
    The observation is float32[18] (float32[16] with ``gyros=False``), in the order of
    :data:`FULL_OBSERVATIONS` then :data:`GYROS`, each reading as the ECU's ADC gives it
    (noise, quantisation, saturation at its range). For corner i = 0, 1, 2, 3 (fl, fr, rl,
    rr):

    - ``obs[4 i]`` ST_<corner>: suspension travel, m (range +-0.1 m);
    - ``obs[4 i + 1]`` as_<corner>: acceleration of the body point above the corner, m/s^2
      (+-50 m/s^2);
    - ``obs[4 i + 2]`` au_<corner>: wheel acceleration, m/s^2 (+-500 m/s^2);
    - ``obs[4 i + 3]`` PL_<corner>: actuator load pressure, Pa (+-25e6 Pa);
    - ``obs[16]`` pitch_rate: body pitch rate (nose down > 0), rad/s (+-250 deg/s);
    - ``obs[17]`` roll_rate: body roll rate (left side up > 0), rad/s (+-250 deg/s).

    The action is float32[4]: the valve current commands of fl, fr, rl, rr, mA, each within
    +-u_max (``hardware.u_max_mA``).
    """

    metadata = {"render_modes": []}

    def __init__(self, road: str = "iso:C@20:len=100",
                 params: FullCarParams | dict | None = None,
                 hardware: Hardware | str = "ecu-1kHz", t_end: float | None = None,
                 reward: Reward | None = None, gyros: bool = True,
                 seat: tuple[float, float] = (SEAT_X, SEAT_Y)):

        self.params = resolve_fullcar_params(params)
        self.hardware = resolve_hardware(hardware, self.params.fl)
        check_no_preview(self.hardware)
        if self.hardware.u_max_mA is None:
            raise ValueError("hardware.u_max_mA: an environment needs a current rating (the "
                             "action space is bounded)")
        if not isinstance(gyros, bool):
            raise ValueError(f"gyros must be True or False (got {gyros!r})")
        self.spec_text = road
        self._road_spec = parse_full_spec(road)
        self._wheels = split_wheels(road)[1]
        end = self._road_spec.default_t_end() if t_end is None else check_t_end(t_end)
        if not (math.isfinite(end) and 0 < end <= MAX_T_END):
            raise ValueError(f"t_end must be a number of seconds in (0, {MAX_T_END:g}] (got "
                             f"{end!r}: the road's length; give t_end)")
        self._done: bool | None = None  # None before the first reset (check_can_step)
        self.ts = 1.0 / float(self.hardware.rate_hz)
        self.n_steps = max(1, int(round(float(end) / self.ts)))
        self.reward_fn = reward or Reward()
        self.gyros = gyros
        self.seat = check_seat(seat)
        u = float(self.hardware.u_max_mA)
        self.action_space = gym.spaces.Box(-u, u, (4,), np.float32)
        ranges = np.tile(np.array(ADC_RANGES), 4)
        if gyros:
            ranges = np.concatenate([ranges, [GYRO_RANGE, GYRO_RANGE]])
        self._ranges = ranges
        n_obs = ranges.size
        self.observation_space = gym.spaces.Box(-ranges.astype(np.float32),
                                                ranges.astype(np.float32), (n_obs,),
                                                np.float32)
        self._comp, self._n_wk = open_loop()
        sysm = get_full_system("skyhook")  # the same plant states and scales
        self._p = sysm.pack(self.params)
        atol, xlim = sysm.tolerances(self.params, 1e-7)
        self._atol = atol[:N_ACTIVE].copy()
        self._xlim = xlim[:N_ACTIVE].copy()
        stride = int(self._p[FC_STRIDE])
        self._u_idx = np.array([FC_HEADER + i * stride + U_EXT for i in range(4)])
        hw = self.hardware
        fs = float(hw.rate_hz)
        sig = np.array(hw.noise.sigmas(fs)) if hw.noise is not None else np.zeros(4)
        sigma = np.tile(sig, 4)
        q = (np.tile(2.0 * np.array(ADC_RANGES) / 2.0 ** hw.adc_bits, 4) if hw.adc_bits
             else np.zeros(16))
        if gyros:
            g = (math.radians(GYRO_NOISE_DPS_RTHZ) * math.sqrt(0.5 * fs)
                 if hw.noise is not None else 0.0)
            sigma = np.concatenate([sigma, [g, g]])
            qg = 2.0 * GYRO_RANGE / 2.0 ** hw.adc_bits if hw.adc_bits else 0.0
            q = np.concatenate([q, [qg, qg]])
        self._sigma, self._q = sigma, q
        self._dac = 2.0 * u / 2.0 ** hw.dac_bits if hw.dac_bits else 0.0
        ok = fs >= comfort.min_sample_rate("Wk")
        self._sos_k = comfort.weighting_sos("Wk", fs) if ok else np.zeros((0, 6))
        self._sos_e = comfort.weighting_sos("We", fs) if ok else np.zeros((0, 6))
        self._W = np.array([c.W for c in self.params.corners])
        self._st_c = np.array([c.ST_C for c in self.params.corners])
        self._st_e = np.array([c.ST_E for c in self.params.corners])
        self._out = np.empty(len(BODY_OUTPUTS) + 4 * N_CO)
        self._dx = np.empty(N_ACTIVE)
        self._wk = np.empty(self._n_wk)
        self._raw = np.empty(n_obs)
        self._m = np.empty(n_obs)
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
        self.road_seed = (sp.kwargs.get("seed", 0) if sp.seed_given else
                          int(self.np_random.integers(0, 2**31 - 1)))
        fc = self.params
        self.road = full_road(self.spec_text, self.road_seed, fc.wheelbase,
                              0.5 * (fc.track_f + fc.track_r))
        self._ra = self.road.arrays
        self._bps = self.road.breakpoints(self.n_steps * self.ts)
        self._ibp = 0
        self.x = np.zeros(N_ACTIVE)
        self.k = 0
        self._buf = np.zeros((self.hardware.delay_samples + 1, 4))
        self.u_applied = np.zeros(4)
        self._p[self._u_idx] = 0.0
        self._zk = np.zeros((self._sos_k.shape[0], 2))
        self._ze = np.zeros((2, self._sos_e.shape[0], 2))
        self._trace: list[np.ndarray] = []
        obs, info = self._observe()
        self._done = False
        return obs, info

    def step(self, action):
        """One sample: the command through the DAC and the delay, the car integrated over
        the sample; returns (observation, reward, terminated, truncated, info).

        Parameters
        ----------
        action : array_like of 4 float
            The valve current commands fl, fr, rl, rr, mA (clipped to +-u_max, then the DAC).
        """
        check_can_step(self)
        a = check_action(action, self.action_space.shape,
                         "four finite valve currents in mA (fl, fr, rl, rr)")
        u_max = float(self.hardware.u_max_mA)
        cmd = np.clip(a, -u_max, u_max)
        if self._dac > 0:
            cmd = self._dac * np.floor(cmd / self._dac + 0.5)
        d = self.hardware.delay_samples
        self._buf[self.k % (d + 1)] = cmd
        self.u_applied = (self._buf[(self.k - d) % (d + 1)].copy() if self.k >= d
                          else np.zeros(4))
        t0, t1 = self.k * self.ts, (self.k + 1) * self.ts
        while self._ibp < self._bps.shape[0] and self._bps[self._ibp] <= t0:
            self._ibp += 1
        j = self._ibp
        while j < self._bps.shape[0] and self._bps[j] < t1:
            j += 1
        self._p[self._u_idx] = self.u_applied
        X, status, _, _, _ = self._comp.dopri5(
            self.x, self._p, self._ra, np.array([t0, t1]), self._bps[self._ibp:j], 1e-7,
            self._atol, self._xlim, self.ts, 1e-14, 10**6, DP5_TABLEAU, self._n_wk)
        self.k += 1
        if status != OK:
            self._done = True
            obs = np.zeros(self.observation_space.shape, dtype=np.float32)
            return obs, -1e3, True, False, {"diverged": True, "t": t1}
        self.x = X[1].copy()
        obs, info = self._observe()
        rw = self.reward_fn
        beyond = int(np.sum((info["ST"] <= self._st_c) | (info["ST"] >= self._st_e)))
        air = int(np.sum(info["F_contact"] <= 0.0))
        reward = -(rw.comfort_weight * (info["av"] / rw.comfort_ref) ** 2
                   + rw.holding_weight * float(np.mean((info["tire_load"] / rw.holding_ref)
                                                       ** 2))
                   + rw.travel_penalty * beyond + rw.liftoff_penalty * air)
        truncated = self.k >= self.n_steps
        self._done = truncated
        return obs, float(reward), False, truncated, info

    # -- internals --------------------------------------------------------------------------
    def _observe(self):
        t = self.k * self.ts
        comp = self._comp
        out, dx, x = self._out, self._dx, self.x
        comp.rhs(t, t, x, self._p, self._ra, dx, self._wk)
        comp.outputs(t, x, self._p, self._ra, out)
        raw = self._raw
        for i in range(4):
            o = 3 + i * N_CO
            k = 6 + 4 * i
            raw[4 * i] = out[o + 7]  # ST
            raw[4 * i + 1] = out[o + 8]  # as (body point)
            raw[4 * i + 2] = dx[k + 1]  # au
            raw[4 * i + 3] = x[k + 2]  # PL
        if self.gyros:
            raw[16] = x[3]
            raw[17] = x[5]
        _read(raw, self._sigma * self.np_random.standard_normal(raw.size), self._q,
              self._ranges, self._m)
        xs, ys = self.seat
        a_seat = out[0] - xs * out[1] + ys * out[2]
        aw = sos_step(self._sos_k, self._zk, a_seat)
        ar = sos_step(self._sos_e, self._ze[0], out[2])
        ap = sos_step(self._sos_e, self._ze[1], out[1])
        av = math.sqrt(aw * aw + (K_FACTORS["rx"] * ar) ** 2 + (K_FACTORS["ry"] * ap) ** 2)
        fcon = out[3 + 5:3 + 4 * N_CO:N_CO].copy()
        if self.record:
            self._trace.append(np.concatenate([[t], x, out]))
        info = {"t": t, "u_applied": self.u_applied.copy(), "aw": aw, "av": av,
                "ST": out[3 + 7:3 + 4 * N_CO:N_CO].copy(), "F_contact": fcon,
                "tire_load": (fcon - self._W) / self._W,
                "body": {"heave": float(x[0]), "pitch": float(x[2]), "roll": float(x[4]),
                         "pitch_rate": float(x[3]), "roll_rate": float(x[5])}}
        return self._m.astype(np.float32), info

    def result(self):
        """The episode so far as a :class:`~suspensionlab.vehicle.result.FullCarResult` (set
        ``record = True`` before ``reset``): :func:`~suspensionlab.vehicle.comfort.
        vehicle_scores` applies to it."""

        if not self._trace:
            raise ValueError("no recorded episode: set env.record = True before reset()")
        A = np.array(self._trace)
        n = N_ACTIVE
        Y = A[:, 1 + n:]
        # a row at t_k holds the current of [t_k-1, t_k); a result's u at t_k is the current
        # from t_k on (as every simulation's): shift it by one sample
        cols = [3 + i * N_CO + 9 for i in range(4)]
        Y[:-1, cols] = Y[1:, cols]
        sysm = SimpleNamespace(name="gym", state_names=BODY_STATES
                               + corner_names(("xu", "vu", "PL", "Av")),
                               output_names=BODY_OUTPUTS + corner_names(CORNER_OUTPUTS))
        return build_full_result(sysm, self.road, self.params, A[:, 0], A[:, 1:1 + n], Y,
                                 SolverStats(f"gym {self.ts:g} s", "numba", self.k, 0, 0), {})


class FullCarPolicy:
    """``action = policy(observation)``: a registered controller at every corner, each
    behind its corner's four sensors through its own ECU estimator
    (:class:`~.policies.ControllerPolicy` on that corner's quarter car, decentralised as in
    docs/vehicle.md section 6).

    Parameters
    ----------
    system : str
        A controller of :data:`suspensionlab.controllers.CONTROLLERS`.
    env : FullCarEnv
    params : FullCarParams, optional
        The controllers' design (default: the environment's car).
    """

    def __init__(self, system: str, env: FullCarEnv, params: FullCarParams | None = None):

        if isinstance(system, str) and system.lower() in FULL_ONLY:
            raise ValueError(f"{system}: a full-car system, not a per-corner controller; "
                             f"FullCarPolicy runs one registered controller per corner behind "
                             f"its own sensors{FULL_ONLY[system.lower()]}")
        fc = env.params if params is None else resolve_fullcar_params(params)
        self.name = system
        self.corners = [ControllerPolicy(system, SimpleNamespace(
            params=prm, hardware=env.hardware, ts=env.ts, _dac=env._dac), prm)
            for prm in fc.corners]

    def reset(self) -> None:
        for c in self.corners:
            c.reset()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        m = np.asarray(obs, dtype=np.float64)
        return np.concatenate([c(m[4 * i:4 * i + 4]) for i, c in enumerate(self.corners)])


def score_full(env: FullCarEnv, policy, seed: int = 0, label: str = "policy") -> dict[str, Any]:
    """One episode as a row of the full-car league (the columns of ``compare --vehicle
    full``: controller, road, seed, budget, t_end_s, status, the vehicle scores) plus the
    reward.

    Parameters
    ----------
    env : FullCarEnv
        The environment.
    policy : callable
        ``action = policy(observation)``; its ``reset()`` is called first if it has one.
    seed : int
        The seed of ``env.reset`` (it draws the road's seed unless the spec fixes one).
    label : str
        The ``controller`` column of the row.
    """

    res, total = episode(env, policy, seed)
    row = {"controller": label, "road": env.spec_text, "seed": env.road_seed,
           "budget": "rated", "t_end_s": env.n_steps * env.ts, "status": "ok", "detail": "",
           "vehicle": "full", "reward": total}
    row.update(vehicle_scores(res))
    return row
