"""The rated servovalve: the current a real valve of this actuator's size is rated for.

Every controller of the arena makes its force through the same servovalve and piston; the
``"rated"`` current budget (docs/arena.md, "Fairness rule") limits the valve current to what
opens the spool as far as the rated valve opens at its rated current.
"""

from __future__ import annotations

import math

from .params import Params

#: The rated valve (docs/arena.md, "Fairness rule"): Moog G772 series, rated flow 38 L/min at
#: a 70 bar valve drop (35 bar per metering land), the size this actuator needs (Ap times a
#: 1 m/s piston speed is 20 L/min).
RATED_FLOW_M3_S = 38e-3 / 60.0


RATED_DROP_PA = 70e5


def rated_current_mA(prm: Params) -> float:
    """The valve current (mA, the model's units) that opens the spool to the rated valve's
    rated opening: Q_N = Cd Ku u sqrt(dp_N / rho) of eq. 9 at the rated drop, solved for u."""
    return RATED_FLOW_M3_S / (prm.Cd * math.sqrt(RATED_DROP_PA / prm.rho) * prm.Ku)


#: The "rated" budget with the default parameters (3.73 mA).
RATED_CURRENT_MA = rated_current_mA(Params())
