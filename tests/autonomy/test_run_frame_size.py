"""`wildlive run` takes the camera size from the frames: HD frames are not geotagged with 4K intrinsics."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from autonomy.app import StampedSource
from autonomy.cli import main
from perception.frames import CaptureSource, SourceError, VideoWriter, open_source
from sim.vehicle import SimVehicle
from tests.autonomy.fault_harness import first_event
from tests.autonomy.test_app_run import onboard_config, start_run
from tests.sim.test_vehicle_mavsdk import free_udp_port

HD = (1280, 720)


def hd_frames(folder: Path, count: int = 60) -> Path:
    """A folder of textured 1280x720 JPEGs."""
    folder.mkdir()
    width, height = HD
    yy, xx = np.mgrid[0:height, 0:width]
    base = (96 + 40 * np.sin(xx / 23.0) * np.cos(yy / 17.0)).astype(np.uint8)
    for i in range(count):
        frame = np.dstack([base, base, base])
        frame[300:340, (40 + 8 * i) % 1200 : (40 + 8 * i) % 1200 + 60] = 30
        cv2.imwrite(str(folder / f"frame_{i + 1:04d}.jpg"), frame)
    return folder


def clip(path: Path, suffix: str, frames: int = 6, fps: float = 10.0) -> Path:
    """A small video whose frame i is filled with grey level 40 * i."""
    video = path.with_suffix(suffix)
    writer = VideoWriter(video, fps)
    for i in range(frames):
        writer.write(np.full((72, 128, 3), 40 * i, np.uint8))
    writer.close()
    return video


def config_without_size(folder: Path, port: int) -> Path:
    """onboard_config with camera.width/height removed: the size must come from the frames."""
    path = onboard_config(folder, port)
    settings = yaml.safe_load(path.read_text())
    del settings["camera"]["width"], settings["camera"]["height"]
    path.write_text(yaml.safe_dump(settings))
    return path


# ---- StampedSource: the size from the first frame ----------------------------------------------


def test_a_folders_first_frame_gives_the_size_and_is_still_delivered(tmp_path):
    source = StampedSource(open_source(hd_frames(tmp_path / "frames", count=3)), realtime=False)
    assert source.frame_size() == HD
    assert source.frame_size() == HD  # asking again reads nothing more
    indices = []
    while (frame := source.read()) is not None:
        indices.append(frame[0])
        assert frame[2].shape[:2] == (HD[1], HD[0])
    source.close()
    assert indices == [1, 2, 3]


def test_a_live_captures_first_frame_is_dropped_not_delivered_late(tmp_path):
    # OpenCV capture (as for a camera or RTSP), here reading a file so the frames are known
    source = StampedSource(CaptureSource(str(clip(tmp_path / "live", ".mp4"))))
    assert source.frame_size() == (128, 72)
    index, capture_time_s, image = source.read()
    source.close()
    assert index == 2 and abs(int(image.mean()) - 40) <= 3, "the size frame must not reach perception"


def test_a_video_with_no_frame_count_is_a_file_first_frame_kept_and_paced(tmp_path):
    # mkv carries no frame count; it is still a file, not a live camera
    video = clip(tmp_path / "flight", ".mkv", frames=6, fps=10.0)
    frames = open_source(video)
    assert frames.frame_count is None
    source = StampedSource(frames)
    assert source.frame_size() == (128, 72)
    started = time.monotonic()
    read = []
    while (frame := source.read()) is not None:
        read.append(frame)
    elapsed = time.monotonic() - started
    source.close()
    assert [f[0] for f in read] == [1, 2, 3, 4, 5, 6]
    assert abs(int(read[0][2].mean())) <= 3
    assert elapsed >= 0.45, f"6 frames at 10 fps played in {elapsed:.3f} s"


def test_a_source_that_delivers_no_frame_is_a_source_error(tmp_path):
    folder = tmp_path / "broken"
    folder.mkdir()
    (folder / "frame_0001.jpg").write_bytes(b"not a jpeg")
    source = StampedSource(open_source(folder))
    with pytest.raises(SourceError, match="delivered no frame"):
        source.frame_size()
    source.close()


# ---- wildlive run --------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_run_without_a_configured_size_records_the_frames_size(tmp_path):
    port = free_udp_port()
    config = config_without_size(tmp_path, port)
    frames = hd_frames(tmp_path / "hd")
    out = tmp_path / "run"
    vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{port}", gimbal=True, speedup=2.0).start()
    process = start_run(config, out, "--source", str(frames))
    try:
        deadline = time.monotonic() + 40.0
        while first_event(out, "mode_change", to="started") is None:
            assert process.poll() is None, process.stdout.read()
            assert time.monotonic() < deadline, "the service never started"
            time.sleep(0.1)
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=30.0)
    finally:
        if process.poll() is None:
            process.kill()
        vehicle.stop()
    assert process.returncode == 0, output
    camera = json.loads((out / "config.json").read_text())["camera"]
    assert (camera["width"], camera["height"]) == HD
    assert f"camera {frames} (1280x720)" in output


@pytest.mark.timeout(60)
def test_run_with_a_size_the_frames_contradict_is_one_error_even_forced(tmp_path, capsys):
    port = free_udp_port()
    config = onboard_config(tmp_path, port, camera={"width": 3840, "height": 2160})
    frames = hd_frames(tmp_path / "hd", count=3)
    out = tmp_path / "run"
    vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{port}", gimbal=True, speedup=2.0).start()
    try:
        # --force overrides the preflight frame_size FAIL; the wrong intrinsics must still not fly
        code = main(["run", "--config", str(config), "--out", str(out), "--source", str(frames), "--force"])
        time.sleep(0.5)  # an arm command, had one been sent, would have landed by now
        truth = vehicle.truth()
    finally:
        vehicle.stop()
    err = capsys.readouterr().err
    assert code == 2
    errors = [line for line in err.splitlines() if line.startswith("wildlive: error:")]
    assert errors == [
        f"wildlive: error: {frames}: camera.width/height 3840x2160 in the config, but the frames are 1280x720"
    ], err
    assert "Traceback" not in err
    assert not truth.armed and truth.mode != "OFFBOARD"
    assert first_event(out, "mode_change") is None, "the app started with the wrong intrinsics"
