"""suspensionlab.road."""
