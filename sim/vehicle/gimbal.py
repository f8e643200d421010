"""A two-axis (pitch, yaw) gimbal device with limits and a slew rate, and its manager's control state.

The device holds its yaw relative to the vehicle body; targets may be given in
the vehicle frame, in the earth frame (yaw lock), as rates, or as a region of
interest that is re-aimed every step while the vehicle moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.vehicle.physics import wrap_deg

PITCH_MIN_DEG = -90.0
PITCH_MAX_DEG = 30.0
YAW_MIN_DEG = -180.0
YAW_MAX_DEG = 180.0
GIMBAL_DEVICE_ID = 1  # a non-MAVLink device behind the autopilot's gimbal manager


@dataclass(frozen=True)
class AngleTarget:
    pitch_deg: float
    yaw_deg: float
    yaw_in_earth_frame: bool


@dataclass(frozen=True)
class RateTarget:
    pitch_rate_dps: float
    yaw_rate_dps: float


@dataclass(frozen=True)
class RoiTarget:
    """A point to look at, in the local NED frame of home."""

    position_ned: tuple[float, float, float]


GimbalTarget = AngleTarget | RateTarget | RoiTarget


@dataclass
class ControlOwner:
    sysid: int = 0
    compid: int = 0


class Gimbal:
    def __init__(self, slew_rate_dps: float = 60.0) -> None:
        self.slew_rate_dps = slew_rate_dps
        self.pitch_deg = -90.0
        self.yaw_vehicle_deg = 0.0
        self.target: GimbalTarget = AngleTarget(-90.0, 0.0, yaw_in_earth_frame=False)
        self.primary = ControlOwner()
        self.secondary = ControlOwner()

    def yaw_earth_deg(self, vehicle_yaw_deg: float) -> float:
        return wrap_deg(vehicle_yaw_deg + self.yaw_vehicle_deg)

    def step(self, dt: float, vehicle_yaw_deg: float, vehicle_position_ned: np.ndarray) -> None:
        pitch_goal, yaw_goal = self._goal(dt, vehicle_yaw_deg, vehicle_position_ned)
        pitch_goal = float(np.clip(pitch_goal, PITCH_MIN_DEG, PITCH_MAX_DEG))
        yaw_goal = float(np.clip(wrap_deg(yaw_goal), YAW_MIN_DEG, YAW_MAX_DEG))
        max_move = self.slew_rate_dps * dt
        self.pitch_deg += float(np.clip(pitch_goal - self.pitch_deg, -max_move, max_move))
        # the yaw axis has end stops at +-180, so it travels the direct way, never across them
        self.yaw_vehicle_deg += float(np.clip(yaw_goal - self.yaw_vehicle_deg, -max_move, max_move))

    def hold(self, pitch_deg: float, yaw_earth_deg: float, vehicle_yaw_deg: float) -> None:
        """Put the camera at these earth-frame angles (a recording's), whatever it was told."""
        self.pitch_deg = float(np.clip(pitch_deg, PITCH_MIN_DEG, PITCH_MAX_DEG))
        self.yaw_vehicle_deg = float(np.clip(wrap_deg(yaw_earth_deg - vehicle_yaw_deg), YAW_MIN_DEG, YAW_MAX_DEG))

    def _goal(self, dt: float, vehicle_yaw_deg: float, vehicle_position_ned: np.ndarray) -> tuple[float, float]:
        target = self.target
        if isinstance(target, AngleTarget):
            yaw = target.yaw_deg - vehicle_yaw_deg if target.yaw_in_earth_frame else target.yaw_deg
            return target.pitch_deg, yaw
        if isinstance(target, RateTarget):
            return (
                self.pitch_deg + target.pitch_rate_dps * dt,
                self.yaw_vehicle_deg + target.yaw_rate_dps * dt,
            )
        offset = np.asarray(target.position_ned, dtype=float) - vehicle_position_ned
        horizontal = math.hypot(offset[0], offset[1])
        pitch = -math.degrees(math.atan2(offset[2], horizontal)) if horizontal or offset[2] else -90.0
        yaw_earth = math.degrees(math.atan2(offset[1], offset[0])) if horizontal > 0.01 else vehicle_yaw_deg
        return pitch, wrap_deg(yaw_earth - vehicle_yaw_deg)

    def configure_control(
        self, sender_sysid: int, sender_compid: int, params: tuple[float, float, float, float]
    ) -> None:
        """MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: -1 leaves an owner, -2 names the sender, -3 releases."""
        sysid_primary, compid_primary, sysid_secondary, compid_secondary = params
        _configure(self.primary, sysid_primary, compid_primary, sender_sysid, sender_compid)
        _configure(self.secondary, sysid_secondary, compid_secondary, sender_sysid, sender_compid)


def _configure(owner: ControlOwner, sysid: float, compid: float, sender_sysid: int, sender_compid: int) -> None:
    if sysid == -1 or math.isnan(sysid):
        return
    if sysid == -2:
        owner.sysid, owner.compid = sender_sysid, sender_compid
    elif sysid == -3:
        if (owner.sysid, owner.compid) == (sender_sysid, sender_compid):
            owner.sysid, owner.compid = 0, 0
    elif sysid >= 0:
        owner.sysid = int(sysid)
        owner.compid = int(compid) if compid >= 0 else 0
