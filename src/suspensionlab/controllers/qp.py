"""A dense QP solve that compiled code calls without Python: DAQP's C library.

DAQP (Arnström, Bemporad, Axehill, IEEE TAC 67(8):4362-4369, 2022; MIT licence) is a
dual active-set solver for small dense QPs, the size of an embedded MPC's. Its wheel
(``pip install daqp``) is a Python extension whose shared library also exports the C API;
this module loads it into LLVM's symbol table (``llvmlite.binding.load_library_permanently``)
and declares ``daqp_quadprog`` and ``daqp_default_settings`` as Numba external functions, so
a compiled law calls the solver directly, once per sample, and the law stays cacheable (the
symbol is resolved by name when a cached law is loaded).

The problem, as DAQP's ``DAQPProblem`` (include/types.h of DAQP 0.11)::

    minimise 0.5 x' H x + f' x   s.t.  blower <= [x[:ms]; A x] <= bupper

with H (n x n) and A ((m - ms) x n) row-major. :func:`check_solver` solves a small known QP
through this path once per process: a DAQP whose structures moved is refused with a clear
error instead of a wrong answer.
"""

from __future__ import annotations

import importlib.util

import llvmlite.binding as llvm
import numpy as np
from numba import types

from ..numerics.jit import jit

#: DAQP's infinity (constants.h: DAQP_INF).
QP_INF = 1e30
#: DAQP's exit flags that carry a solution: optimal, optimal with soft constraints.
EXIT_OK = (1, 2)

_spec = importlib.util.find_spec("daqp")
if _spec is None or _spec.origin is None:  # a declared dependency: only a broken install
    raise ImportError("suspensionlab's MPC needs DAQP's C library: pip install 'daqp>=0.11'")
DAQP_LIBRARY = _spec.origin
llvm.load_library_permanently(DAQP_LIBRARY)

daqp_quadprog = types.ExternalFunction(
    "daqp_quadprog", types.void(types.intp, types.intp, types.intp))
daqp_default_settings = types.ExternalFunction("daqp_default_settings", types.void(types.intp))


@jit
def solve_qp(n, ms, H, f, A, bupper, blower, x):
    """Solve the QP of the module docstring with DAQP; x is written with the solution.

    Parameters
    ----------
    n : int
        Number of variables.
    ms : int
        Number of simple bounds (the first ms entries of bupper and blower bound x[:ms]).
    H : ndarray, shape (n * n,)
        The Hessian, row-major (symmetric positive definite).
    f : ndarray, shape (n,)
        The linear term.
    A : ndarray, shape ((m - ms) * n,)
        The general constraints, row-major.
    bupper, blower : ndarray, shape (m,)
        Upper and lower bounds (+-QP_INF: none).
    x : ndarray, shape (n,)
        Written: the solution.

    Returns
    -------
    int
        DAQP's exit flag (1 optimal, 2 optimal with soft constraints; negative: failed).
    """
    m = bupper.shape[0]
    sense = np.zeros(m, np.int32)
    lam = np.zeros(m)
    # DAQPProblem: n, m, ms, 7 pointers, nh, problem_type; zeros after them (fields a later
    # DAQP may add read as NULL / 0, their defaults)
    prob = np.zeros(64, np.int64)
    prob[0] = n + (m << 32)
    prob[1] = ms
    prob[2] = H.ctypes.data
    prob[3] = f.ctypes.data
    prob[4] = A.ctypes.data
    prob[5] = bupper.ctypes.data
    prob[6] = blower.ctypes.data
    prob[7] = sense.ctypes.data
    prob[8] = 0  # break_points
    prob[9] = 0  # nh, problem_type (QP)
    res = np.zeros(64, np.int64)  # DAQPResult: x, lam, fval, soft_slack, exitflag, ...
    res[0] = x.ctypes.data
    res[1] = lam.ctypes.data
    settings = np.zeros(64, np.int64)  # DAQPSettings (136 bytes in 0.11), filled by DAQP
    daqp_default_settings(settings.ctypes.data)
    daqp_quadprog(res.ctypes.data, prob.ctypes.data, settings.ctypes.data)
    flag = res[4] & 0xFFFFFFFF
    if flag >= 2**31:
        flag -= 2**32
    # Numba frees an array after its last use in the code: these uses, after the call,
    # keep every buffer DAQP reads or writes alive until it has returned
    if sense[0] + lam[0] + prob[0] + settings[0] + H[0] + f[0] + A[0] + bupper[0] \
            + blower[0] + x[0] == 0.123456789:
        flag += 0
    return flag


def check_solver(atol: float = 1e-9) -> None:
    """Solve a small QP with a known solution through the compiled path.

    Parameters
    ----------
    atol : float
        The tolerance on the known solution.

    Raises
    ------
    RuntimeError
        DAQP's answer is wrong (its C structures differ from the ones this module was
        written against): the installed ``daqp`` is named.
    """
    # min 0.5 |x|^2 - x0 - x1  s.t. x0 + x1 <= 1, -0.2 <= x1  ->  x = (0.5, 0.5)
    H = np.eye(2).ravel()
    f = np.array([-1.0, -1.0])
    A = np.array([1.0, 1.0, 0.0, 1.0])
    bu = np.array([1.0, QP_INF])
    bl = np.array([-QP_INF, -0.2])
    x = np.zeros(2)
    flag = solve_qp(2, 0, H, f, A, bu, bl, x)
    if flag not in EXIT_OK or not np.allclose(x, [0.5, 0.5], atol=atol):
        from importlib.metadata import version

        raise RuntimeError(f"DAQP {version('daqp')} ({DAQP_LIBRARY}) gave exit flag {flag} "
                           f"and x = {x} on a known QP: its C structures differ from DAQP "
                           "0.11's; install daqp 0.11")
