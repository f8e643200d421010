"""What TrackingPipeline drives: a tracker that plans where to detect and is updated with what was found.

WildLiveTracker is one (``perception.tracker``); SORT, ByteTrack and OC-SORT are
others through ``perception.baselines.BaselineAdapter``. A tracker is made for
one frame size by a ``TrackerFactory``, since where it asks for detections
depends on the frame.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Protocol, runtime_checkable

import numpy as np

from perception.types import Detection, Track, Window

DetectionsByWindow = Mapping[Window, list[Detection]] | Iterable[tuple[Window, list[Detection]]]


class Tracker(Protocol):
    """Tracks animals from frame to frame, one update per frame."""

    @property
    def frame_number(self) -> int:
        """Frames consumed so far (1-based numbering: the next frame is ``frame_number + 1``)."""
        ...

    def plan_windows(self, frame_number: int) -> list[Window]:
        """Where to detect on frame ``frame_number``; a FULL window asks for sliced detection of the whole frame."""
        ...

    def update(self, frame: np.ndarray, detections_by_window: DetectionsByWindow) -> list[Track]:
        """Move on to ``frame`` (BGR or grey) with the detections found in the planned windows; the live tracks."""
        ...

    def take_spurious(self) -> list[int]:
        """Ids of tracks ended as false detections since the last call (none for a tracker that cannot tell)."""
        ...

    def reset(self) -> None:
        """Forget every track: the next frame starts a new sequence."""
        ...


@runtime_checkable
class LateDetectionTracker(Tracker, Protocol):
    """A tracker that takes a frame's detections after later frames: what the threaded pipeline needs."""

    @property
    def windows_per_frame(self) -> float:
        """The re-detection windows it plans per frame, on average."""
        ...

    def advance(self, frame: np.ndarray) -> int:
        """Move the tracks to ``frame`` without detections; its frame number, for apply_detections."""
        ...

    def apply_detections(self, frame_number: int, detections_by_window: DetectionsByWindow) -> list[Track]:
        """Apply detections computed on the earlier frame ``frame_number``; the live tracks."""
        ...

    def tracks(self) -> list[Track]:
        """The live tracks now."""
        ...


def detection_pairs(detections_by_window: DetectionsByWindow) -> list[tuple[Window, list[Detection]]]:
    """(window, detections) pairs, from a mapping or from pairs."""
    items = detections_by_window.items() if isinstance(detections_by_window, Mapping) else detections_by_window
    return [(window, list(dets)) for window, dets in items]


TrackerFactory = Callable[[tuple[int, int]], Tracker]
"""Makes a tracker for frames of (width, height) pixels."""
