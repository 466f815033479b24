"""``suspensionlab lab``: the whole loop in a browser (docs/lab.md).

:mod:`.core` holds the state (the URL query keys), the checks and the cached runs, with no
web framework; :mod:`.page` the Panel page of one session; :mod:`.server` the server.
Panel and Bokeh are the optional extra ``lab``, imported only where a page is built.
"""

from .core import DEFAULTS, QUERY_KEYS, RunCache, validate
from .server import EXTRA_MISSING, missing_extra, serve

__all__ = ["QUERY_KEYS", "DEFAULTS", "RunCache", "validate", "serve", "missing_extra",
           "EXTRA_MISSING"]
