"""``annotated.mp4``: the run's kept video with every track and window of each frame drawn on it.

Frame k of ``video.mp4`` is the run's frame k; ``frame_tracks.txt`` and ``windows.csv`` say what perception
reported and where it looked on it, ``frames.csv`` when it was captured.
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

import numpy as np

from perception.detector.coco import COCO_NAMES
from perception.frames import SourceError, VideoWriter, open_source
from perception.motio import read_mot
from perception.tracker.annotate import annotate
from perception.types import Track, Window, WindowKind

from autonomy.outputs import layout
from autonomy.report.figures import ReportError

KEPT_VIDEO = "video.mp4"
ANNOTATED_MP4 = "annotated.mp4"
MAX_WIDTH = 1920


def kept_video(run_dir: Path, summary: dict[str, object]) -> Path | None:
    """The run's frames: the demo's ``video.mp4``, or the recording a replay read (``summary["recording"]``)."""
    path = run_dir / KEPT_VIDEO
    if path.is_file():
        return path
    recording = summary.get("recording")
    return Path(recording) if isinstance(recording, str) and Path(recording).exists() else None


def write_annotated(run_dir: Path, summary: dict[str, object], progress=None) -> Path:
    """Draw the run's tracks on its kept frames; ReportError where the run kept none."""
    source_path = kept_video(run_dir, summary)
    if source_path is None:
        raise ReportError(f"{run_dir}: the run kept no {KEPT_VIDEO} to annotate (wildlive demo --keep-video)")
    tracks = _tracks_by_frame(run_dir / layout.FRAME_TRACKS_TXT)
    windows = _windows_by_frame(run_dir / layout.WINDOWS_CSV)
    times = _times_by_frame(run_dir / layout.FRAMES_CSV)
    try:
        source = open_source(source_path)
    except SourceError as exc:
        raise ReportError(str(exc)) from None
    out = run_dir / ANNOTATED_MP4
    partial = out.with_suffix(".part.mp4")
    writer = VideoWriter(partial, source.fps or 5.0, preset="ultrafast")
    try:
        for index, _, frame in source:
            scale = min(1.0, MAX_WIDTH / frame.shape[1])
            writer.write(annotate(frame, tracks.get(index, []), windows.get(index, []), scale, index, times.get(index)))
            if progress is not None:
                progress(index)
    finally:
        writer.close()
        source.close()
    partial.replace(out)
    return out


def _tracks_by_frame(path: Path) -> dict[int, list[Track]]:
    by_frame: dict[int, list[Track]] = defaultdict(list)
    if not path.is_file():
        return by_frame
    for row in read_mot(path):
        class_id = int(row[8])
        name = COCO_NAMES[class_id] if 0 <= class_id < len(COCO_NAMES) else ""
        box = (row[2], row[3], row[2] + row[4], row[3] + row[5])
        by_frame[int(row[0])].append(
            Track(
                track_id=int(row[1]),
                box=box,
                class_id=class_id,
                class_name=name,
                points=np.zeros((0, 2)),
                score=float(row[6]),
                confident=bool(row[7] == 1),
                age=0,
            )
        )
    return by_frame


def _windows_by_frame(path: Path) -> dict[int, list[Window]]:
    by_frame: dict[int, list[Window]] = defaultdict(list)
    if not path.is_file():
        return by_frame
    with path.open(newline="") as handle:
        for row in csv.DictReader(handle):
            by_frame[int(row["frame"])].append(
                Window(int(row["x"]), int(row["y"]), int(row["width"]), int(row["height"]), WindowKind(row["kind"]))
            )
    return by_frame


def _times_by_frame(path: Path) -> dict[int, float]:
    if not path.is_file():
        return {}
    with path.open(newline="") as handle:
        return {int(row["frame"]): float(row["time_s"]) for row in csv.DictReader(handle)}
