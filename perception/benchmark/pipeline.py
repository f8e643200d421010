"""The timed end-to-end loop: decode a frame, detect, track; once per tracker configuration.

WildLive runs the synchronous perception.pipeline.TrackingPipeline (the
detector only on the windows it plans for each frame, on frames decoded to
their grey plane); a baseline (SORT, ByteTrack, OC-SORT) gets sliced full-frame detections every
frame, the paper's baseline set-up. Decode, detect and track time are summed
separately, so a slow stage can be told from a slow tracker; ``fps`` is frames
over their total. ``windows_per_frame`` counts planned re-detection windows;
a sliced full-frame scan is counted in ``full_scans`` instead.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from perception.baselines import BASELINES, make_baseline
from perception.frames import FrameSource
from perception.pipeline import PipelineConfig, TrackingPipeline
from perception.tracker import TrackerConfig
from perception.types import WindowKind

WILDLIVE = "wildlive"
MOT_COLUMNS = 10


@dataclass(frozen=True)
class TrackerSpec:
    """One tracker configuration: ``wildlive`` with a window count, or a baseline by name."""

    name: str
    windows: int | None = None

    def __post_init__(self) -> None:
        if self.name == WILDLIVE:
            if self.windows is None or self.windows < 1:
                raise ValueError(f"wildlive needs windows >= 1, got {self.windows!r}")
        elif self.name in BASELINES:
            if self.windows is not None:
                raise ValueError(f"{self.name} runs sliced full-frame detection; it takes no window count")
        else:
            raise ValueError(f"unknown tracker {self.name!r}; choose wildlive or one of {', '.join(BASELINES)}")

    @property
    def label(self) -> str:
        return f"wildlive-{self.windows}w" if self.name == WILDLIVE else self.name


def parse_tracker_spec(label: str) -> TrackerSpec:
    """``wildlive-4w`` (or ``wildlive-4``) or a baseline name to a TrackerSpec."""
    text = label.strip()
    if text.startswith(WILDLIVE + "-"):
        count = text[len(WILDLIVE) + 1 :].removesuffix("w")
        if not count.isdigit():
            raise ValueError(f"tracker {label!r}: expected wildlive-Nw with N a window count")
        return TrackerSpec(WILDLIVE, int(count))
    return TrackerSpec(text)


@dataclass(frozen=True)
class PipelineRun:
    """What one run produced and how long each stage took (seconds, summed over frames)."""

    spec: TrackerSpec
    rows: np.ndarray
    frames: int
    decode_s: float
    detect_s: float
    track_s: float
    windows_per_frame: float
    full_scans: int

    @property
    def seconds(self) -> float:
        return self.decode_s + self.detect_s + self.track_s

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0


Progress = Callable[[int], None]


def run_pipeline(
    source: FrameSource,
    detector,
    spec: TrackerSpec,
    tracker_config: TrackerConfig | None = None,
    max_frames: int | None = None,
    before_frame: Callable[[int], None] | None = None,
    progress: Progress | None = None,
) -> PipelineRun:
    """Track ``source`` with ``detector`` (``detect_windows``/``detect_sliced``) and the tracker ``spec``.

    Output rows are MOT rows ``frame, id, x, y, w, h, score, -1, -1, -1``: WildLive's confident
    tracks, a baseline's output boxes. ``before_frame(index)`` runs untimed before each frame's
    detection (the simulated detector uses it to learn the frame number).
    """
    if max_frames is not None and max_frames < 1:
        raise ValueError(f"max_frames must be >= 1, got {max_frames}")
    if spec.name == WILDLIVE:
        return _run_wildlive(source, detector, spec, tracker_config, max_frames, before_frame, progress)
    step = _baseline_step(spec)
    rows: list[np.ndarray] = []
    decode_s = detect_s = track_s = 0.0
    frames = 0
    frames_iter: Iterator = iter(source)
    while max_frames is None or frames < max_frames:
        started = time.perf_counter()
        item = next(frames_iter, None)
        decode_s += time.perf_counter() - started
        if item is None:
            break
        index, _, frame = item
        if before_frame is not None:
            before_frame(index)
        boxes, seconds = step(detector, frame)
        detect_s += seconds[0]
        track_s += seconds[1]
        frames += 1
        rows.append(_mot_block(index, boxes))
        if progress is not None:
            progress(frames)
    return PipelineRun(spec, _stack(rows), frames, decode_s, detect_s, track_s, 0.0, frames)


def _run_wildlive(source, detector, spec, tracker_config, max_frames, before_frame, progress) -> PipelineRun:
    """The synchronous TrackingPipeline (the product's loop, one stage after the other) with ``spec``'s windows."""
    config = TrackerConfig.model_validate({**(tracker_config or TrackerConfig()).model_dump(), "windows_per_frame": spec.windows})
    pipeline = TrackingPipeline(detector, config, PipelineConfig(threaded=False), select_frame=before_frame)
    rows: list[np.ndarray] = []
    windows = full_scans = 0
    results = pipeline.run(source)
    try:
        for result in results:
            boxes = np.array([[*t.box, t.track_id, t.score] for t in result.tracks if t.confident], dtype=np.float64)
            rows.append(_mot_block(result.index, boxes.reshape(-1, 6)))
            full = sum(w.kind is WindowKind.FULL for w in result.windows)
            windows += len(result.windows) - full
            full_scans += full
            if progress is not None:
                progress(len(rows))
            if max_frames is not None and len(rows) >= max_frames:
                break
    finally:
        results.close()
    stage, frames = pipeline.stats.stage_s, len(rows)
    return PipelineRun(
        spec=spec,
        rows=_stack(rows),
        frames=frames,
        decode_s=stage["decode"],
        detect_s=stage["convert"] + stage["detect"],
        track_s=stage["track"] + stage["associate"],
        windows_per_frame=windows / frames if frames else 0.0,
        full_scans=full_scans,
    )


def _stack(rows: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(rows) if rows else np.zeros((0, MOT_COLUMNS))


# A baseline step returns (rows of x1, y1, x2, y2, id, score; (detect s, track s)).
Step = Callable[[object, np.ndarray], tuple[np.ndarray, tuple[float, float]]]


def _baseline_step(spec: TrackerSpec) -> Step:
    baseline = make_baseline(spec.name)

    def step(detector, frame: np.ndarray):
        started = time.perf_counter()
        detections = detector.detect_sliced(frame)
        detected = time.perf_counter()
        boxes = np.array([[*d.box, d.score] for d in detections], dtype=np.float64).reshape(-1, 5)
        output = np.asarray(baseline.update_scored(boxes), dtype=np.float64).reshape(-1, 6)
        tracked = time.perf_counter()
        return output, (detected - started, tracked - detected)

    return step


def _mot_block(frame: int, boxes: np.ndarray) -> np.ndarray:
    block = np.full((len(boxes), MOT_COLUMNS), -1.0)
    block[:, 0] = frame
    block[:, 1] = boxes[:, 4]
    block[:, 2:4] = boxes[:, 0:2]
    block[:, 4:6] = boxes[:, 2:4] - boxes[:, 0:2]
    block[:, 6] = boxes[:, 5]
    return block
