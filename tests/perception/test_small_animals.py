"""The small end of the animal sizes: the rendered nadir survey from 400 m (zebras 5 x 15 px, 74 animals).

Detections come from the scene's truth with 10 % misses and no other noise (the simulated detector as the
held-out real nadir clip is checked), so the figures are the tracker's alone: once with the rendered masks,
once from the boxes alone, as a human ground truth (or a box-only detector) gives them. WildLive runs at one window per
frame; ByteTrack gets detections of the whole frame on every frame.
"""

from __future__ import annotations

import numpy as np
import pytest

from autonomy.cli import main
from perception.evaluation import evaluate_arrays
from perception.motio import read_mot
from tests.helpers import REPO

FRAMES = 60
DETECTIONS = "miss_rate=0.1&false_positive_rate=0&box_jitter_px=0"


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    root = tmp_path_factory.mktemp("nadir")
    scene = root / "scene"
    assert (
        main(
            [
                "sim",
                "render",
                str(REPO / "configs/scenarios/nadir_survey.yaml"),
                "--out",
                str(scene),
                "--resolution",
                "4k",
                "--frames",
                str(FRAMES),
            ]
        )
        == 0
    )
    truth = read_mot(scene / "gt" / "gt.txt")
    # The same truth as a human would give it, boxes alone: detections without masks, as a real clip's.
    boxes = root / "boxes"
    (boxes / "gt").mkdir(parents=True)
    (boxes / "gt" / "gt.txt").write_bytes((scene / "gt" / "gt.txt").read_bytes())
    runs = {}
    for run, tracker, truth_dir, extra in (
        ("wildlive", "wildlive", scene, ["--sync", "--windows", "1"]),
        ("wildlive_threaded", "wildlive", scene, ["--windows", "1"]),
        ("wildlive_boxes", "wildlive", boxes, ["--windows", "1"]),
        ("bytetrack", "bytetrack", scene, []),
    ):
        out = root / run
        assert (
            main(
                [
                    "track",
                    str(scene / "video.mp4"),
                    "--model",
                    f"sim-gt:{truth_dir}?{DETECTIONS}",
                    "--tracker",
                    tracker,
                    "--out",
                    str(out),
                    *extra,
                ]
            )
            == 0
        )
        runs[run] = read_mot(out / "tracks.txt")
    return truth, runs


def test_wildlive_at_one_window_confirms_nearly_every_small_animal(survey):
    truth, runs = survey
    sizes = np.maximum(truth[:, 4], truth[:, 5])
    assert np.median(sizes) <= 17 and sizes.max() <= 40, np.percentile(sizes, [5, 50, 95])
    scores = evaluate_arrays(truth, runs["wildlive"], iou_threshold=0.1)
    animals = len(np.unique(truth[:, 1]))
    # At IoU 0.1 a track on an animal counts whatever its box's sub-pixel error: this is about being tracked.
    # Before the size rules (area 100 px^2 to start, a 21 px LK window), 0.58 MOTA at IoU 0.5 and 79 ids.
    assert scores.mota >= 0.9 and scores.idf1 >= 0.9, scores
    assert len(np.unique(runs["wildlive"][:, 1])) <= 1.15 * animals


def test_wildlive_at_one_window_meets_the_small_animal_targets(survey):
    truth, runs = survey
    wildlive = evaluate_arrays(truth, runs["wildlive"], iou_threshold=0.5)
    bytetrack = evaluate_arrays(truth, runs["bytetrack"], iou_threshold=0.5)
    # Measured (60 frames): WildLive 0.936 / 0.967 against ByteTrack's 0.861 / 0.926 (120 frames: 0.924 / 0.954
    # against 0.869 / 0.931). Before track windows slid to take in the animals waiting beside theirs, and before
    # LK's median stopped wearing down a small animal's own motion, 0.849 / 0.899: an animal waited up to 54
    # frames for a window, its box drifting and keeping the width it had before it turned.
    assert wildlive.mota >= 0.9 and wildlive.idf1 >= bytetrack.idf1, (wildlive, bytetrack)


def test_the_default_threaded_pipeline_at_one_window_meets_the_small_animal_targets(survey):
    truth, runs = survey
    # A job on every frame, applied on its own frame: the synchronous loop's tracks. Measured (60 frames): 0.936 /
    # 0.967; on four renders made before the renderer encoded on one thread, 0.911 to 0.936. A job every other
    # frame carrying both frames' windows scored 0.896 to 0.933 on them, and one carrying one frame's window,
    # half the synchronous loop's, 0.695 / 0.834.
    wildlive = evaluate_arrays(truth, runs["wildlive_threaded"], iou_threshold=0.5)
    bytetrack = evaluate_arrays(truth, runs["bytetrack"], iou_threshold=0.5)
    assert wildlive.mota >= 0.9 and wildlive.idf1 >= bytetrack.idf1, (wildlive, bytetrack)


def test_from_boxes_alone_wildlive_at_one_window_meets_the_small_animal_targets(survey):
    truth, runs = survey
    # A box holds ground beside a small animal; the points come from the part of it unlike the ground around.
    # Measured (60 frames): 0.928 / 0.956; with points from the whole box, 0.890 / 0.941.
    wildlive = evaluate_arrays(truth, runs["wildlive_boxes"], iou_threshold=0.5)
    bytetrack = evaluate_arrays(truth, runs["bytetrack"], iou_threshold=0.5)
    assert wildlive.mota >= 0.9 and wildlive.idf1 >= bytetrack.idf1, (wildlive, bytetrack)
