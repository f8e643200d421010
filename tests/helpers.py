"""Test helpers: paths to the read-only reference data in ../shared, and identities read off ground truth."""

from __future__ import annotations

import fcntl
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"


def shared_file(relative: str) -> Path:
    """A path under ../shared, skipping the test with a clear reason when absent."""
    path = SHARED / relative
    if not path.exists():
        pytest.skip(f"shared reference data {path} is absent")
    return path


def mot_iou(gt: np.ndarray, pred: np.ndarray) -> np.ndarray:
    """IoU of every pair of MOT rows (x, y, w, h in columns 2-5), written out here, not taken from the project."""
    a, b = gt[:, None, 2:6], pred[None, :, 2:6]
    iw = np.clip(np.minimum(a[..., 0] + a[..., 2], b[..., 0] + b[..., 2]) - np.maximum(a[..., 0], b[..., 0]), 0, None)
    ih = np.clip(np.minimum(a[..., 1] + a[..., 3], b[..., 1] + b[..., 3]) - np.maximum(a[..., 1], b[..., 1]), 0, None)
    inter = iw * ih
    return inter / (a[..., 2] * a[..., 3] + b[..., 2] * b[..., 3] - inter)


def truth_ids_of_tracks(truth: np.ndarray, tracks: np.ndarray, min_iou: float = 0.5) -> dict[int, dict[int, int]]:
    """Per frame, the truth id under each track id: MOT rows paired one to one (Hungarian on IoU, at least
    ``min_iou``), so identities are read off the ground truth, never off a detector's output."""
    from scipy.optimize import linear_sum_assignment

    paired: dict[int, dict[int, int]] = {}
    for frame in np.unique(tracks[:, 0]).astype(int):
        gt, pred = truth[truth[:, 0] == frame], tracks[tracks[:, 0] == frame]
        iou = mot_iou(gt, pred)
        rows, cols = linear_sum_assignment(-iou)
        paired[frame] = {int(pred[j, 1]): int(gt[i, 1]) for i, j in zip(rows, cols) if iou[i, j] >= min_iou}
    return paired


def animals_of_each_track(paired: dict[int, dict[int, int]]) -> dict[int, set[int]]:
    """Every truth id each track id was paired with over the run: one each, for a tracker that keeps identities."""
    animals: dict[int, set[int]] = {}
    for frame_pairs in paired.values():
        for track_id, truth_id in frame_pairs.items():
            animals.setdefault(track_id, set()).add(truth_id)
    return animals


def animals_kept_by_one_id(paired: dict[int, dict[int, int]], frames: range) -> set[int]:
    """The truth ids under the same single track id on every one of ``frames``."""
    kept = None
    for frame in frames:
        under = {(truth_id, track_id) for track_id, truth_id in paired.get(frame, {}).items()}
        kept = under if kept is None else kept & under
    return {truth_id for truth_id, _ in kept or ()}


def built_once(tmp_path_factory: pytest.TempPathFactory, name: str, build: Callable[[Path], None]) -> Path:
    """The folder ``name`` that ``build`` fills, built once per test session even with several xdist workers.

    ``build`` creates the folder. Workers share their base folder's parent; the first to take the lock builds,
    the others wait and reuse.
    """
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    root = tmp_path_factory.getbasetemp().parent if worker else tmp_path_factory.getbasetemp()
    folder = root / name
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = root / f"{name}.built"
        if not done.exists():
            shutil.rmtree(folder, ignore_errors=True)
            build(folder)
            done.touch()
    return folder
