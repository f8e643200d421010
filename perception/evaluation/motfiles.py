"""Finding and loading MOT files: single files, MOTChallenge folders and flat folders."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.evaluation.errors import EvaluationError
from perception.motio import read_mot

logger = logging.getLogger(__name__)

GT_MIN_COLUMNS = 7  # the 7th column marks ignored boxes
PRED_MIN_COLUMNS = 6


@dataclass(frozen=True)
class SequenceFiles:
    """The ground-truth and prediction file of one named sequence."""

    name: str
    gt: Path
    pred: Path


def load_gt(path: Path | str) -> np.ndarray:
    """GT rows as read_mot gives them (ignored boxes are dropped later, by the evaluation)."""
    return read_mot(path, min_columns=GT_MIN_COLUMNS)


def load_pred(path: Path | str) -> np.ndarray:
    return read_mot(path, min_columns=PRED_MIN_COLUMNS)


def sequence_name(gt_file: Path) -> str:
    """``SEQ/gt/gt.txt`` and ``SEQ/gt.txt`` are named SEQ; any other file by its stem."""
    if gt_file.name == "gt.txt":
        parent = gt_file.parent
        return parent.parent.name if parent.name == "gt" else parent.name
    return gt_file.stem


def find_gt_sequences(path: Path) -> dict[str, Path]:
    """GT files by sequence name.

    ``path`` is a MOT file; a sequence folder holding ``gt/gt.txt`` (the MOTChallenge layout and
    what ``wildlive sim render`` writes); or a folder of sequences, each either ``SEQ/gt/gt.txt``,
    ``SEQ/gt.txt`` or a flat ``SEQ.txt``.
    """
    _require_exists(path, "ground truth")
    if path.is_file():
        return {sequence_name(path): path}
    if (path / "gt" / "gt.txt").is_file():
        return {path.name: path / "gt" / "gt.txt"}
    found: dict[str, Path] = {}
    for child in sorted(path.iterdir()):
        if child.is_dir():
            candidates = [child / "gt" / "gt.txt", child / "gt.txt"]
            gt_file = next((c for c in candidates if c.is_file()), None)
        else:
            gt_file = child if child.suffix == ".txt" else None
        if gt_file is None:
            continue
        name = sequence_name(gt_file)
        if name in found:
            raise EvaluationError(f"{path}: sequence {name!r} has two ground-truth files: {found[name]} and {gt_file}")
        found[name] = gt_file
    if not found:
        raise FileNotFoundError(f"{path}: no ground-truth files (expected SEQ/gt/gt.txt, SEQ/gt.txt or SEQ.txt)")
    return found


def pair_sequences(gt_path: Path | str, pred_path: Path | str) -> list[SequenceFiles]:
    """Match every GT sequence with its prediction file, by sequence name.

    A prediction folder holds one ``SEQ.txt`` per sequence. A GT sequence without predictions is
    an error (scoring only some sequences would flatter the tracker); predictions without GT are
    skipped with a warning.
    """
    gt_path, pred_path = Path(gt_path), Path(pred_path)
    gt_files = find_gt_sequences(gt_path)
    _require_exists(pred_path, "predictions")
    if pred_path.is_file():
        if len(gt_files) != 1:
            raise EvaluationError(
                f"{pred_path}: one prediction file for {len(gt_files)} ground-truth sequences; "
                "pass a folder with one SEQ.txt per sequence"
            )
        ((name, gt_file),) = gt_files.items()
        return [SequenceFiles(name, gt_file, pred_path)]
    pairs = []
    for name, gt_file in gt_files.items():
        pred_file = pred_path / f"{name}.txt"
        if not pred_file.is_file():
            raise FileNotFoundError(f"{pred_file}: no predictions for sequence {name!r}")
        pairs.append(SequenceFiles(name, gt_file, pred_file))
    for extra in sorted(set(p.stem for p in pred_path.glob("*.txt")) - set(gt_files)):
        logger.warning("%s: no ground truth for sequence %r, skipped", pred_path / f"{extra}.txt", extra)
    return pairs


def _require_exists(path: Path, what: str) -> None:
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such {what} file or folder")
