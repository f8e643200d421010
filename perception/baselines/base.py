"""What every baseline tracker offers: one ``update`` call per frame."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from perception.baselines.geometry import check_detections


class BaselineTracker(ABC):
    """A tracker fed the detections of one frame at a time, every frame, empty ones included."""

    name: str

    def update(self, detections: np.ndarray) -> np.ndarray:
        """Track boxes of this frame as an (M, 5) array of x1, y1, x2, y2, track_id.

        ``detections`` is an (N, 5) array of x1, y1, x2, y2, score; N may be 0.
        Rows come in ascending track id; ids start at 1 for each tracker instance.
        """
        return self.update_scored(detections)[:, :5]

    def update_scored(self, detections: np.ndarray) -> np.ndarray:
        """Like ``update`` with a sixth column: the track's score where the reference
        tracker reports one (ByteTrack), 1 otherwise."""
        outputs = self._step(check_detections(detections))
        rows = np.zeros((len(outputs), 6))
        for row, (box, track_id, score) in zip(rows, outputs):
            row[:4] = box
            row[4] = track_id
            row[5] = score
        return rows[np.argsort(rows[:, 4], kind="stable")]

    @abstractmethod
    def _step(self, detections: np.ndarray) -> list[tuple[np.ndarray, int, float]]:
        """Advance one frame on checked detections; (box, track id, score) of each output track."""


def require(condition: bool, message: str) -> None:
    """Raise ValueError with ``message`` when a constructor argument is out of range."""
    if not condition:
        raise ValueError(message)
