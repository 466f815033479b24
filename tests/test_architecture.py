"""The package's layout as a contract: one-way floors, no circle, no private name across
modules, faces that say what is public (docs/architecture.md)."""

from __future__ import annotations

import ast
import importlib
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

import suspensionlab

SRC = Path(suspensionlab.__file__).parent
ROOT = SRC.parents[1]


def _modules():
    yield "suspensionlab", SRC / "__init__.py"
    for m in pkgutil.walk_packages(suspensionlab.__path__, "suspensionlab."):
        if m.name == "suspensionlab.__main__":  # importing it runs the command line
            continue
        path = SRC.joinpath(*m.name.split(".")[1:])
        yield m.name, (path / "__init__.py" if m.ispkg else path.with_suffix(".py"))


def test_the_layers_contract_holds():
    """import-linter's layers contract of pyproject.toml (imports inside functions count)."""
    # this interpreter's own script first: another lint-imports on PATH may not see the package
    own = Path(sys.executable).with_name("lint-imports")
    exe = str(own) if own.exists() else shutil.which("lint-imports")
    out = subprocess.run([exe, "--config", str(ROOT / "pyproject.toml")], cwd=ROOT,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "1 kept, 0 broken" in out.stdout


def test_no_import_circle_among_modules():
    """No module reaches itself through the package's own imports (grimp's graph, which
    counts the imports inside functions too)."""
    g = grimp.build_graph("suspensionlab")
    mods = sorted(g.modules)
    circles = []
    for m in mods:
        for n in g.find_modules_directly_imported_by(m):
            # n imports ... m back? (the package faces import their own submodules: a face
            # is not a circle unless a submodule imports the face)
            if g.chain_exists(importer=n, imported=m):
                circles.append((m, n, g.find_shortest_chain(importer=n, imported=m)))
    assert not circles, circles[:5]


def test_no_import_inside_a_function():
    """The package's own modules are imported at the top of a module, where a reader sees
    them; none is imported inside a function (the old way to dodge a circle)."""
    found = []
    for name, path in _modules():
        tree = ast.parse(path.read_text())
        for fn in ast.walk(tree):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for node in ast.walk(fn):
                    if isinstance(node, ast.ImportFrom) and (
                            node.level or (node.module or "").startswith("suspensionlab")):
                        found.append(f"{name}:{node.lineno}")
                    elif isinstance(node, ast.Import) and any(
                            a.name.split(".")[0] == "suspensionlab" for a in node.names):
                        found.append(f"{name}:{node.lineno}")
    assert not found, found


def test_no_private_name_is_imported_from_another_module():
    found = []
    for name, path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "")
                                                      .startswith("suspensionlab")):
                for a in node.names:
                    if a.name.startswith("_") and a.name != "__version__":
                        found.append(f"{name}:{node.lineno} {a.name}")
    assert not found, found


def test_every_package_has_a_face_and_no_face_hides_a_module():
    """Each package says what is public (``__all__`` or a docstring listing its modules), and
    no name it binds shadows one of its submodules (``import suspensionlab.x.y as m`` must
    give the module)."""
    for m in pkgutil.walk_packages(suspensionlab.__path__, "suspensionlab."):
        if not m.ispkg:
            continue
        pkg = importlib.import_module(m.name)
        assert pkg.__doc__ and len(pkg.__doc__) > 40, f"{m.name} has no face"
        for sub in pkgutil.iter_modules(pkg.__path__):
            obj = getattr(pkg, sub.name, None)
            if obj is not None:
                assert getattr(obj, "__name__", None) == f"{m.name}.{sub.name}", (
                    f"{m.name}.{sub.name} is hidden by {obj!r}")


def test_every_name_in_a_face_exists():
    for name, _ in _modules():
        mod = importlib.import_module(name)
        for n in getattr(mod, "__all__", ()):
            assert hasattr(mod, n), f"{name}.__all__ names {n!r}, which it does not define"


@pytest.mark.parametrize("old,new", [("suspensionlab.iso8608", "suspensionlab.road.iso"),
                                     ("suspensionlab.events", "suspensionlab.road.events"),
                                     ("suspensionlab.discrete", "suspensionlab.sim.sampled")])
def test_old_import_paths_work_for_one_release_with_a_warning(old, new):
    code = (f"import warnings, importlib\nwarnings.simplefilter('error')\n"
            f"import suspensionlab\ntry:\n    importlib.import_module({old!r})\n"
            "except DeprecationWarning as w:\n    print('W', w)\n"
            f"warnings.simplefilter('ignore')\nm = importlib.import_module({old!r})\n"
            f"print(m.__name__, m is importlib.import_module({new!r}), m.__spec__.name)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    warned, same = out.stdout.splitlines()
    # the first warning names the first moved part of the path (suspensionlab.study)
    assert warned.startswith("W ") and "moved to suspensionlab." in warned
    assert same == f"{new} True {new}"


def test_every_move_is_listed_and_lands_on_a_real_module():
    from suspensionlab.infra.moved import MOVED

    readme = (ROOT / "README.md").read_text()
    for old, new in MOVED.items():
        importlib.import_module(new)
        assert f"`{old}`" in readme, f"README does not list the move of {old}"


def test_the_warning_of_an_old_path_is_shown_at_the_importing_line(tmp_path):
    """Under Python's default filters a DeprecationWarning is shown for code run as
    __main__: the warning must be attributed to the user's import line, not to importlib."""
    script = tmp_path / "old.py"
    script.write_text("import suspensionlab.iso8608\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert f"{script}:1: DeprecationWarning: suspensionlab.iso8608 moved" in out.stderr


def test_an_old_module_whose_names_moved_forwards_them():
    code = ("import warnings\nwarnings.simplefilter('ignore')\n"
            "from suspensionlab.arena import compare, league, rated_current_mA\n"
            "from suspensionlab.studies.compare import league as L, run\n"
            "from suspensionlab.model import valve\n"
            "print(compare is run.compare, league is L.league, "
            "rated_current_mA is valve.rated_current_mA)\n"
            "import suspensionlab.study.tune\n"
            "import suspensionlab.studies.tune as T, suspensionlab.studies.tune.spec as S\n"
            "print(T.__name__, S.__name__)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "True", "True", "suspensionlab.studies.tune",
                                  "suspensionlab.studies.tune.spec"]
