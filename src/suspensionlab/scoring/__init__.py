"""suspensionlab.scoring."""
