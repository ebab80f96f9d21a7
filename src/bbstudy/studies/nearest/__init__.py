"""The nearest parameters that reproduce each cheap claim (placeholder docstring)."""
