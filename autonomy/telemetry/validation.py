"""Build VehicleStates whose validity flags are honest: a bad field never flows on as a number.

Each field group (position, attitude, gimbal) is checked for finiteness and
plausible ranges. A group that fails is replaced by NaN and its flag is
cleared, so a consumer that ignores the flag still cannot use the bad value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autonomy.types import GimbalFrame, VehicleState

NAN = math.nan
_ALT_AMSL_RANGE_M = (-500.0, 12000.0)
_ALT_REL_RANGE_M = (-2000.0, 12000.0)
_MAX_SPEED_MPS = 150.0


@dataclass(frozen=True)
class RawFields:
    """Fields as a source decoded them, before checking. Angles in degrees."""

    time_s: float
    lat_deg: float = NAN
    lon_deg: float = NAN
    alt_amsl_m: float = NAN
    alt_rel_m: float = NAN
    vel_ned_mps: tuple[float, float, float] = (NAN, NAN, NAN)
    roll_deg: float = NAN
    pitch_deg: float = NAN
    yaw_deg: float = NAN
    gimbal_roll_deg: float = NAN
    gimbal_pitch_deg: float = NAN
    gimbal_yaw_deg: float = NAN
    gimbal_frame: GimbalFrame = GimbalFrame.VEHICLE
    battery_pct: float = NAN
    flight_mode: str = "UNKNOWN"
    armed: bool = False
    stale: bool = False


def _finite(*values: float) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def _within(value: float, bounds: tuple[float, float]) -> bool:
    return _finite(value) and bounds[0] <= value <= bounds[1]


def position_ok(raw: RawFields) -> bool:
    if not (_within(raw.lat_deg, (-90.0, 90.0)) and _within(raw.lon_deg, (-180.0, 180.0))):
        return False
    if raw.lat_deg == 0.0 and raw.lon_deg == 0.0:
        return False  # MAVLink autopilots report 0, 0 before the first fix
    if not (_within(raw.alt_amsl_m, _ALT_AMSL_RANGE_M) and _within(raw.alt_rel_m, _ALT_REL_RANGE_M)):
        return False
    return _finite(*raw.vel_ned_mps) and math.hypot(*raw.vel_ned_mps) <= _MAX_SPEED_MPS


def attitude_ok(raw: RawFields) -> bool:
    return (
        _within(raw.roll_deg, (-180.0, 180.0))
        and _within(raw.pitch_deg, (-90.0, 90.0))
        and _within(raw.yaw_deg, (-360.0, 360.0))
    )


def gimbal_ok(raw: RawFields) -> bool:
    return (
        _within(raw.gimbal_roll_deg, (-180.0, 180.0))
        and _within(raw.gimbal_pitch_deg, (-180.0, 180.0))
        and _within(raw.gimbal_yaw_deg, (-360.0, 360.0))
    )


def wrap_deg(angle: float) -> float:
    """Wrap to [-180, 180)."""
    return (angle + 180.0) % 360.0 - 180.0


def build_state(raw: RawFields) -> VehicleState:
    """A VehicleState with each group's flag set from its checks and failed groups NaN-ed out."""
    if not _finite(raw.time_s):
        raise ValueError(f"telemetry time must be finite, got {raw.time_s}")
    position = position_ok(raw)
    attitude = attitude_ok(raw)
    gimbal = gimbal_ok(raw)
    battery = raw.battery_pct if _within(raw.battery_pct, (0.0, 100.0)) else NAN
    return VehicleState(
        time_s=float(raw.time_s),
        lat_deg=raw.lat_deg if position else NAN,
        lon_deg=raw.lon_deg if position else NAN,
        alt_amsl_m=raw.alt_amsl_m if position else NAN,
        alt_rel_m=raw.alt_rel_m if position else NAN,
        vel_ned_mps=tuple(float(v) for v in raw.vel_ned_mps) if position else (NAN, NAN, NAN),
        roll_deg=raw.roll_deg if attitude else NAN,
        pitch_deg=raw.pitch_deg if attitude else NAN,
        yaw_deg=wrap_deg(raw.yaw_deg) if attitude else NAN,
        gimbal_roll_deg=raw.gimbal_roll_deg if gimbal else NAN,
        gimbal_pitch_deg=raw.gimbal_pitch_deg if gimbal else NAN,
        gimbal_yaw_deg=wrap_deg(raw.gimbal_yaw_deg) if gimbal else NAN,
        gimbal_frame=raw.gimbal_frame,
        battery_pct=battery,
        flight_mode=raw.flight_mode,
        armed=bool(raw.armed),
        position_valid=position,
        attitude_valid=attitude,
        gimbal_valid=gimbal,
        stale=raw.stale,
    )
