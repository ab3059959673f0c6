"""Helpers shared by the test folders (on the path through pyproject's pytest `pythonpath`)."""
