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


def _render(root, frames: int):
    """The nadir survey rendered at 4K, and a copy of its truth with boxes alone (as a human would give it)."""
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
                str(frames),
            ]
        )
        == 0
    )
    boxes = root / "boxes"
    (boxes / "gt").mkdir(parents=True)
    (boxes / "gt" / "gt.txt").write_bytes((scene / "gt" / "gt.txt").read_bytes())
    return scene, boxes


def _track(video, out, truth_dir, tracker: str, extra: list[str], seed: int = 0):
    detections = f"{DETECTIONS}&seed={seed}"
    command = ["track", str(video), "--model", f"sim-gt:{truth_dir}?{detections}", "--tracker", tracker]
    assert main([*command, "--out", str(out), *extra]) == 0
    return read_mot(out / "tracks.txt")


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    root = tmp_path_factory.mktemp("nadir")
    scene, boxes = _render(root, FRAMES)
    runs = {
        run: _track(scene / "video.mp4", root / run, truth_dir, tracker, extra)
        for run, tracker, truth_dir, extra in (
            ("wildlive", "wildlive", scene, ["--sync", "--windows", "1"]),
            ("wildlive_threaded", "wildlive", scene, ["--windows", "1"]),
            ("wildlive_boxes", "wildlive", boxes, ["--windows", "1"]),
            ("bytetrack", "bytetrack", scene, []),
        )
    }
    return read_mot(scene / "gt" / "gt.txt"), runs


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
    # Measured (60 frames): WildLive 0.936 / 0.968 against ByteTrack's 0.861 / 0.926 (120 frames: 0.938 / 0.969
    # against 0.869 / 0.931). Before track windows slid to take in the animals waiting beside theirs, and before
    # LK's median stopped wearing down a small animal's own motion, 0.849 / 0.899: an animal waited up to 54
    # frames for a window, its box drifting and keeping the width it had before it turned.
    assert wildlive.mota >= 0.9 and wildlive.idf1 >= bytetrack.idf1, (wildlive, bytetrack)


def test_the_default_threaded_pipeline_at_one_window_meets_the_small_animal_targets(survey):
    truth, runs = survey
    # A job on every frame, applied on its own frame: the synchronous loop's tracks. Measured (60 frames): 0.936 /
    # 0.968; on four renders made before the renderer encoded on one thread, 0.911 to 0.936. A job every other
    # frame carrying both frames' windows scored 0.896 to 0.933 on them, and one carrying one frame's window,
    # half the synchronous loop's, 0.695 / 0.834.
    wildlive = evaluate_arrays(truth, runs["wildlive_threaded"], iou_threshold=0.5)
    bytetrack = evaluate_arrays(truth, runs["bytetrack"], iou_threshold=0.5)
    assert wildlive.mota >= 0.9 and wildlive.idf1 >= bytetrack.idf1, (wildlive, bytetrack)


def test_from_boxes_alone_wildlive_at_one_window_meets_the_small_animal_targets(survey):
    truth, runs = survey
    # A box holds ground beside a small animal; the points come from the part of it unlike the ground around.
    # Measured (60 frames): 0.948 / 0.974; 0.928 / 0.956 before the fallback matches by distance and
    # containment; with points from the whole box, 0.890 / 0.941.
    wildlive = evaluate_arrays(truth, runs["wildlive_boxes"], iou_threshold=0.5)
    bytetrack = evaluate_arrays(truth, runs["bytetrack"], iou_threshold=0.5)
    assert wildlive.mota >= 0.9 and wildlive.idf1 >= bytetrack.idf1, (wildlive, bytetrack)


@pytest.mark.slow  # 120 frames of 4K rendered and tracked four times: about two minutes on two cores
@pytest.mark.parametrize("seed", [0, 2])
def test_from_boxes_alone_over_120_frames_wildlive_holds_the_small_animal_targets(tmp_path, seed):
    # Long enough for a track whose points hold to the ground to drift off its animal between windows (0.5 px a
    # frame over 40 frames), and for a grazing animal to turn under its track: the next detection of the animal,
    # beyond IoU's reach, sights the track by distance or by lying inside its box. Measured: 0.946 / 0.973 (seed
    # 0) and 0.929 / 0.962 (seed 2), against ByteTrack's 0.869 / 0.931 and 0.879 / 0.936; with neither
    # fallback, 0.923 / 0.946 and 0.886 / 0.919.
    scene, boxes = _render(tmp_path, 120)
    truth = read_mot(scene / "gt" / "gt.txt")
    video = scene / "video.mp4"
    wildlive = evaluate_arrays(truth, _track(video, tmp_path / "w", boxes, "wildlive", ["--windows", "1"], seed), 0.5)
    bytetrack = evaluate_arrays(truth, _track(video, tmp_path / "b", boxes, "bytetrack", [], seed), 0.5)
    assert wildlive.mota >= 0.9 and wildlive.idf1 >= bytetrack.idf1, (wildlive, bytetrack)
