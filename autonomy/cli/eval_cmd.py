"""``wildlive eval``: score tracker output against MOT ground truth."""

from __future__ import annotations

import argparse
import json
import math
from typing import TYPE_CHECKING

from perception.motio import MotFormatError

from autonomy.cli.errors import CliError

if TYPE_CHECKING:
    from perception.evaluation import EvaluationReport

# (header, field, kind): kind "rate" prints 4 decimals, "count" an integer (one decimal in the mean).
_COLUMNS = (
    ("MOTA", "mota", "rate"), ("IDF1", "idf1", "rate"), ("IDP", "idp", "rate"), ("IDR", "idr", "rate"),
    ("IDSW", "idsw", "count"), ("FP", "fp", "count"), ("FN", "fn", "count"), ("MOTP", "motp_iou", "rate"),
    ("MT", "mt", "count"), ("ML", "ml", "count"), ("HOTA", "hota", "rate"), ("DetA", "deta", "rate"),
    ("AssA", "assa", "rate"),
)  # fmt: skip
_RESERVED_KEYS = ("overall", "mean")


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "eval",
        help="score MOT tracking results (CLEAR, identity, HOTA)",
        description="Score tracker output against MOT ground truth, per sequence, pooled (OVERALL) "
        "and as the mean over sequences. GT rows whose 7th column is 0 are ignored.",
    )
    parser.add_argument(
        "--gt",
        required=True,
        help="ground-truth MOT file, a sequence folder with gt/gt.txt, or a folder of sequences "
        "(SEQ/gt/gt.txt, SEQ/gt.txt or SEQ.txt)",
    )
    parser.add_argument("--pred", required=True, help="prediction MOT file, or a folder with one SEQ.txt per sequence")
    parser.add_argument(
        "--iou",
        type=float,
        default=0.5,
        help="minimum IoU of a match for CLEAR/identity metrics (default 0.5; 0.1 is the WildLive paper's lenient protocol)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON keyed by sequence, plus 'overall' and 'mean'")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    if not 0.0 < args.iou <= 1.0:
        raise CliError(f"--iou must be in (0, 1], got {args.iou}")
    # motmetrics pulls in pandas (about a second); import it only when this command runs.
    from perception.evaluation import EvaluationError, evaluate_paths

    try:
        report = evaluate_paths(args.gt, args.pred, iou_threshold=args.iou)
    except (MotFormatError, EvaluationError) as exc:
        raise CliError(str(exc)) from None
    if args.json:
        clash = [name for name in report.sequences if name in _RESERVED_KEYS]
        if clash:
            raise CliError(f"sequence name {clash[0]!r} clashes with a summary key of the JSON output; rename it")
        print(json.dumps(_json_safe(report.to_dict()), indent=2))
    else:
        print(format_table(report))
    return 0


def format_table(report: EvaluationReport) -> str:
    """One row per sequence, then OVERALL (pooled) and MEAN (over sequences)."""
    rows = [(name, metrics, False) for name, metrics in report.sequences.items()]
    rows += [("OVERALL", report.overall, False), ("MEAN", report.mean, True)]
    name_width = max(len(name) for name, _, _ in rows)
    header = "  ".join([f"{'sequence':<{name_width}}"] + [f"{title:>7}" for title, _, _ in _COLUMNS])
    lines = [f"IoU threshold {report.iou_threshold:g}", header]
    for name, metrics, is_mean in rows:
        cells = [_cell(getattr(metrics, field), kind, is_mean) for _, field, kind in _COLUMNS]
        lines.append("  ".join([f"{name:<{name_width}}"] + [f"{cell:>7}" for cell in cells]))
    return "\n".join(lines)


def _cell(value: float, kind: str, is_mean: bool) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "-"
    if kind == "rate":
        return f"{value:.4f}"
    return f"{value:.1f}" if is_mean else f"{int(value)}"


def _json_safe(value):
    """NaN (a score without a denominator) becomes null, which strict JSON readers accept."""
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, float) and math.isnan(value):
        return None
    return value
