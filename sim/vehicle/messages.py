"""Outgoing MAVLink messages built from the flight controller's state."""

from __future__ import annotations

import math
import time

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import common as mavlink

from sim.vehicle.autopilot import FlightController
from sim.vehicle.gimbal import (
    GIMBAL_DEVICE_ID,
    PITCH_MAX_DEG,
    PITCH_MIN_DEG,
    YAW_MAX_DEG,
    YAW_MIN_DEG,
)

# every sensor the health checks look at, present, enabled and healthy
_SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mavlink.MAV_SYS_STATUS_AHRS
    | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    | mavlink.MAV_SYS_STATUS_PREARM_CHECK
)
_CELLS = 4
_GIMBAL_CAPS = (
    mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_NEUTRAL
    | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_AXIS
    | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_LOCK
    | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_AXIS
    | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_FOLLOW
    | mavlink.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_LOCK
    | mavlink.GIMBAL_MANAGER_CAP_FLAGS_SUPPORTS_YAW_IN_EARTH_FRAME
    | mavlink.GIMBAL_MANAGER_CAP_FLAGS_CAN_POINT_LOCATION_GLOBAL
)


def euler_to_quaternion(roll_deg: float, pitch_deg: float, yaw_deg: float) -> list[float]:
    """[w, x, y, z] for a ZYX (yaw, pitch, roll) rotation."""
    cr, sr = math.cos(math.radians(roll_deg) / 2), math.sin(math.radians(roll_deg) / 2)
    cp, sp = math.cos(math.radians(pitch_deg) / 2), math.sin(math.radians(pitch_deg) / 2)
    cy, sy = math.cos(math.radians(yaw_deg) / 2), math.sin(math.radians(yaw_deg) / 2)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


def quaternion_to_euler(q: list[float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) degrees from [w, x, y, z]."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)


class MessageFactory:
    def __init__(self, controller: FlightController, home: tuple[float, float, float]) -> None:
        self._fc = controller
        self.home = home
        self._geodetic_at: tuple[float, tuple[float, float, float]] | None = None
        self.gps_fix = True

    @property
    def time_boot_ms(self) -> int:
        return int(self._fc.time_s * 1000) & 0xFFFFFFFF

    def geodetic(self) -> tuple[float, float, float]:
        """(lat, lon, alt AMSL) of the vehicle now; converted once per step, as pymap3d is not cheap."""
        if self._geodetic_at is None or self._geodetic_at[0] != self._fc.time_s:
            n, e, d = self._fc.model.position_ned
            lat, lon, alt = pymap3d.ned2geodetic(n, e, d, *self.home)
            self._geodetic_at = (self._fc.time_s, (float(lat), float(lon), float(alt)))
        return self._geodetic_at[1]

    def heartbeat(self) -> mavlink.MAVLink_heartbeat_message:
        fc = self._fc
        base_mode = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
        base_mode |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        if fc.armed:
            base_mode |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        state = mavlink.MAV_STATE_ACTIVE if fc.armed else mavlink.MAV_STATE_STANDBY
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR, fc.spec.autopilot, base_mode, fc.mode.custom_mode, state, 3
        )

    def camera_heartbeat(self) -> mavlink.MAVLink_heartbeat_message:
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_CAMERA, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
        )

    def sys_status(self) -> mavlink.MAVLink_sys_status_message:
        fc = self._fc
        return mavlink.MAVLink_sys_status_message(
            _SENSORS,
            _SENSORS,
            _SENSORS,
            250,
            int(self._voltage_v() * 1000),
            int(self._current_a() * 100),
            int(round(fc.battery_pct)),
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def battery_status(self) -> mavlink.MAVLink_battery_status_message:
        cell_mv = int(self._voltage_v() / _CELLS * 1000)
        voltages = [cell_mv] * _CELLS + [65535] * 6
        drain_s = self._fc.params["SIM_BAT_DRAIN"]
        remaining_s = int(drain_s * self._fc.battery_pct / 100.0)
        return mavlink.MAVLink_battery_status_message(
            0,
            mavlink.MAV_BATTERY_FUNCTION_ALL,
            mavlink.MAV_BATTERY_TYPE_LIPO,
            2500,
            voltages,
            int(self._current_a() * 100),
            -1,
            -1,
            int(round(self._fc.battery_pct)),
            remaining_s,
            mavlink.MAV_BATTERY_CHARGE_STATE_OK,
            [0, 0, 0, 0],
            0,
            0,
        )

    def gps_raw_int(self) -> mavlink.MAVLink_gps_raw_int_message:
        lat, lon, alt = self.geodetic()
        v = self._fc.model.velocity_ned
        ground_speed = math.hypot(v[0], v[1])
        course = (math.degrees(math.atan2(v[1], v[0])) % 360.0) if ground_speed > 0.2 else 0.0
        fix, satellites = (mavlink.GPS_FIX_TYPE_3D_FIX, 16) if self.gps_fix else (mavlink.GPS_FIX_TYPE_NO_FIX, 0)
        return mavlink.MAVLink_gps_raw_int_message(
            int(self._fc.time_s * 1e6),
            fix,
            int(lat * 1e7),
            int(lon * 1e7),
            int(alt * 1000),
            80,
            120,
            int(ground_speed * 100),
            int(course * 100),
            satellites,
        )

    def system_time(self) -> mavlink.MAVLink_system_time_message:
        """UTC from the GPS receiver (here the host clock), or 0 while there is no fix, as PX4 sends it."""
        unix_us = int(time.time() * 1e6) if self.gps_fix else 0
        return mavlink.MAVLink_system_time_message(unix_us, self.time_boot_ms)

    def global_position_int(self) -> mavlink.MAVLink_global_position_int_message:
        lat, lon, alt = self.geodetic()
        v = self._fc.model.velocity_ned
        heading = int((self._fc.model.yaw_deg % 360.0) * 100)
        return mavlink.MAVLink_global_position_int_message(
            self.time_boot_ms,
            int(lat * 1e7),
            int(lon * 1e7),
            int(alt * 1000),
            int(self._fc.model.height_m * 1000),
            int(v[0] * 100),
            int(v[1] * 100),
            int(v[2] * 100),
            heading,
        )

    def local_position_ned(self) -> mavlink.MAVLink_local_position_ned_message:
        p, v = self._fc.model.position_ned, self._fc.model.velocity_ned
        return mavlink.MAVLink_local_position_ned_message(self.time_boot_ms, *map(float, p), *map(float, v))

    def attitude(self) -> mavlink.MAVLink_attitude_message:
        m = self._fc.model
        return mavlink.MAVLink_attitude_message(
            self.time_boot_ms, math.radians(m.roll_deg), math.radians(m.pitch_deg), math.radians(m.yaw_deg), 0, 0, 0
        )

    def attitude_quaternion(self) -> mavlink.MAVLink_attitude_quaternion_message:
        m = self._fc.model
        q = euler_to_quaternion(m.roll_deg, m.pitch_deg, m.yaw_deg)
        return mavlink.MAVLink_attitude_quaternion_message(self.time_boot_ms, *q, 0, 0, 0)

    def vfr_hud(self) -> mavlink.MAVLink_vfr_hud_message:
        m = self._fc.model
        speed = float(np.linalg.norm(m.velocity_ned[:2]))
        _, _, alt = self.geodetic()
        throttle = 50 if self._fc.armed else 0
        return mavlink.MAVLink_vfr_hud_message(
            speed, speed, int(m.yaw_deg % 360.0), throttle, alt, float(-m.velocity_ned[2])
        )

    def home_position(self) -> mavlink.MAVLink_home_position_message:
        lat, lon, alt = self.home
        return mavlink.MAVLink_home_position_message(
            int(lat * 1e7),
            int(lon * 1e7),
            int(alt * 1000),
            0,
            0,
            0,
            [1, 0, 0, 0],
            0,
            0,
            0,
            int(self._fc.time_s * 1e6),
        )

    def extended_sys_state(self) -> mavlink.MAVLink_extended_sys_state_message:
        fc = self._fc
        if not fc.armed or fc.model.landed:
            landed = mavlink.MAV_LANDED_STATE_ON_GROUND
        elif fc.mode.name == "LAND":
            landed = mavlink.MAV_LANDED_STATE_LANDING
        elif fc.mode.name == "TAKEOFF":
            landed = mavlink.MAV_LANDED_STATE_TAKEOFF
        else:
            landed = mavlink.MAV_LANDED_STATE_IN_AIR
        return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_MC, landed)

    def autopilot_version(self) -> mavlink.MAVLink_autopilot_version_message:
        spec = self._fc.spec
        capabilities = (
            mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
            | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
            | mavlink.MAV_PROTOCOL_CAPABILITY_COMPONENT_IMPLEMENTS_GIMBAL_MANAGER
        )
        if spec.params_bytewise:
            capabilities |= mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
            version = (1 << 24) | (15 << 16) | (0 << 8) | 255
        else:
            capabilities |= mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
            version = (4 << 24) | (5 << 16) | (0 << 8) | 255
        return mavlink.MAVLink_autopilot_version_message(
            capabilities, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x57494C44, [0] * 18
        )

    def statustext(self, severity: int, text: str) -> mavlink.MAVLink_statustext_message:
        return mavlink.MAVLink_statustext_message(severity, text.encode("ascii", "replace")[:50], 0, 0)

    # ---- gimbal -----------------------------------------------------------------------------

    def gimbal_manager_information(self) -> mavlink.MAVLink_gimbal_manager_information_message:
        return mavlink.MAVLink_gimbal_manager_information_message(
            self.time_boot_ms,
            _GIMBAL_CAPS,
            GIMBAL_DEVICE_ID,
            0.0,
            0.0,
            math.radians(PITCH_MIN_DEG),
            math.radians(PITCH_MAX_DEG),
            math.radians(YAW_MIN_DEG),
            math.radians(YAW_MAX_DEG),
        )

    def gimbal_device_information(self) -> mavlink.MAVLink_gimbal_device_information_message:
        return mavlink.MAVLink_gimbal_device_information_message(
            self.time_boot_ms,
            b"WildLive",
            b"SimGimbal",
            b"",
            1,
            1,
            1,
            _GIMBAL_CAPS & 0xFFFF,
            0,
            0.0,
            0.0,
            math.radians(PITCH_MIN_DEG),
            math.radians(PITCH_MAX_DEG),
            math.radians(YAW_MIN_DEG),
            math.radians(YAW_MAX_DEG),
            GIMBAL_DEVICE_ID,
            0,
        )

    def gimbal_manager_status(self) -> mavlink.MAVLink_gimbal_manager_status_message:
        gimbal = self._fc.gimbal
        return mavlink.MAVLink_gimbal_manager_status_message(
            self.time_boot_ms,
            mavlink.GIMBAL_MANAGER_FLAGS_ROLL_LOCK | mavlink.GIMBAL_MANAGER_FLAGS_PITCH_LOCK,
            GIMBAL_DEVICE_ID,
            gimbal.primary.sysid,
            gimbal.primary.compid,
            gimbal.secondary.sysid,
            gimbal.secondary.compid,
        )

    def gimbal_device_attitude_status(self) -> mavlink.MAVLink_gimbal_device_attitude_status_message:
        gimbal, model = self._fc.gimbal, self._fc.model
        yaw_earth = gimbal.yaw_earth_deg(model.yaw_deg)
        flags = (
            mavlink.GIMBAL_DEVICE_FLAGS_ROLL_LOCK
            | mavlink.GIMBAL_DEVICE_FLAGS_PITCH_LOCK
            | mavlink.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME
        )
        return mavlink.MAVLink_gimbal_device_attitude_status_message(
            0,
            0,
            self.time_boot_ms,
            flags,
            euler_to_quaternion(0.0, gimbal.pitch_deg, yaw_earth),
            math.nan,
            math.nan,
            math.nan,
            0,
            math.radians(gimbal.yaw_vehicle_deg),
            math.nan,
            GIMBAL_DEVICE_ID,
        )

    def _voltage_v(self) -> float:
        return _CELLS * (3.5 + 0.7 * self._fc.battery_pct / 100.0)

    def _current_a(self) -> float:
        return 18.0 if self._fc.armed else 0.5
