"""The lab's state, checks and cache without a browser (suspensionlab.apps.lab.core)."""

from __future__ import annotations

import math
from urllib.parse import parse_qs

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from suspensionlab import load_params, presets, road, simulate
from suspensionlab.apps import cli
from suspensionlab.apps.lab import core, server
from suspensionlab.model.valve import rated_current_mA
from suspensionlab.scoring.scores import scores
from suspensionlab.sim.sampled import simulate_sampled


def test_every_field_is_checked_by_the_library_with_its_one_line_message():
    _, err = core.validate({"road": "iso:X@20", "ctrl": "passive,nope", "t_end": "abc",
                            "set": "ks=1", "budget": "cheap", "hw": "on", "hw_rate": "-5",
                            "hw_delay": "1.5", "vehicle": "bus"})
    assert err["road"] == ("road spec 'iso:X@20': ISO 8608 road class must be one of A-H "
                           "(got 'X')")
    assert err["ctrl"].startswith("ctrl: unknown controller 'nope'")
    assert "t_end" in err["t_end"] and "'abc'" in err["t_end"]
    assert "unknown parameter 'ks'" in err["set"] and "'Ks'" in err["set"]
    assert "budget" in err["budget"] and "cheap" in err["budget"]
    assert "hw_rate" in err["hw_rate"] and "hw_delay" in err["hw_delay"]
    assert "vehicle" in err["vehicle"]
    assert all("\n" not in m for m in err.values())


def test_a_parameter_out_of_range_names_the_field_and_range():
    _, err = core.validate({"set": "ms=-3"})
    assert "ms" in err["set"] and "-3" in err["set"]


def test_the_budget_owns_the_current_limit_as_in_the_arena():
    setup, err = core.validate({"budget": "rated", "set": "u_max_mA=50"})
    assert err == {} and setup.params.u_max_mA == rated_current_mA(setup.params)
    setup, _ = core.validate({"budget": "ideal", "set": "u_max_mA=50"})
    assert setup.params.u_max_mA is None


def test_a_preset_is_the_base_of_the_overrides():
    setup, err = core.validate({"params": "hardware-1kHz", "set": "ms=300"})
    assert err == {}
    assert setup.params == presets.load("hardware-1kHz").replace(ms=300.0, u_max_mA=None)
    _, err = core.validate({"params": "nope"})
    assert "nope" in err["params"]
    _, err = core.validate({"params": str(presets.path("paper"))})  # never a server file
    assert "unknown preset" in err["params"]


def test_an_upload_is_read_by_from_csv_and_names_no_server_path(tmp_path):
    data = b"t (s),xr (m)\n0,0\n0.5,0.01\n1.0,0\n"
    sha, rd = core.road_from_upload("C:\\Users\\me\\my road.csv", data)
    (tmp_path / "r.csv").write_bytes(data)
    ref = road.from_csv(tmp_path / "r.csv")
    assert rd(0.25)[0] == ref(0.25)[0] and len(sha) == 64
    with pytest.raises(ValueError) as e:
        core.road_from_upload("/etc/../x/bad.csv", b"t,xr\n0,0\n1,abc\n")
    assert str(e.value) == "bad.csv: row 3, column xr: 'abc' is not a number"
    with pytest.raises(ValueError, match="at most 2 MiB"):
        core.road_from_upload("big.csv", b"0" * (core.MAX_UPLOAD_BYTES + 1))
    setup, err = core.validate({"road": "csv"}, (sha, rd))
    assert err == {} and setup.road_key == f"csv:{sha}" and setup.t_end == rd.end_time()
    assert "upload" in core.validate({"road": "csv"})[1]["road"]


def test_the_cache_runs_each_input_once_and_equals_simulate():
    cache = core.RunCache(size=2)
    setup, _ = core.validate({"road": "case1", "ctrl": "passive", "t_end": "0.5"})
    res, sc, status = cache.get(setup, "passive")
    assert status == "ok" and (cache.hits, cache.misses) == (0, 1)
    assert cache.get(setup, "passive")[1] is sc and cache.hits == 1
    ref = scores(simulate("passive", road=road.case(1), t_end=0.5, dt_out=1e-3))
    assert sc["aw_rms"] == ref["aw_rms"] and sc["st_peak"] == ref["st_peak"]
    other, _ = core.validate({"road": "case1", "ctrl": "passive", "t_end": "0.6"})
    assert cache.get(other, "passive")[0].t[-1] == pytest.approx(0.6)
    assert cache.misses == 2


def test_a_league_is_cancelled_at_the_next_run():
    job = core.LeagueJob("passive", "case1,case2,case3", "ideal", core.Params())
    job.cancel.set()
    job.run()
    assert job.state == "cancelled" and job.done == 1 and job.total == 3
    bad = core.LeagueJob("passive,nope", "case1", "ideal", core.Params())
    bad.run()
    assert bad.state == "failed" and "nope" in bad.error


_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=30)


@settings(max_examples=50, deadline=None)
@given(st.fixed_dictionaries({k: _text for k in ("road", "ctrl", "set", "t_end")}))
def test_the_url_round_trips_any_state(values):
    fields = {**core.DEFAULTS, **values}
    assert core.from_query(parse_qs(core.to_query(fields), keep_blank_values=True)) == fields


def test_the_parameter_file_reads_back(tmp_path):
    prm = presets.load("hardware-1kHz").replace(ms=301.5, u_max_mA=3.0)
    (tmp_path / "p.toml").write_text(core.params_toml(prm))
    assert load_params(tmp_path / "p.toml") == prm


def test_gains_come_from_the_registry_with_units_and_ranges():
    assert core.gain_fields("skyhook") == [] or all("unit" in g for g in
                                                    core.gain_fields("skyhook"))
    assert "passive" in core.controller_names() and "skyhook_modal" in \
        core.controller_names("full")


def test_without_the_extra_the_command_refuses_in_one_line(monkeypatch):
    monkeypatch.setattr(server, "_NEEDS", ("panel_is_not_installed_here",))
    monkeypatch.setattr(cli, "lab_missing_extra", server.missing_extra)
    r = CliRunner().invoke(cli.app, ["lab"])
    assert r.exit_code == 2
    assert 'pip install "suspensionlab[lab]"' in r.output and r.output.count("\n") == 1


def test_only_loopback_is_local():
    assert server.is_local("127.0.0.1") and server.is_local("::1")
    assert server.is_local("localhost")
    assert not server.is_local("0.0.0.0") and not server.is_local("192.168.1.4")


def test_the_hardware_loop_and_the_full_car_run_through_the_library():
    cache = core.RunCache()
    setup, err = core.validate({"road": "case1", "t_end": "0.3", "hw": "on", "hw_rate": "2000",
                                "hw_delay": "1", "hw_umax": "5"})
    assert err == {} and setup.hardware.rate_hz == 2000 and setup.hardware.delay_samples == 1
    res, sc, status = cache.get(setup, "skyhook")
    ref = simulate_sampled("skyhook", road=road.case(1), t_end=0.3, dt_out=1e-3,
                           hardware=setup.hardware)
    assert status == "ok" and sc["aw_rms"] == scores(ref)["aw_rms"]
    assert "hw" in core.validate({"vehicle": "full", "hw": "on"})[1]
    full, err = core.validate({"vehicle": "full", "road": "case1", "t_end": "0.3"})
    res, sc, status = cache.get(full, "skyhook_modal")
    assert status == "ok" and "ST_fl" in res.columns and math.isfinite(sc["aw_rms"])


def test_the_paper_views_figures_are_drawn_from_the_runs_of_the_case_button():
    setup, err = core.paper_setup(1, {"params": "default"})
    assert err == {} and setup.controllers == core.PAPER_SYSTEMS and setup.t_end == 3.0
    cache, figs = core.RunCache(), core.FigureCache()
    runs = {s: cache.get(setup, s)[0] for s in setup.controllers}
    # the lab's runs are the report's runs of Case 1 (suspensionlab reproduce)
    report = {s: simulate(s, case=1, dt_out=1e-3) for s in core.PAPER_SYSTEMS}
    for s in core.PAPER_SYSTEMS:
        assert (runs[s].xs == report[s].xs).all() and (runs[s].ST == report[s].ST).all()
    png, caption = figs.get(setup, 8, 1, runs)
    assert png.startswith(b"\x89PNG") and "Figure 8" in caption and "Case 1" in caption
    assert png == core.paper_figure(8, 1, report)[0]  # same data, same figure
    assert figs.get(setup, 8, 1, {}) == (png, caption)  # cached by input: not drawn again
    other = dict(runs, nac=runs["annc"])
    assert core.paper_figure(8, 1, other)[0] != png  # the figure shows its runs' data
    assert [n for n, _ in core.PAPER_FIGURES[1]] == [5, 6, 7, 8, 9]
    with pytest.raises(ValueError, match="Figures 10, 11, 13; got 8"):
        core.paper_figure(8, 2, runs)
    with pytest.raises(ValueError, match="case must be one of 1, 2, 3, 4"):
        core.paper_setup(True)


def test_realistic_noise_runs_through_the_kalman_filter_and_the_cli_line_runs_the_pages_gains():
    """Review findings: noisy sensors need the Kalman estimator (Hardware refuses noise with
    the ideal one), in the page and in the Python it shows; the equivalent compare line runs
    the gains on the page (--gains hand), not the league's tuned presets."""
    fields = {**core.DEFAULTS, "road": "case3", "ctrl": "lqr", "t_end": "0.5", "hw": "on",
              "hw_rate": "1000", "hw_delay": "1", "hw_umax": "3.73", "hw_noise": "realistic"}
    setup, errors = core.validate(fields)
    assert errors == {}, errors
    assert setup.hardware.estimator == "kalman" and setup.hardware.noise is not None
    assert "'estimator': 'kalman'" in core.python_command(fields)
    assert core.cli_command(fields).endswith("--gains hand")
    r = CliRunner().invoke(cli.app, core.cli_command(
        {**fields, "hw": "off", "t_end": ""}).split()[1:] + ["--workers", "1"])
    assert r.exit_code == 0, r.output
