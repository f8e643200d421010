"""ClosedLoopCamera stamps each frame with the time the vehicle pose it shows was true.

The app geotags a frame with the telemetry at its stamp, so a frame showing a
pose older than its stamp is located with the wrong camera angles while the
gimbal moves. The truth is sampled as each simulation step publishes it, on
the camera's clock; a frame shows the newest truth published before its stamp.
"""

from __future__ import annotations

import bisect
import json
import statistics
import threading
import time
from pathlib import Path

import numpy as np

from perception.camera import CameraConfig
from perception.frames import open_source
from sim.closed_loop import ClosedLoopCamera, TruthRecorder
from sim.scenario import load_scenario
from sim.vehicle import SimVehicle
from sim.world import World
from tests.sim.test_vehicle_mavsdk import free_udp_port

WORLD = Path(__file__).resolve().parents[2] / "configs" / "demo" / "follow_herd_world.yaml"
# Not a multiple of the vehicle's 20 ms step, so the frames fall at every phase of it.
FRAME_HZ = 7.0
SEEN_TOGETHER_S = 0.002


def test_frames_are_stamped_when_the_pose_they_show_is_published(tmp_path):
    vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{free_udp_port()}", gimbal=True)
    world = World.from_scenario(load_scenario(WORLD))
    camera = ClosedLoopCamera(
        world, vehicle, CameraConfig(width=320, height=180, hfov_deg=30.0), FRAME_HZ, tmp_path / "world", time.monotonic
    )
    published: list[float] = []  # when each new truth was first seen
    stop = threading.Event()

    def sample() -> None:
        last_step = None
        while not stop.is_set():
            step = vehicle.truth().time_s
            if step != last_step:
                published.append(time.monotonic())
                last_step = step
            time.sleep(0.0002)

    sampler = threading.Thread(target=sample, daemon=True)
    vehicle.start()
    sampler.start()
    try:
        time.sleep(0.2)
        stamps = [camera.read()[1] for _ in range(15)]
    finally:
        stop.set()
        sampler.join(timeout=2.0)
        vehicle.stop()
        camera.close()
    # The camera and the sampler see a new truth at about the same moment; either may note it first.
    shown = [published[bisect.bisect_right(published, stamp + SEEN_TOGETHER_S) - 1] for stamp in stamps]
    ages_ms = sorted((stamp - at) * 1000.0 for stamp, at in zip(stamps, shown))
    print(
        f"frame stamp after its pose was published (ms): median {statistics.median(ages_ms):.1f}, max {ages_ms[-1]:.1f}"
    )
    # Up to a whole 20 ms step old (10 ms in the median) when a frame takes whatever truth is there.
    assert statistics.median(ages_ms) <= 3.0


def test_kept_video_holds_each_frame_the_camera_returned_in_order(tmp_path):
    vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{free_udp_port()}", gimbal=True)
    world = World.from_scenario(load_scenario(WORLD))
    camera = ClosedLoopCamera(
        world,
        vehicle,
        CameraConfig(width=320, height=180, hfov_deg=30.0),
        20.0,
        tmp_path / "world",
        time.monotonic,
        video_path=tmp_path / "video.mp4",
    )
    vehicle.start()
    try:
        images = [camera.read()[2] for _ in range(6)]
    finally:
        vehicle.stop()
        camera.close()
    decoded = list(open_source(tmp_path / "video.mp4"))
    assert len(decoded) == len(images)
    for (_, _, frame), image in zip(decoded, images):
        assert np.abs(frame.astype(int) - image.astype(int)).mean() < 3.0  # H.264 at CRF 23


def test_truth_record_ends_with_the_state_the_vehicle_was_left_in(tmp_path):
    vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{free_udp_port()}", gimbal=True)
    recorder = TruthRecorder(vehicle, tmp_path / "vehicle.jsonl", rate_hz=10.0)
    vehicle.start()
    try:
        recorder.start()
        time.sleep(0.25)
        left_in = vehicle.truth().mode
        recorder.stop()
    finally:
        vehicle.stop()
    lines = (tmp_path / "vehicle.jsonl").read_text().splitlines()
    assert len(lines) == recorder.samples >= 3
    assert json.loads(lines[-1])["mode"] == left_in
    # taken at stop(), not up to a period before it
    assert recorder.clock() - json.loads(lines[-1])["time_s"] < 0.05
