"""suspensionlab.apps."""
