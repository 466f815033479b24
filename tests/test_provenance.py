"""Issue 20 item 5: every output records where it comes from (the code, the date, Python, the
numerical libraries, the optional extras), and the documents the report cites ship with the
package."""

from __future__ import annotations

import fnmatch
import importlib.util
import json
import re
import subprocess
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

from suspensionlab.infra.version import (
    NUMERICAL_DEPENDENCIES,
    __version__,
    provenance,
    provenance_line,
)

ROOT = Path(__file__).resolve().parents[1]


def test_provenance_names_the_code_the_libraries_and_the_extras():
    p = provenance()
    assert p["suspensionlab"] == __version__
    for d in ("numpy", "scipy", "numba", "control"):
        assert d in NUMERICAL_DEPENDENCIES
        assert p["dependencies"][d] == metadata.version(d)
    assert p["extras"]["hinf"]["present"] == (importlib.util.find_spec("slycot") is not None)
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00", p["date"])
    assert p["python"].startswith(".".join(map(str, __import__("sys").version_info[:2])))
    if (ROOT / ".git").exists():
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"],
                              capture_output=True, text=True).stdout.strip()
        assert p["commit"] == head and isinstance(p["dirty"], bool)
    line = provenance_line(p)
    assert f"suspensionlab {__version__}" in line and f"numpy {p['dependencies']['numpy']}" in line
    assert "extras: hinf " in line


def _tiny_tune(tmp_path) -> Path:
    iso = "iso:C@20:len=20"
    spec = tmp_path / "t.toml"
    spec.write_text(f"""
[study]
name = "prov"
controller = "skyhook"
trials = 2
population = 2

[parameters.c_sky]
low = 500.0
high = 5000.0

[roads]
specs = ["case1", "{iso}"]
[roads.t_end]
case1 = 1.0
"{iso}" = 1.0

[hardware]
profile = "ecu"
rate_hz = 1000.0
u_max_mA = "rated"
""")
    return spec


def test_tune_outputs_record_their_provenance_and_every_session(tmp_path):
    from suspensionlab.studies.tune import study as tune

    spec = _tiny_tune(tmp_path)
    out = tmp_path / "study"
    tune.run(spec, out, workers=1)
    more = spec.read_text().replace("trials = 2", "trials = 3")
    spec.write_text(more)
    tune.run(spec, out, workers=1)  # a second session, resumed
    doc = json.loads((out / "provenance.json").read_text())
    assert doc["written"]["dependencies"]["numpy"] == metadata.version("numpy")
    assert [s["trials_before"] for s in doc["sessions"]] == [0, 2]
    assert all({"commit", "date", "python", "dependencies", "extras"} <= set(s)
               for s in doc["sessions"])
    md = (out / "summary.md").read_text()
    assert "## Provenance" in md and "- trials 0-1 asked by: suspensionlab" in md
    assert "- trials 2-2 asked by:" in md and "scipy " in md
    path = tune.export(spec, out, 2)
    text = path.read_text()
    assert "# trial asked by: suspensionlab" in text and "# file written by:" in text


def test_sweep_summary_records_its_provenance(tmp_path):
    from suspensionlab.studies.sweep import run_sweep

    spec = tmp_path / "s.toml"
    spec.write_text("""
[sweep]
systems = ["passive"]
cases = [1]
samples = 2
seed = 1
chunk_size = 2

[params.ms]
dist = "uniform"
low = 250.0
high = 330.0
""")
    run_sweep(spec, tmp_path / "out", scheduler="inprocess")
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["provenance"]["dependencies"]["scipy"] == metadata.version("scipy")
    assert "extras" in s["provenance"]
    assert "Provenance: suspensionlab" in (tmp_path / "out" / "summary.md").read_text()


def test_the_report_records_its_provenance():
    schema = json.loads((ROOT / "src/suspensionlab/apps/metrics.schema.json").read_text())
    assert "provenance" in schema["required"]
    need = schema["properties"]["provenance"]["required"]
    assert {"commit", "date", "python", "dependencies", "extras"} <= set(need)
    import jsonschema

    jsonschema.validate({"a": 1} | {"provenance": provenance()},
                        {"type": "object", "properties": {"provenance":
                                                          schema["properties"]["provenance"]}})


def _shipped(name: str) -> bool:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    return any(fnmatch.fnmatch(name, pat) for pat in cfg["package-data"]["suspensionlab._docs"])


@pytest.mark.parametrize("doc", ["claims", "errata", "model", "numerics"])
def test_every_document_the_report_cites_ships_with_the_package(doc):
    """The report embeds these documents; every ``docs/<file>`` they cite must be installed
    with them (suspensionlab._docs), or an installed user has a dangling reference."""
    text = (ROOT / "docs" / f"{doc}.md").read_text()
    cited = set(re.findall(r"docs/([\w.-]+\.(?:json|log|md))", text))
    for name in cited:
        assert (ROOT / "docs" / name).is_file(), name
        assert _shipped(name), f"docs/{name} (cited by {doc}.md) is not in the package data"
    if doc == "claims":
        assert {"calibration.json", "sensitivity.log"} <= cited
