"""Draw docs/img/architecture.svg and .png: the package's floors, from pyproject.toml's
import-linter layers contract (the figure is the contract CI checks), with the number of
modules and lines of each folder.

    python scripts/architecture_figure.py
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyBboxPatch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "suspensionlab"
OWNS = {
    "apps": "cli, report", "studies": "compare, paper, tune, sweep, robustness",
    "gym": "gymnasium envs", "figures": "run and car figures", "api": "simulate(...)",
    "vehicle": "full car", "sim": "systems, runs, ECU loop", "presets": "parameter sets",
    "hardware": "ECU options, estimator", "controllers": "registry, laws",
    "model": "params, plant, NAC eqs.", "road": "roads", "scoring": "metrics, ISO 2631",
    "numerics": "jit, integrators", "infra": "checks, outdir, parallel",
}


def _size(name: str) -> tuple[int, int]:
    path = SRC / name
    files = list(path.rglob("*.py")) if path.is_dir() else [path.with_suffix(".py")]
    return len(files), sum(len(f.read_text().splitlines()) for f in files)


def main() -> None:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    layers = cfg["tool"]["importlinter"]["contracts"][0]["layers"]
    fig, ax = plt.subplots(figsize=(8.5, 0.62 * len(layers) + 0.6))
    n = len(layers)
    for i, layer in enumerate(layers):
        names = [s.strip() for s in layer.split("|")]
        y = n - 1 - i
        w = 7.6 / len(names)
        for j, name in enumerate(names):
            x = 0.2 + j * w
            mods, lines = _size(name)
            ax.add_patch(FancyBboxPatch((x, y + 0.1), w - 0.15, 0.62,
                                        boxstyle="round,pad=0.02", fc="#e8eef7", ec="#34568b"))
            label = f"{name}/" if (SRC / name).is_dir() else f"{name}.py"
            ax.text(x + 0.1, y + 0.52, label, fontsize=9, weight="bold", va="center")
            size = (f"{mods} modules, {lines} lines" if len(names) < 3
                    else f"{mods} mod., {lines} l.")
            ax.text(x + w - 0.25, y + 0.52, size, fontsize=6.5,
                    va="center", ha="right", color="#555")
            ax.text(x + 0.1, y + 0.26, OWNS.get(name, ""), fontsize=7, va="center",
                    color="#333")
        if i < n - 1:
            ax.annotate("", xy=(8.05, y - 0.2), xytext=(8.05, y + 0.35),
                        arrowprops=dict(arrowstyle="->", color="#8b3434"))
    ax.text(8.2, n / 2, "imports only\nfloors below", rotation=90, va="center", fontsize=8,
            color="#8b3434")
    ax.set_xlim(0, 8.6)
    ax.set_ylim(-0.1, n)
    ax.axis("off")
    ax.set_title("suspensionlab: floors of the package (import-linter layers contract)",
                 fontsize=10)
    out = ROOT / "docs" / "img" / "architecture"
    fig.savefig(out.with_suffix(".svg"), bbox_inches="tight")
    fig.savefig(out.with_suffix(".png"), dpi=130, bbox_inches="tight")
    print(out.with_suffix(".svg"), out.with_suffix(".png"))


if __name__ == "__main__":
    main()
