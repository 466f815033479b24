"""Every name an issue fixed, imported and called: a rename or a dropped option cannot pass CI.

Other tools are written against these names (issues 1-17): the entry points, the road
namespace, the comfort functions, the metric and score keys, the gymnasium ids and the
command line with its options. Extend them; never rename or drop one.
"""

from __future__ import annotations

import importlib
import math
import warnings
from urllib.parse import parse_qs

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

import suspensionlab
from suspensionlab import Params, compare, controllers, road, simulate, simulate_batch
from suspensionlab.apps import lab
from suspensionlab.apps.cli import app
from suspensionlab.apps.lab.core import from_query, to_query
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
                "--seeds", "--vehicle", "--workers", "--gains", "--hardware"},
    "tune": {"--export", "--out", "--scheduler", "--workers"},
    "lab": {"--host", "--port", "--open"},
}
#: the lab's URL query keys (issue 18, docs/lab.md)
LAB_QUERY_KEYS = ("vehicle", "road", "ctrl", "params", "set", "budget", "t_end", "hw",
                  "hw_rate", "hw_delay", "hw_umax", "hw_noise", "corner", "view", "league_ctrl",
                  "league_roads", "league_budgets")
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


def test_input_check_names():
    """issue 20, items 2-4, 17, 18, 20: the checks' public names."""
    from suspensionlab.controllers.lqr import METHOD
    from suspensionlab.controllers.registry import check_law, require_available, undeclared_reads
    from suspensionlab.gym.checks import check_action, check_reset, check_t_end
    from suspensionlab.road import parse_road_spec
    from suspensionlab.sim.checks import PhysicalRangeWarning, physical_notes, road_checks
    from suspensionlab.studies.tune.study import disk_full
    from suspensionlab.vehicle.comfort import check_seat

    assert METHOD == "scipy" and issubclass(PhysicalRangeWarning, UserWarning)
    require_available(["passive", "lqr"])
    lqr = controllers.get("lqr")
    assert undeclared_reads(lqr.law.law, lqr.measures) == []
    assert callable(check_law) and physical_notes(Params()) == []
    rd = parse_road_spec("case1").build()
    road_checks(rd, Params(), 3.0)
    assert rd.start_time() == pytest.approx(0.5) and rd.peak_height() > 0
    assert check_action(np.zeros(1), (1,), "u").shape == (1,)
    check_reset(None, None)
    assert check_t_end(2) == 2.0 and check_seat((0.2, 0.3)) == (0.2, 0.3)
    assert not disk_full(ValueError("x"))


def test_issue20_api_names():
    """Issue 20, items 13, 14 and 16: the names a script uses for plots, interrupts and the
    parallel compile."""
    from matplotlib.figure import Figure

    from suspensionlab import SimulationInterrupted
    from suspensionlab.figures import plot_run, plt
    from suspensionlab.numerics import interrupt
    from suspensionlab.numerics.engine import INTERRUPTED
    from suspensionlab.studies.paper.experiments import WARM_GROUPS, warm_up

    res = simulate("passive", case=1, t_end=0.2)
    for fig in (res.plot(), plot_run(res)):
        assert isinstance(fig, Figure)
        plt.close(fig)
    assert issubclass(SimulationInterrupted, KeyboardInterrupt)
    assert SimulationInterrupted("x", 1.0, 2.0, {}).status == "interrupted"
    assert INTERRUPTED == 4 and interrupt.new_flag().tolist() == [0]
    assert callable(interrupt.call) and {"closed_loop", "passive", "hardware", "ecu_nac",
                                         "ecu_lqr", "ecu_lqr_preview", "ecu_mpc",
                                         "ecu_mpc_preview"} <= set(WARM_GROUPS)
    assert warm_up(("passive",)) == ("passive",)


def test_issue20_league_provenance_and_tuned_names():
    """Issue 20 items 5-11: provenance(), the league's verdict functions, compare(gains=),
    the tuned presets and the tune summary helpers."""
    from suspensionlab import presets
    from suspensionlab.figures.style import controller_colour, controller_label
    from suspensionlab.infra.version import provenance, provenance_line
    from suspensionlab.studies.compare.league import league_document
    from suspensionlab.studies.compare.run import GAINS, TUNED_PRESETS, tuned_preset
    from suspensionlab.studies.compare.verdict import ratio_table, record_resolution, verdict
    from suspensionlab.studies.tune.study import closest_trials, no_feasible_note

    assert {"commit", "date", "python", "dependencies", "extras"} <= set(provenance())
    assert provenance_line().startswith("suspensionlab ")
    assert GAINS == ("tuned", "hand") and tuned_preset("skyhook", "rated") == "skyhook-rated"
    assert {"skyhook-rated", "groundhook-rated", "hybrid-rated"} <= set(presets.names())
    assert "hardware-1kHz" in set(TUNED_PRESETS.values())
    assert {"hardware-1kHz", "lqr-1kHz", "lqr-rated", "lqr-ideal"} <= set(presets.names())
    df = compare(["passive", "skyhook"], ["case1"], budgets="rated", workers=1, gains="tuned",
                 t_end=0.5)
    rt = ratio_table(df)
    assert "**Rated budget**" in verdict(rt) and "## Verdict" in league_document(
        df, __import__("suspensionlab").studies.compare.league.league(df), rt, {})
    assert record_resolution(60.0)["df_hz"] > 0
    assert controller_colour("nac") and controller_label("lqr") == "LQR"
    assert callable(closest_trials) and callable(no_feasible_note)


def test_issue20_league_in_the_ecu_loop_names():
    """Issue 20 item 10 (fair baselines): compare(hardware=), Job.hardware (last, with a
    default), the loops and the loop helpers of the league."""
    import inspect

    from suspensionlab.studies.compare.run import (
        LOOPS,
        TUNED_LOOP,
        Job,
        league_hardware,
        loop_mismatches,
        loop_words,
        mismatch_line,
        preset_loop,
        simulate_job,
    )
    from suspensionlab.studies.tune.spec import hardware_from_table

    sig = inspect.signature(compare).parameters
    assert sig["hardware"].default is None and sig["gains"].default == "hand"
    assert list(Job.__dataclass_fields__) == ["controller", "road", "seed", "budget", "t_end",
                                              "vehicle", "preset", "hardware"]
    assert LOOPS[0] == "ideal" and "ecu-1kHz" in LOOPS and TUNED_LOOP == "ecu-1kHz"
    assert preset_loop("hardware-1kHz") == TUNED_LOOP
    assert league_hardware("ecu-1kHz", "rated", Params()) == hardware_from_table(
        {"profile": "ecu", "rate_hz": 1000.0, "u_max_mA": "rated"}, Params())
    assert loop_words(None) == "the continuous loop"
    assert callable(loop_mismatches) and callable(mismatch_line) and callable(simulate_job)


def test_lab_url_query_keys():
    assert set(LAB_QUERY_KEYS) <= set(lab.QUERY_KEYS)
    fields = {**lab.DEFAULTS, "road": "iso:C@20:len=30", "ctrl": "passive,skyhook",
              "budget": "rated", "t_end": "1.5"}
    assert from_query(parse_qs(to_query(fields))) == fields
    setup, errors = lab.validate(fields)
    assert errors == {} and setup.t_end == 1.5 and setup.controllers == ("passive", "skyhook")


def test_robust_nac_and_modal_full_car_names():
    """Issue 19 items 4 and 5: the hardware option ``predictor`` and its profiles, the
    tuner's ``[uncertainty]``, the preset ``nac-robust-1kHz`` and the full-car system
    ``nac_modal``."""
    from suspensionlab import presets
    from suspensionlab.hardware import PROFILES, Hardware
    from suspensionlab.hardware.predictor import predict
    from suspensionlab.studies.tune.spec import Corner, UncertaintySection
    from suspensionlab.vehicle.modal import MODAL_NAC, warp, warp_vector
    from suspensionlab.vehicle.simulate import SYSTEM_NAMES

    assert Hardware.ecu(1000.0, predictor=True).predictor
    assert Hardware.profile("ecu-1kHz-predictor").predictor and "ecu-1kHz-predictor" in PROFILES
    assert predict(np.zeros(8), [0.0], 1e-3, Params()).shape == (8,)
    u = UncertaintySection(corners=[Corner(name="gain-max", Ku="max", beta_e=1.2)])
    assert u.objectives == "nominal"
    assert "nac-robust-1kHz" in presets.names()
    assert presets.hardware("nac-robust-1kHz").predictor
    assert MODAL_NAC == "nac_modal" and "nac_modal" in SYSTEM_NAMES
    pos = ((1.3, 0.75), (1.3, -0.75), (-1.3, 0.75), (-1.3, -0.75))
    assert abs(warp([1.0, -1.0, -1.0, 1.0], pos) - 2.0) < 1e-12
    assert warp_vector(pos)[0] > 0


def test_full_car_mpc_and_wheelbase_preview_names():
    """Issue 19 item 5: the full-car system ``mpc_wheelbase`` and its per-corner signals
    ``preview_n``, ``preview_w0``, the per-corner ``mpc`` on the full car, the wheelbase
    preview's window ``fill_window`` and ``Road4.speed_mps``."""
    from suspensionlab.vehicle.road4 import Road4, full_road
    from suspensionlab.vehicle.simulate import SYSTEM_NAMES, get_full_system
    from suspensionlab.vehicle.wheelbase import (
        MPC_WHEELBASE,
        WHEELBASE_SIGNALS,
        fill_window,
        preview_samples,
    )

    assert MPC_WHEELBASE == "mpc_wheelbase" and "mpc_wheelbase" in SYSTEM_NAMES
    assert "mpc" in SYSTEM_NAMES and "mpc_preview" in SYSTEM_NAMES
    assert WHEELBASE_SIGNALS == ("preview_n", "preview_w0")
    assert "preview_n_rl" in get_full_system("mpc_wheelbase").output_names
    assert preview_samples(0.13, 1000.0) == 130
    out = np.zeros(400)
    rd = full_road("pothole:0.04x1.0@15:wheels=left", 0)
    assert isinstance(rd, Road4) and rd.speed_mps == 15.0
    assert fill_window(0.2, 0.1, 1000.0, rd.roads[0].arrays, out) == 100


def test_preview_hardware_options_and_predictive_controllers():
    from suspensionlab.hardware import Hardware
    from suspensionlab.sim.sampled import simulate_sampled

    hw = Hardware.ecu(1000.0, preview_m=5.0, preview_noise=0.001)
    assert (hw.preview_m, hw.preview_noise) == (5.0, 0.001)
    for name in ("lqr_preview", "mpc", "mpc_preview"):
        res = simulate_sampled(name, case=3, t_end=0.2, hardware="ecu-1kHz", preview_m=5.0,
                               preview_noise=0.001, seed=1)
        assert np.all(np.isfinite(res["u"]))
