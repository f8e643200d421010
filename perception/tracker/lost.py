"""Confirmed animals the tracker lost, kept for a while so that the animal keeps its id when it is found again.

A tracklet ends when its points are lost or when the accumulator runs out:
an animal walking behind another, or one the detector misses a few probes in
a row. The animal is still there, and the next detection of it would start a
new id. So a confirmed tracklet that ends is kept here, its box carried frame
by frame by the camera's motion and the animal's own last motion, and an
unmatched detection near that prediction (within ``reid_max_distance`` body
sides, association.body_distance) takes the old id back instead of a new one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.tracker.association import body_distance
from perception.tracker.camera_motion import CameraMotion
from perception.types import Box


@dataclass
class LostTrack:
    track_id: int
    lost_frame: int
    sightings: int
    # the animal's own motion over the ground, pixels a frame
    velocity: np.ndarray
    # frame number -> the predicted box on that frame, from the frame it was lost on
    boxes: dict[int, np.ndarray] = field(default_factory=dict)


class LostTracks:
    """The recently lost confirmed tracks and where each animal is expected to be now."""

    def __init__(self, max_frames: int, max_distance: float) -> None:
        self.max_frames = max_frames
        self.max_distance = max_distance
        self._lost: list[LostTrack] = []

    def add(self, track_id: int, frame: int, box: Box, velocity: np.ndarray, sightings: int) -> None:
        if self.max_frames == 0:
            return
        track = LostTrack(track_id, frame, sightings, np.asarray(velocity, np.float64).copy())
        track.boxes[frame] = np.asarray(box, np.float64)
        self._lost.append(track)

    def advance(self, frame: int, camera: CameraMotion, oldest: int) -> None:
        """Carry every prediction to ``frame``; forget tracks lost too long ago and boxes older than ``oldest``."""
        kept = []
        for track in self._lost:
            if frame - track.lost_frame > self.max_frames:
                continue
            last = track.boxes[max(track.boxes)]
            corners = camera.moved(last.reshape(2, 2).astype(np.float32)).astype(np.float64)
            moved = corners.reshape(4) + np.tile(track.velocity, 2)
            track.boxes = {k: b for k, b in track.boxes.items() if k >= oldest}
            track.boxes[frame] = moved
            kept.append(track)
        self._lost = kept

    def claim(self, frame: int, box: Box) -> LostTrack | None:
        """The lost track predicted nearest ``box`` on ``frame`` (body_distance at most ``max_distance``), removed.

        A track often ends because its points slid off the animal onto the ground, and then its last motion
        and box lag the animal by most of a body length: IoU would miss it.
        """
        best, best_distance = None, self.max_distance
        for track in self._lost:
            predicted = track.boxes.get(frame)
            if predicted is None:
                continue
            distance = body_distance(box, tuple(predicted))
            if distance <= best_distance:
                best, best_distance = track, distance
        if best is not None:
            self._lost.remove(best)
        return best
