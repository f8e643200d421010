"""Errors the CLI reports as one line, without a traceback, and the exit codes every command uses.

| outcome                                                                  | code |
|--------------------------------------------------------------------------|------|
| success                                                                  | 0    |
| the command ran and a check failed (preflight FAIL, demo limits, an upload left queued) | 1 |
| usage, config or input error                                             | 2    |
| interrupted                                                              | 130  |
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    OK = 0
    CHECK_FAILED = 1
    USAGE = 2  # argparse's own usage errors exit 2 as well
    INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a Ctrl-C


class CliError(Exception):
    """A user-facing failure: printed without a traceback, exit code 2."""


class CheckFailed(Exception):
    """The command ran and a check it makes failed: printed as one line, exit code 1."""


def os_error_line(error: OSError) -> str:
    """An OSError the commands did not catch, as one line naming its file (``[Errno 17] File exists: 'x'`` reads worse)."""
    if error.filename is None or error.strerror is None:
        return str(error)
    names = f"{error.filename} -> {error.filename2}" if error.filename2 else str(error.filename)
    return f"{names}: {error.strerror}"
