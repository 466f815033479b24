"""The Lemma-1 derivatives of the backstepping, checked against complex-step differentiation.

dalpha_{i-1}_c = sum_{k<i} (d alpha_{i-1} / d X_k) F_k,  F = (X2, b2 X3, b3 X4)  (model s. 5)

Complex-step (f'(x) = Im f(x + i h) / h with h = 1e-30) is exact to rounding, independent of the
hand derivation, and runs on the plain-Python copy of the very code the engine compiles.
"""

import numpy as np
import pytest

from suspensionlab.model.backstepping import control_law
from suspensionlab.model.layout import B2, B3, pack
from suspensionlab.model.params import Params
from suspensionlab.numerics.jit import pure

law = pure(control_law)
H = 1e-30


def _eval(X, w, p):
    h = np.empty(5, dtype=X.dtype)
    g = np.empty(15, dtype=X.dtype)
    return law(X, w, 30.0, p, h, g)


def _check(X, w, p):
    F = np.array([X[1], p[B2] * X[2], p[B3] * X[3]])
    base = _eval(X.astype(complex), w, p)
    out = {}
    for level, (idx_alpha, idx_d) in enumerate(((5, 8), (6, 9), (7, 10)), start=1):
        terms = []
        for k in range(level):
            Xc = X.astype(complex)
            Xc[k] += 1j * H
            terms.append(_eval(Xc, w, p)[idx_alpha].imag / H * F[k])
        ref = sum(terms)
        got = base[idx_d].real
        scale = sum(abs(t) for t in terms) + 1e-300
        out[level] = abs(got - ref) / scale
    return out


def _random_states(rng, n):
    X = np.empty((n, 9))
    X[:, 0] = rng.uniform(-0.08, 0.08, n)  # xs
    X[:, 1] = rng.uniform(-1, 1, n)  # vs
    X[:, 2] = rng.uniform(-10, 10, n)  # Ch PL
    X[:, 3] = rng.uniform(-2, 2, n)  # Cv Av
    X[:, 4] = rng.uniform(-0.05, 0.05, n)  # xf
    X[:, 5] = X[:, 0] - rng.uniform(-0.1, 0.1, n)  # xu: ST over every psi region
    X[:, 6] = rng.uniform(-2, 2, n)  # vu
    X[:, 7] = rng.uniform(0, 0.006, n)  # XL
    X[:, 8] = rng.uniform(-3, 1.5, n)  # X9
    return X


@pytest.mark.parametrize("filtered", [True, False])
@pytest.mark.parametrize("design", ["nominal", "printed"])
def test_lemma1_matches_complex_step(filtered, design):
    rng = np.random.default_rng(1 if filtered else 2)
    prm = Params().replace(design_gains=design, kappa_st=7.0, kappa_Rh=3.0)
    p = pack(prm, filtered=filtered)
    worst = {1: 0.0, 2: 0.0, 3: 0.0}
    X = _random_states(rng, 300)
    regions = set()
    for i in range(X.shape[0]):
        w = rng.normal(0, 2.0, 15)
        st = X[i, 0] - X[i, 5]
        regions.add(-1 if st < prm.m2 else (1 if st > prm.m3 else 0))
        for level, e in _check(X[i], w, p).items():
            worst[level] = max(worst[level], e)
    assert regions == {-1, 0, 1}
    assert max(worst.values()) < 1e-9, worst


def test_compiled_equals_plain_python():
    rng = np.random.default_rng(3)
    p = pack(Params(), filtered=True)
    for X in _random_states(rng, 20):
        w = rng.normal(0, 1, 15)
        h = np.empty(5)
        g = np.empty(15)
        a = control_law(X, w, 30.0, p, h, g)
        b = law(X, w, 30.0, p, h.copy(), g.copy())
        assert np.allclose(a, b, rtol=1e-13, atol=0)


def test_derivative_terms_are_not_trivial():
    """Guard against a test that passes because every derivative is zero."""
    rng = np.random.default_rng(4)
    p = pack(Params().replace(kappa_st=7.0), filtered=True)
    X = _random_states(rng, 1)[0]
    X[5] = X[0] + 0.08  # ST = -0.08: psi active
    out = _eval(X.astype(complex), rng.normal(0, 1, 15), p)
    assert all(abs(out[i].real) > 1e-6 for i in (8, 9, 10))
