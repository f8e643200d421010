"""``wildlive replay --vehicle sim``: a rendered scene, the simulated vehicle flying its telemetry.

The scene is rendered here; the replay runs through the CLI in a subprocess, with
the app connected to the simulated vehicle over real MAVSDK on loopback. What the
vehicle received (``vehicle_commands.jsonl``) is checked against what the app says
it sent (``commands.jsonl``): MAVSDK repeats the last offboard setpoint and a
streamed gimbal attitude, so each command the vehicle received must be the app's
next one or a repeat of its last (or MAVSDK's late resend of the one before, see
``assert_sent_in_order``), and every one the app sent must have arrived.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from pymavlink.dialects.v20 import common as mavlink

from autonomy.security import write_signing_key

ROOT = Path(__file__).resolve().parents[2]
FRAMES = 20  # the frames conftest renders: 0.67 s at the scenario's 30 fps
TIMEOUT_S = 240.0
# commands.jsonl rounds velocities to 1e-4 m/s and the search gaze to 1e-3 degrees; MAVLink carries float32
VELOCITY_TOL_MPS = 1e-4
ANGLE_TOL_DEG = 2e-3
# PX4's custom modes in DO_SET_MODE (param2 main mode, param3 sub mode); MAVSDK's offboard stop asks for hold
PX4_MODES = {(6, 0): "offboard", (4, 3): "hold", (4, 6): "land", (4, 5): "rtl"}
APP_MODES = {"offboard_stop": "hold"}


@dataclass(frozen=True)
class Replayed:
    scene: Path
    out: Path
    result: subprocess.CompletedProcess

    @property
    def summary(self) -> dict:
        return json.loads((self.out / "summary.json").read_text())

    def lines(self, name: str) -> list[dict]:
        return [json.loads(line) for line in (self.out / name).read_text().splitlines()]


def wildlive(*args: object) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", "from autonomy.cli import main; raise SystemExit(main())", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        cwd=ROOT,
    )


@pytest.fixture(scope="module")
def scene(oblique_herd_scene) -> Path:
    assert len((oblique_herd_scene / "telemetry.jsonl").read_text().splitlines()) == FRAMES
    return oblique_herd_scene


def replay_on_sim(scene: Path, out: Path, *flags: object) -> Replayed:
    result = wildlive(
        "replay",
        scene / "video.mp4",
        "--telemetry",
        scene,
        "--model",
        f"sim-gt:{scene}",
        "--vehicle",
        "sim",
        "--out",
        out,
        "--sync",
        "--no-report",
        *flags,
    )
    return Replayed(scene, out, result)


@pytest.fixture(scope="module")
def replayed(scene, tmp_path_factory) -> Replayed:
    return replay_on_sim(scene, tmp_path_factory.mktemp("replay_sim") / "run")


def test_sim_replay_flies_the_profile_over_mavsdk(replayed):
    assert replayed.result.returncode == 0, replayed.result.stderr[-3000:]
    summary = replayed.summary
    video_frames = len((replayed.scene / "telemetry.jsonl").read_text().splitlines())
    assert summary["replay"] is True and summary["vehicle"] == "sim"
    assert summary["frames"] == summary["frames_processed"] == video_frames == FRAMES
    events = replayed.lines("events.jsonl")
    # home is what the vehicle reported over MAVLink: the ground under the scene's first pose
    first = json.loads((replayed.scene / "telemetry.jsonl").read_text().splitlines()[0])
    home = next(e["home"] for e in events if e.get("to") == "started")
    assert home == pytest.approx([first["lat"], first["lon"], first["alt_amsl_m"] - first["alt_rel_m"]], abs=1e-3)
    changes = [(e.get("source"), e.get("mode_from"), e["to"]) for e in events if e["kind"] == "mode_change"]
    assert ("mission", "PREFLIGHT", "TAKEOFF") in changes
    assert ("app", None, "offboard") in changes
    assert any(source == "autopilot" and to == "OFFBOARD" for source, _, to in changes), changes
    assert summary["vehicle_commands_dropped"] == 0
    assert abs(summary["vehicle_clock_lag_s"]) < 0.1


def test_vehicle_received_the_commands_of_commands_jsonl(replayed):
    assert_vehicle_received_what_was_sent(replayed)


def test_sim_replay_signs_its_link_when_configured(scene, tmp_path):
    key_file = write_signing_key(tmp_path / "mavlink.key", os.urandom(32))
    config = tmp_path / "signed.yaml"
    config.write_text(yaml.safe_dump({"security": {"signing": True, "key_file": str(key_file)}}))
    replayed = replay_on_sim(scene, tmp_path / "run", "--config", config)
    assert replayed.result.returncode == 0, replayed.result.stderr[-3000:]
    started = next(e for e in replayed.lines("events.jsonl") if e.get("to") == "started")
    assert started["signed"] is True
    # the vehicle drops anything unsigned: what it received came through the app's signing relay
    assert replayed.summary["vehicle_commands_received"]["setpoint"] > 0
    assert replayed.summary["vehicle_rejected_unsigned"] == 0
    assert_vehicle_received_what_was_sent(replayed)


def assert_vehicle_received_what_was_sent(replayed: Replayed) -> None:
    assert replayed.result.returncode == 0, replayed.result.stderr[-3000:]
    sent = replayed.lines("commands.jsonl")
    received = replayed.lines("vehicle_commands.jsonl")
    assert all(command["accepted"] for command in sent)

    setpoints = [c["governed"] for c in sent if c["kind"] == "setpoint"]
    assert {s["frame"] for s in setpoints} == {"velocity_ned"}
    arrived = [r["fields"] for r in received if r["message"] == "SET_POSITION_TARGET_LOCAL_NED"]
    assert all(f["coordinate_frame"] == mavlink.MAV_FRAME_LOCAL_NED for f in arrived)
    assert_sent_in_order(setpoints, arrived, same_setpoint)

    gimbal = [c["governed"] for c in sent if c["kind"] == "gimbal"]
    assert gimbal and {g["mode"] for g in gimbal} == {"angles"}  # the default gimbal.mode: stream
    attitudes = [r["fields"] for r in received if r["message"] == "GIMBAL_MANAGER_SET_ATTITUDE"]
    assert_sent_in_order(gimbal, attitudes, same_gimbal_angles)

    modes = [APP_MODES.get(c["governed"]["mode"], c["governed"]["mode"]) for c in sent if c["kind"] == "mode"]
    asked = [
        mode_asked(r)
        for r in received
        if r["kind"] in ("mode", "gimbal") and r["message"] == "COMMAND_LONG" and r["fields"]["confirmation"] == 0
    ]  # a retransmission (confirmation > 0) repeats the request
    assert "offboard" in modes and asked == modes
    assert sum(replayed.summary["vehicle_commands_received"].values()) == len(received)


def test_sim_replay_geotags_as_well_as_dry(replayed):
    assert replayed.result.returncode == 0, replayed.result.stderr[-3000:]
    summary = replayed.summary
    assert summary["geotags_scored"] > 0
    assert summary["geotag_error_rel_median"] <= 0.01


def assert_sent_in_order(sent: list[dict], arrived: list[dict], same) -> None:
    """Every ``arrived`` message is the next ``sent`` command or a repeat of the last; all of ``sent`` arrived.

    One exception is MAVSDK's: its 20 Hz resend thread copies the setpoint under a lock and
    sends it after releasing it, so a copy of the command before the last may land just after
    the last one arrived (seen on a loaded 2-core CI runner). Only that: once, right after a
    new command arrived, and never a command older than that.
    """
    matched = 0
    fresh = False  # the message before was the first arrival of sent[matched - 1]
    for index, message in enumerate(arrived):
        if matched < len(sent) and same(sent[matched], message):
            matched += 1
            fresh = True
            continue
        late_resend = fresh and matched >= 2 and same(sent[matched - 2], message)
        assert (matched and same(sent[matched - 1], message)) or late_resend, (
            f"received #{index} {message} is neither sent command #{matched} nor a repeat of the one before"
        )
        fresh = False
    assert matched == len(sent), f"only {matched} of {len(sent)} commands sent reached the vehicle"


def same_setpoint(sent: dict, fields: dict) -> bool:
    return (
        all(
            abs(sent[axis] - fields[name]) <= VELOCITY_TOL_MPS
            for axis, name in (("north", "vx"), ("east", "vy"), ("down", "vz"))
        )
        and angle_gap(sent["yaw_deg"], math.degrees(fields["yaw"])) <= ANGLE_TOL_DEG
    )


def same_gimbal_angles(sent: dict, fields: dict) -> bool:
    w, x, y, z = fields["q"]
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x)))))
    yaw = math.degrees(math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
    yaw_locked = bool(fields["flags"] & mavlink.GIMBAL_MANAGER_FLAGS_YAW_LOCK)  # the app's yaw is from north
    return (
        yaw_locked
        and abs(sent["pitch_deg"] - pitch) <= ANGLE_TOL_DEG
        and angle_gap(sent["yaw_deg"], yaw) <= ANGLE_TOL_DEG
    )


def mode_asked(record: dict) -> str:
    fields = record["fields"]
    command = fields["command"]
    if command == mavlink.MAV_CMD_DO_SET_MODE:
        return PX4_MODES.get((int(fields["param2"]), int(fields["param3"] or 0)), f"px4 mode {fields['param2']}")
    names = {
        mavlink.MAV_CMD_COMPONENT_ARM_DISARM: "arm",
        mavlink.MAV_CMD_NAV_LAND: "land",
        mavlink.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: "gimbal_primary",
    }
    return names.get(command, f"command {command}")


def angle_gap(a_deg: float, b_deg: float) -> float:
    return abs((a_deg - b_deg + 180.0) % 360.0 - 180.0)


@pytest.mark.parametrize(
    "arrived, passes",
    [
        ([0, 0, 1, 1, 2], True),
        ([0, 1, 0, 1, 2], True),  # MAVSDK's late resend of command 0 just after command 1 arrived
        ([0, 1, 1, 0, 2], False),  # an old command after the new one had been repeated
        ([0, 2, 1, 2], False),  # out of order
        ([0, 1, 2, 0, 2], False),  # older than the one before the last
        ([0, 1], False),  # command 2 never arrived
    ],
)
def test_the_order_check_tells_a_late_resend_from_a_reordered_command(arrived, passes):
    sent = [{"value": v} for v in (0, 1, 2)]
    received = [{"value": v} for v in arrived]
    same = lambda command, message: command["value"] == message["value"]  # noqa: E731
    if passes:
        assert_sent_in_order(sent, received, same)
    else:
        with pytest.raises(AssertionError):
            assert_sent_in_order(sent, received, same)
