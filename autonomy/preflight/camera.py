"""Preflight's look at the camera: one frame, read within a time limit, and its size against the config.

Opening a stream or a camera can block for long (OpenCV waits 30 s on a silent RTSP server; a USB camera
that never streams can block forever), so the frame is read on a daemon thread and preflight moves on
when the limit passes: the thread, if it ever returns, closes the source itself.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from perception.camera import CameraConfig, camera_for_frames
from perception.configuration import ConfigError
from perception.frames import SourceError, open_source

from autonomy.preflight.result import CheckResult

FRAME_SIZE = "frame_size"


@dataclass(frozen=True)
class CameraProbe:
    """What the source delivered: its first frame's size and the fps it reports, or why there is none."""

    source: str
    width: int = 0
    height: int = 0
    fps: float = 0.0
    problem: str | None = None


def probe_camera(source: str, timeout_s: float) -> CameraProbe:
    """Open ``source`` and read one frame, giving up after ``timeout_s``."""
    found: list[CameraProbe] = []
    reader = threading.Thread(
        target=lambda: found.append(_read_first_frame(source)), daemon=True, name=f"preflight camera {source}"
    )
    reader.start()
    reader.join(timeout_s)
    if not found:
        return CameraProbe(source, problem=f"{source}: no frame within {timeout_s:g} s (preflight.camera_timeout_s)")
    return found[0]


def _read_first_frame(source: str) -> CameraProbe:
    try:
        frames = open_source(source)
    except SourceError as exc:
        return CameraProbe(source, problem=str(exc))
    except Exception as exc:  # OpenCV and PyAV raise their own classes; a thread would lose them
        return CameraProbe(source, problem=f"{source}: cannot open: {_one_line(exc)}")
    try:
        first = next(iter(frames), None)
    except Exception as exc:  # as above
        return CameraProbe(source, problem=f"{source}: cannot read a frame: {_one_line(exc)}")
    finally:
        frames.close()
    if first is None:
        return CameraProbe(source, problem=f"{source}: opened but delivered no frame")
    height, width = first[2].shape[:2]
    return CameraProbe(source, width, height, frames.fps)


def _one_line(error: Exception) -> str:
    return " ".join(str(error).split()) or type(error).__name__


def check_frame_size(camera: CameraConfig, probe: CameraProbe) -> CheckResult:
    """FAIL when ``camera.width``/``height`` are set and the frames differ: every geotag would be off."""
    if probe.problem is not None:
        return CheckResult.failed(FRAME_SIZE, f"cannot compare camera.width/height with the frames: {probe.problem}")
    try:
        camera_for_frames(camera, probe.width, probe.height)
    except ConfigError as exc:
        return CheckResult.failed(FRAME_SIZE, str(exc))
    size = f"{probe.width}x{probe.height}"
    if camera.model_fields_set & {"width", "height"}:
        return CheckResult.passed(FRAME_SIZE, f"camera.width/height {size} in the config match the frames")
    return CheckResult.passed(FRAME_SIZE, f"camera.width/height not set: taken from the frames, {size}")
