"""The perception worker: the camera-rate TrackingPipeline in its own thread, fed from the newest frame.

Frames arrive through a :class:`LatestFrame` slot that holds at most one
frame: a frame the worker has not started on when the next one arrives is
dropped and counted, so perception always works on the newest image and
never falls behind without bound (the tracker then just sees a larger motion).

The worker runs perception.pipeline.TrackingPipeline over the frames it takes.
Threaded (the default), the tracks are moved on by LK on every frame in the
worker thread while the detector runs beside it in the pipeline's detection
thread; a detection is applied on the frame it was computed on and carried to
the current one. So at 4K a frame waits for LK, not for a detector call, and
fewer frames are dropped than when each one waited for its detections.
``PipelineConfig(threaded=False)`` detects inline, one frame after the other.

Results and failures go back to the event loop through a callback the app
provides (``loop.call_soon_threadsafe``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from perception.detection import Detector
from perception.frames import FrameSource, PlanarFrame
from perception.pipeline.config import PipelineConfig
from perception.pipeline.pipeline import TrackingPipeline
from perception.tracker import TrackerConfig
from perception.types import Track, Window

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
    spurious_ids: tuple[int, ...] = ()  # ended by the tracker as false detections (FrameResult.spurious_ids)
    windows: tuple[Window, ...] = ()  # where the detector looked on this frame


@dataclass(frozen=True)
class PerceptionFailure:
    frame_index: int
    error: str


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


class _SlotFrames(FrameSource):
    """The frames taken from ``slot`` as a FrameSource, under their camera indices.

    Camera indices skip where the slot dropped a frame and do not start at 1 for a
    restarted worker; the tracker plans by its own count of the frames it saw, and
    the detector is told the camera index. ``captured`` maps an index back to its frame.
    """

    def __init__(self, slot: LatestFrame, stop: threading.Event) -> None:
        super().__init__()
        self.name = "camera slot"
        self.fps = 0.0
        self.frame_count = None
        self.slot = slot
        self.stop = stop
        self.captured: dict[int, CapturedFrame] = {}
        self.current: CapturedFrame | None = None

    def planar(self) -> Iterator[tuple[int, float, PlanarFrame]]:
        while not self.stop.is_set():
            frame = self.slot.take(timeout_s=0.2)
            if frame is None:
                if self.slot.closed:
                    return
                continue
            self.current = frame
            self.captured[frame.index] = frame
            yield frame.index, frame.capture_time_s, PlanarFrame.from_bgr(frame.image)


class PerceptionWorker:
    """Runs the tracking pipeline (detector + WildLive tracker) on frames from ``slot`` until stopped or it fails.

    The detector is told each frame's camera index with the call (a simulator's
    ground-truth detector answers for a given frame); in the threaded pipeline it
    is called from the detection thread. A worker that raises, or whose detector raises, reports a
    :class:`PerceptionFailure` and ends; the app starts a new one, which begins
    a fresh tracker. ``pipeline_config`` chooses threaded or synchronous
    detection and how late detections are timed (AppConfig.pipeline).
    """

    def __init__(
        self,
        slot: LatestFrame,
        detector: Detector,
        tracker_config: TrackerConfig,
        deliver: Callable[[PerceptionResult | PerceptionFailure], None],
        clock: Callable[[], float] = time.monotonic,
        nice: int = 0,
        pipeline_config: PipelineConfig | None = None,
    ) -> None:
        self.slot = slot
        self.detector = detector
        self.tracker_config = tracker_config
        self.pipeline_config = pipeline_config or PipelineConfig()
        self.deliver = deliver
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
        """Ends the worker and the pipeline's detection thread (it is joined as the pipeline closes)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        # On Linux a thread starts with its creator's nice value (checked with os.getpriority), so the
        # pipeline's detection (and decode) threads, started from this one, are lowered too.
        lower_thread_priority(self.nice)
        source = _SlotFrames(self.slot, self._stop)
        try:
            pipeline = TrackingPipeline(self.detector, self.tracker_config, self.pipeline_config)
            with contextlib.closing(pipeline.run(source)) as results:
                for result in results:
                    frame = source.captured.pop(result.index)
                    self.processed += 1
                    self.deliver(
                        PerceptionResult(
                            frame,
                            tuple(result.tracks),
                            self.clock() - frame.capture_time_s,
                            result.spurious_ids,
                            tuple(result.windows),
                        )
                    )
        except Exception as exc:  # any failure of detector, tracker or pipeline: report, end, be restarted
            index = source.current.index if source.current is not None else -1
            log.exception("perception failed at frame %d", index)
            self.deliver(PerceptionFailure(index, f"{type(exc).__name__}: {exc}"))
