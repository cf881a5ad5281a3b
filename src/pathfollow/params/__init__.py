"""Parameter objects (lowest layer)."""
