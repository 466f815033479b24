"""`reproduce` speaks when no terminal is attached (issue 20, item 13): one progress line per
step on stderr, the first saying that a first run compiles; with a terminal the bar stays."""

from __future__ import annotations

from typer.testing import CliRunner

from suspensionlab.apps import cli


def _fake_report(out, quick=False, params=None, progress=None, total=None):
    """write_report's contract without the work: the total, two steps, a document."""
    total(2)
    progress("nac case 1")
    progress("figure 5")
    return {"claims": [], "_elapsed_s": 0.0}


def test_reproduce_prints_progress_lines_without_a_terminal(tmp_path, monkeypatch):
    monkeypatch.setattr(cli, "write_report", _fake_report)
    res = CliRunner().invoke(cli.app, ["reproduce", "--out", str(tmp_path / "rep")])
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("reproduce:")]
    assert "compiles" in lines[0], lines
    assert lines[1].startswith("reproduce: [1/2] nac case 1 (") and lines[1].endswith(" s)")
    assert lines[2].startswith("reproduce: [2/2] figure 5 (")
    assert not any(ln.startswith("reproduce:") for ln in res.stdout.splitlines())
