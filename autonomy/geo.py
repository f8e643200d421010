"""Geodetic helpers: a local NED frame anchored at home, and attitude rotations."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymap3d


@dataclass(frozen=True)
class LocalFrame:
    """A north-east-down frame whose origin is the home position (on the ground)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float

    def __post_init__(self) -> None:
        if not (-90.0 <= self.lat_deg <= 90.0) or not (-180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"home lat/lon out of range: {self.lat_deg}, {self.lon_deg}")
        if not math.isfinite(self.alt_amsl_m):
            raise ValueError(f"home altitude must be finite, got {self.alt_amsl_m}")

    def to_ned(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> np.ndarray:
        n, e, d = pymap3d.geodetic2ned(lat_deg, lon_deg, alt_amsl_m, self.lat_deg, self.lon_deg, self.alt_amsl_m)
        return np.array([float(n), float(e), float(d)])

    def to_ned_many(self, lat_deg, lon_deg, alt_amsl_m) -> np.ndarray:
        """(N, 3) NED positions of N geodetic points, in one vectorised call."""
        n, e, d = pymap3d.geodetic2ned(
            np.asarray(lat_deg, dtype=np.float64),
            np.asarray(lon_deg, dtype=np.float64),
            np.asarray(alt_amsl_m, dtype=np.float64),
            self.lat_deg,
            self.lon_deg,
            self.alt_amsl_m,
        )
        return np.stack([np.atleast_1d(n), np.atleast_1d(e), np.atleast_1d(d)], axis=1)

    def to_geodetic(self, north: float, east: float, down: float) -> tuple[float, float, float]:
        lat, lon, alt = pymap3d.ned2geodetic(north, east, down, self.lat_deg, self.lon_deg, self.alt_amsl_m)
        return float(lat), float(lon), float(alt)


def rotation_ned_from_body(roll_deg: float, pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """Aerospace Z-Y-X rotation taking body (forward, right, down) vectors to NED."""
    r, p, y = (math.radians(a) for a in (roll_deg, pitch_deg, yaw_deg))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def bearing_deg(north: float, east: float) -> float:
    """Compass bearing of a horizontal vector, 0 = north, clockwise, in [0, 360)."""
    return math.degrees(math.atan2(east, north)) % 360.0


def wrap_180(angle_deg: float) -> float:
    return (angle_deg + 180.0) % 360.0 - 180.0
