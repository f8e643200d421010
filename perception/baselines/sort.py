"""SORT (Bewley et al., 2016): a Kalman box filter per track, Hungarian matching on IoU.

Behaviour follows abewley/sort: a track is reported while it was matched this frame
and has ``min_hits`` consecutive matches (or during the first ``min_hits`` frames of
the sequence), its box being the Kalman state after the update; it is deleted after
more than ``max_age`` frames without a match.
"""

from __future__ import annotations

import numpy as np

from perception.baselines.assignment import gated_max_assignment
from perception.baselines.base import BaselineTracker, require
from perception.baselines.geometry import iou, xysr_to_xyxy, xyxy_to_xysr
from perception.baselines.kalman import BoxFilter


class _SortTrack:
    def __init__(self, box: np.ndarray, track_id: int) -> None:
        self.filter = BoxFilter(xyxy_to_xysr(box))
        self.track_id = track_id
        self.frames_since_update = 0
        self.hit_streak = 0

    def predict(self) -> np.ndarray:
        state = self.filter.state
        if state[6] + state[2] <= 0:  # the area would turn negative
            state[6] *= 0.0
        self.filter.predict()
        if self.frames_since_update > 0:
            self.hit_streak = 0
        self.frames_since_update += 1
        return xysr_to_xyxy(self.filter.state)

    def update(self, box: np.ndarray) -> None:
        self.frames_since_update = 0
        self.hit_streak += 1
        self.filter.update(xyxy_to_xysr(box))

    @property
    def box(self) -> np.ndarray:
        return xysr_to_xyxy(self.filter.state)


class SortTracker(BaselineTracker):
    """SORT with the reference defaults ``max_age=1``, ``min_hits=3``, ``iou_threshold=0.3``."""

    name = "sort"

    def __init__(self, max_age: int = 1, min_hits: int = 3, iou_threshold: float = 0.3) -> None:
        require(int(max_age) == max_age and max_age >= 0, f"max_age must be an integer >= 0, got {max_age}")
        require(int(min_hits) == min_hits and min_hits >= 0, f"min_hits must be an integer >= 0, got {min_hits}")
        require(0.0 <= iou_threshold <= 1.0, f"iou_threshold must be in [0, 1], got {iou_threshold}")
        self.max_age = int(max_age)
        self.min_hits = int(min_hits)
        self.iou_threshold = float(iou_threshold)
        self._tracks: list[_SortTrack] = []
        self._frame_count = 0
        self._last_id = 0

    def _step(self, detections: np.ndarray) -> list[tuple[np.ndarray, int, float]]:
        self._frame_count += 1
        predicted = [track.predict() for track in self._tracks]
        alive = [not np.any(np.isnan(box)) for box in predicted]
        self._tracks = [t for t, ok in zip(self._tracks, alive) if ok]
        predicted_boxes = np.asarray([b for b, ok in zip(predicted, alive) if ok]).reshape(-1, 4)

        if self._tracks:
            assignment = gated_max_assignment(iou(detections, predicted_boxes), self.iou_threshold)
            for det, trk in assignment.matches:
                self._tracks[trk].update(detections[det, :4])
            unmatched = assignment.unmatched_rows
        else:
            unmatched = np.arange(len(detections))
        for det in unmatched:
            self._last_id += 1
            self._tracks.append(_SortTrack(detections[det, :4], self._last_id))

        outputs = []
        for track in self._tracks:
            confirmed = track.hit_streak >= self.min_hits or self._frame_count <= self.min_hits
            if track.frames_since_update < 1 and confirmed:
                outputs.append((track.box, track.track_id, 1.0))
        self._tracks = [t for t in self._tracks if t.frames_since_update <= self.max_age]
        return outputs
