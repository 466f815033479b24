"""The arena: each baseline does what its definition says, on the same electrohydraulic plant;
the fairness rule holds; compare refuses bad leagues up front and reports failures as rows."""

import numpy as np
import pytest
from typer.testing import CliRunner

from suspensionlab import Params, compare, simulate
from suspensionlab.controllers import lqr
from suspensionlab.model.valve import RATED_CURRENT_MA
from suspensionlab.scoring.scores import SCORE_KEYS, scores
from suspensionlab.sim.analysis import jacobian
from suspensionlab.studies.compare.league import league, relative_to_passive
from suspensionlab.studies.compare.run import plan


@pytest.fixture(scope="module")
def sky1():
    return simulate("skyhook", case=1)


def test_skyhook_tracks_its_force_where_the_valve_is_not_saturated(sky1):
    r = sky1
    f_ref = -r.params.c_sky * r.vs  # the definition, from the state, not the law's output
    assert np.allclose(r.F_ref, f_ref)
    ok = (np.abs(r.PL) < 0.8 * r.params.Ps)
    err = r.F_act[ok] - f_ref[ok]
    assert np.sqrt(np.mean(err ** 2)) < 0.05 * np.sqrt(np.mean(f_ref[ok] ** 2))
    assert np.max(np.abs(err)) < 0.05 * np.max(np.abs(f_ref))


def test_groundhook_and_hybrid_references():
    g = simulate("groundhook", case=1, t_end=1.5)
    h = simulate("hybrid", case=1, t_end=1.5)
    prm = Params()
    assert np.allclose(g.F_ref, prm.c_gnd * g.vu)
    assert np.allclose(h.F_ref, -prm.c_sky * h.vs + prm.c_gnd * h.vu)
    assert g.params.c_sky == 0  # groundhook fixes the skyhook term at zero


def test_lqr_gain_is_python_controls():
    import control

    prm = Params()
    A, B, _ = lqr.linear_model(prm)
    Q, R = lqr.weights(prm)
    K, _, _ = control.lqr(A, B, 0.5 * (Q + Q.T), R, method="scipy")  # the pinned solver
    assert np.allclose(lqr.design(prm), np.ravel(K))
    # the design is stabilising
    assert np.all(np.linalg.eigvals(A - B @ np.atleast_2d(K)).real < 0)


def test_lqr_closed_loop_matches_its_design_model():
    """The simulator's linearised loop (compiled RHS, finite differences) has the
    eigenvalues of A - B K: same plant, same gains. Coulomb friction has no linearisation and
    is off here (the design model leaves it out), and the plant's valve gain is set to the
    nominal one the design uses (with Ku = 3.0e-6 the fast pole moves by the 0.8 % mismatch)."""
    prm = Params(Fc0=0.0, Fs0=0.0, Ku=3.025e-6)
    A, B, _ = lqr.linear_model(prm)
    K = lqr.design(prm)
    ev_design = np.sort_complex(np.linalg.eigvals(A - B @ K[None, :]))
    # the simulator's states (xs, vs, xu, vu, PL, Av) map to z = (xs - xu, vs, xu, vu, ...)
    # on a flat road; its Jacobian has one more zero-eigenvalue direction (common xs, xu)
    J = jacobian("lqr", prm)
    T = np.eye(6)
    T[0, 2] = -1.0  # z0 = xs - xu
    Jz = T @ J @ np.linalg.inv(T)
    # the tire deflection xu - xr is xu on a flat road: same A; compare the spectra
    ev_sim = np.sort_complex(np.linalg.eigvals(Jz))
    assert np.allclose(ev_sim, ev_design, rtol=1e-4)


def test_fairness_rule_rated_current_is_never_exceeded():
    df = compare(["skyhook", "lqr", "nac"], ["case2"], budgets="rated", workers=1)
    assert (df.status == "ok").all()
    assert np.all(df.u_peak_mA <= RATED_CURRENT_MA + 1e-9)
    ideal = simulate("nac", case=2)
    assert np.max(np.abs(ideal.u)) > RATED_CURRENT_MA  # the budget binds where it should


def test_scores_of_a_known_run(sky1):
    s = scores(sky1)
    assert set(s) == set(SCORE_KEYS)
    assert s["st_peak"] == pytest.approx(np.max(np.abs(sky1.ST)))
    assert s["u_peak_mA"] == pytest.approx(np.max(np.abs(sky1.u)))
    assert 0 <= s["travel_use"] < 1 and s["liftoff_time_s"] == 0
    p = scores(simulate("passive", case=2))
    assert p["liftoff_time_s"] > 0 and p["u_rms_mA"] == 0 and p["hydraulic_power_W"] == 0


@pytest.mark.parametrize("bad, match", [
    (dict(controllers="nac,warp"), "unknown controller 'warp'"),
    (dict(roads="case9"), "case9"),
    (dict(roads="iso:Z@20"), "iso:Z@20"),
    (dict(seeds=True), "seeds"),
    (dict(seeds=0), "seeds"),
    (dict(budgets="cheap"), "cheap"),
    (dict(controllers="nac,nac"), "twice"),
])
def test_plan_refuses_bad_leagues(bad, match):
    kw = dict(controllers="nac", roads="case1", seeds=1, budgets="ideal") | bad
    with pytest.raises(ValueError, match=match):
        plan(**kw)


def test_plan_runs_seeded_roads_per_seed_and_others_once():
    jobs = plan("passive,nac", "case1,iso:C@20:len=20", seeds=3, budgets="ideal,rated")
    assert len([j for j in jobs if j.road == "case1"]) == 4
    assert len([j for j in jobs if j.road.startswith("iso")]) == 12
    assert {j.seed for j in jobs if j.road.startswith("iso")} == {0, 1, 2}


def test_a_run_that_cannot_finish_is_a_row():
    df = compare(["passive", "nac"], ["case1"], budgets="ideal", params={"Vt": 135.4e-13},
                 workers=1)
    assert list(df.status) == ["ok", "refused"]
    assert "fastest mode" in df.detail.iloc[1] and np.isnan(df.aw_rms.iloc[1])


def test_league_and_relative_scores():
    df = compare(["passive", "skyhook"], ["iso:C@20:len=40"], seeds=2, budgets="ideal",
                 workers=1)
    lg = league(df)
    assert list(lg.runs) == [2, 2] and list(lg.finished) == [2, 2]
    assert (lg.aw_rms_sd > 0).all()  # two different roads
    rel = relative_to_passive(lg, "aw_rms")
    assert rel[0] == 1.0 and np.isfinite(rel[1])


def test_linear_tire_may_pull():
    uni = simulate("passive", case=2)
    lin = simulate("passive", case=2, params={"tire_contact": "linear"})
    assert uni.F_contact.min() == 0.0 and lin.F_contact.min() < 0.0
    assert lin.metrics["liftoff_intervals"]  # Rh > 1 still read as liftoff
    r1 = simulate("passive", case=1, params={"tire_contact": "linear"})
    r0 = simulate("passive", case=1)
    assert np.array_equal(r1.xs, r0.xs)  # no liftoff on Case 1: both readings agree


def test_cli_compare(tmp_path):
    from suspensionlab.apps.cli import app

    run = CliRunner().invoke
    r = run(app, ["compare", "--controllers", "passive,skyhook", "--roads", "case1",
                  "--budgets", "ideal", "--workers", "1", "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    for f in ("league.md", "league.html", "league.csv", "runs.csv",
              "figures/relative_ideal.png", "figures/comfort_vs_holding.svg"):
        assert (tmp_path / "o" / f).is_file(), f
    bad = run(app, ["compare", "--controllers", "nac,warp", "--roads", "case1"])
    assert bad.exit_code == 2 and "warp" in bad.output and "Traceback" not in bad.output
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.txt").write_text("x")
    busy = run(app, ["compare", "--controllers", "passive", "--roads", "case1", "--out",
                     str(tmp_path / "mine")])
    assert busy.exit_code == 2 and (tmp_path / "mine" / "thesis.txt").read_text() == "x"


def test_a_run_shorter_than_the_mtvv_window_still_scores():
    """MTVV needs a 1-s running window: a shorter record gets NaN there, the rest scores."""
    r = simulate("passive", case=1, t_end=0.8)
    s = scores(r)
    assert np.isnan(s["mtvv"]) and s["aw_rms"] > 0 and np.isfinite(s["vdv"])


def test_a_league_of_passive_alone_is_written_without_relative_figures(tmp_path):
    from suspensionlab.studies.compare.league import write_league

    df = compare(["passive"], ["case1"])
    write_league(df, tmp_path / "lg")
    names = {p.name for p in (tmp_path / "lg").rglob("*")}
    assert "league.md" in names and not any(n.startswith("relative_") for n in names)
