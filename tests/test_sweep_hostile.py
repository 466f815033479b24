"""Hostile sweeps (issue 8, items 5, 15, 16, 17, 18, 22): every spec, sweep folder and
scheduler address is either refused before any work, in one line naming the culprit, or runs
to a correct result; never a traceback, a hang or a silent coercion."""

import json
import math
import re
import shutil
import tempfile
import warnings
from pathlib import Path
from unittest.mock import patch

import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from suspensionlab.apps.cli import app
from suspensionlab.studies import sweep as sw
from suspensionlab.studies.sweep import ManifestError, SpecError, SweepWarning, load_spec, run_sweep

BASE = """
[sweep]
systems = ["passive"]
cases = [1]
samples = 6
seed = 3
t_end = 1.0
chunk_size = 2

[params.ms]
dist = "uniform"
low = 250.0
high = 330.0
"""


def write(d: Path, text: str = BASE, name: str = "spec.toml") -> Path:
    p = d / name
    p.write_text(text)
    return p


def one_line(msg: str) -> str:
    assert "\n" not in msg and 0 < len(msg) <= 800 and "Traceback" not in msg
    return msg


def refused(tmp_path: Path, text: str, match: str) -> str:
    """The spec is refused with a one-line SpecError matching ``match``; nothing written."""
    p = write(tmp_path, text)
    out = tmp_path / "out"
    with pytest.raises(SpecError, match=match) as exc:
        run_sweep(p, out, scheduler="inprocess")
    assert not out.exists()
    return one_line(str(exc.value))


# --- item 18: types, strictly -----------------------------------------------------------------

@pytest.mark.parametrize("old,new,match", [
    ("samples = 6", "samples = true", r"sweep\.samples: .*integer \(got True\)"),
    ("seed = 3", 'seed = "3"', r"sweep\.seed: .*integer \(got '3'\)"),
    ("t_end = 1.0", "t_end = true", r"sweep\.t_end: .*number \(got True\)"),
    ("t_end = 1.0", "t_end = nan", r"sweep\.t_end: .*finite"),
    ("t_end = 1.0", 't_end = "1.0"', r"sweep\.t_end"),
    ("chunk_size = 2", "chunk_size = 2.5", r"sweep\.chunk_size"),
    ('systems = ["passive"]', 'systems = "passive"', r"sweep\.systems"),
    ('systems = ["passive"]', 'systems = ["passive", "passive"]', r"systems repeat"),
    ("cases = [1]", "cases = [true]", r"sweep\.cases"),
    ("cases = [1]", "cases = [1.0]", r"sweep\.cases"),
    ("low = 250.0", "low = true", r"params\.ms\.low"),
    ("high = 330.0", 'high = "330"', r"params\.ms\.high"),
    ("seed = 3", "seed = 3\nfoo = 1", r"sweep\.foo: unknown key"),
    ("high = 330.0", "high = 330.0\nmean = 300.0", r"params\.ms: uniform does not use mean"),
    ('systems = ["passive"]', "", r"sweep\.systems: Field required"),
    ('dist = "uniform"', 'dist = "beta"', r"params\.ms\.dist"),
])
def test_wrong_types_and_keys_refused(tmp_path, old, new, match):
    assert old in BASE
    refused(tmp_path, BASE.replace(old, new), match)


@pytest.mark.parametrize("base,match", [
    ("Cs = true", r"\[base\]: Cs: .*not a bool"),
    ('Cs = "1000"', r"\[base\]: Cs: .*not a string"),
    ("ms = 300.0", r"ms both varied in \[params\] and fixed in \[base\]"),
    ("mass = 1.0", r"\[base\]: .*mass"),
])
def test_bad_base_refused(tmp_path, base, match):
    refused(tmp_path, BASE + f"\n[base]\n{base}\n", match)


def test_unreadable_spec_files(tmp_path):
    (tmp_path / "bin.toml").write_bytes(b"\x00\xff\xfe\x80 garbage")
    (tmp_path / "deep.toml").write_text("x = " + "[" * 3000 + "]" * 3000 + "\n")
    for p in (tmp_path / "bin.toml", tmp_path / "deep.toml", tmp_path,
              tmp_path / "missing.toml"):
        with pytest.raises(SpecError) as exc:
            load_spec(p)
        one_line(str(exc.value))


# --- item 15: unbounded work, refused before anything is drawn --------------------------------

def _grid(name: str, n: int) -> str:
    return (f"[params.{name}]\ndist = 'grid'\nvalues = ["
            + ", ".join(f"{100.0 + i}" for i in range(n)) + "]\n")


@pytest.mark.parametrize("text,match", [
    (BASE.replace("samples = 6", "samples = 10000000"),
     r"sweep\.samples = 10000000 .*= 1e\+07 runs: at most 1000000 runs"),
    ('[sweep]\nsystems = ["nac", "passive"]\ncases = [2, 3]\nt_end = 3.0\n'
     + _grid("Cs", 1000) + _grid("Ks", 1000) + _grid("mu", 1000),
     r"1000 values of params\.Cs .*= 4e\+09 runs: at most 1000000"),
    (BASE.replace("t_end = 1.0", "t_end = 1.0\ndt_out = 1e-7"),
     r"10000001 output samples per run need 1\.\d+ GiB .* 256 MiB"),
    (BASE.replace("samples = 6", "samples = 100000").replace("chunk_size = 2", "chunk_size = 1"),
     r"100000 chunks: at most 2000; set chunk_size >= 50"),
    (BASE.replace("samples = 6", "samples = 2000").replace("t_end = 1.0", "t_end = 10000.0"),
     r"2e\+07 simulated seconds: at most 1e\+07"),
])
def test_unbounded_work_refused_before_drawing(tmp_path, monkeypatch, text, match):
    def no_drawing(spec):
        raise AssertionError("drew the variants of a sweep too large to run")

    monkeypatch.setattr(sw, "_variant_table", no_drawing)
    refused(tmp_path, text, match)


# --- item 17: spec errors found before the work -----------------------------------------------

def test_errors_found_before_any_run(tmp_path, monkeypatch):
    def no_run(*a, **k):
        raise AssertionError("a chunk ran before the spec was fully checked")

    monkeypatch.setattr(sw, "run_chunk", no_run)
    refused(tmp_path, BASE.replace("t_end = 1.0", "t_end = 0.6"),
            r"sweep\.t_end = 0\.6 s ends before the last event of road case1 at 0\.75 s")
    refused(tmp_path, BASE.replace("t_end = 1.0", "t_end = 0.8\ndt_out = 0.9"),
            r"dt_out \(0\.9\) must not exceed t_end \(0\.8\)")
    refused(tmp_path, BASE.replace("seed = 3", "seed = -1"), r"sweep\.seed: .*>= 0|sweep\.seed")
    (tmp_path / "bad.csv").write_text("t,xr\n0,0\n0.5,abc\n1,0\n")
    refused(tmp_path, BASE.replace("cases = [1]", "roads = ['bad.csv']"),
            r"sweep\.roads: .*bad\.csv")
    refused(tmp_path, BASE.replace("cases = [1]", "roads = ['nowhere.csv']"),
            r"road file not found: .*nowhere\.csv")
    (tmp_path / "late.csv").write_text("t,xr\n0,0\n1.2,0\n1.35,0.02\n1.5,0\n2,0\n")
    refused(tmp_path, BASE.replace("cases = [1]", "roads = ['late.csv']"),
            r"ends before the last event of road .*late\.csv at 1\.5 s")
    refused(tmp_path, BASE.replace("low = 250.0", "low = -300.0").replace("high = 330.0",
                                                                           "high = -200.0"),
            r"variant 0 .*ms")


def test_flat_road_sweep_finishes_with_its_figures(tmp_path):
    """A road without a window has no compensation (NaN): the figures used to die on it,
    after all the work was done."""
    (tmp_path / "flat.csv").write_text("t,xr\n0,0\n0.5,0\n1,0\n")
    p = write(tmp_path, BASE.replace("cases = [1]", "roads = ['flat.csv']"))
    summary = run_sweep(p, tmp_path / "out", scheduler="inprocess")
    assert summary["runs"] == 6
    assert (tmp_path / "out" / "figures" / "scatter_ms.svg").is_file()


# --- item 16: sweep state that could lie ------------------------------------------------------

def _close(fig, stem):
    from suspensionlab.figures import plt

    plt.close(fig)  # the figures are built (and could fail); writing them is tested elsewhere
    return ()


@pytest.fixture
def quick_figures(monkeypatch):
    monkeypatch.setattr("suspensionlab.studies.sweep.save_both", _close)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished 3-chunk sweep and its table."""
    d = tmp_path_factory.mktemp("state")
    spec = write(d)
    with patch("suspensionlab.studies.sweep.save_both", _close):
        run_sweep(spec, d / "out", scheduler="inprocess")
    return spec, d / "out", pd.read_parquet(d / "out" / "runs.parquet")


def _copy(finished, tmp_path) -> Path:
    out = tmp_path / "out"
    shutil.copytree(finished[1], out)
    return out


def _truncate(out):
    p = out / "chunks" / "chunk-00001.parquet"
    p.write_bytes(p.read_bytes()[:200])
    return ["chunk-00001.parquet"]


def _swap(out):
    a, b = out / "chunks" / "chunk-00000.parquet", out / "chunks" / "chunk-00002.parquet"
    da, db = a.read_bytes(), b.read_bytes()
    a.write_bytes(db)
    b.write_bytes(da)
    return ["chunk-00000.parquet", "chunk-00002.parquet"]


def _edit(out):
    p = out / "chunks" / "chunk-00002.parquet"
    df = pd.read_parquet(p)
    df.loc[0, "max_abs_xs"] = 0.5  # still valid Parquet, with a value no run produced
    df.to_parquet(p, index=False)
    return ["chunk-00002.parquet"]


def _delete(out):
    (out / "chunks" / "chunk-00001.parquet").unlink()
    return ["chunk-00001.parquet"]


@pytest.mark.parametrize("tamper", [_truncate, _swap, _edit, _delete])
def test_damaged_chunk_detected_and_recomputed(quick_figures, finished, tmp_path, tamper):
    spec, _, ref = finished
    out = _copy(finished, tmp_path)
    names = tamper(out)
    with pytest.warns(SweepWarning) as rec:
        run_sweep(spec, out, scheduler="inprocess")
    msgs = [one_line(str(w.message)) for w in rec if issubclass(w.category, SweepWarning)]
    assert len(msgs) == 1 and all(n in msgs[0] for n in names)
    pd.testing.assert_frame_equal(pd.read_parquet(out / "runs.parquet"), ref, check_exact=True)
    with warnings.catch_warnings():  # the repair is complete: a rerun finds nothing wrong
        warnings.simplefilter("error", SweepWarning)
        run_sweep(spec, out, scheduler="inprocess")


@pytest.mark.parametrize("content,why", [
    ("", r"empty\)"),
    ('{"format": 2, "spec_', r"not JSON"),
    ("[1, 2]", r"a JSON list, not an object"),
    ('{"format": 2, "spec_hash": "x"}', r"no key"),
])
def test_damaged_manifest_is_a_clear_error(quick_figures, finished, tmp_path, content, why):
    spec, _, ref = finished
    out = _copy(finished, tmp_path)
    (out / "manifest.json").write_text(content)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "chunks").iterdir()}
    with pytest.raises(ManifestError, match=r"manifest\.json is unreadable \(" + why) as exc:
        run_sweep(spec, out, scheduler="inprocess")
    assert "delete it to recompute" in one_line(str(exc.value))
    assert before == {p.name: p.stat().st_mtime_ns for p in (out / "chunks").iterdir()}
    r = CliRunner().invoke(app, ["sweep", str(spec), "--out", str(out), "--scheduler",
                                 "inprocess"])
    assert r.exit_code == 2 and r.stderr.startswith("error: ")
    one_line(r.stderr.strip())
    # deleting the manifest is the consent to recompute: the same table comes back
    (out / "manifest.json").unlink()
    run_sweep(spec, out, scheduler="inprocess")
    pd.testing.assert_frame_equal(pd.read_parquet(out / "runs.parquet"), ref, check_exact=True)


def test_road_csv_changed_between_kill_and_resume(quick_figures, tmp_path):
    road = tmp_path / "bump.csv"
    road.write_text("t,xr\n0,0\n0.2,0.01\n0.4,0\n1,0\n")
    spec = write(tmp_path, BASE.replace("cases = [1]", "roads = ['bump.csv']"))
    _, h1 = load_spec(spec)
    out = tmp_path / "out"
    run_sweep(spec, out, scheduler="inprocess")
    # a kill after the first chunk: the manifest records one finished chunk
    m = json.loads((out / "manifest.json").read_text())
    m["done"] = [0]
    m["sha256"] = {"0": m["sha256"]["0"]}
    (out / "manifest.json").write_text(json.dumps(m))
    road.write_text("t,xr\n0,0\n0.2,0.03\n0.4,0\n1,0\n")  # same path, other content
    _, h2 = load_spec(spec)
    assert h1 != h2  # the hash covers the road's content, not only its path
    with pytest.raises(ManifestError, match=r"road file .*bump\.csv changed since the sweep"):
        run_sweep(spec, out, scheduler="inprocess")
    assert json.loads((out / "manifest.json").read_text())["done"] == [0]  # untouched


def test_other_spec_in_the_same_folder_refused(quick_figures, finished, tmp_path):
    out = _copy(finished, tmp_path)
    other = write(tmp_path, BASE.replace("seed = 3", "seed = 4"), "other.toml")
    with pytest.raises(ManifestError, match="holds a different sweep"):
        run_sweep(other, out, scheduler="inprocess")


def test_user_files_in_the_folder_are_kept(quick_figures, finished, tmp_path):
    spec, _, ref = finished
    out = _copy(finished, tmp_path)
    (out / "notes.txt").write_text("mine")
    run_sweep(spec, out, scheduler="inprocess")
    assert (out / "notes.txt").read_text() == "mine"


# --- items 5 and 22: scheduler addresses ------------------------------------------------------

@pytest.mark.parametrize("address,match", [
    ("not a url", r"--scheduler 'not a url' is not an address"),
    ("file:///x", r"--scheduler 'file:///x': file:// is not a Dask scheme"),
    ("tcp://127.0.0.1", r"missing port"),
    ("tcp://127.0.0.1:1", r"cannot reach the Dask scheduler tcp://127\.0\.0\.1:1 within 1 s"),
])
def test_bad_scheduler_one_line_and_nothing_written(tmp_path, monkeypatch, address, match):
    # port 1 on 127.0.0.1 is closed
    monkeypatch.setattr("suspensionlab.infra.parallel.CONNECT_TIMEOUT", 1.0)
    spec = write(tmp_path)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["sweep", str(spec), "--out", str(out), "--scheduler",
                                 address])
    assert r.exit_code == 2, r.output
    err = one_line(r.stderr.strip())
    assert err.startswith("error: ") and re.search(match, err)
    assert not out.exists()  # no chunks/, no manifest.json


# --- hypothesis: generated specs --------------------------------------------------------------

def to_toml(doc: dict) -> str:
    """A minimal TOML writer for the generated documents (tables nest, values inline)."""
    def val(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if \
                math.isinf(v) else repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return "{" + ", ".join(f"{json.dumps(k)} = {val(x)}" for k, x in v.items()) + "}"

    lines: list[str] = []

    def table(prefix: str, d: dict) -> None:
        if prefix:
            lines.append(f"[{prefix}]")
        lines.extend(f"{json.dumps(k)} = {val(v)}" for k, v in d.items()
                     if not isinstance(v, dict))
        for k, v in d.items():
            if isinstance(v, dict):
                table(f"{prefix}.{json.dumps(k)}" if prefix else json.dumps(k), v)

    table("", doc)
    return "\n".join(lines) + "\n"


junk = st.one_of(st.booleans(), st.integers(-10**20, 10**20), st.floats(),
                 st.text(max_size=8), st.lists(st.integers(-2, 6), max_size=3),
                 st.just({"x": 1}))
def ok_or(valid, *bad, p_bad: float = 0.15):
    """A valid value, or with probability ``p_bad`` a hostile one."""
    hostile = st.one_of(junk, *bad)
    cut = round(100 * (1 - p_bad))
    return st.sampled_from(range(100)).flatmap(lambda i: hostile if i >= cut else valid)


num = ok_or(st.floats(200.0, 400.0), st.booleans(), st.text("0123456789.", max_size=4),
            st.floats())


def with_rare(strategy, key: str, p: float = 0.1):
    """``strategy``'s dicts, with probability p given an extra key holding junk."""
    cut = round(100 * (1 - p))
    extra = st.sampled_from(range(100)).flatmap(
        lambda i: st.fixed_dictionaries({key: junk}) if i >= cut else st.just({}))
    return st.tuples(strategy, extra).map(lambda t: {**t[0], **t[1]})


dists = with_rare(st.fixed_dictionaries(
    {"dist": ok_or(st.sampled_from(["uniform", "normal", "list", "grid"]), st.just("beta"))},
    optional={"low": num, "high": num, "mean": num, "std": ok_or(st.floats(1.0, 20.0)),
              "values": ok_or(st.lists(num, min_size=0, max_size=3))}), "extra")
sweeps = with_rare(st.fixed_dictionaries(
    {"systems": ok_or(st.just(["passive"]), st.just(["passive", "passive"]), st.just([]),
                      st.just(["rocket"])),
     "cases": ok_or(st.just([1]), st.just([5]))},
    optional={"samples": ok_or(st.integers(1, 3), st.just(0), st.just(10**7)),
              "seed": ok_or(st.integers(0, 2**40), st.just(-1)),
              "t_end": ok_or(st.sampled_from([0.8, 1.0, 1]), st.just(0.5)),
              "dt_out": ok_or(st.sampled_from([1e-3, 2e-3]), st.just(1e-9), st.just(2.0)),
              "rtol": ok_or(st.just(1e-6), st.just(0.0)),
              "chunk_size": ok_or(st.integers(1, 4), st.just(0))}), "unknown_key")
specs = with_rare(st.fixed_dictionaries(
    {"sweep": ok_or(sweeps, p_bad=0.05)},
    optional={"params": st.dictionaries(st.sampled_from(["ms", "Cs", "mass", "design_gains"]),
                                        ok_or(dists), max_size=2),
              "base": st.dictionaries(st.sampled_from(["Cs", "mu", "nope", "u_max_mA"]), num,
                                      max_size=2)}), "extra")


def _well_typed(doc: dict) -> bool:
    """What an accepted spec must have been: no bool or string taken as a number."""
    def is_num(v):
        return type(v) in (int, float)

    s = doc["sweep"]
    ints = all(type(s[k]) is int for k in ("samples", "seed", "chunk_size") if k in s)
    floats = all(is_num(s[k]) for k in ("t_end", "dt_out", "rtol") if k in s)
    lists = all(type(c) is int for c in s.get("cases", []))
    dist_ok = all(is_num(v) for d in doc.get("params", {}).values()
                  for k, v in d.items() if k in ("low", "high", "mean", "std"))
    values_ok = all(is_num(v) for d in doc.get("params", {}).values()
                    for v in d.get("values", []))
    base_ok = all(is_num(v) for v in doc.get("base", {}).values())
    return ints and floats and lists and dist_ok and values_ok and base_ok


@settings(max_examples=30, deadline=None)
@given(doc=specs)
def test_generated_specs_refused_in_one_line_or_run(doc):
    with tempfile.TemporaryDirectory() as d, patch("suspensionlab.studies.sweep.save_both", _close):
        p = Path(d) / "spec.toml"
        p.write_text(to_toml(doc))
        out = Path(d) / "out"
        try:
            summary = run_sweep(p, out, scheduler="inprocess")
        except SpecError as exc:
            one_line(str(exc))
            assert not out.exists()  # refused before anything was written
            return
        assert _well_typed(doc), doc  # accepted only if nothing had to be coerced
        df = pd.read_parquet(out / "runs.parquet")
        assert summary["runs"] == len(df) and df["run_id"].tolist() == list(range(len(df)))


@settings(max_examples=20, deadline=None)
@given(text=st.one_of(st.text(max_size=200), st.binary(max_size=200).map(
    lambda b: b.decode("latin-1"))))
def test_generated_text_is_refused_or_valid(text):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "spec.toml"
        p.write_bytes(text.encode("utf-8", "surrogatepass"))
        try:
            load_spec(p)
        except SpecError as exc:
            one_line(str(exc))



def test_out_that_cannot_be_used_is_one_line(tmp_path):
    spec = write(tmp_path)
    (tmp_path / "afile").write_text("mine")
    (tmp_path / "theirs").mkdir()
    (tmp_path / "theirs" / "thesis.txt").write_text("mine")
    for out in (tmp_path / "afile", tmp_path / "theirs"):
        r = CliRunner().invoke(app, ["sweep", str(spec), "--out", str(out), "--scheduler",
                                     "inprocess"])
        assert r.exit_code == 2 and r.stderr.startswith("error: output directory")
        one_line(r.stderr.strip())
    assert (tmp_path / "afile").read_text() == "mine"
    assert sorted(p.name for p in (tmp_path / "theirs").iterdir()) == ["thesis.txt"]


def test_identical_draws_refused(tmp_path):
    """samples > 1 with nothing random would run the same variant samples times."""
    grid_only = BASE.replace('dist = "uniform"\nlow = 250.0\nhigh = 330.0',
                             'dist = "grid"\nvalues = [250.0, 330.0]')
    refused(tmp_path, grid_only, r"sweep\.samples = 6, but no parameter has a random")
    refused(tmp_path, BASE.split("[params.ms]")[0], r"sweep\.samples = 6, but no parameter")
