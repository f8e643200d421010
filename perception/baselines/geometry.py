"""Box checks, IoU and the box parametrisations the baseline trackers use."""

from __future__ import annotations

import numpy as np


def check_detections(detections: np.ndarray) -> np.ndarray:
    """Detections as a float (N, 5) array of x1, y1, x2, y2, score.

    An (N, 6) array is refused rather than read as ``score * class`` the way the
    reference ByteTrack and OC-SORT do, since that turns class ids into scores.
    """
    dets = np.asarray(detections, dtype=np.float64)
    if dets.size == 0:
        return np.zeros((0, 5))
    if dets.ndim != 2 or dets.shape[1] != 5:
        raise ValueError(f"detections must be an (N, 5) array of x1, y1, x2, y2, score, got shape {dets.shape}")
    bad = ~np.all(np.isfinite(dets), axis=1)
    if bad.any():
        raise ValueError(f"detection {int(np.argmax(bad))} has a non-finite value: {dets[bad][0].tolist()}")
    bad = (dets[:, 2] <= dets[:, 0]) | (dets[:, 3] <= dets[:, 1])
    if bad.any():
        raise ValueError(f"detection {int(np.argmax(bad))} needs x2 > x1 and y2 > y1, got {dets[bad][0, :4].tolist()}")
    return dets


def iou(boxes_a: np.ndarray, boxes_b: np.ndarray) -> np.ndarray:
    """(A, B) IoU of x1, y1, x2, y2 boxes (extra columns are ignored)."""
    a = np.asarray(boxes_a, dtype=np.float64)[:, None, :4]
    b = np.asarray(boxes_b, dtype=np.float64)[None, :, :4]
    width = np.maximum(0.0, np.minimum(a[..., 2], b[..., 2]) - np.maximum(a[..., 0], b[..., 0]))
    height = np.maximum(0.0, np.minimum(a[..., 3], b[..., 3]) - np.maximum(a[..., 1], b[..., 1]))
    inter = width * height
    area_a = (a[..., 2] - a[..., 0]) * (a[..., 3] - a[..., 1])
    area_b = (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])
    return inter / (area_a + area_b - inter)


def iou_inclusive(boxes_a: np.ndarray, boxes_b: np.ndarray) -> np.ndarray:
    """(A, B) IoU counting both edge pixels (width = x2 - x1 + 1), the convention of
    Faster R-CNN's ``bbox_overlaps`` that ByteTrack's matching inherits."""
    out = np.zeros((len(boxes_a), len(boxes_b)))
    if out.size == 0:
        return out
    a = np.asarray(boxes_a, dtype=np.float64)[:, None, :4]
    b = np.asarray(boxes_b, dtype=np.float64)[None, :, :4]
    width = np.minimum(a[..., 2], b[..., 2]) - np.maximum(a[..., 0], b[..., 0]) + 1
    height = np.minimum(a[..., 3], b[..., 3]) - np.maximum(a[..., 1], b[..., 1]) + 1
    overlap = (width > 0) & (height > 0)
    inter = width * height
    area_a = (a[..., 2] - a[..., 0] + 1) * (a[..., 3] - a[..., 1] + 1)
    area_b = (b[..., 2] - b[..., 0] + 1) * (b[..., 3] - b[..., 1] + 1)
    union = area_a + area_b - inter
    np.divide(inter, union, out=out, where=overlap)
    return out


def xyxy_to_xysr(box: np.ndarray, height_epsilon: float = 0.0) -> np.ndarray:
    """Column (4, 1) of centre x, centre y, area, aspect ratio w / (h + epsilon)."""
    width = box[2] - box[0]
    height = box[3] - box[1]
    centre_x, centre_y = box[0] + width / 2.0, box[1] + height / 2.0
    return np.array([centre_x, centre_y, width * height, width / float(height + height_epsilon)]).reshape((4, 1))


def xysr_to_xyxy(state: np.ndarray) -> np.ndarray:
    """x1, y1, x2, y2 from a state whose first four entries are x, y, area, ratio.

    A negative area times ratio gives NaN, which the SORT-family trackers use to
    drop a track whose predicted box has collapsed.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        width = np.sqrt(state[2] * state[3])
        height = state[2] / width
    x, y = state[0], state[1]
    return np.array([x - width / 2.0, y - height / 2.0, x + width / 2.0, y + height / 2.0]).reshape(4)
