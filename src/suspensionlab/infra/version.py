"""The package's version, in one place (pyproject.toml reads it from here), and the provenance
every output records (:func:`provenance`): which code, when, on which Python and numerical
libraries, with which optional extras.

>>> p = provenance()
>>> p["suspensionlab"] == __version__ and "numpy" in p["dependencies"]
True
"""

from __future__ import annotations

import datetime as _dt
import functools
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

__version__ = "0.1.0"

#: the distributions whose versions can change a number: the numerical stack and the tools
#: that drive the studies
NUMERICAL_DEPENDENCIES = ("numpy", "scipy", "numba", "llvmlite", "control", "pandas",
                          "matplotlib", "optuna", "pydantic", "dask", "gymnasium")
#: optional extras and the distributions that make them present (slycot: python-control's
#: H-infinity synthesis and its choice of Riccati solver, the ``hinf`` extra)
OPTIONAL_EXTRAS = {"hinf": ("slycot",)}


def _dist_version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


@functools.cache
def _commit() -> tuple[str | None, bool | None]:
    """(commit, dirty) of the git checkout this package runs from; (None, None) when it is
    installed from a wheel (no checkout) or git is missing."""
    root = Path(__file__).resolve().parents[3]
    if not (root / ".git").exists() or not (root / "pyproject.toml").is_file():
        return None, None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10, check=True).stdout.strip() != ""
    except (OSError, subprocess.SubprocessError):
        return None, None
    return head or None, dirty


def provenance() -> dict[str, Any]:
    """Where a result comes from: the record every output of the package carries (report.md
    and metrics.json, league.md and league.html, every tune and sweep output, the presets).

    Returns
    -------
    dict
        ``suspensionlab`` (the version), ``commit`` (the git commit of the checkout the
        package runs from, None for an installed wheel: then the version identifies the
        code), ``dirty`` (uncommitted changes to tracked files; None without a checkout),
        ``date`` (UTC, ISO 8601, seconds), ``python`` (version and implementation),
        ``platform``, ``dependencies`` (version of each of :data:`NUMERICAL_DEPENDENCIES`,
        None if absent) and ``extras`` (for each of :data:`OPTIONAL_EXTRAS`: present or not,
        with the versions of its distributions).
    """
    commit, dirty = _commit()
    extras = {}
    for extra, dists in OPTIONAL_EXTRAS.items():
        vers = {d: _dist_version(d) for d in dists}
        extras[extra] = {"present": all(v is not None for v in vers.values()), **vers}
    return {
        "suspensionlab": __version__,
        "commit": commit,
        "dirty": dirty,
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "python": f"{platform.python_version()} ({sys.implementation.name})",
        "platform": platform.platform(terse=True),
        "dependencies": {d: _dist_version(d) for d in NUMERICAL_DEPENDENCIES},
        "extras": extras,
    }


def provenance_line(prov: dict[str, Any] | None = None) -> str:
    """:func:`provenance` as one line of text for a report, a summary or a file comment.

    Parameters
    ----------
    prov : dict, optional
        A record of :func:`provenance` (default: a new one).

    Returns
    -------
    str
        E.g. ``suspensionlab 0.1.0, commit 1a2b3c4d5e6f (clean), 2026-12-21T21:05:00+00:00;
        Python 3.11.7; numpy 2.4.6, scipy ...; extras: hinf absent``.
    """
    p = prov or provenance()
    code = f"suspensionlab {p['suspensionlab']}"
    if p.get("commit"):
        code += f", commit {p['commit'][:12]}" + (" (with uncommitted changes)" if p.get("dirty")
                                                  else "")
    else:
        code += " (installed; no git checkout)"
    deps = ", ".join(f"{k} {v}" for k, v in p["dependencies"].items() if v)
    extras = ", ".join(
        f"{k} " + ("present (" + ", ".join(f"{d} {v}" for d, v in e.items() if d != "present")
                   + ")" if e["present"] else "absent")
        for k, e in p["extras"].items())
    return f"{code}, {p['date']}; Python {p['python']}; {deps}; extras: {extras}"
