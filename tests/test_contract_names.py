"""Every name an issue fixed, imported and called: a rename or a dropped option cannot pass CI.

Other tools are written against these names (issues 1-17): the entry points, the road
namespace, the comfort functions, the metric and score keys, the gymnasium ids and the
command line with its options. Extend them; never rename or drop one.
"""

from __future__ import annotations

import importlib
import math
import warnings

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

import suspensionlab
from suspensionlab import Params, compare, controllers, road, simulate, simulate_batch
from suspensionlab.apps.cli import app
from suspensionlab.scoring import comfort
from suspensionlab.scoring.scores import SCORE_KEYS

METRIC_KEYS = {"compensation_pct", "liftoff_intervals", "max_abs_xr", "max_abs_xs",
               "overload_intervals", "pl_max_abs", "rh_max", "rms_accel",
               "st_limit_intervals", "st_max", "st_min", "st_oscillation",
               "tire_load_ratio_max", "u_max_abs"}
SCORES = ("aw_rms", "vdv", "mtvv", "crest_factor", "rms_accel", "tire_load_rms",
          "liftoff_share", "liftoff_time_s", "st_peak", "st_rms", "travel_use", "u_rms_mA",
          "u_peak_mA", "pl_peak_ratio", "hydraulic_power_W")
CLI = {
    "params": {"--json", "--params"},
    "run": {"--case", "--dt", "--dt-out", "--hardware", "--json", "--method", "--out",
            "--params", "--road", "--rtol", "--seed", "--system", "--t-end"},
    "reproduce": {"--out", "--params", "--quick"},
    "sweep": {"--out", "--scheduler", "--workers"},
    "compare": {"--budgets", "--controllers", "--out", "--params", "--roads", "--scheduler",
                "--seeds", "--vehicle", "--workers"},
    "tune": {"--export", "--out", "--scheduler", "--workers"},
}
BUILT_IN = ("nac", "annc", "nac_noadapt", "nac_nolanding", "lk", "skyhook", "groundhook",
            "hybrid", "lqr", "hinf", "lqr_preview", "mpc", "mpc_preview")


def _hinf_available() -> bool:
    return importlib.util.find_spec("slycot") is not None


@pytest.mark.parametrize("name", ("passive",) + tuple(n for n in controllers.names()
                                                     if controllers.is_builtin(n)))
def test_simulate_every_registered_controller_by_case_road_and_params(name):
    if name == "hinf" and not _hinf_available():
        pytest.skip("hinf needs the optional extra suspensionlab[hinf] (slycot)")
    a = simulate(name, case=1, t_end=0.3, params={"ms": 300.0})
    b = simulate(name, road=road.case(1), t_end=0.3, params=Params().replace(ms=300.0))
    assert a.metrics["max_abs_xs"] == b.metrics["max_abs_xs"]
    assert METRIC_KEYS <= set(a.metrics)


def test_every_builtin_is_registered_and_found_by_name():
    assert set(BUILT_IN) <= set(controllers.names())
    for n in BUILT_IN:
        assert controllers.get(n).name == n


def test_simulate_full_vehicle():
    res = simulate("skyhook", vehicle="full", case=2, t_end=0.3)
    assert {"heave", "pitch", "roll", "ST_fl"} <= set(res.columns)


def test_the_road_namespace():
    r = road.iso8608("C", 20.0, 50.0, seed=0)
    assert isinstance(r, road.Road)
    b = road.bump(0.05, 2.5, 20.0, t0=0.5)
    # the bump's peak height H is reached half-way across it (issue 9's signature)
    res = simulate("passive", road=b, t_end=1.0)
    assert math.isclose(float(np.max(res["xr"])), 0.05, rel_tol=1e-3)
    for built in (road.case(2), road.pothole(0.04, 1.0, 15.0), road.step(0.02, 10.0),
                  road.sinusoid(0.01, 2 * math.pi), road.flat(),
                  road.from_samples(np.array([0.0, 1.0]), np.array([0.0, 0.01])),
                  road.bump_window(0.025, 0.5, 0.75, 16 * math.pi)):
        assert isinstance(built, road.Road)
    assert callable(road.from_csv)
    assert road.parse_road_spec("bump:0.05x2.5@20").kind == "bump"


def test_comfort_functions():
    fs = 1000.0
    t = np.arange(0, 10, 1 / fs)
    a = np.sin(2 * np.pi * 5 * t)
    aw = comfort.wk(a, fs)
    assert comfort.weighted_rms(a, fs) == pytest.approx(float(np.sqrt(np.mean(aw ** 2))),
                                                        rel=1e-9)
    assert comfort.vdv(a, fs) > 0 and comfort.mtvv(a, fs) > 0


def test_score_and_metric_keys():
    assert tuple(SCORE_KEYS) == SCORES


def test_compare_batch_sampled_presets():
    df = compare(["passive", "skyhook"], ["case1"], budgets="ideal", workers=1)
    assert set(SCORES) <= set(df.columns)
    assert len(simulate_batch("passive", [{}, {"ms": 300.0}], case=1, t_end=0.3)) == 2
    from suspensionlab import presets
    from suspensionlab.sim.sampled import simulate_sampled

    assert isinstance(presets.load("paper"), Params)
    res = simulate_sampled("skyhook", case=1, t_end=0.3)
    assert math.isfinite(res.metrics["max_abs_xs"])


def test_old_paths_of_fixed_names_still_work():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from suspensionlab.comfort import wk  # noqa: F401
        from suspensionlab.discrete import simulate_sampled  # noqa: F401
        from suspensionlab.events import bump, parse_road_spec  # noqa: F401
        from suspensionlab.iso8608 import iso8608  # noqa: F401
    assert suspensionlab.simulate is simulate and callable(suspensionlab.compare)


def test_gymnasium_ids():
    import gymnasium as gym

    import suspensionlab.gym as sg

    assert sg.ENV_IDS == ("suspensionlab/QuarterCar-v0", "suspensionlab/FullCar-v0")
    for env_id in sg.ENV_IDS:
        env = gym.make(env_id, road="case1")
        obs, _ = env.reset(seed=0)
        assert np.all(np.isfinite(obs))


def test_cli_global_options():
    options = {o for p in typer.main.get_command(app).params for o in getattr(p, "opts", ())}
    assert {"--version", "--plugin"} <= options


@pytest.mark.parametrize("command", sorted(CLI))
def test_cli_commands_and_their_options(command):
    cmd = typer.main.get_command(app).commands[command]
    options = {o for p in cmd.params for o in getattr(p, "opts", ()) if o.startswith("--")}
    assert CLI[command] <= options, CLI[command] - options
    r = CliRunner().invoke(app, [command, "--help"])
    assert r.exit_code == 0


def test_preview_hardware_options_and_predictive_controllers():
    from suspensionlab.hardware import Hardware
    from suspensionlab.sim.sampled import simulate_sampled

    hw = Hardware.ecu(1000.0, preview_m=5.0, preview_noise=0.001)
    assert (hw.preview_m, hw.preview_noise) == (5.0, 0.001)
    for name in ("lqr_preview", "mpc", "mpc_preview"):
        res = simulate_sampled(name, case=3, t_end=0.2, hardware="ecu-1kHz", preview_m=5.0,
                               preview_noise=0.001, seed=1)
        assert np.all(np.isfinite(res["u"]))
