"""The tracker at both ends of the animal sizes it meets: 5 x 15 px (a zebra straight down from 400 m at 4K)
and 40 x 120 px (a zebra from 60 m). Each size-dependent constant either scales with the animal or holds at both.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from perception.tracker import TrackerConfig, WildLiveTracker
from perception.tracker.flow import lk_velocity_trust
from perception.tracker.points import select_points, to_gray
from perception.types import Detection
from tests.perception.tracker_scenes import Scene

SMALL = (7, 2, 0.8, 0.3)  # radii (15 x 5 px) and motion per frame
LARGE = (60, 20, 3.0, 1.0)  # 121 x 41 px


def _drift(blob, config: TrackerConfig, seed: int, frames: int = 60) -> float:
    """Centre error (px) after ``frames`` frames of LK alone, from one detection on frame 1."""
    scene = Scene(640, 480, [(200, 240, *blob)], seed=seed)
    tracker = WildLiveTracker((640, 480), config)
    for index in range(1, frames + 1):
        frame, masks = scene.render(index)
        (truth,) = scene.detections(masks)
        found = [(w, [truth]) for w in tracker.plan_windows(index)] if index == 1 else []
        tracks = tracker.update(frame, found)
    (track,) = tracks
    (bx1, by1, bx2, by2), (tx1, ty1, tx2, ty2) = track.box, truth.box
    return float(np.hypot((bx1 + bx2 - tx1 - tx2) / 2, (by1 + by2 - ty1 - ty2) / 2))


@pytest.mark.parametrize("blob", [SMALL, LARGE], ids=["5px-wide", "41px-wide"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_lk_alone_keeps_the_box_on_the_animal_at_both_ends(blob, seed):
    width = 2 * blob[1] + 1
    # 60 frames without a re-detection: 50 px of travel for the small animal, 190 for the large one.
    assert _drift(blob, TrackerConfig(), seed) < 0.1 * width


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_window_wider_than_a_small_animal_leaves_its_box_behind(seed):
    # The paper's fixed 21 px window and five levels (lk_fit_levels off) see mostly ground around a 5 px animal.
    fitted = _drift(SMALL, TrackerConfig(), seed)
    fixed = _drift(SMALL, TrackerConfig(lk_fit_levels=False), seed)
    assert fixed > 1.5 and fixed > 4 * fitted, (fitted, fixed)


@pytest.mark.parametrize("radii, starts", [((1, 1), False), ((2, 2), True), ((7, 2), True), ((60, 20), True)])
def test_detections_from_4x4_px_up_start_tracklets(radii, starts):
    scene = Scene(640, 480, [(320, 240, *radii, 0, 0)], seed=4)
    frame, masks = scene.render(1)
    (animal,) = scene.detections(masks)
    tracker = WildLiveTracker((640, 480))
    tracks = tracker.update(frame, [(w, [animal]) for w in tracker.plan_windows(1)])
    assert bool(tracks) is starts, animal.box


@pytest.mark.parametrize("across", [5, 9, 41])
def test_points_keep_off_the_outline_by_a_margin_that_fits_the_animal(across):
    rng = np.random.default_rng(across)
    image = rng.integers(0, 255, (200, 300), dtype=np.uint8)
    mask = np.zeros((across, 3 * across), np.uint8)
    cv2.ellipse(mask, (3 * across // 2, across // 2), (3 * across // 2, across // 2), 0, 0, 360, 1, -1)
    det = Detection((100, 50, 100 + 3 * across, 50 + across), 0.9, 22, "zebra", mask.astype(bool), (100, 50))
    config = TrackerConfig()
    points = select_points(to_gray(image), det, config.points_per_track, config)
    inside = cv2.distanceTransform(np.pad(mask, 1), cv2.DIST_L2, 5)[1:-1, 1:-1]
    margin = min(config.point_mask_erosion_px, across // 4)
    depth = [inside[int(y) - 50, int(x) - 100] for x, y in points]
    # Three points are what the median-motion check needs; five fit an animal 9 px across.
    assert len(points) >= (3 if across < 9 else config.points_per_track), points
    assert min(depth) > margin, (margin, depth)


@pytest.mark.parametrize(
    "across, trust", [(5, 0.0), (21, 0.0), (31.5, 0.5), (42, 1.0), (120, 1.0)], ids=lambda v: str(v)
)
def test_lk_motion_counts_towards_an_animals_own_motion_only_once_it_is_wider_than_the_window(across, trust):
    # With the default 21 px window: nothing at the window's width or below, all from twice it.
    assert lk_velocity_trust(across, TrackerConfig().lk_window) == pytest.approx(trust)
