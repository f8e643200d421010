"""HOTA (Luiten et al., IJCV 2020) with TrackEval's definition and conventions.

For each localisation threshold alpha in 0.05, 0.10, ..., 0.95, detections are matched per
frame by the Hungarian algorithm on IoU weighted by a global association score between the
two ids; matches with IoU below alpha are dropped. DetA counts matched detections, AssA
scores how consistently matched pairs keep their ids. Reported values average over alpha.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.evaluation.frames import FramePair, box_iou

ALPHAS = np.arange(0.05, 0.99, 0.05)
_EPS = np.finfo(float).eps


@dataclass(frozen=True)
class HotaCurves:
    """Per-alpha counts and association scores; summable across sequences with ``combine``."""

    tp: np.ndarray
    fn: np.ndarray
    fp: np.ndarray
    assa: np.ndarray
    assre: np.ndarray
    asspr: np.ndarray
    loca: np.ndarray

    @property
    def deta_curve(self) -> np.ndarray:
        return self.tp / np.maximum(1.0, self.tp + self.fn + self.fp)

    @property
    def hota_curve(self) -> np.ndarray:
        return np.sqrt(self.deta_curve * self.assa)

    def summary(self) -> dict[str, float]:
        """Alpha-averaged scores, keyed by SequenceMetrics field name."""
        detre = self.tp / np.maximum(1.0, self.tp + self.fn)
        detpr = self.tp / np.maximum(1.0, self.tp + self.fp)
        return {
            "hota": float(self.hota_curve.mean()),
            "deta": float(self.deta_curve.mean()),
            "assa": float(self.assa.mean()),
            "detre": float(detre.mean()),
            "detpr": float(detpr.mean()),
            "assre": float(self.assre.mean()),
            "asspr": float(self.asspr.mean()),
            "loca": float(self.loca.mean()),
        }


def hota_curves(frames: list[FramePair]) -> HotaCurves:
    """HOTA curves of one sequence."""
    zeros = np.zeros(len(ALPHAS))
    num_gt = sum(len(f.gt_ids) for f in frames)
    num_pred = sum(len(f.pred_ids) for f in frames)
    if num_gt == 0 or num_pred == 0:
        ones = np.ones(len(ALPHAS))
        return HotaCurves(zeros, ones * num_gt, ones * num_pred, zeros, zeros, zeros, ones)

    gt_index = _IdIndex([f.gt_ids for f in frames])
    pred_index = _IdIndex([f.pred_ids for f in frames])
    steps = [(gt_index(f.gt_ids), pred_index(f.pred_ids), box_iou(f.gt_boxes, f.pred_boxes)) for f in frames]
    alignment, gt_count, pred_count = _global_alignment(steps, gt_index.size, pred_index.size)

    tp, fn, fp, loca_sum = zeros.copy(), zeros.copy(), zeros.copy(), zeros.copy()
    pair_matches = np.zeros((len(ALPHAS), gt_index.size, pred_index.size))
    for gt_ids, pred_ids, iou in steps:
        if len(gt_ids) == 0 or len(pred_ids) == 0:
            fn += len(gt_ids)
            fp += len(pred_ids)
            continue
        rows, cols = linear_sum_assignment(-(alignment[np.ix_(gt_ids, pred_ids)] * iou))
        matched_iou = iou[rows, cols]
        for a, alpha in enumerate(ALPHAS):
            keep = matched_iou >= alpha - _EPS
            matches = int(keep.sum())
            tp[a] += matches
            fn[a] += len(gt_ids) - matches
            fp[a] += len(pred_ids) - matches
            loca_sum[a] += matched_iou[keep].sum()
            pair_matches[a, gt_ids[rows[keep]], pred_ids[cols[keep]]] += 1

    union = np.maximum(1.0, gt_count + pred_count - pair_matches)
    weight = np.maximum(1.0, tp)
    assa = (pair_matches * pair_matches / union).sum(axis=(1, 2)) / weight
    assre = (pair_matches * pair_matches / np.maximum(1.0, gt_count)).sum(axis=(1, 2)) / weight
    asspr = (pair_matches * pair_matches / np.maximum(1.0, pred_count)).sum(axis=(1, 2)) / weight
    loca = np.maximum(1e-10, loca_sum) / np.maximum(1e-10, tp)
    return HotaCurves(tp, fn, fp, assa, assre, asspr, loca)


def combine(curves: list[HotaCurves]) -> HotaCurves:
    """Pool sequences: counts add up, association and localisation average weighted by TP."""
    tp = sum(c.tp for c in curves)
    weight = np.maximum(1.0, tp)
    loca_sum = sum(c.loca * c.tp for c in curves)
    return HotaCurves(
        tp=tp,
        fn=sum(c.fn for c in curves),
        fp=sum(c.fp for c in curves),
        assa=sum(c.assa * c.tp for c in curves) / weight,
        assre=sum(c.assre * c.tp for c in curves) / weight,
        asspr=sum(c.asspr * c.tp for c in curves) / weight,
        loca=np.maximum(1e-10, loca_sum) / np.maximum(1e-10, tp),
    )


class _IdIndex:
    """Maps arbitrary track ids onto 0..n-1 so they can index count matrices."""

    def __init__(self, id_arrays: list[np.ndarray]) -> None:
        self._values = np.unique(np.concatenate(id_arrays))
        self.size = len(self._values)

    def __call__(self, ids: np.ndarray) -> np.ndarray:
        return np.searchsorted(self._values, ids)


def _global_alignment(steps, num_gt_ids: int, num_pred_ids: int):
    """Jaccard alignment between every GT id and predicted id, from soft per-frame overlaps."""
    overlap = np.zeros((num_gt_ids, num_pred_ids))
    gt_count = np.zeros((num_gt_ids, 1))
    pred_count = np.zeros((1, num_pred_ids))
    for gt_ids, pred_ids, iou in steps:
        denominator = iou.sum(axis=0, keepdims=True) + iou.sum(axis=1, keepdims=True) - iou
        soft = np.where(denominator > _EPS, iou / np.where(denominator > _EPS, denominator, 1.0), 0.0)
        overlap[np.ix_(gt_ids, pred_ids)] += soft
        gt_count[gt_ids, 0] += 1
        pred_count[0, pred_ids] += 1
    alignment = overlap / (gt_count + pred_count - overlap)
    return alignment, gt_count, pred_count
