"""suspensionlab.model."""
