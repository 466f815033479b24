"""Numerics: compilation and the integrators every system shares.

- :mod:`.jit`: Numba compilation, the source-hashed on-disk cache, :func:`~.jit.specialise`;
- :mod:`.engine`: adaptive Dormand-Prince 5(4) and fixed-step RK4;
- :mod:`.rosenbrock`: the L-stable Rosenbrock-W method ROS34PW2 and the switching ``auto``;
- :mod:`suspensionlab.numerics.interrupt`: Ctrl-C inside a compiled run (the kernel returns
  with the time reached).

Imports: nothing of the package.
"""

from .jit import code_digest, specialise

# not the function jit: suspensionlab.numerics.jit stays the module
__all__ = ["specialise", "code_digest"]
