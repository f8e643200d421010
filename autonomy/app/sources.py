"""Frame sources as the app consumes them: ``read()`` gives ``(index, capture_time_s, image)`` or None at the end.

``capture_time_s`` is on the app's clock, so telemetry can be interpolated to
the instant the frame was taken. A live camera is stamped when the frame is
read; a simulator that renders at a known pose stamps its own frames.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from perception.frames import FrameSource

Frame = tuple[int, float, np.ndarray]


class AppFrameSource(Protocol):
    def read(self) -> Frame | None: ...

    def close(self) -> None: ...


class StampedSource:
    """A perception frame source (camera, RTSP, file, folder) stamped with the app clock on arrival.

    A file plays at its own frame rate (``realtime``), as a camera would deliver it.
    """

    def __init__(self, source: FrameSource, clock: Callable[[], float] = time.monotonic, realtime: bool = True):
        self.source = source
        self.clock = clock
        self.realtime = realtime and source.frame_count is not None
        self._frames = iter(source)
        self._next_due: float | None = None

    def read(self) -> Frame | None:
        try:
            index, _, image = next(self._frames)
        except StopIteration:
            return None
        if self.realtime and self.source.fps > 0:
            now = self.clock()
            self._next_due = now if self._next_due is None else max(self._next_due + 1.0 / self.source.fps, now - 1.0)
            if self._next_due > now:
                time.sleep(self._next_due - now)
        return index, self.clock(), image

    def close(self) -> None:
        self.source.close()
