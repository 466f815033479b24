"""The MPC on the full car and its wheelbase preview (``mpc_wheelbase``, vehicle/wheelbase.py,
docs/predictive.md "The full car: wheelbase preview")."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab import simulate
from suspensionlab.model.layout import PV_MAX
from suspensionlab.model.valve import rated_current_mA
from suspensionlab.road.events import pothole
from suspensionlab.vehicle.comfort import vehicle_comfort
from suspensionlab.vehicle.fullcar import FC_DELAY, FC_STRIDE, N_PC
from suspensionlab.vehicle.modal import warp
from suspensionlab.vehicle.params import CORNERS, FullCarParams
from suspensionlab.vehicle.road4 import Road4, case4, full_road, iso, on_wheels, rear_delay
from suspensionlab.vehicle.simulate import SYSTEM_NAMES, get_full_system
from suspensionlab.vehicle.wheelbase import MPC_WHEELBASE, fill_window, preview_samples

# deep and long enough that the passive car's left wheels leave the road
POTHOLE = "pothole:0.05x2.0@15:t0=0.1:wheels=left"
ISO = "iso:C@20:len=60"


def _rated() -> FullCarParams:
    base = FullCarParams()
    u = rated_current_mA(base.fl)
    return base.replace(**{w: {"u_max_mA": u} for w in CORNERS})


@pytest.fixture(scope="module")
def pothole_runs():
    rd = full_road(POTHOLE, 0)
    fc = _rated()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return rd, {s: simulate(s, vehicle="full", road=rd, t_end=1.2,
                                params=FullCarParams() if s == "passive" else fc)
                    for s in ("passive", "mpc", MPC_WHEELBASE, "nac", "nac_modal")}


@pytest.fixture(scope="module")
def iso_runs():
    rd = full_road(ISO, 0)
    fc = _rated()
    return rd, {s: simulate(s, vehicle="full", road=rd, t_end=3.0, params=fc)
                for s in ("mpc", MPC_WHEELBASE)}


@settings(max_examples=25, deadline=None)
@given(speed=st.floats(4.0, 40.0), t=st.floats(0.0, 1.5), rate=st.sampled_from([500.0, 1e3]))
def test_rear_window_is_the_rear_road_ahead(speed, t, rate):
    """Eq. W1 read from the front road equals the rear road's own velocity over the next n
    samples, the rear road built independently by road4.delayed (raised-cosine windows turned
    into shifted sine rows). Tolerance 1e-9 m/s: the two heights agree to round-off (1e-17 m)
    and are divided by T = 1 ms; a window off by one sample would be off by the pothole's
    slope change over a millisecond, 1e-3 m/s and more."""
    rd = on_wheels(pothole(0.05, 2.0, speed, t0=0.1), "left", speed=speed)
    tau = rear_delay(FullCarParams().wheelbase, speed)
    out = np.zeros(PV_MAX)
    n = fill_window(t, tau, rate, rd.roads[0].arrays, out)
    assert n == min(math.floor(tau * rate + 1e-9), PV_MAX)
    T = 1.0 / rate
    ts = t + T * np.arange(n + 1)
    h, _ = rd["rl"](ts)
    assert np.abs(out[:n] - np.diff(h) / T).max(initial=0.0) <= 1e-9


def test_rear_window_is_causal():
    """Every front-road time the window reads is at most t: a front road changed after t
    leaves the window unchanged (road4's delayed road says nothing about causality)."""
    a = pothole(0.05, 2.0, 15.0, t0=0.1)
    b = pothole(0.05, 2.0, 15.0, t0=0.1 + 1e-3)  # differs from t = 0.1 on
    tau = rear_delay(2.6, 15.0)
    wa, wb = np.zeros(PV_MAX), np.zeros(PV_MAX)
    fill_window(0.1, tau, 1e3, a.arrays, wa)
    fill_window(0.1, tau, 1e3, b.arrays, wb)
    assert np.array_equal(wa, wb)
    fill_window(0.1 + 2e-3, tau, 1e3, a.arrays, wa)
    fill_window(0.1 + 2e-3, tau, 1e3, b.arrays, wb)
    assert not np.array_equal(wa, wb)


def test_preview_in_the_run_is_the_rear_road_delayed(iso_runs):
    """In the simulation, the rear corners' first previewed velocity is the rear road's
    (h(t + T) - h(t)) / T at every output time (1e-9 m/s, as above); the window is
    floor(tau / T) samples; the front corners have none."""
    rd, r = iso_runs
    res = r[MPC_WHEELBASE]
    tau = rear_delay(res.params.wheelbase, rd.speed_mps)
    for w in ("rl", "rr"):
        assert np.all(res[f"preview_n_{w}"] == preview_samples(tau, 1e3))
        h0, _ = rd[w](res.t)
        h1, _ = rd[w](res.t + 1e-3)
        ref = (h1 - h0) / 1e-3
        assert np.abs(ref).max() > 0.05  # the road moves, m/s
        assert np.abs(res[f"preview_w0_{w}"] - ref).max() <= 1e-9
    for w in ("fl", "fr"):
        assert np.all(res[f"preview_n_{w}"] == 0) and np.all(res[f"preview_w0_{w}"] == 0)


def test_constraints_on_a_one_sided_pothole(pothole_runs):
    """The passive car's left wheels leave the road in the pothole; the MPC, with and without
    wheelbase preview, keeps every wheel on it with travel inside ST_C..ST_E, and DAQP
    solves every QP."""
    _, r = pothole_runs
    prm = FullCarParams().fl
    assert min(r["passive"][f"F_contact_{w}"].min() for w in ("fl", "rl")) <= 0.0
    for s in ("mpc", MPC_WHEELBASE):
        for w in CORNERS:
            st_ = r[s][f"ST_{w}"]
            assert prm.ST_C < st_.min() and st_.max() < prm.ST_E, (s, w)
            assert r[s][f"F_contact_{w}"].min() > 0.0, (s, w)
            assert np.isin(r[s][f"mpc_flag_{w}"], (1.0, 2.0)).all(), (s, w)


def test_wheelbase_preview_helps_the_rear_on_a_pothole(pothole_runs):
    """Measured (docs/predictive.md): with the preview the rear-left peak extension falls by
    17 % and its least tire load rises from 0.02 W to 0.10 W; the front-left corner, which
    has no preview, stays within 2 %."""
    _, r = pothole_runs
    a, b = r["mpc"], r[MPC_WHEELBASE]
    assert b["ST_rl"].max() < 0.9 * a["ST_rl"].max()
    assert b["F_contact_rl"].min() > 2.0 * a["F_contact_rl"].min()
    assert abs(b["ST_fl"].max() / a["ST_fl"].max() - 1.0) < 0.02


def test_wheelbase_preview_helps_the_rear_on_an_iso_road(iso_runs):
    """ISO C at 20 m/s with isotropic left/right tracks: the Wk r.m.s. of the body's vertical
    acceleration above the rear wheels falls by more than 3 % with the preview (measured:
    docs/predictive.md), and the front's changes less than the rear's."""
    _, r = iso_runs
    fc = r["mpc"].params

    def wk(res, x, y):
        return vehicle_comfort(res, x=x, y=y)["aw_rms"]

    for y in (fc.track_r / 2, -fc.track_r / 2):
        rear = wk(r[MPC_WHEELBASE], -fc.b, y) / wk(r["mpc"], -fc.b, y)
        front = wk(r[MPC_WHEELBASE], fc.a, y) / wk(r["mpc"], fc.a, y)
        assert rear < 0.97
        assert abs(front - 1.0) < abs(rear - 1.0)


def test_warp_on_a_one_sided_pothole(pothole_runs):
    """The decentralised MPC has no target to fight for: its corners' forces have a warp
    component only while the wheels warp, so after the pothole has left the rear wheels the
    warp force dies out (below 5 % of its peak within 0.5 s)."""
    rd, r = pothole_runs
    res = r["mpc"]
    fc = res.params
    f = warp(np.stack([res[f"PL_{w}"] * fc.fl.Ap for w in CORNERS], -1), fc.positions)
    t_out = 0.1 + 2.0 / 15.0 + rear_delay(fc.wheelbase, 15.0)  # the rear wheels out, s
    assert np.abs(f).max() > 100.0  # N: the one-sided input warps the forces
    assert np.abs(f[res.t > t_out + 0.5]).max() < 0.05 * np.abs(f).max()


def test_warp_force_against_the_nacs(pothole_runs):
    """The warp force r.m.s. (w . Ap PL over the record, N) on the one-sided pothole: the
    per-corner NAC's targets warp and its corners fight (vehicle/modal.py), the warp-free
    NAC removes the fight from its targets but not from its feedback; the MPC, with no
    targets, has the least (measured: 2629, 1000, 173 N; docs/vehicle.md)."""
    _, r = pothole_runs

    def warp_force(res):
        fc = res.params
        f = warp(np.stack([res[f"PL_{w}"] * fc.fl.Ap for w in CORNERS], -1), fc.positions)
        return float(np.sqrt(np.mean(f ** 2)))

    nac, modal, mpc = (warp_force(r[s]) for s in ("nac", "nac_modal", "mpc"))
    assert mpc < 0.5 * modal and modal < 0.5 * nac
    assert warp_force(r[MPC_WHEELBASE]) < 0.5 * modal


def test_the_lab_and_the_gym_refuse_the_wheelbase_preview_in_one_line():
    """The lab's full car runs one road in phase under the four wheels, the gym's corners see
    their own sensors only: neither has what the wheelbase preview needs."""
    from suspensionlab.apps.lab import core
    from suspensionlab.gym.full import FullCarEnv, FullCarPolicy

    setup, err = core.validate({"vehicle": "full", "road": "pothole:0.04x1.0@15",
                                "t_end": "0.2", "ctrl": MPC_WHEELBASE})
    assert err == {}
    res, sc, status = core.RunCache().get(setup, MPC_WHEELBASE)
    assert res is None and "\n" not in status
    assert "needs rear wheels that follow the front ones" in status
    with pytest.raises(ValueError, match="front wheels' road"):
        FullCarPolicy(MPC_WHEELBASE, FullCarEnv(road="iso:C@20:len=20"))


def test_reachable_as_every_full_car_system():
    assert MPC_WHEELBASE in SYSTEM_NAMES and "mpc" in SYSTEM_NAMES
    sysm = get_full_system(MPC_WHEELBASE)
    p = sysm.pack(FullCarParams(), full_road(ISO, 0))
    assert p[FC_STRIDE] > N_PC  # the design's arrays: a longer slot per corner
    assert p[FC_DELAY] == pytest.approx(2.6 / 20.0, rel=1e-15)
    assert get_full_system("nac").pack(FullCarParams())[FC_STRIDE] == N_PC


def test_a_road_without_speed_is_refused():
    with pytest.raises(ValueError, match="needs rear wheels that follow the front ones"):
        simulate(MPC_WHEELBASE, vehicle="full", case=1, t_end=0.1)
    with pytest.raises(ValueError, match="needs rear wheels that follow the front ones"):
        simulate(MPC_WHEELBASE, vehicle="full", road=case4(1, "left"), t_end=0.1)


@pytest.mark.parametrize("wheels", ["front", "rear", "fl", "rl", "fr"])
def test_a_road_whose_rear_wheels_do_not_follow_the_front_is_refused(wheels):
    """Under the front wheels only the rear roads stay flat: a preview of the front road
    would be a phantom pothole (it moved the rear-left corner 8.9 mm on a flat road); under
    the rear wheels only the preview would be empty. Both are refused, before any work."""
    rd = full_road(f"pothole:0.05x2.0@15:t0=0.1:wheels={wheels}", 0)
    assert rd.speed_mps == 15.0 and rd.rear_delay_s is None
    with pytest.raises(ValueError, match="needs rear wheels that follow the front ones"):
        get_full_system(MPC_WHEELBASE).pack(FullCarParams(), rd)
    for ok in ("left", "right", "all"):
        assert full_road(f"pothole:0.05x2.0@15:wheels={ok}", 0).rear_delay_s == \
            pytest.approx(2.6 / 15.0, rel=1e-15)


def test_the_preview_delay_is_the_cars_own_wheelbase():
    """A road built for another wheelbase is refused (the preview would read the wrong
    stretch: 1.9 m/s off for a 3.2 m car on a 2.6 m road); built for the car, it is used."""
    fc = FullCarParams().replace(a=1.6, b=1.6)
    sysm = get_full_system(MPC_WHEELBASE)
    with pytest.raises(ValueError, match="build the road with wheelbase=3.2"):
        sysm.pack(fc, on_wheels(pothole(0.05, 2.0, 15.0), "left", speed=15.0))
    p = sysm.pack(fc, on_wheels(pothole(0.05, 2.0, 15.0), "left", speed=15.0, wheelbase=3.2))
    assert p[FC_DELAY] == pytest.approx(3.2 / 15.0, rel=1e-15)


def test_a_rear_delay_without_a_speed_is_refused():
    with pytest.raises(ValueError, match="rear_delay_s needs speed_mps"):
        Road4("x", case4(1).roads, "", None, 0.17)
    slow = on_wheels(pothole(0.05, 2.0, 15.0), "all", speed=0.002)  # 1300 s to the rear
    assert slow.rear_delay_s == pytest.approx(1300.0)


def test_its_name_is_taken():
    from suspensionlab.controllers import register

    with pytest.raises(ValueError, match="mpc_wheelbase"):
        register(MPC_WHEELBASE, law=None)


def test_road_speed_is_carried_and_checked():
    assert iso("C", 20.0, 20.0).speed_mps == 20.0
    assert full_road("pothole:0.04x1.0@15:wheels=left", 0).speed_mps == 15.0
    assert case4(1, "left").speed_mps is None
    with pytest.raises(ValueError, match="speed_mps"):
        Road4("x", case4(1).roads, "", -1.0)
