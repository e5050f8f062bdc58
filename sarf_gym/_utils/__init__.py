"""Private helpers: argument validation, optional dependencies, provenance stamps, the old import paths."""
