"""``python -m suspensionlab``: the same command line as ``suspensionlab``."""

from .apps.cli import app

app()
