"""The app flies a MAVLink-signing autopilot with the key, and the autopilot still refuses unsigned commands.

The closed loop runs with ``security.signing`` on: the simulated PX4 signs with
the key and drops anything unsigned; the app reaches it through its signing
relay (MAVSDK cannot sign). While the app flies it, a bare pymavlink sender
without the key tries to force-disarm the vehicle.
"""

from __future__ import annotations

import asyncio
import os
import socket

from pymavlink.dialects.v20 import common as mavlink

from autonomy.cli.demo_cmd import ClosedLoop
from autonomy.security import write_signing_key
from sim.vehicle.protocol import SYSTEM_ID, AUTOPILOT_COMPONENT_ID
from tests.autonomy.fault_harness import low_config, low_profile
from tests.autonomy.test_app_closed_loop import FAST_CLIMB, airborne_in_offboard, events, until

FORCE_DISARM = 21196.0  # MAV_CMD_COMPONENT_ARM_DISARM param2: disarm even in flight


def unsigned_force_disarm(port: int) -> None:
    """What an intruder on the radio link would send: a valid, unsigned, in-flight disarm."""
    encoder = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    command = mavlink.MAVLink_command_long_message(
        SYSTEM_ID, AUTOPILOT_COMPONENT_ID, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, FORCE_DISARM, 0, 0, 0, 0, 0
    )
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as intruder:
        for _ in range(3):
            intruder.sendto(command.pack(encoder), ("127.0.0.1", port))


def test_app_flies_a_signing_vehicle_which_rejects_unsigned_commands(tmp_path):
    key_file = write_signing_key(tmp_path / "mavlink.key", os.urandom(32))
    config = low_config()
    config = config.model_copy(
        update={
            "security": config.security.model_copy(update={"signing": True, "key_file": str(key_file)}),
            "gcs": config.gcs.model_copy(update={"counts_interval_s": 1.0}),
        }
    )
    loop = ClosedLoop(tmp_path / "run", config=config, profile=low_profile(), vehicle_params=FAST_CLIMB)
    seen: dict[str, object] = {}

    async def intrude(loop: ClosedLoop) -> None:
        vehicle = loop.vehicle
        await until(lambda: airborne_in_offboard(loop, agl_m=3.0), timeout_s=30.0)
        seen["rejected_before"] = vehicle.rejected_unsigned
        seen["setpoints"] = len(vehicle.heard("SET_POSITION_TARGET_LOCAL_NED"))
        unsigned_force_disarm(vehicle.local_port)
        await until(lambda: vehicle.rejected_unsigned >= seen["rejected_before"] + 3, timeout_s=3.0)
        await asyncio.sleep(0.5)
        seen["truth"] = vehicle.truth()
        seen["texts"] = [m.text for m in vehicle.heard("STATUSTEXT")]
        loop.app.request_stop("test complete")

    summary = loop.run(time_limit_s=60.0, during=intrude)
    assert summary["stop_reason"] == "test complete"
    assert seen["rejected_before"] == 0, "the vehicle dropped app messages the relay should have signed"
    assert seen["setpoints"] > 0, "no signed offboard setpoint reached the vehicle"
    truth = seen["truth"]
    assert truth.armed and truth.mode == "OFFBOARD", "an unsigned disarm was obeyed"
    # the app's own GCS messages (counts) are signed by the relay, or the vehicle would have dropped them
    assert any(text.startswith("WL no animals confirmed") or text.startswith("WL zebra") for text in seen["texts"])
    started = next(e for e in events(tmp_path / "run") if e["kind"] == "mode_change" and e.get("to") == "started")
    assert started["signed"] is True
