"""Flight mode names from a HEARTBEAT, in the autopilot's own vocabulary (ArduPlane QLOITER, PX4 OFFBOARD...)."""

from __future__ import annotations

from pymavlink import mavutil

_NOT_AN_AUTOPILOT = mavutil.mavlink.MAV_AUTOPILOT_INVALID
_MODE_FLAG_ARMED = mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED


def is_autopilot_heartbeat(heartbeat) -> bool:
    """GCS, camera and gimbal heartbeats share the link; only an autopilot's carries the flight mode."""
    return heartbeat.autopilot != _NOT_AN_AUTOPILOT and heartbeat.type != mavutil.mavlink.MAV_TYPE_GCS


def mode_name(heartbeat) -> str:
    """pymavlink's decoding: PX4 main/sub modes, ArduPilot per vehicle type; 'Mode(N)' when unknown."""
    return mavutil.mode_string_v10(heartbeat)


def is_armed(heartbeat) -> bool:
    return bool(heartbeat.base_mode & _MODE_FLAG_ARMED)
