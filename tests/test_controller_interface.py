"""Controllers as components: the NAC and ANNC on the controller interface give the results
they gave before it existed, bit for bit; the loop feeds a law only what it declares it
measures; every registered controller runs through the same entry point."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from suspensionlab import simulate
from suspensionlab.controllers import CONTROLLERS, MEASURABLE
from suspensionlab.sim.systems import SYSTEMS, get_system

REFERENCE = json.loads((Path(__file__).parent / "data" / "reference_runs.json").read_text())


def _signals_hash(res) -> str:
    h = hashlib.sha256()
    for col in res.columns:
        h.update(np.ascontiguousarray(res[col]).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("key", sorted(REFERENCE["runs"]))
def test_bit_identical_to_the_pre_interface_engine(key, cases):
    """Reference: every metric and a hash of every signal of the engine before the
    controller interface (commit 5c2b581), on Cases 1-4 for NAC, ANNC and passive."""
    system, case = key.split("/case")
    res = cases[system, int(case)]
    ref = REFERENCE["runs"][key]
    for name, value in ref["metrics"].items():
        assert res.metrics[name] == value, (key, name)
    assert _signals_hash(res) == ref["signals_sha256"], key


def test_every_controller_is_a_system():
    for name in CONTROLLERS:
        s = get_system(name)
        assert s.controller is CONTROLLERS[name] and s.is_controller
        assert set(s.controller.measures) <= set(MEASURABLE)
    assert "passive" in SYSTEMS and not SYSTEMS["passive"].is_controller


def test_unmeasured_signals_are_nan_to_the_law():
    """A law that reads a signal it did not declare gets NaN, so the run fails loudly."""
    import numba

    from suspensionlab.controllers.base import Law

    @numba.njit
    def cheat(t, y, xc, p, dxc, wk):
        return 0.0 * y[0]  # reads xs, declares only vs

    @numba.njit
    def honest(t, y, xc, p, dxc, wk):
        return 0.0 * y[1]

    @numba.njit
    def none(t, y, xc, p, dxc, wk):
        return None

    from suspensionlab.model.layout import pack
    from suspensionlab.model.params import Params

    p = pack(Params())
    x = np.zeros(6)
    dx = np.empty(6)
    for law, finite in ((cheat, False), (honest, True)):
        rhs, _ = Law(f"test_{id(law)}", ("vs",), law, none, 0).loop()
        rhs(0.0, 0.0, x, p, (np.zeros((0, 4)), np.zeros((0, 5)), np.zeros(0),
                             np.zeros((4, 0))), dx, np.empty(9))
        assert np.all(np.isfinite(dx)) == finite


@pytest.mark.parametrize("name", ["nac_noadapt", "nac_nolanding", "lk"])
def test_ablations_fix_their_parameters(name):
    from suspensionlab.model.params import ParameterError

    s = get_system(name)
    fixed = s.controller.fixed
    eff = s.effective(s.controller and __import__("suspensionlab").Params())
    for k, v in fixed.items():
        assert getattr(eff, k) == v
    with pytest.raises(ParameterError, match="fixes"):
        s.check_overrides(list(fixed))


def test_noadapt_weights_stay_zero_and_nac_differs():
    a = simulate("nac_noadapt", case=1, t_end=1.5)
    n = simulate("nac", case=1, t_end=1.5)
    assert np.all(a.W4_norm == 0) and np.max(n.W4_norm) > 0
    assert a.params.Gamma4 == 0
