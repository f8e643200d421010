"""The vehicle's MAVLink surface seen from a raw pymavlink ground station on a local UDP socket."""

from __future__ import annotations

import math
import socket

import pymap3d
import pytest
from pymavlink.dialects.v20 import common as mavlink

from sim.vehicle import SimVehicle

GCS_SYSID, GCS_COMPID = 245, 190


class RawGroundStation:
    def __init__(self) -> None:
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind(("127.0.0.1", 0))
        self.socket.setblocking(False)
        self.port = self.socket.getsockname()[1]
        self.mav = mavlink.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        self.vehicle_port: int | None = None

    def send(self, message) -> None:
        self.socket.sendto(message.pack(self.mav), ("127.0.0.1", self.vehicle_port))

    def command(self, command: int, *params: float, component: int = 1) -> None:
        padded = list(params) + [math.nan] * (7 - len(params))
        self.send(mavlink.MAVLink_command_long_message(1, component, command, 0, *padded))

    def received(self) -> list:
        messages = []
        while True:
            try:
                data = self.socket.recv(65535)
            except BlockingIOError:
                return messages
            messages.extend(m for m in self.mav.parse_buffer(data) or [] if m.get_type() != "BAD_DATA")


@pytest.fixture
def station_and_vehicle():
    station = RawGroundStation()
    vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{station.port}", gimbal=True)
    station.vehicle_port = vehicle.local_port
    yield station, vehicle
    vehicle.stop()
    station.socket.close()


def run_for(vehicle: SimVehicle, seconds: float, station: RawGroundStation) -> list:
    """Step the vehicle, draining the socket as we go (its buffer holds only a few hundred datagrams)."""
    messages = []
    for _ in range(int(round(seconds / vehicle.step_s))):
        vehicle.step()
        messages.extend(station.received())
    return messages


def of_type(messages, kind: str) -> list:
    return [m for m in messages if m.get_type() == kind]


def test_streams_leave_at_their_rates_from_the_autopilot_and_camera(station_and_vehicle):
    station, vehicle = station_and_vehicle
    messages = run_for(vehicle, 2.0, station)
    heartbeats = of_type(messages, "HEARTBEAT")
    autopilot = [h for h in heartbeats if h.get_srcComponent() == 1]
    assert len(autopilot) in (2, 3) and autopilot[0].autopilot == mavlink.MAV_AUTOPILOT_PX4  # 1 Hz over (0, 2] s
    assert autopilot[0].type == mavlink.MAV_TYPE_QUADROTOR and autopilot[0].base_mode & 1
    assert any(h.get_srcComponent() == mavlink.MAV_COMP_ID_CAMERA for h in heartbeats)
    for kind in ("GLOBAL_POSITION_INT", "ATTITUDE"):
        assert len(of_type(messages, kind)) >= 20  # >= 10 Hz over 2 s
    for kind in (
        "ATTITUDE_QUATERNION",
        "LOCAL_POSITION_NED",
        "GPS_RAW_INT",
        "SYS_STATUS",
        "BATTERY_STATUS",
        "HOME_POSITION",
        "EXTENDED_SYS_STATE",
        "GIMBAL_DEVICE_ATTITUDE_STATUS",
        "GIMBAL_MANAGER_STATUS",
    ):
        assert of_type(messages, kind), kind


def test_every_command_is_acknowledged_and_requests_are_answered(station_and_vehicle):
    station, vehicle = station_and_vehicle
    station.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    station.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION)
    station.command(
        mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_CAMERA_INFORMATION, component=mavlink.MAV_COMP_ID_CAMERA
    )
    station.command(mavlink.MAV_CMD_DO_FENCE_ENABLE, 1)  # not implemented: must still be answered
    vehicle.step()
    messages = station.received()
    acks = {(a.command, a.get_srcComponent()): a for a in of_type(messages, "COMMAND_ACK")}
    assert acks[(mavlink.MAV_CMD_REQUEST_MESSAGE, 1)].result == mavlink.MAV_RESULT_ACCEPTED
    assert acks[(mavlink.MAV_CMD_REQUEST_MESSAGE, 100)].result == mavlink.MAV_RESULT_ACCEPTED
    assert acks[(mavlink.MAV_CMD_DO_FENCE_ENABLE, 1)].result == mavlink.MAV_RESULT_UNSUPPORTED
    assert all(a.target_system == GCS_SYSID and a.target_component == GCS_COMPID for a in acks.values())
    version = of_type(messages, "AUTOPILOT_VERSION")[0]
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    info = of_type(messages, "GIMBAL_MANAGER_INFORMATION")[0]
    assert math.degrees(info.pitch_min) == pytest.approx(-90.0) and info.gimbal_device_id == 1
    camera = of_type(messages, "CAMERA_INFORMATION")[0]
    assert (camera.resolution_h, camera.resolution_v) == (3840, 2160)


def test_set_message_interval_changes_a_stream_rate(station_and_vehicle):
    station, vehicle = station_and_vehicle
    station.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 500_000)
    vehicle.step()
    station.received()
    assert len(of_type(run_for(vehicle, 4.0, station), "GLOBAL_POSITION_INT")) == pytest.approx(8, abs=1)
    station.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, -1)
    vehicle.step()
    station.received()
    assert not of_type(run_for(vehicle, 1.0, station), "GLOBAL_POSITION_INT")


def test_params_list_and_rejected_set(station_and_vehicle):
    station, vehicle = station_and_vehicle
    station.send(mavlink.MAVLink_param_request_list_message(1, 1))
    vehicle.step()
    values = of_type(station.received(), "PARAM_VALUE")
    assert {v.param_id for v in values} == set(vehicle.params.names())
    assert all(v.param_count == len(vehicle.params) for v in values)
    station.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 99.0, mavlink.MAV_PARAM_TYPE_REAL32))
    vehicle.step()
    reply = of_type(station.received(), "PARAM_VALUE")[0]
    assert reply.param_value == pytest.approx(1.0)  # out of range: the value in force comes back


def test_global_setpoint_and_roi_location(station_and_vehicle):
    station, vehicle = station_and_vehicle
    fc = vehicle.controller
    fc.arm()
    fc.takeoff(10.0)
    run_for(vehicle, 10.0, station)
    lat, lon, alt = pymap3d.ned2geodetic(30.0, -20.0, -15.0, *vehicle.home)
    setpoint = mavlink.MAVLink_set_position_target_global_int_message(
        0,
        1,
        1,
        mavlink.MAV_FRAME_GLOBAL_INT,
        0b110111111000,
        int(lat * 1e7),
        int(lon * 1e7),
        alt,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
    )
    station.send(setpoint)
    station.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 6, 0)  # PX4 main mode OFFBOARD
    roi_lat, roi_lon, roi_alt = pymap3d.ned2geodetic(30.0, 20.0, 0.0, *vehicle.home)
    station.send(
        mavlink.MAVLink_command_int_message(
            1,
            1,
            mavlink.MAV_FRAME_GLOBAL,
            mavlink.MAV_CMD_DO_SET_ROI_LOCATION,
            0,
            0,
            1,
            0,
            0,
            0,
            int(roi_lat * 1e7),
            int(roi_lon * 1e7),
            roi_alt,
        )
    )
    for step in range(int(12.0 / vehicle.step_s)):
        if step % 5 == 0:
            station.send(setpoint)
        vehicle.step()
        station.received()
    truth = vehicle.truth()
    assert truth.mode == "OFFBOARD"
    north, east, down = pymap3d.geodetic2ned(truth.lat, truth.lon, truth.alt_amsl, *vehicle.home)
    assert (north, east, down) == pytest.approx((30.0, -20.0, -15.0), abs=0.3)
    # the ROI is 40 m east and 15 m below the vehicle: looking east, down atan(15 / 40)
    assert truth.gimbal_yaw == pytest.approx(90.0, abs=1.0)
    assert truth.gimbal_pitch == pytest.approx(-math.degrees(math.atan2(15.0, 40.0)), abs=1.0)
