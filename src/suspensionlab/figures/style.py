"""One colour and one name in words per controller, for every figure of the package (the
league's bars, spectra, transmissibility and comfort-holding maps, the paper's figures).

>>> controller_colour("nac") == controller_colour("nac") != controller_colour("lqr")
True
>>> controller_label("hinf")
'H-infinity'
"""

from __future__ import annotations

import zlib

#: fixed colours of the built-in controllers (the paper's figures: NAC red, ANNC blue,
#: passive grey), so that a controller looks the same in every figure and every league
COLOURS = {"passive": "0.35", "skyhook": "tab:orange", "groundhook": "tab:green",
           "hybrid": "tab:olive", "lqr": "tab:purple", "hinf": "tab:cyan", "lk": "tab:brown",
           "nac": "tab:red", "annc": "tab:blue", "nac_noadapt": "tab:pink",
           "nac_nolanding": "#8c6d31", "skyhook_modal": "#e7969c", "lqr_preview": "#7b4173",
           "mpc": "#3182bd", "mpc_preview": "#31a354", "nac_modal": "#ad494a"}
#: colours for the controllers not listed (a user's): picked by a hash of the name, so the
#: same name gets the same colour in every figure and every run
EXTRA = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02", "#a6761d",
         "#666666", "#17becf", "#bcbd22")
LABELS = {"passive": "passive", "skyhook": "skyhook", "groundhook": "groundhook",
          "hybrid": "hybrid sky-/groundhook", "lqr": "LQR", "hinf": "H-infinity",
          "lk": "LK backstepping", "nac": "NAC", "annc": "ANNC (no filter)",
          "nac_noadapt": "NAC without adaptation", "nac_nolanding": "NAC without landing tire",
          "skyhook_modal": "modal skyhook", "nac_modal": "warp-free NAC",
          "lqr_preview": "LQ preview", "mpc": "MPC", "mpc_preview": "MPC with preview"}


def controller_colour(name: str) -> str:
    """The colour of controller ``name`` in every figure (a Matplotlib colour).

    Parameters
    ----------
    name : str
        A system name.

    Returns
    -------
    str
        A Matplotlib colour.
    """
    return COLOURS.get(name) or EXTRA[zlib.crc32(name.encode()) % len(EXTRA)]


def controller_label(name: str) -> str:
    """Controller ``name`` in words for a legend (its name if it has no label).

    Parameters
    ----------
    name : str
        A system name.

    Returns
    -------
    str
        The label.
    """
    return LABELS.get(name, name)
