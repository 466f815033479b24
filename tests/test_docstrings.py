"""Every public callable documents exactly its parameters (numpydoc ``Parameters``).

In the spirit of python-control's ``test_docstrings`` / ``test_parameter_docs``: for every
function, class and public method reachable from the public faces below (a package's or
module's ``__all__`` where it has one, otherwise the public names it defines), each argument
of the signature (``self`` and ``cls`` aside) is documented in the ``Parameters`` section of
the docstring, parsed with numpydoc's ``docscrape``, and no documented parameter is missing
from the signature. ``*args`` and ``**kwargs`` may be written with or without their stars.

Classes: the constructor's arguments are documented in the class docstring (numpydoc's
convention) or in ``__init__``'s; the fields of a dataclass or a named tuple may be documented
under ``Attributes`` instead, and those of a pydantic model by their ``Field(description=...)``.
The constructor is checked where the class defines it (its own ``__init__``, or the fields of
a dataclass, named tuple or pydantic model); an exception that inherits its constructor is not.
Compiled (numba) functions are checked through the Python function they compile.

A numpydoc parse warning (an unknown section, a section out of order, ...) is a failure too.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import pkgutil
import warnings

import pytest

docscrape = pytest.importorskip("numpydoc.docscrape",
                                reason="the docs extra (numpydoc) is missing")

#: the public faces: each package and every module below it
FACES = ("suspensionlab", "suspensionlab.road", "suspensionlab.sim", "suspensionlab.controllers",
         "suspensionlab.hardware", "suspensionlab.presets", "suspensionlab.scoring",
         "suspensionlab.vehicle", "suspensionlab.studies", "suspensionlab.gym")



def _modules(name: str) -> list[str]:
    """``name`` and, for a package other than the top one, every public module below it."""
    module = importlib.import_module(name)
    out = [name]
    if hasattr(module, "__path__") and name != "suspensionlab":
        for info in pkgutil.iter_modules(module.__path__):
            if not info.name.startswith("_"):
                out += _modules(f"{name}.{info.name}")
    return out


def _public(module) -> list[tuple[str, object]]:
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n, v in vars(module).items()
                 if not n.startswith("_") and getattr(v, "__module__", None) == module.__name__]
    return [(n, getattr(module, n)) for n in names if not n.startswith("__")]


def _python_function(obj):
    """The Python function behind a numba dispatcher; the object itself otherwise."""
    return getattr(obj, "py_func", obj)


def _owner(obj) -> str:
    return getattr(_python_function(obj), "__module__", "") or ""


def _is_documentable(obj) -> bool:
    obj = _python_function(obj)
    return inspect.isclass(obj) or inspect.isfunction(obj)


def _collect() -> list[tuple[str, object]]:
    """(qualified name, object): every public function and class once, by where it is
    defined, and every public method of those classes."""
    seen: dict[int, tuple[str, object]] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for face in FACES:
            for name in _modules(face):
                for _, obj in _public(importlib.import_module(name)):
                    owner = _owner(obj)
                    if not _is_documentable(obj) or not owner.startswith("suspensionlab"):
                        continue
                    qual = f"{owner}.{_python_function(obj).__qualname__}"
                    seen.setdefault(id(obj), (qual, obj))
    out = []
    for qual, obj in sorted(seen.values(), key=lambda item: item[0]):
        out.append((qual, obj))
        if inspect.isclass(obj):
            for name, member in vars(obj).items():
                if name.startswith("_"):
                    continue
                if isinstance(member, (classmethod, staticmethod)):
                    member = member.__func__
                # a method defined here (not one a base library injects, e.g. pydantic's
                # model_post_init)
                if (inspect.isfunction(_python_function(member))
                        and _owner(member).startswith("suspensionlab")):
                    out.append((f"{qual}.{name}", member))
    return out


CALLABLES = _collect()


def _names(section) -> list[str]:
    out = []
    for param in section:
        out += [n.strip().replace("\\", "").lstrip("*") for n in param.name.split(",")]
    return [n for n in out if n]


def _parse(obj, kind: str):
    """numpydoc's reading of a docstring, and the warnings it gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        doc = (docscrape.ClassDoc(obj, config={"show_class_members": False}) if kind == "class"
               else docscrape.FunctionDoc(obj))
    return doc, [str(w.message) for w in caught if issubclass(w.category, UserWarning)]


def _fields(cls) -> tuple[list[str], set[str]] | None:
    """(field names, fields documented by the class itself) of a dataclass, named tuple or
    pydantic model; None for any other class."""
    try:
        from pydantic import BaseModel
    except ImportError:  # pragma: no cover
        BaseModel = ()  # noqa: N806
    if isinstance(BaseModel, type) and issubclass(cls, BaseModel):
        fields = cls.model_fields
        return list(fields), {n for n, f in fields.items() if (f.description or "").strip()}
    if dataclasses.is_dataclass(cls):
        return [f.name for f in dataclasses.fields(cls) if f.init], set()
    if issubclass(cls, tuple) and hasattr(cls, "_fields"):
        return list(cls._fields), set()
    return None


def _expected(qual: str, obj) -> tuple[list[str], list[str], list[str]]:
    """(signature's parameters, documented parameters, numpydoc warnings) of one callable."""
    if inspect.isclass(obj):
        doc, problems = _parse(obj, "class")
        documented = _names(doc["Parameters"])
        fields = _fields(obj)
        if fields is not None:
            names, self_documented = fields
            # Attributes may also list properties and other attributes of the class
            attributes = [a for a in _names(doc["Attributes"])
                          if a in names or not hasattr(obj, a)]
            documented += attributes + sorted(self_documented - set(documented + attributes))
            return names, documented, problems
        if "__init__" not in vars(obj):
            return [], [], problems  # an inherited constructor is documented where defined
        init_doc, init_problems = _parse(obj.__init__, "function")
        documented += _names(init_doc["Parameters"])
        sig = inspect.signature(obj.__init__)
        problems += init_problems
    else:
        func = _python_function(obj)
        doc, problems = _parse(func, "function")
        documented = _names(doc["Parameters"])
        sig = inspect.signature(func)
    params = [p.name for p in sig.parameters.values() if p.name not in ("self", "cls")]
    return params, documented, problems


@pytest.mark.parametrize("qual, obj", CALLABLES, ids=[q for q, _ in CALLABLES])
def test_parameters_are_documented(qual, obj):
    params, documented, problems = _expected(qual, obj)
    missing = [p for p in params if p not in documented]
    unknown = [d for d in documented if d not in params]
    duplicated = sorted({d for d in documented if documented.count(d) > 1})
    assert not problems, f"{qual}: numpydoc cannot read the docstring: {problems}"
    assert not missing, f"{qual}: parameters not in the docstring's Parameters: {missing}"
    assert not unknown, f"{qual}: documented but not in the signature: {unknown}"
    assert not duplicated, f"{qual}: documented twice: {duplicated}"


def test_the_faces_are_covered():
    """The collection reaches every face."""
    owners = {_owner(obj) for _, obj in CALLABLES}
    for face in FACES:
        assert any(o == face or o.startswith(face + ".") for o in owners), face
    assert len(CALLABLES) > 200
