"""A tracklet's box between re-detections: moved by its points, and turned with them.

The paper moves the anchor box by the mean point displacement, which keeps
its size. An animal seen from above that turns changes its axis-aligned box
(a 130 x 35 px zebra turning across the frame becomes 35 x 130), and that
size error, not the centre, is what pushes a track under IoU 0.5 between
re-detections. So the mask's oriented rectangle is kept with the anchor, the
points' rotation since the anchor (a least-squares fit about their centroid)
turns it, and the box is scaled by how the turned rectangle's extent changed.
With no mask, too few points, or points too close together for a stable
angle, the box is only moved, as in the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from perception.types import Detection

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class OrientedShape:
    """The anchor mask's oriented rectangle: side lengths and angle (radians), and the spread a fit needs."""

    length: float
    width: float
    angle: float
    min_spread_px: float

    @property
    def across(self) -> float:
        """The animal's width: the rectangle's short side."""
        return min(self.length, self.width)

    def extent(self, turn: float) -> tuple[float, float]:
        """Axis-aligned width and height of the rectangle turned by ``turn`` radians."""
        c, s = abs(math.cos(self.angle + turn)), abs(math.sin(self.angle + turn))
        return self.length * c + self.width * s, self.length * s + self.width * c


def oriented_shape(det: Detection, min_spread_px: float) -> OrientedShape | None:
    """The oriented rectangle of ``det``'s mask, or None without a usable mask."""
    if det.mask is None or not det.mask.any():
        return None
    # The outline's points are enough for the rectangle, and far fewer than the mask's.
    contours, _ = cv2.findContours(det.mask.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    (_, _), (w, h), angle = cv2.minAreaRect(np.concatenate(contours))
    if min(w, h) < 1.0:
        return None
    return OrientedShape(float(w), float(h), math.radians(angle), min_spread_px)


def width_across(det: Detection) -> float:
    """The animal's width in pixels: its mask's oriented rectangle's short side, or its box's without a mask."""
    shape = oriented_shape(det, 0.0)
    if shape is not None:
        return shape.across
    x1, y1, x2, y2 = det.box
    return min(x2 - x1, y2 - y1)


def rotation(anchors: np.ndarray, points: np.ndarray, min_spread_px: float) -> float:
    """The rotation (radians) that best carries ``anchors`` onto ``points`` about their centroids; 0 if unstable."""
    if len(points) < 3:
        return 0.0
    a = anchors - anchors.mean(axis=0)
    p = points - points.mean(axis=0)
    if math.sqrt(float((a**2).sum(axis=1).mean())) < min_spread_px:
        return 0.0
    cross = float((a[:, 0] * p[:, 1] - a[:, 1] * p[:, 0]).sum())
    dot = float((a * p).sum())
    return math.atan2(cross, dot)


def moved_box(anchor_box: np.ndarray, shape: OrientedShape | None, anchors: np.ndarray, points: np.ndarray) -> Box:
    """``anchor_box`` carried by the points' motion from ``anchors`` to ``points`` (same length, at least one)."""
    x1, y1, x2, y2 = (float(v) for v in anchor_box)
    turn = rotation(anchors, points, shape.min_spread_px) if shape is not None else 0.0
    if turn == 0.0:
        dx, dy = (points - anchors).mean(axis=0)
        return (x1 + dx, y1 + dy, x2 + dx, y2 + dy)
    before, after = shape.extent(0.0), shape.extent(turn)
    half_w = (x2 - x1) * after[0] / before[0] / 2.0
    half_h = (y2 - y1) * after[1] / before[1] / 2.0
    # The box centre turns about the points' centroid, as a rigid animal's would.
    c, s = math.cos(turn), math.sin(turn)
    ox, oy = (x1 + x2) / 2.0 - anchors[:, 0].mean(), (y1 + y2) / 2.0 - anchors[:, 1].mean()
    cx = points[:, 0].mean() + c * ox - s * oy
    cy = points[:, 1].mean() + s * ox + c * oy
    return (cx - half_w, cy - half_h, cx + half_w, cy + half_h)
