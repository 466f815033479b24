"""The full car (suspensionlab.vehicle): verification against the quarter car, an independent
linear model and energy, statics, roads under the wheels, and the per-corner controllers."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from suspensionlab import simulate
from suspensionlab.controllers import CONTROLLERS
from suspensionlab.model.params import ParameterError, Params
from suspensionlab.road import Road, bump_window, case, flat
from suspensionlab.vehicle import road4
from suspensionlab.vehicle.params import CORNERS, FullCarParams
from suspensionlab.vehicle.simulate import get_full_system

# a car whose body modes do not decouple: unequal axle loads, dynamic index != 1, unequal
# tracks, different front and rear corners
_FRONT = Params(ms=320.0, mu=45.0, Ks=21000.0, Kt=200000.0)
_REAR = Params(ms=260.0, mu=40.0, Ks=17000.0, Kt=180000.0, Cs=800.0)
_L = 2.7
_A = _L * 520.0 / 1160.0
COUPLED = FullCarParams(fl=_FRONT, fr=_FRONT, rl=_REAR, rr=_REAR, a=_A, b=_L - _A,
                        track_f=1.55, track_r=1.48, Iyy=1700.0, Ixx=480.0)


def _undamped(fc: FullCarParams) -> FullCarParams:
    return fc.replace(**{w: {"Cs": 0.0, "Ct": 0.0, "tire_contact": "linear"}
                         for w in CORNERS})


def _jacobian(system: str, fc: FullCarParams) -> np.ndarray:
    """d(dx/dt)/dx of the compiled full car at rest (central differences)."""
    s = get_full_system(system)
    p = s.pack(fc)
    road = road4.in_phase(flat()).arrays
    x0 = s.initial_state(fc)
    n = x0.size
    J = np.empty((n, n))
    fp, fm, wk = np.empty(n), np.empty(n), np.empty(s.n_work)
    for i in range(n):
        xp, xm = x0.copy(), x0.copy()
        xp[i] += 1e-6
        xm[i] -= 1e-6
        s.compiled.rhs(0.0, 0.0, xp, p, road, fp, wk)
        s.compiled.rhs(0.0, 0.0, xm, p, road, fm, wk)
        J[:, i] = (fp - fm) / 2e-6
    return J


def _linear_model(fc: FullCarParams):
    """M, C, K of the passive full car on q = (z, theta, phi, xu_fl, xu_fr, xu_rl, xu_rr),
    derived here from the energies (independent of the package's compiled code):
    T = 1/2 (M dz^2 + Iyy dtheta^2 + Ixx dphi^2 + sum mu_i dxu_i^2),
    V = 1/2 sum Ks_i (z - x_i theta + y_i phi - xu_i)^2 + 1/2 sum Kt_i xu_i^2,
    and the dampers' Rayleigh function with Cs_i, Ct_i."""
    pts = [(fc.a, fc.track_f / 2), (fc.a, -fc.track_f / 2), (-fc.b, fc.track_r / 2),
           (-fc.b, -fc.track_r / 2)]
    c = fc.corners
    M = np.diag([sum(p.ms for p in c), fc.I_yy, fc.I_xx] + [p.mu for p in c])
    K = np.zeros((7, 7))
    C = np.zeros((7, 7))
    for i, ((x, y), p) in enumerate(zip(pts, c)):
        g = np.zeros(7)  # d(travel_i)/dq
        g[:3] = (1.0, -x, y)
        g[3 + i] = -1.0
        K += p.Ks * np.outer(g, g)
        C += p.Cs * np.outer(g, g)
        K[3 + i, 3 + i] += p.Kt
        C[3 + i, 3 + i] += p.Ct
    return M, C, K


def _first_order(M, C, K) -> np.ndarray:
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])


def _energy(res, fc: FullCarParams) -> np.ndarray:
    """Kinetic + potential energy (J) of the undamped passive car about equilibrium."""
    e = 0.5 * (fc.body_mass * res["heave_rate"] ** 2 + fc.I_yy * res["pitch_rate"] ** 2
               + fc.I_xx * res["roll_rate"] ** 2)
    for w, p in zip(CORNERS, fc.corners):
        e = e + 0.5 * (p.mu * res[f"vu_{w}"] ** 2 + p.Ks * res[f"ST_{w}"] ** 2
                       + p.Kt * res[f"xu_{w}"] ** 2)
    return e


# ----------------------------------------------------------------------------- defaults

def test_default_car_is_four_paper_corners_and_decouples():
    fc = FullCarParams()
    assert fc.corners == (Params(),) * 4
    assert fc.body_mass == 4 * Params().ms
    assert fc.I_yy == pytest.approx(fc.body_mass * fc.a * fc.b)
    assert fc.I_xx == pytest.approx(fc.body_mass * (fc.track_f / 2) ** 2)
    assert fc.decoupled and not COUPLED.decoupled


def test_unbalanced_car_is_refused_with_the_ratio_to_use():
    with pytest.raises(ParameterError, match=r"static balance.*a / b"):
        FullCarParams(a=1.0)
    with pytest.raises(ParameterError, match="left corners"):
        FullCarParams(fl={"ms": 300.0}, fr={"ms": 280.0}, rl={"ms": 280.0},
                      rr={"ms": 300.0}, track_f=1.6, track_r=1.4)
    with pytest.raises(ParameterError, match="one gravity"):
        FullCarParams.uniform(Params()).replace(rr={"g": 9.7})
    with pytest.raises(ParameterError, match=r"a: must be a number, not a bool"):
        FullCarParams(a=True)
    with pytest.raises(ParameterError, match="unknown full-car parameter"):
        FullCarParams(wheel_base=2.0)


# ------------------------------------------------------- heave = four quarter cars

@pytest.mark.parametrize("system,n", [("passive", 2), ("skyhook", 1), ("skyhook_modal", 1)])
def test_in_phase_heave_equals_four_quarter_cars(system, n):
    quarter = "skyhook" if system == "skyhook_modal" else system
    q = simulate(quarter, case=n, t_end=2.5, rtol=1e-10)
    r = simulate(system, vehicle="full", case=n, t_end=2.5, rtol=1e-10)
    assert np.max(np.abs(r["pitch"])) < 1e-14 and np.max(np.abs(r["roll"])) < 1e-14
    np.testing.assert_allclose(r["heave"], q["xs"], rtol=0, atol=1e-7 * np.max(np.abs(q["xs"])))
    for w in CORNERS:
        for c in ("xs", "xu", "ST", "F_contact", "PL", "u", "as"):
            scale = max(np.max(np.abs(q[c])), 1e-12)
            np.testing.assert_allclose(r[f"{c}_{w}"], q[c], rtol=0, atol=2e-6 * scale,
                                       err_msg=f"{c}_{w}")
    if system == "passive":  # Case 2 lifts the wheel off: the unilateral tire is exercised
        assert q.metrics["liftoff_intervals"]
        np.testing.assert_allclose(r.metrics["liftoff_intervals_rr"],
                                   q.metrics["liftoff_intervals"], atol=2e-3)


@pytest.mark.parametrize("system", ["passive", "skyhook", "nac"])
@pytest.mark.parametrize("mode", ["pitch", "roll"])
def test_pitch_and_roll_inputs_are_quarter_cars_on_the_decoupled_car(system, mode):
    """A pitch-only (front +r, rear -r) or roll-only (left +r, right -r) road is warp-free:
    on the default car each corner is the quarter car on its own road, the other modes
    stay at rest. Checks the pitch and roll equations, their signs and the inertias."""
    up = case(1)
    down = Road("case1-neg", windows=up.windows * np.array([1.0, 1.0, -1.0, 1.0]))
    signs = {"pitch": (1, 1, -1, -1), "roll": (1, -1, 1, -1)}[mode]
    rd = road4.Road4(mode, tuple(up if s > 0 else down for s in signs))
    rt = 1e-8 if system == "nac" else 1e-10
    q = {1: simulate(system, road=up, t_end=1.5, rtol=rt),
         -1: simulate(system, road=down, t_end=1.5, rtol=rt)}
    r = simulate(system, vehicle="full", road=rd, t_end=1.5, rtol=rt)
    for w, sgn in zip(CORNERS, signs):
        ref = q[sgn]
        for c, tol in (("xs", 1e-5), ("ST", 1e-5), ("F_contact", 1e-5), ("u", 1e-4)):
            scale = max(np.max(np.abs(ref[c])), 1e-12)
            np.testing.assert_allclose(r[f"{c}_{w}"], ref[c], rtol=0, atol=tol * scale,
                                       err_msg=f"{c}_{w}")
    # heave is the corners' mean (0 for an odd loop; the NAC's filter dead band is not odd)
    np.testing.assert_allclose(r["heave"], 0.5 * (q[1]["xs"] + q[-1]["xs"]), rtol=0,
                               atol=1e-5 * np.max(np.abs(q[1]["xs"])))
    other = "roll" if mode == "pitch" else "pitch"
    assert np.max(np.abs(r[other])) < 1e-12 and np.max(np.abs(r[mode])) > 1e-3


def test_nac_per_corner_equals_the_quarter_car_nac_and_keeps_its_own_states():
    q = simulate("nac", case=2, t_end=2.3, rtol=1e-8)
    r = simulate("nac", vehicle="full", case=2, t_end=2.3, rtol=1e-8)
    for w in ("fl", "rr"):
        np.testing.assert_allclose(r[f"xs_{w}"], q["xs"], atol=1e-6 * np.max(np.abs(q["xs"])))
        np.testing.assert_allclose(r[f"W2_1_{w}"], q["W2_1"],
                                   atol=1e-5 * np.max(np.abs(q["W2_1"])))
        np.testing.assert_allclose(r[f"XL_{w}"], q["XL"], atol=1e-6 * np.max(np.abs(q["XL"])))
    # a small one-sided bump (2.5 mm under fl): each corner's filter, landing tire and
    # networks follow its own corner (a 1 cm one drives the decentralised NAC family into a
    # growing warp oscillation: docs/vehicle.md section 7)
    rd = road4.on_wheels(bump_window(0.0025, 0.5, 0.75, 8 * math.pi), "fl")
    s = simulate("nac", vehicle="full", road=rd, t_end=1.5, rtol=1e-7)
    assert np.max(np.abs(s["xf_fl"] - s["xf_fr"])) > 1e-4
    assert np.max(np.abs(s["W4_1_fl"] - s["W4_1_rr"])) > 1e-4
    assert np.max(np.abs(s["roll"])) > 1e-4


@pytest.mark.parametrize("system", sorted(CONTROLLERS))
def test_every_registered_controller_runs_per_corner(system):
    """Each arena controller at every corner, in phase: each corner is its quarter car (the
    predictive ones too, in a corner slot as long as their design, with no preview)."""
    if system == "hinf":
        pytest.importorskip("slycot")
    q = simulate(system, case=1, t_end=1.0, rtol=1e-8)
    r = simulate(system, vehicle="full", case=1, t_end=1.0, rtol=1e-8)
    for w in CORNERS:
        np.testing.assert_allclose(r[f"xs_{w}"], q["xs"], atol=1e-6 * np.max(np.abs(q["xs"])))
        np.testing.assert_allclose(r[f"u_{w}"], q["u"], atol=1e-4 * np.max(np.abs(q["u"])))


# ----------------------------------------------------------------- linear model

@pytest.mark.parametrize("fc", [FullCarParams(), COUPLED], ids=["default", "coupled"])
def test_eigenvalues_match_an_independent_linear_model(fc):
    und = _undamped(fc)
    M, C, K = _linear_model(und)
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    lam = np.linalg.eigvals(_jacobian("passive", und))
    w_model = np.sort(np.abs(lam.imag))[::2]  # conjugate pairs, +-i w
    np.testing.assert_allclose(w_model, np.sqrt(w2), rtol=1e-6)
    # damped: the whole spectrum (state order z, vz, theta, ... differs: compare sets)
    lam_d = np.linalg.eigvals(_jacobian("passive", fc))
    ref = np.linalg.eigvals(_first_order(*_linear_model(fc)))
    key = lambda v: (round(v.real, 3), round(v.imag, 3))  # noqa: E731
    np.testing.assert_allclose(sorted(lam_d, key=key), sorted(ref, key=key), rtol=1e-6,
                               atol=1e-6)


@given(st.floats(250.0, 400.0), st.floats(200.0, 350.0), st.floats(2.2, 3.2),
       st.floats(1.3, 1.7), st.floats(1.3, 1.7), st.floats(0.6, 1.3), st.floats(0.5, 1.5),
       st.floats(1.2e4, 3e4), st.floats(0.0, 2500.0))
@settings(max_examples=15, deadline=None)
def test_any_balanced_car_matches_the_linear_model(ms_f, ms_r, wheelbase, tf, tr, di, ri,
                                                   ks_r, cs_f):
    """Random balanced cars (any dynamic index, roll inertia, tracks and corners): the
    compiled model's spectrum is the hand-built M, C, K model's."""
    front = Params(ms=ms_f, Cs=cs_f, Ks=1.3 * ks_r)
    rear = Params(ms=ms_r, Ks=ks_r)
    a = wheelbase * 2 * ms_r / (2 * ms_f + 2 * ms_r)
    m = 2 * (ms_f + ms_r)
    fc = FullCarParams(fl=front, fr=front, rl=rear, rr=rear, a=a, b=wheelbase - a,
                       track_f=tf, track_r=tr, Iyy=di * m * a * (wheelbase - a),
                       Ixx=ri * (ms_f * tf ** 2 + ms_r * tr ** 2) / 2)
    lam = np.linalg.eigvals(_jacobian("passive", fc))
    ref = np.linalg.eigvals(_first_order(*_linear_model(fc)))
    for v in ref:  # every model eigenvalue is one of the compiled model's
        assert np.min(np.abs(lam - v)) <= 1e-6 * abs(v)


def test_default_car_modes_are_the_quarter_cars():
    """Heave, pitch and roll of the default (decoupled) car all have the quarter car's body
    frequency and three wheel hops its wheel-hop frequency (the decoupling condition at
    work); the fourth, the warp mode (fl and rr against fr and rl), moves no body mode (a
    rigid body cannot warp), so its wheels hop on a fixed body at sqrt((Ks + Kt) / mu).
    The coupled car's body modes differ."""
    prm = Params()
    k1, k2, m1, m2 = prm.Ks, prm.Kt, prm.ms, prm.mu
    Mq = np.diag([m1, m2])
    Kq = np.array([[k1, -k1], [-k1, k1 + k2]])
    wq = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(Mq, Kq)).real))
    lam = np.linalg.eigvals(_jacobian("passive", _undamped(FullCarParams())))
    w = np.sort(np.abs(lam.imag))[::2]
    np.testing.assert_allclose(w[:3], wq[0], rtol=1e-6)  # heave, pitch, roll
    np.testing.assert_allclose(w[3], math.sqrt((k1 + k2) / m2), rtol=1e-6)  # warp
    np.testing.assert_allclose(w[4:], wq[1], rtol=1e-6)  # heave, pitch, roll wheel hops
    lam_c = np.linalg.eigvals(_jacobian("passive", _undamped(COUPLED)))
    wc = np.sort(np.abs(lam_c.imag))[::2]
    assert np.ptp(wc[:3]) / wc[0] > 0.05


# ----------------------------------------------------------------------- energy

def test_energy_is_conserved_when_undamped():
    fc = _undamped(COUPLED)
    x0 = {"heave": 0.02, "pitch": 0.01, "roll": -0.015, "xu_fl": 0.005, "vu_rr": 0.1,
          "pitch_rate": 0.05}
    res = simulate("passive", vehicle="full", road=road4.in_phase(flat()), t_end=3.0,
                   params=fc, x0=x0, rtol=1e-10, dt_out=2e-3)
    e = _energy(res, fc)
    assert e[0] > 1.0
    assert np.max(np.abs(e - e[0])) / e[0] < 1e-6
    # the motion is not trivial: every body mode and wheel moved
    assert np.ptp(res["roll"]) > 0.01 and np.ptp(res["xu_rl"]) > 1e-4


def test_energy_decays_with_damping():
    """Same start with the dampers back: the energy must fall (a sign error in a damper or
    moment arm can make it grow)."""
    fc = COUPLED.replace(**{w: {"tire_contact": "linear"} for w in CORNERS})
    x0 = {"heave": 0.02, "pitch": 0.01, "roll": -0.015}
    res = simulate("passive", vehicle="full", road=road4.in_phase(flat()), t_end=2.0,
                   params=fc, x0=x0, rtol=1e-9, dt_out=2e-3)
    e = _energy(res, fc)
    assert np.all(np.diff(e) <= 1e-9 * e[0]) and e[-1] < 0.05 * e[0]


# ------------------------------------------------------------------------ statics

@pytest.mark.parametrize("system", ["passive", "skyhook", "skyhook_modal", "nac", "lqr"])
def test_static_equilibrium_at_rest(system):
    s = get_full_system(system)
    for fc in (FullCarParams(), COUPLED):
        x = s.initial_state(fc)
        dx = np.full(x.size, np.nan)
        s.compiled.rhs(0.0, 0.0, x, s.pack(fc), road4.in_phase(flat()).arrays, dx,
                       np.empty(s.n_work))
        n_plant = 6 + 4 * s.n_corner
        assert np.all(dx[:n_plant] == 0.0), system
    res = simulate(system, vehicle="full", road=road4.in_phase(flat()), t_end=0.5,
                   params=COUPLED)
    for w, p in zip(CORNERS, COUPLED.corners):
        np.testing.assert_allclose(res[f"F_contact_{w}"], p.W, rtol=1e-12)
        assert np.max(np.abs(res[f"ST_{w}"])) < 1e-12


# -------------------------------------------------------------- roads and geometry

def test_rear_wheels_see_the_front_road_wheelbase_over_speed_later():
    speed = 13.0  # 2.6 m / 13 m/s = 0.2 s, 200 output samples
    rd = road4.on_wheels(road4.delayed(case(1), 0.0), "left", speed=speed, wheelbase=2.6)
    res = simulate("passive", vehicle="full", road=rd, t_end=1.5)
    k = 200
    np.testing.assert_allclose(res["xr_rl"][k:], res["xr_fl"][:-k], atol=1e-15)
    assert np.max(np.abs(res["xr_fr"])) == 0.0
    # the rear wheel is hit 0.2 s after the front one
    t_f = res.t[np.argmax(res["F_contact_fl"])]
    t_r = res.t[np.argmax(res["F_contact_rl"])]
    assert t_r - t_f == pytest.approx(2.6 / speed, abs=5e-3)


def test_one_sided_pothole_excites_roll_with_the_right_signs():
    fl = simulate("passive", vehicle="full", road=road4.on_wheels(case(4), "fl"), t_end=1.2)
    fr = simulate("passive", vehicle="full", road=road4.on_wheels(case(4), "fr"), t_end=1.2)
    k = int(np.argmax(np.abs(fl["roll"]) > 1e-4))  # first clear response
    assert fl["roll"][k] < 0  # left front drops: left side down (phi > 0 is left up)
    assert fl["pitch"][k] > 0  # front down: nose down (theta > 0)
    assert fl["heave"][k] < 0
    assert np.max(np.abs(fl["roll"])) > 5e-3
    # mirror image: the right-hand pothole gives the opposite roll, the same heave and pitch
    np.testing.assert_allclose(fr["roll"], -fl["roll"], atol=1e-9)
    np.testing.assert_allclose(fr["pitch"], fl["pitch"], atol=1e-9)
    np.testing.assert_allclose(fr["ST_fr"], fl["ST_fl"], atol=1e-9)
    # kinematics: the body point above each corner is z - x theta + y phi
    fc = FullCarParams()
    for w, (x, y) in zip(CORNERS, fc.positions):
        np.testing.assert_allclose(fl[f"xs_{w}"], fl["heave"] - x * fl["pitch"]
                                   + y * fl["roll"], atol=1e-15)


def test_modal_skyhook_realises_the_modal_forces_on_a_coupled_car():
    rd = road4.on_wheels(case(1), "fl")
    res = simulate("skyhook_modal", vehicle="full", road=rd, t_end=1.0, params=COUPLED)
    ch, cp, cr = COUPLED.modal_sky_gains()
    f = np.array([res[f"F_ref_{w}"] for w in CORNERS])
    x = np.array([p[0] for p in COUPLED.positions])
    y = np.array([p[1] for p in COUPLED.positions])
    scale = np.max(np.abs(f))
    np.testing.assert_allclose(f.sum(0), -ch * res["heave_rate"], atol=1e-9 * scale)
    np.testing.assert_allclose(-(x[:, None] * f).sum(0), -cp * res["pitch_rate"],
                               atol=1e-9 * scale)
    np.testing.assert_allclose((y[:, None] * f).sum(0), -cr * res["roll_rate"],
                               atol=1e-9 * scale)
    # per-corner skyhook forces sum to Q = -J^T c J dq/dt; the modal one keeps its diagonal
    # (the default gains): they differ where J^T J is not diagonal, heave-pitch for a != b
    corner = simulate("skyhook", vehicle="full", road=rd, t_end=1.0, params=COUPLED)
    assert np.max(np.abs(corner["pitch"] - res["pitch"])) > 0.02 * np.max(np.abs(res["pitch"]))
    same = simulate("skyhook", vehicle="full", road=rd, t_end=1.0)  # default car: a = b
    modal = simulate("skyhook_modal", vehicle="full", road=rd, t_end=1.0)
    np.testing.assert_allclose(modal["pitch"], same["pitch"], atol=1e-9)


def test_result_columns_and_metrics():
    rd = road4.on_wheels(case(2), "left", speed=20.0)
    res = simulate("skyhook", vehicle="full", road=rd, t_end=2.0)
    df = res.to_dataframe()
    for c in ("heave", "pitch", "roll", "heave_acc", "roll_rate", "ST_fl", "F_contact_rr",
              "PL_rl", "u_fr", "F_ref_fl"):
        assert c in df.columns
    m = res.metrics
    assert m["max_abs_roll"] > 0 and m["rms_accel_fl"] > m["rms_accel_fr"]
    assert m["liftoff_intervals_fr"] == [] and isinstance(m["any_liftoff"], bool)
    assert res.corner_metrics("rl") == {k[:-3]: v for k, v in m.items() if k.endswith("_rl")}


def test_bad_full_car_inputs_are_refused_clearly():
    with pytest.raises(ValueError, match="vehicle must be one of"):
        simulate("passive", vehicle="car")
    with pytest.raises(TypeError, match="vehicle must be one of"):
        simulate("passive", vehicle=True)
    with pytest.raises(ValueError, match="unknown full-car system"):
        simulate("nope", vehicle="full")
    with pytest.raises(TypeError, match="params for vehicle='full'"):
        simulate("passive", vehicle="full", params=3)
    with pytest.raises(ValueError, match="unknown state"):
        simulate("passive", vehicle="full", x0={"xs_fl": 0.1})
    with pytest.raises(ValueError, match="either case= or road="):
        simulate("passive", vehicle="full", case=1, road=road4.in_phase(flat()))
    with pytest.raises(TypeError, match="road must be a Road4"):
        simulate("passive", vehicle="full", road="case1")
    with pytest.raises(ValueError, match="Ct must be > 0"):
        simulate("nac", vehicle="full", params=FullCarParams().replace(rl={"Ct": 0.0}))


def test_gravity_and_static_loads_are_consistent():
    """Each corner's tire load is its quarter car's W; their sum carries the whole car and
    their moments about the CG vanish (the body is in equilibrium about which it moves)."""
    fc = COUPLED
    g = fc.fl.g
    loads = [p.W for p in fc.corners]
    m_total = fc.body_mass + sum(p.mu for p in fc.corners)
    assert sum(loads) == pytest.approx(m_total * g)
    sprung = [p.ms * g for p in fc.corners]
    assert sum(s * x for s, (x, _) in zip(sprung, fc.positions)) == pytest.approx(0, abs=1e-9)
    assert sum(s * y for s, (_, y) in zip(sprung, fc.positions)) == pytest.approx(0, abs=1e-9)
    assert math.isclose(fc.I_yy, 1700.0)
