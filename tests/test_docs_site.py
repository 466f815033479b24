"""The documentation site (docs/site) builds with warnings as errors.

The same command as docs/site/about.md gives, into a temporary folder:
``sphinx-build -W --keep-going -b html docs/site OUT``. It reads every chapter of docs/,
every docstring of the API reference (autodoc + numpydoc) and runs the gallery
(examples/plot_*.py), so a broken cross-reference, a malformed numpydoc section or a
failing example fails here. About 20 s with numba's cache warm, up to a minute cold.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / "docs" / "site"

pytest.importorskip("sphinx", reason="the docs extra (pip install -e '.[docs]') is missing")
pytest.importorskip("numpydoc")
pytest.importorskip("sphinx_gallery")
pytest.importorskip("myst_parser")


def test_site_is_not_a_package_of_the_wheel():
    """docs/ is shipped as suspensionlab._docs; the Sphinx project beside it must not be."""
    import tomllib

    assert not (SITE / "__init__.py").exists()
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert not any(p.startswith("suspensionlab._docs.") for p in cfg["packages"])
    assert sorted(p.name for p in (ROOT / "docs").glob("*.py")) == ["__init__.py"]


def test_every_chapter_is_in_the_site():
    """Each docs/*.md has its include stub in docs/site/chapters and a place in the index."""
    index = (SITE / "index.md").read_text()
    for md in sorted((ROOT / "docs").glob("*.md")):
        stub = SITE / "chapters" / md.name
        assert stub.is_file(), f"{stub} missing: add the chapter to the site"
        assert f"../../{md.name}" in stub.read_text(), stub
        assert f"chapters/{md.stem}\n" in index, f"{md.name} is not in docs/site/index.md"


@pytest.mark.docs
def test_sphinx_build_has_no_warnings(tmp_path):
    out = tmp_path / "html"
    warnings = tmp_path / "warnings.txt"
    env = {**os.environ, "MPLBACKEND": "Agg",
           "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT / "src"),
                                                       os.environ.get("PYTHONPATH")]))}
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
           "-d", str(tmp_path / "doctrees"), "-w", str(warnings), str(SITE), str(out)]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    log = warnings.read_text() if warnings.exists() else ""
    assert proc.returncode == 0, (
        f"sphinx-build failed (exit {proc.returncode}):\n{log or proc.stderr[-6000:]}\n"
        f"{proc.stdout[-2000:]}")
    assert not log.strip(), log
    for page in ("index.html", "api/index.html", "api/suspensionlab.road.html",
                 "chapters/errata.html", "auto_examples/plot_quickstart.html"):
        assert (out / page).is_file(), page
    errata = (out / "chapters" / "errata.html").read_text()
    assert 'id="e14"' in errata  # the chapters' <a id> anchors are link targets
    model = (out / "chapters" / "model.html").read_text()
    assert 'href="errata.html#e14"' in model
