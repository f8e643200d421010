"""Pinhole camera intrinsics with optional radial-tangential distortion, and how the camera is mounted."""

from __future__ import annotations

import math
from enum import Enum

import numpy as np
from pydantic import Field, ValidationError, model_validator

from perception.configuration import ConfigError, StrictModel


class CameraMount(str, Enum):
    """Where the camera's orientation comes from."""

    GIMBAL = "gimbal"  # the gimbal's attitude messages
    FIXED = "fixed"  # rigid on the body at the configured pitch and yaw: no gimbal messages are needed


class CameraConfig(StrictModel):
    width: int = Field(3840, gt=0, le=16384, description="image width in pixels")
    height: int = Field(2160, gt=0, le=16384, description="image height in pixels")
    hfov_deg: float = Field(70.0, gt=0.0, lt=180.0, description="horizontal field of view in degrees")
    distortion: tuple[float, float, float, float, float] = Field(
        (0.0, 0.0, 0.0, 0.0, 0.0), description="OpenCV distortion k1, k2, p1, p2, k3"
    )
    fps: float = Field(30.0, gt=0.0, le=240.0, description="frame rate in frames per second")
    mount: CameraMount = Field(
        CameraMount.GIMBAL, description="gimbal: oriented by the gimbal's attitude; fixed: rigid on the body"
    )
    mount_pitch_deg: float = Field(
        -90.0, ge=-90.0, le=30.0, description="fixed mount: pitch relative to the body (-90 = straight down)"
    )
    mount_yaw_deg: float = Field(
        0.0, ge=-180.0, le=180.0, description="fixed mount: yaw relative to the nose, clockwise"
    )

    @model_validator(mode="after")
    def _aspect(self) -> "CameraConfig":
        if self.width < self.height / 4 or self.width > self.height * 8:
            raise ValueError(f"implausible aspect ratio {self.width}x{self.height}")
        return self

    @property
    def fx(self) -> float:
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def matrix(self) -> np.ndarray:
        """3x3 intrinsic matrix with square pixels and a centred principal point."""
        f = self.fx
        return np.array([[f, 0.0, self.width / 2.0], [0.0, f, self.height / 2.0], [0.0, 0.0, 1.0]])

    def scaled(self, width: int, height: int) -> "CameraConfig":
        """The same optics at another resolution (for example 4K to HD)."""
        return self.model_copy(update={"width": width, "height": height})


def camera_for_frames(camera: CameraConfig, width: int, height: int) -> CameraConfig:
    """``camera`` at the frames' size: the size comes from the frames where the config did not set it.

    A size the config sets and the frames contradict would put every geotag in the wrong place, so it
    is a ConfigError naming both sizes.
    """
    configured = camera.model_fields_set & {"width", "height"}
    if any(
        getattr(camera, name) != actual for name, actual in (("width", width), ("height", height)) if name in configured
    ):
        raise ConfigError(
            f"camera.width/height {camera.width}x{camera.height} in the config, but the frames are {width}x{height}"
        )
    # validated again: frames of an implausible shape must not slip past the schema's checks
    try:
        return CameraConfig.model_validate(camera.scaled(width, height).model_dump())
    except ValidationError as exc:
        raise ConfigError(f"the frames are {width}x{height}: {exc.errors()[0]['msg']}") from None
