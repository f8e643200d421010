"""The vehicle's MAVLink endpoint: incoming commands, setpoints and params; outgoing streams at their rates."""

from __future__ import annotations

import logging
import math
from collections import defaultdict, deque
from collections.abc import Callable

import pymap3d
from pymavlink.dialects.v20 import common as mavlink

from perception.camera import CameraConfig
from sim.vehicle.autopilot import FlightController
from sim.vehicle.camera import CAMERA_COMPONENT_ID, camera_information
from sim.vehicle.gimbal import AngleTarget, GIMBAL_DEVICE_ID, RateTarget, RoiTarget
from sim.vehicle.link import MavlinkLink
from sim.vehicle.messages import MessageFactory, quaternion_to_euler
from sim.vehicle.physics import Guidance

log = logging.getLogger(__name__)

SYSTEM_ID = 1
AUTOPILOT_COMPONENT_ID = 1
_FORCE_MAGIC = 21196.0
_HEARD_PER_TYPE = 50

# default stream rates (Hz of simulated time); SET_MESSAGE_INTERVAL changes them
_DEFAULT_RATES_HZ = {
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
    mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 20.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 20.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 20.0,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 20.0,
    mavlink.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    mavlink.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
}
_GIMBAL_RATES_HZ = {
    mavlink.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: 20.0,
    mavlink.MAVLINK_MSG_ID_GIMBAL_MANAGER_STATUS: 2.0,
}
_IGNORE_MASK_POSITION = 0b111
_IGNORE_MASK_VELOCITY = 0b111 << 3
_IGNORE_MASK_YAW = 1 << 10
_GLOBAL_RELATIVE_FRAMES = (
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
)


class VehicleEndpoint:
    def __init__(
        self,
        controller: FlightController,
        link: MavlinkLink,
        home: tuple[float, float, float],
        camera: CameraConfig | None,
    ) -> None:
        self._fc = controller
        self._link = link
        self._home = home
        self._camera = camera
        self.factory = MessageFactory(controller, home)
        # the newest messages of each type from the ground, for inspection (what a GCS would have seen pass)
        self.heard: defaultdict[str, deque[mavlink.MAVLink_message]] = defaultdict(
            lambda: deque(maxlen=_HEARD_PER_TYPE)
        )
        rates = dict(_DEFAULT_RATES_HZ)
        if controller.gimbal is not None:
            rates.update(_GIMBAL_RATES_HZ)
        self._intervals_s = {msg_id: 1.0 / hz for msg_id, hz in rates.items()}
        self._next_due_s = {msg_id: 0.0 for msg_id in self._intervals_s}
        self._next_camera_heartbeat_s = 0.0
        self._builders: dict[int, Callable[[], mavlink.MAVLink_message]] = {
            mavlink.MAVLINK_MSG_ID_HEARTBEAT: self.factory.heartbeat,
            mavlink.MAVLINK_MSG_ID_SYS_STATUS: self.factory.sys_status,
            mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: self.factory.gps_raw_int,
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self.factory.global_position_int,
            mavlink.MAVLINK_MSG_ID_ATTITUDE: self.factory.attitude,
            mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self.factory.attitude_quaternion,
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self.factory.local_position_ned,
            mavlink.MAVLINK_MSG_ID_VFR_HUD: self.factory.vfr_hud,
            mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: self.factory.battery_status,
            mavlink.MAVLINK_MSG_ID_HOME_POSITION: self.factory.home_position,
            mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self.factory.extended_sys_state,
            mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: self.factory.system_time,
            mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self.factory.autopilot_version,
        }
        if controller.gimbal is not None:
            self._builders.update(
                {
                    mavlink.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: self.factory.gimbal_device_attitude_status,
                    mavlink.MAVLINK_MSG_ID_GIMBAL_MANAGER_STATUS: self.factory.gimbal_manager_status,
                    mavlink.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION: self.factory.gimbal_manager_information,
                    mavlink.MAVLINK_MSG_ID_GIMBAL_DEVICE_INFORMATION: self.factory.gimbal_device_information,
                }
            )
        self._commands: dict[int, Callable[[mavlink.MAVLink_message, list[float]], int]] = {
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm_disarm,
            mavlink.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff,
            mavlink.MAV_CMD_NAV_LAND: lambda m, p: self._fc.land(),
            mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda m, p: self._fc.return_to_launch(),
            mavlink.MAV_CMD_DO_SET_MODE: self._cmd_set_mode,
            mavlink.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_set_message_interval,
            mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._request(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION),
            mavlink.MAV_CMD_GET_HOME_POSITION: self._request(mavlink.MAVLINK_MSG_ID_HOME_POSITION),
            mavlink.MAV_CMD_DO_SET_ROI_LOCATION: self._cmd_roi_location,
            mavlink.MAV_CMD_DO_SET_ROI_NONE: self._cmd_roi_none,
            mavlink.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: self._cmd_gimbal_configure,
            mavlink.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW: self._cmd_gimbal_pitchyaw,
        }

    # ---- outgoing ---------------------------------------------------------------------------

    def send(self, message: mavlink.MAVLink_message, component_id: int = AUTOPILOT_COMPONENT_ID) -> None:
        self._link.send(message, component_id)

    def emit_due(self) -> None:
        """Send every stream whose interval has elapsed, pending STATUSTEXTs, and a heartbeat on any change."""
        now = self._fc.time_s
        if self._fc.changed:
            self._fc.changed = False
            self._next_due_s[mavlink.MAVLINK_MSG_ID_HEARTBEAT] = now
        for msg_id, due in self._next_due_s.items():
            if now + 1e-9 >= due:
                self.send(self._builders[msg_id]())
                interval = self._intervals_s[msg_id]
                self._next_due_s[msg_id] = due + interval if now - due < interval else now + interval
        while self._fc.statustexts:
            status = self._fc.statustexts.popleft()
            log.info("vehicle: %s", status.text)
            self.send(self.factory.statustext(status.severity, status.text))
        if self._camera is not None and now >= self._next_camera_heartbeat_s:
            self._next_camera_heartbeat_s = now + 1.0
            self.send(self.factory.camera_heartbeat(), CAMERA_COMPONENT_ID)

    # ---- incoming ---------------------------------------------------------------------------

    def handle(self, message: mavlink.MAVLink_message) -> None:
        kind = message.get_type()
        self.heard[kind].append(message)
        if getattr(message, "target_system", 0) not in (0, SYSTEM_ID):
            return
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._handle_command(message)
        elif kind == "SET_MODE":
            self._fc.set_mode(self._fc.spec.mode_by_custom(message.custom_mode))
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self._handle_local_setpoint(message)
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            self._handle_global_setpoint(message)
        elif kind == "PARAM_REQUEST_LIST":
            for name in self._fc.params.names():
                self.send(self._fc.params.value_message(name))
        elif kind == "PARAM_REQUEST_READ":
            self._handle_param_read(message)
        elif kind == "PARAM_SET":
            self._handle_param_set(message)
        elif kind == "GIMBAL_MANAGER_SET_ATTITUDE":
            self._handle_gimbal_attitude(message)
        elif kind == "GIMBAL_MANAGER_SET_PITCHYAW":
            self._set_pitch_yaw(
                message.pitch, message.yaw, message.pitch_rate, message.yaw_rate, message.flags, radians=True
            )
        elif kind == "TIMESYNC" and message.tc1 == 0:
            self.send(mavlink.MAVLink_timesync_message(int(self._fc.time_s * 1e9), message.ts1))

    def _handle_command(self, message: mavlink.MAVLink_message) -> None:
        params = _command_params(message)
        target_component = getattr(message, "target_component", 0)
        if target_component == CAMERA_COMPONENT_ID:
            result = self._camera_command(message.command, params)
            self._ack(message, result, CAMERA_COMPONENT_ID)
            return
        if target_component not in (0, AUTOPILOT_COMPONENT_ID):
            return
        handler = self._commands.get(message.command)
        result = handler(message, params) if handler else mavlink.MAV_RESULT_UNSUPPORTED
        self._ack(message, result, AUTOPILOT_COMPONENT_ID)
        requested = int(params[0]) if math.isfinite(params[0]) else -1
        if (
            message.command == mavlink.MAV_CMD_REQUEST_MESSAGE
            and result == mavlink.MAV_RESULT_ACCEPTED
            and requested in self._builders
        ):
            self.send(self._builders[requested]())

    def _ack(self, message: mavlink.MAVLink_message, result: int, component_id: int) -> None:
        ack = mavlink.MAVLink_command_ack_message(
            message.command, result, 0, 0, message.get_srcSystem(), message.get_srcComponent()
        )
        self.send(ack, component_id)

    def _request(self, msg_id: int) -> Callable[[mavlink.MAVLink_message, list[float]], int]:
        def answer(_message: mavlink.MAVLink_message, _params: list[float]) -> int:
            self.send(self._builders[msg_id]())
            return mavlink.MAV_RESULT_ACCEPTED

        return answer

    def _camera_command(self, command: int, params: list[float]) -> int:
        if self._camera is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        wants_info = (
            command == mavlink.MAV_CMD_REQUEST_CAMERA_INFORMATION
            or command == mavlink.MAV_CMD_REQUEST_MESSAGE
            and int(params[0]) == mavlink.MAVLINK_MSG_ID_CAMERA_INFORMATION
        )
        if not wants_info:
            return mavlink.MAV_RESULT_UNSUPPORTED
        self.send(camera_information(self._camera, self.factory.time_boot_ms), CAMERA_COMPONENT_ID)
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_arm_disarm(self, _message: mavlink.MAVLink_message, params: list[float]) -> int:
        force = params[1] == _FORCE_MAGIC
        return self._fc.arm(force) if params[0] >= 0.5 else self._fc.disarm(force)

    def _cmd_takeoff(self, message: mavlink.MAVLink_message, params: list[float]) -> int:
        altitude = params[6]
        if not math.isfinite(altitude):
            return self._fc.takeoff(None)
        # PX4 reads param 7 as AMSL, ArduPilot as relative to home
        relative = altitude - self._home[2] if self._fc.spec.params_bytewise else altitude
        return self._fc.takeoff(relative)

    def _cmd_set_mode(self, _message: mavlink.MAVLink_message, params: list[float]) -> int:
        spec = self._fc.spec
        if spec.params_bytewise:
            mode = spec.mode_from_px4_parts(int(params[1]), int(params[2]))
        else:
            mode = spec.mode_by_custom(int(params[1]))
        return self._fc.set_mode(mode)

    def _cmd_request_message(self, _message: mavlink.MAVLink_message, params: list[float]) -> int:
        if not math.isfinite(params[0]):
            return mavlink.MAV_RESULT_DENIED
        msg_id = int(params[0])
        if msg_id in self._builders:
            return mavlink.MAV_RESULT_ACCEPTED
        if msg_id == mavlink.MAVLINK_MSG_ID_CAMERA_INFORMATION and self._camera is not None:
            self.send(camera_information(self._camera, self.factory.time_boot_ms), CAMERA_COMPONENT_ID)
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_UNSUPPORTED

    def _cmd_set_message_interval(self, _message: mavlink.MAVLink_message, params: list[float]) -> int:
        if not (math.isfinite(params[0]) and math.isfinite(params[1])):
            return mavlink.MAV_RESULT_DENIED
        msg_id, interval_us = int(params[0]), params[1]
        if msg_id not in self._builders:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if interval_us == -1:
            self._intervals_s.pop(msg_id, None)
            self._next_due_s.pop(msg_id, None)
            return mavlink.MAV_RESULT_ACCEPTED
        default_hz = {**_DEFAULT_RATES_HZ, **_GIMBAL_RATES_HZ}.get(msg_id, 1.0)
        interval_s = 1.0 / default_hz if interval_us == 0 else interval_us / 1e6
        if interval_s <= 0:
            return mavlink.MAV_RESULT_DENIED
        self._intervals_s[msg_id] = max(interval_s, 0.005)
        self._next_due_s[msg_id] = self._fc.time_s
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_roi_location(self, message: mavlink.MAVLink_message, params: list[float]) -> int:
        if self._fc.gimbal is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        lat, lon, alt = params[4], params[5], params[6]
        if message.get_type() == "COMMAND_INT":
            lat, lon = message.x / 1e7, message.y / 1e7
        if not all(math.isfinite(v) for v in (lat, lon, alt)) or abs(lat) > 90 or abs(lon) > 180:
            return mavlink.MAV_RESULT_DENIED
        # the altitude is AMSL whatever the frame says: MAVSDK sends AMSL in GLOBAL_RELATIVE_ALT, and PX4 reads it so
        self._fc.gimbal.target = RoiTarget(tuple(pymap3d.geodetic2ned(lat, lon, alt, *self._home)))
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_roi_none(self, _message: mavlink.MAVLink_message, _params: list[float]) -> int:
        if self._fc.gimbal is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        self._fc.gimbal.target = AngleTarget(-90.0, 0.0, yaw_in_earth_frame=False)
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_gimbal_configure(self, message: mavlink.MAVLink_message, params: list[float]) -> int:
        if self._fc.gimbal is None or not _addresses_our_gimbal(params[6]):
            return mavlink.MAV_RESULT_UNSUPPORTED
        self._fc.gimbal.configure_control(message.get_srcSystem(), message.get_srcComponent(), tuple(params[:4]))
        self.send(self.factory.gimbal_manager_status())
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_gimbal_pitchyaw(self, _message: mavlink.MAVLink_message, params: list[float]) -> int:
        if self._fc.gimbal is None or not _addresses_our_gimbal(params[6]):
            return mavlink.MAV_RESULT_UNSUPPORTED
        return self._set_pitch_yaw(params[0], params[1], params[2], params[3], int(params[4]), radians=False)

    def _set_pitch_yaw(
        self, pitch: float, yaw: float, pitch_rate: float, yaw_rate: float, flags: int, radians: bool
    ) -> int:
        gimbal = self._fc.gimbal
        if gimbal is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        to_deg = math.degrees if radians else float
        earth = bool(flags & (mavlink.GIMBAL_MANAGER_FLAGS_YAW_LOCK | mavlink.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME))
        if math.isfinite(pitch) and math.isfinite(yaw):
            gimbal.target = AngleTarget(to_deg(pitch), to_deg(yaw), yaw_in_earth_frame=earth)
        elif math.isfinite(pitch_rate) and math.isfinite(yaw_rate):
            gimbal.target = RateTarget(to_deg(pitch_rate), to_deg(yaw_rate))
        else:
            return mavlink.MAV_RESULT_DENIED
        return mavlink.MAV_RESULT_ACCEPTED

    def _handle_gimbal_attitude(self, message: mavlink.MAVLink_message) -> None:
        gimbal = self._fc.gimbal
        if gimbal is None or not _addresses_our_gimbal(message.gimbal_device_id):
            return
        earth = bool(
            message.flags & (mavlink.GIMBAL_MANAGER_FLAGS_YAW_LOCK | mavlink.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME)
        )
        if all(math.isfinite(v) for v in message.q):
            _, pitch, yaw = quaternion_to_euler(list(message.q))
            gimbal.target = AngleTarget(pitch, yaw, yaw_in_earth_frame=earth)
        elif math.isfinite(message.angular_velocity_y) and math.isfinite(message.angular_velocity_z):
            gimbal.target = RateTarget(
                math.degrees(message.angular_velocity_y), math.degrees(message.angular_velocity_z)
            )

    def _handle_local_setpoint(self, message: mavlink.MAVLink_message) -> None:
        if message.coordinate_frame != mavlink.MAV_FRAME_LOCAL_NED:
            log.debug("ignoring local setpoint in frame %d", message.coordinate_frame)
            return
        self._setpoint((message.x, message.y, message.z), message)

    def _handle_global_setpoint(self, message: mavlink.MAVLink_message) -> None:
        alt = message.alt + (self._home[2] if message.coordinate_frame in _GLOBAL_RELATIVE_FRAMES else 0.0)
        ned = pymap3d.geodetic2ned(message.lat_int / 1e7, message.lon_int / 1e7, alt, *self._home)
        self._setpoint(tuple(float(v) for v in ned), message)

    def _setpoint(self, position: tuple[float, float, float], message: mavlink.MAVLink_message) -> None:
        mask = message.type_mask
        use_position = not mask & _IGNORE_MASK_POSITION and all(math.isfinite(v) for v in position)
        velocity = (message.vx, message.vy, message.vz)
        use_velocity = not mask & _IGNORE_MASK_VELOCITY and all(math.isfinite(v) for v in velocity)
        use_yaw = not mask & _IGNORE_MASK_YAW and math.isfinite(message.yaw)
        if not (use_position or use_velocity):
            return
        self._fc.offboard_setpoint(
            Guidance(
                position_ned=position if use_position else None,
                velocity_ned=velocity if use_velocity else None,
                yaw_deg=math.degrees(message.yaw) if use_yaw else None,
            )
        )

    def _handle_param_read(self, message: mavlink.MAVLink_message) -> None:
        params = self._fc.params
        name = _param_name(message.param_id)
        if message.param_index >= 0 and message.param_index < len(params):
            name = params.names()[message.param_index]
        if name in params.names():
            self.send(params.value_message(name))

    def _handle_param_set(self, message: mavlink.MAVLink_message) -> None:
        params = self._fc.params
        name = _param_name(message.param_id)
        if name not in params.names():
            log.debug("PARAM_SET for unknown %s", name)
            return
        if not params.set(name, params.decode(name, message.param_value, message.param_type)):
            self._fc.announce(mavlink.MAV_SEVERITY_WARNING, f"Param {name} rejected")
        # the reply always carries the value now in force, accepted or not
        self.send(params.value_message(name))


def _command_params(message: mavlink.MAVLink_message) -> list[float]:
    if message.get_type() == "COMMAND_INT":
        return [
            message.param1,
            message.param2,
            message.param3,
            message.param4,
            float(message.x),
            float(message.y),
            float(message.z),
        ]
    return [
        message.param1,
        message.param2,
        message.param3,
        message.param4,
        message.param5,
        message.param6,
        message.param7,
    ]


def _addresses_our_gimbal(device_id: float) -> bool:
    return not math.isfinite(device_id) or int(device_id) in (0, GIMBAL_DEVICE_ID, AUTOPILOT_COMPONENT_ID)


def _param_name(raw: str | bytes) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.rstrip("\x00")
