"""Keep the herd in view: earth-frame gimbal pitch/yaw (STREAM) or a region of interest (ROI).

The target is one selected geo-track when it is present, otherwise the centroid
of the confident geo-tracks. The controller is pure: the app sends each
``GimbalCommand`` through MAVSDK's gimbal plugin (``set_angles`` with an
earth-frame yaw, or ``set_roi_location``) at ``stream_rate_hz``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Sequence

import numpy as np
import pymap3d
from pydantic import Field, model_validator

from autonomy.geo import bearing_deg, wrap_180
from autonomy.types import GeoTrack, VehicleState
from perception.configuration import StrictModel


class GimbalMode(str, Enum):
    STREAM = "stream"
    ROI = "roi"


class GimbalConfig(StrictModel):
    mode: GimbalMode = Field(GimbalMode.STREAM, description="stream: send pitch/yaw; roi: send the herd's location")
    stream_rate_hz: float = Field(10.0, ge=5.0, le=100.0, description="how often the app sends a command")
    min_pitch_deg: float = Field(-90.0, ge=-120.0, le=0.0, description="lowest gimbal pitch (-90 = nadir)")
    max_pitch_deg: float = Field(0.0, ge=-90.0, le=45.0, description="highest gimbal pitch")
    deadband_deg: float = Field(
        1.0, ge=0.0, le=20.0, description="angle changes smaller than this keep the previous command"
    )

    @model_validator(mode="after")
    def _ordered(self) -> "GimbalConfig":
        if self.min_pitch_deg >= self.max_pitch_deg:
            raise ValueError(f"min_pitch_deg {self.min_pitch_deg} must be below max_pitch_deg {self.max_pitch_deg}")
        return self


@dataclass(frozen=True)
class GimbalCommand:
    """One gimbal command; angles in the earth frame (yaw 0 = north, clockwise)."""

    time_s: float
    mode: GimbalMode
    pitch_deg: float
    yaw_deg: float
    target_lat_deg: float
    target_lon_deg: float
    target_alt_amsl_m: float
    target_track_id: int | None


def herd_target(tracks: Sequence[GeoTrack], selected_id: int | None = None) -> tuple[float, float, float] | None:
    """(lat, lon, alt) of the selected track, else the confident tracks' centroid, else None."""
    if selected_id is not None:
        for track in tracks:
            if track.track_id == selected_id:
                return track.lat_deg, track.lon_deg, track.alt_amsl_m
    confident = [t for t in tracks if t.confident]
    if not confident:
        return None
    lat0, lon0, alt0 = confident[0].lat_deg, confident[0].lon_deg, confident[0].alt_amsl_m
    # Average in a local tangent plane rather than in degrees.
    n, e, d = pymap3d.geodetic2ned(
        np.array([t.lat_deg for t in confident]),
        np.array([t.lon_deg for t in confident]),
        np.array([t.alt_amsl_m for t in confident]),
        lat0,
        lon0,
        alt0,
    )
    lat, lon, alt = pymap3d.ned2geodetic(float(np.mean(n)), float(np.mean(e)), float(np.mean(d)), lat0, lon0, alt0)
    return float(lat), float(lon), float(alt)


class GimbalController:
    """Points the camera at the herd, holding still inside a deadband."""

    def __init__(self, config: GimbalConfig | None = None) -> None:
        self.config = config or GimbalConfig()
        self._last: GimbalCommand | None = None

    def command(
        self, state: VehicleState, tracks: Sequence[GeoTrack], selected_id: int | None = None
    ) -> GimbalCommand | None:
        """The command for this instant, or None when there is nothing to look at or no valid position."""
        target = herd_target(tracks, selected_id)
        if target is None or not state.position_valid:
            return None
        lat, lon, alt = target
        n, e, d = pymap3d.geodetic2ned(lat, lon, alt, state.lat_deg, state.lon_deg, state.alt_amsl_m)
        cfg = self.config
        pitch = math.degrees(math.atan2(-float(d), math.hypot(float(n), float(e))))
        pitch = min(max(pitch, cfg.min_pitch_deg), cfg.max_pitch_deg)
        yaw = bearing_deg(float(n), float(e))
        last = self._last
        if last is not None and last.mode is cfg.mode:
            if abs(pitch - last.pitch_deg) < cfg.deadband_deg:
                pitch = last.pitch_deg
            if abs(wrap_180(yaw - last.yaw_deg)) < cfg.deadband_deg:
                yaw = last.yaw_deg
        track_id = selected_id if selected_id is not None and any(t.track_id == selected_id for t in tracks) else None
        self._last = GimbalCommand(state.time_s, cfg.mode, pitch, yaw, lat, lon, alt, track_id)
        return self._last
