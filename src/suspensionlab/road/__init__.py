"""Roads: the one namespace for every road a run can drive (docs/roads.md).

A :class:`Road` is xr(t), vr(t) in m and m/s, evaluated by compiled code (:func:`road_eval`).

- the paper's Cases 1-4: :func:`case`;
- ISO 8608 random roads: :func:`iso8608` (the synthesis and PSD in :mod:`.iso`);
- events at a speed: :func:`bump`, :func:`pothole`, :func:`step` (:mod:`.events`);
- :func:`sinusoid`, :func:`bump_window` (the paper's raised-cosine window in time),
  :func:`flat`;
- measured roads: :func:`from_csv`, :func:`from_samples`;
- the spec strings of ``compare`` and ``sweep`` (``iso:C@20``, ``bump:0.05x2.5@20``, ...):
  :func:`parse_road_spec`, :class:`RoadSpec`.
"""

from .events import RoadSpec, bump, parse_road_spec, pothole, step
from .iso import iso8608
from .profile import Road, bump_window, case, flat, from_csv, from_samples, road_eval, sinusoid

__all__ = ["Road", "road_eval", "case", "iso8608", "bump", "pothole", "step", "sinusoid",
           "bump_window", "flat", "from_csv", "from_samples", "RoadSpec", "parse_road_spec"]
