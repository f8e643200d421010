"""Structured JSON-lines logging that rotates by size."""

from __future__ import annotations

import json
import logging
import logging.handlers
import traceback
from datetime import datetime, timezone
from pathlib import Path

from autonomy.outputs.config import OutputsConfig
from autonomy.outputs.jsonable import to_jsonable

# Attributes every LogRecord has; anything else was passed with ``extra=`` and is logged as a field.
_STANDARD_ATTRIBUTES = frozenset(vars(logging.LogRecord("", 0, "", 0, "", None, None))) | {"message", "asctime"}


class JsonLinesFormatter(logging.Formatter):
    """One JSON object per record: time_utc, level, logger, message, the ``extra`` fields and any exception."""

    def format(self, record: logging.LogRecord) -> str:
        entry: dict[str, object] = {
            "time_utc": datetime.fromtimestamp(record.created, timezone.utc).isoformat(timespec="milliseconds"),
            "level": record.levelname,
            "logger": record.name,
            "message": record.getMessage(),
        }
        for key, value in vars(record).items():
            if key not in _STANDARD_ATTRIBUTES and key not in entry:
                try:
                    entry[key] = to_jsonable(value)
                except TypeError:
                    entry[key] = repr(value)
        if record.exc_info:
            entry["exception"] = "".join(traceback.format_exception(*record.exc_info)).rstrip()
        return json.dumps(entry, allow_nan=False, separators=(",", ":"))


def rotating_json_handler(path: Path | str, settings: OutputsConfig) -> logging.handlers.RotatingFileHandler:
    """A handler writing JSON lines to ``path``, rotated to ``path.1`` … when it would exceed ``log_max_bytes``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handler = logging.handlers.RotatingFileHandler(
        path, maxBytes=settings.log_max_bytes, backupCount=settings.log_backup_count, encoding="utf-8"
    )
    handler.setFormatter(JsonLinesFormatter())
    return handler


def attach_json_log(
    path: Path | str, settings: OutputsConfig, logger: logging.Logger | None = None, level: int = logging.INFO
) -> logging.handlers.RotatingFileHandler:
    """Add a rotating JSON-lines handler to ``logger`` (default: the root logger); detach it with removeHandler."""
    handler = rotating_json_handler(path, settings)
    handler.setLevel(level)
    (logger or logging.getLogger()).addHandler(handler)
    return handler
