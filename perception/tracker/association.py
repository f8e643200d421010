"""Point-over-area plus IoU association, solved one-to-one with the Hungarian method."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.types import Box, Detection, Window, box_iou


def intersection_over_smaller(a: Box, b: Box) -> float:
    iw = min(a[2], b[2]) - max(a[0], b[0])
    ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0:
        return 0.0
    return iw * ih / min((a[2] - a[0]) * (a[3] - a[1]), (b[2] - b[0]) * (b[3] - b[1]))


def boxes_meet(a: Box, b: Box) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def point_over_area(points: np.ndarray, detection: Detection, window: Window) -> float:
    """Fraction of a track's points inside the detection's mask (its box without one).

    For a detection clipped by its window, only the points inside the window
    can be seen, so the fraction is taken over those.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if detection.at_window_edge:
        x1, y1, x2, y2 = window.box
        visible = (pts[:, 0] >= x1) & (pts[:, 0] < x2) & (pts[:, 1] >= y1) & (pts[:, 1] < y2)
        pts = pts[visible]
    if len(pts) == 0:
        return 0.0
    return float(detection.contains(pts).mean())


@dataclass(frozen=True)
class Candidate:
    """A track as association sees it."""

    box: Box
    points: np.ndarray


@dataclass(frozen=True)
class Association:
    """The one-to-one pairs, and the detections that could have gone to two or more tracks."""

    pairs: list[tuple[int, int]]
    # Detections holding min_poa of the points of two or more tracks: in a tight herd one box may cover
    # two animals; it still sights the track it is matched to, but its box and mask are not that animal's alone.
    shared: set[int]


def association(
    candidates: Sequence[Candidate],
    detections: Sequence[tuple[Window, Detection]],
    min_poa: float,
    iou_weight: float,
) -> Association:
    """One-to-one (candidate index, detection index) pairs maximising PoA + iou_weight * IoU, and the shared
    detections, found in the same pass.

    A pair is allowed only when the track's box meets the detection's window
    and PoA reaches ``min_poa``; greedy matching would let two masks claim one id.
    """
    if not candidates or not detections:
        return Association([], set())
    allowed = np.zeros((len(candidates), len(detections)), dtype=bool)
    gain = np.zeros(allowed.shape)
    for i, cand in enumerate(candidates):
        for j, (window, det) in enumerate(detections):
            if not boxes_meet(cand.box, window.box):
                continue
            poa = point_over_area(cand.points, det, window)
            if poa < min_poa or poa == 0.0:
                continue
            allowed[i, j] = True
            gain[i, j] = poa + iou_weight * box_iou(cand.box, det.box)
    shared = {int(j) for j in np.nonzero(allowed.sum(axis=0) >= 2)[0]}
    if not allowed.any():
        return Association([], shared)
    cost = np.where(allowed, -gain, 1e6)
    rows, cols = linear_sum_assignment(cost)
    return Association([(int(r), int(c)) for r, c in zip(rows, cols) if allowed[r, c]], shared)


def body_distance(box: Box, reference: Box) -> float:
    """Distance between the centres of two boxes in mean sides of ``reference``; inf unless their areas
    are within a factor of two (one animal seen twice, not a neighbour of another size)."""
    side = ((reference[2] - reference[0]) + (reference[3] - reference[1])) / 2.0
    area = (reference[2] - reference[0]) * (reference[3] - reference[1])
    if side <= 0 or area <= 0 or not 0.5 <= (box[2] - box[0]) * (box[3] - box[1]) / area <= 2.0:
        return float("inf")
    dx = (box[0] + box[2] - reference[0] - reference[2]) / 2.0
    dy = (box[1] + box[3] - reference[1] - reference[3]) / 2.0
    return float(np.hypot(dx, dy)) / side


def overlap_pairs(boxes: Sequence[Box], detections: Sequence[Detection], min_iou: float) -> list[tuple[int, int]]:
    """One-to-one (box index, detection index) pairs maximising IoU, each at least ``min_iou``."""
    iou = np.array([[box_iou(b, d.box) for d in detections] for b in boxes]).reshape(len(boxes), len(detections))
    return _best_pairs(iou, iou >= min_iou)


def near_pairs(boxes: Sequence[Box], detections: Sequence[Detection], max_distance: float) -> list[tuple[int, int]]:
    """One-to-one (box index, detection index) pairs nearest by body_distance (in sides of the box), each at
    most ``max_distance`` (0: none, not only boxes at one centre)."""
    if max_distance <= 0:
        return []
    distance = np.array([[body_distance(d.box, b) for d in detections] for b in boxes])
    distance = distance.reshape(len(boxes), len(detections))
    return _best_pairs(-np.where(np.isfinite(distance), distance, 1e6), distance <= max_distance)


def inside_pairs(boxes: Sequence[Box], detections: Sequence[Detection], min_overlap: float) -> list[tuple[int, int]]:
    """One-to-one (box index, detection index) pairs maximising intersection over the smaller box (how far the
    smaller lies inside the other), each above ``min_overlap``."""
    overlap = np.array([[intersection_over_smaller(b, d.box) for d in detections] for b in boxes])
    overlap = overlap.reshape(len(boxes), len(detections))
    return _best_pairs(overlap, overlap > min_overlap)


def _best_pairs(gain: np.ndarray, allowed: np.ndarray) -> list[tuple[int, int]]:
    """The allowed pairs of the one-to-one assignment maximising ``gain``."""
    if not allowed.any():
        return []
    rows, cols = linear_sum_assignment(-gain)
    return [(int(r), int(c)) for r, c in zip(rows, cols) if allowed[r, c]]
