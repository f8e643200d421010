"""Real MAVSDK 4.x against the simulated vehicle, both flavours, each test on its own free port."""

from __future__ import annotations

import asyncio
import math
import socket
import time
from contextlib import asynccontextmanager

import pymap3d
import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.gimbal import ControlMode, GimbalAsync, GimbalMode, SendMode
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw, VelocityNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

from sim.vehicle import SimVehicle

FLAVOURS = ["px4", "ardupilot"]
SPEEDUP = 3.0


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Client:
    def __init__(self, mavsdk: Mavsdk, system, vehicle: SimVehicle, connect_s: float) -> None:
        self.mavsdk = mavsdk
        self.system = system
        self.vehicle = vehicle
        self.connect_s = connect_s
        self.telemetry = TelemetryAsync(system)
        self.action = ActionAsync(system)
        self.offboard = OffboardAsync(system)
        self.param = ParamAsync(system)

    async def first(self, subscription, predicate=lambda _value: True, timeout_s: float = 10.0):
        async def wait():
            async for value in subscription:
                if predicate(value):
                    return value

        return await asyncio.wait_for(wait(), timeout_s)

    async def take_off(self, altitude_m: float = 5.0) -> None:
        await self.action.set_takeoff_altitude(altitude_m)
        await self.action.arm()
        await self.action.takeoff()
        await self.first(self.telemetry.subscribe_position(), lambda p: p.relative_altitude_m > altitude_m - 0.4)


@asynccontextmanager
async def connected(flavour: str, gimbal: bool = False, speedup: float = SPEEDUP, params: dict | None = None):
    port = free_udp_port()
    vehicle = SimVehicle(flavour=flavour, target=f"udp://127.0.0.1:{port}", gimbal=gimbal, speedup=speedup)
    for name, value in (params or {}).items():
        vehicle.set_param(name, value)
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
    vehicle.start()
    try:
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        started = time.monotonic()
        system = await mavsdk.first_autopilot(timeout_s=5.0)
        assert system is not None, "MAVSDK found no autopilot within 5 s"
        yield Client(mavsdk, system, vehicle, time.monotonic() - started)
    finally:
        mavsdk.destroy()
        vehicle.stop()


def run(coroutine):
    return asyncio.run(asyncio.wait_for(coroutine, 60.0))


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_connects_and_reports_matching_state(flavour):
    async def scenario():
        async with connected(flavour) as client:
            assert client.connect_s < 5.0
            assert await client.system.autopilot_type() is not None
            position = await client.first(client.telemetry.subscribe_position())
            truth = client.vehicle.truth()
            assert position.latitude_deg == pytest.approx(truth.lat, abs=1e-6)
            assert position.longitude_deg == pytest.approx(truth.lon, abs=1e-6)
            assert position.absolute_altitude_m == pytest.approx(truth.alt_amsl, abs=0.05)
            home = await client.first(client.telemetry.subscribe_home())
            assert (home.latitude_deg, home.longitude_deg) == pytest.approx(client.vehicle.home[:2], abs=1e-6)
            assert home.absolute_altitude_m == pytest.approx(client.vehicle.home[2], abs=0.01)
            battery = await client.first(client.telemetry.subscribe_battery())
            assert battery.remaining_percent == pytest.approx(client.vehicle.truth().battery_pct, abs=1.0)
            assert 14.0 < battery.voltage_v < 16.9
            health = await client.first(client.telemetry.subscribe_health())
            assert health.is_global_position_ok and health.is_home_position_ok and health.is_armable
            armed = await client.first(client.telemetry.subscribe_armed())
            assert armed is False

            await client.take_off(5.0)
            attitude = await client.first(client.telemetry.subscribe_attitude_euler())
            truth = client.vehicle.truth()
            assert attitude.yaw_deg == pytest.approx(truth.yaw, abs=2.0)
            assert attitude.pitch_deg == pytest.approx(truth.pitch, abs=2.0)
            assert attitude.roll_deg == pytest.approx(truth.roll, abs=2.0)

    run(scenario())


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_arm_takeoff_land(flavour):
    async def scenario():
        async with connected(flavour) as client:
            await client.take_off(4.0)
            assert client.vehicle.truth().armed
            assert await client.first(client.telemetry.subscribe_in_air(), bool)
            await client.action.land()
            await client.first(client.telemetry.subscribe_armed(), lambda armed: not armed, timeout_s=20.0)
            truth = client.vehicle.truth()
            assert truth.alt_agl == pytest.approx(0.0, abs=0.05)
            assert not truth.armed

    run(scenario())


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_offboard_position_then_velocity(flavour):
    # sped-up time shrinks the setpoint-loss margin; this test is about tracking, so widen it
    params = {"COM_OF_LOSS_T": 3.0} if flavour == "px4" else {}

    async def scenario():
        async with connected(flavour, params=params) as client:
            await client.take_off(5.0)
            await client.offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -5.0, 0.0))
            await client.offboard.start()
            await client.first(client.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD)

            await client.offboard.set_position_ned(PositionNedYaw(15.0, -10.0, -12.0, 90.0))
            local = await client.first(
                client.telemetry.subscribe_position_velocity_ned(),
                lambda pv: (
                    math.dist((pv.position.north_m, pv.position.east_m, pv.position.down_m), (15, -10, -12)) < 0.5
                ),
                timeout_s=20.0,
            )
            assert local.position.down_m == pytest.approx(-12.0, abs=0.5)
            assert client.vehicle.truth().yaw == pytest.approx(90.0, abs=2.0)

            await client.offboard.set_velocity_ned(VelocityNedYaw(2.0, 1.0, 0.0, 90.0))
            moving = await client.first(
                client.telemetry.subscribe_velocity_ned(),
                lambda v: math.dist((v.north_m_s, v.east_m_s, v.down_m_s), (2.0, 1.0, 0.0)) < 0.1,
                timeout_s=10.0,
            )
            assert moving.down_m_s == pytest.approx(0.0, abs=0.1)
            await client.offboard.stop()

    run(scenario())


def test_px4_holds_within_1_5_s_of_setpoint_loss():
    async def scenario():
        async with connected("px4", speedup=1.0) as client:
            texts = []

            async def collect():
                async for text in client.telemetry.subscribe_status_text():
                    texts.append(text.text)

            collector = asyncio.create_task(collect())
            await client.take_off(3.0)
            await client.offboard.set_velocity_ned(VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
            await client.offboard.start()
            await client.first(client.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD)
            await asyncio.sleep(0.5)
            client.vehicle.set_uplink_lost(True)
            lost_at = time.monotonic()
            await client.first(client.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, timeout_s=3.0)
            assert time.monotonic() - lost_at < 1.5
            await asyncio.sleep(0.2)
            collector.cancel()
            assert any("offboard" in text.lower() and "HOLD" in text for text in texts), texts
            assert client.vehicle.truth().mode == "HOLD"

    run(scenario())


def test_ardupilot_stops_after_guid_timeout():
    async def scenario():
        async with connected("ardupilot") as client:
            await client.take_off(3.0)
            await client.offboard.set_velocity_ned(VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
            await client.offboard.start()
            await asyncio.sleep(0.5)
            client.vehicle.set_uplink_lost(True)
            lost_sim_s = client.vehicle.truth().time_s
            await client.first(client.telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, timeout_s=5.0)
            held_sim_s = client.vehicle.truth().time_s
            # the last setpoint may precede the cut by a few 20 Hz intervals of sped-up time
            assert 2.5 <= held_sim_s - lost_sim_s <= 3.6
            assert client.vehicle.truth().mode == "LOITER"

    run(scenario())


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_params_read_set_and_list(flavour):
    name = "COM_OF_LOSS_T" if flavour == "px4" else "GUID_TIMEOUT"

    async def scenario():
        async with connected(flavour) as client:
            default = client.vehicle.params[name]
            assert await client.param.get_param_float(name) == pytest.approx(default)
            await client.param.set_param_float(name, 2.5)
            assert client.vehicle.params[name] == pytest.approx(2.5)
            assert await client.param.get_param_float(name) == pytest.approx(2.5)
            if flavour == "px4":
                await client.param.set_param_int("COM_OBL_RC_ACT", 4)
                assert client.vehicle.params["COM_OBL_RC_ACT"] == 4
                assert await client.param.get_param_int("COM_OBL_RC_ACT") == 4
            listed = await client.param.get_all_params()
            names = {p.name for p in listed.float_params} | {p.name for p in listed.int_params}
            assert set(client.vehicle.params.names()) <= names

    run(scenario())


GIMBAL_STATUS_HZ = 20.0  # the vehicle's GIMBAL_DEVICE_ATTITUDE_STATUS rate, in simulated time
PHYSICS_STEP_S = 0.02  # messages leave on 50 Hz step boundaries, so one interval may be a step longer


def _largest_step(angles: list[float]) -> float:
    return max((abs(b - a) for a, b in zip(angles, angles[1:])), default=0.0)


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_gimbal_follows_set_angles_and_roi_within_slew_limits(flavour):
    async def scenario():
        async with connected(flavour, gimbal=True) as client:
            gimbal = GimbalAsync(client.system)
            gimbals = await client.first(gimbal.subscribe_gimbal_list(), lambda g: len(g.gimbals) > 0)
            gimbal_id = gimbals.gimbals[0].gimbal_id
            await gimbal.take_control(gimbal_id, ControlMode.PRIMARY)
            status = await client.first(
                gimbal.subscribe_control_status(), lambda s: s.control_mode == ControlMode.PRIMARY
            )
            assert status.sysid_primary_control > 0
            await client.take_off(10.0)
            slew = client.vehicle.params["SIM_GMB_SLEW"]

            pitches: list[float] = []
            started = time.monotonic()
            await gimbal.set_angles(gimbal_id, 0.0, -20.0, 30.0, GimbalMode.YAW_LOCK, SendMode.ONCE)
            async for attitude in gimbal.subscribe_attitude():
                pitches.append(attitude.euler_angle_north.pitch_deg)
                if (
                    abs(attitude.euler_angle_north.pitch_deg + 20.0) < 0.5
                    and abs(attitude.euler_angle_north.yaw_deg - 30.0) < 0.5
                ):
                    break
            # -90 -> -20 is 70 degrees: at the slew rate that takes 70 / slew simulated seconds
            assert (time.monotonic() - started) * SPEEDUP >= (70.0 / slew) * 0.8, "faster than the slew rate"
            assert _largest_step(pitches) <= slew * (1.0 / GIMBAL_STATUS_HZ + PHYSICS_STEP_S) + 0.1
            truth = client.vehicle.truth()
            assert (truth.gimbal_pitch, truth.gimbal_yaw) == pytest.approx((-20.0, 30.0), abs=0.5)

            # a point 30 m east of home on the ground, seen from 10 m up above home
            lat, lon, alt = pymap3d.ned2geodetic(0.0, 30.0, 0.0, *client.vehicle.home)
            await gimbal.set_roi_location(gimbal_id, lat, lon, alt)
            expected_pitch = -math.degrees(math.atan2(10.0, 30.0))
            attitude = await client.first(
                gimbal.subscribe_attitude(),
                lambda a: (
                    abs(a.euler_angle_north.yaw_deg - 90.0) < 1.0
                    and abs(a.euler_angle_north.pitch_deg - expected_pitch) < 1.0
                ),
                timeout_s=10.0,
            )
            assert attitude.euler_angle_north.pitch_deg == pytest.approx(expected_pitch, abs=1.0)

            # STREAM mode goes out as GIMBAL_MANAGER_SET_ATTITUDE; yaw follow is relative to the nose
            await gimbal.set_angles(gimbal_id, 0.0, -45.0, -30.0, GimbalMode.YAW_FOLLOW, SendMode.STREAM)
            await client.first(
                gimbal.subscribe_attitude(),
                lambda a: (
                    abs(a.euler_angle_forward.pitch_deg + 45.0) < 0.5
                    and abs(a.euler_angle_forward.yaw_deg + 30.0) < 0.5
                ),
                timeout_s=10.0,
            )
            truth = client.vehicle.truth()
            assert truth.gimbal_yaw == pytest.approx(truth.yaw - 30.0, abs=1.0)

    run(scenario())
