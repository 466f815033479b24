"""The warp-free full-car NAC ``nac_modal`` (vehicle/modal.py, docs/robust.md): its targets
are split into heave, pitch and roll, so their warp stays at rest on a one-sided input while
the per-corner NAC's warps."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from suspensionlab import presets, simulate
from suspensionlab.controllers import register
from suspensionlab.vehicle.fullcar import FC_DIST, FC_X, FC_Y, N_FC_P, distribution
from suspensionlab.vehicle.modal import MODAL_NAC, projection, warp, warp_vector
from suspensionlab.vehicle.params import CORNERS, FullCarParams
from suspensionlab.vehicle.road4 import full_road
from suspensionlab.vehicle.simulate import SYSTEM_NAMES, get_full_system

POTHOLE = "pothole:0.04x1.0@15:t0=0.1:wheels=left"


def _corner(r, name):
    return np.stack([r[f"{name}_{w}"] for w in CORNERS], -1)


@pytest.fixture(scope="module")
def runs():
    prm = presets.load("hardware-1kHz")  # slow modes: a short run of seconds
    fc = FullCarParams().replace(**{w: prm for w in CORNERS})
    rd = full_road(POTHOLE, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return fc, {s: simulate(s, vehicle="full", road=rd, t_end=1.0, params=fc)
                    for s in (MODAL_NAC, "nac")}


def test_warp_of_the_targets_stays_at_rest_on_a_one_sided_pothole(runs):
    """Tolerance: round-off. The targets' rates are projected on the rigid-body subspace
    (eq. M1), so their warp is a sum of products of O(1) numbers with rounding 1e-16 over a
    few hundred steps: 1e-12 of the targets' size is a thousand times that, while a warp
    that had leaked in would be of the order of the targets themselves (the per-corner NAC's
    is 43 % of its targets and 18 % of its tracking errors here)."""
    fc, r = runs
    pos = fc.positions
    for name in ("xf", "z1"):  # the targets and the tracking errors of step 1 (eq. 26)
        m = _corner(r[MODAL_NAC], name)
        assert np.abs(m).max() > 1e-3  # the pothole moved them (m)
        assert np.abs(warp(m, pos)).max() <= 1e-12 * np.abs(m).max()
        c = _corner(r["nac"], name)
        assert np.abs(warp(c, pos)).max() >= 0.1 * np.abs(c).max()


def test_modal_split_keeps_heave_pitch_roll_of_the_targets(runs):
    """Away from warp nothing is lost: the modal NAC still follows the wheels (its targets
    are of the per-corner NAC's size) and its body moves as much."""
    fc, r = runs
    a, b = _corner(r[MODAL_NAC], "xf"), _corner(r["nac"], "xf")
    assert 0.5 < np.abs(a).max() / np.abs(b).max() < 2.0
    assert np.isfinite(r[MODAL_NAC]["heave"]).all()


def test_projection_is_the_rigid_body_projector():
    """The compiled P[i, j] (from the header's D and positions) against NumPy's
    J pinv(J); w spans its null space."""
    assert get_full_system(MODAL_NAC).pack(FullCarParams()).shape == (N_FC_P,)
    for positions in (FullCarParams().positions,
                      ((1.1, 0.78), (1.1, -0.78), (-1.5, 0.745), (-1.5, -0.745))):
        p = np.zeros(N_FC_P)
        p[FC_X:FC_X + 4] = [x for x, _ in positions]
        p[FC_Y:FC_Y + 4] = [y for _, y in positions]
        p[FC_DIST:FC_DIST + 12] = distribution(positions).ravel()
        P = np.array([[projection(p, i, j) for j in range(4)] for i in range(4)])
        J = np.array([[1.0, -x, y] for x, y in positions])
        assert np.allclose(P, J @ np.linalg.pinv(J), atol=1e-12)
        assert np.allclose(P @ P, P, atol=1e-12) and np.allclose(P, P.T, atol=1e-12)
    w = warp_vector(positions)
    assert np.allclose(J.T @ w, 0.0, atol=1e-12) and np.allclose(P @ w, 0.0, atol=1e-12)
    assert w[0] > 0 and np.linalg.norm(w) == pytest.approx(1.0)


def test_modal_nac_is_a_full_car_system_and_its_name_is_taken():
    assert MODAL_NAC in SYSTEM_NAMES
    with pytest.raises(ValueError, match="nac_modal"):
        register("nac_modal", law=None)
