"""``python -m suspensionlab``: the same command line as ``suspensionlab``."""

from .cli import app

app()
