"""Sphinx configuration of the suspensionlab documentation site.

Build (from the repository root; warnings are errors)::

    sphinx-build -W --keep-going -b html docs/site docs/site/_build/html

This folder is not a Python package (no ``__init__.py``) and is not listed in pyproject's
``packages``, so nothing here is shipped in the wheel; the Markdown chapters stay in docs/,
shipped as ``suspensionlab._docs``, and are included from ``chapters/`` as they are. The API
pages (``api/``) and the gallery (``auto_examples/``) are written at build time.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import os
import pkgutil
import re
import sys
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT / "src"))  # the source tree next to this file, not an install
os.environ.setdefault("MPLBACKEND", "Agg")

from docutils import nodes  # noqa: E402
from sphinx.transforms import SphinxTransform  # noqa: E402

import suspensionlab  # noqa: E402

project = "suspensionlab"
author = "the suspensionlab authors"
copyright = "2026, " + author
release = version = suspensionlab.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "**.ipynb_checkpoints", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.json",
                    "auto_examples/*.md5"]
html_theme = "alabaster"
html_theme_options = {"page_width": "1100px", "sidebar_width": "240px"}
html_title = "suspensionlab"
html_static_path: list[str] = []

# Cross-references that do not resolve (e.g. a docstring naming a type of another library)
# are not warnings; everything else is, and the build runs with -W.
nitpicky = False

# --- MyST: the Markdown chapters ------------------------------------------------------------
myst_heading_anchors = 3  # [text](numerics.md#the-stiff-integrator-ros34pw2) links
myst_enable_extensions = ["dollarmath"]

# --- autodoc / numpydoc ---------------------------------------------------------------------
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"  # the numpydoc Parameters sections carry the types
autodoc_inherit_docstrings = False  # an override without a docstring shows none
autosummary_generate = False  # the tables link to the objects documented in api/*.rst
numpydoc_show_class_members = False  # members are documented by autodoc, once
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()  # tests/test_docstrings.py checks Parameters

# --- sphinx-gallery: examples/plot_*.py -----------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"__init__\.py",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "reset_modules": ("matplotlib",),
    "plot_gallery": "True",
    "abort_on_example_error": True,
    # run every example at every build, changed or not: an example that a change of the
    # package breaks must fail the build (tests/test_docs_site.py), not be served from cache
    "run_stale_examples": True,
}

# --- the API pages ---------------------------------------------------------------------------
#: the subpackages, in the order of the reference (one page each)
API_PACKAGES = ("road", "model", "controllers", "sim", "hardware", "presets", "scoring",
                "vehicle", "studies", "gym", "figures", "numerics", "infra", "apps")
API_DIR = HERE / "api"


def _modules(package: str) -> list[str]:
    """``package`` and every module below it, depth first; private ones (``_x``) left out."""
    mod = importlib.import_module(package)
    out = [package]
    for info in sorted(pkgutil.iter_modules(mod.__path__), key=lambda i: (i.ispkg, i.name)):
        if info.name.startswith("_"):
            continue
        name = f"{package}.{info.name}"
        out += _modules(name) if info.ispkg else [name]
    return out


def _defined_and_imported(module) -> tuple[set[str], dict[str, str]]:
    """The names a module's own source defines at top level, and those it imports from
    another module of the package (name -> that module)."""
    tree = ast.parse(Path(module.__file__).read_text())
    own: set[str] = set()
    imported: dict[str, str] = {}
    base = module.__name__ if hasattr(module, "__path__") else module.__name__.rpartition(".")[0]
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            own.add(node.name)
        elif isinstance(node, ast.Assign):
            own |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            own.add(node.target.id)
        elif isinstance(node, ast.ImportFrom) and node.level:
            parts = base.split(".")
            parent = ".".join(parts[: len(parts) - node.level + 1])
            src = f"{parent}.{node.module}" if node.module else parent
            for alias in node.names:
                imported[alias.asname or alias.name] = src
    return own, imported


def _canonical(module, name: str) -> str | None:
    """Where the object ``module.name`` is documented: the module that defines it (a
    submodule a face re-exports is documented as itself)."""
    obj = getattr(module, name, None)
    if inspect.ismodule(obj):
        return obj.__name__
    own, imported = _defined_and_imported(module)
    if name in own:
        return f"{module.__name__}.{name}"
    if name in imported:
        return _canonical(importlib.import_module(imported[name]), name)
    return None


def _section(module_name: str) -> str:
    """The reST of one module: its docstring and members, and the table of its face."""
    module = importlib.import_module(module_name)
    lines = [module_name, "-" * len(module_name), ""]
    public = getattr(module, "__all__", None)
    if public is None:  # no __all__: autodoc takes the documented names the module defines
        lines += [f".. automodule:: {module_name}", "   :members:", ""]
        return "\n".join(lines)
    own, _ = _defined_and_imported(module)
    mine = [n for n in public if n in own]
    elsewhere = [(n, _canonical(module, n)) for n in public if n not in own
                 and not n.startswith("__")]
    lines += [f".. automodule:: {module_name}"]
    lines += [f"   :members: {', '.join(mine)}"] if mine else ["   :no-members:"]
    lines.append("")
    if elsewhere:
        # currentmodule None: the table's entries are full names, not relative to this module
        lines += [".. rubric:: The public face (``__all__``), documented where defined", "",
                  ".. currentmodule:: None", "", ".. autosummary::", "   :nosignatures:", ""]
        lost = [n for n, target in elsewhere if target is None]
        if lost:  # a face name the generator cannot trace would silently vanish
            raise RuntimeError(f"{module_name}.__all__: cannot find where {lost} are defined")
        lines += [f"   ~{target}" for _, target in elsewhere]
        lines.append("")
    return "\n".join(lines)


def write_api_pages(app=None) -> None:
    """Write api/index.rst and one page per subpackage (every module, one section each)."""
    API_DIR.mkdir(exist_ok=True)
    pages = ["suspensionlab"] + [f"suspensionlab.{p}" for p in API_PACKAGES]
    found = {f"suspensionlab.{i.name}" for i in pkgutil.iter_modules(suspensionlab.__path__)
             if i.ispkg and not i.name.startswith("_")}
    missing = found - set(pages)
    if missing:  # a new subpackage gets a page: list it in API_PACKAGES
        raise RuntimeError(f"API_PACKAGES does not list {sorted(missing)}")
    index = ["API reference", "=============", "",
             "One page per subpackage; each module has a section with its public names "
             "(its ``__all__`` where it has one). The names re-exported by a package's "
             "public face are listed there and documented where they are defined.", "",
             ".. toctree::", "   :maxdepth: 1", ""]
    index += [f"   {p}" for p in pages]
    _write(API_DIR / "index.rst", "\n".join(index) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for page in pages:
            if page == "suspensionlab":
                mods = ["suspensionlab", "suspensionlab.api"]
            else:
                mods = _modules(page)
            head = f"{page}\n{'=' * len(page)}\n\n"
            body = "\n".join(_section(m) for m in mods)
            _write(API_DIR / f"{page}.rst", head + _strip_first_heading(body, page))


def _strip_first_heading(body: str, page: str) -> str:
    """The page's own module section needs no second heading under the page title."""
    return re.sub(rf"\A{re.escape(page)}\n-+\n\n", "", body)


def _write(path: Path, text: str) -> None:
    """Write only when changed, so that Sphinx rebuilds only what changed."""
    if not path.is_file() or path.read_text() != text:
        path.write_text(text)


# --- the Markdown chapters: raw-HTML anchors ----------------------------------------------------
_ANCHOR = re.compile(r'^<a id="([A-Za-z0-9_-]+)">(</a>)?$')


class HtmlAnchors(SphinxTransform):
    """Make the chapters' ``<a id="e14"></a>`` anchors Sphinx targets.

    The chapters are also read on GitHub and embedded in the report, which is why they
    carry raw-HTML anchors; MyST does not see raw HTML, so ``[E14](errata.md#e14)`` would
    be an unresolved link. Each such anchor becomes an id (and a label named
    ``<doc>-<id>``) of the section whose heading holds it, and the raw node is dropped
    (the section carries the id now). It runs before the domains collect the labels
    (priority 850).
    """

    default_priority = 840

    def apply(self, **kwargs) -> None:
        doctree = self.document
        if not self.env.docname.startswith("chapters/"):
            return
        for raw in list(doctree.findall(nodes.raw)):
            m = _ANCHOR.match(raw.astext().strip())
            if not m or "html" not in raw.get("format", ""):
                continue
            anchor = m.group(1)
            target = raw.parent
            if isinstance(target, nodes.title):
                target = target.parent
            label = f"{self.env.docname.replace('/', '-')}-{anchor}"
            if anchor not in target["ids"]:
                target["ids"].append(anchor)
            target["names"].append(label)
            doctree.ids[anchor] = target
            doctree.nameids[label] = anchor
            doctree.nametypes[label] = True
            parent = raw.parent
            i = parent.index(raw)
            nxt = parent[i + 1] if i + 1 < len(parent) else None
            if isinstance(nxt, nodes.raw) and nxt.astext().strip() == "</a>":
                parent.remove(nxt)  # MyST parses <a id="x"></a> as two raw nodes
            parent.remove(raw)


# --- pydantic models: their fields are their parameters ------------------------------------------
def _pydantic_fields(app, what, name, obj, options, lines) -> None:
    """Append the fields of a pydantic model (description, unit, evidence label) as its
    Parameters, unless its docstring has a Parameters section of its own."""
    try:
        from pydantic import BaseModel
    except ImportError:  # pragma: no cover
        return
    if what != "class" or not (isinstance(obj, type) and issubclass(obj, BaseModel)):
        return
    if any(line.strip() == "Parameters" for line in lines):
        return
    fields = obj.model_fields
    if not fields:
        return
    lines += ["", "Parameters", "----------"]
    for fname, field in fields.items():
        extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
        tags = "; ".join(str(extra[k]) for k in ("unit", "label") if extra.get(k))
        default = "" if field.is_required() else f", default {field.get_default()!r}"
        lines.append(f"{fname} : {_annotation(field.annotation)}{default}")
        desc = (field.description or "").strip() or "(undocumented)"
        if tags:  # the unit and the evidence label (docs/model.md, "Evidence labels")
            desc += f" [{tags}]"
        lines += [f"    {line}" for line in desc.splitlines()]


def _annotation(annotation) -> str:
    text = getattr(annotation, "__name__", None) or str(annotation)
    return text.replace("typing.", "").replace("NoneType", "None")


# --- plain-text absolute values ---------------------------------------------------------------
_LITERAL = re.compile(r"(``.+?``|`[^`]+`)")


def _escape_bars(app, what, name, obj, options, lines) -> None:
    """Escape ``|`` outside literals, so that ``max |xs|`` reads as an absolute value.

    The docstrings are also read with ``help()``, where ``|PL|`` is the natural way to write
    an absolute value; in reStructuredText it would be a substitution reference (an error).
    suspensionlab's docstrings use no substitutions, so every bar outside inline literals,
    literal blocks (after ``::``) and doctest blocks (``>>>``) is made a plain character.
    """
    literal_indent: int | None = None
    doctest = False
    for i, line in enumerate(lines):
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if doctest:
            if not stripped:
                doctest = False
            continue
        if literal_indent is not None:
            if not stripped or indent > literal_indent:
                continue
            literal_indent = None
        if stripped.startswith(">>>"):
            doctest = True
            continue
        if "|" in line:
            parts = _LITERAL.split(line)
            lines[i] = "".join(p if j % 2 else re.sub(r"(?<!\\)\|", r"\\|", p)
                               for j, p in enumerate(parts))
        if stripped.endswith("::"):
            literal_indent = indent


def setup(app):
    app.connect("builder-inited", write_api_pages)
    app.add_transform(HtmlAnchors)
    app.connect("autodoc-process-docstring", _pydantic_fields, priority=400)
    app.connect("autodoc-process-docstring", _escape_bars, priority=450)
    return {"parallel_read_safe": True}
