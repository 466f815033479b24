"""The repository as a newcomer meets it (issue 20, item 15): a licence that matches the
package's metadata, a valid citation file that names the paper the report names, a README
that says who it is for and how to install safely, and outputs that git does not pick up."""

import re
import subprocess
import tomllib
from pathlib import Path

import pytest
import yaml

from suspensionlab.apps import report as R

ROOT = Path(__file__).resolve().parents[1]


def test_licence_file_is_the_mit_licence_that_pyproject_declares():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert meta["license"] == {"text": "MIT"}
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License")
    assert "Permission is hereby granted, free of charge" in text


def test_citation_file_cites_the_software_and_the_paper_the_report_cites():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0"
    assert {"title", "authors", "message", "version", "license"} <= set(cff)
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert cff["version"] == meta["version"] and cff["license"] == "MIT"
    paper = cff["preferred-citation"]
    doi = re.search(r"doi:(10\.\S+?)\]", R.PAPER_CITATION).group(1)
    assert paper["doi"] == doi
    assert (paper["journal"], paper["volume"], paper["issue"], paper["year"]) == \
        ("Machines", 8, 3, 2020)
    assert [a["family-names"] for a in paper["authors"]] == ["Al Aela", "Kenne",
                                                             "Angue Mintsa"]
    assert paper["title"] in R.PAPER_CITATION


def test_readme_says_who_it_is_for_how_to_cite_and_to_use_a_venv():
    readme = (ROOT / "README.md").read_text()
    heads = re.findall(r"^## (.+)$", readme, flags=re.M)
    assert {"Who it is for", "Quickstart", "How to cite"} <= set(heads)
    quick = readme.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    assert "venv" in quick
    # exactly two commands: one installs and reproduces, one installs and tests
    blocks = re.findall(r"```bash\n(.*?)```", quick, flags=re.S)
    assert [b.strip() for b in blocks] == ['pip install . && suspensionlab reproduce',
                                           'pip install -e ".[test]" && pytest']
    assert "T3-vel" in readme  # the failing Table 3 claim is named


def test_readme_links_every_document_it_names_and_they_exist():
    readme = (ROOT / "README.md").read_text()
    prose = re.sub(r"```.*?```", "", readme, flags=re.S)
    prose = re.sub(r"\[[^]]*\]\([^)]*\)", "", prose)  # drop the links themselves
    unlinked = sorted(set(re.findall(r"\bdocs/[a-z_]+\.md\b", prose)))
    assert unlinked == [], f"docs named but not linked: {unlinked}"
    for target in re.findall(r"\]\(((?:docs|examples|scripts|benchmarks)/[^)#]+)", readme):
        assert (ROOT / target).exists(), target
    for target in ("LICENSE", "CITATION.cff"):
        assert f"]({target})" in readme


@pytest.mark.parametrize("path", ["reproduce_out/report.md", "sweep_out/runs.parquet",
                                  "tune_out/study.db", "tune_nac/summary.md",
                                  "league/league.md", "full_league/league.csv"])
def test_command_outputs_in_a_checkout_are_ignored_by_git(path):
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    r = subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT)
    assert r.returncode == 0, f"{path} is not ignored by .gitignore"


def test_no_downloaded_distribution_is_tracked():
    """Dependencies are installed from PyPI, never vendored: a `pip download` left in the
    checkout once put 17 wheels of cffconvert's dependencies into a commit."""
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    bundled = [p for p in tracked if p.endswith((".whl", ".tar.gz", ".zip", ".egg"))]
    assert bundled == [], f"distributions tracked by git: {bundled}"
    r = subprocess.run(["git", "check-ignore", "-q", "six-1.17.0-py2.py3-none-any.whl"],
                       cwd=ROOT)
    assert r.returncode == 0, "*.whl is not ignored by .gitignore"
