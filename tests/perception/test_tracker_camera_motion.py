"""The tracker carries its tracks with the camera's own motion between frames.

A gimbal that steps a few degrees between two frames shifts the whole image by
hundreds of pixels; a track whose box stayed on the ground its animal left was
geotagged tens of metres off (the closed-loop demo). The small scenes pan a view
over a larger textured world; the demo's own world is rendered from the
vehicle pose and gimbal angles its failing runs recorded around each step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.camera import CameraConfig
from perception.tracker import WildLiveTracker
from perception.tracker.camera_motion import CameraMotionEstimator
from perception.tracker.config import TrackerConfig
from perception.tracker.points import to_gray
from perception.types import Detection
from tests.perception.test_tracker import inside
from sim.scenario import load_scenario
from sim.world import CameraPose, World
from tests.perception.tracker_scenes import Scene

REPO = Path(__file__).resolve().parents[2]
WIDTH, HEIGHT = 1280, 720
# Small, slow animals, as zebras seen from 90 m with an HD camera.
HERD = [
    (700, 600, 18, 5, 1.0, 0.5),
    (760, 640, 18, 5, 1.0, 0.5),
    (820, 590, 18, 5, 0.5, 1.0),
    (650, 660, 16, 5, 1.0, 0.0),
]


class PanningView:
    """A WIDTH x HEIGHT view of a larger scene whose top-left corner is at ``offsets[index]``."""

    def __init__(self, offsets: dict[int, tuple[int, int]], seed: int = 5) -> None:
        self.world = Scene(2600, 1800, HERD, seed=seed)
        self.offsets = offsets

    def render(self, index: int) -> tuple[np.ndarray, list[Detection]]:
        image, masks = self.world.render(index)
        x, y = self.offsets.get(index, self.offsets[max(k for k in self.offsets if k <= index)])
        view = image[y : y + HEIGHT, x : x + WIDTH]
        return np.ascontiguousarray(view), self.world.detections([m[y : y + HEIGHT, x : x + WIDTH] for m in masks])


def track(view: PanningView, tracker: WildLiveTracker, frames, detect=lambda index: True):
    out = []
    for index in frames:
        image, dets = view.render(index)
        pairs = [(w, inside(w, dets) if detect(index) else []) for w in tracker.plan_windows(index)]
        out.append((tracker.update(image, pairs), dets))
    return out


def box_error(track_box, dets: list[Detection]) -> float:
    """How far a track's box is from the nearest animal's (largest side difference, pixels)."""
    return min(float(np.abs(np.subtract(track_box, d.box)).max()) for d in dets)


def centre_error(track_box, dets: list[Detection]) -> float:
    """How far a track's box centre is from the nearest animal's (pixels)."""
    centre = np.add(track_box[:2], track_box[2:]) / 2.0
    return min(float(np.hypot(*(centre - np.add(d.box[:2], d.box[2:]) / 2.0))) for d in dets)


def test_tracks_follow_their_animals_across_a_gimbal_step():
    # A gimbal step of 4 degrees pitch and 1.6 yaw between frames 8 and 9: about (-60, -165) px at this size.
    view = PanningView({1: (300, 150), 9: (360, 315)})
    tracker = WildLiveTracker((WIDTH, HEIGHT))
    history = track(view, tracker, range(1, 13), detect=lambda index: index <= 8)
    before, _ = history[7]
    assert len(before) == len(HERD)
    for tracks, dets in history[8:]:
        # No re-detection after the step: LK alone (with the camera's motion) keeps each box on its animal.
        assert sorted(t.track_id for t in tracks) == sorted(t.track_id for t in before)
        errors = [box_error(t.box, dets) for t in tracks]
        print(f"box error after the step: max {max(errors):.1f} px")
        assert max(errors) < 3.0


def test_camera_motion_between_two_views_is_the_shift_of_the_ground():
    view = PanningView({1: (600, 150), 2: (540, 135)})
    estimator = CameraMotionEstimator((WIDTH, HEIGHT), TrackerConfig())
    estimator.update(to_gray(view.render(1)[0]))
    motion = estimator.update(to_gray(view.render(2)[0]))
    corners = np.array([[10.0, 10.0], [WIDTH - 10.0, HEIGHT - 10.0], [WIDTH / 2, HEIGHT / 2]])
    assert not motion.cut
    assert motion.moved(corners) - corners == pytest.approx(np.tile([60.0, 15.0], (3, 1)), abs=1.0)


class DemoView:
    """The demo's world seen from a vehicle hovering 90 m above home, camera at (pitch, yaw) in the earth frame."""

    camera = CameraConfig(width=1920, height=1080, hfov_deg=30.0)

    def __init__(self, angles: dict[int, tuple[float, float]], vehicle_yaw_deg: float) -> None:
        self.world = World.from_scenario(load_scenario(REPO / "configs" / "demo" / "follow_herd_world.yaml"))
        self.angles = angles
        self.yaw = vehicle_yaw_deg
        self.frame = 0

    def render(self, index: int) -> tuple[np.ndarray, list[Detection]]:
        assert index == self.frame + 1, "frames in order: the herd walks 0.2 s between them"
        if self.frame:
            self.world.step(0.2)
        self.frame = index
        pitch, yaw = self.angles[max(k for k in self.angles if k <= index)]
        origin = self.world.frame
        pose = CameraPose.from_geodetic(
            origin,
            origin.lat_deg,
            origin.lon_deg,
            origin.ground_alt_amsl_m + 90.0,
            yaw_deg=self.yaw,
            gimbal_pitch_deg=pitch,
            gimbal_yaw_deg=yaw,
            gimbal_frame="earth",
        )
        frame = self.world.render(pose, self.camera)
        dets = []
        for b in frame.boxes:
            mask = frame.id_map[b.y : b.y + b.h, b.x : b.x + b.w] == b.animal_id
            dets.append(Detection((b.x, b.y, b.x + b.w, b.y + b.h), 0.9, b.coco_class, "zebra", mask, (b.x, b.y)))
        return frame.image, dets


def test_demo_zebras_keep_their_boxes_across_the_gimbal_step_that_sent_a_geotag_33_m_off():
    # Demo run r3, 23.3-23.4 s: pitch -19.8 -> -23.9, yaw 2.8 -> 4.4 between two frames (5 fps), 250 px of image.
    view = DemoView({1: (-19.8, 2.8), 7: (-23.9, 4.4)}, vehicle_yaw_deg=2.8)
    tracker = WildLiveTracker((1920, 1080))
    history = track(view, tracker, range(1, 10), detect=lambda index: index <= 6)
    before, _ = history[5]
    assert len(before) >= 10, "the herd is tracked before the step"
    for tracks, dets in history[6:]:
        errors = [centre_error(t.box, dets) for t in tracks]
        print(f"demo step: {len(tracks)} of {len(before)} tracks, centre error max {max(errors, default=0):.1f} px")
        assert len(tracks) >= 0.8 * len(before)
        # 32 px is half a degree of view, under 5 m on the ground here; the step itself is 250 px, and a box it
        # left behind was geotagged 33 m off.
        assert max(errors) <= 32.0, "a box left on the ground the animal left"


def test_demo_gimbal_turning_past_the_field_of_view_between_frames_leaves_no_box_on_the_ground():
    # Demo run r1, 42.2-42.7 s, the start of the return (20 degrees: more than the 17 degree tall view): pitch -28.4 -> -49.0, yaw 6.3 -> -7.1
    view = DemoView({1: (-28.4, 6.3), 7: (-49.0, -7.1)}, vehicle_yaw_deg=6.5)
    tracker = WildLiveTracker((1920, 1080))
    history = track(view, tracker, range(1, 10), detect=lambda index: index <= 6)
    assert len(history[5][0]) >= 10, "the herd is tracked before the turn"
    for tracks, dets in history[6:]:
        assert not dets, "the herd is out of view"
        assert tracks == [], "a box carried onto ground the camera never saw before marks no animal"
