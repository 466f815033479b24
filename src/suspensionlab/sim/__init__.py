"""suspensionlab.sim."""
