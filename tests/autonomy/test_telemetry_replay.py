"""Replays of real autopilot logs, damaged logs, bad fields, and a rendered scene's telemetry."""

from __future__ import annotations

import json
import logging
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autonomy.telemetry import StateHistory, SyntheticTelemetry, TlogReplay, UlogReplay, build_state
from autonomy.telemetry.validation import RawFields
from autonomy.types import GimbalFrame
from tests.helpers import shared_file

ARDUPLANE_MODES = {"GUIDED", "QLOITER", "CIRCLE", "QLAND"}


def record_offsets(data: bytes) -> list[int]:
    """Start of every tlog record, walking the framing: 8-byte timestamp, then a v1 or v2 packet."""
    offsets, offset = [], 0
    while offset + 10 <= len(data):
        magic, length = data[offset + 8], data[offset + 9]
        size = 8 + (6 + length + 2 if magic == 0xFE else 10 + length + 2)
        offsets.append(offset)
        offset += size
    return offsets


def position_count(path: Path) -> int:
    """GLOBAL_POSITION_INT messages pymavlink's own reader finds in a (cleanly cut) tlog."""
    log = mavutil.mavlink_connection(str(path))
    count = 0
    while (message := log.recv_match(type="GLOBAL_POSITION_INT")) is not None:
        count += message.get_srcSystem() == 1
    return count


def test_vtol_tlog_yields_valid_states_near_canberra_with_arduplane_modes():
    replay = TlogReplay(shared_file("telemetry/vtol.tlog"))
    valid = [s for s in replay if s.valid]
    assert len(valid) >= 700
    assert replay.warning is None
    for state in valid:
        assert state.lat_deg == pytest.approx(-35.36, abs=0.01)
        assert state.lon_deg == pytest.approx(149.165, abs=0.01)
    assert max(s.alt_rel_m for s in valid) == pytest.approx(63.0, abs=1.5)
    assert ARDUPLANE_MODES <= {s.flight_mode for s in replay}
    assert any(s.armed for s in replay)
    times = [s.time_s for s in replay]
    assert times == sorted(times) and times[-1] == pytest.approx(207.0, abs=3.0)


def test_tlog_state_at_interpolates_between_samples():
    replay = TlogReplay(shared_file("telemetry/vtol.tlog"))
    a, b = next((a, b) for a, b in zip(replay.states, replay.states[1:]) if a.valid and b.valid and b.time_s > a.time_s)
    middle = replay.state_at((a.time_s + b.time_s) / 2)
    assert middle.lat_deg == pytest.approx((a.lat_deg + b.lat_deg) / 2, abs=1e-9)
    assert middle.alt_rel_m == pytest.approx((a.alt_rel_m + b.alt_rel_m) / 2, abs=1e-6)
    assert not middle.stale
    assert replay.state_at(replay.states[-1].time_s + 30.0).stale


def test_truncated_tlog_stops_with_the_byte_offset_and_keeps_what_was_read(tmp_path, caplog):
    data = shared_file("telemetry/vtol.tlog").read_bytes()
    offsets = record_offsets(data)
    cut_record = offsets[len(offsets) // 2]
    clean = tmp_path / "clean.tlog"
    clean.write_bytes(data[:cut_record])
    truncated = tmp_path / "truncated.tlog"
    truncated.write_bytes(data[: cut_record + 13])  # a timestamp and half a packet header

    with caplog.at_level(logging.WARNING):
        replay = TlogReplay(truncated)
    assert f"byte offset {cut_record}" in replay.warning
    assert any(f"byte offset {cut_record}" in r.getMessage() for r in caplog.records)
    assert len(replay) == position_count(clean) > 300


def test_corrupt_tlog_packet_is_skipped_alone_and_reading_resumes(tmp_path, caplog):
    data = bytearray(shared_file("telemetry/vtol.tlog").read_bytes())
    offsets = record_offsets(bytes(data))
    bad = len(offsets) // 3
    bad_record, record_size = offsets[bad], offsets[bad + 1] - offsets[bad]
    without = tmp_path / "without.tlog"
    without.write_bytes(bytes(data[:bad_record] + data[bad_record + record_size :]))
    data[bad_record + 8 + 7] ^= 0x5A  # inside the payload: only the CRC can notice
    corrupt = tmp_path / "corrupt.tlog"
    corrupt.write_bytes(bytes(data))

    with caplog.at_level(logging.WARNING):
        replay = TlogReplay(corrupt)
    assert f"byte offset {bad_record}" in replay.warning
    assert "CRC" in replay.warning
    assert replay.skipped_bytes == record_size and len(replay.damage) == 1
    assert len(replay) == position_count(without)


def test_tlog_resynchronises_past_400_corrupt_bytes_and_counts_them(tmp_path, caplog):
    data = shared_file("telemetry/vtol.tlog").read_bytes()
    whole = TlogReplay(shared_file("telemetry/vtol.tlog"))
    offsets = record_offsets(data)
    # The end of the record holding the 128th GLOBAL_POSITION_INT: the corrupt bytes go in right after it.
    position_ends = [end for start, end in zip(offsets, offsets[1:] + [len(data)]) if data[start + 8 + 5] == 33]
    assert len(position_ends) == len(whole) == 807  # MAVLink v1: byte 5 of the packet is the message id
    insert_at = position_ends[127]
    garbage = bytes(np.random.default_rng(128).integers(0, 256, 400, dtype=np.uint8))
    damaged = tmp_path / "damaged.tlog"
    damaged.write_bytes(data[:insert_at] + garbage + data[insert_at:])

    with caplog.at_level(logging.WARNING):
        replay = TlogReplay(damaged)
    assert len(replay) == len(whole), "every state outside the corrupt bytes is kept"
    assert [s.time_s for s in replay] == [s.time_s for s in whole]
    assert replay.skipped_bytes == 400 and len(replay.damage) == 1 and replay.damage[0].offset == insert_at
    assert f"byte offset {insert_at}" in replay.warning and "skipped 400 corrupt bytes" in replay.warning
    assert any("skipped 400 corrupt bytes" in r.getMessage() for r in caplog.records)


def test_garbage_start_byte_is_reported_at_its_offset(tmp_path):
    data = shared_file("telemetry/vtol.tlog").read_bytes()
    offsets = record_offsets(data)
    garbage_at = offsets[200]
    damaged = tmp_path / "garbage.tlog"
    damaged.write_bytes(data[:garbage_at] + struct.pack(">Q", 1_600_000_000_000_000) + b"\x00" * 40)
    replay = TlogReplay(damaged)
    assert f"byte offset {garbage_at}" in replay.warning
    assert "start byte" in replay.warning


def _tlog_record(mav: mavlink.MAVLink, time_s: float, message) -> bytes:
    return struct.pack(">Q", int((1_700_000_000 + time_s) * 1e6)) + message.pack(mav)


def test_nan_and_out_of_range_fields_mark_states_invalid(tmp_path):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    heartbeat = mavlink.MAVLink_heartbeat_message(2, 3, 129, 4, 4, 3)
    good_attitude = mavlink.MAVLink_attitude_message(0, 0.1, -0.05, 1.0, 0, 0, 0)
    nan_attitude = mavlink.MAVLink_attitude_message(0, math.nan, -0.05, 1.0, 0, 0, 0)

    def position(lat_deg: float) -> mavlink.MAVLink_global_position_int_message:
        return mavlink.MAVLink_global_position_int_message(
            0, int(lat_deg * 1e7), int(36.9e7), 1_800_000, 20_000, 0, 0, 0, 0
        )

    records = [
        _tlog_record(mav, 0.0, heartbeat),
        _tlog_record(mav, 0.1, good_attitude),
        _tlog_record(mav, 0.2, position(0.02)),  # fine
        _tlog_record(mav, 0.3, position(95.0)),  # latitude out of range
        _tlog_record(mav, 0.4, nan_attitude),
        _tlog_record(mav, 0.5, position(0.021)),  # position fine, attitude NaN
    ]
    path = tmp_path / "bad_fields.tlog"
    path.write_bytes(b"".join(records))
    states = TlogReplay(path).states
    assert [s.position_valid for s in states] == [True, False, True]
    assert [s.attitude_valid for s in states] == [True, True, False]
    assert states[0].flight_mode == "GUIDED" and states[0].armed
    assert math.isnan(states[1].lat_deg) and math.isnan(states[1].lon_deg)
    assert math.isnan(states[2].roll_deg) and math.isnan(states[2].yaw_deg)
    assert not states[1].valid and not states[2].valid and states[0].valid
    # interpolating towards an invalid sample yields an invalid (NaN) group, never a blend
    between = StateHistory(states).state_at(0.25)
    assert not between.position_valid and math.isnan(between.lat_deg)


@pytest.mark.parametrize(
    "field, value",
    [("lat_deg", math.nan), ("lon_deg", 181.0), ("alt_amsl_m", math.inf), ("vel_ned_mps", (1.0, math.nan, 0.0))],
)
def test_bad_position_fields_never_flow_on_as_numbers(field, value):
    fields = dict(
        time_s=1.0,
        lat_deg=0.02,
        lon_deg=36.9,
        alt_amsl_m=1800.0,
        alt_rel_m=20.0,
        vel_ned_mps=(1.0, 0.0, 0.0),
        roll_deg=0.0,
        pitch_deg=0.0,
        yaw_deg=10.0,
        gimbal_roll_deg=0.0,
        gimbal_pitch_deg=-90.0,
        gimbal_yaw_deg=0.0,
    )
    fields[field] = value
    state = build_state(RawFields(**fields))
    assert not state.position_valid and state.attitude_valid
    assert all(math.isnan(v) for v in (state.lat_deg, state.lon_deg, state.alt_amsl_m, *state.vel_ned_mps))


def test_battery_out_of_range_becomes_unknown():
    state = build_state(RawFields(time_s=0.0, battery_pct=140.0))
    assert math.isnan(state.battery_pct)


@pytest.mark.parametrize("name", ["sample_px4_events.ulg", "sample_logging_tagged_and_default_params.ulg"])
def test_ulog_files_yield_states_with_global_positions(name):
    replay = UlogReplay(shared_file(f"telemetry/{name}"))
    valid = [s for s in replay if s.position_valid]
    assert len(valid) >= 10
    for state in valid:
        # both PX4 sample logs were flown in SITL at PX4's default home, Zurich
        assert state.lat_deg == pytest.approx(47.3977, abs=0.01)
        assert state.lon_deg == pytest.approx(8.5456, abs=0.01)
        assert 400.0 < state.alt_amsl_m < 600.0
    assert all(s.attitude_valid for s in valid[1:])


def test_whole_ulog_has_no_warning():
    assert UlogReplay(shared_file("telemetry/sample_px4_events.ulg")).warning is None


def test_half_truncated_ulog_is_read_with_a_warning(tmp_path, caplog):
    data = shared_file("telemetry/sample_px4_events.ulg").read_bytes()
    whole = UlogReplay(shared_file("telemetry/sample_px4_events.ulg"))
    cut = tmp_path / "half.ulg"
    cut.write_bytes(data[: len(data) // 2])

    with caplog.at_level(logging.WARNING):
        replay = UlogReplay(cut)
    assert 0 < len(replay) < len(whole)
    assert str(cut) in replay.warning and "truncated" in replay.warning
    assert f"of {len(data) // 2}" in replay.warning
    assert any("truncated" in r.getMessage() for r in caplog.records)


def test_ulog_events_sample_decodes_px4_modes_and_arming():
    replay = UlogReplay(shared_file("telemetry/sample_px4_events.ulg"))
    modes = {s.flight_mode for s in replay}
    assert {"TAKEOFF", "HOLD", "RTL"} <= modes
    assert any(s.armed for s in replay) and any(not s.armed for s in replay)
    assert max(s.alt_rel_m for s in replay) > 2.0


def test_synthetic_telemetry_from_the_renderers_records(tmp_path):
    world = pytest.importorskip("sim.world.recording")
    from perception.camera import CameraConfig
    from sim.scenario import LinearTrajectory
    from sim.world.geometry import GeodeticFrame
    from sim.world.trajectory import sample_trajectory

    trajectory = LinearTrajectory(kind="linear", course_deg=90.0, speed_m_s=5.0, alt_rel_m=40.0)
    camera, frame = CameraConfig(), GeodeticFrame()
    lines = [
        json.dumps(world.telemetry_record(n + 1, n / 10.0, sample_trajectory(trajectory, n / 10.0), camera, frame))
        for n in range(30)
    ]
    (tmp_path / "telemetry.jsonl").write_text("\n".join(lines) + "\n")
    telemetry = SyntheticTelemetry(tmp_path)
    assert len(telemetry) == 30 and all(s.valid and s.gimbal_valid for s in telemetry)
    middle = telemetry.state_at(1.25)
    assert middle.alt_rel_m == pytest.approx(40.0, abs=0.01)
    assert middle.vel_ned_mps[1] == pytest.approx(5.0, abs=0.05)  # flying east at 5 m/s
    assert middle.vel_ned_mps[0] == pytest.approx(0.0, abs=0.05)
    assert middle.gimbal_frame in (GimbalFrame.EARTH, GimbalFrame.VEHICLE)


def test_synthetic_telemetry_names_the_bad_line(tmp_path):
    path = tmp_path / "telemetry.jsonl"
    path.write_text('{"time_s": 0, "lat": 0.02}\n')
    with pytest.raises(ValueError, match=r"telemetry.jsonl:1: missing"):
        SyntheticTelemetry(path)
