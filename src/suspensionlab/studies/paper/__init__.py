"""suspensionlab.studies.paper."""
