"""Typed values that cross the perception boundary."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

Box = tuple[float, float, float, float]


def box_area(box: Box) -> float:
    return (box[2] - box[0]) * (box[3] - box[1])


def box_iou(a: Box, b: Box) -> float:
    iw = min(a[2], b[2]) - max(a[0], b[0])
    ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0:
        return 0.0
    inter = iw * ih
    return inter / (box_area(a) + box_area(b) - inter)


def _check_box(box: Box, name: str) -> Box:
    if len(box) != 4:
        raise ValueError(f"{name} must be (x1, y1, x2, y2), got {box!r}")
    x1, y1, x2, y2 = (float(v) for v in box)
    if not all(math.isfinite(v) for v in (x1, y1, x2, y2)):
        raise ValueError(f"{name} must be finite, got {box!r}")
    if x2 <= x1 or y2 <= y1:
        raise ValueError(f"{name} must have x2 > x1 and y2 > y1, got {box!r}")
    return (x1, y1, x2, y2)


@dataclass(frozen=True)
class Detection:
    """One detected animal in frame pixel coordinates.

    The mask, when present, is a boolean array covering only a crop of the
    frame whose top-left pixel is ``mask_offset`` (x, y); keeping per-animal
    full-frame masks would cost 8 MB each at 4K.
    """

    box: Box
    score: float
    class_id: int
    class_name: str
    mask: np.ndarray | None = field(default=None, compare=False, repr=False)
    mask_offset: tuple[int, int] = (0, 0)
    at_window_edge: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "box", _check_box(self.box, "box"))
        if not (0.0 <= float(self.score) <= 1.0):
            raise ValueError(f"score must be in [0, 1], got {self.score}")
        if int(self.class_id) < 0:
            raise ValueError(f"class_id must be >= 0, got {self.class_id}")
        if self.mask is not None:
            if self.mask.ndim != 2 or self.mask.dtype != np.bool_:
                raise ValueError(f"mask must be a 2-D bool array, got {self.mask.dtype} {self.mask.shape}")
        object.__setattr__(self, "mask_offset", (int(self.mask_offset[0]), int(self.mask_offset[1])))

    @property
    def area(self) -> float:
        x1, y1, x2, y2 = self.box
        return (x2 - x1) * (y2 - y1)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Which of the (N, 2) frame points fall inside the mask, or the box without one."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if self.mask is None:
            x1, y1, x2, y2 = self.box
            return (pts[:, 0] >= x1) & (pts[:, 0] < x2) & (pts[:, 1] >= y1) & (pts[:, 1] < y2)
        ox, oy = self.mask_offset
        cols = np.floor(pts[:, 0]).astype(np.int64) - ox
        rows = np.floor(pts[:, 1]).astype(np.int64) - oy
        h, w = self.mask.shape
        inside = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
        hit = np.zeros(len(pts), dtype=bool)
        hit[inside] = self.mask[rows[inside], cols[inside]]
        return hit


class WindowKind(str, Enum):
    BORDER = "border"
    INTERIOR = "interior"
    TRACK = "track"
    FULL = "full"


@dataclass(frozen=True)
class Window:
    """A rectangular region of the frame handed to the detector."""

    x: int
    y: int
    width: int
    height: int
    kind: WindowKind = WindowKind.FULL

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"window size must be positive, got {self.width}x{self.height}")
        if self.x < 0 or self.y < 0:
            raise ValueError(f"window origin must be inside the frame, got ({self.x}, {self.y})")

    @property
    def box(self) -> Box:
        return (float(self.x), float(self.y), float(self.x + self.width), float(self.y + self.height))


@dataclass(frozen=True)
class Track:
    """One tracked animal as reported by a tracker."""

    track_id: int
    box: Box
    class_id: int
    class_name: str
    points: np.ndarray = field(compare=False, repr=False)
    score: float
    confident: bool
    age: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "box", _check_box(self.box, "box"))
        pts = np.asarray(self.points, dtype=np.float32).reshape(-1, 2)
        object.__setattr__(self, "points", pts)
        if self.age < 0:
            raise ValueError(f"age must be >= 0, got {self.age}")
