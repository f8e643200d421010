"""Decode -> detect -> track, in one loop or in three threads.

``TrackingPipeline.track`` is the one way to run a tracker over a source: it
writes each frame's confident tracks as MOT rows, counts frames and tracks,
and calls back once per frame (progress, rendering); ``stats`` holds the
timing. WildLive and the baselines (SORT, ByteTrack, OC-SORT through
perception.baselines.baseline_factory) alike run in it; a baseline runs the
synchronous loop, with sliced detection of the whole frame on every frame.

Synchronous (``threaded=False``): each frame is decoded, its planned windows
detected and the tracker updated, one after the other (the reference).

Threaded: a detection thread runs the detector on the windows planned for a
frame while the main thread decodes the following frames and moves the
tracks on through them by LK (``WildLiveTracker.advance``). The decoder's own
frame threads (``decoder_threads``) work beside both; ``decode_thread`` moves
decoding into a Python thread of its own instead, feeding a short queue
(measured no faster here, and it adds latency). A result is applied to the frame it was
computed on (``apply_detections``), and the tracker carries its effect to the
current frame through the point motion it stored. Two ways to time it:

- ``deterministic`` (the default): a detection job on every
  ``detect_every_frames``-th frame, applied exactly ``detection_lag_frames``
  frames later (the main thread waits for it if need be). Results do not
  depend on machine speed, so they match the synchronous pipeline's accuracy
  however loaded the machine is; lag 0 and a job as often as the window
  rate fills one (the defaults) reproduce the synchronous loop exactly,
  with LK running beside the detector. A frame planned no windows sends no
  job and is applied empty in its turn; a job carries the windows of every
  frame it stands for (the tracker's ``windows_per_frame`` is per frame
  whatever the cadence).
- free-running: a new job whenever the detector is idle and at least
  ``min_frames_per_detection`` frames after the last (default 2: detecting
  on every frame would keep a core on the detector that decoding and LK
  need), applied as soon as it is back, or waited for once it is
  ``max_frames_per_detection`` frames old (capped by the tracker's
  ``max_detection_lag_frames``), so detections never thin out below that
  rate when the machine is busy. At 1 and 1 every frame's detection is
  applied on that frame before the next is planned, as in the synchronous
  pipeline, while the next frame is decoded and LK runs beside the
  detector; a frame's tracks are yielded before its own detection is back,
  so they reflect the detections up to the frame before.

A full-frame sliced scan (frame 1, re-initialisation) is always waited for and
applied on its own frame: there is nothing to track before it.

Frames reach the tracker as their grey image (the decoder's Y plane for
yuv420p video); BGR is made only for the windows the detector looks at.
Frame-to-tracks latency runs from the moment a frame is decoded to the moment
its tracks are out, queueing included. Frames decoded before the first full
scan was applied count as start-up (``startup_latencies_s``), the rest as
steady state (``latencies_s``, ``steady_fps``): a 4K sliced scan takes about
half a second, once (a detector with ``concurrent_runs`` 2 spreads it over
both cores). onnxruntime, OpenCV and PyAV's decoder
release the GIL, so the three threads share the cores.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable, Iterator
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from perception.detection import Detector, FrameContext
from perception.frames import FrameSource, PlanarFrame, open_source
from perception.motio import stack_rows, track_rows, write_mot
from perception.pipeline.canvas import CanvasPool, paint
from perception.pipeline.config import PipelineConfig
from perception.tracker import TrackerConfig, WildLiveTracker, run_detector
from perception.tracking import LateDetectionTracker, Tracker, TrackerFactory
from perception.types import Detection, Track, Window, WindowKind

# Per-frame statistics kept (about an hour at 30 fps): a pipeline on a long flight must not grow without bound.
STATS_HISTORY = 100_000
STAGES = ("decode", "convert", "detect", "track", "associate", "wait_frames", "wait_detections")


@dataclass(frozen=True)
class FrameResult:
    """One frame's output: its source index and time, the frame, the live tracks, the windows detected on it.

    ``spurious_ids`` are the tracks the confidence accumulator ended as spurious since the previous result
    (``WildLiveTracker.take_spurious``), so a consumer that remembers ended tracks can forget them.
    """

    index: int
    seconds: float
    frame: PlanarFrame
    tracks: list[Track]
    windows: list[Window]
    latency_s: float
    spurious_ids: tuple[int, ...] = ()


@dataclass
class PipelineStats:
    """What a run cost: per-stage seconds (summed over threads), latencies, detection jobs.

    The per-frame lists keep the newest STATS_HISTORY entries at least (older ones are dropped in bulk).
    The synchronous loop times the tracker's one ``update`` as ``track``, association included; the
    threaded one times LK (``track``) and applying detections (``associate``) apart.
    """

    frames: int = 0
    wall_s: float = 0.0
    stage_s: dict[str, float] = field(default_factory=lambda: defaultdict(float))
    latencies_s: list[float] = field(default_factory=list)
    startup_latencies_s: list[float] = field(default_factory=list)
    detection_jobs: int = 0
    windows_detected: int = 0
    applied_lags: list[int] = field(default_factory=list)
    steady_frames: int = 0
    steady_s: float = 0.0

    @property
    def fps(self) -> float:
        """Frames per second over the whole run, the first full scan included."""
        return self.frames / self.wall_s if self.wall_s > 0 else 0.0

    @property
    def steady_fps(self) -> float:
        """Frames per second once the first full scan is applied (what a long flight sees)."""
        return self.steady_frames / self.steady_s if self.steady_s > 0 else 0.0

    def stage_ms_per_frame(self) -> dict[str, float]:
        return {stage: 1000.0 * self.stage_s.get(stage, 0.0) / max(self.frames, 1) for stage in STAGES}

    def latency_ms(self, percentile: float) -> float:
        """Steady-state frame-to-tracks latency at ``percentile`` (0-100)."""
        return float(np.percentile(self.latencies_s, percentile) * 1000.0) if self.latencies_s else 0.0

    @property
    def startup_ms(self) -> float:
        """The longest frame-to-tracks latency of the frames that waited for the first full scan."""
        return 1000.0 * max(self.startup_latencies_s, default=0.0)


@dataclass
class TrackingRun:
    """What TrackingPipeline.track has done so far; still readable when the run ends in an error.

    ``mot``, when given, gets each frame's confident tracks as MOT rows as soon as the frame is done;
    with ``keep_rows`` they are also kept, for ``rows``. ``on_frame`` sees every FrameResult (a progress
    bar, a video writer). ``windows`` counts planned re-detection windows, ``full_scans`` sliced
    full-frame detections.
    """

    mot: TextIO | None = None
    keep_rows: bool = False
    on_frame: Callable[[FrameResult], None] | None = None
    frames: int = 0
    confirmed: set[int] = field(default_factory=set)
    windows: int = 0
    full_scans: int = 0
    interrupted: bool = False
    _blocks: list[np.ndarray] = field(default_factory=list, repr=False)

    @property
    def rows(self) -> np.ndarray:
        """The MOT rows kept (``keep_rows``): ``frame, id, x, y, w, h, score, -1, -1, -1``."""
        return stack_rows(self._blocks)

    def add(self, result: FrameResult) -> None:
        confident = [t for t in result.tracks if t.confident]
        rows = track_rows(result.index, confident)
        if self.mot is not None:
            write_mot(self.mot, rows)
        if self.keep_rows:
            self._blocks.append(rows)
        self.confirmed.update(t.track_id for t in confident)
        full = sum(w.kind is WindowKind.FULL for w in result.windows)
        self.windows += len(result.windows) - full
        self.full_scans += full
        self.frames += 1
        if self.on_frame is not None:
            self.on_frame(result)


@dataclass
class _Job:
    number: int
    context: FrameContext
    windows: list[Window]
    canvas: np.ndarray | None
    full: bool
    pairs: list[tuple[Window, list[Detection]]] | None = None
    error: BaseException | None = None


_END = object()


class TrackingPipeline:
    """Runs a tracker over a frame source with a detector, as configured.

    The tracker is a WildLiveTracker with ``tracker_config`` unless ``make_tracker`` makes another
    (perception.baselines.baseline_factory); the threaded pipeline needs one that takes late
    detections (perception.tracking.LateDetectionTracker). The detector is told each frame's
    context with the call (perception.detector.FrameContext).
    """

    def __init__(
        self,
        detector: Detector,
        tracker_config: TrackerConfig | None = None,
        config: PipelineConfig | None = None,
        make_tracker: TrackerFactory | None = None,
    ) -> None:
        self.detector = detector
        self.tracker_config = tracker_config or TrackerConfig()
        self.config = config or PipelineConfig()
        if self.config.threaded and self.config.deterministic:
            lag, limit = self.config.detection_lag_frames, self.tracker_config.max_detection_lag_frames
            if lag > limit:
                raise ValueError(
                    f"detection_lag_frames ({lag}) exceeds the tracker's max_detection_lag_frames ({limit})"
                )
        self.make_tracker = make_tracker or (lambda frame_size: WildLiveTracker(frame_size, self.tracker_config))
        self.tracker: Tracker | None = None
        self.stats = PipelineStats()
        self._pool: CanvasPool | None = None
        self._started_at: float | None = None
        self._last_submitted = -(10**9)

    def open(self, source: str | Path) -> FrameSource:
        """``source`` opened as perception.frames.open_source does, with the configured decoder threads."""
        return open_pipeline_source(source, self.config)

    def track(self, source: FrameSource, run: TrackingRun | None = None, max_frames: int | None = None) -> TrackingRun:
        """Track ``source`` (its first ``max_frames``) into ``run``; Ctrl-C ends it early, marked ``interrupted``."""
        if max_frames is not None and max_frames < 1:
            raise ValueError(f"max_frames must be >= 1, got {max_frames}")
        run = run or TrackingRun()
        try:
            # closing() ends the generator, and with it the pipeline's threads, when the loop stops early.
            with closing(self.run(source)) as results:
                for result in results:
                    run.add(result)
                    if max_frames is not None and run.frames >= max_frames:
                        break
        except KeyboardInterrupt:
            run.interrupted = True
        return run

    def run(self, source: FrameSource) -> Iterator[FrameResult]:
        """Track every frame of ``source`` from a fresh tracker; yields one FrameResult per frame, in order."""
        if self.tracker is not None:
            self.tracker.reset()
        self.stats = PipelineStats()
        self._started_at = None
        self._last_submitted = -(10**9)
        started = time.perf_counter()
        try:
            if self.config.threaded:
                yield from self._threaded(source)
            else:
                yield from self._sync(source)
        finally:
            ended = time.perf_counter()
            self.stats.wall_s = ended - started
            if self._started_at is not None:
                self.stats.steady_s = ended - self._started_at

    def _setup(self, frame: PlanarFrame) -> Tracker:
        if self._pool is None or (self._pool.width, self._pool.height) != (frame.width, frame.height):
            self.tracker = self.make_tracker((frame.width, frame.height))
            if self.config.threaded and not isinstance(self.tracker, LateDetectionTracker):
                raise ValueError(f"{type(self.tracker).__name__} takes no late detections: run it with threaded=False")
            self._pool = CanvasPool(frame.width, frame.height)
        return self.tracker

    def _cadence(self, tracker: LateDetectionTracker) -> int:
        """Frames between deterministic jobs: as configured; else as many as one window takes at the tracker's
        rate where that is a whole number (a job then falls on the frame the synchronous loop detects on), and
        every frame otherwise."""
        if self.config.detect_every_frames is not None:
            return self.config.detect_every_frames
        rate = tracker.windows_per_frame
        frames = 1.0 / rate if rate > 0.0 else 1.0
        return round(frames) if frames > 1.0 and abs(frames - round(frames)) < 1e-9 else 1

    def _detect(self, job: _Job) -> list[tuple[Window, list[Detection]]]:
        return run_detector(self.detector, job.canvas, job.windows, job.context)

    def _timed(self, stage: str, since: float) -> float:
        now = time.perf_counter()
        self.stats.stage_s[stage] += now - since
        return now

    def _finish(self, index, seconds, frame, windows, tracks: list[Track], ready: float) -> FrameResult:
        self.stats.frames += 1
        latency = time.perf_counter() - ready
        steady = self._started_at is not None and ready >= self._started_at
        _record(self.stats.latencies_s if steady else self.stats.startup_latencies_s, latency)
        self.stats.steady_frames += steady
        return FrameResult(index, seconds, frame, tracks, windows, latency, tuple(self.tracker.take_spurious()))

    def _applied(self, full: bool) -> None:
        if full and self._started_at is None:
            self._started_at = time.perf_counter()

    def _sync(self, source: FrameSource) -> Iterator[FrameResult]:
        frames = source.planar()
        while True:
            t = time.perf_counter()
            item = next(frames, None)
            if item is None:
                return
            index, seconds, frame = item
            ready = t = self._timed("decode", t)
            tracker = self._setup(frame)
            # The tracker plans by its own frame count: source indices skip where a frame failed to decode.
            number = tracker.frame_number + 1
            windows = tracker.plan_windows(number)
            job = _Job(
                number, FrameContext(index, seconds), windows, paint(frame, windows, self._pool.take()), _full(windows)
            )
            t = self._timed("convert", t)
            pairs = self._detect(job)
            self._pool.give(job.canvas)
            self.stats.detection_jobs += 1
            self.stats.windows_detected += len(windows)
            t = self._timed("detect", t)
            tracks = tracker.update(frame.gray, pairs)
            self._applied(job.full)
            _record(self.stats.applied_lags, 0)
            self._timed("track", t)
            yield self._finish(index, seconds, frame, windows, tracks, ready)

    def _threaded(self, source: FrameSource) -> Iterator[FrameResult]:
        if not self.config.decode_thread:
            yield from self._detection_threaded(source)
            return
        stop = threading.Event()
        frames: queue.Queue = queue.Queue(maxsize=self.config.prefetch_frames)
        jobs: queue.Queue = queue.Queue()
        done: queue.Queue = queue.Queue()
        decoder = threading.Thread(target=self._decode_loop, args=(source, frames, stop), name="decode", daemon=True)
        worker = threading.Thread(target=self._detect_loop, args=(jobs, done), name="detect", daemon=True)
        decoder.start()
        worker.start()
        pending: deque[_Job] = deque()
        try:
            while True:
                t = time.perf_counter()
                item = frames.get()
                self._timed("wait_frames", t)
                if item is _END:
                    return
                if isinstance(item, BaseException):
                    raise item
                index, seconds, frame, ready = item
                yield self._threaded_step(index, seconds, frame, ready, pending, jobs, done)
        finally:
            stop.set()
            jobs.put(_END)
            while decoder.is_alive():
                try:
                    frames.get(timeout=0.05)
                except queue.Empty:
                    pass
            worker.join()

    def _detection_threaded(self, source: FrameSource) -> Iterator[FrameResult]:
        """Decoding in this thread (the decoder's own frame threads run beside it), detection in a worker."""
        jobs: queue.Queue = queue.Queue()
        done: queue.Queue = queue.Queue()
        worker = threading.Thread(target=self._detect_loop, args=(jobs, done), name="detect", daemon=True)
        worker.start()
        pending: deque[_Job] = deque()
        frames = source.planar()
        try:
            while True:
                t = time.perf_counter()
                item = next(frames, None)
                ready = self._timed("decode", t)
                if item is None:
                    return
                index, seconds, frame = item
                yield self._threaded_step(index, seconds, frame, ready, pending, jobs, done)
        finally:
            jobs.put(_END)
            worker.join()

    def _threaded_step(self, index, seconds, frame, ready, pending: deque, jobs: queue.Queue, done: queue.Queue):
        cfg = self.config
        tracker = self._setup(frame)
        number = tracker.frame_number + 1
        if not cfg.deterministic:
            self._apply_ready(pending, done)
            limit = min(cfg.max_frames_per_detection, self.tracker_config.max_detection_lag_frames)
            while pending and number - pending[0].number >= limit:
                self._apply_next(pending, done)
        if cfg.deterministic:
            submit = (number - 1) % self._cadence(tracker) == 0
        else:
            submit = not pending and number - self._last_submitted >= cfg.min_frames_per_detection
        windows: list[Window] = []
        if submit:
            t = time.perf_counter()
            windows = tracker.plan_windows(number)
            if windows:
                job = _Job(
                    number,
                    FrameContext(index, seconds),
                    windows,
                    paint(frame, windows, self._pool.take()),
                    _full(windows),
                )
                jobs.put(job)
                self._last_submitted = number
                self.stats.detection_jobs += 1
                self.stats.windows_detected += len(windows)
            else:
                # Nothing for the detector (a rate whose inverse is no whole number leaves most plans empty), but
                # the frame is still applied, with no detections, in its turn: as the synchronous loop applies it.
                job = _Job(number, FrameContext(index, seconds), [], None, False, pairs=[])
            self._timed("convert", t)
            pending.append(job)
        t = time.perf_counter()
        tracker.advance(frame.gray)
        self._timed("track", t)
        if pending and pending[0].full:
            self._apply_next(pending, done)
        if cfg.deterministic:
            while pending and pending[0].number <= number - cfg.detection_lag_frames:
                self._apply_next(pending, done)
        else:
            self._apply_ready(pending, done)
        return self._finish(index, seconds, frame, windows, tracker.tracks(), ready)

    def _apply_ready(self, pending: deque, done: queue.Queue) -> None:
        """Apply, in order, the jobs at the head of ``pending`` whose detections are back."""
        while pending and (pending[0].pairs is not None or pending[0].error is not None):
            self._apply_next(pending, done)

    def _apply_next(self, pending: deque, done: queue.Queue) -> None:
        job = pending[0]
        t = time.perf_counter()
        while job.pairs is None and job.error is None:
            done.get()
        t = self._timed("wait_detections", t)
        pending.popleft()
        self._pool.give(job.canvas)
        if job.error is not None:
            raise job.error
        self.tracker.apply_detections(job.number, job.pairs)
        self._applied(job.full)
        _record(self.stats.applied_lags, self.tracker.frame_number - job.number)
        self._timed("associate", t)

    def _decode_loop(self, source: FrameSource, frames: queue.Queue, stop: threading.Event) -> None:
        try:
            iterator = source.planar()
            while not stop.is_set():
                t = time.perf_counter()
                item = next(iterator, None)
                ready = self._timed("decode", t)
                if item is None:
                    break
                index, seconds, frame = item
                _put(frames, (index, seconds, frame, ready), stop)
        except BaseException as exc:  # handed to the main thread, which raises it
            _put(frames, exc, stop)
            return
        _put(frames, _END, stop)

    def _detect_loop(self, jobs: queue.Queue, done: queue.Queue) -> None:
        while True:
            job = jobs.get()
            if job is _END:
                return
            t = time.perf_counter()
            try:
                job.pairs = self._detect(job)
            except BaseException as exc:  # handed to the main thread, which raises it
                job.error = exc
            self._timed("detect", t)
            done.put(job.number)


def open_pipeline_source(source: str | Path, config: PipelineConfig) -> FrameSource:
    """``source`` opened as perception.frames.open_source does, with ``config``'s decoder threads (0 = PyAV's)."""
    return open_source(source, config.decoder_threads or None)


def _full(windows: list[Window]) -> bool:
    """Whether the tracker asked for a sliced full-frame scan."""
    return any(w.kind is WindowKind.FULL for w in windows)


def _record(values: list, value) -> None:
    """Append ``value``, keeping only the newest STATS_HISTORY entries once there are twice as many."""
    values.append(value)
    if len(values) >= 2 * STATS_HISTORY:
        del values[:-STATS_HISTORY]


def _put(frames: queue.Queue, item, stop: threading.Event) -> None:
    """Queue ``item`` unless the consumer has stopped (then a full queue would block forever)."""
    while not stop.is_set():
        try:
            frames.put(item, timeout=0.05)
            return
        except queue.Full:
            continue
