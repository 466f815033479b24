"""suspensionlab.studies.compare."""
