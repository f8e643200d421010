"""Camera trajectories from a scenario: hover, linear pass, orbit and a logged flight.

For hover, linear and orbit the vehicle attitude follows from the motion (a
multirotor tilts into its acceleration and against drag) and the gimbal is
stabilised in the earth frame, so the image depends on the gimbal angles only.
A log trajectory replays the logged position and attitude; a log has no
gimbal, so its camera is fixed to the body and the image follows the
airframe's roll, pitch and yaw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.scenario import HoverTrajectory, LinearTrajectory, LogTrajectory, OrbitTrajectory, OriginConfig
from sim.world.geometry import CameraPose, GeodeticFrame

_GRAVITY = 9.80665
_DRAG_TILT_DEG_PER_M_S = 1.2  # forward pitch a small multirotor needs per m/s of airspeed


@dataclass(frozen=True)
class TrajectorySample:
    pose: CameraPose
    velocity_en_m_s: tuple[float, float]


def _tilt(velocity_en, accel_en, yaw_deg: float) -> tuple[float, float]:
    """Roll and pitch (degrees) of a multirotor with this velocity and acceleration."""
    yaw = math.radians(yaw_deg)
    forward = (math.sin(yaw), math.cos(yaw))
    right = (math.cos(yaw), -math.sin(yaw))
    v_fwd = velocity_en[0] * forward[0] + velocity_en[1] * forward[1]
    v_right = velocity_en[0] * right[0] + velocity_en[1] * right[1]
    a_fwd = accel_en[0] * forward[0] + accel_en[1] * forward[1]
    a_right = accel_en[0] * right[0] + accel_en[1] * right[1]
    pitch = -math.degrees(math.atan2(a_fwd, _GRAVITY)) - _DRAG_TILT_DEG_PER_M_S * v_fwd
    roll = math.degrees(math.atan2(a_right, _GRAVITY)) + _DRAG_TILT_DEG_PER_M_S * v_right
    return roll, pitch


def sample_trajectory(
    trajectory: HoverTrajectory | LinearTrajectory | OrbitTrajectory | LogTrajectory,
    time_s: float,
    origin: OriginConfig | None = None,
) -> TrajectorySample:
    """The vehicle pose and ground velocity at ``time_s`` seconds into the trajectory.

    A log trajectory is geodetic, so it needs the scenario's ``origin`` to be placed in the local frame.
    """
    if isinstance(trajectory, LogTrajectory):
        if origin is None:
            raise ValueError("a log trajectory needs the scenario's origin")
        return _logged(trajectory, time_s, origin)
    if isinstance(trajectory, HoverTrajectory):
        pose = CameraPose(
            trajectory.east_m,
            trajectory.north_m,
            trajectory.alt_rel_m,
            yaw_deg=trajectory.yaw_deg,
            gimbal_pitch_deg=trajectory.gimbal_pitch_deg,
            gimbal_yaw_deg=trajectory.yaw_deg,
        )
        return TrajectorySample(pose, (0.0, 0.0))
    if isinstance(trajectory, LinearTrajectory):
        course = math.radians(trajectory.course_deg)
        velocity = (trajectory.speed_m_s * math.sin(course), trajectory.speed_m_s * math.cos(course))
        roll, pitch = _tilt(velocity, (0.0, 0.0), trajectory.course_deg)
        gimbal_yaw = trajectory.course_deg if trajectory.gimbal_yaw_deg is None else trajectory.gimbal_yaw_deg
        pose = CameraPose(
            trajectory.east_m + velocity[0] * time_s,
            trajectory.north_m + velocity[1] * time_s,
            trajectory.alt_rel_m,
            roll_deg=roll,
            pitch_deg=pitch,
            yaw_deg=trajectory.course_deg,
            gimbal_pitch_deg=trajectory.gimbal_pitch_deg,
            gimbal_yaw_deg=gimbal_yaw,
        )
        return TrajectorySample(pose, velocity)
    return _orbit(trajectory, time_s)


def _orbit(trajectory: OrbitTrajectory, time_s: float) -> TrajectorySample:
    rate = math.radians(trajectory.rate_deg_s)
    bearing = math.radians(trajectory.start_bearing_deg) + rate * time_s
    r = trajectory.radius_m
    east = trajectory.center_east_m + r * math.sin(bearing)
    north = trajectory.center_north_m + r * math.cos(bearing)
    velocity = (r * rate * math.cos(bearing), -r * rate * math.sin(bearing))
    accel = (-r * rate * rate * math.sin(bearing), -r * rate * rate * math.cos(bearing))
    # The vehicle faces the centre, so the camera sweeps the herd with strong rotation.
    yaw = (math.degrees(bearing) + 180.0) % 360.0
    roll, pitch = _tilt(velocity, accel, yaw)
    gimbal_pitch = trajectory.gimbal_pitch_deg
    if gimbal_pitch is None:
        gimbal_pitch = max(-90.0, -math.degrees(math.atan2(trajectory.alt_rel_m, r)))
    pose = CameraPose(
        east,
        north,
        trajectory.alt_rel_m,
        roll_deg=roll,
        pitch_deg=pitch,
        yaw_deg=yaw,
        gimbal_pitch_deg=gimbal_pitch,
        gimbal_yaw_deg=yaw,
    )
    return TrajectorySample(pose, velocity)


def _logged(trajectory: LogTrajectory, time_s: float, origin: OriginConfig) -> TrajectorySample:
    """The log at ``start_s + time_s``: its horizontal position about ``origin``, its height above home as the height."""
    logged = trajectory.log.at(trajectory.start_s + time_s)
    frame = GeodeticFrame(origin.lat_deg, origin.lon_deg, origin.ground_alt_amsl_m)
    east, north, _ = frame.to_enu(logged.lat_deg, logged.lon_deg, origin.ground_alt_amsl_m + logged.alt_rel_m)
    pose = CameraPose(
        float(east),
        float(north),
        logged.alt_rel_m,
        roll_deg=logged.roll_deg,
        pitch_deg=logged.pitch_deg,
        yaw_deg=logged.yaw_deg,
        gimbal_pitch_deg=trajectory.gimbal_pitch_deg,
        gimbal_yaw_deg=trajectory.gimbal_yaw_deg,
        gimbal_frame="body",
    )
    return TrajectorySample(pose, (logged.vel_ned_m_s[1], logged.vel_ned_m_s[0]))
