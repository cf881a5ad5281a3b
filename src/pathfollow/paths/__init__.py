"""Reference paths: arc-length parametrisation, builders and projection."""
