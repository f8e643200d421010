"""The shipped scenarios do what their names promise."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from perception.camera import CameraConfig
from sim.scenario import load_scenario
from sim.world import PinholeView, World, sample_trajectory
from sim.world.recording import resolve_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "configs" / "scenarios"


def fly(name: str, camera: CameraConfig | None = None):
    """(pose sample, animals, in-view flags) per frame of the scenario's full duration, without rendering."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    camera = camera or scenario.camera
    world = World.from_scenario(scenario)
    dt = 1.0 / scenario.camera.fps
    history = []
    for index in range(scenario.frame_count):
        sample = sample_trajectory(scenario.trajectory, index * dt)
        view = PinholeView(sample.pose, camera)
        animals = world.animals
        pix = view.project(np.array([[a.east_m, a.north_m, a.up_m] for a in animals]))
        inside = (pix[:, 0] >= 0) & (pix[:, 0] < camera.width) & (pix[:, 1] >= 0) & (pix[:, 1] < camera.height)
        history.append((sample, animals, inside))
        world.step(dt)
    return history


def test_herd_crossing_zebras_cross_and_some_leave_the_frame():
    history = fly("herd_crossing")
    first, last = history[0], history[-1]
    assert len(first[1]) >= 15 and {a.species for a in first[1]} == {"zebra"}
    assert first[2].sum() >= 15
    left = first[2] & ~last[2]
    assert 1 <= left.sum() < len(first[1])
    east_shift = np.mean([a.east_m for a in last[1]]) - np.mean([a.east_m for a in first[1]])
    assert east_shift > 15.0


def test_approach_herd_closes_on_the_point_under_the_drone():
    history = fly("approach")
    under = np.array([history[0][0].pose.east_m, history[0][0].pose.north_m])

    def distance(animals):
        return np.linalg.norm(np.mean([[a.east_m, a.north_m] for a in animals], axis=0) - under)

    distances = [distance(animals) for _, animals, _ in history]
    assert distances[0] > 20.0 and distances[-1] < 8.0
    assert all(b <= a + 0.05 for a, b in zip(distances[::30], distances[30::30]))


def test_orbit_rotates_the_view_strongly_around_the_herd():
    history = fly("orbit")
    yaws = np.unwrap(np.radians([s.pose.gimbal_yaw_deg for s, _, _ in history]))
    assert np.degrees(abs(yaws[-1] - yaws[0])) >= 90.0
    assert all(inside.mean() > 0.7 for _, _, inside in history[::15])


def test_mixed_species_animals_occlude_each_other():
    scenario = resolve_scenario(load_scenario(SCENARIOS / "mixed_species.yaml"), frames=300)
    camera = CameraConfig(width=640, height=360)
    world = World.from_scenario(scenario)
    occluded = set()
    for index in range(0, scenario.frame_count, 30):
        for _ in range(30 if index else 0):
            world.step(1.0 / 30.0)
        frame = world.render(sample_trajectory(scenario.trajectory, index / 30.0).pose, camera)
        for box in frame.boxes:
            clipped = box.x == 0 or box.y == 0 or box.x + box.w == camera.width or box.y + box.h == camera.height
            if box.visibility < 0.9 and not clipped:
                occluded.add(box.animal_id)
        assert {b.coco_class for b in frame.boxes} == {20, 22, 23}
    assert len(occluded) >= 2
