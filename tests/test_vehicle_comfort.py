"""ISO 2631-1 on the full car, its arena scores and ``compare --vehicle full``
(suspensionlab.vehicle.comfort, suspensionlab.studies.compare.full)."""

import math
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

from suspensionlab import simulate
from suspensionlab.apps.cli import app
from suspensionlab.scoring import comfort
from suspensionlab.scoring.scores import SCORE_KEYS, scores
from suspensionlab.studies.compare.league import league
from suspensionlab.studies.compare.run import compare, plan
from suspensionlab.vehicle.comfort import (
    FULL_SCORE_KEYS,
    K_FACTORS,
    seat_acceleration,
    vehicle_comfort,
    vehicle_scores,
    vibration_total_value,
)
from suspensionlab.vehicle.params import CORNERS, FullCarParams
from suspensionlab.vehicle.road4 import full_road, split_wheels

POTHOLE = "pothole:0.04x1.0@15:t0=0.1"


@pytest.fixture(scope="module")
def one_sided():
    """Passive car, a 4 cm pothole under the left front wheel (1.5 s)."""
    return simulate("passive", vehicle="full", road=full_road(POTHOLE + ":wheels=fl", 0),
                    t_end=1.5)


def test_seat_point_is_the_rigid_body_point(one_sided):
    """The seat acceleration is d2/dt2 of z - x theta + y phi (eq. V1), and at a corner's
    position it is that corner's body-point acceleration, computed in the compiled model."""
    r = one_sided
    fc = r.params
    for i, w in enumerate(CORNERS):
        x, y = fc.positions[i]
        np.testing.assert_allclose(seat_acceleration(r, x, y), r[f"as_{w}"], rtol=0,
                                   atol=1e-9 * np.max(np.abs(r[f"as_{w}"])))
    z = r["heave"] - 0.2 * r["pitch"] + 0.37 * r["roll"]
    fd = np.gradient(np.gradient(z, r.t), r.t)
    a = seat_acceleration(r)
    assert np.max(np.abs(fd - a)[50:-50]) < 0.05 * np.max(np.abs(a))
    # the seat on the left, the pothole on the left: roll adds to the seat's motion
    assert np.sqrt(np.mean(a ** 2)) > np.sqrt(np.mean(r["heave_acc"] ** 2))


def test_vibration_total_value_uses_the_standard_factors():
    """ISO 2631-1 clause 8.2.2 (seat surface): z 1, roll 0.63 m/rad, pitch 0.40 m/rad,
    combined by the root-sum-of-squares of formula (9)."""
    assert (K_FACTORS["z"], K_FACTORS["rx"], K_FACTORS["ry"], K_FACTORS["rz"]) == \
        (1.0, 0.63, 0.40, 0.20)
    assert vibration_total_value({"rx": 1.0}) == pytest.approx(0.63)
    assert vibration_total_value({"ry": 1.0}) == pytest.approx(0.40)
    assert vibration_total_value({"z": 0.3, "rx": 0.5, "ry": 0.5}) == pytest.approx(
        math.sqrt(0.09 + 0.315 ** 2 + 0.2 ** 2), rel=1e-12)
    with pytest.raises(ValueError, match="axis"):
        vibration_total_value({"pitch": 1.0})


def test_rotational_we_on_pure_roll_and_pitch():
    """A pure 1 Hz roll (pitch) acceleration: We-weighted r.m.s. = |We(1 Hz)| A / sqrt 2
    after the filter settles, no vertical motion at a seat on the centre line (on the roll
    axis), and a_v = 0.63 (0.40) x a_w."""
    fs, n = 1000.0, 40_000
    t = np.arange(n) / fs
    s = np.sin(2 * np.pi * t)
    zero = np.zeros(n)
    gain = abs(complex(comfort.weighting("We", 1.0)))
    for axis, key, k in (("roll_acc", "aw_roll", 0.63), ("pitch_acc", "aw_pitch", 0.40)):
        rec = {"t": t, "heave_acc": zero, "pitch_acc": zero, "roll_acc": zero, axis: 2.0 * s}
        c = vehicle_comfort(rec, x=0.0 if axis == "pitch_acc" else 0.5, y=0.0)
        tail = comfort.weight(rec[axis], fs, "We")[10_000:]
        assert np.sqrt(np.mean(tail ** 2)) == pytest.approx(gain * 2.0 / math.sqrt(2),
                                                            rel=2e-3)
        other = "aw_pitch" if key == "aw_roll" else "aw_roll"
        assert c[other] == 0.0
        if axis == "roll_acc":
            assert c["aw_rms"] == 0.0  # y = 0: the roll axis
            assert c["vtv"] == pytest.approx(k * c[key], rel=1e-12)
        else:
            assert c["vtv"] == pytest.approx(k * c[key], rel=1e-12)


def test_in_phase_car_scores_equal_the_quarter_car():
    """Heave-only input on the default car: every corner is the paper's quarter car, so the
    seat comfort, tire load, travel and current equal the quarter car's scores, and the
    rotational terms vanish."""
    rq = simulate("skyhook", case=2, t_end=1.5)
    rf = simulate("skyhook", vehicle="full", case=2, t_end=1.5)
    q, f = scores(rq), vehicle_scores(rf)
    assert set(FULL_SCORE_KEYS) == set(f)
    for k in ("aw_rms", "vdv", "mtvv", "tire_load_rms", "st_peak", "travel_use", "u_peak_mA",
              "liftoff_time_s"):
        assert f[k] == pytest.approx(q[k], rel=1e-5, abs=1e-9), k
        for w in CORNERS:
            if f"{k}_{w}" in f:
                assert f[f"{k}_{w}"] == pytest.approx(q[k], rel=1e-5, abs=1e-9), (k, w)
    assert f["hydraulic_power_W"] == pytest.approx(4 * q["hydraulic_power_W"], rel=1e-5)
    assert f["aw_roll"] < 1e-9 and f["aw_pitch"] < 1e-9
    assert f["vtv"] == pytest.approx(f["aw_rms"], rel=1e-9)


def test_one_sided_pothole_per_wheel(one_sided):
    """Only the wheel in the pothole leaves the road; the mirror pothole (fr) swaps the left
    and right wheels' scores and gives the same roll magnitude."""
    f = vehicle_scores(one_sided)
    assert f["liftoff_wheels"] == 1
    assert f["tire_load_min_fl"] == 0.0 and f["liftoff_time_s_fl"] > 0
    assert all(f[f"tire_load_min_{w}"] > 0.3 for w in ("fr", "rl", "rr"))
    assert f["roll_peak"] > 1e-3 and f["pitch_peak"] > 1e-4 and f["aw_roll"] > 0
    assert f["tire_load_rms"] == max(f[f"tire_load_rms_{w}"] for w in CORNERS)
    m = vehicle_scores(simulate("passive", vehicle="full",
                                road=full_road(POTHOLE + ":wheels=fr", 0), t_end=1.5))
    for k in ("tire_load_rms", "st_peak", "liftoff_time_s"):
        assert m[f"{k}_fr"] == pytest.approx(f[f"{k}_fl"], rel=1e-7)
        assert m[f"{k}_rl"] == pytest.approx(f[f"{k}_rr"], rel=1e-7, abs=1e-12)
    assert m["roll_peak"] == pytest.approx(f["roll_peak"], rel=1e-7)
    assert m["aw_roll"] == pytest.approx(f["aw_roll"], rel=1e-7)


def test_bad_seat_point_is_refused(one_sided):
    with pytest.raises(ValueError, match="seat x"):
        vehicle_scores(one_sided, x=True)
    with pytest.raises(ValueError, match="seat y"):
        vehicle_comfort(one_sided, y=20.0)


def test_full_car_road_specs():
    assert split_wheels("pothole:0.04x1.0@15:side=left") == ("pothole:0.04x1.0@15", "left")
    r4 = full_road("pothole:0.04x1.0@15:wheels=fl+rr", 0)
    assert [r.name for r in r4.roads][1:3] == ["flat", "flat"]
    for bad, msg in (("pothole:0.04x1.0@15:wheels=xx", "wheels"),
                     ("pothole:0.04x1.0@15:side=front", "side"),
                     ("pothole:0.04x1.0@15:wheels=fl:t0=1", "last option"),
                     ("iso:C@20:wheels=fl", "ISO 8608")):
        with pytest.raises(ValueError, match=msg):
            plan("passive", bad, vehicle="full")
    with pytest.raises(ValueError, match="vehicle"):
        plan("passive", "case1", vehicle="half")
    with pytest.raises(ValueError, match="unknown controller"):
        plan("skyhook_modal", "case1")  # a full-car system only
    jobs = plan("passive,skyhook_modal", "case1:wheels=left", budgets="ideal", vehicle="full")
    assert [(j.controller, j.road, j.vehicle) for j in jobs] == [
        ("passive", "case1:wheels=left", "full"), ("skyhook_modal", "case1:wheels=left", "full")]


def test_compare_full_car_iso_and_one_sided_pothole():
    """The issue's "done when": passive, skyhook and the NAC on an ISO road and on a
    one-sided pothole; a NAC that goes into the warp oscillation is a row with its status."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        df = compare(["passive", "skyhook", "nac"], ["iso:C@20:len=10",
                                                     POTHOLE + ":wheels=fl"],
                     budgets="ideal", t_end=0.6, workers=1, vehicle="full")
    assert len(df) == 6 and set(df.vehicle) == {"full"}
    assert set(SCORE_KEYS) <= set(df.columns)
    ok = df[df.controller != "nac"]
    assert (ok.status == "ok").all() and ok.aw_rms.notna().all() and ok.vtv.notna().all()
    nac = df[df.controller == "nac"]
    assert set(nac.status) <= {"ok", "diverged"}
    bad = nac[nac.status != "ok"]
    assert bad.aw_rms.isna().all() and bad.detail.str.contains("too many steps").all()
    pot = df[df.road.str.startswith("pothole")].set_index("controller")
    assert pot.loc["passive", "liftoff_time_s_fl"] > 0 and pot.loc["passive", "roll_peak"] > 0
    lg = league(df)
    assert list(lg.finished[lg.controller == "passive"]) == [1, 1]


def test_cli_compare_vehicle_full(tmp_path):
    runner = CliRunner()
    out = tmp_path / "league"
    r = runner.invoke(app, ["compare", "--vehicle", "full", "--controllers", "passive,skyhook",
                            "--roads", "pothole:0.01x1.0@15:t0=0.1:wheels=fl", "--budgets",
                            "ideal", "--workers", "1", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "--vehicle full" in r.output
    for f in ("runs.csv", "league.csv", "league.md", "figures/relative_ideal.png"):
        assert (out / f).is_file(), f
    assert "driver's seat" in (out / "league.md").read_text()
    r = runner.invoke(app, ["compare", "--vehicle", "bus"])
    assert r.exit_code == 2 and "--vehicle" in r.output
    r = runner.invoke(app, ["compare", "--vehicle", "full", "--roads", "case1:wheels=nose"])
    assert r.exit_code == 2 and "wheels" in r.output


def test_rated_budget_limits_every_corner():
    """The rated budget limits every corner's current: the NAC on the one-sided pothole
    saturates at rated_current_mA at all four corners (unlimited, it diverges)."""
    from suspensionlab.studies.compare.full import run_full_job
    from suspensionlab.studies.compare.run import Job, rated_current_mA

    row = run_full_job(Job("nac", POTHOLE + ":wheels=fl", 0, "rated", 0.6, "full"),
                       FullCarParams())
    assert row["status"] == "ok"
    u = rated_current_mA(FullCarParams().fl)
    for w in CORNERS:
        assert 0.9 * u < row[f"u_peak_mA_{w}"] <= u + 1e-9
