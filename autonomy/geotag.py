"""Place tracked animals on the ground: pixel -> camera ray -> NED -> terrain -> lat/lon/alt.

Conventions: image x right, y down, optical axis forward. The gimbal's
(roll, pitch, yaw) follow MAVLink: pitch -90 is nadir, yaw 0 is north and grows
clockwise. A stabilised gimbal (the usual case, and what MAVSDK's
``euler_angle_forward`` reports) holds roll and pitch to the horizon, so in the
VEHICLE frame only its yaw is relative to the vehicle heading. An unstabilised
mount instead composes its angles with the full vehicle attitude, and so does a
fixed mount (``camera.mount: fixed``), whose pitch and yaw relative to the body
come from the camera configuration: it needs no gimbal messages at all.

``Geotagger.unavailable`` names why a vehicle state cannot be geotagged (stale
or invalid telemetry, no fresh gimbal attitude on a gimbal mount); the app
treats that, while tracks are in view, as a failsafe.

The ground is the plane at the home ground altitude (``alt_amsl - alt_rel``)
unless terrain is used: either ``GeotagConfig.dem_path`` names a geographic
WGS84 DEM GeoTIFF (read by ``autonomy.terrain.DemTerrain``), or a ``Terrain``
is passed explicitly (any object answering ``ground_amsl_m(lat, lon)``; it takes
precedence over ``dem_path``). A ray whose ground point falls outside the DEM
or on nodata is rejected, not placed on the flat-ground fallback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol, Sequence

import cv2
import numpy as np
import pymap3d
from pydantic import Field

from autonomy.geo import bearing_deg, rotation_ned_from_body
from autonomy.standoff_config import TopSpeeds
from autonomy.terrain import DemTerrain
from autonomy.types import GeoTrack, GimbalFrame, VehicleState
from perception.camera import CameraConfig, CameraMount
from perception.configuration import StrictModel
from perception.types import Track

# Camera (x right, y down, z forward) expressed in gimbal body axes (forward, right, down).
_BODY_FROM_CAMERA = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


class GeotagConfig(StrictModel):
    max_range_m: float = Field(
        1500.0, gt=0.0, le=20000.0, description="rays whose slant range exceeds this are rejected"
    )
    min_depression_deg: float = Field(
        1.0, gt=0.0, lt=90.0, description="rays less than this far below the horizon are rejected"
    )
    pixel_anchor: Literal["center", "bottom_center"] = Field(
        "center", description="which point of a track's box is geotagged"
    )
    gimbal_stabilized: bool = Field(
        True, description="gimbal roll/pitch are horizon-referenced (False: relative to the body)"
    )
    attitude_sigma_deg: float = Field(
        0.5, ge=0.0, le=20.0, description="1-sigma camera tilt (pitch/roll) uncertainty in degrees"
    )
    yaw_sigma_deg: float = Field(1.0, ge=0.0, le=30.0, description="1-sigma camera heading uncertainty in degrees")
    altitude_sigma_m: float = Field(
        1.0, ge=0.0, le=100.0, description="1-sigma height-above-ground uncertainty in metres"
    )
    position_sigma_m: float = Field(
        0.5, ge=0.0, le=100.0, description="1-sigma horizontal GNSS position uncertainty in metres"
    )
    velocity_time_constant_s: float = Field(
        2.0, gt=0.0, le=60.0, description="smoothing time constant of ground speed and course"
    )
    forget_after_s: float = Field(
        30.0, gt=0.0, le=3600.0, description="drop a track's smoothing state after this long unseen"
    )
    max_camera_rate_deg_s: float = Field(
        30.0,
        gt=0.0,
        le=720.0,
        description="frames taken while the camera's view turns faster than this are not geotagged: a few tens of "
        "milliseconds between a frame and its attitude sample put the ground point tens of metres off",
    )
    dem_path: str = Field(
        "",
        max_length=4096,
        description="DEM GeoTIFF (geographic WGS84, metres AMSL) for the ground; empty: flat ground at home",
    )


class Terrain(Protocol):
    """Ground height source; a DEM adapter implements this."""

    def ground_amsl_m(self, lat_deg: float, lon_deg: float) -> float: ...


@dataclass(frozen=True)
class GroundFix:
    """Where one pixel's ray meets the ground."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    error_m: float
    slant_range_m: float
    off_nadir_deg: float


@dataclass
class _TrackMemory:
    first_seen_s: float
    last_seen_s: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    vel_ne: np.ndarray
    error_m: float


def camera_ray_ned(u: float, v: float, camera: CameraConfig, state: VehicleState, stabilized: bool) -> np.ndarray:
    """Unit NED direction of the ray through pixel (u, v)."""
    k = camera.matrix
    if any(camera.distortion):
        pts = np.array([[[u, v]]], dtype=np.float64)
        x, y = cv2.undistortPoints(pts, k, np.asarray(camera.distortion, dtype=np.float64))[0, 0]
    else:
        x, y = (u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1]
    ray = _ned_from_mount(camera, state, stabilized) @ _BODY_FROM_CAMERA @ np.array([x, y, 1.0])
    return ray / np.linalg.norm(ray)


def _ned_from_mount(camera: CameraConfig, state: VehicleState, stabilized: bool) -> np.ndarray:
    """Rotation from the camera mount's (forward, right, down) axes to NED."""
    if camera.mount is CameraMount.FIXED:
        return _on_body(state, 0.0, camera.mount_pitch_deg, camera.mount_yaw_deg)
    if stabilized or state.gimbal_frame is GimbalFrame.EARTH:
        yaw = state.gimbal_yaw_deg
        if state.gimbal_frame is GimbalFrame.VEHICLE:
            yaw += state.yaw_deg
        return rotation_ned_from_body(state.gimbal_roll_deg, state.gimbal_pitch_deg, yaw)
    return _on_body(state, state.gimbal_roll_deg, state.gimbal_pitch_deg, state.gimbal_yaw_deg)


def _on_body(state: VehicleState, roll_deg: float, pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """A mount at these angles relative to the body, turned with the vehicle's full attitude."""
    body = rotation_ned_from_body(state.roll_deg, state.pitch_deg, state.yaw_deg)
    return body @ rotation_ned_from_body(roll_deg, pitch_deg, yaw_deg)


def horizontal_error_m(height_m: float, off_nadir_rad: float, config: GeotagConfig) -> float:
    """1-sigma horizontal error of a ground fix, to first order.

    Along the ray's azimuth the ground distance is h*tan(theta): a tilt error
    moves it by h/cos^2(theta) per radian and a height error by tan(theta) per
    metre. Across it, tilt moves the point by h/cos(theta) and heading by the
    ground distance. All terms grow with the off-nadir angle theta.
    """
    cos_t = math.cos(off_nadir_rad)
    tan_t = math.tan(off_nadir_rad)
    s_att = math.radians(config.attitude_sigma_deg)
    s_yaw = math.radians(config.yaw_sigma_deg)
    along = math.hypot(height_m * s_att / cos_t**2, tan_t * config.altitude_sigma_m)
    across = math.hypot(height_m * s_att / cos_t, height_m * tan_t * s_yaw)
    return math.sqrt(along**2 + across**2 + config.position_sigma_m**2)


class Geotagger:
    """Geotags tracks frame by frame and smooths each track's ground velocity.

    A fix further from the track's last one than its species could run since (``top_speeds``), beyond both
    fixes' errors, is a tracking error, not a sighting: a box that LK dragged across the ground while the
    camera turned, say. It is not reported, and the track keeps its last fix, whose keep-out the governor
    grows with the time since.
    """

    _TERRAIN_ITERATIONS = 20
    _TERRAIN_TOLERANCE_M = 0.05
    _JUMP_SIGMAS = 3.0

    def __init__(
        self,
        camera: CameraConfig,
        config: GeotagConfig | None = None,
        terrain: Terrain | None = None,
        top_speeds: TopSpeeds | None = None,
    ) -> None:
        self.camera = camera
        self.config = config or GeotagConfig()
        self.top_speeds = top_speeds or TopSpeeds()
        self.jumps_rejected = 0
        if terrain is None and self.config.dem_path:
            terrain = DemTerrain.from_geotiff(self.config.dem_path)
        self.terrain = terrain
        self._memory: dict[int, _TrackMemory] = {}

    def locate(self, u: float, v: float, state: VehicleState) -> GroundFix | None:
        """Ground point seen at pixel (u, v), or None when the ray misses the ground in range."""
        ray = camera_ray_ned(u, v, self.camera, state, self.config.gimbal_stabilized)
        if ray[2] <= math.sin(math.radians(self.config.min_depression_deg)):
            return None
        ground = state.alt_amsl_m - state.alt_rel_m
        if self.terrain is None:
            slant = (state.alt_amsl_m - ground) / ray[2]
        else:
            slant, ground = self._terrain_intersection(ray, state, ground)
        if not (0.0 < slant <= self.config.max_range_m):
            return None
        n, e, d = slant * ray
        lat, lon, _ = pymap3d.ned2geodetic(n, e, d, state.lat_deg, state.lon_deg, state.alt_amsl_m)
        off_nadir = math.acos(min(1.0, float(ray[2])))
        height = state.alt_amsl_m - ground
        return GroundFix(
            lat_deg=float(lat),
            lon_deg=float(lon),
            alt_amsl_m=float(ground),
            error_m=horizontal_error_m(height, off_nadir, self.config),
            slant_range_m=float(slant),
            off_nadir_deg=math.degrees(off_nadir),
        )

    def _terrain_intersection(self, ray: np.ndarray, state: VehicleState, ground: float) -> tuple[float, float]:
        # Fixed-point iteration on the ground height under the ray; it converges
        # wherever the terrain slope is shallower than the ray.
        slant = (state.alt_amsl_m - ground) / ray[2]
        for _ in range(self._TERRAIN_ITERATIONS):
            n, e, d = slant * ray
            lat, lon, _ = pymap3d.ned2geodetic(n, e, d, state.lat_deg, state.lon_deg, state.alt_amsl_m)
            ground = float(self.terrain.ground_amsl_m(float(lat), float(lon)))
            if not math.isfinite(ground):
                return math.inf, ground
            new_slant = (state.alt_amsl_m - ground) / ray[2]
            if abs(new_slant - slant) * ray[2] < self._TERRAIN_TOLERANCE_M:
                return new_slant, ground
            slant = new_slant
        return math.inf, ground

    def _anchor(self, track: Track) -> tuple[float, float]:
        x1, y1, x2, y2 = track.box
        if self.config.pixel_anchor == "bottom_center":
            return (x1 + x2) / 2.0, y2
        return (x1 + x2) / 2.0, (y1 + y2) / 2.0

    def unavailable(self, state: VehicleState) -> str | None:
        """Why nothing can be geotagged in ``state``; None when geotagging works."""
        if state.stale:
            return "vehicle state stale"
        if not state.position_valid:
            return "vehicle position invalid"
        if not state.attitude_valid:
            return "vehicle attitude invalid"
        if self.camera.mount is CameraMount.GIMBAL and not state.gimbal_valid:
            return "no fresh gimbal attitude"
        return None

    def camera_rate_deg_s(self, before: VehicleState, after: VehicleState) -> float:
        """How fast the camera's optical axis turned from ``before`` to ``after`` (degrees a second)."""
        span = after.time_s - before.time_s
        if not span > 0:
            return 0.0
        centre = (self.camera.width / 2.0, self.camera.height / 2.0)
        stabilized = self.config.gimbal_stabilized
        rays = [camera_ray_ned(*centre, self.camera, state, stabilized) for state in (before, after)]
        return math.degrees(math.acos(min(1.0, float(np.dot(*rays))))) / span

    def update(self, tracks: Sequence[Track], state: VehicleState) -> list[GeoTrack]:
        """GeoTracks for this frame; none while ``unavailable(state)`` names a reason."""
        self._forget(state.time_s)
        if self.unavailable(state) is not None:
            return []
        out = []
        for track in tracks:
            fix = self.locate(*self._anchor(track), state)
            if fix is not None:
                geotrack = self._geotrack(track, fix, state.time_s)
                if geotrack is not None:
                    out.append(geotrack)
        return out

    def _geotrack(self, track: Track, fix: GroundFix, time_s: float) -> GeoTrack | None:
        memory = self._memory.get(track.track_id)
        if memory is None:
            memory = _TrackMemory(time_s, time_s, fix.lat_deg, fix.lon_deg, fix.alt_amsl_m, np.zeros(2), fix.error_m)
            self._memory[track.track_id] = memory
        elif time_s > memory.last_seen_s:
            dt = time_s - memory.last_seen_s
            n, e, _ = pymap3d.geodetic2ned(
                fix.lat_deg, fix.lon_deg, fix.alt_amsl_m, memory.lat_deg, memory.lon_deg, memory.alt_amsl_m
            )
            reach = self.top_speeds.of(track.class_name) * dt + self._JUMP_SIGMAS * math.hypot(
                fix.error_m, memory.error_m
            )
            if math.hypot(n, e) > reach:
                self.jumps_rejected += 1
                return None
            gain = 1.0 - math.exp(-dt / self.config.velocity_time_constant_s)
            memory.vel_ne = memory.vel_ne + gain * (np.array([n, e]) / dt - memory.vel_ne)
            memory.last_seen_s = time_s
            memory.lat_deg, memory.lon_deg, memory.alt_amsl_m = fix.lat_deg, fix.lon_deg, fix.alt_amsl_m
            memory.error_m = fix.error_m
        speed = float(np.hypot(*memory.vel_ne))
        return GeoTrack(
            track_id=track.track_id,
            species=track.class_name,
            confident=track.confident,
            lat_deg=fix.lat_deg,
            lon_deg=fix.lon_deg,
            alt_amsl_m=fix.alt_amsl_m,
            error_m=fix.error_m,
            ground_speed_mps=speed,
            course_deg=bearing_deg(*memory.vel_ne),
            first_seen_s=memory.first_seen_s,
            last_seen_s=memory.last_seen_s,
        )

    def _forget(self, now_s: float) -> None:
        horizon = self.config.forget_after_s
        for track_id in [k for k, m in self._memory.items() if now_s - m.last_seen_s > horizon]:
            del self._memory[track_id]
