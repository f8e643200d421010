"""Multi-object tracking evaluation: CLEAR MOT and identity metrics (motmetrics) and HOTA (TrackEval's definition)."""

from perception.evaluation import numpy_compat  # noqa: F401  (patches NumPy before motmetrics runs)
from perception.evaluation.errors import EvaluationError
from perception.evaluation.evaluate import evaluate_arrays, evaluate_files, evaluate_paths, evaluate_sequences
from perception.evaluation.metrics import EvaluationReport, MeanMetrics, SequenceMetrics
from perception.evaluation.motfiles import SequenceFiles, pair_sequences

__all__ = [
    "EvaluationError",
    "EvaluationReport",
    "MeanMetrics",
    "SequenceFiles",
    "SequenceMetrics",
    "evaluate_arrays",
    "evaluate_files",
    "evaluate_paths",
    "evaluate_sequences",
    "pair_sequences",
]
