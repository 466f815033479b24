"""The modules that moved when the package was grouped by domain (release 0.2).

Old import paths keep working for one release: importing one gives the module at its new
place and a :class:`DeprecationWarning` that names it. :data:`MOVED` is the list the README
prints; ``suspensionlab.simulate`` (the module) is not aliased, because that name is the
function :func:`suspensionlab.simulate`.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType

#: old module -> new module
MOVED: dict[str, str] = {
    "suspensionlab._cluster": "suspensionlab.infra.cluster",
    "suspensionlab._jit": "suspensionlab.numerics.jit",
    "suspensionlab.analysis": "suspensionlab.sim.analysis",
    "suspensionlab.arena": "suspensionlab.studies.compare.run",
    "suspensionlab.backstepping": "suspensionlab.model.backstepping",
    "suspensionlab.batch": "suspensionlab.sim.batch",
    "suspensionlab.claims": "suspensionlab.studies.paper.claims",
    "suspensionlab.cli": "suspensionlab.apps.cli",
    "suspensionlab.comfort": "suspensionlab.scoring.comfort",
    "suspensionlab.discrete": "suspensionlab.sim.sampled",
    "suspensionlab.engine": "suspensionlab.numerics.engine",
    "suspensionlab.events": "suspensionlab.road.events",
    "suspensionlab.experiments": "suspensionlab.studies.paper.experiments",
    "suspensionlab.filter": "suspensionlab.model.filter",
    "suspensionlab.iso8608": "suspensionlab.road.iso",
    "suspensionlab.landing_tire": "suspensionlab.model.landing_tire",
    "suspensionlab.layout": "suspensionlab.model.layout",
    "suspensionlab.league": "suspensionlab.studies.compare.league",
    "suspensionlab.metrics": "suspensionlab.scoring.metrics",
    "suspensionlab.outdir": "suspensionlab.infra.outdir",
    "suspensionlab.params": "suspensionlab.model.params",
    "suspensionlab.passive": "suspensionlab.model.passive",
    "suspensionlab.plant": "suspensionlab.model.plant",
    "suspensionlab.rbf": "suspensionlab.model.rbf",
    "suspensionlab.report": "suspensionlab.apps.report",
    "suspensionlab.results": "suspensionlab.sim.results",
    "suspensionlab.rosenbrock": "suspensionlab.numerics.rosenbrock",
    "suspensionlab.scores": "suspensionlab.scoring.scores",
    "suspensionlab.study": "suspensionlab.studies",
    "suspensionlab.study.onhardware": "suspensionlab.studies.onhardware",
    "suspensionlab.study.pareto": "suspensionlab.studies.tune.pareto",
    "suspensionlab.study.robustness": "suspensionlab.studies.robustness",
    "suspensionlab.study.tune": "suspensionlab.studies.tune.study",
    "suspensionlab.study.tune_spec": "suspensionlab.studies.tune.spec",
    "suspensionlab.sweep": "suspensionlab.studies.sweep",
    "suspensionlab.systems": "suspensionlab.sim.systems",
    "suspensionlab.vehicle.arena": "suspensionlab.studies.compare.full",
    "suspensionlab.vehicle.figures": "suspensionlab.figures.vehicle",
    "suspensionlab.zero_dynamics": "suspensionlab.model.zero_dynamics",
}


#: names that left their module in the regrouping: (old module, name) -> the module that has it
MOVED_NAMES: dict[tuple[str, str], str] = {
    **{("suspensionlab.arena", n): "suspensionlab.studies.compare.league"
       for n in ("league", "relative_to_passive")},
    **{("suspensionlab.arena", n): "suspensionlab.model.valve"
       for n in ("rated_current_mA", "RATED_CURRENT_MA", "RATED_FLOW_M3_S", "RATED_DROP_PA")},
    ("suspensionlab.arena", "SETTLE_S"): "suspensionlab.road.events",
    **{("suspensionlab.vehicle.arena", n): "suspensionlab.vehicle.road4"
       for n in ("split_wheels", "parse_full_spec", "full_road")},
    **{("suspensionlab.sweep", n): "suspensionlab.infra.parallel"
       for n in ("connect", "check_scheduler", "SchedulerError", "CONNECT_TIMEOUT")},
    ("suspensionlab.sweep", "atomic_write_text"): "suspensionlab.infra.outdir",
    **{("suspensionlab.results", n): "suspensionlab.infra.outdir"
       for n in ("atomic_write", "atomic_write_text")},
    **{("suspensionlab.params", n): "suspensionlab.infra.checks"
       for n in ("cut", "one_line", "show", "did_you_mean", "show_path", "MAX_MESSAGE")},
    ("suspensionlab.study.tune", "hardware_for"): "suspensionlab.studies.tune.spec",
    ("suspensionlab.experiments", "process_pool"): "suspensionlab.infra.parallel",
}


def _forwarding(name: str, target: ModuleType, package: bool) -> ModuleType:
    """A module of the old name that gives the new module's attributes, and the names that
    moved elsewhere (with a warning naming their new module)."""
    stub = ModuleType(name, target.__doc__)
    if package:
        stub.__path__ = []

    def __getattr__(attr: str):
        home = MOVED_NAMES.get((name, attr))
        if home is not None:
            warnings.warn(f"{name}.{attr} moved to {home}.{attr}", DeprecationWarning,
                          stacklevel=2)
            return getattr(importlib.import_module(home), attr)
        if package:
            try:
                return importlib.import_module(f"{name}.{attr}")
            except ModuleNotFoundError:
                pass
        return getattr(target, attr)

    def __dir__() -> list[str]:
        return sorted(set(dir(target)) | {a for m, a in MOVED_NAMES if m == name})

    stub.__getattr__ = __getattr__  # type: ignore[method-assign]
    stub.__dir__ = __dir__  # type: ignore[method-assign]
    return stub


class _Alias(importlib.abc.Loader):
    def __init__(self, new: str) -> None:
        self.new = new
        self.spec: importlib.machinery.ModuleSpec | None = None

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        # stacklevel 2 is the importing line: the warning machinery skips importlib's frames
        warnings.warn(f"{spec.name} moved to {self.new}; the old path goes in the next "
                      "release", DeprecationWarning, stacklevel=2)
        target = importlib.import_module(self.new)
        package = spec.submodule_search_locations is not None
        if not package and not any(m == spec.name for m, _ in MOVED_NAMES):
            self.spec = target.__spec__
            return target  # the same module object under its old name
        # an old package (its children are aliases too: the import system's
        # setattr(parent, child) must not land on the new package), or a module some of
        # whose names moved elsewhere: a forwarding module of the old name
        return _forwarding(spec.name, target, package)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run: the module was imported at its new place. The import system has
        just set its ``__spec__`` to the old name's; it keeps its own."""
        if self.spec is not None:
            module.__spec__ = self.spec

    def get_code(self, fullname: str):
        """For ``python -m OLD.PATH``: run the new module as ``__main__`` (its relative
        imports need its own package)."""
        return compile(f"import runpy\nrunpy.run_module({self.new!r}, run_name='__main__', "
                       "alter_sys=True)\n", f"<{fullname} moved to {self.new}>", "exec")


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds an old module path of :data:`MOVED` and gives the module at its new path."""

    def find_spec(self, fullname: str, path=None, target=None):
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(new),
                                              is_package=new == "suspensionlab.studies")


def install() -> None:
    """Put :class:`MovedFinder` on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, MovedFinder())  # before the path finder: no second copy
