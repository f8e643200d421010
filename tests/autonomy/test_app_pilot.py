"""Pilot authority in closed loop: a mode change the app did not ask for, with the link healthy, is the pilot's.

A second MAVLink client on loopback plays the ground station: it commands the
simulated PX4 into HOLD with MAV_CMD_DO_SET_MODE, as QGroundControl does, while
the app flies the mission through real MAVSDK.
"""

from __future__ import annotations

import asyncio
import socket

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autonomy.cli.demo_cmd import ClosedLoop
from tests.autonomy.fault_harness import cruising, low_config, low_profile
from tests.autonomy.test_app_closed_loop import FAST_CLIMB, events, until

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER
PX4_AUTO, PX4_AUTO_LOITER = 4, 3  # PX4's HOLD is main mode AUTO, sub mode LOITER
HOLD_WATCH_S = 30.0


class GroundStation:
    """A MAVLink 2 client of its own (system 255) that sends commands straight to the vehicle's UDP port."""

    def __init__(self, vehicle_port: int) -> None:
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.bind(("127.0.0.1", 0))
        self._address = ("127.0.0.1", vehicle_port)
        self._mav = mavlink.MAVLink(None, srcSystem=GCS_SYSTEM_ID, srcComponent=GCS_COMPONENT_ID)

    def command_hold(self) -> None:
        self._send(
            mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
            )
        )
        self._send(
            mavlink.MAVLink_command_long_message(
                1,
                1,
                mavlink.MAV_CMD_DO_SET_MODE,
                0,
                mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                PX4_AUTO,
                PX4_AUTO_LOITER,
                0,
                0,
                0,
                0,
            )
        )

    def _send(self, message: mavlink.MAVLink_message) -> None:
        self._socket.sendto(message.pack(self._mav), self._address)

    def close(self) -> None:
        self._socket.close()


def gcs_hold_loop(tmp_path, resume_after_pilot_hold: bool = False) -> ClosedLoop:
    config = low_config()
    config = config.model_copy(
        update={"app": config.app.model_copy(update={"resume_after_pilot_hold": resume_after_pilot_hold})}
    )
    return ClosedLoop(tmp_path, config=config, profile=low_profile(follow_s=120.0), vehicle_params=FAST_CLIMB)


async def gcs_commands_hold(loop: ClosedLoop) -> float:
    """Wait until the app cruises in offboard, command HOLD from the ground station; the app-clock time of HOLD."""
    await until(lambda: cruising(loop), timeout_s=40.0)
    gcs = GroundStation(loop.vehicle.local_port)
    try:
        gcs.command_hold()
        await until(lambda: loop.vehicle.truth().mode == "HOLD", timeout_s=3.0)
    finally:
        gcs.close()
    return loop.clock()


@pytest.mark.timeout(150)
def test_a_hold_commanded_by_the_ground_station_is_never_overridden(tmp_path):
    loop = gcs_hold_loop(tmp_path)
    seen: dict[str, float] = {}

    async def script(loop: ClosedLoop) -> None:
        held_at = await gcs_commands_hold(loop)
        seen["held_at"] = held_at
        while loop.clock() - held_at < HOLD_WATCH_S:
            mode = loop.vehicle.truth().mode
            if mode != "HOLD":
                seen["left_hold_after_s"] = loop.clock() - held_at
                seen["left_to"] = mode
                break
            await asyncio.sleep(0.05)
        loop.app.request_stop("test complete")

    summary = loop.run(time_limit_s=100.0, during=script)
    print(f"external HOLD overridden after: {seen.get('left_hold_after_s', 'never')} s (watched {HOLD_WATCH_S:.0f} s)")
    assert "left_hold_after_s" not in seen, (
        f"the app left the pilot's HOLD for {seen['left_to']} after {seen['left_hold_after_s']:.2f} s"
    )
    assert summary["stop_reason"] == "test complete"
    forced = [e for e in events(tmp_path) if e["kind"] == "forced"]
    assert forced and forced[0]["mode"] == "HOLD" and forced[0]["time_s"] >= seen["held_at"] - 1.0
    assert not any(e["kind"] in ("link_lost", "link_restored") for e in events(tmp_path)), (
        "a pilot's HOLD with the link healthy is not a link loss"
    )
    shutdown = next(e for e in events(tmp_path) if e["kind"] == "shutdown")
    assert not shutdown["offboard_was_active"], "the app took offboard back"


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_resume_after_pilot_hold_takes_offboard_back_when_configured(tmp_path):
    loop = gcs_hold_loop(tmp_path, resume_after_pilot_hold=True)
    seen: dict[str, float] = {}

    async def script(loop: ClosedLoop) -> None:
        held_at = await gcs_commands_hold(loop)
        await until(lambda: loop.vehicle.truth().mode == "OFFBOARD", timeout_s=10.0)
        seen["resumed_after_s"] = loop.clock() - held_at
        loop.app.request_stop("test complete")

    summary = loop.run(time_limit_s=80.0, during=script)
    assert summary["stop_reason"] == "test complete"
    retry_s = loop.config.failsafe.resume_retry_s
    assert seen["resumed_after_s"] >= retry_s - 0.5, "offboard was taken back before the retry pause"
    forced = [e for e in events(tmp_path) if e["kind"] == "forced"]
    assert forced and forced[0]["mode"] == "HOLD" and "resum" in forced[0]["action"]
