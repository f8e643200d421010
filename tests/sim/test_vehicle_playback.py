"""The simulated vehicle flying a recorded trajectory: stepped by hand, and through real MAVSDK 4.x.

The recording is a straight 10 m/s line on heading 340 degrees, climbing at
1 m/s, then a banked 36 deg/s turn through north to heading 88, then straight
again: sampled every 0.25 s, so the vehicle interpolates between samples, and
its yaw crosses 0/360.
"""

from __future__ import annotations

import asyncio
import json
import math
import socket
import statistics
import threading
from contextlib import asynccontextmanager
from dataclasses import replace

import numpy as np
import pymap3d
import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.gimbal import ControlMode, GimbalAsync, GimbalMode, SendMode
from mavsdk.asyncio.plugins.offboard import VelocityNedYaw
from mavsdk.asyncio.plugins.telemetry import FlightMode
from pymavlink.dialects.v20 import common as mavlink

from autonomy.cli import main
from sim.vehicle import Playback, PlaybackSample, SimVehicle
from sim.vehicle.flavours import Behaviour, flavour_spec
from sim.vehicle.gimbal import AngleTarget
from sim.vehicle.physics import Guidance, wrap_deg
from tests.sim.test_vehicle_mavsdk import Client, free_udp_port

HOME = (-0.35, 36.95, 1790.0)
SPEED_MPS = 10.0
CLIMB_MPS = 1.0
START_ALT_M = 40.0
TURN_START_S, TURN_S, TURN_RATE_DPS = 4.0, 3.0, 36.0
BANK_DEG = 20.0
SAMPLE_S = 0.25
SPEEDUP = 2.0

# Tolerances of what MAVSDK reports against the playback. Position: GLOBAL_POSITION_INT truncates lat/lon to
# 1e-7 degrees (at most 1.1 cm on each axis) and the playback is searched on a 1 ms grid (1 cm at 10 m/s).
# Attitude: ATTITUDE_QUATERNION is float32 (1e-5 degrees); the grid moves yaw 0.036 degrees in the turn.
# Velocity: GLOBAL_POSITION_INT truncates to 1 cm/s; the grid turns it 0.6 cm/s.
POSITION_TOL_M = 0.05
ATTITUDE_TOL_DEG = 0.05
VELOCITY_TOL_MPS = 0.03
GRID_S = 0.001
# Streams go at 20 Hz of simulated time (0.05 s); the rest is scheduling on a loaded machine.
MEDIAN_LAG_S = 0.2
SEARCH_WINDOW_S = 2.0


def yaw_at(time_s: float) -> float:
    turned = min(max(time_s - TURN_START_S, 0.0), TURN_S) * TURN_RATE_DPS
    return 340.0 + turned


def line_and_turn(duration_s: float = 30.0, start_alt_m: float = START_ALT_M, climb_mps: float = CLIMB_MPS) -> Playback:
    """The recording, integrated on a fine step and sampled every SAMPLE_S."""
    samples, north, east, dt = [], 0.0, 0.0, 0.005
    steps_per_sample = round(SAMPLE_S / dt)
    for step in range(round(duration_s / dt) + 1):
        time_s = step * dt
        yaw = math.radians(yaw_at(time_s))
        if step % steps_per_sample == 0:
            up = start_alt_m + climb_mps * time_s
            lat, lon, alt = pymap3d.ned2geodetic(north, east, -up, *HOME)
            turning = TURN_START_S < time_s < TURN_START_S + TURN_S
            samples.append(
                PlaybackSample(
                    time_s=time_s,
                    lat_deg=float(lat),
                    lon_deg=float(lon),
                    alt_amsl_m=float(alt),
                    alt_rel_m=up,
                    vel_ned_mps=(SPEED_MPS * math.cos(yaw), SPEED_MPS * math.sin(yaw), -climb_mps),
                    roll_deg=BANK_DEG if turning else 0.0,
                    pitch_deg=-6.0,
                    yaw_deg=wrap_deg(math.degrees(yaw)),
                )
            )
        mid_yaw = math.radians(yaw_at(time_s + dt / 2))
        north += SPEED_MPS * math.cos(mid_yaw) * dt
        east += SPEED_MPS * math.sin(mid_yaw) * dt
    return Playback(samples)


class Reference:
    """The playback on a fine grid of recording time, to find the times a reported value matches."""

    def __init__(self, playback: Playback, home: tuple[float, float, float]) -> None:
        self.times = np.arange(playback.start_s, playback.end_s + GRID_S, GRID_S)
        poses = [playback.at(t) for t in self.times]
        lat, lon, alt = (np.array([getattr(p, name) for p in poses]) for name in ("lat_deg", "lon_deg", "alt_amsl_m"))
        self.ned = np.column_stack(pymap3d.geodetic2ned(lat, lon, alt, *home))
        self.alt_rel = np.array([p.alt_rel_m for p in poses])
        self.attitude = np.array([(p.roll_deg, p.pitch_deg, p.yaw_deg) for p in poses])
        self.velocity = np.array([p.vel_ned_mps for p in poses])
        self.home = home

    def latest_match(self, errors: np.ndarray, tolerance: float, received_s: float) -> float | None:
        """The latest grid time up to ``received_s`` where the error is within tolerance.

        10 grid steps of slack after it: the position tolerance spans 5 ms of travel at 10 m/s.
        """
        window = (self.times >= received_s - SEARCH_WINDOW_S) & (self.times <= received_s + 10 * GRID_S)
        hits = np.flatnonzero(window & (errors <= tolerance))
        return float(self.times[hits[-1]]) if hits.size else None

    def position_errors(self, lat: float, lon: float, alt_amsl: float) -> np.ndarray:
        ned = np.array(pymap3d.geodetic2ned(lat, lon, alt_amsl, *self.home))
        return np.linalg.norm(self.ned - ned, axis=1)

    def attitude_errors(self, roll: float, pitch: float, yaw: float) -> np.ndarray:
        difference = (self.attitude - np.array([roll, pitch, yaw]) + 180.0) % 360.0 - 180.0
        return np.abs(difference).max(axis=1)

    def velocity_errors(self, north: float, east: float, down: float) -> np.ndarray:
        return np.abs(self.velocity - np.array([north, east, down])).max(axis=1)


def test_playback_interpolates_the_short_way_round_and_holds_its_ends():
    a = PlaybackSample(10.0, 1.0, 179.9998, 100.0, 20.0, (2.0, 0.0, -1.0), 10.0, -4.0, 350.0)
    b = PlaybackSample(12.0, 1.002, -179.9998, 104.0, 24.0, (0.0, 2.0, 1.0), -10.0, 4.0, 10.0)
    playback = Playback([a, b])
    middle = playback.at(11.0)
    assert middle.time_s == 11.0
    assert (middle.lat_deg, middle.alt_amsl_m, middle.alt_rel_m) == pytest.approx((1.001, 102.0, 22.0))
    assert abs(wrap_deg(middle.lon_deg - 180.0)) < 1e-9  # across the antimeridian, not around the world
    assert middle.vel_ned_mps == pytest.approx((1.0, 1.0, 0.0))
    assert (middle.roll_deg, middle.pitch_deg) == pytest.approx((0.0, 0.0))
    assert middle.yaw_deg == pytest.approx(0.0, abs=1e-9)  # 350 -> 10 passes north
    assert playback.at(11.5).yaw_deg == pytest.approx(5.0)
    before, after = playback.at(3.0), playback.at(99.0)
    assert (before.time_s, before.lat_deg, before.alt_rel_m, before.yaw_deg) == (3.0, 1.0, 20.0, -10.0)
    assert (after.time_s, after.lat_deg, after.alt_rel_m, after.yaw_deg) == (99.0, 1.002, 24.0, 10.0)
    assert playback.home == pytest.approx((1.0, 179.9998, 80.0))


@pytest.mark.parametrize(
    "samples, message",
    [
        ([], "at least one sample"),
        (
            [
                PlaybackSample(1.0, 0, 0, 10, 0, (0, 0, 0), 0, 0, 0),
                PlaybackSample(1.0, 0, 0, 10, 0, (0, 0, 0), 0, 0, 0),
            ],
            "sample 1: time_s 1.0 is not after",
        ),
        ([PlaybackSample(0.0, 0, 0, math.nan, 0, (0, 0, 0), 0, 0, 0)], "sample 0: alt_amsl_m must be finite"),
        ([PlaybackSample(0.0, 0, 0, 10, 0, (0, 0), 0, 0, 0)], "sample 0: vel_ned_mps must be finite"),
        ([PlaybackSample(0.0, 91.0, 0, 10, 0, (0, 0, 0), 0, 0, 0)], "sample 0: lat_deg, lon_deg 91.0, 0 out of range"),
    ],
)
def test_playback_rejects_bad_samples_naming_them(samples, message):
    with pytest.raises(ValueError, match=message):
        Playback(samples)


def test_vehicle_needs_a_playback_for_a_start_and_takes_home_from_it():
    with pytest.raises(ValueError, match="playback_start_s needs a playback"):
        SimVehicle(target=f"udp://127.0.0.1:{free_udp_port()}", playback_start_s=3.0)
    with pytest.raises(ValueError, match="a playback sets home"):
        SimVehicle(target=f"udp://127.0.0.1:{free_udp_port()}", home=HOME, playback=line_and_turn(5.0))


def stepped(vehicle: SimVehicle, seconds: float) -> None:
    for _ in range(round(seconds / vehicle.step_s)):
        vehicle.step()


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_stepped_vehicle_reports_the_playback_whatever_it_is_commanded(flavour):
    playback = line_and_turn(12.0)
    vehicle = SimVehicle(
        flavour=flavour, target=f"udp://127.0.0.1:{free_udp_port()}", playback=playback, playback_start_s=2.0
    )
    fc = vehicle.controller
    try:
        assert vehicle.home == pytest.approx(HOME, abs=1e-9)
        truth = vehicle.truth()
        assert (truth.armed, truth.mode) == (True, fc.spec.hold_mode)  # it starts in flight
        assert fc.arm() == mavlink.MAV_RESULT_ACCEPTED
        assert fc.disarm() == mavlink.MAV_RESULT_DENIED  # not landed
        assert fc.set_mode(fc.spec.mode_by_name(fc.spec.offboard_mode)) == (
            mavlink.MAV_RESULT_TEMPORARILY_REJECTED if flavour == "px4" else mavlink.MAV_RESULT_ACCEPTED
        )

        def check(expected_mode: str) -> None:
            truth = vehicle.truth()
            expected = playback.at(vehicle.playback_start_s + truth.time_s)
            assert (truth.lat, truth.lon) == pytest.approx((expected.lat_deg, expected.lon_deg), abs=1e-9)
            assert truth.alt_amsl == pytest.approx(expected.alt_amsl_m, abs=1e-3)
            assert truth.alt_agl == pytest.approx(expected.alt_rel_m, abs=1e-9)
            assert truth.vel_ned == pytest.approx(expected.vel_ned_mps, abs=1e-9)
            assert (truth.roll, truth.pitch, truth.yaw) == pytest.approx(
                (expected.roll_deg, expected.pitch_deg, expected.yaw_deg), abs=1e-9
            )
            assert (truth.armed, truth.mode) == (True, expected_mode)

        # setpoints that would throw a physics vehicle 8 m/s east and 5 m/s down, through the turn
        for _ in range(40):
            fc.offboard_setpoint(Guidance(velocity_ned=(0.0, 8.0, 5.0), yaw_deg=180.0))
            if fc.mode.name != fc.spec.offboard_mode:
                assert fc.set_mode(fc.spec.mode_by_name(fc.spec.offboard_mode)) == mavlink.MAV_RESULT_ACCEPTED
            stepped(vehicle, 0.1)
            check(fc.spec.offboard_mode)
        assert vehicle.truth().time_s == pytest.approx(4.0)

        # the setpoints stop: the autopilot's own offboard-loss failsafe still holds
        timeout_s = vehicle.params[fc.spec.offboard_loss_timeout_param]
        stepped(vehicle, timeout_s + 0.1)
        check(fc.spec.hold_mode)
        assert any(text.text.startswith("Failsafe: Offboard lost") for text in fc.announcements)
        assert fc.land() == mavlink.MAV_RESULT_ACCEPTED
        stepped(vehicle, 1.0)
        check("LAND")  # the recording flies on: LAND is reported, the vehicle does not descend
    finally:
        vehicle.stop()


def test_a_recorded_gimbal_is_reported_whatever_the_gimbal_is_told():
    # The camera slews from 30 to 60 degrees down and turns to 100 degrees from north over the recording.
    samples = [
        replace(sample, gimbal_pitch_deg=-30.0 - 3.0 * sample.time_s, gimbal_yaw_deg=100.0)
        for sample in line_and_turn(10.0).samples
    ]
    playback = Playback(samples)
    vehicle = SimVehicle(target=f"udp://127.0.0.1:{free_udp_port()}", playback=playback, playback_start_s=0.0)
    try:
        vehicle.controller.gimbal.target = AngleTarget(-90.0, 0.0, yaw_in_earth_frame=False)  # the app's command
        for _ in range(20):
            stepped(vehicle, 0.25)
            truth = vehicle.truth()
            expected = playback.at(truth.time_s)
            assert truth.gimbal_pitch == pytest.approx(expected.gimbal_pitch_deg, abs=1e-6)
            assert wrap_deg(truth.gimbal_yaw - 100.0) == pytest.approx(0.0, abs=1e-6)
    finally:
        vehicle.stop()


def test_recorded_takeoff_arms_and_landing_in_land_mode_disarms():
    up = line_and_turn(6.0, start_alt_m=0.0, climb_mps=2.0).samples
    top_s = up[-1].time_s
    # then back down the same way, reaching the ground at 2 * top_s + 1
    down = [replace(s, time_s=2 * top_s + 1.0 - s.time_s) for s in reversed(up)]
    playback = Playback([*up, *down])
    vehicle = SimVehicle(target=f"udp://127.0.0.1:{free_udp_port()}", playback=playback)
    fc = vehicle.controller
    try:
        assert vehicle.home == pytest.approx(HOME, abs=1e-9)
        assert not vehicle.truth().armed
        stepped(vehicle, 0.4)  # 0.8 m up: still on the ground
        assert not vehicle.truth().armed
        stepped(vehicle, 0.2)
        truth = vehicle.truth()
        assert truth.alt_agl > 1.0 and truth.armed and truth.mode == "HOLD"
        assert fc.land() == mavlink.MAV_RESULT_ACCEPTED
        stepped(vehicle, playback.end_s - truth.time_s - 0.8)
        truth = vehicle.truth()
        assert truth.alt_agl == pytest.approx(1.6) and truth.armed and truth.mode == "LAND"
        stepped(vehicle, 1.0)
        truth = vehicle.truth()
        assert truth.alt_agl == pytest.approx(0.0, abs=1e-9)
        assert (truth.armed, truth.mode) == (False, "HOLD")
    finally:
        vehicle.stop()


@asynccontextmanager
async def connected_to_playback(flavour: str, playback: Playback, gimbal: bool = False, **kwargs):
    port = free_udp_port()
    vehicle = SimVehicle(
        flavour=flavour, target=f"udp://127.0.0.1:{port}", gimbal=gimbal, speedup=SPEEDUP, playback=playback, **kwargs
    )
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
    vehicle.start()
    try:
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await mavsdk.first_autopilot(timeout_s=5.0)
        assert system is not None, "MAVSDK found no autopilot within 5 s"
        yield Client(mavsdk, system, vehicle, 0.0)
    finally:
        mavsdk.destroy()
        vehicle.stop()


class PoseRecorder:
    """What MAVSDK reports, each with the vehicle's simulated time when it arrived."""

    def __init__(self, client: Client) -> None:
        self.client = client
        self.positions: list[tuple[float, object]] = []
        self.attitudes: list[tuple[float, object]] = []
        self.velocities: list[tuple[float, object]] = []
        self._tasks: list[asyncio.Task] = []

    def start(self) -> "PoseRecorder":
        telemetry = self.client.telemetry
        for subscription, into in (
            (telemetry.subscribe_position(), self.positions),
            (telemetry.subscribe_attitude_euler(), self.attitudes),
            (telemetry.subscribe_velocity_ned(), self.velocities),
        ):
            self._tasks.append(asyncio.create_task(self._collect(subscription, into)))
        return self

    async def _collect(self, subscription, into: list) -> None:
        async for value in subscription:
            into.append((self.client.vehicle.truth().time_s, value))

    def stop(self) -> None:
        for task in self._tasks:
            task.cancel()

    def check(self, reference: Reference, start_s: float) -> dict[str, float]:
        """Every value matches the playback at a time just before it arrived; the median lag of each stream."""
        lags: dict[str, float] = {}
        for name, values, errors, tolerance in (
            (
                "position",
                self.positions,
                lambda p: reference.position_errors(p.latitude_deg, p.longitude_deg, p.absolute_altitude_m),
                POSITION_TOL_M,
            ),
            (
                "attitude",
                self.attitudes,
                lambda a: reference.attitude_errors(a.roll_deg, a.pitch_deg, a.yaw_deg),
                ATTITUDE_TOL_DEG,
            ),
            (
                "velocity",
                self.velocities,
                lambda v: reference.velocity_errors(v.north_m_s, v.east_m_s, v.down_m_s),
                VELOCITY_TOL_MPS,
            ),
        ):
            assert len(values) >= 20, f"too few {name} reports: {len(values)}"
            stream_lags = []
            for received_s, value in values:
                matched = reference.latest_match(errors(value), tolerance, start_s + received_s)
                assert matched is not None, (
                    f"{name} {value} at {received_s:.3f} s matches no playback pose of the {SEARCH_WINDOW_S} s before"
                )
                stream_lags.append(start_s + received_s - matched)
                if name == "position":
                    index = round((matched - reference.times[0]) / GRID_S)
                    assert value.relative_altitude_m == pytest.approx(reference.alt_rel[index], abs=0.02)
            lags[name] = statistics.median(stream_lags)
            assert lags[name] < MEDIAN_LAG_S, f"{name} lags the vehicle's time by {lags[name]:.3f} s"
        return lags


def run(coroutine):
    return asyncio.run(asyncio.wait_for(coroutine, 60.0))


def test_mavsdk_reports_the_playback_pose_home_and_flight_state():
    playback = line_and_turn()
    start_s = 2.0
    reference = Reference(playback, playback.home)

    async def scenario():
        async with connected_to_playback("px4", playback, playback_start_s=start_s) as client:
            home = await client.first(client.telemetry.subscribe_home())
            assert (home.latitude_deg, home.longitude_deg) == pytest.approx(HOME[:2], abs=1.5e-7)  # 1e-7 truncation
            assert home.absolute_altitude_m == pytest.approx(HOME[2], abs=0.01)
            assert await client.first(client.telemetry.subscribe_armed()) is True
            assert await client.first(client.telemetry.subscribe_in_air()) is True
            assert await client.first(client.telemetry.subscribe_flight_mode()) == FlightMode.HOLD
            recorder = PoseRecorder(client).start()
            # through the turn (recording time 4..7 s) and out of it
            while client.vehicle.truth().time_s + start_s < TURN_START_S + TURN_S + 1.0:
                await asyncio.sleep(0.1)
            recorder.stop()
            return recorder.check(reference, start_s)

    lags = run(scenario())
    print(f"median lag of MAVSDK's reports behind the vehicle's time: {lags}")


def distinct(values: list) -> list:
    """Consecutive repeats dropped: MAVSDK resends the last setpoint and retries unanswered commands."""
    return [v for i, v in enumerate(values) if i == 0 or v != values[i - 1]]


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_commands_are_recorded_in_order_and_move_nothing(flavour):
    playback = line_and_turn()
    reference = Reference(playback, playback.home)
    sent = [VelocityNedYaw(float(k), 8.0, 5.0, 180.0) for k in range(5)]

    async def scenario():
        async with connected_to_playback(flavour, playback, gimbal=True) as client:
            recorder = PoseRecorder(client).start()
            modes = client.telemetry.subscribe_flight_mode
            await client.action.arm()
            gimbal = GimbalAsync(client.system)
            gimbals = await client.first(gimbal.subscribe_gimbal_list(), lambda g: len(g.gimbals) > 0)
            gimbal_id = gimbals.gimbals[0].gimbal_id
            await gimbal.take_control(gimbal_id, ControlMode.PRIMARY)
            await gimbal.set_angles(gimbal_id, 0.0, -30.0, 45.0, GimbalMode.YAW_LOCK, SendMode.ONCE)
            attitude = await client.first(
                gimbal.subscribe_attitude(),
                lambda a: (
                    abs(a.euler_angle_north.pitch_deg + 30.0) < 0.5
                    and abs(wrap_deg(a.euler_angle_north.yaw_deg - 45.0)) < 0.5
                ),
            )
            assert attitude.euler_angle_north.pitch_deg == pytest.approx(-30.0, abs=0.5)

            await client.offboard.set_velocity_ned(sent[0])
            await client.offboard.start()
            await client.first(modes(), lambda m: m == FlightMode.OFFBOARD)
            for setpoint in sent[1:]:
                await client.offboard.set_velocity_ned(setpoint)
                await asyncio.sleep(0.15)
            await gimbal.set_angles(gimbal_id, 0.0, -60.0, 10.0, GimbalMode.YAW_FOLLOW, SendMode.STREAM)
            await asyncio.sleep(0.3)
            await client.offboard.stop()
            await client.action.hold()
            await client.first(modes(), lambda m: m == FlightMode.HOLD)
            await client.action.return_to_launch()
            await client.first(modes(), lambda m: m == FlightMode.RETURN_TO_LAUNCH)
            await client.action.land()
            await client.first(modes(), lambda m: m == FlightMode.LAND)
            recorder.stop()
            recorder.check(reference, client.vehicle.playback_start_s)
            return client.vehicle.received_commands(), client.vehicle.truth()

    received, truth = run(scenario())
    times = [c.time_s for c in received]
    assert times == sorted(times) and times[-1] <= truth.time_s

    setpoints = [c.message for c in received if c.kind == "setpoint"]
    assert all(m.get_type() == "SET_POSITION_TARGET_LOCAL_NED" for m in setpoints)
    heard = distinct([(m.vx, m.vy, m.vz, round(math.degrees(m.yaw), 3)) for m in setpoints])
    expected = [(s.north_m_s, s.east_m_s, s.down_m_s, s.yaw_deg) for s in sent]
    # offboard.stop() sends nothing after the last setpoint; all of them, in order, as sent
    assert heard == expected

    gimbal = [c.message for c in received if c.kind == "gimbal"]
    configure = [
        m for m in gimbal if m.get_type() == "COMMAND_LONG" and m.command == mavlink.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE
    ]
    pitchyaw = [
        m for m in gimbal if m.get_type() == "COMMAND_LONG" and m.command == mavlink.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW
    ]
    streamed = [m for m in gimbal if m.get_type() == "GIMBAL_MANAGER_SET_ATTITUDE"]
    assert configure and pitchyaw and streamed
    assert {(m.param1, m.param2) for m in pitchyaw} == {(-30.0, 45.0)}
    assert gimbal.index(configure[0]) < gimbal.index(pitchyaw[0]) < gimbal.index(streamed[0])  # in the order sent

    spec = flavour_spec(flavour)
    requested = distinct([requested_mode(spec, c.message) for c in received if c.kind == "mode"])
    # offboard.stop() and action.hold() each ask for a hold mode (MAVSDK asks ArduPilot for BRAKE or LOITER)
    assert requested[:2] == ["ARM", spec.offboard_mode] and requested[-2:] == ["RTL", "LAND"], requested
    holds = requested[2:-2]
    assert holds and all(spec.mode_by_name(name).behaviour is Behaviour.HOLD for name in holds), requested
    print(
        f"{flavour}: {len(setpoints)} setpoints received for {len(sent)} sent, {len(gimbal)} gimbal commands, "
        f"mode requests {requested}"
    )


def requested_mode(spec, message) -> str:
    """The mode a mode command asks for, as the autopilot reads it; "ARM" / "DISARM" for arming."""
    if message.get_type() == "SET_MODE":
        return spec.mode_by_custom(message.custom_mode).name
    if message.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
        return "ARM" if message.param1 == 1.0 else "DISARM"
    if message.command == mavlink.MAV_CMD_DO_SET_MODE:
        mode = (
            spec.mode_from_px4_parts(int(message.param2), int(message.param3))
            if spec.params_bytewise
            else spec.mode_by_custom(int(message.param2))
        )
        return mode.name
    return {
        mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: "RTL",
        mavlink.MAV_CMD_NAV_LAND: "LAND",
        mavlink.MAV_CMD_NAV_TAKEOFF: "TAKEOFF",
    }[message.command]


def write_scene_telemetry(playback: Playback, path) -> None:
    """The playback as a rendered scene's telemetry.jsonl (the renderer writes yaw in 0..360)."""
    with open(path, "w") as out:
        for s in playback.samples:
            out.write(
                json.dumps(
                    {
                        "time_s": s.time_s,
                        "lat": s.lat_deg,
                        "lon": s.lon_deg,
                        "alt_amsl_m": s.alt_amsl_m,
                        "alt_rel_m": s.alt_rel_m,
                        "roll_deg": s.roll_deg,
                        "pitch_deg": s.pitch_deg,
                        "yaw_deg": s.yaw_deg % 360.0,
                        "gimbal_pitch_deg": -45.0,
                        "gimbal_yaw_deg": 0.0,
                    }
                )
                + "\n"
            )


def test_cli_vehicle_flies_a_scene_telemetry_playback(tmp_path, capsys):
    playback = line_and_turn(10.0)
    write_scene_telemetry(playback, tmp_path / "telemetry.jsonl")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as station:
        station.bind(("127.0.0.1", 0))
        station.settimeout(3.0)
        port = station.getsockname()[1]
        argv = [
            "sim",
            "vehicle",
            "--target",
            f"udp://127.0.0.1:{port}",
            "--playback",
            str(tmp_path),
            "--speedup",
            "4",
            "--duration",
            "1.5",
        ]
        result: list[int] = []
        runner = threading.Thread(target=lambda: result.append(main(argv)))
        runner.start()
        parser = mavlink.MAVLink(None)
        positions, heartbeat, home = [], None, None
        while len(positions) < 40 or heartbeat is None or home is None:
            for message in parser.parse_buffer(station.recv(65535)) or []:
                kind = message.get_type()
                if kind == "GLOBAL_POSITION_INT":
                    positions.append(message)
                elif kind == "HEARTBEAT" and message.get_srcComponent() == 1:
                    heartbeat = message
                elif kind == "HOME_POSITION":
                    home = message
        runner.join(timeout=10.0)
    assert result == [0]
    assert f"flying {len(playback)} recorded poses (10.0 s)" in capsys.readouterr().out
    assert heartbeat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert (home.latitude / 1e7, home.longitude / 1e7, home.altitude / 1e3) == pytest.approx(HOME, abs=2e-7)
    errors = []
    for position in positions:
        expected = playback.at(position.time_boot_ms / 1000.0)  # the scene's clock starts at 0
        north, east, down = pymap3d.geodetic2ned(
            position.lat / 1e7,
            position.lon / 1e7,
            position.alt / 1e3,
            expected.lat_deg,
            expected.lon_deg,
            expected.alt_amsl_m,
        )
        errors.append(math.hypot(north, east, down))
        assert position.relative_alt / 1e3 == pytest.approx(expected.alt_rel_m, abs=0.002)
    # 1e-7 degree truncation, and time_boot_ms is truncated to 1 ms (1 cm at 10 m/s)
    assert max(errors) < 0.03, max(errors)
    print(f"largest position error over {len(positions)} GLOBAL_POSITION_INT: {max(errors):.4f} m")


@pytest.mark.parametrize(
    "extra, named",
    [
        (["--playback", "synthetic:lat=0.1,lon=36.9,alt=50,heading=0,pitch=-45"], "a recording is needed"),
        (["--playback", "/nonexistent/flight.tlog"], "no such file"),
        (["--playback", "SCENE", "--home=-1.5,35.2,1650"], "--home and --playback exclude each other"),
    ],
)
def test_cli_vehicle_playback_errors_are_one_line(extra, named, tmp_path, capsys):
    write_scene_telemetry(line_and_turn(2.0), tmp_path / "telemetry.jsonl")
    argv = ["sim", "vehicle", "--duration", "0.1"] + [str(tmp_path) if word == "SCENE" else word for word in extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("wildlive: error:") and named in err and err.count("\n") == 1, err
