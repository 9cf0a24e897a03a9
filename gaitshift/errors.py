"""Errors that are the user's to fix: the CLI prints them as one line and exits with code 2."""


class GaitshiftError(Exception):
    """A user mistake (bad parameter, unwritable path, malformed model file)."""
