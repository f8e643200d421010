"""Errors the CLI reports as one line, without a traceback."""


class CliError(Exception):
    """A user-facing failure: printed without a traceback, exit code 2."""
