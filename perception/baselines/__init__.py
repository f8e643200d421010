"""Baseline multi-object trackers (SORT, ByteTrack, OC-SORT) on numpy and scipy.

Each reproduces its reference implementation's defaults and behaviour, takes
detections as an (N, 5) array of x1, y1, x2, y2, score and counts track ids per
instance. ``make_baseline(name, **overrides)`` builds one by name;
``baseline_factory(name)`` makes it a perception.tracking.Tracker for TrackingPipeline.
"""

from __future__ import annotations

from perception.baselines.adapter import BaselineAdapter
from perception.baselines.base import BaselineTracker
from perception.baselines.bytetrack import ByteTrackTracker
from perception.baselines.ocsort import OcSortTracker
from perception.baselines.sequence import detections_by_frame, run_on_detection_rows
from perception.baselines.sort import SortTracker
from perception.tracking import TrackerFactory

_TRACKERS: dict[str, type[BaselineTracker]] = {
    SortTracker.name: SortTracker,
    ByteTrackTracker.name: ByteTrackTracker,
    OcSortTracker.name: OcSortTracker,
}
BASELINES: tuple[str, ...] = tuple(_TRACKERS)


def make_baseline(name: str, **overrides) -> BaselineTracker:
    """A new tracker ``name`` (one of BASELINES) with its reference defaults, ``overrides`` applied."""
    try:
        cls = _TRACKERS[name]
    except KeyError:
        raise ValueError(f"unknown baseline tracker {name!r}; choose one of {', '.join(BASELINES)}") from None
    try:
        return cls(**overrides)
    except TypeError as exc:
        raise ValueError(f"{name}: {exc}") from None


def baseline_factory(name: str, **overrides) -> TrackerFactory:
    """Makes a BaselineAdapter over a new ``make_baseline(name, **overrides)`` for each frame size."""
    make_baseline(name, **overrides)  # a bad name or argument fails here rather than on the first frame
    return lambda frame_size: BaselineAdapter(frame_size, lambda: make_baseline(name, **overrides))


__all__ = [
    "BASELINES",
    "BaselineAdapter",
    "BaselineTracker",
    "ByteTrackTracker",
    "OcSortTracker",
    "SortTracker",
    "baseline_factory",
    "detections_by_frame",
    "make_baseline",
    "run_on_detection_rows",
]
