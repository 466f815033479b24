"""suspensionlab.figures."""
