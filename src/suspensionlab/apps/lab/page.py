"""The lab's page (Panel): one :class:`LabPage` per browser session.

Panel and Bokeh are the optional extra ``lab``: they are imported where a page is built, so
that the package imports without them (``suspensionlab lab`` refuses with one line then).
The runs go through :mod:`.core` in a worker thread; the page awaits them, so the server's
event loop (every other tab) stays responsive.
"""

from __future__ import annotations

import asyncio
import html
import io
import tempfile
from concurrent.futures import ThreadPoolExecutor
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ...figures.run import plot_run
from ...infra.checks import one_line
from ...road.events import parse_road_spec
from ...scoring.comfort import weighting
from ...scoring.scores import SCORE_LABELS, SCORE_UNITS
from ...studies.compare.league import relative_to_passive
from . import core

__all__ = ["LabPage", "EXECUTOR", "CACHE", "FIGURES", "build"]

#: the runs of every session of this server (immutable entries, keyed by input)
CACHE = core.RunCache()
#: the Paper view's figures, drawn from those runs (by input)
FIGURES = core.FigureCache()
#: where the runs and leagues compute (off the event loop)
EXECUTOR = ThreadPoolExecutor(max_workers=2, thread_name_prefix="suspensionlab-lab")
_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2",
           "#17becf")
#: the time-series panels: (title, signal or callable, unit scale, y label)
_PLOTS = ("travel", "st", "contact", "current", "pressure")
_PLOT_TITLES = {"travel": "body xs and wheel xu (cm)", "st": "suspension travel ST (cm)",
                "contact": "contact force / W (-)", "current": "valve current u (mA)",
                "pressure": "PL / Ps (-)"}
_ROAD_KINDS = ("case", "iso", "bump", "pothole", "step", "csv", "spec")


def _sig(res: Any, name: str, corner: str) -> np.ndarray:
    cols = res.columns
    return res[name] if name in cols else res[f"{name}_{corner}"]


class LabPage:
    """The widgets, the plots and the callbacks of one session.

    Parameters
    ----------
    query : mapping
        The URL's query (the session's request arguments).
    """

    def __init__(self, query: Any) -> None:
        import panel as pn

        self.pn = pn
        self.f = core.from_query(query)
        self.upload: tuple[str, Any] | None = None
        self.upload_name = ""
        self.upload_error = ""
        self.setup: core.Setup | None = None
        self.runs: dict[str, tuple[Any, Any, str]] = {}
        self.job: core.LeagueJob | None = None
        self._building = True
        self._errors: dict[str, Any] = {}
        f = self.f
        w = pn.widgets
        self.vehicle = w.Select(name="vehicle", options=["quarter", "full"],
                                value=f["vehicle"] if f["vehicle"] in ("quarter", "full")
                                else "quarter", css_classes=["lab-vehicle"])
        # the road: its kind and sizes compose the spec string of the URL key `road`
        self.road_kind = w.Select(name="road", options=list(_ROAD_KINDS), value="case",
                                  css_classes=["lab-road-kind"])
        self.case_n = w.Select(name="paper Case", options=["1", "2", "3", "4"], value="2",
                               css_classes=["lab-case"])
        self.iso_class = w.Select(name="ISO 8608 class", options=list("ABCDEFGH"), value="C")
        self.speed = w.TextInput(name="speed (m/s)", value="20", css_classes=["lab-speed"])
        self.length = w.TextInput(name="length (m)", value="100", css_classes=["lab-length"])
        self.seed = w.TextInput(name="seed", value="0", css_classes=["lab-seed"])
        self.height = w.TextInput(name="height / depth (m)", value="0.05",
                                  css_classes=["lab-height"])
        self.ev_length = w.TextInput(name="event length (m)", value="2.5",
                                     css_classes=["lab-ev-length"])
        self.spec = w.TextInput(name="road spec", value=f["road"], css_classes=["lab-spec"])
        self.csv = w.FileInput(accept=".csv,text/csv", multiple=False,
                               css_classes=["lab-csv"])
        self.ctrl = w.MultiChoice(name="controllers", options=list(core.controller_names(
            self.vehicle.value)), value=[], css_classes=["lab-ctrl"])
        self.gains_box = pn.Column(css_classes=["lab-gains"])
        self.gain_inputs: dict[str, Any] = {}
        self.params = w.Select(name="parameters", options=["default", *core.presets.names()],
                               value=f["params"] if f["params"] in ("default",
                                                                    *core.presets.names())
                               else "default", css_classes=["lab-params"])
        self.overrides = w.TextInput(name="plant overrides (name=value, ...)", value="",
                                     placeholder="e.g. ms=300, Ks=16000",
                                     css_classes=["lab-set"])
        self.budget = w.Select(name="current budget", options=list(core.BUDGETS),
                               value=f["budget"] if f["budget"] in core.BUDGETS else "ideal",
                               css_classes=["lab-budget"])
        self.t_end = w.TextInput(name="run length t_end (s)", value=f["t_end"],
                                 placeholder="the road's own", css_classes=["lab-t-end"])
        self.hw = w.Checkbox(name="hardware loop (sampled ECU)", value=f["hw"] == "on",
                             css_classes=["lab-hw"])
        self.hw_rate = w.TextInput(name="rate (Hz)", value=f["hw_rate"])
        self.hw_delay = w.TextInput(name="delay (samples)", value=f["hw_delay"])
        self.hw_umax = w.TextInput(name="rated current (mA)", value=f["hw_umax"],
                                   placeholder="unlimited")
        self.hw_noise = w.Select(name="sensor noise", options=["off", "realistic"],
                                 value=f["hw_noise"] if f["hw_noise"] in ("off", "realistic")
                                 else "off")
        self.corner = w.Select(name="corner (full car)", options=list(core.CORNERS),
                               value=f["corner"] if f["corner"] in core.CORNERS else "fl")
        self.run_btn = w.Button(name="Run", button_type="primary", css_classes=["lab-run"])
        self.status = pn.pane.HTML("", css_classes=["lab-status"])
        for key in ("vehicle", "road", "ctrl", "params", "set", "budget", "t_end", "hw",
                    "hw_rate", "hw_delay", "hw_umax", "hw_noise", "corner"):
            self._errors[key] = pn.pane.HTML("", css_classes=["lab-error", f"lab-error-{key}"],
                                             margin=(0, 10))
        self._fill_road(f["road"])
        self._fill_ctrl(f["ctrl"], f["set"])
        # views
        self.scores = pn.pane.HTML("", css_classes=["lab-scores"], sizing_mode="stretch_width")
        self.series = pn.Column(sizing_mode="stretch_width")
        self.psd = pn.Column(sizing_mode="stretch_width")
        self.schematic = pn.Column()
        self.player = w.Player(name="time", start=0, end=1, value=0, step=20, interval=50,
                               loop_policy="once", css_classes=["lab-player"])
        self.commands = pn.pane.Markdown("", sizing_mode="stretch_width")
        self.downloads = pn.Row(
            w.FileDownload(callback=self._csv, filename="runs.csv", label="runs (CSV)"),
            w.FileDownload(callback=self._parquet, filename="runs.parquet",
                           label="runs (Parquet)"),
            w.FileDownload(callback=lambda: self._figure("png"), filename="run.png",
                           label="figure (PNG)"),
            w.FileDownload(callback=lambda: self._figure("svg"), filename="run.svg",
                           label="figure (SVG)"),
            w.FileDownload(callback=self._params_file, filename="params.toml",
                           label="parameter file"),
            w.FileDownload(callback=self._road_file, filename="road.txt", label="road spec"))
        self.plots = w.CheckButtonGroup(name="plots", options=list(_PLOTS), value=list(_PLOTS),
                                        css_classes=["lab-plots"])
        self.cache_info = pn.pane.HTML("", css_classes=["lab-cache"])
        # league
        self.lg_ctrl = w.TextInput(name="league controllers", value=f["league_ctrl"],
                                   css_classes=["lab-league-ctrl"], sizing_mode="stretch_width")
        self.lg_roads = w.TextInput(name="league roads", value=f["league_roads"],
                                    css_classes=["lab-league-roads"],
                                    sizing_mode="stretch_width")
        self.lg_budgets = w.TextInput(name="league budgets", value=f["league_budgets"],
                                      css_classes=["lab-league-budgets"])
        self.lg_run = w.Button(name="Run league", button_type="primary",
                               css_classes=["lab-league-run"])
        self.lg_cancel = w.Button(name="Cancel", button_type="danger", disabled=True,
                                  css_classes=["lab-league-cancel"])
        self.lg_progress = pn.indicators.Progress(value=0, max=1, active=False,
                                                  sizing_mode="stretch_width",
                                                  css_classes=["lab-league-progress"])
        self.lg_status = pn.pane.HTML("", css_classes=["lab-league-status"])
        self.lg_error = pn.pane.HTML("", css_classes=["lab-error", "lab-error-league"])
        self.lg_views = pn.Column(sizing_mode="stretch_width")
        self.tabs = pn.Tabs(("Run", pn.Column(
            self.status, self.scores, self.plots, self.series, self.psd,
            pn.Row(pn.Column("### Schematic", self.player, self.schematic)),
            "### Take it away", self.downloads, self.commands, self.cache_info,
            sizing_mode="stretch_width")),
            ("League", pn.Column(self.lg_ctrl, self.lg_roads, self.lg_budgets,
                                 pn.Row(self.lg_run, self.lg_cancel), self.lg_error,
                                 self.lg_progress, self.lg_status, self.lg_views,
                                 sizing_mode="stretch_width")),
            ("Paper", self._paper_view()), dynamic=False, css_classes=["lab-tabs"])
        self.tabs.active = core.VIEWS.index(f["view"]) if f["view"] in core.VIEWS else 0
        self.sidebar = pn.Column(
            self.vehicle, self._errors["vehicle"], self.road_kind, self.case_n,
            self.iso_class, self.speed, self.length, self.seed, self.height, self.ev_length,
            self.csv, self.spec, self._errors["road"], self.ctrl, self._errors["ctrl"],
            self.gains_box, self.params, self._errors["params"], self.overrides,
            self._errors["set"], self.budget, self._errors["budget"], self.t_end,
            self._errors["t_end"], self.hw, self._errors["hw"], self.hw_rate,
            self._errors["hw_rate"], self.hw_delay, self._errors["hw_delay"], self.hw_umax,
            self._errors["hw_umax"], self.hw_noise, self.corner, self._errors["corner"],
            self.run_btn, width=320)
        self._show_road_fields()
        self._show_hw_fields()
        for wd in (self.road_kind, self.case_n, self.iso_class, self.speed, self.length,
                   self.seed, self.height, self.ev_length):
            wd.param.watch(self._compose_road, "value")
        self.road_kind.param.watch(lambda e: self._show_road_fields(), "value")
        self.hw.param.watch(lambda e: self._show_hw_fields(), "value")
        self.vehicle.param.watch(self._vehicle_changed, "value")
        self.ctrl.param.watch(lambda e: self._make_gains({}), "value")
        self.csv.param.watch(self._uploaded, "value")
        self.run_btn.on_click(self._on_run)
        self.lg_run.on_click(self._on_league)
        self.lg_cancel.on_click(self._on_cancel)
        self.plots.param.watch(lambda e: self._draw(), "value")
        self.corner.param.watch(lambda e: self._draw(), "value")
        self.player.param.watch(self._scrub, "value")
        for wd in (self.spec, self.ctrl, self.params, self.overrides, self.budget, self.t_end,
                   self.hw, self.hw_rate, self.hw_delay, self.hw_umax, self.hw_noise,
                   self.vehicle, self.corner, self.lg_ctrl, self.lg_roads, self.lg_budgets):
            wd.param.watch(lambda e: self._sync_url(), "value")
        self.tabs.param.watch(lambda e: self._sync_url(), "active")
        self._building = False
        # a plain layout: the templates fetch web fonts, and the lab works offline
        self.layout = pn.Column(
            pn.pane.HTML('<h2 style="margin:4px 0">suspensionlab lab</h2>'),
            pn.Row(self.sidebar, self.tabs, sizing_mode="stretch_width"),
            sizing_mode="stretch_width")

    # ------------------------------------------------------------------ state <-> widgets
    def fields(self) -> dict[str, str]:
        """The page's state, keyed by URL query key.

        Returns
        -------
        dict of str to str
            Every key of :data:`.core.QUERY_KEYS`.
        """
        gains = [f"{k}={v.value.strip()}" for k, v in self.gain_inputs.items()
                 if v.value.strip() != ""]
        over = ",".join(x for x in [*gains, self.overrides.value.strip()] if x)
        return {"vehicle": self.vehicle.value, "road": self.spec.value.strip(),
                "ctrl": ",".join(self.ctrl.value), "params": self.params.value, "set": over,
                "budget": self.budget.value, "t_end": self.t_end.value.strip(),
                "hw": "on" if self.hw.value else "off", "hw_rate": self.hw_rate.value,
                "hw_delay": self.hw_delay.value, "hw_umax": self.hw_umax.value,
                "hw_noise": self.hw_noise.value, "corner": self.corner.value,
                "view": core.VIEWS[self.tabs.active], "league_ctrl": self.lg_ctrl.value,
                "league_roads": self.lg_roads.value, "league_budgets": self.lg_budgets.value}

    def _sync_url(self) -> None:
        if self._building or self.pn.state.location is None:
            return
        q = core.to_query(self.fields())
        self.pn.state.location.search = f"?{q}" if q else ""

    def _fill_road(self, text: str) -> None:
        self.spec.value = text
        if text == core.CSV_ROAD:
            self.road_kind.value = "csv"
            return
        try:
            sp = parse_road_spec(text)
        except ValueError:
            self.road_kind.value = "spec"
            return
        kw = sp.kwargs
        kind = sp.kind if sp.kind in _ROAD_KINDS else "spec"
        # the spec string stays as given; only the form fields follow it
        extra = set(kw) - {"n", "road_class", "speed", "length", "seed", "height", "depth"}
        self.road_kind.value = "spec" if extra else kind
        if sp.kind == "case":
            self.case_n.value = str(kw["n"])
        for name, wd in (("speed", self.speed), ("seed", self.seed)):
            if name in kw:
                wd.value = f"{kw[name]:g}"
        if "road_class" in kw:
            self.iso_class.value = kw["road_class"]
        if sp.kind == "iso" and "length" in kw:
            self.length.value = f"{kw['length']:g}"
        if sp.kind in ("bump", "pothole", "step"):
            self.height.value = f"{kw.get('height', kw.get('depth')):g}"
            if "length" in kw:
                self.ev_length.value = f"{kw['length']:g}"
        self.spec.value = text

    def _compose_road(self, event: Any = None) -> None:
        if self._building:
            return
        k = self.road_kind.value
        sp, h, L = self.speed.value.strip(), self.height.value.strip(), \
            self.ev_length.value.strip()
        text = {"case": f"case{self.case_n.value}",
                "iso": f"iso:{self.iso_class.value}@{sp}:len={self.length.value.strip()}"
                       f":seed={self.seed.value.strip()}",
                "bump": f"bump:{h}x{L}@{sp}", "pothole": f"pothole:{h}x{L}@{sp}",
                "step": f"step:{h}@{sp}", "csv": core.CSV_ROAD}.get(k)
        if text is not None:
            self.spec.value = text

    def _show_road_fields(self) -> None:
        k = self.road_kind.value
        self.case_n.visible = k == "case"
        self.iso_class.visible = self.length.visible = self.seed.visible = k == "iso"
        self.speed.visible = k in ("iso", "bump", "pothole", "step")
        self.height.visible = k in ("bump", "pothole", "step")
        self.ev_length.visible = k in ("bump", "pothole")
        self.csv.visible = k == "csv"
        self.spec.disabled = k != "spec"
        self._compose_road()

    def _show_hw_fields(self) -> None:
        for wd in (self.hw_rate, self.hw_delay, self.hw_umax, self.hw_noise):
            wd.visible = self.hw.value

    def _fill_ctrl(self, ctrl: str, overrides: str) -> None:
        have = self.ctrl.options
        self.ctrl.value = [c for c in (s.strip().lower() for s in ctrl.split(","))
                           if c in have]
        gains: dict[str, str] = {}
        rest = []
        for item in (s.strip() for s in overrides.split(",") if s.strip()):
            name = item.partition("=")[0].strip()
            if "." in name and name.split(".")[0] in have:
                gains[name] = item.partition("=")[2].strip()
            else:
                rest.append(item)
        self.overrides.value = ", ".join(rest)
        self._make_gains(gains)
        if ctrl and len(self.ctrl.value) != len([s for s in ctrl.split(",") if s.strip()]):
            self._errors["ctrl"].object = html.escape(one_line(
                f"ctrl: unknown controller in {ctrl!r}; choose from {', '.join(have)}"))

    def _make_gains(self, given: dict[str, str]) -> None:
        pn = self.pn
        old = {k: v.value for k, v in self.gain_inputs.items()}
        self.gain_inputs = {}
        rows = []
        for c in self.ctrl.value:
            for g in core.gain_fields(c):
                v = given.get(g["name"], old.get(g["name"], ""))
                wd = pn.widgets.TextInput(
                    name=f"{g['name']} ({g['unit']}) in [{g['low']:g}, {g['high']:g}]",
                    value=v, placeholder=f"{g['default']:g}",
                    css_classes=["lab-gain", f"lab-gain-{g['name'].replace('.', '-')}"])
                wd.param.watch(lambda e: self._sync_url(), "value")
                self.gain_inputs[g["name"]] = wd
                rows.append(wd)
        self.gains_box.objects = rows
        self._sync_url()

    def _vehicle_changed(self, event: Any) -> None:
        keep = list(self.ctrl.value)
        self.ctrl.options = list(core.controller_names(self.vehicle.value))
        self.ctrl.value = [c for c in keep if c in self.ctrl.options]

    def _uploaded(self, event: Any) -> None:
        err = self._errors["road"]
        data = self.csv.value
        if data is None:
            return
        self.upload_name = self.csv.filename or "road.csv"
        try:
            self.upload = core.road_from_upload(self.upload_name, data)
            self.upload_error = err.object = ""
            self.spec.value = core.CSV_ROAD
        except ValueError as exc:
            self.upload = None
            self.upload_error = one_line(str(exc))
            err.object = (f'<span data-field="road" style="color:#b00020">'
                          f"{html.escape(self.upload_error)}</span>")

    # ------------------------------------------------------------------ running
    def _check(self) -> core.Setup | None:
        setup, errors = core.validate(self.fields(), self.upload)
        if self.spec.value == core.CSV_ROAD and self.upload_error:
            errors["road"] = self.upload_error  # the file's own message, not "upload one"
        for key, pane in self._errors.items():
            msg = errors.get(key, "")
            pane.object = (f'<span data-field="{key}" style="color:#b00020">'
                           f"{html.escape(msg)}</span>" if msg else "")
        # a gain's message goes beside the gains as well as under the overrides
        return setup

    async def _on_run(self, event: Any = None) -> None:
        setup = self._check()
        if setup is None:
            self.status.object = '<span class="lab-state" data-state="invalid">fix the ' \
                                 "fields marked in red</span>"
            return
        self.run_btn.disabled = True
        self.status.object = '<span class="lab-state" data-state="running">running ...</span>'
        loop = asyncio.get_running_loop()
        try:
            futs = [loop.run_in_executor(EXECUTOR, CACHE.get, setup, c)
                    for c in setup.controllers]
            done = await asyncio.gather(*futs)
        finally:
            self.run_btn.disabled = False
        self.setup = setup
        self.runs = dict(zip(setup.controllers, done))
        failed = {c: r[2] for c, r in self.runs.items() if r[2] != "ok"}
        msg = "; ".join(f"{c}: {m}" for c, m in failed.items())

        def finish() -> None:
            self._draw()
            self.status.object = (f'<span class="lab-state" data-state="done" '
                                  f'data-road="{html.escape(setup.road_key)}">'
                                  f"{len(self.runs) - len(failed)} run(s) done"
                                  f"{html.escape('; failed: ' + msg) if msg else ''}</span>")

        finish()  # new plots, through Panel's panes (no Bokeh model changed directly)

    # ------------------------------------------------------------------ drawing
    def _ok_runs(self) -> dict[str, Any]:
        return {c: r for c, r in self.runs.items() if r[2] == "ok"}

    def _draw(self) -> None:
        if self.setup is None:
            return
        runs = self._ok_runs()
        self._draw_scores()
        self.cache_info.object = (f'<small class="lab-cache-stats" data-hits="{CACHE.hits}" '
                                  f'data-misses="{CACHE.misses}">run cache: {CACHE.hits} hits, '
                                  f"{CACHE.misses} runs</small>")
        self.commands.object = ("**Python**\n```python\n" + core.python_command(self.fields())
                                + "\n```\n**Command line**\n```\n"
                                + core.cli_command(self.fields()) + "\n```")
        if not runs:
            self.series.objects, self.psd.objects, self.schematic.objects = [], [], []
            return
        self._draw_series(runs)
        self._draw_psd(runs)
        self._draw_schematic(runs)

    def _draw_scores(self) -> None:
        rows = []
        head = "".join(f"<th>{html.escape(SCORE_LABELS.get(k, k))}</th>"
                       for k in core.SCORES_SHOWN)
        for c, (_, sc, status) in self.runs.items():
            cells = []
            for k in core.SCORES_SHOWN:
                v = (sc or {}).get(k, float("nan"))
                txt = f"{v:.4g}" if core.finite(v) else "-"
                cells.append(f'<td data-key="{k}" data-value="{v!r}" '
                             f'data-unit="{SCORE_UNITS[k]}">{txt}</td>')
            rows.append(f'<tr data-controller="{html.escape(c)}" '
                        f'data-status="{html.escape(status)}"><th>{html.escape(c)}</th>'
                        + "".join(cells) + "</tr>")
        self.scores.object = ('<div style="overflow-x:auto"><table class="lab-score-table" '
                              'style="font-size:12px;border-collapse:collapse">'
                              f"<tr><th>controller</th>{head}</tr>" + "".join(rows)
                              + "</table></div>")

    def _series_lines(self, key: str, i: int, c: str, res: Any) -> list[tuple]:
        """(label, t, y, dash) of each line of panel ``key`` for run ``c``."""
        corner, prm, t = self.corner.value, self.setup.params, res.t
        if key == "travel":
            out = [(f"{c} xs", t, 100 * _sig(res, "xs", corner), "solid"),
                   (f"{c} xu", t, 100 * _sig(res, "xu", corner), "dashed")]
            if i == 0:
                out.append(("road xr", t, 100 * _sig(res, "xr", corner), "dotted"))
            return out
        y = {"st": lambda: 100 * _sig(res, "ST", corner),
             "contact": lambda: _sig(res, "F_contact", corner) / prm.W,
             "current": lambda: _sig(res, "u", corner),
             "pressure": lambda: _sig(res, "PL", corner) / prm.Ps}[key]()
        return [(c, t, y, "solid")]

    def _draw_series(self, runs: dict[str, Any]) -> None:
        from bokeh.models import ColumnDataSource, Span
        from bokeh.plotting import figure

        figs, sources = [], {}
        x_range = None
        prm = self.setup.params
        for key in self.plots.value:
            fig = figure(height=180, sizing_mode="stretch_width", title=_PLOT_TITLES[key],
                         tools="xpan,xwheel_zoom,box_zoom,reset,save",
                         x_range=x_range if x_range is not None else (0, self.setup.t_end))
            x_range = fig.x_range
            for i, (c, (res, _, _)) in enumerate(runs.items()):
                for label, t, y, dash in self._series_lines(key, i, c, res):
                    src = sources[key, label] = ColumnDataSource({"t": t, "y": y})
                    fig.line("t", "y", source=src, line_dash=dash, legend_label=label,
                             color="#888" if label == "road xr" else _COLORS[i % len(_COLORS)])
            if key == "st":  # the paper's travel limits (eq. 8)
                for lim in (prm.ST_C, prm.ST_E):
                    fig.add_layout(Span(location=100 * lim, dimension="width",
                                        line_dash="dotted", line_color="black"))
            if key == "contact":
                fig.add_layout(Span(location=0, dimension="width", line_dash="dotted",
                                    line_color="black"))
            fig.legend.location = "top_right"
            fig.legend.click_policy = "hide"
            fig.legend.label_text_font_size = "8pt"
            figs.append(fig)
        # one pane per panel: a gridplot inside the tabs collapses when a tab is switched back
        self.series.objects = [self.pn.pane.Bokeh(f, sizing_mode="stretch_width") for f in figs]

    def _draw_psd(self, runs: dict[str, Any]) -> None:
        from bokeh.plotting import figure
        from scipy.signal import welch

        corner = self.corner.value
        fig = figure(height=260, sizing_mode="stretch_width", x_axis_type="log",
                     y_axis_type="log", title="body acceleration PSD ((m/s^2)^2/Hz) and |Wk|",
                     x_axis_label="frequency (Hz)")
        for i, (c, (res, _, _)) in enumerate(runs.items()):
            a = _sig(res, "as", corner)
            fs = 1.0 / float(res.t[1] - res.t[0])
            f, p = welch(a, fs=fs, nperseg=min(len(a), 1024))
            keep = (f > 0.1) & (f < 100)
            fig.line(f[keep], np.maximum(p[keep], 1e-12), color=_COLORS[i % len(_COLORS)],
                     legend_label=c)
        f = np.logspace(-1, 2, 200)
        top = max(float(np.max(welch(_sig(r, "as", corner), fs=1000.0,
                                     nperseg=min(len(r.t), 1024))[1])) for r, _, _ in
                  runs.values()) or 1.0
        fig.line(f, top * np.abs(weighting("Wk", f)), color="black", line_dash="dashed",
                 legend_label="|Wk| (scaled to the peak)")
        fig.legend.click_policy = "hide"
        fig.legend.label_text_font_size = "8pt"
        self.psd.objects = [self.pn.pane.Bokeh(fig, sizing_mode="stretch_width")]

    def _draw_schematic(self, runs: dict[str, Any]) -> None:
        from bokeh.models import ColumnDataSource
        from bokeh.plotting import figure

        res = next(iter(runs.values()))[0]
        n = len(res.t)
        self.player.end = n - 1
        self.player.step = max(1, n // 300)
        self.player.value = min(self.player.value, n - 1)
        full = self.setup.vehicle == "full"
        slots = [(c, r[0], "fl") for c, r in runs.items()] if not full else \
            [(k, res, k) for k in core.CORNERS]
        self._schem = (slots, ColumnDataSource(self._schem_data(slots, self.player.value)))
        fig = figure(width=max(260, 140 * len(slots)), height=300, tools="", toolbar_location=None,
                     x_range=(-0.6, len(slots) - 0.4), y_range=(-25, 75),
                     title="quarter car(s), heights x 100 (cm)")
        fig.xaxis.major_label_text_font_size = "0pt"
        src = self._schem[1]
        fig.rect("x", "yb", 0.7, 12, source=src, color="#1f77b4", alpha=0.8)
        fig.rect("x", "yw", 0.4, 8, source=src, color="#444")
        fig.segment("x", "yw", "x", "yb", source=src, line_width=3, color="#999")
        fig.segment("xl", "yr", "xr_", "yr", source=src, line_width=4, color="#8c564b")
        fig.text("x", "yl", "label", source=src, text_align="center", text_font_size="9pt")
        self.schematic.objects = [self.pn.pane.Bokeh(fig)]

    def _schem_data(self, slots: list, k: int) -> dict[str, list]:
        out: dict[str, list] = {"x": [], "yb": [], "yw": [], "yr": [], "xl": [], "xr_": [],
                                "yl": [], "label": []}
        for i, (label, res, corner) in enumerate(slots):
            k = min(k, len(res.t) - 1)
            xr = 100 * float(_sig(res, "xr", corner)[k])
            out["x"].append(i)
            out["yb"].append(45 + 100 * float(_sig(res, "xs", corner)[k]))
            out["yw"].append(5 + 100 * float(_sig(res, "xu", corner)[k]))
            out["yr"].append(xr)
            out["xl"].append(i - 0.4)
            out["xr_"].append(i + 0.4)
            out["yl"].append(62)
            out["label"].append(f"{label} t={res.t[k]:.3f}s")
        return out

    def _scrub(self, event: Any) -> None:
        sch = getattr(self, "_schem", None)
        if sch is not None:
            sch[1].data = self._schem_data(sch[0], int(event.new))

    # ------------------------------------------------------------------ take it away
    def _frame(self):
        import pandas as pd

        frames = []
        for c, (res, _, _) in self._ok_runs().items():
            df = res.to_dataframe()
            df.insert(0, "controller", c)
            frames.append(df)
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()

    def _csv(self) -> io.BytesIO:
        return io.BytesIO(self._frame().to_csv(index=False).encode())

    def _parquet(self) -> io.BytesIO:
        buf = io.BytesIO()
        self._frame().to_parquet(buf, index=False)
        buf.seek(0)
        return buf

    def _figure(self, fmt: str) -> io.BytesIO:
        runs = self._ok_runs()
        if not runs or self.setup is None or self.setup.vehicle == "full":
            return io.BytesIO(b"")
        res = next(iter(runs.values()))[0]
        with tempfile.TemporaryDirectory() as tmp:
            path = plot_run(res, Path(tmp) / f"run.{fmt}")
            return io.BytesIO(Path(path).read_bytes())

    def _params_file(self) -> io.BytesIO:
        prm = self.setup.params if self.setup is not None else core.Params()
        return io.BytesIO(core.params_toml(prm).encode())

    def _road_file(self) -> io.BytesIO:
        text = self.spec.value if self.spec.value != core.CSV_ROAD else \
            f"csv (uploaded {self.upload_name})"
        return io.BytesIO((text + "\n").encode())

    # ------------------------------------------------------------------ league
    async def _on_league(self, event: Any = None) -> None:
        setup, errors = core.validate({**self.fields(), "ctrl": "passive"}, self.upload)
        if "params" in errors or "set" in errors:
            self.lg_error.object = html.escape(errors.get("params") or errors["set"])
            return
        prm = setup.params if setup is not None else core.Params()
        job = core.LeagueJob(self.lg_ctrl.value, self.lg_roads.value, self.lg_budgets.value,
                             prm.replace(u_max_mA=None), self.vehicle.value)
        self.job = job
        self.lg_error.object = ""
        self.lg_run.disabled, self.lg_cancel.disabled = True, False
        self.lg_progress.value, self.lg_progress.active = 0, True
        fut = asyncio.get_running_loop().run_in_executor(EXECUTOR, job.run)
        while not fut.done():
            await asyncio.sleep(0.25)
            self._league_progress(job)
        await fut
        self._league_progress(job)
        self.lg_run.disabled, self.lg_cancel.disabled = False, True
        self.lg_progress.active = False
        if job.state == "failed":
            self.lg_error.object = (f'<span data-field="league" style="color:#b00020">'
                                    f"{html.escape(job.error)}</span>")
        elif job.state == "done":
            self._draw_league(*job.result)

    def _league_progress(self, job: core.LeagueJob) -> None:
        self.lg_progress.max = max(job.total, 1)
        self.lg_progress.value = job.done
        self.lg_status.object = (f'<span class="lab-league-state" data-state="{job.state}" '
                                 f'data-done="{job.done}" data-total="{job.total}">league: '
                                 f"{job.state}, {job.done} / {job.total or '?'} runs</span>")

    def _on_cancel(self, event: Any = None) -> None:
        if self.job is not None:
            self.job.cancel.set()

    def _draw_league(self, df: Any, lg: Any) -> None:
        from bokeh.models import ColumnDataSource, FactorRange
        from bokeh.plotting import figure

        pn = self.pn
        views = []
        for budget in list(dict.fromkeys(lg.budget)):
            sub = lg[lg.budget == budget].reset_index(drop=True)
            keys = (("aw_rms", "comfort"), ("tire_load_rms", "road holding"),
                    ("st_peak", "travel"), ("hydraulic_power_W", "energy"))
            ctrls = list(dict.fromkeys(sub.controller))
            for group in (keys[:3], keys[3:]):
                factors, vals = [], []
                for key, label in group:
                    rel = (sub[key].to_numpy() if key == "hydraulic_power_W"
                           else relative_to_passive(sub, key))
                    for c in ctrls:
                        m = rel[(sub.controller == c).to_numpy()]
                        factors.append((label, c))
                        vals.append(float(np.nanmean(m)) if np.isfinite(m).any() else 0.0)
                src = ColumnDataSource({"x": factors, "v": vals,
                                        "c": [_COLORS[ctrls.index(c) % len(_COLORS)]
                                              for _, c in factors]})
                energy = group[0][0] == "hydraulic_power_W"
                fig = figure(x_range=FactorRange(*factors), height=260,
                             sizing_mode="stretch_width" if not energy else "fixed",
                             width=420, tools="save,reset",
                             title=(f"budget {budget}: supply power (W), mean over the roads"
                                    if energy else f"budget {budget}: mean over the roads, "
                                    "relative to passive (1 = passive; lower is better)"))
                fig.vbar(x="x", top="v", width=0.8, source=src, color="c")
                fig.xaxis.major_label_orientation = 1.2
                views.append(pn.pane.Bokeh(fig, sizing_mode="stretch_width")
                             if not energy else pn.pane.Bokeh(fig))
            sc = figure(height=280, width=420, title=f"comfort against road holding ({budget})",
                        x_axis_label="Wk r.m.s. / passive", y_axis_label="tire load / passive")
            for c in ctrls:
                m = (sub.controller == c).to_numpy()
                sc.scatter(np.nanmean(relative_to_passive(sub, "aw_rms")[m]),
                           np.nanmean(relative_to_passive(sub, "tire_load_rms")[m]), size=10,
                           color=_COLORS[ctrls.index(c) % len(_COLORS)], legend_label=c)
            sc.legend.label_text_font_size = "8pt"
            views.append(pn.pane.Bokeh(sc))
        cols = ["controller", "road", "budget", "aw_rms", "tire_load_rms", "st_peak",
                "u_rms_mA", "hydraulic_power_W", "finished", "runs"]
        views.append(pn.pane.DataFrame(lg[[c for c in cols if c in lg]], index=False,
                                       float_format="{:.4g}".format, sizing_mode="stretch_width",
                                       css_classes=["lab-league-table"]))
        self.lg_views.objects = views

    # ------------------------------------------------------------------ the paper
    def _paper_view(self):
        pn = self.pn
        try:
            text = resources.files("suspensionlab._docs").joinpath("claims.md").read_text(
                encoding="utf-8")
        except (FileNotFoundError, ModuleNotFoundError, OSError):
            text = "The claims table ships with the package (docs/claims.md); not found."
        cases = []
        self.paper_figs: dict[int, Any] = {}
        for n in core.PAPER_FIGURES:
            b = pn.widgets.Button(name=f"run Case {n}: passive, ANNC, NAC",
                                  css_classes=[f"lab-paper-case{n}"])
            b.on_click(self._paper_handler(n))
            nums = ", ".join(str(k) for k, _ in core.PAPER_FIGURES[n])
            self.paper_figs[n] = pn.FlexBox(css_classes=[f"lab-paper-figs{n}"],
                                            sizing_mode="stretch_width")
            cases.append(pn.Column(pn.Row(b, pn.pane.Markdown(f"the paper's Figures {nums}")),
                                   self.paper_figs[n], sizing_mode="stretch_width"))
        return pn.Column("The paper's Cases 1-4 run with the same three systems it compares; "
                         "each button draws the reproduction's figures from its runs (the "
                         "paper's own figures are not redistributed), and the Run view shows "
                         "the runs beside each other. Figure 12 (the frequency sweep) is in "
                         "the `suspensionlab reproduce` report.",
                         *cases, pn.pane.Markdown(text, sizing_mode="stretch_width"),
                         sizing_mode="stretch_width")

    def _paper_handler(self, n: int):
        # a coroutine function itself (a lambda returning a coroutine is never awaited)
        async def handler(event: Any = None) -> None:
            await self._paper_case(n)
        return handler

    async def _paper_case(self, n: int) -> None:
        pn = self.pn
        self.vehicle.value = "quarter"  # the paper's car (resets the controller list)
        self.road_kind.value = "case"
        self.case_n.value = str(n)
        self.ctrl.value = list(core.PAPER_SYSTEMS)
        await self._on_run()
        setup = self.setup
        runs = {c: r[0] for c, r in self._ok_runs().items()}
        if setup is None or setup.vehicle != "quarter" or setup.hardware is not None or \
                setup.road_key != f"case{n}" or set(runs) != set(core.PAPER_SYSTEMS):
            why = "; ".join(f"{c}: {r[2]}" for c, r in self.runs.items() if r[2] != "ok")
            self.paper_figs[n].objects = [pn.pane.HTML(
                '<span class="lab-paper-none" style="color:#b00020">the paper\'s figures '
                "are drawn for the quarter car without the hardware loop, from ok runs of "
                f"passive, ANNC and NAC{html.escape('; ' + why) if why else ''}</span>")]
            return
        loop = asyncio.get_running_loop()
        figs = await asyncio.gather(*[loop.run_in_executor(EXECUTOR, FIGURES.get, setup, k, n,
                                                           runs)
                                      for k, _ in core.PAPER_FIGURES[n]])
        self.paper_figs[n].objects = [
            pn.Column(pn.pane.PNG(png, width=520, css_classes=[f"lab-paper-fig{k}"]),
                      pn.pane.Markdown(cap, width=520))
            for (k, _), (png, cap) in zip(core.PAPER_FIGURES[n], figs)]


def build() -> Any:
    """A new session's page (Panel calls it once per browser tab).

    Returns
    -------
    panel.Column
        The page; a shared URL runs its set-up at once.
    """
    import panel as pn

    query = dict(pn.state.session_args or {})
    page = LabPage(query)
    if any(k in query for k in core.QUERY_KEYS):
        pn.state.onload(page._on_run)
    return page.layout

