"""Benchmark rows and the markdown tables laid out like the WildLive paper's Table 1.

Table 1 has one row per tracker and fps, MOTA and IDF1 columns per resolution.
Here fps comes from the runs with the speed model (a real detector: detector
cost is what the comparison is about) and MOTA/IDF1 from the runs with the
accuracy model (``sim-gt`` on synthetic scenes), each over the same scenarios.
Across scenarios fps is pooled (all frames over all seconds) and scores are
the unweighted mean of the per-scenario scores, as the paper averages.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

SCORES = ("mota", "idf1", "hota", "mota_iou01", "idf1_iou01")


@dataclass(frozen=True)
class BenchRow:
    """One (sequence, resolution, model, tracker) run: timing and, when there is truth, scores.

    ``scored_against`` is ``truth`` (ground truth), ``reference`` (another tracker's output,
    an agreement figure only) or ``none``; scores are NaN without one.
    """

    sequence: str
    resolution: str
    model: str
    tracker: str
    frames: int
    fps: float
    decode_s: float
    detect_s: float
    track_s: float
    windows_per_frame: float
    full_scans: int
    scored_against: str = "none"
    mota: float = math.nan
    idf1: float = math.nan
    hota: float = math.nan
    mota_iou01: float = math.nan
    idf1_iou01: float = math.nan

    def to_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class TableCell:
    """One tracker at one resolution: pooled fps (speed model) and mean scores (accuracy model)."""

    fps: float
    fps_frames: int
    mota: float
    idf1: float
    sequences: int


def summarise(
    rows: Sequence[BenchRow], speed_model: str, accuracy_model: str, trackers: Sequence[str], resolutions: Sequence[str]
) -> dict[str, dict[str, TableCell]]:
    """``{tracker: {resolution: TableCell}}``: fps from ``speed_model`` runs, scores from ``accuracy_model`` runs.

    Only runs scored against ground truth give scores; a tracker/resolution with no run at all is absent.
    """
    table: dict[str, dict[str, TableCell]] = {}
    for tracker in trackers:
        for resolution in resolutions:
            timed = [r for r in rows if (r.tracker, r.resolution, r.model) == (tracker, resolution, speed_model)]
            scored = [
                r for r in rows
                if (r.tracker, r.resolution, r.model) == (tracker, resolution, accuracy_model) and r.scored_against == "truth"
            ]  # fmt: skip
            if not timed and not scored:
                continue
            frames = sum(r.frames for r in timed)
            seconds = sum(r.frames / r.fps for r in timed if r.fps > 0)
            table.setdefault(tracker, {})[resolution] = TableCell(
                fps=frames / seconds if seconds > 0 else math.nan,
                fps_frames=frames,
                mota=_mean([r.mota for r in scored]),
                idf1=_mean([r.idf1 for r in scored]),
                sequences=len(scored),
            )
    return table


def markdown_table(
    rows: Sequence[BenchRow], speed_model: str, accuracy_model: str, trackers: Sequence[str], resolutions: Sequence[str]
) -> str:
    """Table 1: tracker rows; fps, MOTA and IDF1 (IoU 0.5, in %) columns per resolution."""
    table = summarise(rows, speed_model, accuracy_model, trackers, resolutions)
    header = ["Tracker"]
    for resolution in resolutions:
        name = resolution.upper()
        header += [f"{name} fps", f"{name} MOTA", f"{name} IDF1"]
    lines = [_line(header), _line(["---"] + ["---:"] * (len(header) - 1))]
    for tracker in trackers:
        cells = [tracker]
        for resolution in resolutions:
            cell = table.get(tracker, {}).get(resolution)
            if cell is None:
                cells += ["–", "–", "–"]
            else:
                cells += [_number(cell.fps, 2), _percent(cell.mota), _percent(cell.idf1)]
        lines.append(_line(cells))
    return "\n".join(lines)


def detail_table(rows: Sequence[BenchRow]) -> str:
    """Every run: timing per stage and all scores (in %)."""
    header = [
        "Sequence", "Res", "Model", "Tracker", "Frames", "fps", "decode s", "detect s", "track s", "win/frame",
        "full scans", "vs", "MOTA", "IDF1", "HOTA", "MOTA@0.1", "IDF1@0.1",
    ]  # fmt: skip
    lines = [_line(header), _line(["---"] * 4 + ["---:"] * 7 + ["---"] + ["---:"] * 5)]
    for r in rows:
        lines.append(
            _line(
                [
                    r.sequence,
                    r.resolution,
                    r.model,
                    r.tracker,
                    str(r.frames),
                    _number(r.fps, 2),
                    _number(r.decode_s, 1),
                    _number(r.detect_s, 1),
                    _number(r.track_s, 1),
                    _number(r.windows_per_frame, 1),
                    str(r.full_scans),
                    r.scored_against,
                    *(_percent(getattr(r, s)) for s in SCORES),
                ]
            )  # fmt: skip
        )
    return "\n".join(lines)


def _mean(values: list[float]) -> float:
    return math.fsum(values) / len(values) if values else math.nan


def _number(value: float, digits: int) -> str:
    return "–" if math.isnan(value) else f"{value:.{digits}f}"


def _percent(value: float) -> str:
    return "–" if math.isnan(value) else f"{100 * value:.2f}"


def _line(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"
