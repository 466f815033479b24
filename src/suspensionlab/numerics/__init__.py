"""suspensionlab.numerics."""
