"""CAMERA_INFORMATION for the payload camera, consistent with the synthetic world's CameraConfig.

The world renders with a pinhole of a given resolution and horizontal field of
view; a physical camera with that view is a sensor width and a focal length
related by tan(hfov / 2) = (sensor_width / 2) / focal_length. We pick a 1-inch
type sensor (13.2 mm wide) and derive the rest, so a client that recomputes the
field of view from CAMERA_INFORMATION gets the world's camera back.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from perception.camera import CameraConfig
from sim.vehicle.gimbal import GIMBAL_DEVICE_ID

SENSOR_WIDTH_MM = 13.2
CAMERA_COMPONENT_ID = mavlink.MAV_COMP_ID_CAMERA


def sensor_and_focal_mm(camera: CameraConfig) -> tuple[float, float, float]:
    """(sensor width, sensor height, focal length) in millimetres for square pixels."""
    sensor_height = SENSOR_WIDTH_MM * camera.height / camera.width
    focal = (SENSOR_WIDTH_MM / 2.0) / math.tan(math.radians(camera.hfov_deg) / 2.0)
    return SENSOR_WIDTH_MM, sensor_height, focal


def camera_information(camera: CameraConfig, time_boot_ms: int) -> mavlink.MAVLink_camera_information_message:
    width_mm, height_mm, focal_mm = sensor_and_focal_mm(camera)
    flags = mavlink.CAMERA_CAP_FLAGS_CAPTURE_VIDEO | mavlink.CAMERA_CAP_FLAGS_CAPTURE_IMAGE
    return mavlink.MAVLink_camera_information_message(
        time_boot_ms,
        b"WildLive".ljust(32, b"\0"),
        b"SimCam 4K".ljust(32, b"\0"),
        0,
        focal_mm,
        width_mm,
        height_mm,
        camera.width,
        camera.height,
        0,
        flags,
        0,
        b"",
        GIMBAL_DEVICE_ID,
    )
