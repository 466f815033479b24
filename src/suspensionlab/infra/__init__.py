"""Infrastructure every floor uses: argument checks, output folders, where work runs.

- :mod:`.checks`: strict argument checks and their one-line messages;
- :mod:`.outdir`: the rule of every ``--out DIR``, its lock, whole-or-nothing outputs and
  atomic writes;
- :mod:`suspensionlab.infra.interrupt`: Ctrl-C is the driver's (workers ignore it),
  commits are not cut;
- :mod:`.parallel`: a process pool that dies with its parent, a Dask scheduler's address;
- :mod:`.cluster`: a local Dask cluster that serves no HTTP;
- :mod:`.version`, :mod:`.moved` (the old module paths, for one release).

Imports: nothing of the package.
"""

from .checks import SpecError
from .outdir import OutputDirError, atomic_write, atomic_write_text

__all__ = ["SpecError", "OutputDirError", "atomic_write", "atomic_write_text"]
