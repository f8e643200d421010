"""Point-mass multicopter kinematics with speed, acceleration and tilt limits, and wind.

The model tracks a velocity command with a first-order response whose
acceleration is bounded; position targets become velocity commands with a
braking profile, so the vehicle slows down before it arrives. Attitude follows
from the thrust the controller needs against gravity, drag and wind. Terrain is
flat at the home altitude: down = 0 is the ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

GRAVITY_MPS2 = 9.80665
_VELOCITY_TIME_CONSTANT_S = 0.5
_POSITION_GAIN_PER_S = 1.0
_MAX_VERTICAL_ACCEL_MPS2 = 4.0
_MAX_TILT_DEG = 35.0
_MAX_YAW_RATE_DPS = 90.0
_DRAG_PER_S = 0.15  # air-relative drag acceleration per m/s of airspeed


@dataclass(frozen=True)
class MotionLimits:
    max_speed_xy_mps: float
    max_speed_up_mps: float
    max_speed_down_mps: float
    max_accel_mps2: float


@dataclass(frozen=True)
class Guidance:
    """What the controller tracks during one step: a position, a velocity, or both (feed-forward)."""

    position_ned: tuple[float, float, float] | None = None
    velocity_ned: tuple[float, float, float] | None = None
    yaw_deg: float | None = None


def wrap_deg(angle: float) -> float:
    """An angle in degrees wrapped to [-180, 180)."""
    return (angle + 180.0) % 360.0 - 180.0


class VehicleModel(Protocol):
    """What the flight controller flies: these physics, or a recorded flight (sim.vehicle.playback)."""

    commanded: bool  # guidance and thrust move it; False for a recording, which no command moves
    position_ned: np.ndarray
    velocity_ned: np.ndarray
    roll_deg: float
    pitch_deg: float
    yaw_deg: float
    recorded_gimbal: tuple[float, float] | None  # a recording's earth-frame gimbal (pitch, yaw); None: commanded

    @property
    def on_ground(self) -> bool: ...

    @property
    def landed(self) -> bool: ...

    @property
    def height_m(self) -> float: ...

    def step(
        self, dt: float, guidance: Guidance | None, limits: MotionLimits, wind_ned: np.ndarray, thrust: bool
    ) -> None: ...


class MulticopterModel:
    """Kinematic state in the local NED frame of home."""

    commanded = True
    recorded_gimbal = None

    def __init__(self) -> None:
        self.position_ned = np.zeros(3)
        self.velocity_ned = np.zeros(3)
        self.yaw_deg = 0.0
        self.roll_deg = 0.0
        self.pitch_deg = 0.0

    @property
    def on_ground(self) -> bool:
        return self.position_ned[2] >= -0.05 and abs(self.velocity_ned[2]) < 0.3

    @property
    def landed(self) -> bool:
        """At rest on the ground itself, as landing detection and the landed state need."""
        return self.on_ground and self.position_ned[2] >= 0.0

    @property
    def height_m(self) -> float:
        return float(0.0 - self.position_ned[2])  # never -0.0

    def step(
        self,
        dt: float,
        guidance: Guidance | None,
        limits: MotionLimits,
        wind_ned: np.ndarray,
        thrust: bool,
    ) -> None:
        """Advance dt seconds. Without thrust (disarmed) the vehicle rests on or falls to the ground."""
        if not thrust:
            self._rest_or_fall(dt)
            return
        command = self._velocity_command(guidance, limits)
        drag = _DRAG_PER_S * (wind_ned - self.velocity_ned)
        drag[2] = 0.0
        wanted = (command - self.velocity_ned) / _VELOCITY_TIME_CONSTANT_S
        wanted[:2] = _clip_norm(wanted[:2], limits.max_accel_mps2)
        wanted[2] = float(np.clip(wanted[2], -_MAX_VERTICAL_ACCEL_MPS2, _MAX_VERTICAL_ACCEL_MPS2))
        # the controller cancels drag but cannot tilt past its limit
        thrust_xy = _clip_norm(wanted[:2] - drag[:2], GRAVITY_MPS2 * math.tan(math.radians(_MAX_TILT_DEG)))
        accel = np.array([thrust_xy[0] + drag[0], thrust_xy[1] + drag[1], wanted[2]])
        self.velocity_ned = self.velocity_ned + accel * dt
        self.position_ned = self.position_ned + self.velocity_ned * dt
        if self.position_ned[2] > 0.0:
            self.position_ned[2] = 0.0
            self.velocity_ned = np.zeros(3) if self.velocity_ned[2] > 0.0 else self.velocity_ned
        if guidance is not None and guidance.yaw_deg is not None:
            self._turn_towards(guidance.yaw_deg, dt)
        self._attitude_from_thrust(thrust_xy)

    def _velocity_command(self, guidance: Guidance | None, limits: MotionLimits) -> np.ndarray:
        if guidance is None:
            return np.zeros(3)
        command = np.zeros(3)
        if guidance.position_ned is not None:
            error = np.asarray(guidance.position_ned, dtype=float) - self.position_ned
            command[:2] = _approach(error[:2], limits.max_speed_xy_mps, limits.max_accel_mps2)
            vertical_limit = limits.max_speed_down_mps if error[2] > 0 else limits.max_speed_up_mps
            command[2] = _approach(error[2:], vertical_limit, _MAX_VERTICAL_ACCEL_MPS2)[0]
        if guidance.velocity_ned is not None:
            command = command + np.asarray(guidance.velocity_ned, dtype=float)
        command[:2] = _clip_norm(command[:2], limits.max_speed_xy_mps)
        command[2] = float(np.clip(command[2], -limits.max_speed_up_mps, limits.max_speed_down_mps))
        return command

    def _rest_or_fall(self, dt: float) -> None:
        if self.position_ned[2] >= 0.0:
            self.position_ned[2] = 0.0
            self.velocity_ned = np.zeros(3)
        else:
            self.velocity_ned = self.velocity_ned + np.array([0.0, 0.0, GRAVITY_MPS2 * dt])
            self.position_ned = self.position_ned + self.velocity_ned * dt
        self.roll_deg = 0.0
        self.pitch_deg = 0.0

    def _turn_towards(self, target_deg: float, dt: float) -> None:
        error = wrap_deg(target_deg - self.yaw_deg)
        turn = float(np.clip(error, -_MAX_YAW_RATE_DPS * dt, _MAX_YAW_RATE_DPS * dt))
        self.yaw_deg = wrap_deg(self.yaw_deg + turn)

    def _attitude_from_thrust(self, thrust_xy: np.ndarray) -> None:
        yaw = math.radians(self.yaw_deg)
        forward = thrust_xy[0] * math.cos(yaw) + thrust_xy[1] * math.sin(yaw)
        right = -thrust_xy[0] * math.sin(yaw) + thrust_xy[1] * math.cos(yaw)
        # nose down (negative pitch) accelerates forward; right wing down (positive roll) goes right
        self.pitch_deg = -math.degrees(math.atan2(forward, GRAVITY_MPS2))
        self.roll_deg = math.degrees(math.atan2(right, GRAVITY_MPS2))


def _approach(error: np.ndarray, max_speed: float, max_accel: float) -> np.ndarray:
    """Velocity towards a target that brakes to stop on it: min(v_max, sqrt(a d), k d)."""
    distance = float(np.linalg.norm(error))
    if distance < 1e-6:
        return np.zeros_like(error)
    speed = min(max_speed, math.sqrt(max_accel * distance), _POSITION_GAIN_PER_S * distance)
    return error / distance * speed


def _clip_norm(vector: np.ndarray, limit: float) -> np.ndarray:
    norm = float(np.linalg.norm(vector))
    return vector if norm <= limit or norm == 0.0 else vector * (limit / norm)
