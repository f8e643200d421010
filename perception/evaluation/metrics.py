"""Typed evaluation results."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, make_dataclass

from perception.evaluation.errors import EvaluationError


@dataclass(frozen=True)
class SequenceMetrics:
    """Tracking scores of one sequence, or of several pooled.

    Rates are fractions in [0, 1] (MOTA can be negative); ``motp_iou`` is the mean IoU of
    matched pairs. HOTA, DetA, AssA and their parts follow TrackEval and average over the
    alpha thresholds 0.05..0.95. A score without a denominator is NaN.
    """

    mota: float
    idf1: float
    idp: float
    idr: float
    idsw: int
    fp: int
    fn: int
    motp_iou: float
    mt: int
    ml: int
    hota: float
    deta: float
    assa: float
    num_frames: int
    num_gt: int
    pt: int
    frag: int
    recall: float
    precision: float
    num_gt_ids: int
    detre: float
    detpr: float
    assre: float
    asspr: float
    loca: float

    def to_dict(self) -> dict[str, float | int]:
        return asdict(self)


def _as_dict(self) -> dict[str, float | int]:
    return asdict(self)


# The same fields as SequenceMetrics, all float (a mean count is fractional), generated so the two
# can never drift apart.
MeanMetrics = make_dataclass(
    "MeanMetrics",
    [(f.name, float) for f in fields(SequenceMetrics)] + [("num_sequences", int)],
    frozen=True,
    namespace={
        "__doc__": "Unweighted mean of each SequenceMetrics field over sequences (how the WildLive paper averages).",
        "__module__": __name__,
        "to_dict": _as_dict,
    },
)


def mean_metrics(sequences: list[SequenceMetrics]) -> MeanMetrics:
    """The mean over sequences; NaN where any sequence has NaN."""
    if not sequences:
        raise EvaluationError("the mean over sequences needs at least one sequence")
    means = {f.name: math.fsum(getattr(s, f.name) for s in sequences) / len(sequences) for f in fields(SequenceMetrics)}
    return MeanMetrics(**means, num_sequences=len(sequences))


@dataclass(frozen=True)
class EvaluationReport:
    """Scores per sequence (in evaluation order), pooled over all of them, and their mean."""

    sequences: dict[str, SequenceMetrics]
    overall: SequenceMetrics
    mean: MeanMetrics
    iou_threshold: float

    def to_dict(self) -> dict[str, dict[str, float | int]]:
        """Sequence names as keys, plus ``overall`` and ``mean``."""
        result = {name: metrics.to_dict() for name, metrics in self.sequences.items()}
        result["overall"] = self.overall.to_dict()
        result["mean"] = self.mean.to_dict()
        return result
