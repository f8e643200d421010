"""Reading and writing MOTChallenge text files."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TextIO

import numpy as np

from perception.types import Track

MOT_COLUMNS = 10


class MotFormatError(ValueError):
    """A MOT file line is malformed; the message is ``file:line: reason``."""


def read_mot(path: Path | str, min_columns: int = 7) -> np.ndarray:
    """Rows of ``frame,id,x,y,w,h,score,...`` as a float array, one row per line.

    Columns past the tenth are dropped; missing trailing columns up to ten are
    filled with -1 so every row has ten values.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such MOT file")
    rows: list[list[float]] = []
    with path.open("rb") as handle:
        for number, line in enumerate(handle, start=1):
            try:
                text = line.decode("utf-8").strip()
            except UnicodeDecodeError:
                raise MotFormatError(f"{path}:{number}: not UTF-8 text; is this a MOT file?") from None
            if not text or text.startswith("#"):
                continue
            fields = [f for f in text.replace(" ", "").split(",") if f != ""]
            if len(fields) < min_columns:
                raise MotFormatError(
                    f"{path}:{number}: expected at least {min_columns} comma-separated values, got {len(fields)}"
                )
            try:
                values = [float(f) for f in fields[:10]]
            except ValueError:
                raise MotFormatError(f"{path}:{number}: non-numeric value in {_excerpt(text)}") from None
            if not np.all(np.isfinite(values)):
                raise MotFormatError(f"{path}:{number}: non-finite value in {_excerpt(text)}")
            if values[0] < 1 or values[0] != int(values[0]):
                raise MotFormatError(f"{path}:{number}: frame must be an integer >= 1, got {fields[0]}")
            if values[4] < 0 or values[5] < 0:
                raise MotFormatError(f"{path}:{number}: negative box size in {_excerpt(text)}")
            values += [-1.0] * (10 - len(values))
            rows.append(values)
    if not rows:
        return np.zeros((0, MOT_COLUMNS))
    return np.asarray(rows, dtype=np.float64)


def _excerpt(text: str, limit: int = 80) -> str:
    """The line as quoted in an error: escaped, and cut short, so a binary file still gives one short line."""
    shown = repr(text)
    return shown if len(shown) <= limit else f"{shown[:limit]}..."


def format_mot_row(frame: int, track_id: int, box_xyxy, score: float, extra=(-1, -1, -1)) -> str:
    x1, y1, x2, y2 = box_xyxy
    return _line((frame, track_id, x1, y1, x2 - x1, y2 - y1, score, *extra))


def mot_rows(frame: int, boxes: np.ndarray) -> np.ndarray:
    """MOT rows ``frame, id, x, y, w, h, score, -1, -1, -1`` of (N, 6) ``x1, y1, x2, y2, id, score`` boxes."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    rows = np.full((len(boxes), MOT_COLUMNS), -1.0)
    rows[:, 0] = frame
    rows[:, 1] = boxes[:, 4]
    rows[:, 2:4] = boxes[:, 0:2]
    rows[:, 4:6] = boxes[:, 2:4] - boxes[:, 0:2]
    rows[:, 6] = boxes[:, 5]
    return rows


def track_rows(frame: int, tracks: Iterable[Track]) -> np.ndarray:
    """MOT rows of ``tracks`` on ``frame``."""
    return mot_rows(frame, np.array([[*t.box, t.track_id, t.score] for t in tracks], dtype=np.float64))


def stack_rows(blocks: list[np.ndarray]) -> np.ndarray:
    """One MOT array of the per-frame blocks (an empty one without any)."""
    return np.concatenate(blocks) if blocks else np.zeros((0, MOT_COLUMNS))


def write_mot(handle: TextIO, rows: np.ndarray) -> None:
    """Write MOT rows (``frame, id, x, y, w, h, score, ...``, ten columns) as text lines."""
    for row in rows:
        handle.write(_line(row) + "\n")


def _line(row) -> str:
    frame, track_id, x, y, w, h, score, *extra = row
    tail = ",".join(f"{v:g}" for v in extra)
    return f"{int(frame)},{int(track_id)},{x:.2f},{y:.2f},{w:.2f},{h:.2f},{score:.4f},{tail}"
