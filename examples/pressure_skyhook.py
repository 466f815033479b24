"""
A controller defined outside the package: the pressure-loop skyhook
===================================================================

The skyhook force F_ref = -c vs (Karnopp, Crosby, Harwood, J. Eng. Ind. 96(2):619-626, 1974)
is made by closing a proportional loop on the load pressure PL (eq. 9's state), the simplest
force loop of the electrohydraulic-suspension literature::

    u = -k_pl (PL - F_ref / Ap)         (mA; PL and F_ref / Ap in Pa)

It measures vs (an integrated accelerometer) and PL (two pressure transducers), has no states
of its own, and owns two gains. Import this module and the controller is registered::

    import pressure_skyhook
    from suspensionlab import simulate, compare
    simulate("pressure_skyhook", case=3, params={"k_pl": 2e-6})
    compare(["passive", "skyhook", "pressure_skyhook"], ["case2", "iso:C@20:len=100"])

(docs/controllers.md walks through it.)
"""

import numba

from suspensionlab import controllers
from suspensionlab.controllers import GainSet, gain
from suspensionlab.model.layout import AP  # the piston area's index in p


class PressureSkyhookGains(GainSet):
    """The gains this controller owns: names, units and ranges."""

    k_pl: float = gain(5e-6, "mA/Pa", 0.0, 1e-3, "pressure-loop gain")
    c_body: float = gain(3000.0, "N s/m", 0.0, 1e5, "skyhook damping c of F_ref = -c vs")


K_PL = PressureSkyhookGains.index("k_pl")  # plain ints: Numba folds them into the law
C_BODY = PressureSkyhookGains.index("c_body")


@numba.njit(cache=True)
def law(t, y, xc, p, dxc, wk):
    """u (mA) from y = (xs, vs, xu, vu, PL, Av, xr, vr); only vs and PL are measured."""
    f_ref = -p[C_BODY] * y[1]
    return -p[K_PL] * (y[4] - f_ref / p[AP])


@numba.njit(cache=True)
def signals(t, y, xc, dxc, p, wk, out):
    """The force reference F_ref (N), recorded with every run."""
    out[0] = -p[C_BODY] * y[1]


PRESSURE_SKYHOOK = controllers.register(
    "pressure_skyhook", law, measures=("vs", "PL"), gains=PressureSkyhookGains,
    signals=("F_ref",), signal_law=signals,
    description="skyhook -c vs made by a proportional load-pressure loop",
    source="Karnopp et al. 1974 (skyhook); a P loop on PL, eq. 9", replace=True,
    tuning="c_body near the body mode's critical damping; k_pl chosen stable at 1 kHz")
