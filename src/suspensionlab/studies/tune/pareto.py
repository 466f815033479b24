"""The results of a tuning study (:mod:`suspensionlab.studies.tune.study`): the trials table, the
Pareto front, its figure, the Markdown and HTML summary and the parameter files, every one
written atomically into the study's directory (:mod:`suspensionlab.infra.outdir`).

>>> import pandas as pd
>>> df = pd.DataFrame({"number": [0, 1, 2], "feasible": [True, True, True],
...                    "aw_rms": [1.0, 0.5, 0.9], "travel_use": [0.2, 0.4, 0.5]})
>>> list(pareto(df, ["aw_rms", "travel_use"]).number)  # 2 is dominated by 1; by aw_rms
[1, 0]
"""

from __future__ import annotations

import html
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ...infra import outdir
from ...infra.version import provenance, provenance_line
from ...model.gains import GainError, qualify, running
from ...scoring.scores import SCORE_LABELS
from .spec import RATIO_KEYS, TuneSpec

#: Objective value of a trial that did not finish every run (a diverged loop, a parameter
#: set refused): finite, so that Optuna's sorting and the SQLite storage handle it.
PENALTY = 1e3
OUTPUTS = ("trials.csv", "pareto.csv", "pareto.png", "summary.md", "summary.html",
           "provenance.json")


def trials_frame(study, spec: TuneSpec):
    """One row per trial: number, state, feasible, reason, same_as (the earlier trial whose
    result a trial with the same parameters reused), the objectives, the constraint values
    (``c_<name>``) and the parameters. ``df.attrs["objectives"]`` names the
    objective columns.

    Parameters
    ----------
    study : optuna.study.Study
        The study.
    spec : TuneSpec
        The validated spec.
    """
    import pandas as pd

    rows = []
    for t in study.get_trials(deepcopy=False):
        ua = t.user_attrs.get("result", {})
        row: dict[str, Any] = {"number": t.number, "state": t.state.name,
                               "feasible": bool(ua.get("feasible", False)),
                               "reason": ua.get("reason", ""),
                               "same_as": ua.get("same_as", math.nan)}
        for k in spec.objective_keys:
            row[k] = ua.get("objectives", {}).get(k, math.nan)
        for c in spec.constraint_names:
            row[f"c_{c}"] = ua.get("constraints", {}).get(c, math.nan)
        for p in spec.parameters:
            row[p] = t.params.get(p, math.nan)
        rows.append(row)
    cols = (["number", "state", "feasible", "reason", "same_as", *spec.objective_keys]
            + [f"c_{c}" for c in spec.constraint_names] + list(spec.parameters))
    df = pd.DataFrame(rows, columns=cols)
    df.attrs["objectives"] = list(spec.objective_keys)
    return df


def pareto(df, objectives: list[str] | None = None):
    """The feasible, non-dominated rows of a trials table (all objectives minimised).

    A row is dominated if another feasible row is no worse in every objective and better in
    one. Rows of a state other than COMPLETE (when a ``state`` column exists) are left out;
    equal rows are all kept. Sorted by the first objective.

    Parameters
    ----------
    df : pandas.DataFrame
        The trials (:func:`trials_frame`).
    objectives : list of str, optional
        The objective columns (default: ``df.attrs["objectives"]``).
    """
    objectives = list(objectives or df.attrs.get("objectives") or [])
    if not objectives:
        raise ValueError("pareto: name the objective columns")
    ok = df["feasible"].astype(bool)
    if "state" in df:
        ok &= df["state"] == "COMPLETE"
    sub = df[ok]
    y = sub[objectives].to_numpy(dtype=float)
    keep = np.ones(len(sub), dtype=bool)
    for i in range(len(sub)):
        no_worse = np.all(y <= y[i], axis=1)
        better = np.any(y < y[i], axis=1)
        keep[i] = not np.any(no_worse & better)
    return sub[keep].sort_values(objectives[0], kind="stable")


def _fmt(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return f"{v:.6g}"
    return str(v)


def session_of(number: int, sessions: list[dict[str, Any]] | None) -> dict[str, Any] | None:
    """The driver session (a record of :func:`suspensionlab.infra.version.provenance` with
    ``trials_before``) that asked trial ``number``; None without sessions.

    Parameters
    ----------
    number : int
        The trial's number.
    sessions : list of dict, optional
        The study's sessions (:data:`suspensionlab.studies.tune.study.SESSIONS`), in order.
    """
    own = [s for s in sessions or [] if s.get("trials_before", 0) <= number]
    return own[-1] if own else None


def param_file_text(spec: TuneSpec, row: dict[str, Any],
                    sessions: list[dict[str, Any]] | None = None) -> str:
    """A parameter file ``suspensionlab run --params`` reads, with its provenance.

    Parameters
    ----------
    spec : TuneSpec
        The validated spec.
    row : dict
        A trial's row of :func:`trials_frame` (number, objectives, ``c_<name>``, parameters).
    sessions : list of dict, optional
        The study's driver sessions: the one that asked the trial is named.
    """
    lines = [f"# suspensionlab tune: study {spec.study.name!r}, seed {spec.study.seed}, "
             f"trial {int(row['number'])}",
             f"# controller {spec.study.controller}; spec sha256 {spec.digest()[:16]}",
             "# objectives: " + ", ".join(f"{k} = {_fmt(row[k])}" for k in spec.objective_keys),
             "# constraints (<= 0 met): " + ", ".join(
                 f"{c} = {_fmt(row[f'c_{c}'])}" for c in spec.constraint_names),
             f"# feasible: {bool(row['feasible'])}"]
    if spec.hardware:
        lines.append("# hardware: " + json.dumps(spec.hardware, sort_keys=True))
    asked = session_of(int(row["number"]), sessions)
    if asked:
        lines.append("# trial asked by: " + provenance_line(asked))
    lines.append("# file written by: " + provenance_line())
    lines += [f"{param_key(spec, p)} = {float(row[p])!r}" for p in spec.parameters]
    return "\n".join(lines) + "\n"


def param_key(spec: TuneSpec, name: str) -> str:
    """The key of a tuned parameter in a parameter file: its name, or, for a bare gain that
    several controllers share (``mpc_accel_max`` of ``mpc`` and ``mpc_preview``), the tuned
    controller's qualified ``"controller.gain"`` (quoted), which every command reads back
    unambiguously.

    Parameters
    ----------
    spec : TuneSpec
        The validated spec (its controller owns the tuned gains).
    name : str
        A key of ``spec.parameters``.
    """
    try:
        qualify(name)
        return name
    except GainError:  # ambiguous outside the tuned controller's run
        with running(spec.study.controller):
            return f'"{qualify(name)}"'


def _write_text(out: Path, name: str, text: str) -> None:
    outdir.atomic_write(out / name, lambda f: f.write(text))


def write_outputs(df, spec: TuneSpec, out: Path,
                  sessions: list[dict[str, Any]] | None = None) -> None:
    """trials.csv, pareto.csv, pareto.png, summary.md/.html, provenance.json and params/ of
    the front.

    Parameters
    ----------
    df : pandas.DataFrame
        The trials (:func:`trials_frame`).
    spec : TuneSpec
        The validated spec.
    out : Path
        The study's output folder.
    sessions : list of dict, optional
        The study's driver sessions (their provenance and the trials before each).
    """
    front = pareto(df, spec.objective_keys)
    names = written_outputs(front)
    outdir.check_free(out, names)
    outdir.record(out, names)
    prov = provenance()
    outdir.atomic_write(out / "provenance.json", lambda f: f.write(json.dumps(
        {"written": prov, "sessions": sessions or []}, indent=1, sort_keys=True) + "\n"))
    outdir.atomic_write(out / "trials.csv", lambda f: df.to_csv(f, index=False))
    outdir.atomic_write(out / "pareto.csv", lambda f: front.to_csv(f, index=False))
    png = _figure(df, front, spec)
    outdir.atomic_write(out / "pareto.png", lambda f: f.write(png), binary=True)
    md = summary_markdown(df, front, spec, sessions, prov)
    _write_text(out, "summary.md", md)
    _write_text(out, "summary.html", _html(md, spec.study.name))
    for _, row in front.iterrows():
        _write_text(out, f"params/trial_{int(row.number)}.toml",
                    param_file_text(spec, row.to_dict(), sessions))


def _figure(df, front, spec: TuneSpec) -> bytes:
    from matplotlib.figure import Figure  # no pyplot: the caller's backend is left alone

    keys = spec.objective_keys
    pairs = [(a, b) for i, a in enumerate(keys) for b in keys[i + 1:]] or [(None, keys[0])]
    n = len(pairs)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig = Figure(figsize=(4.2 * cols, 3.6 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    done = df[(df.state == "COMPLETE")]
    feas = done[done.feasible.astype(bool)]
    infeas = done[~done.feasible.astype(bool) & (done[keys] < PENALTY).all(axis=1)]
    for ax, (a, b) in zip(axes.flat, pairs):
        def xy(d, a=a, b=b):
            return (d.number if a is None else d[a]), d[b]

        ax.scatter(*xy(infeas), s=12, c="0.7", marker="x", label="infeasible")
        ax.scatter(*xy(feas), s=14, c="tab:blue", label="feasible")
        ax.scatter(*xy(front), s=30, facecolors="none", edgecolors="tab:red", label="Pareto")
        for key, line in ((a, ax.axvline), (b, ax.axhline)):
            if key in RATIO_KEYS:  # the passive car's level
                line(1.0, color="0.4", lw=0.8, ls="--")
        ax.set_xlabel("trial" if a is None else _label(a))
        ax.set_ylabel(_label(b))
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"suspensionlab tune: {spec.study.name} ({len(feas)} feasible of "
                 f"{len(done)} trials)", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def _label(key: str) -> str:
    base = SCORE_LABELS.get(key, key)
    return f"{base} / passive" if key in RATIO_KEYS else base


def closest_trials(df, spec: TuneSpec, n: int = 5):
    """The COMPLETE trials nearest to feasible: fewest constraints violated, then the
    smallest total violation, then the first objective; with ``n_violated``, ``violation``
    and ``violates`` (the violated constraints with their values) columns.

    Parameters
    ----------
    df : pandas.DataFrame
        The trials (:func:`trials_frame`).
    spec : TuneSpec
        The validated spec.
    n : int
        How many trials.
    """
    done = df[df.state == "COMPLETE"].copy()
    cols = [f"c_{c}" for c in spec.constraint_names]
    v = done[cols].to_numpy(dtype=float) if len(done) else np.zeros((0, len(cols)))
    done["n_violated"] = (v > 0).sum(axis=1)
    done["violation"] = np.clip(v, 0, None).sum(axis=1)
    done["violates"] = [", ".join(f"{c} {_fmt(x)}" for c, x in zip(spec.constraint_names, row)
                                  if x > 0) for row in v]
    keys = ["n_violated", "violation", *spec.objective_keys[:1]]
    return done.sort_values(keys, kind="stable").head(n)


def written_outputs(front) -> list[str]:
    """The files :func:`write_outputs` writes for a Pareto front: the fixed outputs, and
    ``params/trial_<n>.toml`` only for the points of a non-empty front.

    Parameters
    ----------
    front : pandas.DataFrame
        The Pareto front (:func:`pareto`).
    """
    return list(OUTPUTS) + [f"params/trial_{int(n)}.toml" for n in front.number]


def no_feasible_note(df, spec: TuneSpec) -> str:
    """One line for a study without a feasible trial: which constraint binds and the trial
    nearest to feasible, with what it violates; "" if some trial is feasible.

    Parameters
    ----------
    df : pandas.DataFrame
        The trials (:func:`trials_frame`).
    spec : TuneSpec
        The validated spec.
    """
    done = df[df.state == "COMPLETE"]
    if not len(done) or done.feasible.astype(bool).any():
        return ""
    b = binding_constraints(df, spec)[0]
    near = closest_trials(df, spec, 1).iloc[0]
    return (f"No trial met every constraint: {b['constraint']} is violated by {b['violated']} "
            f"of {len(done)} trials ({b['only_violated']} by it alone). Nearest to feasible: "
            f"trial {int(near.number)}, violating {near.violates} (values > 0; docs/tune.md); "
            f"`--export {int(near.number)}` writes its parameter file. No params/ written.")


def _table(d, cols: list[str]) -> list[str]:
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in d.iterrows():
        out.append("| " + " | ".join(_fmt(r[c]).replace("|", "\\|") for c in cols) + " |")
    return out


def binding_constraints(df, spec: TuneSpec) -> list[dict[str, Any]]:
    """Per constraint: how many COMPLETE trials violate it, how many violate only it, its
    median value over the trials and its largest value on the Pareto front (the closest
    to binding, <= 0).

    Parameters
    ----------
    df : pandas.DataFrame
        The trials (:func:`trials_frame`).
    spec : TuneSpec
        The validated spec.
    """
    done = df[df.state == "COMPLETE"]
    front = pareto(df, spec.objective_keys)
    cols = [f"c_{c}" for c in spec.constraint_names]
    viol = done[cols].to_numpy(dtype=float) > 0 if len(done) else np.zeros((0, len(cols)))
    out = []
    for j, c in enumerate(spec.constraint_names):
        v = done[f"c_{c}"].to_numpy(dtype=float)
        out.append({"constraint": c, "violated": int(viol[:, j].sum()),
                    "only_violated": int((viol[:, j] & (viol.sum(axis=1) == 1)).sum()),
                    "median": float(np.median(v)) if v.size else math.nan,
                    "front_max": float(front[f"c_{c}"].max()) if len(front) else math.nan})
    return sorted(out, key=lambda r: (-r["violated"], r["constraint"]))


def summary_markdown(df, front, spec: TuneSpec, sessions: list[dict[str, Any]] | None = None,
                     prov: dict[str, Any] | None = None) -> str:
    """The study's summary: the spec, counts, the Pareto table, the binding constraints,
    the provenance.

    Parameters
    ----------
    df : pandas.DataFrame
        The trials (:func:`trials_frame`).
    front : pandas.DataFrame
        Its Pareto front (:func:`pareto`).
    spec : TuneSpec
        The validated spec.
    sessions : list of dict, optional
        The study's driver sessions (their provenance and the trials before each).
    prov : dict, optional
        This summary's provenance (:func:`suspensionlab.infra.version.provenance`).
    """
    done = df[df.state == "COMPLETE"]
    n_feas = int(done.feasible.astype(bool).sum())
    bind = binding_constraints(df, spec)
    lines = [f"# suspensionlab tune: {spec.study.name}", "",
             f"Controller `{spec.study.controller}`, sampler {spec.study.sampler}, seed "
             f"{spec.study.seed}: {len(done)} of {spec.study.trials} trials complete, "
             f"{n_feas} feasible, {len(front)} on the Pareto front.", "",
             "Objectives (minimised; averaged over " + ", ".join(spec.objective_roads)
             + "): " + ", ".join(f"`{k}`" + (" / passive" if k in RATIO_KEYS else "")
                                 for k in spec.objective_keys) + ".",
             "Constraints (a value <= 0 is met): " + ", ".join(
                 f"`{c}`" for c in spec.constraint_names) + " (docs/tune.md).", "",
             "## Pareto front", ""]
    if len(front):
        lines += _table(front, ["number", *spec.objective_keys, *spec.parameters])
        lines += ["", "Each point's parameter file: `params/trial_<number>.toml`."]
    elif len(done):
        lines.append(no_feasible_note(df, spec))
        near = closest_trials(df, spec)
        lines += ["", "The trials nearest to feasible (fewest constraints violated, then the "
                      "smallest total violation):", ""]
        lines += _table(near, ["number", "n_violated", "violates", *spec.objective_keys,
                               *spec.parameters])
    else:
        lines.append("No trial complete yet.")
    lines += ["", "## Constraints", "",
              "Trials violating each (most often first); `only` counts the trials it alone "
              "made infeasible; `front max` is its largest value on the front (0: at its limit; "
              "`liftoff`, `limit_cycle` and `diverged` are 0 whenever met, so their 0 is no "
              "sign of binding).",
              ""]
    lines.append("| constraint | violated | only | median value | front max |")
    lines.append("|---|---|---|---|---|")
    for b in bind:
        lines.append(f"| {b['constraint']} | {b['violated']}/{len(done)} | "
                     f"{b['only_violated']} | {_fmt(b['median'])} | {_fmt(b['front_max'])} |")
    if bind and bind[0]["violated"]:
        b = bind[0]
        lines += ["", f"The constraint that binds most often: **{b['constraint']}** "
                      f"({b['violated']} of {len(done)} trials, {b['only_violated']} of them "
                      f"by it alone; median value {_fmt(b['median'])})."]
    same = done[done.same_as.notna()]
    if len(same):
        lines += ["", f"{len(same)} trial(s) drew the parameters of an earlier trial (NSGA-II "
                      "can, from identical parents) and reused its result (`same_as`)."]
    failed = done[done.reason.astype(str) != ""]
    if len(failed):
        lines += ["", f"{len(failed)} trial(s) did not finish every run; first: trial "
                      f"{int(failed.iloc[0].number)}: {failed.iloc[0].reason}"]
    lines += ["", "## Provenance", "", "Written by " + provenance_line(prov) + ".", ""]
    for i, ses in enumerate(sessions or []):
        last = (sessions[i + 1]["trials_before"] - 1 if i + 1 < len(sessions)
                else len(df) - 1)
        lines.append(f"- trials {ses.get('trials_before', 0)}-{last} asked by: "
                     + provenance_line(ses))
    codes = {(s.get("suspensionlab"), s.get("commit"), s.get("dirty"),
              json.dumps(s.get("dependencies"), sort_keys=True)) for s in sessions or []}
    if len(codes) > 1:
        lines += ["", "**The sessions ran different code or libraries**: trials of different "
                      "sessions may not be comparable, and the study is reproduced only "
                      "session by session."]
    lines += ["", "A resumed study asks exactly the trials an uninterrupted one would (each "
                  "trial's draws are seeded by the study's seed and the trial's number), so "
                  "with the same code and libraries the trials do not depend on where the "
                  "study was interrupted (docs/tune.md)."]
    lines += ["", "## Spec", "", "```json",
              json.dumps(json.loads(spec.canonical()), indent=1, sort_keys=True), "```", ""]
    return "\n".join(lines)


def _html(md: str, title: str) -> str:
    from markdown_it import MarkdownIt

    body = MarkdownIt("commonmark").enable("table").render(md)
    css = ("body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;"
           "font-size:85%}td,th{border:1px solid #bbb;padding:.2em .4em}th{background:#eee}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>"
            f"{html.escape('suspensionlab tune: ' + title)}</title><style>{css}</style>"
            f"</head><body>{body}<p><img src='pareto.png' alt='Pareto front'></p>"
            f"</body></html>\n")
