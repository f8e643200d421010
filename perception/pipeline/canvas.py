"""BGR images for the detector, converted only where the planned windows look.

The detector takes a whole-frame BGR array and crops its windows from it, so
the pipeline paints just those windows into a reused frame-sized buffer. A
canvas stays with its detection job until the result is back, so the pool
hands out a new one while others are in flight.
"""

from __future__ import annotations

import numpy as np

from perception.frames import PlanarFrame
from perception.types import Window, WindowKind


class CanvasPool:
    """Frame-sized BGR buffers, reused once returned."""

    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = width, height
        self._free: list[np.ndarray] = []
        self.allocated = 0

    def take(self) -> np.ndarray:
        if self._free:
            return self._free.pop()
        self.allocated += 1
        return np.zeros((self.height, self.width, 3), np.uint8)

    def give(self, canvas: np.ndarray | None) -> None:
        if canvas is not None and canvas.shape == (self.height, self.width, 3):
            self._free.append(canvas)


def paint(frame: PlanarFrame, windows: list[Window], canvas: np.ndarray) -> np.ndarray:
    """``canvas`` with the BGR pixels of every window of ``frame`` (the whole frame for a FULL window)."""
    if frame.is_bgr:
        return frame.bgr()
    width, height = frame.width, frame.height
    if any(w.kind is WindowKind.FULL for w in windows):
        return frame.bgr_region(0, 0, width, height, out=canvas)
    for w in windows:
        x0, y0 = min(w.x, width), min(w.y, height)
        x1, y1 = min(w.x + w.width, width), min(w.y + w.height, height)
        if x1 > x0 and y1 > y0:
            frame.bgr_region(x0, y0, x1, y1, out=canvas[y0:y1, x0:x1])
    return canvas
