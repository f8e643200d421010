"""Behaviour of the synthetic world: geometry, ground truth, occlusion, motion and texture."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from perception.camera import CameraConfig
from sim.scenario import HerdConfig
from sim.world import CameraPose, World
from sim.world.geometry import PinholeView

SMALL = CameraConfig(width=640, height=360, hfov_deg=70.0)
# One seed for most tests: ground textures take seconds to build and are cached per seed.
SEED = 4


def single(species: str, east: float, north: float, heading: float = 0.0) -> HerdConfig:
    return HerdConfig(
        species=species,
        count=1,
        center_east_m=east,
        center_north_m=north,
        spread_m=0.01,
        heading_deg=heading,
        behaviour="graze",
    )


def test_boxes_are_the_tight_bounds_of_their_masks():
    world = World(
        [
            HerdConfig(species="zebra", count=12, spread_m=12.0),
            single("elephant", 6.0, 5.0),
            single("giraffe", -7.0, -4.0),
        ],
        seed=SEED,
    )
    pose = CameraPose(0.0, 0.0, 35.0, gimbal_pitch_deg=-90.0)
    for _ in range(3):
        frame = world.render(pose, SMALL)
        assert frame.image.shape == (360, 640, 3) and frame.image.dtype == np.uint8
        assert frame.id_map.dtype == np.uint16
        assert {b.animal_id for b in frame.boxes} == set(np.unique(frame.id_map)) - {0}
        for box in frame.boxes:
            ys, xs = np.nonzero(frame.id_map == box.animal_id)
            assert xs.min() == box.x and ys.min() == box.y
            assert xs.max() == box.x + box.w - 1 and ys.max() == box.y + box.h - 1
            assert 0.0 < box.visibility <= 1.0
        world.step(0.5)


def test_ids_are_stable_and_follow_their_animals():
    world = World(
        [HerdConfig(species="zebra", count=8, spread_m=8.0, behaviour="walk", heading_deg=90.0, speed_m_s=2.0)],
        seed=SEED,
    )
    pose = CameraPose(0.0, 0.0, 40.0)
    gsd = 40.0 / SMALL.fx
    previous = None
    for _ in range(5):
        frame = world.render(pose, SMALL)
        centres = {b.animal_id: (b.x + b.w / 2, b.y + b.h / 2) for b in frame.boxes if b.visibility == 1.0}
        assert all(b.coco_class == 22 for b in frame.boxes)
        if previous is not None:
            common = set(centres) & set(previous)
            assert len(common) >= 4
            for animal_id in common:
                step_px = math.dist(centres[animal_id], previous[animal_id])
                # 0.2 s at up to ~2.5 m/s is at most ~0.5 m; another animal would be further away.
                assert step_px < 0.8 / gsd, animal_id
        previous = centres
        world.step(0.2)


def test_animal_positions_project_to_box_centres_at_nadir():
    """Projection is computed here independently: nadir, yaw 0, image up = north."""
    world = World(
        [
            HerdConfig(species="zebra", count=10, spread_m=10.0),
            single("giraffe", 8.0, -6.0, 40.0),
            single("elephant", -9.0, 7.0, 300.0),
        ],
        seed=SEED,
    )
    camera = CameraConfig(width=960, height=540, hfov_deg=70.0)
    altitude = 45.0
    frame = world.render(CameraPose(0.0, 0.0, altitude, gimbal_pitch_deg=-90.0, gimbal_yaw_deg=0.0), camera)
    boxes = {b.animal_id: b for b in frame.boxes}
    checked = 0
    for animal in world.animals:
        box = boxes.get(animal.animal_id)
        if box is None or box.visibility < 1.0:
            continue
        depth = altitude - animal.up_m
        u = camera.width / 2 + camera.fx * animal.east_m / depth
        v = camera.height / 2 - camera.fx * animal.north_m / depth
        assert math.dist((u, v), (box.x + box.w / 2, box.y + box.h / 2)) <= 2.0, animal
        checked += 1
    assert checked >= 8


def test_nearer_animals_occlude_farther_ones():
    # The giraffe's back is higher than the zebra's, so from above it hides part of the zebra.
    world = World([single("zebra", 0.0, 0.0, 90.0), single("giraffe", 0.6, 0.0, 0.0)], seed=SEED)
    frame = world.render(CameraPose(0.0, 0.0, 30.0), SMALL)
    boxes = {b.animal_id: b for b in frame.boxes}
    assert boxes[2].visibility == 1.0
    assert 0.0 < boxes[1].visibility < 0.95
    alone = World([single("zebra", 0.0, 0.0, 90.0)], seed=SEED).render(CameraPose(0.0, 0.0, 30.0), SMALL)
    full = np.count_nonzero(alone.id_map == 1)
    assert np.count_nonzero(frame.id_map == 1) == pytest.approx(boxes[1].visibility * full, rel=0.02)


def test_animals_cut_by_the_frame_edge_are_clipped_and_partly_visible():
    camera = SMALL
    altitude = 30.0
    world = World([single("elephant", 0.0, 0.0, 90.0), single("zebra", 15.0, 0.0)], seed=SEED)
    elephant_state = world.animals[0]
    # Put the right image edge through the elephant's centre (at the height of its back).
    half_width_m = (altitude - elephant_state.up_m) * (camera.width / 2) / camera.fx
    frame = world.render(CameraPose(-half_width_m, 0.0, altitude), camera)
    boxes = {b.animal_id: b for b in frame.boxes}
    assert 2 not in boxes  # entirely outside the frame: no row
    elephant = boxes[1]
    assert elephant.x + elephant.w == camera.width
    assert 0.3 < elephant.visibility < 0.7


def test_walking_herd_moves_along_its_heading_and_stays_together():
    world = World(
        [HerdConfig(species="zebra", count=15, spread_m=10.0, heading_deg=90.0, behaviour="walk", speed_m_s=1.5)],
        seed=SEED,
    )
    start = np.array([[a.east_m, a.north_m] for a in world.animals])
    for _ in range(200):
        world.step(0.1)
    end = np.array([[a.east_m, a.north_m] for a in world.animals])
    shift = end.mean(axis=0) - start.mean(axis=0)
    assert 15.0 < shift[0] < 32.0 and abs(shift[1]) < 8.0
    assert np.linalg.norm(end - end.mean(axis=0), axis=1).max() < 25.0
    assert world.time_s == pytest.approx(20.0)


def test_geodetic_positions_agree_with_local_ones():
    import pymap3d

    world = World([single("zebra", 120.0, -80.0)], seed=SEED)
    animal = world.animals[0]
    east, north, up = pymap3d.geodetic2enu(animal.lat_deg, animal.lon_deg, animal.alt_amsl_m, 0.02, 36.90, 1780.0)
    assert (east, north, up) == pytest.approx((120.0, -80.0, animal.up_m), abs=0.02)
    pose = CameraPose.from_geodetic(world.frame, animal.lat_deg, animal.lon_deg, 1840.0)
    assert (pose.east_m, pose.north_m, pose.up_m) == pytest.approx((animal.east_m, animal.north_m, 60.0), abs=0.01)


def test_gimbal_yaw_rotates_the_image_and_oblique_views_see_far_ground():
    world = World([single("zebra", 0.0, 10.0)], seed=SEED)
    north_up = world.render(CameraPose(0.0, 0.0, 40.0, gimbal_yaw_deg=0.0), SMALL).boxes[0]
    east_up = world.render(CameraPose(0.0, 0.0, 40.0, gimbal_yaw_deg=90.0), SMALL).boxes[0]
    # Facing north the zebra (10 m north) is above the centre; facing east it is to the left.
    assert north_up.y + north_up.h / 2 < SMALL.height / 2 - 50
    assert east_up.x + east_up.w / 2 < SMALL.width / 2 - 50
    with pytest.raises(ValueError, match="horizon"):
        world.render(CameraPose(0.0, 0.0, 40.0, gimbal_pitch_deg=-15.0), SMALL)


def test_ground_has_trackable_corners_everywhere_and_changes_across_the_world():
    world = World([single("zebra", 500.0, 500.0)], seed=SEED)
    camera = CameraConfig(width=960, height=540)
    image = world.render(CameraPose(0.0, 0.0, 60.0), camera).image
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    corners = cv2.goodFeaturesToTrack(gray, maxCorners=2000, qualityLevel=0.01, minDistance=8).reshape(-1, 2)
    cells = {(int(x * 4 // camera.width), int(y * 4 // camera.height)) for x, y in corners}
    assert len(corners) > 400 and len(cells) == 16
    # Views one meso period (153.6 m) apart do not repeat: the other layers differ there.
    shifted = world.render(CameraPose(153.6, 0.0, 60.0), camera).image
    assert np.abs(image.astype(int) - shifted.astype(int)).mean() > 10.0


def test_same_seed_same_pixels_other_seed_other_world():
    herds = [HerdConfig(species="zebra", count=6, spread_m=6.0)]
    pose = CameraPose(0.0, 0.0, 30.0)
    a, b = World(herds, seed=SEED), World(herds, seed=SEED)
    for _ in range(3):
        a.step(0.1), b.step(0.1)
    fa, fb = a.render(pose, SMALL), b.render(pose, SMALL)
    assert np.array_equal(fa.image, fb.image) and fa.boxes == fb.boxes
    other = World(herds, seed=SEED + 1).render(pose, SMALL)
    assert not np.array_equal(fa.image, other.image)


def test_lens_distortion_bends_the_image_and_keeps_masks_in_boxes():
    world = World([HerdConfig(species="zebra", count=6, spread_m=14.0)], seed=SEED)
    camera = SMALL.model_copy(update={"distortion": (-0.25, 0.05, 0.0, 0.0, 0.0)})
    pose = CameraPose(0.0, 0.0, 30.0)
    frame = world.render(pose, camera)
    ideal = world.render(pose, SMALL)
    assert not np.array_equal(frame.image, ideal.image)
    assert frame.boxes
    for box in frame.boxes:
        ys, xs = np.nonzero(frame.id_map == box.animal_id)
        assert (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1) == (box.x, box.y, box.x + box.w, box.y + box.h)


def test_plane_homography_matches_point_projection():
    view = PinholeView(CameraPose(3.0, -2.0, 50.0, gimbal_pitch_deg=-55.0, gimbal_yaw_deg=33.0), SMALL)
    points = np.array([[1.0, 30.0, 1.3], [-4.0, 20.0, 1.3], [10.0, 35.0, 1.3]])
    h = view.plane_homography(1.3)
    mapped = np.column_stack([points[:, :2], np.ones(3)]) @ h.T
    assert mapped[:, :2] / mapped[:, 2:] == pytest.approx(view.project(points))
