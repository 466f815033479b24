"""The API a new user meets (issue 20, item 14): docstrings that list every system, a result
that plots itself, reprs that fit on a line, gym environments that name their observations."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402

from suspensionlab import simulate  # noqa: E402
from suspensionlab.controllers.registry import is_builtin  # noqa: E402
from suspensionlab.figures import plot_run, plt  # noqa: E402
from suspensionlab.road.profile import case, from_samples  # noqa: E402
from suspensionlab.sim.simulate import simulate_quarter  # noqa: E402
from suspensionlab.sim.systems import system_names  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_simulate_docstring_lists_every_system_and_where_to_look():
    for fn in (simulate, simulate_quarter):
        doc = fn.__doc__
        head = doc[doc.index("system : str"):doc.index("case : int")]
        # the package's own systems (a user's, registered by another test, cannot be listed)
        for name in (n for n in system_names() if n == "passive" or is_builtin(n)):
            assert name in head, f"{fn.__name__}'s docstring does not list {name!r}"
        assert "system_names" in head and "docs/controllers.md" in head


def test_readme_does_not_say_three_systems_only():
    text = (ROOT / "README.md").read_text()
    assert '"nac", "annc" or "passive"' not in text
    assert "system_names()" in text and "res.plot()" in text
    assert "first run compiles" in text


def test_a_wrong_system_type_names_the_real_choices():
    with pytest.raises(TypeError, match="lqr"):
        simulate(3)


@pytest.fixture(scope="module")
def run():
    return simulate("passive", case=2, t_end=1.0)


def test_result_plot_returns_a_figure_of_the_run(run):
    fig = run.plot()
    try:
        assert isinstance(fig, Figure)
        axes = fig.get_axes()
        assert len(axes) == 3 and axes[2].get_xlabel() == "time (s)"
        # the first panel is the run's own xs, in cm
        xs = next(ln for ln in axes[0].get_lines() if ln.get_label() == "sprung mass xs")
        assert np.allclose(xs.get_ydata(), run.xs * 100)
    finally:
        plt.close(fig)
    own = Figure()
    assert run.plot(own) is own and len(own.get_axes()) == 3


def test_plot_run_needs_no_path(run, tmp_path):
    fig = plot_run(run)
    assert isinstance(fig, Figure) and len(fig.get_axes()) == 3
    plt.close(fig)
    out = plot_run(run, tmp_path / "run.png")
    assert out == tmp_path / "run.png" and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_road_repr_shows_sizes_not_arrays():
    t = np.linspace(0.0, 100.0, 20_001)
    rd = from_samples(t, 0.01 * np.sin(t), name="long")
    r = repr(rd)
    assert len(r) < 200 and "20001 samples" in r and "array" not in r, r
    assert repr(case(2)).startswith("Road(name='case2', windows=2"), repr(case(2))


def test_full_car_result_repr_and_plot():
    res = simulate("passive", case=1, t_end=0.5, vehicle="full")
    r = repr(res)
    assert "status='ok'" in r and r.startswith("FullCarResult(system='passive'"), r
    assert res.status == "ok" and set(res.limit_cycles) == {"fl", "fr", "rl", "rr"}
    fig = res.plot()
    try:
        assert isinstance(fig, Figure) and len(fig.get_axes()) == 10
    finally:
        plt.close(fig)


def test_gym_docstrings_name_each_observation_with_its_unit():
    from suspensionlab.gym import FULL_OBSERVATIONS, OBSERVATIONS, FullCarEnv, QuarterCarEnv
    from suspensionlab.gym.full import GYROS

    units = {"ST": ", m (", "as": ", m/s^2 (", "au": ", m/s^2 (", "PL": ", Pa ("}
    qdoc = QuarterCarEnv.__doc__
    for i, name in enumerate(OBSERVATIONS):
        line = next(ln for ln in qdoc.splitlines() if f"``obs[{i}]`` {name}:" in ln)
        assert units[name] in line, line
    fdoc = " ".join(FullCarEnv.__doc__.split())
    for name in {n.rsplit("_", 1)[0] for n in FULL_OBSERVATIONS}:
        assert f"{name}_<corner>:" in fdoc
        assert units[name] in fdoc[fdoc.index(f"{name}_<corner>:"):]
    for k, name in enumerate(GYROS):
        assert f"``obs[{16 + k}]`` {name}:" in fdoc and "rad/s" in fdoc
    assert "float32[18]" in fdoc and "mA" in fdoc
