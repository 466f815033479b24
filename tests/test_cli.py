"""The command line: contracts (names, options, exit codes) and clear errors, never a
traceback."""

import json

import pytest
from typer.testing import CliRunner

from suspensionlab import simulate
from suspensionlab.scoring.metrics import METRIC_KEYS

runner = CliRunner()

CONTRACT_KEYS = {"max_abs_xs", "max_abs_xr", "compensation_pct", "st_min", "st_max",
                 "st_limit_intervals", "rh_max", "liftoff_intervals", "tire_load_ratio_max",
                 "overload_intervals", "pl_max_abs", "u_max_abs", "rms_accel", "st_oscillation"}


def invoke(*args):
    from suspensionlab.apps.cli import app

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
    (["run", "--system", "warp"], "--system must be one of"),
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


def _lines(text):
    return [x for x in text.splitlines() if x.strip()]


def test_run_needs_a_road():
    """`run` with neither --case nor --road used to run Case 1 without saying so."""
    r = invoke("run", "--system", "passive")
    assert r.exit_code == 2 and "give --case 1-4" in r.stderr and "--road" in r.stderr


def test_version():
    from suspensionlab import __version__

    r = invoke("--version")
    assert r.exit_code == 0 and r.stdout.strip() == f"suspensionlab {__version__}"


def test_json_is_a_plain_flag():
    r = invoke("run", "--help")
    line = next(x for x in r.stdout.splitlines() if "--json" in x)
    assert "<bool>" not in line
    r = invoke("run", "--case", "1", "--system", "passive", "--json", "true")
    assert r.exit_code == 2 and "--json is a flag and takes no value" in r.stderr
    assert len(_lines(r.stderr)) == 1


def test_metrics_table_has_units_and_params_are_echoed(tmp_path):
    from suspensionlab.scoring.metrics import METRIC_UNITS

    assert set(METRIC_UNITS) == CONTRACT_KEYS
    f = tmp_path / "heavy.toml"
    f.write_text("ms = 320.0\nKu = 2.8e-6\n")
    r = invoke("run", "--case", "1", "--system", "passive", "--params", str(f))
    assert r.exit_code == 0, r.output
    rows = {x.split("│")[1].strip(): x for x in r.stdout.splitlines() if x.count("│") >= 4}
    assert "mA" in rows["u_max_abs"] and "m/s^2" in rows["rms_accel"]
    assert "Pa" in rows["pl_max_abs"] and " % " in rows["compensation_pct"]
    out = " ".join(r.stdout.split())
    assert f"parameters from {f}" in out and "ms = 320 kg" in out and "Ku = 2.8e-06" in out
    r = invoke("run", "--case", "1", "--system", "passive", "--params", str(f), "--json")
    assert json.loads(r.stdout) and f"parameters from {f}" in r.stderr  # stdout stays JSON


def _strict_loads(s):
    def refuse(name):
        raise ValueError(f"not JSON (RFC 8259): {name}")

    return json.loads(s, parse_constant=refuse)


def test_run_json_is_strict_json(tmp_path):
    """st_oscillation is NaN when the run ends before the road does: it must be null."""
    r = invoke("run", "--case", "1", "--system", "passive", "--t-end", "0.6", "--json")
    assert r.exit_code == 0, r.output
    m = _strict_loads(r.stdout)
    assert m["st_oscillation"] is None and isinstance(m["max_abs_xs"], float)
    r = invoke("run", "--case", "1", "--system", "passive", "--t-end", "0.6",
               "--out", str(tmp_path / "o"))
    assert r.exit_code == 0, r.output
    _strict_loads((tmp_path / "o" / "passive_case1_metrics.json").read_text())


@pytest.mark.parametrize("name", ["p[/b].toml", "[params] x.toml", "[bold red]x.toml"])
def test_errors_are_printed_literally(tmp_path, name):
    """Messages went through Rich markup: `[params]` vanished and `[/b]` crashed the printer
    (MarkupError)."""
    r = invoke("run", "--case", "1", "--params", str(tmp_path / name))
    assert r.exit_code == 2, r.output
    assert r.stderr.strip() == f"error: parameter file not found: {tmp_path / name}"


def test_markup_in_a_message_is_kept(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("Ks = 1.0\n[params]\nms = 300.0\n")
    r = invoke("run", "--case", "1", "--params", str(f))
    assert r.exit_code == 2 and "under [params] or none" in r.stderr


@pytest.mark.parametrize("args,code,match", [
    (["run", "--case", "2", "--method", "rk4"], 2, "needs an explicit dt"),
    (["run", "--case", "2", "--method", "rk4", "--dt", "1e-4"], 1,
     "rk4 with dt = 0.0001 s diverged at t = 0.57"),
    (["run", "--case", "1", "--dt", "1e-4"], 2, "dt is the step of method='rk4'"),
    (["run", "--case", "1", "--t-end", "1e9"], 2, "GiB, above the 4 GiB"),
    (["run", "--case", "1", "--dt-out", "1e-9"], 2, "GiB, above the 4 GiB"),
    (["run", "--case", "abc"], 2, "Invalid value for '--case'"),
    (["run", "--case", "1", "--bogus"], 2, "--bogus"),
])
def test_errors_are_one_unwrapped_line(args, code, match):
    """Every error is one line on stderr, however long (Rich wrapped them at 80 columns, and
    usage errors were a boxed panel)."""
    r = invoke(*args)
    assert r.exit_code == code, r.output
    lines = _lines(r.stderr)
    assert len(lines) == 1 and match in lines[0], r.stderr
    assert lines[0].startswith(("error: ", "simulation failed: "))
    assert "Traceback" not in r.output


def test_rk4_with_dt_runs_case2():
    r = invoke("run", "--case", "2", "--method", "rk4", "--dt", "2e-5", "--json")
    assert r.exit_code == 0, r.output
    assert _strict_loads(r.stdout)["liftoff_intervals"]


def test_huge_error_message_is_capped(capsys):
    from suspensionlab.apps.cli import MAX_ERROR_CHARS, _print_error

    _print_error("error", "[/b]" + "x" * 10_000 + "\nsecond line\x1b[31m")
    err = capsys.readouterr().err
    assert len(_lines(err)) == 1 and err.startswith("error: [/b]xxx")
    assert len(err) < MAX_ERROR_CHARS + 100 and "more characters" in err
    _print_error("error", "short\nsecond line\x1b[31m")
    assert capsys.readouterr().err == "error: short second line\\x1b[31m\n"


def test_quickstart_notebook_is_rendered():
    """The notebook forced the Agg backend (no figure in a live Jupyter) and had no stored
    outputs; CI still executes it (nbmake)."""
    from pathlib import Path

    nb = json.loads((Path(__file__).parents[1] / "examples" / "quickstart.ipynb").read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert not any("matplotlib.use" in "".join(c["source"]) for c in code)
    assert all(c["outputs"] for c in code[1:])  # every cell but the imports shows something
    outputs = [o for c in code for o in c["outputs"]]
    assert not [o for o in outputs if o["output_type"] == "error"]
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= 3
    text = " ".join("".join(o.get("text", "")) for o in outputs)
    assert "ParameterError: ms:" in text and "allowed range" in text
