"""Accuracy on the 21 real 4K WildLive frames against the verified ground truth in tests/data (see its README)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from autonomy.cli import main
from autonomy.config import load_config
from perception.detector import load_detector, read_image, sliced_windows
from perception.evaluation import evaluate_arrays
from perception.evaluation.frames import box_iou
from perception.motio import read_mot
from tests.helpers import REPO, shared_file

ZEBRA = 22
FRAMES = "data/wildlive-dji0117/frames"
TRUTH = read_mot(REPO / "tests/data/wildlive-dji0117/gt.txt")


def _truth(frame: int, zebras: bool | None = True) -> np.ndarray:
    """(N, 4) x1, y1, x2, y2 on ``frame`` of the zebras, the other animals (``zebras=False``) or all (None)."""
    rows = TRUTH[TRUTH[:, 0] == frame]
    if zebras is not None:
        rows = rows[(rows[:, 7] == ZEBRA) == zebras]
    return np.concatenate([rows[:, 2:4], rows[:, 2:4] + rows[:, 4:6]], axis=1)


def _xywh(boxes: np.ndarray) -> np.ndarray:
    return np.concatenate([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]], axis=1)


def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return box_iou(_xywh(np.asarray(a, float).reshape(-1, 4)), _xywh(np.asarray(b, float).reshape(-1, 4)))


def _found(frame: int, boxes: list[tuple[float, ...]]) -> tuple[int, int]:
    """Zebras matched one to one at IoU 0.5, and detections that are neither a match nor the antelope."""
    zebras, detected = _truth(frame), np.asarray(boxes, float).reshape(-1, 4)
    overlap = _iou(zebras, detected)
    rows, cols = linear_sum_assignment(-overlap)
    matched = {c for r, c in zip(rows, cols) if overlap[r, c] >= 0.5}
    others = _truth(frame, zebras=False)
    spare = [j for j in range(len(detected)) if j not in matched]
    false = sum(not (len(others) and _iou(detected[j], others).max() >= 0.5) for j in spare)
    return len(matched), false


def _default_model():
    """The configured ``detector.model``, taken from the project root as ``wildlive`` takes it."""
    model = REPO / load_config(None).detector.model
    if not model.exists():
        pytest.skip(f"the default model {model} is absent")
    return model


def _track(frames, out, *flags: str):
    assert main(["track", str(frames), "--out", str(out), *flags]) == 0
    assert json.loads((out / "summary.json").read_text())["model"] == str(_default_model().resolve())
    zebras = TRUTH[TRUTH[:, 7] == ZEBRA]
    return evaluate_arrays(zebras, read_mot(out / "tracks.txt"), iou_threshold=0.5)


def test_default_track_on_the_real_clip_scores_against_the_verified_truth(tmp_path):
    frames = shared_file(FRAMES)
    _default_model()
    # The default configuration, as a user runs it: threaded pipeline, one re-detection window, detector.model.
    scores = _track(frames, tmp_path / "threaded")
    # Measured (yolox-nano-416, 1 window, threaded, a job every 2 frames applied 1 frame late, native-scale
    # second look in the full scan): MOTA 0.905, IDF1 0.950, no id switch, whatever the machine's load.
    # Free-running, without the second look, gave 0.890-0.894 on a quiet machine and 0.886 under a loaded CI
    # run. Before, 0.835 / 0.910: zebras 3 and 4 of the tight group sat across the window grid and were never
    # seen whole, and when seen whole their box held 54 % of zebra 5's.
    assert scores.mota >= 0.85 and scores.idf1 >= 0.9, scores
    assert scores.idsw == 0, scores
    # Threading only moves work between cores: it scores as the synchronous loop does (0.905 / 0.950).
    inline = _track(frames, tmp_path / "sync", "--sync")
    assert abs(scores.mota - inline.mota) <= 0.01 and abs(scores.idf1 - inline.idf1) <= 0.01, (scores, inline)


@pytest.mark.parametrize("frame", [11, 20])
def test_default_detector_finds_the_zebras_of_frames_11_and_20(frame):
    detector = load_detector(load_config(None).detector, model=str(_default_model()))
    found = detector.detect_sliced(read_image(shared_file(f"{FRAMES}/{frame:06d}.jpg")))
    matched, false = _found(frame, [d.box for d in found if d.class_id == ZEBRA])
    # Frame 20 gave 11 before the native-scale second look: zebra 7's only whole view, in a shrunk slice,
    # took in its shadow (IoU 0.41).
    assert matched >= 12, (matched, false)
    assert matched / (matched + false) >= 0.9, (matched, false)


def test_sliced_detection_keeps_zebras_walking_in_file_apart():
    # Frame 20 as yolo11n-320 sees it: SAHI's greedy merging fused the zebra at the left edge (1) with its
    # neighbour's side, and the front of the tight group (5) with the two behind it (8 of 13 zebras found).
    # The merge alone: yolo11n's native-scale second look costs it one zebra on this frame (10 found).
    detector = load_detector(shared_file("models/yolo11n-320-fp32.onnx"), refine_native=False)
    found = [d.box for d in detector.detect_sliced(read_image(shared_file(f"{FRAMES}/000020.jpg")))]
    matched, false = _found(20, found)
    assert matched >= 11, (matched, false)
    rows = TRUTH[(TRUTH[:, 0] == 20) & (TRUTH[:, 7] == ZEBRA)]
    for track_id in (1, 2, 4, 5):
        zebra = _truth(20)[rows[:, 1] == track_id]
        assert _iou(zebra, found).max() >= 0.5, (track_id, zebra, found)


def test_views_that_a_shrunk_slice_cuts_are_flagged_at_its_edge():
    # yolov8n-seg-320 on 640 px slices (shrunk by half) puts the side of a cut box 1 input pixel (2 frame
    # pixels) inside the slice; such a view must not pass as a whole animal.
    detector = load_detector(shared_file("models/yolov8n-seg-320-fp32.onnx"))
    frame = read_image(shared_file(f"{FRAMES}/000001.jpg"))
    windows = sliced_windows(frame.shape[1], frame.shape[0], 640, 0.2)
    animals = _truth(1, zebras=None)
    checked = 0
    for window, found in zip(windows, detector.detect_windows(frame, windows)):
        wx1, wy1, wx2, wy2 = window.box
        inside = np.clip(animals, [wx1, wy1, wx1, wy1], [wx2, wy2, wx2, wy2])
        visible = (inside[:, 2] > inside[:, 0]) & (inside[:, 3] > inside[:, 1])
        cut = visible & (_area(inside) < 0.9 * _area(animals))
        for d in found:
            overlap = _iou(d.box, inside)[0]
            best = int(np.argmax(overlap))
            if overlap[best] >= 0.5 and cut[best]:
                checked += 1
                assert d.at_window_edge, (window, d.box, animals[best])
    assert checked >= 5


def _area(boxes: np.ndarray) -> np.ndarray:
    return (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
