"""The arena's controllers as gymnasium policies, and episodes scored like arena runs.

:class:`ControllerPolicy` puts a registered controller (skyhook, LQR, the NAC, ...) behind the
same sensors an agent sees: it runs the ECU's estimator (the steady-state Kalman filter and
the valve model of :mod:`suspensionlab.hardware.estimator`) on the observations and the
controller's compiled law on the estimate, exactly as the hardware loop of
:func:`suspensionlab.sim.sampled.simulate_sampled` does with ``estimator="kalman"``. An RL
policy and a baseline are then scored by :func:`score` on the same roads, seeds and scores
as the arena's league (:mod:`suspensionlab.scoring.scores`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..controllers.registry import require_available
from ..hardware import estimator as _est
from ..hardware.ecu import kalman_correct, kalman_predict, quantise, valve_model
from ..hardware.predictor import predict_state
from ..model.layout import AP, pack
from ..model.plant import N_PLANT
from ..scoring.scores import scores
from ..sim.checks import run_params
from ..sim.sampled import check_design_rate, controller_stepper, controller_substep
from ..sim.systems import get_system
from .quarter import QuarterCarEnv


class ControllerPolicy:
    """``action = policy(observation)`` for a registered controller behind the ECU's sensors.

    Parameters
    ----------
    system : str
        A controller of :data:`suspensionlab.controllers.CONTROLLERS`.
    env : QuarterCarEnv
        The environment it will act in (its rate, delay, rating and converters).
    params : Params, dict or preset name, optional
        The controller's design parameters (default: the environment's plant).
    predictor : bool, optional
        Predict the estimate over the environment's delay on the design plant before the law
        reads it, as ``Hardware(predictor=True)`` does in the hardware loop (docs/robust.md;
        e.g. for the ``nac-robust-1kHz`` preset). Default: the environment's
        ``hardware.predictor``.
    """

    def __init__(self, system: str, env: QuarterCarEnv, params=None,
                 predictor: bool | None = None):
        sysm = get_system(system)
        require_available([sysm.name])
        if not sysm.is_controller:
            raise ValueError(f"{system!r} has no controller to act with")
        self.name = sysm.name
        self.env = env
        self.design = run_params(sysm, env.params if params is None else params)
        self.law = sysm.controller.law
        self._step = controller_stepper(self.law)
        self._h = controller_substep(sysm.controller, self.design)
        self._p = sysm.pack(self.design)
        check_design_rate(sysm.name, self._p, float(env.hardware.rate_hz))
        hw = env.hardware.model_copy(update={"estimator": "kalman"})
        self._kf = _est.design(self.design, hw).packed()
        self._x0 = sysm.initial_state(self.design)[N_PLANT:].copy()
        if predictor is None:
            predictor = bool(getattr(env.hardware, "predictor", False))
        if not isinstance(predictor, (bool, np.bool_)):
            raise TypeError(f"predictor must be True or False (got {predictor!r})")
        if predictor and env.hardware.delay_samples == 0:
            raise ValueError("predictor compensates the computation delay: the environment "
                             "has delay_samples = 0")
        self.predictor = bool(predictor)
        self._p_pred = pack(self.design.replace(u_max_mA=float(env.hardware.u_max_mA)))
        self.reset()

    def reset(self) -> None:
        """Back to rest (call with the environment's reset)."""
        n = self._x0.size
        self.xc = self._x0.copy()
        self._z = np.zeros(_est.N_EST)
        self._av = 0.0
        self._k = 0
        self._buf = np.zeros(self.env.hardware.delay_samples + 1)
        self._work = (np.zeros(n), np.empty(max(1, self.law.n_work)), np.empty(n),
                      np.empty(n), np.empty(n), np.empty(n))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        m = np.asarray(obs, dtype=np.float64)
        f = self._p[AP] * m[3]
        kalman_correct(self._z, m, f, self._kf)
        z = self._z
        y = np.array([z[0], z[1], z[2], z[3], m[3], self._av, z[4], z[5]])
        env = self.env
        if self.predictor:
            predict_state(y, self._buf, self._k, env.hardware.delay_samples, env.ts,
                          self._p_pred)
        y[self.law.mask < 0.5] = np.nan
        dxc, wk, k2, k3, k4, xt = self._work
        u = self._step(self._k * env.ts, y, self.xc, self._p, env.ts, self._h, dxc, wk, k2,
                       k3, k4, xt)
        u_max = float(env.hardware.u_max_mA)
        u_lim = quantise(min(max(u, -u_max), u_max), env._dac, u_max) if np.isfinite(u) \
            else 0.0
        d = env.hardware.delay_samples
        self._buf[self._k % (d + 1)] = u_lim
        u_app = self._buf[(self._k - d) % (d + 1)] if self._k >= d else 0.0
        kalman_predict(self._z, f, self._kf)
        self._av = valve_model(self._av, u_app, self._kf)
        self._k += 1
        return np.array([u_lim], dtype=np.float32)


def episode(env: QuarterCarEnv, policy: Callable[[np.ndarray], Any], seed: int = 0):
    """Run one episode of ``policy`` from ``env.reset(seed=seed)``: (Result, total reward).

    Parameters
    ----------
    env : QuarterCarEnv
        The environment (its ``record`` is switched on, so that the episode is kept).
    policy : callable
        ``action = policy(observation)``; its ``reset()`` is called first if it has one.
    seed : int
        The seed of ``env.reset`` (it draws the road's seed unless the spec fixes one).
    """
    env.record = True
    obs, _ = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    total = 0.0
    done = False
    while not done:
        obs, r, term, trunc, _ = env.step(policy(obs))
        total += r
        done = term or trunc
    return env.result(), total


def score(env: QuarterCarEnv, policy: Callable[[np.ndarray], Any], seed: int = 0,
          label: str = "policy") -> dict[str, Any]:
    """One episode as a row of the arena's league (the columns of
    :func:`suspensionlab.studies.compare.run.run_job`: controller, road, seed, budget, t_end_s,
    status, the scores) plus the reward.

    Parameters
    ----------
    env : QuarterCarEnv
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
           "reward": total}
    row.update(scores(res))
    return row
