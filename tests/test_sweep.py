"""Sweeps: spec validation, Dask LocalCluster with a worker killed, resume after SIGKILL."""

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
from typer.testing import CliRunner

from suspensionlab.apps.cli import app
from suspensionlab.studies.sweep import SpecError, chunk_path, load_spec, plan_runs, run_sweep

SPEC = """
[sweep]
systems = ["nac", "passive"]
cases = [1]
samples = {samples}
seed = 7
chunk_size = {chunk}

[params.ms]
dist = "uniform"
low = 250.0
high = 330.0

[params.Ku]
dist = "normal"
mean = 3.0e-6
std = 1.5e-7
low = 2.72e-6
high = 3.33e-6

[params.Cs]
dist = "grid"
values = [900.0, 1100.0]
"""


def write_spec(tmp_path, samples=6, chunk=3, name="spec.toml"):
    p = tmp_path / name
    p.write_text(SPEC.format(samples=samples, chunk=chunk))
    return p


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    spec = write_spec(d)
    run_sweep(spec, d / "out", scheduler="inprocess")
    return spec, pd.read_parquet(d / "out" / "runs.parquet")


def test_plan_and_sampling_deterministic(tmp_path):
    spec, h = load_spec(write_spec(tmp_path))
    runs = plan_runs(spec)
    assert len(runs) == 2 * 1 * 6 * 2  # systems x roads x samples x grid
    assert [r["run_id"] for r in runs] == list(range(len(runs)))
    assert all(2.72e-6 <= r["Ku"] <= 3.33e-6 and 250 <= r["ms"] <= 330 for r in runs)
    spec2, h2 = load_spec(write_spec(tmp_path, name="again.toml"))
    assert h == h2 and plan_runs(spec2) == runs


def test_inprocess_sweep(reference, tmp_path):
    spec, df = reference
    assert len(df) == 24 and df["run_id"].is_unique
    assert set(df["status"]) == {"ok"}
    out = spec.parent / "out"
    s = json.loads((out / "summary.json").read_text())
    g = s["groups"]["passive/case1"]
    assert g["runs"] == 12 and g["p_liftoff"] == 0.0
    assert set(g["quantiles"]["compensation_pct"]) == {"q05", "q25", "q50", "q75", "q95",
                                                       "mean"}
    for f in ("hist_compensation_pct.png", "scatter_ms.png", "scatter_Cs.svg"):
        assert (out / "figures" / f).is_file()


def test_rerun_skips_finished_chunks(reference):
    spec, df = reference
    out = spec.parent / "out"
    before = {p.name: p.stat().st_mtime_ns for p in (out / "chunks").iterdir()}
    run_sweep(spec, out, scheduler="inprocess")
    after = {p.name: p.stat().st_mtime_ns for p in (out / "chunks").iterdir()}
    assert before == after
    pd.testing.assert_frame_equal(pd.read_parquet(out / "runs.parquet"), df, check_exact=True)


def test_local_cluster_with_a_worker_killed(reference, tmp_path):
    from dask.distributed import Client, LocalCluster

    spec, ref = reference
    killed = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)  # worker address -> process id

        def progress(msg, total, done):
            if done >= 1 and not killed:  # mid-sweep: one chunk in, the rest running
                addr = sorted(pids)[0]
                os.kill(pids[addr], signal.SIGKILL)
                killed.append(addr)

        run_sweep(spec, tmp_path / "out", client=client, progress=progress)
    assert killed
    df = pd.read_parquet(tmp_path / "out" / "runs.parquet")
    pd.testing.assert_frame_equal(df, ref, check_exact=True)  # every run once, same numbers


def test_sigkill_midway_then_resume(tmp_path):
    spec = write_spec(tmp_path, samples=20, chunk=1)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "suspensionlab", "sweep", str(spec), "--out", str(out),
           "--scheduler", "inprocess"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    manifest = out / "manifest.json"
    deadline = time.monotonic() + 120  # a guard against a hung child, not a speed check
    done = 0
    while proc.poll() is None and time.monotonic() < deadline:
        try:
            done = len(json.loads(manifest.read_text())["done"])
        except (FileNotFoundError, json.JSONDecodeError):
            done = 0
        if done >= 3:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the sweep finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = json.loads(manifest.read_text())["done"]
    assert 3 <= len(partial) < 80 and not (out / "runs.parquet").exists()
    # the chunks the manifest records as finished (a chunk written in the instant before
    # its record is, correctly, recomputed)
    kept = {p.name: p.stat().st_mtime_ns
            for p in (chunk_path(out, i) for i in partial)}
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    resumed = pd.read_parquet(out / "runs.parquet")
    for name, mtime in kept.items():  # finished chunks were not recomputed
        assert (out / "chunks" / name).stat().st_mtime_ns == mtime
    # an uninterrupted run of the same spec
    full = tmp_path / "full"
    run_sweep(spec, full, scheduler="inprocess")
    pd.testing.assert_frame_equal(resumed, pd.read_parquet(full / "runs.parquet"),
                                  check_exact=True)
    assert resumed["run_id"].tolist() == list(range(80))


@pytest.mark.parametrize("bad,match", [
    ("[params.mass]\ndist = 'uniform'\nlow = 1.0\nhigh = 2.0\n", "unknown parameter"),
    ("[params.ms]\ndist = 'uniform'\nlow = 300.0\nhigh = 200.0\n", "low .* must be < high"),
    ("[params.ms]\ndist = 'normal'\nmean = 290.0\n", "normal needs mean and std"),
    ("[params.ms]\ndist = 'uniform'\nlow = -300.0\nhigh = -200.0\n", "variant 0 .*ms"),
])
def test_bad_specs(tmp_path, bad, match):
    p = tmp_path / "bad.toml"
    p.write_text("[sweep]\nsystems = ['passive']\ncases = [1]\nsamples = 3\n" + bad)
    with pytest.raises(SpecError, match=match):
        run_sweep(p, tmp_path / "out", scheduler="inprocess")
    assert not (tmp_path / "out").exists()  # nothing started


def test_zero_samples_and_cli_exit_code(tmp_path):
    p = tmp_path / "zero.toml"
    p.write_text("[sweep]\nsystems = ['passive']\ncases = [1]\nsamples = 0\n")
    with pytest.raises(SpecError, match="samples is 0"):
        load_spec(p)
    r = CliRunner().invoke(app, ["sweep", str(p), "--out", str(tmp_path / "o"),
                                 "--scheduler", "inprocess"])
    assert r.exit_code == 2 and "samples is 0" in r.output
    assert "Traceback" not in r.output


def test_figure_axes_named_with_units(reference):
    from suspensionlab.figures import plt
    from suspensionlab.studies.sweep import sweep_figures

    _, df = reference
    figs = sweep_figures(df, ["Cs", "Ku", "ms"])
    try:
        assert figs["scatter_ms"].axes[0].get_xlabel() == "ms, sprung (body) mass (kg)"
        assert figs["scatter_Ku"].axes[0].get_xlabel() == "Ku, plant valve gain (m^2/mA)"
        assert figs["scatter_Cs"].axes[0].get_xlabel() == "Cs, suspension damping (N s/m)"
        assert figs["hist_compensation_pct"].axes[0].get_xlabel().endswith("(%)")
        assert figs["hist_liftoff_intervals_s"].axes[0].get_xlabel().endswith("(s)")
    finally:
        for f in figs.values():
            plt.close(f)


def test_liftoff_histogram_shows_only_runs_with_liftoff(reference):
    """100 runs without liftoff used to be a spike at 0 in a -0.5..0.5 s histogram."""
    from suspensionlab.figures import plt
    from suspensionlab.studies.sweep import sweep_figures

    _, df = reference
    df = df.copy()
    lift = [0.0] * (len(df) - 4) + [0.004, 0.01, 0.02, 0.03]
    df["liftoff_intervals_s"] = lift
    figs = sweep_figures(df, [])
    try:
        ax = figs["hist_liftoff_intervals_s"].axes[0]
        assert sum(p.get_height() for p in ax.patches) == 4  # only the runs with liftoff
        assert ax.get_xlim()[0] == 0.0 and ax.get_xlim()[1] == pytest.approx(0.03)
        assert f"{len(df) - 4} of {len(df)} finished runs had none" in ax.get_title()
    finally:
        for f in figs.values():
            plt.close(f)


def test_sweep_usage_line_names_spec():
    r = CliRunner().invoke(app, ["sweep", "--help"])
    assert r.exit_code == 0
    usage = next(line for line in r.output.splitlines() if "Usage:" in line)
    assert usage.split()[-1] == "SPEC" and "{" not in usage


def test_scheduler_address(tmp_path):
    """--scheduler ADDRESS: connected to, used, and the connection closed afterwards."""
    from suspensionlab.infra.cluster import local_cluster

    spec = tmp_path / "small.toml"
    spec.write_text("[sweep]\nsystems = ['passive']\ncases = [1]\nsamples = 4\nchunk_size = 2\n"
                    "t_end = 1.0\n[params.ms]\ndist = 'uniform'\nlow = 250.0\nhigh = 330.0\n")
    with local_cluster(1) as cluster:
        run_sweep(spec, tmp_path / "dask", scheduler=cluster.scheduler_address)
        assert len(cluster.scheduler.clients) <= 1  # only the cluster's own, if any
    run_sweep(spec, tmp_path / "here", scheduler="inprocess")
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "dask" / "runs.parquet"),
                                  pd.read_parquet(tmp_path / "here" / "runs.parquet"),
                                  check_exact=True)


def test_example_spec_is_valid():
    from pathlib import Path

    from suspensionlab.studies.sweep import make_plan

    spec, _ = load_spec(Path(__file__).parents[1] / "examples" / "sweep.toml")
    plan = make_plan(spec)
    assert plan.n_runs == 600 and len(plan.chunks) == 24
