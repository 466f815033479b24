"""Named parameter sets shipped with suspensionlab (``--params NAME`` on the command line).

A preset is a pair of files in this folder:

- ``NAME.toml``: an ordinary parameter-override file, exactly what ``--params FILE`` takes
  (:func:`suspensionlab.model.params.load_params`: top-level keys or one ``[params]`` table);
- ``NAME.json``: its provenance, a JSON object with at least the keys of
  :data:`PROVENANCE_KEYS` (``spec``, ``seed``, ``study``, ``commit``, ``date``, ``figures``;
  ``null`` where a key does not apply, e.g. a preset that no study produced), and optionally
  ``hardware``, the loop it was made for (``Hardware.model_dump()``; :func:`hardware`).

Adding a preset is adding such a pair: :func:`names` lists every ``*.toml`` here. A name is
letters, digits, ``-`` and ``_`` (no dot, no path separator), so that it can never be read
as a file path (see :func:`resolve`).

Shipped: ``paper``, the paper's Table 2 gains (the defaults of
:class:`~suspensionlab.model.params.Params`).

>>> from suspensionlab import presets
>>> "paper" in presets.names()
True
>>> presets.load("paper").c1
200.0
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from ..hardware import Hardware
from ..infra.checks import did_you_mean, show, show_path, shown
from ..model.params import ParameterError, Params, load_params, make_params

__all__ = ["PROVENANCE_KEYS", "PresetError", "describe_source", "hardware", "load", "names",
           "path", "provenance", "resolve", "source"]

#: The folder of the preset files.
PRESET_DIR = Path(__file__).resolve().parent
#: Keys every provenance file holds.
PROVENANCE_KEYS = ("spec", "seed", "study", "commit", "date", "figures")
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")
_MAX_JSON_BYTES = 2**20


class PresetError(ParameterError):
    """An unknown preset, a broken preset file or an ambiguous ``--params`` value; one line.

    A :class:`~suspensionlab.model.params.ParameterError` (so a ``ValueError``): the command line
    reports it as bad input (exit code 2)."""


def names() -> tuple[str, ...]:
    """The names of the shipped presets, sorted.

    Returns
    -------
    tuple of str
        The stem of every ``*.toml`` in this folder whose name is a valid preset name.
    """
    return tuple(sorted(p.stem for p in PRESET_DIR.glob("*.toml")
                        if _NAME.fullmatch(p.stem) and p.is_file()))


def _unknown(name: object) -> PresetError:
    have = names()
    hint = did_you_mean(name, have)
    return PresetError(f"unknown preset {show(name, 60)}{hint}; the presets are "
                       f"{', '.join(have) or 'none'}")


def path(name: str) -> Path:
    """The parameter file of preset ``name``.

    Parameters
    ----------
    name : str
        A preset name (:func:`names`).

    Raises
    ------
    PresetError
        ``name`` is not a preset (the message lists the presets).
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name) or name not in names():
        raise _unknown(name)
    return PRESET_DIR / f"{name}.toml"


def load(name: str) -> Params:
    """The parameters of preset ``name``: its overrides applied to the defaults.

    Parameters
    ----------
    name : str
        A name of :func:`names`, e.g. ``"paper"`` or ``"hardware-1kHz"``.

    Returns
    -------
    Params

    Raises
    ------
    PresetError
        ``name`` is not a preset (the message lists the presets), or its file is broken (the
        message names the file and the field).

    Examples
    --------
    >>> from suspensionlab.model.params import Params
    >>> load("paper") == Params()
    True
    """
    file = path(name)
    try:
        return load_params(file)
    except ParameterError as err:
        raise PresetError(f"preset {name}: {err}") from None


def provenance(name: str) -> dict[str, Any]:
    """Where preset ``name`` comes from: the JSON object of ``NAME.json``.

    Parameters
    ----------
    name : str
        A preset name (:func:`names`).

    Returns
    -------
    dict
        At least :data:`PROVENANCE_KEYS`: ``spec`` (the tuning spec, or null), ``seed``,
        ``study`` (e.g. the Optuna study name and storage), ``commit`` (of suspensionlab when
        it was made), ``date`` (ISO 8601), ``figures`` (a list of paths in the repository).

    Raises
    ------
    PresetError
        Unknown preset, or a provenance file that is missing, not a JSON object, or without
        one of :data:`PROVENANCE_KEYS` (the message names the file and the keys).

    Examples
    --------
    >>> provenance("paper")["study"] is None  # the paper's gains: no tuning study
    True
    """
    file = path(name).with_suffix(".json")
    shown = show_path(file)
    try:
        with open(file, "rb") as fh:
            raw = fh.read(_MAX_JSON_BYTES + 1)
    except FileNotFoundError:
        raise PresetError(f"preset {name}: its provenance file {shown} is missing") from None
    except OSError as exc:
        raise PresetError(f"preset {name}: cannot read {shown} ({exc.strerror or exc})") \
            from None
    if len(raw) > _MAX_JSON_BYTES:
        raise PresetError(f"preset {name}: {shown} is larger than {_MAX_JSON_BYTES} bytes")
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise PresetError(f"preset {name}: {shown} is not UTF-8 JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise PresetError(f"preset {name}: {shown} must hold a JSON object, not "
                          f"{type(doc).__name__}")
    missing = [k for k in PROVENANCE_KEYS if k not in doc]
    if missing:
        raise PresetError(f"preset {name}: {shown} lacks {', '.join(missing)} (every "
                          f"provenance file holds {', '.join(PROVENANCE_KEYS)})")
    return doc


def hardware(name: str) -> Any:
    """The loop a preset was made for: the optional ``hardware`` key of its provenance, a
    dict of :class:`suspensionlab.hardware.Hardware` fields (``Hardware.model_dump()``).

    Parameters
    ----------
    name : str
        A preset name (:func:`names`).

    Returns
    -------
    Hardware or None
        None if the provenance has no ``hardware`` (or it is null), as for ``paper``.

    Raises
    ------
    PresetError
        The provenance cannot be read, or its ``hardware`` is not a valid Hardware.

    Examples
    --------
    >>> hardware("paper") is None
    True
    """
    doc = provenance(name)
    spec = doc.get("hardware")
    if spec is None:
        return None
    from pydantic import ValidationError


    if not isinstance(spec, dict):
        raise PresetError(f"preset {name}: 'hardware' in its provenance must be an object of "
                          f"Hardware fields (got {type(spec).__name__})")
    try:
        return Hardware(**spec)
    except ValidationError as exc:
        e = exc.errors(include_url=False)[0]
        where = ".".join(str(x) for x in e["loc"]) or "hardware"
        raise PresetError(f"preset {name}: 'hardware' in its provenance: {where}: {e['msg']} "
                          f"(got {show(e.get('input'), 40)})") from None
    except (TypeError, ValueError) as exc:
        raise PresetError(f"preset {name}: 'hardware' in its provenance: {exc}") from None


def _is_bare(text: str) -> bool:
    """No path separator and no suffix: a word that may name a preset."""
    seps = {"/", os.sep, *([os.altsep] if os.altsep else [])}
    return not any(s in text for s in seps) and not Path(text).suffix


def source(value: str | os.PathLike[str]) -> tuple[Literal["file", "preset"], str]:
    """What a ``--params`` value names: ``("file", path)`` or ``("preset", name)``.

    The rule (README, "parameters"):

    1. a value with a path separator or a suffix (``my.toml``, ``./paper``, ``dir/x``) is a
       file, whether or not it exists;
    2. a bare word that is a preset and not an entry of the current folder is the preset;
    3. a bare word that is both a preset and an existing file (or folder) here is refused as
       ambiguous: write ``./NAME`` for the file;
    4. any other bare word is a file (``load_params`` then says if it is missing, and the
       message lists the presets).

    Parameters
    ----------
    value : str or os.PathLike
        A ``--params`` value: a file path or a preset name.

    Raises
    ------
    PresetError
        Rule 3, or a value that is not a string or a path.
    """
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    if not isinstance(value, str):
        raise PresetError(f"a parameter file or preset name must be a string (got "
                          f"{show(value, 40)})")
    if not _is_bare(value) or value not in names():
        return "file", value
    if os.path.lexists(value):
        raise PresetError(f"--params {show_path(value)}: both a file in the current folder and "
                          f"the preset {value}; write ./{value} for the file, or run from "
                          "another folder for the preset")
    return "preset", value


def resolve(value: str | os.PathLike[str]) -> Params:
    """The parameters a ``--params`` value names, by the rule of :func:`source`.

    Parameters
    ----------
    value : str or os.PathLike
        A ``--params`` value: a file path or a preset name.

    Raises
    ------
    ParameterError
        The file cannot be read or holds a bad value, the preset is broken, or the value is
        ambiguous; a bare word that is neither a file nor a preset lists the presets.
    """
    kind, text = source(value)
    if kind == "preset":
        return load(text)
    try:
        return load_params(text)
    except ParameterError as err:
        if _is_bare(text) and not os.path.lexists(text):
            raise PresetError(f"{err}, and {_unknown(text)}") from None
        raise


def describe_source(value: str | os.PathLike[str]) -> str:
    """``"preset NAME"`` or ``"FILE"``, for a message about where parameters came from.

    Parameters
    ----------
    value : str or os.PathLike
        A ``--params`` value: a file path or a preset name.
    """
    kind, text = source(value)
    return f"preset {text}" if kind == "preset" else text


def resolve_params(params: Params | dict | str | Path | None) -> Params:
    """Params from a Params object, a dict of overrides, a TOML file path or a preset name
    (:mod:`suspensionlab.presets`; the rule of :func:`suspensionlab.presets.source`)."""
    if params is None:
        return Params()
    if isinstance(params, Params):
        return params
    if isinstance(params, Mapping):
        return make_params(dict(params))
    if isinstance(params, str):
        return resolve(params)
    if isinstance(params, Path):
        return load_params(params)
    raise TypeError("params must be a Params, a dict of overrides or the path of a TOML file "
                    f"(got {shown(params)})")
