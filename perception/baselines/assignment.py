"""The two assignment rules of the reference trackers, on scipy's Hungarian solver."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment


@dataclass(frozen=True)
class Assignment:
    """Matched (row, column) pairs as a (K, 2) array and the rows and columns left over."""

    matches: np.ndarray
    unmatched_rows: np.ndarray
    unmatched_cols: np.ndarray


def _empty_pairs() -> np.ndarray:
    return np.zeros((0, 2), dtype=np.int64)


def gated_max_assignment(iou: np.ndarray, iou_threshold: float, preference: np.ndarray | None = None) -> Assignment:
    """SORT's rule: maximise ``preference`` (IoU by default) over a complete assignment,
    then drop pairs whose IoU is below ``iou_threshold``.

    When every row and column has at most one IoU above the threshold the pairs are
    taken directly without solving, as in the reference; this is not always the same
    as solving when ``preference`` differs from IoU.
    Unmatched rows and columns come in index order, followed by those of rejected pairs.
    """
    rows, cols = iou.shape
    if min(rows, cols) == 0:
        pairs = _empty_pairs()
    else:
        above = iou > iou_threshold
        if above.sum(axis=1).max() == 1 and above.sum(axis=0).max() == 1:
            pairs = np.stack(np.nonzero(above), axis=1)
        else:
            score = iou if preference is None else preference
            pairs = np.stack(linear_sum_assignment(-score), axis=1)
    paired_rows, paired_cols = set(pairs[:, 0].tolist()), set(pairs[:, 1].tolist())
    unmatched_rows = [r for r in range(rows) if r not in paired_rows]
    unmatched_cols = [c for c in range(cols) if c not in paired_cols]
    kept = []
    for r, c in pairs:
        if iou[r, c] < iou_threshold:
            unmatched_rows.append(int(r))
            unmatched_cols.append(int(c))
        else:
            kept.append((int(r), int(c)))
    matches = np.asarray(kept, dtype=np.int64).reshape(-1, 2)
    return Assignment(matches, np.asarray(unmatched_rows, dtype=np.int64), np.asarray(unmatched_cols, dtype=np.int64))


def capped_min_assignment(cost: np.ndarray, max_cost: float) -> Assignment:
    """ByteTrack's rule: the minimum-cost partial assignment in which leaving a row and a
    column unmatched costs ``max_cost`` (``lap.lapjv(..., extend_cost=True, cost_limit=max_cost)``).

    Solved on the same extended square matrix lapjv builds: each real row or column may
    instead take a dummy partner at ``max_cost / 2``.
    """
    rows, cols = cost.shape
    if cost.size == 0:
        return Assignment(_empty_pairs(), np.arange(rows), np.arange(cols))
    size = rows + cols
    extended = np.full((size, size), max_cost / 2.0)
    extended[rows:, cols:] = 0.0
    extended[:rows, :cols] = cost
    row_ind, col_ind = linear_sum_assignment(extended)
    real = (row_ind < rows) & (col_ind < cols)
    matches = np.stack([row_ind[real], col_ind[real]], axis=1).astype(np.int64)
    matched_rows = np.zeros(rows, dtype=bool)
    matched_cols = np.zeros(cols, dtype=bool)
    matched_rows[matches[:, 0]] = True
    matched_cols[matches[:, 1]] = True
    return Assignment(matches, np.flatnonzero(~matched_rows), np.flatnonzero(~matched_cols))
