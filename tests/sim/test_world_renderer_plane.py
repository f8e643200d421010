"""The renderer with an animal lying across the camera's plane (abeam and a little behind a tilted camera)."""

from __future__ import annotations

import numpy as np

from perception.camera import CameraConfig
from sim.scenario import HerdConfig
from sim.world import CameraPose, World

CAMERA = CameraConfig(width=640, height=360, hfov_deg=60.0)


def elephant_world() -> World:
    return World(
        [
            HerdConfig(
                species="elephant",
                count=1,
                center_east_m=94.0,
                center_north_m=0.0,
                spread_m=1.0,
                heading_deg=0.0,
                behaviour="walk",
                speed_m_s=0.05,
            )
        ],
        seed=1,
    )


def test_an_animal_across_the_cameras_plane_is_left_out_not_a_crash():
    world = elephant_world()
    animal = world.animals[0]
    # Looking north, 25 degrees down from 35 m: the camera's plane meets the animal's height about 15 m
    # behind the camera, so an animal 94 m abeam there straddles it (its 6 m body lies north-south).
    for behind_m in np.arange(11.0, 18.0, 0.2):
        pose = CameraPose(
            animal.east_m - 94.0, animal.north_m + behind_m, 35.0, gimbal_pitch_deg=-25.0, gimbal_yaw_deg=0.0
        )
        frame = world.render(pose, CAMERA)
        assert not frame.boxes and not frame.id_map.any()


def test_the_same_animal_ahead_is_drawn():
    world = elephant_world()
    animal = world.animals[0]
    pose = CameraPose(animal.east_m, animal.north_m - 75.0, 35.0, gimbal_pitch_deg=-25.0, gimbal_yaw_deg=0.0)
    frame = world.render(pose, CAMERA)
    assert [box.animal_id for box in frame.boxes] == [animal.animal_id]
