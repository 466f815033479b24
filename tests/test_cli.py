"""The command line: contracts (names, options, exit codes) and clear errors, never a
traceback."""

import json

import pytest
from typer.testing import CliRunner

from suspensionlab.metrics import METRIC_KEYS
from suspensionlab.simulate import simulate

runner = CliRunner()

CONTRACT_KEYS = {"max_abs_xs", "max_abs_xr", "compensation_pct", "st_min", "st_max",
                 "st_limit_intervals", "rh_max", "liftoff_intervals", "tire_load_ratio_max",
                 "overload_intervals", "pl_max_abs", "u_max_abs", "rms_accel", "st_oscillation"}


def invoke(*args):
    from suspensionlab.cli import app

    return runner.invoke(app, list(args))


def test_metric_keys_are_the_contract():
    assert set(METRIC_KEYS) == CONTRACT_KEYS
    assert set(simulate("passive", case=1).metrics) == CONTRACT_KEYS


def test_run_json_is_only_json():
    r = invoke("run", "--case", "2", "--system", "passive", "--json")
    assert r.exit_code == 0
    m = json.loads(r.stdout)
    assert set(m) == CONTRACT_KEYS and m["liftoff_intervals"]


def test_run_table_and_out(tmp_path):
    r = invoke("run", "--case", "1", "--system", "nac", "--out", str(tmp_path))
    assert r.exit_code == 0 and "compensation_pct" in r.stdout
    for f in ("nac_case1.csv", "nac_case1.parquet", "nac_case1.png", "nac_case1_metrics.json"):
        assert (tmp_path / f).is_file(), f


def test_params_lists_every_field_with_label():
    r = invoke("params", "--json")
    rows = json.loads(r.stdout)
    by = {x["name"]: x for x in rows}
    assert by["Vt"]["label"] == "corrected" and by["Vt"]["unit"] == "m^3"
    assert by["kappa_st"]["label"] == "calibrated"


def test_road_csv(tmp_path):
    f = tmp_path / "r.csv"
    f.write_text("t,xr\n0,0\n0.5,0\n0.6,0.02\n0.7,0\n3,0\n")
    r = invoke("run", "--road", str(f), "--system", "passive", "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["max_abs_xr"] > 0.015


@pytest.mark.parametrize("content,match", [
    ("ms = -3.0\n", "ms: .*allowed range"),
    ("Kt = nan\n", "Kt: .*finite"),
    ("massive = 1\n", "unknown parameter"),
    ("Cs = 'soft'\n", "Cs"),
    ("ms = [\n", "not valid TOML"),
    ("m2 = -0.07\n", "dead band"),
])
def test_bad_parameter_files(tmp_path, content, match):
    import re

    f = tmp_path / "p.toml"
    f.write_text(content)
    for cmd in (["run", "--case", "1", "--params", str(f)], ["params", "--params", str(f)]):
        r = invoke(*cmd)
        assert r.exit_code == 2, (cmd, r.output)
        assert re.search(match, " ".join(r.output.split())), r.output
        assert "Traceback" not in r.output


@pytest.mark.parametrize("args,match", [
    (["run", "--case", "5"], "--case must be 1, 2, 3 or 4"),
    (["run", "--system", "skyhook"], "--system must be one of"),
    (["run", "--case", "1", "--t-end", "-1"], "t_end must be a finite number > 0"),
    (["run", "--case", "1", "--t-end", "abc"], "number"),
    (["run", "--case", "1", "--method", "euler"], "--method"),
    (["run", "--road", "/nonexistent.csv"], "not found"),
    (["run", "--case", "1", "--params", "/nonexistent.toml"], "not found"),
    (["run", "--case", "1", "--road", "/x.csv"], "either --case or --road"),
    (["reproduce", "--params", "/nonexistent.toml"], "not found"),
])
def test_bad_arguments_exit_2(args, match):
    r = invoke(*args)
    assert r.exit_code == 2, r.output
    assert match in " ".join(r.output.split())
    assert "Traceback" not in r.output


def test_diverging_run_exits_1_with_time_and_state(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("kappa_Rh = 200.0\n")
    r = invoke("run", "--case", "2", "--params", str(f))
    assert r.exit_code == 1
    out = " ".join(r.output.split())
    assert "diverged" in out and "at t = 0.5" in out and "xs=" in out
