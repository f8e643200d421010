"""LabelMe annotations (the WildLive dataset's format) to MOT ground truth.

Each frame is one LabelMe JSON file. Every animal is a shape whose ``points`` outline
it (a polygon, or a rectangle given by two corners) and whose ``group_id`` is its
track id; ``label`` is the species. The frame number is the last run of digits in the
file name (``DJI_0117_000042.json`` is frame 42), or in ``imagePath`` when the file name
has none. Point-like shapes (``point``, ``line``, ``linestrip``), such as the
dataset's point trajectories, are not animals and are skipped.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path, PurePath

import numpy as np

from perception.motio import write_mot

_BOX_SHAPES = {"polygon", "rectangle", "circle", "mask"}
_SKIPPED_SHAPES = {"point", "points", "line", "linestrip"}
_DIGITS = re.compile(r"(\d+)(?!.*\d)")


class LabelmeError(ValueError):
    """A LabelMe file cannot be converted; the message starts with the file's path."""


@dataclass(frozen=True)
class LabelmeSequence:
    """MOT ground-truth rows ``frame, id, x, y, w, h, 1, -1, -1, -1`` sorted by frame and id,
    the species of each track id, and how many annotation files were read."""

    rows: np.ndarray
    species: dict[int, str]
    num_files: int

    @property
    def num_tracks(self) -> int:
        return len(self.species)

    @property
    def num_frames(self) -> int:
        return len(np.unique(self.rows[:, 0]))


def read_labelme_dir(directory: Path | str, frame_offset: int = 0) -> LabelmeSequence:
    """Convert every ``*.json`` file directly inside ``directory``.

    ``frame_offset`` is added to each file's frame number, e.g. 1 for files numbered
    from 0, since MOT frames start at 1.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise FileNotFoundError(f"{directory}: no such LabelMe directory")
    files = sorted(directory.glob("*.json"))
    if not files:
        raise LabelmeError(f"{directory}: no LabelMe .json files in this directory")
    rows: list[list[float]] = []
    species: dict[int, str] = {}
    frame_files: dict[int, Path] = {}
    for path in files:
        document = _load(path)
        frame = _frame_number(path, document) + frame_offset
        if frame < 1:
            raise LabelmeError(f"{path}: frame {frame} < 1; MOT frames start at 1 (use a frame offset)")
        if frame in frame_files:
            raise LabelmeError(f"{path}: frame {frame} is also {frame_files[frame].name}")
        frame_files[frame] = path
        seen_ids: set[int] = set()
        for track_id, label, (x1, y1, x2, y2) in _animals(path, document):
            if track_id in seen_ids:
                raise LabelmeError(f"{path}: group_id {track_id} is used by two shapes in one frame")
            seen_ids.add(track_id)
            species.setdefault(track_id, label)
            rows.append([frame, track_id, x1, y1, x2 - x1, y2 - y1, 1, -1, -1, -1])
    table = np.asarray(rows, dtype=np.float64).reshape(-1, 10)
    table = table[np.lexsort((table[:, 1], table[:, 0]))]
    return LabelmeSequence(rows=table, species=dict(sorted(species.items())), num_files=len(files))


def write_mot_gt(sequence: LabelmeSequence, path: Path | str) -> None:
    """Write the rows as a MOT ground-truth text file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as handle:
        write_mot(handle, sequence.rows)


def _load(path: Path) -> dict:
    try:
        document = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise LabelmeError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(document, dict) or not isinstance(document.get("shapes"), list):
        raise LabelmeError(f"{path}: not a LabelMe file (no 'shapes' list)")
    return document


def _frame_number(path: Path, document: dict) -> int:
    for name in (path.stem, PurePath(str(document.get("imagePath") or "")).stem):
        match = _DIGITS.search(name)
        if match:
            return int(match.group(1))
    raise LabelmeError(f"{path}: no frame number in the file name or imagePath")


def _animals(path: Path, document: dict):
    """(track id, label, box) of each animal shape in one file."""
    for index, shape in enumerate(document["shapes"]):
        where = f"{path}: shape {index}"
        if not isinstance(shape, dict):
            raise LabelmeError(f"{where}: expected an object, got {type(shape).__name__}")
        kind = shape.get("shape_type") or "polygon"
        if kind in _SKIPPED_SHAPES:
            continue
        if kind not in _BOX_SHAPES:
            raise LabelmeError(f"{where}: unsupported shape_type {kind!r}")
        label = shape.get("label")
        if not isinstance(label, str) or not label:
            raise LabelmeError(f"{where}: missing label")
        track_id = shape.get("group_id")
        if isinstance(track_id, bool) or not isinstance(track_id, int) or track_id < 0:
            raise LabelmeError(f"{where} ({label}): group_id must be the track id, an integer >= 0, got {track_id!r}")
        yield track_id, label, _box(where, kind, _points(where, shape.get("points")))


def _points(where: str, points) -> np.ndarray:
    try:
        array = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise LabelmeError(f"{where}: points must be a list of [x, y] pairs") from None
    if array.ndim != 2 or array.shape[1] != 2 or len(array) == 0:
        raise LabelmeError(f"{where}: points must be a list of [x, y] pairs, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise LabelmeError(f"{where}: points must be finite")
    return array


def _box(where: str, kind: str, points: np.ndarray) -> tuple[float, float, float, float]:
    if kind == "circle":
        if len(points) != 2:
            raise LabelmeError(f"{where}: a circle needs 2 points (centre, rim), got {len(points)}")
        (cx, cy), (rx, ry) = points
        radius = math.hypot(rx - cx, ry - cy)
        x1, y1, x2, y2 = cx - radius, cy - radius, cx + radius, cy + radius
    else:
        if kind == "polygon" and len(points) < 3:
            raise LabelmeError(f"{where}: a polygon needs at least 3 points, got {len(points)}")
        if kind != "polygon" and len(points) != 2:
            raise LabelmeError(f"{where}: a {kind} needs 2 corner points, got {len(points)}")
        (x1, y1), (x2, y2) = points.min(axis=0), points.max(axis=0)
    if x2 <= x1 or y2 <= y1:
        raise LabelmeError(f"{where}: the points enclose no area ({x1:g},{y1:g})-({x2:g},{y2:g})")
    return float(x1), float(y1), float(x2), float(y2)
