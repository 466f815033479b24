"""suspensionlab.studies.tune."""
