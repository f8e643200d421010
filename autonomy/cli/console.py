"""The console log, written for people: INFO and up on stderr, and the MAVSDK core's chatter kept off it.

MAVSDK's C++ core prints its own coloured ``[Debug]``/``[Info]`` lines to
stdout, which would mix with a command's output. They are routed into the
``mavsdk`` logger instead: a run's log file keeps them; the console shows
only its warnings and errors, or everything with ``-v``.
"""

from __future__ import annotations

import contextlib
import logging
import sys
from collections.abc import Iterator

MAVSDK_LOGGER = "mavsdk"
FORMAT = "%(levelname)s %(name)s: %(message)s"


def configure_console(verbose: bool) -> None:
    """Log to stderr at INFO (DEBUG with ``verbose``), unless the host (a test runner) has configured logging."""
    root = logging.getLogger()
    if root.handlers:
        return
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(FORMAT))
    if not verbose:
        handler.addFilter(quiet_mavsdk)
    root.addHandler(handler)
    root.setLevel(logging.DEBUG if verbose else logging.INFO)


def quiet_mavsdk(record: logging.LogRecord) -> bool:
    """Keep the MAVSDK core's debug and info lines off the console; its warnings and errors stay."""
    return record.name != MAVSDK_LOGGER or record.levelno >= logging.WARNING


@contextlib.contextmanager
def mavsdk_core_log() -> Iterator[None]:
    """Route the MAVSDK core's own log lines into the ``mavsdk`` logger while the block runs."""
    import mavsdk

    logger = logging.getLogger(MAVSDK_LOGGER)
    # Its debug lines are the record of what the link did: the run's log file (INFO and up) keeps them.
    levels = {
        mavsdk.LogLevel.DEBUG: logging.INFO,
        mavsdk.LogLevel.INFO: logging.INFO,
        mavsdk.LogLevel.WARN: logging.WARNING,
        mavsdk.LogLevel.ERROR: logging.ERROR,
    }

    def forward(level: mavsdk.LogLevel, message: str, file: str | None, line: int) -> bool:
        logger.log(levels[level], "%s", message, extra={"mavsdk_level": level.name})
        return True  # the core prints nothing itself

    mavsdk.log_subscribe(forward)
    try:
        yield
    finally:
        mavsdk.log_unsubscribe()
