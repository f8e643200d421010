"""The camera's size against the frames: taken from them when the config is silent, one-line error when it differs.

Wrong ``camera.width``/``height`` put every geotag in the wrong place without a word, so ``wildlive preflight``
has a ``frame_size`` row, and a camera that never delivers must not hang it.
"""

from __future__ import annotations

import json
import socket
import time

import cv2
import numpy as np
import pytest
import yaml

from autonomy.cli import main
from autonomy.config import DEFAULT_CONFIG_PATH, load_config
from autonomy.preflight import CheckStatus
from autonomy.preflight.camera import check_frame_size, probe_camera
from autonomy.preflight.local import check_camera
from perception.camera import camera_for_frames
from perception.configuration import ConfigError
from tests.helpers import REPO
from tests.sim.test_vehicle_mavsdk import free_udp_port


def write_video(path, width: int, height: int, frames: int = 5, fps: float = 10.0):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height))
    assert writer.isOpened(), "OpenCV cannot write mp4v here"
    for i in range(frames):
        writer.write(np.full((height, width, 3), 40 + 30 * i, np.uint8))
    writer.release()
    return path


def write_frames(folder, width: int, height: int, frames: int = 3):
    folder.mkdir()
    for i in range(frames):
        cv2.imwrite(str(folder / f"{i + 1:06d}.png"), np.full((height, width, 3), 60 + 40 * i, np.uint8))
    return folder


def write_config(folder, source, camera: dict | None = None, **preflight) -> str:
    settings = {
        "app": {
            "source": str(source),
            "mavlink_url": f"udpin://127.0.0.1:{free_udp_port()}",
            "profile": str(REPO / "configs" / "missions" / "follow_herd.yaml"),
            "run_dir": str(folder / "runs"),
        },
        "preflight": {"connect_timeout_s": 1.0, "telemetry_timeout_s": 1.0, **preflight},
    }
    if camera is not None:
        settings["camera"] = camera
    path = folder / "onboard.yaml"
    path.write_text(yaml.safe_dump(settings))
    return str(path)


def frame_size_row(path: str):
    config = load_config(path)
    return check_frame_size(config.camera, probe_camera(config.app.source, config.preflight.camera_timeout_s))


# ---- camera_for_frames -----------------------------------------------------------------------


def test_size_not_in_the_config_is_taken_from_the_frames(tmp_path):
    config = load_config(write_config(tmp_path, "0", {"hfov_deg": 82.0}))
    camera = camera_for_frames(config.camera, 1280, 720)
    assert (camera.width, camera.height, camera.hfov_deg) == (1280, 720, 82.0)
    assert camera.fx == pytest.approx(640.0 / np.tan(np.radians(41.0)))
    assert camera_for_frames(load_config(None).camera, 1920, 1080).width == 1920  # no config file at all


def test_size_in_the_config_that_the_frames_contradict_is_one_error_naming_both(tmp_path):
    config = load_config(write_config(tmp_path, "0", {"width": 3840, "height": 2160}))
    with pytest.raises(ConfigError) as error:
        camera_for_frames(config.camera, 1280, 720)
    assert str(error.value) == "camera.width/height 3840x2160 in the config, but the frames are 1280x720"
    assert camera_for_frames(config.camera, 3840, 2160) == config.camera


def test_one_dimension_set_is_checked_and_the_other_taken_from_the_frames(tmp_path):
    config = load_config(write_config(tmp_path, "0", {"height": 720}))
    assert (camera_for_frames(config.camera, 1280, 720).width, camera_for_frames(config.camera, 1280, 720).height) == (
        1280,
        720,
    )
    with pytest.raises(ConfigError, match="the frames are 1920x1080"):
        camera_for_frames(config.camera, 1920, 1080)


def test_a_config_copied_from_default_yaml_pins_the_size():
    # default.yaml lists every key, camera.width/height included: it says 4K, so HD frames contradict it
    with pytest.raises(ConfigError, match="3840x2160 in the config, but the frames are 1920x1080"):
        camera_for_frames(load_config(DEFAULT_CONFIG_PATH).camera, 1920, 1080)


@pytest.mark.parametrize("width, height, problem", [(100, 2000, "implausible aspect ratio"), (20000, 10000, "16384")])
def test_frames_of_a_size_the_schema_refuses_are_an_error(width, height, problem):
    with pytest.raises(ConfigError, match=f"the frames are {width}x{height}: .*{problem}"):
        camera_for_frames(load_config(None).camera, width, height)


# ---- the preflight row -----------------------------------------------------------------------


def test_video_smaller_than_the_configured_camera_fails_the_row(tmp_path):
    video = write_video(tmp_path / "hd.mp4", 1280, 720)
    row = frame_size_row(write_config(tmp_path, video, {"width": 3840, "height": 2160}))
    assert row.status is CheckStatus.FAIL
    assert row.reason == "camera.width/height 3840x2160 in the config, but the frames are 1280x720"


def test_frames_matching_the_configured_camera_pass(tmp_path):
    frames = write_frames(tmp_path / "frames", 1280, 720)
    row = frame_size_row(write_config(tmp_path, frames, {"width": 1280, "height": 720}))
    assert row.status is CheckStatus.PASS and "1280x720" in row.reason and "match" in row.reason


def test_camera_without_a_configured_size_passes_saying_it_comes_from_the_frames(tmp_path):
    video = write_video(tmp_path / "clip.mp4", 960, 540)
    row = frame_size_row(write_config(tmp_path, video, {"hfov_deg": 70.0}))
    assert row.status is CheckStatus.PASS
    assert row.reason == "camera.width/height not set: taken from the frames, 960x540"


def test_source_that_cannot_be_opened_fails_camera_and_frame_size_naming_it(tmp_path):
    missing = tmp_path / "no-camera.mp4"
    config = load_config(write_config(tmp_path, missing, {"width": 1280, "height": 720}))
    probe = probe_camera(config.app.source, config.preflight.camera_timeout_s)
    camera, size = check_camera(config, probe), check_frame_size(config.camera, probe)
    assert camera.status is CheckStatus.FAIL and str(missing) in camera.reason
    assert size.status is CheckStatus.FAIL and str(missing) in size.reason
    assert size.reason.startswith("cannot compare camera.width/height with the frames")


@pytest.fixture
def silent_stream():
    """An HTTP camera URL on loopback whose server accepts the connection and never answers."""
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen()
    yield f"http://127.0.0.1:{server.getsockname()[1]}/video.mjpg"
    server.close()  # the reader still blocked in OpenCV sees the connection drop and ends


def test_camera_that_never_delivers_fails_within_the_timeout(tmp_path, silent_stream):
    config = load_config(write_config(tmp_path, silent_stream, camera_timeout_s=1.0))
    started = time.monotonic()
    result = check_camera(config)
    elapsed = time.monotonic() - started
    assert elapsed < 3.0, f"the camera check took {elapsed:.1f} s against a 1 s limit"
    assert result.status is CheckStatus.FAIL
    assert result.reason == f"{silent_stream}: no frame within 1 s (preflight.camera_timeout_s)"


def test_wildlive_preflight_reports_the_wrong_size_and_exits_1(tmp_path, capsys):
    video = write_video(tmp_path / "hd.mp4", 1280, 720)
    config = write_config(tmp_path, video, {"width": 3840, "height": 2160})
    report = tmp_path / "preflight.json"
    assert main(["preflight", "--config", config, "--json", str(report)]) == 1
    rows = {row["name"]: row for row in json.loads(report.read_text())["checks"]}
    assert rows["camera"]["status"] == "PASS" and "1280x720" in rows["camera"]["reason"]
    assert rows["frame_size"] == {
        "name": "frame_size",
        "status": "FAIL",
        "reason": "camera.width/height 3840x2160 in the config, but the frames are 1280x720",
    }
    assert "frame_size" in capsys.readouterr().out
