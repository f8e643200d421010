"""What a detector offers the tracker: detections in windows of a frame, or sliced over all of it.

The frame's context travels with each call, so a detector that answers from
something other than the pixels (the simulator's ground truth, recorded
detections) knows which frame it is asked about without being told beforehand.
perception.detector exports both names; they live outside that package so
that the tracker and the pipeline do not load onnxruntime to name them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from perception.types import Detection, Window


@dataclass(frozen=True)
class FrameContext:
    """Which source frame a detection call is about: its 1-based index and its time in seconds."""

    index: int
    seconds: float = 0.0

    def __post_init__(self) -> None:
        if self.index < 1:
            raise ValueError(f"frame index must be >= 1, got {self.index}")


class Detector(Protocol):
    """Detects animals in a BGR frame; OnnxDetector is the real one."""

    def detect_windows(self, frame: np.ndarray, windows: list[Window], context: FrameContext) -> list[list[Detection]]:
        """Detections in frame pixels for each window, one list per window in order."""
        ...

    def detect_sliced(self, frame: np.ndarray, context: FrameContext) -> list[Detection]:
        """Detections over the whole frame, one per animal."""
        ...
