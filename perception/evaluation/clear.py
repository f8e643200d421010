"""CLEAR MOT and identity metrics computed by motmetrics, the reference implementation."""

from __future__ import annotations

import logging
from contextlib import contextmanager
from dataclasses import dataclass

import motmetrics as mm
import numpy as np

from perception.evaluation import numpy_compat  # noqa: F401  (must precede motmetrics' IoU)
from perception.evaluation.frames import FramePair

_METRICS = (
    "mota", "idf1", "idp", "idr", "recall", "precision", "num_switches", "num_false_positives",
    "num_misses", "num_fragmentations", "motp", "mostly_tracked", "partially_tracked",
    "mostly_lost", "num_frames", "num_objects", "num_unique_objects",
)  # fmt: skip


@dataclass(frozen=True)
class ClearResult:
    mota: float
    idf1: float
    idp: float
    idr: float
    recall: float
    precision: float
    idsw: int
    fp: int
    fn: int
    frag: int
    motp_iou: float
    mt: int
    pt: int
    ml: int
    num_frames: int
    num_gt: int
    num_gt_ids: int


def accumulate(frames: list[FramePair], iou_threshold: float) -> mm.MOTAccumulator:
    """Feed every frame to a motmetrics accumulator, with pairs below ``iou_threshold`` unmatchable."""
    accumulator = mm.MOTAccumulator(auto_id=False)
    for pair in frames:
        # motmetrics works with the distance 1 - IoU; pairs farther than max_iou become NaN.
        distances = mm.distances.iou_matrix(pair.gt_boxes, pair.pred_boxes, max_iou=1.0 - iou_threshold)
        accumulator.update(pair.gt_ids, pair.pred_ids, distances, frameid=pair.frame)
    return accumulator


def clear_results(accumulators: list[mm.MOTAccumulator], names: list[str]) -> tuple[list[ClearResult], ClearResult]:
    """Per-sequence results and the pooled result, as motmetrics' ``compute_many`` gives them."""
    host = mm.metrics.create()
    with _quiet_root_logger():
        summary = host.compute_many(accumulators, metrics=list(_METRICS), names=names, generate_overall=True)
    per_sequence = [_result(summary.loc[name]) for name in names]
    return per_sequence, _result(summary.loc["OVERALL"])


@contextmanager
def _quiet_root_logger():
    """motmetrics logs its own timings to the root logger at INFO; keep them out of our output."""
    previous = logging.root.manager.disable
    logging.disable(max(previous, logging.INFO))
    try:
        yield
    finally:
        logging.disable(previous)


def _result(row) -> ClearResult:
    return ClearResult(
        mota=float(row["mota"]),
        idf1=float(row["idf1"]),
        idp=float(row["idp"]),
        idr=float(row["idr"]),
        recall=float(row["recall"]),
        precision=float(row["precision"]),
        idsw=int(row["num_switches"]),
        fp=int(row["num_false_positives"]),
        fn=int(row["num_misses"]),
        frag=int(row["num_fragmentations"]),
        # motmetrics' MOTP is the mean distance 1 - IoU over matches.
        motp_iou=float(1.0 - row["motp"]) if np.isfinite(row["motp"]) else float("nan"),
        mt=int(row["mostly_tracked"]),
        pt=int(row["partially_tracked"]),
        ml=int(row["mostly_lost"]),
        num_frames=int(row["num_frames"]),
        num_gt=int(row["num_objects"]),
        num_gt_ids=int(row["num_unique_objects"]),
    )
