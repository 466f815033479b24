"""The ``suspensionlab`` command line."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from .params import ParameterError, Params, load_params
from .results import SimulationError, atomic_write_text

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Simulate the NAC electrohydraulic quarter-car active suspension.")
console = Console()
err_console = Console(stderr=True)


def _fail(msg: str) -> None:
    err_console.print(f"[bold red]error:[/] {msg}", highlight=False)
    raise typer.Exit(2)


def _load(params: Path | None) -> Params:
    if params is None:
        return Params()
    try:
        return load_params(params)
    except ParameterError as exc:
        _fail(str(exc))
    raise AssertionError  # unreachable


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    if isinstance(v, list):
        if v and isinstance(v[0], list):
            return ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in v) or "none"
        return ", ".join(_fmt(x) for x in v) or "none"
    return str(v)


@app.command()
def params(params: Path | None = typer.Option(None, "--params", help="TOML overrides"),
           json_out: bool = typer.Option(False, "--json", help="print JSON only")) -> None:
    """Print every parameter with its value, unit and evidence label."""
    prm = _load(params)
    rows = prm.table()
    if json_out:
        print(json.dumps([{k: r[k] for k in ("name", "value", "unit", "label")} for r in rows],
                         indent=1))
        return
    t = Table(title="suspensionlab parameters")
    for col in ("name", "value", "unit", "label", "description"):
        t.add_column(col, overflow="fold")
    for r in rows:
        t.add_row(r["name"], _fmt(r["value"]), r["unit"], r["label"], r["description"])
    console.print(t)


@app.command()
def run(case: int | None = typer.Option(None, "--case", help="road Case 1-4"),
        road: Path | None = typer.Option(None, "--road", help="CSV road: columns t (s), xr (m)"),
        system: str = typer.Option("nac", "--system", help="passive, nac or annc"),
        t_end: float = typer.Option(3.0, "--t-end", help="final time, s"),
        params: Path | None = typer.Option(None, "--params", help="TOML overrides"),
        out: Path | None = typer.Option(None, "--out", help="write series and a plot here"),
        json_out: bool = typer.Option(False, "--json", help="print only the metrics JSON"),
        dt_out: float = typer.Option(1e-3, "--dt-out", help="output grid spacing, s"),
        rtol: float = typer.Option(1e-6, "--rtol", help="relative tolerance"),
        method: str = typer.Option("dopri5", "--method", help="dopri5 or rk4")) -> None:
    """Simulate one system on one road and print its metrics."""
    from .road import case as road_case
    from .road import from_csv
    from .simulate import simulate
    from .systems import SYSTEMS

    if system.lower() not in SYSTEMS:
        _fail(f"--system must be one of {', '.join(sorted(SYSTEMS))} (got {system!r})")
    if case is not None and road is not None:
        _fail("give either --case or --road, not both")
    if case is not None and case not in (1, 2, 3, 4):
        _fail(f"--case must be 1, 2, 3 or 4 (got {case})")
    if method not in ("dopri5", "rk4"):
        _fail(f"--method must be dopri5 or rk4 (got {method!r})")
    prm = _load(params)
    try:
        rd = from_csv(road) if road is not None else road_case(case or 1)
        res = simulate(system, road=rd, t_end=t_end, params=prm, dt_out=dt_out, rtol=rtol,
                       method=method)
    except SimulationError as exc:
        err_console.print(f"[bold red]simulation failed:[/] {exc}", highlight=False)
        raise typer.Exit(1) from None
    except ValueError as exc:
        _fail(str(exc))
    m = res.metrics
    if out is not None:
        from .figures import plot_run

        out.mkdir(parents=True, exist_ok=True)
        stem = f"{res.system}_{res.road.name}"
        res.to_csv(out / f"{stem}.csv")
        res.to_parquet(out / f"{stem}.parquet")
        atomic_write_text(out / f"{stem}_metrics.json", res.metrics_json())
        plot_run(res, out / f"{stem}.png")
        if "z1" in res.signals:
            from .figures import plot_controller

            plot_controller(res, out / f"{stem}_controller.png")
    if json_out:
        sys.stdout.write(res.metrics_json() + "\n")
        return
    t = Table(title=f"{res.system} on {res.road.name} ({res.road.description})")
    t.add_column("metric")
    t.add_column("value", overflow="fold")
    for k, v in m.items():
        t.add_row(k, _fmt(v))
    console.print(t)
    if "z1" in res.signals:
        import numpy as np

        c = Table(title="controller")
        c.add_column("signal")
        c.add_column("peak |.| / range", overflow="fold")
        for name in ("z1", "z2", "z3", "z4", "W2_norm", "W3_norm", "W4_norm", "rho_f"):
            c.add_row(name, _fmt(float(np.max(np.abs(res[name])))))
        c.add_row("beta_hat", f"{res.beta_hat.min():.6g} .. {res.beta_hat.max():.6g}")
        console.print(c)
    console.print(f"solver: {res.stats.method}, {res.stats.accepted_steps} steps, "
                  f"{res.stats.rejected_steps} rejected", highlight=False)
    if out is not None:
        console.print(f"wrote {out}/", highlight=False)


@app.command()
def reproduce(out: Path = typer.Option(Path("reproduce_out"), "--out",
                                       help="report directory (replaced atomically)"),
              quick: bool = typer.Option(False, "--quick",
                                         help="coarser output grid, fewer sweep frequencies"),
              params: Path | None = typer.Option(None, "--params",
                                                    help="TOML overrides")) -> None:
    """Run every experiment of the paper and write the report (figures, tables, claims)."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .report import write_report

    prm = _load(params)
    with Progress(TextColumn("[bold]reproduce[/]"), BarColumn(), TextColumn("{task.description}"),
                  TimeElapsedColumn(), console=err_console, transient=True) as bar:
        task = bar.add_task("starting", total=None)

        def step(msg: str) -> None:
            bar.update(task, advance=1, description=msg)

        try:
            doc = write_report(out, quick=quick, params=prm, progress=step,
                               total=lambda n: bar.update(task, total=n))
        except SimulationError as exc:
            err_console.print(f"[bold red]simulation failed:[/] {exc}", highlight=False)
            raise typer.Exit(1) from None
    t = Table(title=f"suspensionlab reproduce: {sum(c['holds'] for c in doc['claims'])} of "
                    f"{len(doc['claims'])} claims hold ({doc['_elapsed_s']:.1f} s)")
    # fit any terminal (80 columns too): 13 columns of borders and padding, fixed id and
    # verdict widths, the rest shared by the claim and our figures, cut with an ellipsis
    rest = max(24, min(console.width, 110) - 13 - 15 - 5)
    widths = {"id": 15, "claim": rest // 2, "ours": rest - rest // 2, "holds": 5}

    def cut(text: str, n: int) -> str:
        return text if len(text) <= n else text[:n - 1] + "…"

    for col, n in widths.items():
        t.add_column(col, no_wrap=True, width=n)
    for c in doc["claims"]:
        t.add_row(cut(c["id"], 15), cut(c["claim"], widths["claim"]),
                  cut(c["ours"], widths["ours"]),
                  "[green]yes[/]" if c["holds"] else "[bold red]NO[/]")
    console.print(t)
    console.print(f"report: {out}/report.html (and report.md, metrics.json, figures/, runs/)",
                  highlight=False)


@app.command()
def sweep(spec: Path = typer.Argument(..., help="sweep spec (TOML)"),
          out: Path = typer.Option(Path("sweep_out"), "--out", help="results directory"),
          scheduler: str | None = typer.Option(
              None, "--scheduler", help="Dask scheduler address; 'inprocess' for no Dask; "
              "default: a LocalCluster"),
          workers: int = typer.Option(2, "--workers", help="LocalCluster worker processes")
          ) -> None:
    """Monte Carlo / grid sweep from a spec; resumable (rerun with the same --out)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from .sweep import SpecError, run_sweep

    if workers < 1:
        _fail(f"--workers must be >= 1 (got {workers})")
    with Progress(TextColumn("[bold]sweep[/]"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("{task.description}"), console=err_console,
                  transient=True) as bar:
        task = bar.add_task("planning", total=None)

        def step(msg: str, total: int, done: int) -> None:
            bar.update(task, total=total, completed=done, description=msg)

        try:
            summ = run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=step)
        except SpecError as exc:
            _fail(str(exc))
    t = Table(title=f"sweep: {summ['runs']} runs ({out}/runs.parquet)")
    for col in ("system / road", "finished", "P(liftoff)", "P(travel limit)",
                "compensation q05-q50-q95 (%)"):
        t.add_column(col)
    for k, g in summ["groups"].items():
        q = g["quantiles"].get("compensation_pct", {})
        t.add_row(k, f"{g['finished']}/{g['runs']}", _fmt(g["p_liftoff"]),
                  _fmt(g["p_travel_limit"]),
                  "-".join(f"{q[x]:.1f}" for x in ("q05", "q50", "q95")) if q else "")
    console.print(t)


def main() -> None:  # pragma: no cover
    app()
