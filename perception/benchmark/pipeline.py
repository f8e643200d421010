"""One timed run per tracker configuration, in the synchronous perception.pipeline.TrackingPipeline.

WildLive runs the detector only on the windows it plans for each frame, on
frames decoded to their grey plane; a baseline (SORT, ByteTrack, OC-SORT)
gets sliced full-frame detections every frame, the paper's baseline set-up.
Decode, detect (BGR conversion included) and track time come from the
pipeline's stats, so a slow stage can be told from a slow tracker; ``fps`` is
frames over their total. ``windows_per_frame`` counts planned re-detection
windows; a sliced full-frame scan is counted in ``full_scans`` instead.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from perception.baselines import BASELINES, baseline_factory
from perception.detection import Detector
from perception.frames import FrameSource
from perception.pipeline import FrameResult, PipelineConfig, TrackingPipeline, TrackingRun
from perception.tracker import TrackerConfig

WILDLIVE = "wildlive"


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


def run_pipeline(
    source: FrameSource,
    detector: Detector,
    spec: TrackerSpec,
    tracker_config: TrackerConfig | None = None,
    max_frames: int | None = None,
    on_frame: Callable[[FrameResult], None] | None = None,
) -> PipelineRun:
    """Track ``source`` with ``detector`` and the tracker ``spec`` in the synchronous TrackingPipeline.

    Output rows are MOT rows ``frame, id, x, y, w, h, score, -1, -1, -1``: WildLive's confident
    tracks, a baseline's output boxes. ``on_frame`` sees each frame's result (a progress bar).
    """
    config = tracker_config or TrackerConfig()
    if spec.name == WILDLIVE:
        config = TrackerConfig.model_validate({**config.model_dump(), "windows_per_frame": spec.windows})
    make_tracker = None if spec.name == WILDLIVE else baseline_factory(spec.name)
    pipeline = TrackingPipeline(detector, config, PipelineConfig(threaded=False), make_tracker=make_tracker)
    run = pipeline.track(source, TrackingRun(keep_rows=True, on_frame=on_frame), max_frames)
    if run.interrupted:
        raise KeyboardInterrupt
    stage, frames = pipeline.stats.stage_s, run.frames
    return PipelineRun(
        spec=spec,
        rows=run.rows,
        frames=frames,
        decode_s=stage["decode"],
        detect_s=stage["convert"] + stage["detect"],
        track_s=stage["track"] + stage["associate"],
        windows_per_frame=run.windows / frames if frames else 0.0,
        full_scans=run.full_scans,
    )
