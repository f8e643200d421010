"""A baseline (SORT, ByteTrack, OC-SORT) as a perception.tracking.Tracker.

The baselines plan nothing: the adapter asks for sliced detection of the
whole frame on every frame, the paper's baseline set-up, and reports each
output box as a confident Track. The baselines keep no class and no points.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from perception.baselines.base import BaselineTracker
from perception.tracking import DetectionsByWindow, detection_pairs
from perception.types import Track, Window, WindowKind

NO_CLASS = -1


class BaselineAdapter:
    """Runs the baseline tracker ``make()`` returns on frames of ``frame_size`` (width, height)."""

    def __init__(self, frame_size: tuple[int, int], make: Callable[[], BaselineTracker]) -> None:
        self.width, self.height = int(frame_size[0]), int(frame_size[1])
        self._make = make
        self.reset()

    @property
    def frame_number(self) -> int:
        return self._frame

    def reset(self) -> None:
        self.baseline: BaselineTracker = self._make()
        self._frame = 0
        self._first_seen: dict[int, int] = {}

    def plan_windows(self, frame_number: int) -> list[Window]:
        return [Window(0, 0, self.width, self.height, WindowKind.FULL)]

    def update(self, frame: np.ndarray, detections_by_window: DetectionsByWindow) -> list[Track]:
        self._frame += 1
        found = [d for _, dets in detection_pairs(detections_by_window) for d in dets]
        boxes = np.array([[*d.box, d.score] for d in found], dtype=np.float64).reshape(-1, 5)
        tracks = []
        for x1, y1, x2, y2, track_id, score in self.baseline.update_scored(boxes):
            if not (x2 > x1 and y2 > y1):
                continue
            first = self._first_seen.setdefault(int(track_id), self._frame)
            tracks.append(
                Track(
                    track_id=int(track_id),
                    box=(x1, y1, x2, y2),
                    class_id=NO_CLASS,
                    class_name="",
                    points=np.zeros((0, 2), np.float32),
                    score=float(score),
                    confident=True,
                    age=self._frame - first,
                )
            )
        return tracks

    def take_spurious(self) -> list[int]:
        return []
