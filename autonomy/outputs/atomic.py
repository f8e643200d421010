"""Crash-safe file writes: whole-file replacement and durable appends."""

from __future__ import annotations

import json
import os
from pathlib import Path

from autonomy.outputs.jsonable import to_jsonable


def fsync_directory(directory: Path) -> None:
    """Make a rename or a new file in ``directory`` survive a power loss."""
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_text(path: Path | str, text: str) -> None:
    """Replace ``path`` with ``text`` so a reader sees either the old or the new file, never a torn one."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    fsync_directory(path.parent)


def atomic_write_json(path: Path | str, value: object) -> None:
    atomic_write_text(path, json.dumps(to_jsonable(value), indent=2, allow_nan=False) + "\n")


class AppendFile:
    """A line-oriented file written in whole lines.

    Lines are buffered in memory and written with one ``os.write`` per flush,
    so a SIGKILL leaves only complete lines behind (a partial line can only
    come from a full disk, and readers skip a last line without a newline).
    A failed write keeps the unwritten bytes for the next flush.
    """

    def __init__(self, path: Path, header: str | None = None) -> None:
        self.path = path
        existed = path.exists() and path.stat().st_size > 0
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        self._pending = bytearray()
        if header is not None and not existed:
            self.append(header)

    def append(self, line: str) -> None:
        self._pending += line.encode("utf-8") + b"\n"

    @property
    def pending_bytes(self) -> int:
        return len(self._pending)

    def flush(self, sync: bool = True) -> None:
        while self._pending:
            written = os.write(self._fd, self._pending)
            del self._pending[:written]
        if sync:
            os.fsync(self._fd)

    def close(self) -> None:
        try:
            self.flush()
        finally:
            os.close(self._fd)
