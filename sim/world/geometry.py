"""Camera pose, geodetic frame and the projections of the flat ground world.

Conventions: the world is local ENU (east, north, up) metres with the ground
plane at up = 0. Attitudes follow NED: yaw 0 is north and clockwise positive,
pitch positive nose-up, roll positive right-wing-down. The camera frame is
OpenCV's: x right, y down, z along the optical axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pymap3d

from perception.camera import CameraConfig

# ENU from NED: swap the horizontal axes and flip the vertical one.
_ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
# Body (x forward, y right, z down) from OpenCV camera (x right, y down, z forward).
_BODY_FROM_CAMERA = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@dataclass(frozen=True)
class GeodeticFrame:
    """A local ENU tangent frame whose origin lies on the ground plane."""

    lat_deg: float = 0.02
    lon_deg: float = 36.90
    ground_alt_amsl_m: float = 1780.0

    def to_geodetic(self, east_m, north_m, up_m):
        """ENU metres to (lat_deg, lon_deg, alt_amsl_m); accepts arrays."""
        return pymap3d.enu2geodetic(east_m, north_m, up_m, self.lat_deg, self.lon_deg, self.ground_alt_amsl_m)

    def to_enu(self, lat_deg, lon_deg, alt_amsl_m):
        """(lat_deg, lon_deg, alt_amsl_m) to ENU metres; accepts arrays."""
        return pymap3d.geodetic2enu(lat_deg, lon_deg, alt_amsl_m, self.lat_deg, self.lon_deg, self.ground_alt_amsl_m)


def ned_rotation(roll_deg: float, pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """Rotation taking body (forward, right, down) vectors into NED (ZYX Euler)."""
    r, p, y = (math.radians(a) for a in (roll_deg, pitch_deg, yaw_deg))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class CameraPose:
    """Where the vehicle is, how it is tilted and where its gimbal points.

    Position is local ENU metres relative to the world origin (``up_m`` is the
    height above the ground plane). With ``gimbal_frame="earth"`` (a stabilised
    gimbal) the gimbal angles are absolute, so the vehicle attitude does not
    move the image; with ``"body"`` they are relative to the airframe.
    """

    east_m: float
    north_m: float
    up_m: float
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0
    gimbal_roll_deg: float = 0.0
    gimbal_pitch_deg: float = -90.0
    gimbal_yaw_deg: float = 0.0
    gimbal_frame: Literal["earth", "body"] = "earth"

    def __post_init__(self) -> None:
        if self.gimbal_frame not in ("earth", "body"):
            raise ValueError(f"gimbal_frame must be 'earth' or 'body', got {self.gimbal_frame!r}")
        if not self.up_m > 0.0:
            raise ValueError(f"camera must be above the ground plane, got up_m={self.up_m}")

    @classmethod
    def from_geodetic(
        cls, frame: GeodeticFrame, lat_deg: float, lon_deg: float, alt_amsl_m: float, **angles
    ) -> "CameraPose":
        east, north, up = frame.to_enu(lat_deg, lon_deg, alt_amsl_m)
        return cls(float(east), float(north), float(up), **angles)

    @property
    def position(self) -> np.ndarray:
        return np.array([self.east_m, self.north_m, self.up_m])

    def rotation_world_from_camera(self) -> np.ndarray:
        gimbal = ned_rotation(self.gimbal_roll_deg, self.gimbal_pitch_deg, self.gimbal_yaw_deg)
        if self.gimbal_frame == "body":
            gimbal = ned_rotation(self.roll_deg, self.pitch_deg, self.yaw_deg) @ gimbal
        return _ENU_FROM_NED @ gimbal @ _BODY_FROM_CAMERA


@dataclass(frozen=True)
class PinholeView:
    """A camera pose and intrinsics: projects ENU points and horizontal planes."""

    pose: CameraPose
    camera: CameraConfig

    def __post_init__(self) -> None:
        rotation = self.pose.rotation_world_from_camera().T
        object.__setattr__(self, "_rotation", rotation)
        object.__setattr__(self, "_translation", -rotation @ self.pose.position)
        object.__setattr__(self, "_k", self.camera.matrix)

    @property
    def rotation(self) -> np.ndarray:
        """Camera-from-world rotation."""
        return self._rotation

    def to_camera(self, points_enu: np.ndarray) -> np.ndarray:
        return np.asarray(points_enu, float) @ self._rotation.T + self._translation

    def project(self, points_enu: np.ndarray) -> np.ndarray:
        """Nx3 ENU points to Nx2 ideal (undistorted) pixel coordinates."""
        cam = self.to_camera(np.atleast_2d(points_enu))
        pix = cam @ self._k.T
        return pix[:, :2] / pix[:, 2:3]

    def depth(self, points_enu: np.ndarray) -> np.ndarray:
        return self.to_camera(np.atleast_2d(points_enu))[:, 2]

    def plane_homography(self, height_m: float = 0.0) -> np.ndarray:
        """3x3 map from (east, north, 1) on the plane up = height_m to pixels."""
        r, t = self._rotation, self._translation
        column = r[:, 2] * height_m + t
        return self._k @ np.column_stack([r[:, 0], r[:, 1], column])

    def ground_rays_hit(self, margin_px: float = 0.0) -> bool:
        """Whether every image corner looks down onto the ground plane."""
        w, h = self.camera.width, self.camera.height
        corners = np.array(
            [
                [-margin_px, -margin_px, 1.0],
                [w + margin_px, -margin_px, 1.0],
                [-margin_px, h + margin_px, 1.0],
                [w + margin_px, h + margin_px, 1.0],
            ]
        )
        rays = (np.linalg.inv(self._k) @ corners.T).T @ self._rotation
        return bool(np.all(rays[:, 2] < -1e-3))
