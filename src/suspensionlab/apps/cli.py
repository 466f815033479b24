"""The ``suspensionlab`` command line.

Every error is one line on stderr, printed literally (never read as Rich markup, never
wrapped): exit code 2 for bad input, 1 for a simulation that failed.
"""

from __future__ import annotations

import contextlib
import json
import math
import re
import shutil
import sys
import time
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text
from typer.core import TyperGroup

from .. import presets
from ..api import simulate
from ..controllers.registry import load_module
from ..figures.run import plot_controller, plot_run
from ..infra.checks import SpecError
from ..infra.outdir import (
    OutputDirError,
    atomic_write_text,
    check_free,
    command_output,
    make_temp_dir,
    publish,
)
from ..infra.parallel import check_reachable, check_workers
from ..infra.version import __version__
from ..model.gains import default as gain_default
from ..model.params import ParameterError, Params
from ..model.valve import rated_current_mA
from ..road.profile import case as road_case
from ..road.profile import from_csv
from ..scoring.metrics import METRIC_UNITS
from ..sim.results import SimulationError, SimulationInterrupted
from ..sim.sampled import simulate_sampled
from ..sim.systems import SYSTEMS
from ..studies.compare.league import league, write_league
from ..studies.compare.run import (
    DEFAULT_CONTROLLERS,
    TUNED_LOOP,
    check_loop,
    default_controllers,
    loop_words,
    mismatch_line,
    plan,
)
from ..studies.compare.run import compare as run_compare
from ..studies.compare.verdict import flags as league_flags
from ..studies.sweep import SweepFailed, run_sweep
from ..studies.tune import study as tn
from .lab import missing_extra as lab_missing_extra
from .lab import serve as serve_lab
from .report import write_report

# typer's ClickException (typer vendors click in recent releases, so found by name)
_ClickException = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")
_UsageError = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
_FLAG_VALUES = {"true", "false", "yes", "no", "on", "off", "1", "0", "t", "f", "y", "n"}
#: the longest error message printed; the rest is cut (a 10 MB value is never echoed whole)
MAX_ERROR_CHARS = 2000


def _flags_without_metavar(params: list) -> list:
    for p in params:  # typer shows a flag as `--json <bool>`, as if it took a value
        if getattr(p, "is_flag", False) and p.metavar is None:
            p.metavar = ""
    return params


#: set once a command has printed its own line for an interrupt (no second, generic one)
_INTERRUPT_SAID: list[bool] = []

#: what an interrupted command kept (the line Ctrl-C prints)
INTERRUPTED_NOTE = {
    "run": "the --out folder is as it was",
    "reproduce": "the --out folder is as it was (a previous report is kept whole)",
    "compare": "the --out folder is as it was (a previous league is kept whole)",
    "sweep": "the finished chunks are kept; rerun with the same --out to resume",
    "tune": "the finished trials are kept; rerun with the same --out to resume",
}


class _Group(TyperGroup):
    """The app: usage errors as one plain line (typer's default is a Rich panel, wrapped at
    the terminal's width) and flags shown without a value."""

    def get_params(self, ctx):
        return _flags_without_metavar(super().get_params(ctx))

    def get_command(self, ctx, cmd_name):
        cmd = super().get_command(ctx, cmd_name)
        if cmd is not None:  # its flags, and its --help, shown without a value
            _flags_without_metavar([*cmd.params, cmd.get_help_option(ctx)])
        return cmd

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True,
             **extra):
        argv = list(sys.argv[1:] if args is None else args)
        ctx_name = next((a for a in argv if a in INTERRUPTED_NOTE), "")
        aborted = False
        _INTERRUPT_SAID.clear()  # one invocation's record (a notebook or a test runs many)
        try:
            _refuse_flag_values(argv)
            rv = super().main(argv, prog_name, complete_var, standalone_mode=False, **extra)
        except _ClickException as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":  # the help is already printed
                rv = exc.exit_code
            else:
                ctx = getattr(exc, "ctx", None)
                where = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
                _print_error("error", f"{exc.format_message()}{where}")
                rv = exc.exit_code
        except typer.Abort:
            _print_error("error", "aborted")
            rv, aborted = 130, True
        code = rv if isinstance(rv, int) else 0
        if code == 130 and not aborted and not _INTERRUPT_SAID:  # a silent exit 130
            _print_error("interrupted", "stopped by Ctrl-C; " + INTERRUPTED_NOTE.get(
                ctx_name, "nothing of this run was kept"))
        if standalone_mode:
            sys.exit(code)
        return code


app = typer.Typer(cls=_Group, add_completion=False, no_args_is_help=True,
                  pretty_exceptions_enable=False,
                  help="Simulate the NAC electrohydraulic quarter-car active suspension.")
console = Console()
err_console = Console(stderr=True)


def _refuse_flag_values(argv: list[str]) -> None:
    """``--json true``: the flag takes no value; say so instead of "unexpected argument"."""
    for a, b in zip(argv, argv[1:]):
        if a in ("--json", "--quick") and b.lower() in _FLAG_VALUES:
            raise _UsageError(f"{a} is a flag and takes no value (got {a} {b}): write "
                                     f"{a} alone, or leave it out")


def _one_line(msg: str) -> str:
    """msg on one line, control characters escaped, cut to MAX_ERROR_CHARS."""
    msg = re.sub(r"\s*[\r\n]+\s*", " ", str(msg)).strip()
    msg = "".join(c if c.isprintable() else repr(c)[1:-1] for c in msg)
    if len(msg) > MAX_ERROR_CHARS:
        msg = f"{msg[:MAX_ERROR_CHARS]}... ({len(msg) - MAX_ERROR_CHARS} more characters)"
    return msg


def _print_error(prefix: str, msg: str) -> None:
    """One line on stderr, printed literally (a `[params]` or `[/b]` in it is text)."""
    err_console.print(Text.assemble((f"{prefix}:", "bold red"), " ", _one_line(msg)),
                      soft_wrap=True, highlight=False)


def _fail(msg: str) -> None:
    """Bad input: one line on stderr, exit code 2."""
    _print_error("error", msg)
    raise typer.Exit(2)


def _fail_simulation(exc: SimulationError) -> None:
    """A simulation that failed: one line on stderr, exit code 1."""
    _print_error("simulation failed", str(exc))
    raise typer.Exit(1)


def _say(msg: str, err: bool = False) -> None:
    """A plain line (not markup, not wrapped) on stdout or stderr."""
    (err_console if err else console).print(Text(msg), soft_wrap=True, highlight=False)


def _version(value: bool) -> None:
    if value:

        _say(f"suspensionlab {__version__}")
        raise typer.Exit(0)


def _plugins(targets: list[str] | None) -> list[str] | None:
    for t in targets or ():
        try:
            load_module(t)
        except ValueError as exc:
            _fail(f"--plugin: {exc}")
    return targets


@app.callback()
def _app(version: bool = typer.Option(False, "--version", is_eager=True, callback=_version,
                                      help="print the version and exit"),
         plugin: list[str] = typer.Option(
             None, "--plugin", callback=_plugins, metavar="MODULE|FILE.py",
             help="import a module or .py file that registers controllers (repeatable), "
                  "e.g. --plugin examples/pressure_skyhook.py compare --controllers "
                  "passive,pressure_skyhook")) -> None:
    """Simulate the NAC electrohydraulic quarter-car active suspension."""


#: the help of every --params option (the rule is suspensionlab.presets.source's)
PARAMS_HELP = ("TOML overrides, or a preset name (e.g. paper, hardware-1kHz): a value with a "
               "path separator or a suffix is a file; a bare preset name is the preset; a "
               "bare name that is also a file here is refused as ambiguous (write ./NAME)")


def _load(params: str | Path | None) -> Params:
    """The parameters of a --params value: a TOML file or a preset name
    (:func:`suspensionlab.presets.resolve`); bad input is one line, exit code 2."""

    if params is None:
        return Params()
    try:
        # str, not Path: Path("./paper") is Path("paper"), which would lose the ./ that
        # picks the file over the preset
        return presets.resolve(params)
    except ParameterError as exc:
        _fail(str(exc))
    except (OSError, UnicodeDecodeError) as exc:  # a directory, a binary file, ...
        _fail(f"parameter file {params}: cannot be read as TOML text: "
              f"{getattr(exc, 'strerror', None) or exc}")
    raise AssertionError  # unreachable


def _overrides(prm: Params) -> str:
    """The fields that differ from the defaults, with their units."""
    shown = []
    for r in prm.table():
        if r["label"] == "overridden":
            unit = f" {r['unit']}" if r["unit"] not in ("", "-") else ""
            shown.append(f"{r['name']} = {_fmt(r['value'])}{unit}")
    for name, value in prm.gains:  # a registered controller's own gains
        if value != gain_default(name):
            shown.append(f"{name} = {_fmt(value)}")
    return ", ".join(shown) or "none (every value equals its default)"


def _echo_params(path: Path | None, prm: Params, err: bool) -> None:
    if path is not None:
        _say(f"parameters from {path}: overridden {_overrides(prm)}", err=err)


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    if isinstance(v, list):
        if v and isinstance(v[0], list):
            return ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in v) or "none"
        return ", ".join(_fmt(x) for x in v) or "none"
    return str(v)


@app.command()
def params(params: str | None = typer.Option(None, "--params", help=PARAMS_HELP),
           json_out: bool = typer.Option(False, "--json", help="print JSON only")) -> None:
    """Print every parameter with its value, unit and evidence label."""
    prm = _load(params)
    rows = prm.table()
    _echo_params(params, prm, err=json_out)
    if json_out:
        print(json.dumps([{k: r[k] for k in ("name", "value", "unit", "label")} for r in rows],
                         indent=1, allow_nan=False))
        return
    t = Table(title="suspensionlab parameters")
    for col in ("name", "value", "unit", "label", "description"):
        t.add_column(col, overflow="fold")
    for r in rows:
        t.add_row(*(Text(str(x)) for x in (r["name"], _fmt(r["value"]), r["unit"], r["label"],
                                           r["description"])))
    console.print(t)


def _run_one(case, road, system, t_end, prm, dt_out, rtol, method, dt, hardware, seed):
    """The simulation of ``run`` (bad input and a failed run: one line, exit 2 or 1)."""
    try:
        rd = from_csv(road) if road is not None else road_case(case)
        if hardware is not None:
            import warnings


            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # the verdict is printed
                res = simulate_sampled(system, road=rd, t_end=t_end, params=prm,
                                       dt_out=dt_out, rtol=rtol, hardware=hardware,
                                       seed=0 if seed is None else seed)
            if res.diagnostics.get("limit_cycle") is not None:
                _say(f"{hardware}: {res.limit_cycle.describe()}", err=True)
        else:
            res = simulate(system, road=rd, t_end=t_end, params=prm, dt_out=dt_out, rtol=rtol,
                           method=method, dt=dt)
    except SimulationError as exc:
        _fail_simulation(exc)
    except SimulationInterrupted as exc:  # Ctrl-C inside the compiled loop: where it was
        _print_error("interrupted", str(exc))
        _INTERRUPT_SAID.append(True)
        raise typer.Exit(130) from None
    except (ValueError, TypeError) as exc:
        _fail(str(exc))
    return res


def _write_run(res, out: Path) -> None:
    """The files of ``run --out``: all of this run's, or none (written aside, then moved in
    together: :func:`suspensionlab.infra.outdir.publish`)."""
    stem = f"{res.system}_{res.road.name}"
    names = [f"{stem}.csv", f"{stem}.parquet", f"{stem}_metrics.json", f"{stem}.png"]
    if "z1" in res.signals:
        names.append(f"{stem}_controller.png")
    try:
        check_free(out, names)  # a same-named file the user put there is not replaced
        stage = make_temp_dir(out)
        try:
            res.to_csv(stage / names[0])
            res.to_parquet(stage / names[1])
            atomic_write_text(stage / names[2], res.metrics_json())
            plot_run(res, stage / names[3])
            if "z1" in res.signals:
                plot_controller(res, stage / names[4])
            publish(stage, out, names)
        finally:
            shutil.rmtree(stage, ignore_errors=True)
    except OutputDirError as exc:
        _fail(str(exc))
    except OSError as exc:
        _fail(f"output directory {out}: cannot write: {exc.strerror or exc}")


@app.command()
def run(case: int | None = typer.Option(None, "--case",
                                        help="road Case 1-4 (this or --road is required)"),
        road: Path | None = typer.Option(None, "--road", help="CSV road: columns t (s), xr (m)"),
        system: str = typer.Option("nac", "--system", help="passive or a controller: nac, "
                                   "annc, lqr, skyhook, ... (suspensionlab.sim.systems)"),
        t_end: float = typer.Option(3.0, "--t-end", help="final time, s"),
        params: str | None = typer.Option(None, "--params", help=PARAMS_HELP),
        out: Path | None = typer.Option(
            None, "--out", help="write series and a plot here (a new, empty or earlier "
            "`run` directory; other files in it are kept)"),
        json_out: bool = typer.Option(False, "--json", help="print only the metrics JSON"),
        dt_out: float = typer.Option(1e-3, "--dt-out", help="output grid spacing, s"),
        rtol: float = typer.Option(1e-6, "--rtol", help="relative tolerance"),
        method: str = typer.Option("dopri5", "--method", help="dopri5, rk4, rosenbrock "
                                   "(ROS34PW2, for stiff loops) or auto (docs/numerics.md)"),
        dt: float | None = typer.Option(
            None, "--dt", help="rk4 step, s (required for rk4 on nac/annc: the stability "
            "check is at rest only; 2e-5 runs Cases 1-4)"),
        hardware: str | None = typer.Option(
            None, "--hardware", help="close the loop the way an ECU would (docs/hardware.md):"
            " ideal, ecu-500Hz, ecu-1kHz or ecu-2kHz (each also with -predictor: the delay"
            " predictor, docs/robust.md)"),
        seed: int | None = typer.Option(None, "--seed",
                                        help="sensor-noise seed (with --hardware; default 0)"),
        ) -> None:
    """Simulate one system on one road (--case or --road) and print its metrics."""

    if system.lower() not in SYSTEMS:
        _fail(f"--system must be one of {', '.join(sorted(SYSTEMS))} (got {system!r})")
    if case is not None and road is not None:
        _fail("give either --case or --road, not both")
    if case is None and road is None:
        _fail("run needs a road: give --case 1-4 (the paper's roads) or --road FILE.csv")
    if case is not None and case not in (1, 2, 3, 4):
        _fail(f"--case must be 1, 2, 3 or 4 (got {case})")
    if method not in ("dopri5", "rk4", "rosenbrock", "auto"):
        _fail(f"--method must be dopri5, rk4, rosenbrock or auto (got {method!r})")
    if hardware is None and seed is not None:
        _fail("--seed is the sensor-noise seed of --hardware; give --hardware too")
    if hardware is not None and (method != "dopri5" or dt is not None):
        _fail("--hardware closes a sampled loop (the plant by DP5(4) between samples): "
              "--method and --dt do not apply")
    prm = _load(params)
    with contextlib.ExitStack() as held:
        if out is not None:  # the output rule (suspensionlab.infra.outdir), before the work
            try:
                out = held.enter_context(command_output(out, "run"))
            except OutputDirError as exc:
                _fail(str(exc))
        res = _run_one(case, road, system, t_end, prm, dt_out, rtol, method, dt, hardware,
                       seed)
        if out is not None:
            _write_run(res, out)
    m = res.metrics
    _echo_params(params, prm, err=json_out)
    if json_out:
        sys.stdout.write(res.metrics_json() + "\n")
        return

    t = Table(title=Text(f"{res.system} on {res.road.name} ({res.road.description})"))
    t.add_column("metric")
    t.add_column("value", overflow="fold")
    t.add_column("unit")
    for k, v in m.items():
        t.add_row(k, Text(_fmt(v)), METRIC_UNITS.get(k, ""))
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
    rejected = res.stats.rejected_steps
    _say(f"solver: {res.stats.method}, {res.stats.accepted_steps} steps, "
         f"{'?' if rejected is None else rejected} rejected")
    if out is not None:
        _say(f"wrote {out}/")


@app.command()
def reproduce(out: Path = typer.Option(Path("reproduce_out"), "--out",
                                       help="report directory: created, or replaced "
                                       "atomically if it is a previous report holding "
                                       "nothing else"),
              quick: bool = typer.Option(False, "--quick",
                                         help="coarser output grid, fewer sweep frequencies"),
              params: str | None = typer.Option(None, "--params", help=PARAMS_HELP)) -> None:
    """Run every experiment of the paper and write the report (figures, tables, claims)."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn


    prm = _load(params)
    with contextlib.ExitStack() as held:
        try:  # the output rule (suspensionlab.infra.outdir), before the work and the bar
            out = held.enter_context(command_output(out, "reproduce", whole=True))
        except OutputDirError as exc:
            _fail(str(exc))
        with Progress(TextColumn("[bold]reproduce[/]"), BarColumn(),
                      TextColumn("{task.description}"), TimeElapsedColumn(), console=err_console,
                      transient=True) as bar:
            task = bar.add_task("starting", total=None)
            plain = not err_console.is_terminal  # no bar without a terminal: lines instead
            t_start = time.perf_counter()
            done = [0]

            def step(msg: str) -> None:
                bar.update(task, advance=1, description=msg)
                done[0] += 1
                if plain:
                    total = bar.tasks[0].total
                    of = f"/{total:.0f}" if total else ""
                    _say(f"reproduce: [{done[0]}{of}] {msg} "
                         f"({time.perf_counter() - t_start:.0f} s)", err=True)

            if plain:
                _say("reproduce: started; a first run compiles the simulation kernels (about a "
                     "minute, once per version: later runs reuse the cache)", err=True)

            try:
                doc = write_report(out, quick=quick, params=prm, progress=step,
                                   total=lambda n: bar.update(task, total=n))
            except SimulationError as exc:
                _fail_simulation(exc)
            except OutputDirError as exc:
                _fail(str(exc))
            except OSError as exc:
                _fail(f"output directory {out}: cannot write: {exc.strerror or exc}")
    t = Table(title=f"suspensionlab reproduce: {sum(c['holds'] for c in doc['claims'])} of "
                    f"{len(doc['claims'])} claims hold ({doc['_elapsed_s']:.1f} s)")
    # fit any terminal by wrapping, never cutting: the id and the verdict keep their width,
    # the claim and our figures share the rest of the console's width (Rich wraps them at
    # word boundaries, folding only a word longer than its column); text is never markup
    t.add_column("id", no_wrap=True)
    t.add_column("claim", overflow="fold")
    t.add_column("ours", overflow="fold")
    t.add_column("holds", no_wrap=True)
    for c in doc["claims"]:
        t.add_row(Text(c["id"]), Text(c["claim"]), Text(c["ours"]),
                  Text("yes", style="green") if c["holds"] else Text("NO", style="bold red"))
    console.print(t)
    console.print(f"report: {out}/report.html (and report.md, metrics.json, figures/, runs/)",
                  highlight=False)


class _SweepCommand(typer.core.TyperCommand):
    """The usage line names the argument SPEC (Typer renders a required one as {spec})."""

    def collect_usage_pieces(self, ctx) -> list[str]:
        return [p.strip("{}") for p in super().collect_usage_pieces(ctx)]


@app.command(cls=_SweepCommand)
def sweep(spec: Path = typer.Argument(..., metavar="SPEC", help="sweep spec (TOML)"),
          out: Path = typer.Option(Path("sweep_out"), "--out",
                                   help="results directory (other files in it are kept)"),
          scheduler: str | None = typer.Option(
              None, "--scheduler", help="address of a trusted Dask scheduler "
              "(tcp://HOST:PORT); 'inprocess' for no Dask; default: a LocalCluster"),
          workers: int = typer.Option(2, "--workers", help="LocalCluster worker processes")
          ) -> None:
    """Monte Carlo / grid sweep from a spec; resumable (rerun with the same --out)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn


    try:
        check_workers(workers, "--workers")
    except ValueError as exc:
        _fail(str(exc))
    with Progress(TextColumn("[bold]sweep[/]"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("{task.description}"), console=err_console,
                  transient=True, disable=not err_console.is_terminal) as bar:
        task = bar.add_task("planning", total=None)

        def step(msg: str, total: int, done: int) -> None:
            bar.update(task, total=total, completed=done, description=msg)

        def notify(msg: str) -> None:  # e.g. a damaged chunk recomputed
            _say(f"warning: {msg}", err=True)

        try:
            summ = run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=step,
                             notify=notify)
        except (SpecError, OutputDirError) as exc:
            bar.stop()
            _fail(str(exc))
        except SweepFailed as exc:
            bar.stop()
            _print_error("sweep failed", str(exc))
            raise typer.Exit(1) from None
    t = Table(title=Text(f"sweep: {summ['runs']} runs ({out}/runs.parquet)"))
    for col in ("system / road", "finished", "P(liftoff)", "P(travel limit)",
                "compensation q05-q50-q95 (%)"):
        t.add_column(col)
    for k, g in summ["groups"].items():
        q = g["quantiles"].get("compensation_pct", {})
        t.add_row(k, f"{g['finished']}/{g['runs']}", _fmt(g["p_liftoff"]),
                  _fmt(g["p_travel_limit"]),
                  "-".join(f"{q[x]:.1f}" for x in ("q05", "q50", "q95")) if q else "")
    console.print(t)


@app.command()
def compare(controllers: str | None = typer.Option(
                None, "--controllers",
                help="comma-separated systems (suspensionlab.sim.systems.SYSTEMS); default "
                "passive,skyhook,groundhook,hybrid,lqr,lk,nac,annc, and in an ECU loop those "
                "of them with tuned gains for every budget (lk and annc have none)"),
            roads: str = typer.Option(
                "case1,case2,case3,case4,bump:0.05x2.5@20,iso:C@20:len=1200", "--roads",
                help="comma-separated road specs: case1..case4, iso:C@20[:len=200:seed=3], "
                "bump:0.05x2.5@20, pothole:0.04x1.0@15, step:0.02@10, sine:0.01@2Hz"),
            seeds: int = typer.Option(3, "--seeds", help="seeds of every ISO 8608 road"),
            budgets: str = typer.Option("ideal,rated", "--budgets",
                                        help="valve-current budgets: ideal, rated or both"),
            out: Path | None = typer.Option(None, "--out",
                                            help="write the league, its tables and figures"),
            params: str | None = typer.Option(None, "--params", help=PARAMS_HELP),
            workers: int = typer.Option(2, "--workers", help="local worker processes"),
            scheduler: str | None = typer.Option(
                None, "--scheduler", help="address of a trusted Dask scheduler instead"),
            vehicle: str = typer.Option(
                "quarter", "--vehicle", help="quarter (default) or full: the full car, "
                "--params every corner, road specs with :wheels=fl|left|... "
                "(docs/vehicle.md)"),
            gains: str = typer.Option(
                "tuned", "--gains", help="tuned (default): each controller at the gains its "
                "tuning study shipped for the budget (docs/baselines.md), hand-picked where "
                "it has none; hand: every controller at its hand-picked gains (the paper's "
                "for the NAC) or those of --params"),
            hardware: str | None = typer.Option(
                None, "--hardware", help="the loop (docs/arena.md): ideal (the continuous "
                "loop), ecu-500Hz, ecu-1kHz or ecu-2kHz (each also with -predictor), as "
                "`run --hardware`; default: ecu-1kHz with --gains tuned (the loop the "
                "tuned presets were tuned in), ideal with --gains hand or --vehicle full"),
            ) -> None:
    """The controller arena: every controller on the same plant, roads and scores."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn


    prm = _load(params)
    _echo_params(params, prm, err=True)
    if vehicle not in ("quarter", "full"):
        _fail(f"--vehicle must be quarter or full (got {vehicle!r})")
    try:
        loop = check_loop(hardware, "--hardware")
        if hardware is None:  # each gains judged in the loop they were made for
            loop = TUNED_LOOP if gains == "tuned" and vehicle == "quarter" else None
        elif loop is not None and vehicle == "full":
            raise ValueError(f"--hardware {loop}: the ECU loop runs the quarter car; the "
                             "full car's league runs in the continuous loop (--hardware "
                             "ideal)")
        check_workers(workers, "--workers")
        if controllers is None:
            controllers = ",".join(default_controllers(loop))
            if left := [c for c in DEFAULT_CONTROLLERS if c not in controllers.split(",")]:
                _say(f"note: {', '.join(left)} left out of the default league in "
                     f"{loop_words(loop, short=True)}: no gains tuned for it, and at their "
                     "hand-picked gains they limit-cycle there (name them in --controllers "
                     "to run them anyway)", err=True)
        jobs = plan(controllers, roads, seeds, budgets, vehicle=vehicle, gains=gains,
                    hardware=loop)
        check_reachable(scheduler)  # before anything is written
    except ValueError as exc:
        _fail(str(exc))
    if mismatch := mismatch_line(jobs):
        _say(f"warning: {mismatch}", err=True)
    with contextlib.ExitStack() as held:
        if out is not None:  # one league per folder, replaced whole: refused before the work
            try:
                out = held.enter_context(command_output(out, "compare", whole=True))
            except OutputDirError as exc:
                _fail(str(exc))
        with Progress(TextColumn("[bold]compare[/]"), BarColumn(), MofNCompleteColumn(),
                      console=err_console, transient=True,
                      disable=not err_console.is_terminal) as bar:
            task = bar.add_task("runs", total=len(jobs))
            try:
                df = run_compare(controllers, roads, seeds, budgets, params=prm, workers=workers,
                                 scheduler=scheduler,
                                 progress=lambda done, n: bar.update(task, completed=done),
                                 vehicle=vehicle, gains=gains, hardware=loop)
            except ValueError as exc:
                bar.stop()
                _fail(str(exc))
        lg = league(df, rated_current_mA(prm) if vehicle != "full" else None)
        t = Table(title=Text(f"suspensionlab compare{' --vehicle full' * (vehicle == 'full')}: "
                             f"{len(df)} runs in {loop_words(loop, short=True)}"))
        for col in ("road", "budget", "controller", "ok", "Wk rms (m/s^2)",
                    "tire load rms / static load", "peak |ST| (m)", "peak u (mA)",
                    "limit breaches"):
            t.add_column(col, overflow="fold")
        why = "why" in lg and bool((lg.why != "").any())
        if why:  # a run that did not finish says why on its row
            t.add_column("why not", overflow="fold")
        for _, r in lg.iterrows():
            t.add_row(r.road, r.budget, r.controller, f"{r.finished}/{r.runs}",
                      *(f"{v:.4g}" for v in (r.aw_rms, r.tire_load_rms, r.st_peak, r.u_peak_mA)),
                      league_flags(r) or "none", *((str(r.why)[:160],) if why else ()))
        console.print(t)
        if out is not None:

            try:
                if vehicle == "full":
                    write_league(df, out, vehicle="full")
                else:
                    write_league(df, out, prm)
            except (OutputDirError, OSError) as exc:
                _fail(str(exc))
            _say(f"wrote {out}/league.md, league.html, league.csv, runs.csv and figures/")


@app.command(cls=_SweepCommand)
def tune(spec: Path = typer.Argument(..., metavar="SPEC", help="tuning spec (TOML; "
                                     "docs/tune.md)"),
         out: Path = typer.Option(Path("tune_out"), "--out",
                                  help="study directory (study.db and the results); the same "
                                  "--out resumes the study"),
         workers: int = typer.Option(2, "--workers", help="trials evaluated at once (local "
                                     "worker processes)"),
         scheduler: str | None = typer.Option(
             None, "--scheduler", help="address of a trusted Dask scheduler instead "
             "(tcp://HOST:PORT), or 'inprocess'"),
         export: int | None = typer.Option(
             None, "--export", help="write params/trial_N.toml for trial N of the study in "
             "--out and stop (no new trials)")) -> None:
    """Tune a controller over the sampled hardware loop (Optuna, multi-objective);
    resumable (rerun with the same --out)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn


    try:
        check_workers(workers, "--workers")
    except ValueError as exc:
        _fail(str(exc))
    try:
        sp = tn.load_spec(spec)
        if export is not None:
            path = tn.export(sp, out, export)
            _say(f"wrote {path}")
            return
    except (tn.SpecError, OutputDirError, ValueError) as exc:
        _fail(str(exc))
    with Progress(TextColumn("[bold]tune[/]"), BarColumn(), MofNCompleteColumn(),
                  console=err_console, transient=True,
                  disable=not err_console.is_terminal) as bar:
        task = bar.add_task("trials", total=sp.study.trials)
        try:
            df = tn.run(sp, out, workers=workers, scheduler=scheduler,
                        progress=lambda done, n: bar.update(task, completed=done))
        except (tn.SpecError, OutputDirError, ValueError) as exc:
            bar.stop()
            _fail(str(exc))
        except tn.TuneFailed as exc:
            bar.stop()
            _print_error("tune failed", str(exc))
            raise typer.Exit(1) from None
    front = tn.pareto(df, sp.objective_keys)
    done = df[df.state == "COMPLETE"]
    t = Table(title=Text(f"suspensionlab tune {sp.study.name}: {len(done)} trials, "
                         f"{int(done.feasible.sum())} feasible, {len(front)} on the front"))
    for col in ("trial", *sp.objective_keys):
        t.add_column(col)
    for _, r in front.iterrows():
        t.add_row(str(int(r.number)), *(f"{r[k]:.4g}" for k in sp.objective_keys))
    if len(front):
        console.print(t)
    else:  # no empty table: why nothing is feasible, and the nearest trial
        console.print(t.title)
        _say(tn.no_feasible_note(df, sp))
    files = ", ".join(tn.OUTPUTS) + (f" and params/ ({len(front)} parameter files)"
                                     if len(front) else "")
    _say(f"wrote {out}/: {files}")


@app.command()
def lab(host: str = typer.Option("127.0.0.1", "--host",
                                 help="address to listen on (default: this machine only; "
                                      "the lab has no authentication)"),
        port: int = typer.Option(0, "--port", help="port (0: a free one; the address is "
                                                   "printed)"),
        open_: bool = typer.Option(False, "--open", help="open the page in the browser")
        ) -> None:
    """Serve the lab, the whole loop in a browser (docs/lab.md), until Ctrl-C."""
    msg = lab_missing_extra()
    if msg is not None:
        _fail(msg)
    if not 0 <= port <= 65535:
        _fail(f"--port must be from 0 to 65535 (got {port})")
    try:
        serve_lab(host, port, open_, say=_say, warn=lambda m: _say(m, err=True))
    except OSError as exc:
        _fail(f"--host/--port: cannot listen on {host}:{port} ({exc.strerror or exc})")


def main() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # python -m suspensionlab.apps.cli (and the old suspensionlab.apps.cli)
    main()
