"""The perception worker: detector and tracker in their own thread, fed one frame at a time.

Frames arrive through a :class:`LatestFrame` slot that holds at most one
frame: a frame the worker has not started on when the next one arrives is
dropped and counted, so perception always works on the newest image and
never falls behind without bound. Results and failures go back to the event
loop through a callback the app provides (``loop.call_soon_threadsafe``).
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from perception.tracker import TrackerConfig, WildLiveTracker, run_detector
from perception.types import Detection, Track, Window

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CapturedFrame:
    """One camera frame and the app-clock time at which it was captured."""

    index: int
    capture_time_s: float
    image: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class PerceptionResult:
    frame: CapturedFrame
    tracks: tuple[Track, ...]
    latency_s: float


@dataclass(frozen=True)
class PerceptionFailure:
    frame_index: int
    error: str


class Detector(Protocol):
    def detect_windows(self, frame: np.ndarray, windows: list[Window]) -> list[list[Detection]]: ...

    def detect_sliced(self, frame: np.ndarray) -> list[Detection]: ...


def lower_thread_priority(nice: int) -> None:
    """Make the calling thread ``nice`` steps nicer (Linux: per thread), so time-critical threads win the CPU."""
    if nice <= 0:
        return
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + nice))
    except (AttributeError, OSError) as exc:
        log.debug("cannot lower thread priority: %s", exc)


class LatestFrame:
    """A thread-safe hand-off of one frame; putting over an untaken frame drops it."""

    def __init__(self) -> None:
        self._frame: CapturedFrame | None = None
        self._cond = threading.Condition()
        self._closed = False
        self.dropped = 0

    def put(self, frame: CapturedFrame) -> None:
        with self._cond:
            if self._frame is not None:
                self.dropped += 1
            self._frame = frame
            self._cond.notify()

    def take(self, timeout_s: float) -> CapturedFrame | None:
        """The newest frame, or None after ``timeout_s`` or once closed."""
        with self._cond:
            if self._frame is None and not self._closed:
                self._cond.wait(timeout_s)
            frame, self._frame = self._frame, None
            return frame

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    @property
    def closed(self) -> bool:
        return self._closed


class PerceptionWorker:
    """Runs detector + WildLive tracker on frames from ``slot`` until stopped or it fails.

    ``select_frame``, when given, is told each frame index before detection
    (a simulator's ground-truth detector answers for a given frame). A worker
    that raises reports a :class:`PerceptionFailure` and ends; the app starts
    a new one, which begins a fresh tracker.
    """

    def __init__(
        self,
        slot: LatestFrame,
        detector: Detector,
        tracker_config: TrackerConfig,
        deliver: Callable[[PerceptionResult | PerceptionFailure], None],
        select_frame: Callable[[int], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        nice: int = 0,
    ) -> None:
        self.slot = slot
        self.detector = detector
        self.tracker_config = tracker_config
        self.deliver = deliver
        self.select_frame = select_frame
        self.clock = clock
        self.nice = nice
        self.processed = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> "PerceptionWorker":
        self._thread = threading.Thread(target=self._run, name="perception", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        lower_thread_priority(self.nice)
        tracker: WildLiveTracker | None = None
        frame_number = 0
        while not self._stop.is_set():
            frame = self.slot.take(timeout_s=0.2)
            if frame is None:
                if self.slot.closed:
                    return
                continue
            try:
                if tracker is None:
                    height, width = frame.image.shape[:2]
                    tracker = WildLiveTracker((width, height), self.tracker_config)
                frame_number += 1
                if self.select_frame is not None:
                    self.select_frame(frame.index)
                windows = tracker.plan_windows(frame_number)
                tracks = tracker.update(frame.image, run_detector(self.detector, frame.image, windows))
            except Exception as exc:  # any failure of detector or tracker: report, end, be restarted
                log.exception("perception failed on frame %d", frame.index)
                self.deliver(PerceptionFailure(frame.index, f"{type(exc).__name__}: {exc}"))
                return
            self.processed += 1
            self.deliver(PerceptionResult(frame, tuple(tracks), self.clock() - frame.capture_time_s))
