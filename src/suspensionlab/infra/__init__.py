"""suspensionlab.infra."""
