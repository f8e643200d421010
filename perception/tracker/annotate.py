"""Drawing tracks, their points and the probed windows onto a frame."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from perception.types import Track, Window, WindowKind

CONFIDENT = (60, 220, 60)
SPURIOUS = (0, 165, 255)
WINDOW = (255, 160, 40)


def annotate(frame: np.ndarray, tracks: Sequence[Track], windows: Sequence[Window], scale: float = 1.0) -> np.ndarray:
    """A copy of ``frame`` resized by ``scale``: confident tracks green, spurious orange, windows blue."""
    image = frame if scale == 1.0 else cv2.resize(frame, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    image = np.ascontiguousarray(image).copy()
    thick = max(1, round(2 * scale * max(frame.shape[:2]) / 1080))
    for window in windows:
        x1, y1, x2, y2 = (int(round(v * scale)) for v in window.box)
        if window.kind is WindowKind.FULL:
            x2, y2 = x2 - 1, y2 - 1
        cv2.rectangle(image, (x1, y1), (x2, y2), WINDOW, thick)
    for track in tracks:
        colour = CONFIDENT if track.confident else SPURIOUS
        x1, y1, x2, y2 = (int(round(v * scale)) for v in track.box)
        cv2.rectangle(image, (x1, y1), (x2, y2), colour, thick)
        label = f"{track.track_id}" + ("" if track.confident else "?")
        cv2.putText(image, label, (x1, max(0, y1 - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.5 * thick, colour, thick)
        for x, y in track.points:
            cv2.circle(image, (int(round(x * scale)), int(round(y * scale))), thick + 1, colour, -1)
    return image
