"""Presets (suspensionlab.presets) and ``--params NAME``: every shipped preset loads and has
its provenance; adding a file pair is all a new preset takes; the file-or-preset rule."""

import json
import os
import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from suspensionlab import presets
from suspensionlab.model.params import ParameterError, Params

runner = CliRunner()


def invoke(*args):
    from suspensionlab.apps.cli import app

    return runner.invoke(app, list(args))


@pytest.fixture
def demo_dir(tmp_path, monkeypatch):
    """A preset folder holding the shipped presets and a new pair ``demo`` (ms = 300 kg)."""
    d = tmp_path / "presets"
    d.mkdir()
    for n in presets.names():
        for ext in (".toml", ".json"):
            (d / f"{n}{ext}").write_bytes((presets.PRESET_DIR / f"{n}{ext}").read_bytes())
    (d / "demo.toml").write_text("[params]\nms = 300.0\nc1 = 50.0\n")
    (d / "demo.json").write_text(json.dumps({k: None for k in presets.PROVENANCE_KEYS}))
    monkeypatch.setattr(presets, "PRESET_DIR", d)
    return d


# --- the shipped presets ----------------------------------------------------------------------

@pytest.mark.parametrize("name", presets.names())
def test_every_shipped_preset_loads_and_has_provenance(name):
    prm = presets.load(name)
    assert isinstance(prm, Params)
    doc = presets.provenance(name)
    assert set(presets.PROVENANCE_KEYS) <= set(doc)
    assert isinstance(doc["figures"], list)
    presets.hardware(name)  # the loop it was made for, if it names one, is a valid Hardware
    # a preset is an ordinary parameter file: the same Params as --params FILE
    from suspensionlab.model.params import load_params
    assert load_params(presets.path(name)) == prm


def test_every_toml_in_the_folder_is_a_listed_preset():
    # a file the name rule would drop (e.g. "hardware.1kHz.toml") would silently vanish
    tomls = sorted(p.stem for p in presets.PRESET_DIR.glob("*.toml"))
    assert tomls == list(presets.names())
    assert "paper" in tomls


def test_paper_preset_pins_the_table_2_gains():
    data = tomllib.loads(presets.path("paper").read_text())
    gains = {"c1", "c2", "c3", "c4", "Gamma2", "Gamma3", "Gamma4", "sigma2", "sigma3",
             "sigma4", "delta0", "kappa_st", "kappa_Rh"}
    assert gains <= set(data)
    defaults = Params()
    for k in gains:  # written out, and equal to the defaults (the paper's Table 2)
        assert data[k] == getattr(defaults, k), k
    assert presets.load("paper") == defaults
    assert "Table 2" in presets.provenance("paper")["source"]


# --- names and errors -------------------------------------------------------------------------

@pytest.mark.parametrize("bad", ["nosuch", "PAPER", "paper.toml", "../paper", "", "a/b", 3,
                                 None, b"paper"])
def test_unknown_preset_lists_the_presets(bad):
    with pytest.raises(presets.PresetError) as exc:
        presets.load(bad)
    msg = str(exc.value)
    assert "paper" in msg and "\n" not in msg
    assert isinstance(exc.value, ValueError)


def test_case_slip_gets_a_hint():
    with pytest.raises(ValueError, match="did you mean 'paper'"):
        presets.load("Paper")


def test_adding_a_file_pair_is_all_it_takes(demo_dir):
    assert "demo" in presets.names()
    prm = presets.load("demo")
    assert (prm.ms, prm.c1, prm.c2) == (300.0, 50.0, Params().c2)
    assert presets.provenance("demo")["seed"] is None


def test_a_preset_may_name_its_hardware(demo_dir):
    from suspensionlab.hardware import Hardware

    assert presets.hardware("paper") is None and presets.hardware("demo") is None
    hw = Hardware.ecu(1000.0)
    doc = {**{k: None for k in presets.PROVENANCE_KEYS}, "hardware": hw.model_dump()}
    (demo_dir / "demo.json").write_text(json.dumps(doc))
    assert presets.hardware("demo") == hw  # JSON round trip
    doc["hardware"] = {**hw.model_dump(), "rate_hz": "fast"}
    (demo_dir / "demo.json").write_text(json.dumps(doc))
    with pytest.raises(presets.PresetError, match=r"preset demo: 'hardware' .*rate_hz"):
        presets.hardware("demo")


def test_broken_preset_files_name_the_file_and_field(demo_dir):
    (demo_dir / "demo.toml").write_text("ms = -3.0\n")
    with pytest.raises(ParameterError, match=r"preset demo: .*demo\.toml: ms:"):
        presets.load("demo")
    (demo_dir / "demo.json").write_text('{"spec": null}')
    with pytest.raises(presets.PresetError, match="lacks seed, study, commit, date, figures"):
        presets.provenance("demo")
    (demo_dir / "demo.json").write_text("[1, 2]")
    with pytest.raises(presets.PresetError, match="JSON object"):
        presets.provenance("demo")
    (demo_dir / "demo.json").unlink()
    with pytest.raises(presets.PresetError, match="provenance file .*missing"):
        presets.provenance("demo")


# --- the --params rule --------------------------------------------------------------------------

def test_source_rule(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert presets.source("paper") == ("preset", "paper")
    assert presets.source("paper.toml") == ("file", "paper.toml")  # a suffix: a file
    assert presets.source("./paper") == ("file", "./paper")  # a separator: a file
    assert presets.source("mine") == ("file", "mine")  # not a preset: a file
    (tmp_path / "paper").write_text("ms = 300.0\n")
    with pytest.raises(presets.PresetError, match=r"ambiguous|both a file .* and the preset"):
        presets.source("paper")
    assert presets.resolve("./paper").ms == 300.0


@settings(max_examples=30, deadline=None)
@given(st.text(min_size=1, max_size=30))
def test_only_a_bare_preset_name_is_a_preset(text):
    if "\x00" in text:
        return
    kind, value = presets.source(text) if not os.path.lexists(text) else ("skip", text)
    if kind == "skip":
        return
    assert value == text
    assert kind == ("preset" if text in presets.names() else "file")


def test_cli_params_prints_a_preset(demo_dir):
    r = invoke("params", "--params", "demo", "--json")
    assert r.exit_code == 0, r.output
    rows = {row["name"]: row for row in json.loads(r.stdout)}
    assert rows["ms"]["value"] == 300.0 and rows["ms"]["label"] == "overridden"
    assert rows["c1"]["value"] == 50.0


@pytest.mark.parametrize("name", presets.names())
def test_cli_params_prints_every_shipped_preset(name):
    r = invoke("params", "--params", name, "--json")
    assert r.exit_code == 0, r.output
    rows = {row["name"]: row["value"] for row in json.loads(r.stdout)}
    prm = presets.load(name)
    assert rows["c1"] == prm.c1 and rows["kappa_st"] == prm.kappa_st


def test_cli_ambiguous_and_unknown_are_one_line_exit_2(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").write_text("ms = 300.0\n")
    r = invoke("params", "--params", "paper")
    assert r.exit_code == 2
    assert "./paper" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = invoke("params", "--params", "./paper", "--json")  # ./ picks the file
    assert r.exit_code == 0
    assert {x["name"]: x["value"] for x in json.loads(r.stdout)}["ms"] == 300.0
    r = invoke("params", "--params", "nosuch")
    assert r.exit_code == 2 and "the presets are" in r.stderr and "paper" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_cli_run_takes_a_preset(demo_dir):
    r = invoke("run", "--case", "1", "--system", "passive", "--params", "demo", "--json")
    assert r.exit_code == 0, r.output
    assert "ms = 300 kg" in r.stderr  # the overrides in force are echoed
