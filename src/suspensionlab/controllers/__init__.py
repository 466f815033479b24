"""Controllers: every law a run can close the loop with, and the registry that finds them.

Each built-in controller is one module of this package plus its registration
(:func:`register`, at the module's end): the NAC family (:mod:`.nac`: nac, annc, nac_noadapt,
nac_nolanding, lk), :mod:`.skyhook` (skyhook, groundhook, hybrid), :mod:`.lqr` and
:mod:`.hinf`. A controller defined outside the package goes through the same
:func:`register`, with its own :class:`~suspensionlab.model.gains.GainSet`
(docs/controllers.md has the calling convention and a worked example).
"""

from ..model.gains import GainSet, gain

# isort: off
# each module registers its controllers on import, in the registry's order
from . import nac, skyhook, lqr, hinf, preview, mpc  # noqa: F401
# isort: on
from .base import BASE_OUTPUTS, MEASURABLE, Controller, Law
from .registry import (
    CONTROLLERS,
    ENTRY_POINT_GROUP,
    get,
    is_builtin,
    load_module,
    load_plugins,
    names,
    register,
    restore,
    run_registered,
    snapshot,
    unregister,
)

__all__ = ["register", "unregister", "get", "names", "CONTROLLERS", "Controller", "Law",
           "GainSet", "gain", "BASE_OUTPUTS", "MEASURABLE", "ENTRY_POINT_GROUP", "snapshot",
           "restore", "run_registered", "is_builtin", "load_module",
           "load_plugins"]
