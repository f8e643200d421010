"""Ground truth and predictions grouped per frame, the common input of every metric."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.evaluation.errors import EvaluationError

# MOT columns: frame, id, x, y, w, h, confidence/score, ...
FRAME, TRACK_ID, BOX, CONFIDENCE = 0, 1, slice(2, 6), 6


@dataclass(frozen=True)
class FramePair:
    """One frame's ground-truth and predicted boxes (``x, y, w, h``) with their ids."""

    frame: int
    gt_ids: np.ndarray
    gt_boxes: np.ndarray
    pred_ids: np.ndarray
    pred_boxes: np.ndarray


def kept_ground_truth(gt_rows: np.ndarray) -> np.ndarray:
    """GT rows that count: those with confidence >= 1 (MOTChallenge marks ignored boxes with 0).

    As in motmetrics (``min_confidence=1``) and TrackEval's MOT15 mode, ignored boxes are
    dropped before matching, so a prediction on one of them is a false positive.
    """
    return gt_rows[gt_rows[:, CONFIDENCE] >= 1]


def check_rows(rows: np.ndarray, what: str, min_columns: int) -> None:
    """Reject arrays that are not MOT rows, and ids repeated within a frame."""
    if rows.ndim != 2 or rows.shape[1] < min_columns:
        raise EvaluationError(f"{what}: expected MOT rows with at least {min_columns} columns, got shape {rows.shape}")
    keys = rows[:, [FRAME, TRACK_ID]]
    unique, counts = np.unique(keys, axis=0, return_counts=True)
    if np.any(counts > 1):
        frame, track_id = unique[np.argmax(counts > 1)]
        raise EvaluationError(f"{what}: frame {frame:g} has id {track_id:g} more than once")


def pair_frames(gt_rows: np.ndarray, pred_rows: np.ndarray) -> list[FramePair]:
    """One FramePair for every frame that has ground truth or predictions, in frame order."""
    gt_rows = gt_rows[np.argsort(gt_rows[:, FRAME], kind="stable")]
    pred_rows = pred_rows[np.argsort(pred_rows[:, FRAME], kind="stable")]
    frames = np.union1d(gt_rows[:, FRAME], pred_rows[:, FRAME])
    gt_bounds = _bounds(gt_rows[:, FRAME], frames)
    pred_bounds = _bounds(pred_rows[:, FRAME], frames)
    pairs = []
    for frame, (g0, g1), (p0, p1) in zip(frames, gt_bounds, pred_bounds):
        gt, pred = gt_rows[g0:g1], pred_rows[p0:p1]
        pairs.append(
            FramePair(
                frame=int(frame),
                gt_ids=gt[:, TRACK_ID].astype(np.int64),
                gt_boxes=gt[:, BOX],
                pred_ids=pred[:, TRACK_ID].astype(np.int64),
                pred_boxes=pred[:, BOX],
            )
        )
    return pairs


def _bounds(sorted_frames: np.ndarray, frames: np.ndarray) -> list[tuple[int, int]]:
    starts = np.searchsorted(sorted_frames, frames, side="left")
    ends = np.searchsorted(sorted_frames, frames, side="right")
    return list(zip(starts, ends))


def box_iou(boxes_a: np.ndarray, boxes_b: np.ndarray) -> np.ndarray:
    """IoU matrix between ``x, y, w, h`` boxes; degenerate boxes have IoU 0 with everything."""
    a = np.concatenate([boxes_a[:, :2], boxes_a[:, :2] + boxes_a[:, 2:4]], axis=1)
    b = np.concatenate([boxes_b[:, :2], boxes_b[:, :2] + boxes_b[:, 2:4]], axis=1)
    low = np.maximum(a[:, None, :2], b[None, :, :2])
    high = np.minimum(a[:, None, 2:], b[None, :, 2:])
    intersection = np.prod(np.clip(high - low, 0.0, None), axis=2)
    area_a = boxes_a[:, 2] * boxes_a[:, 3]
    area_b = boxes_b[:, 2] * boxes_b[:, 3]
    union = area_a[:, None] + area_b[None, :] - intersection
    eps = np.finfo(float).eps
    valid = (union > eps) & (area_a[:, None] > eps) & (area_b[None, :] > eps)
    return np.where(valid, intersection / np.where(valid, union, 1.0), 0.0)
