"""A result never depends on whether an optional package is installed (issue 20, item 2).

python-control solves a Riccati equation with SLICOT (slycot, the GPL ``hinf`` extra) when it
can import it and with SciPy otherwise; on the LQR's badly scaled plant (states from 5e-7 to
1e6 in SI) the two differ by 16 % in the body-velocity gain, and the LQR's scores in the 4th
digit. The package pins SciPy's solver. These tests run in CI both without and with the extra
(.ci/run): there the subprocess without slycot checks the in-process run with it.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg as sla

from suspensionlab import Params, simulate
from suspensionlab.controllers import lqr
from suspensionlab.scoring.scores import scores

# lqr.design(Params()) by SciPy's solver, printed with repr (mA per SI unit)
K_STORED = np.array([-1.6324189769363456e+03, 8.1473726960947630e+00, 2.8047563646539834e+02,
                     2.1195780855058075e+02, 4.5606273971360962e-05, 1.5325103058255909e+07])

_NO_SLYCOT = """
import sys
sys.modules["slycot"] = None  # `import slycot` raises ImportError: python-control falls back
import json
from control.exception import slycot_check
assert not slycot_check(), "slycot is still visible"
from suspensionlab import Params, simulate
from suspensionlab.controllers import lqr
from suspensionlab.scoring.scores import scores
K = lqr.design(Params()).tolist()
s = scores(simulate("lqr", case=2, t_end=2.0))
print(json.dumps({"K": K, "scores": {k: float(v) for k, v in s.items()}}))
"""


def _without_slycot() -> dict:
    out = subprocess.run([sys.executable, "-c", _NO_SLYCOT], capture_output=True, text=True,
                         check=True, env=dict(os.environ), timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_lqr_gain_is_the_stored_one():
    """Fails where python-control's default (slycot's SB02MD) is used: vs gain 6.86, not 8.15."""
    assert np.allclose(lqr.design(Params()), K_STORED, rtol=1e-12, atol=0.0)


def test_the_lqr_gain_solves_the_well_scaled_riccati_equation():
    """An independent computation: the same problem in scaled states (each of size 1) and
    u / u_ref, solved by SciPy, gives the pinned gain to 1e-8; slycot's unscaled solve is the
    one that is off."""
    prm = Params()
    A, B, _ = lqr.linear_model(prm)
    Q, R = lqr.weights(prm)
    S = np.diag([0.01, 0.1, 0.01, 0.1, 1e6, 5e-7])
    su = prm.lqr_u_ref_mA
    As, Bs = np.linalg.solve(S, A @ S), np.linalg.solve(S, B) * su
    Qs, Rs = S @ Q @ S, R * su**2
    P = sla.solve_continuous_are(As, Bs, 0.5 * (Qs + Qs.T), Rs)
    K = np.linalg.solve(Rs, Bs.T @ P).ravel() / np.diag(S) * su
    assert np.allclose(lqr.design(prm), K, rtol=1e-8, atol=0.0)


def test_lqr_gains_and_scores_are_the_same_with_and_without_slycot():
    """The same LQR run in this process (with slycot where the hinf extra is installed) and in
    one that cannot import slycot: identical gains, identical scores."""
    other = _without_slycot()
    assert other["K"] == lqr.design(Params()).tolist()
    mine = scores(simulate("lqr", case=2, t_end=2.0))
    assert {k: float(v) for k, v in mine.items()} == pytest.approx(other["scores"], rel=1e-12)
