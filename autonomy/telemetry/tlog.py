"""Replay of a MAVLink telemetry log (.tlog, as QGroundControl and MAVProxy write them).

A tlog is a sequence of records: an 8-byte big-endian microsecond UNIX
timestamp followed by one MAVLink v1 or v2 packet. We walk the records
ourselves so that where a log is corrupt or truncated we know the exact byte
where it goes wrong: from there we resynchronise on the next record that
decodes with a good CRC, and count the bytes skipped, so one damaged stretch
costs only the records inside it (a warning names its offset).
"""

from __future__ import annotations

import logging
import math
import struct
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from autonomy.telemetry.base import RecordedTelemetry, StateHistory
from autonomy.telemetry.modes import is_armed, is_autopilot_heartbeat, mode_name
from autonomy.telemetry.validation import RawFields, build_state
from autonomy.types import GimbalFrame, VehicleState

log = logging.getLogger(__name__)

_V1_MAGIC = 0xFE
_V2_MAGIC = 0xFD
_V2_SIGNED = 0x01
_TIMESTAMP = struct.Struct(">Q")
_EARLIEST_US = 946_684_800_000_000  # 2000-01-01: anything before is not a tlog timestamp
_LATEST_US = 4_102_444_800_000_000  # 2100-01-01
_MAX_BACKWARDS_US = 1_000_000
_ATTITUDE_MAX_AGE_S = 2.5  # logs often stream at 1 Hz with jitter: allow a missed sample or two


class TlogError(ValueError):
    """The log could not be read at all."""


@dataclass(frozen=True)
class NadirCamera:
    """Logs without gimbal messages: the camera is assumed fixed to the body at these angles."""

    pitch_deg: float = -90.0
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class TlogRecord:
    offset: int
    time_us: int
    message: mavlink.MAVLink_message


@dataclass(frozen=True)
class TlogDamage:
    """A stretch of ``size`` bytes from ``offset`` where no record could be read, skipped."""

    offset: int
    size: int
    problem: str


def read_tlog_records(path: Path) -> tuple[list[TlogRecord], list[TlogDamage]]:
    """Every decodable record, and the damaged stretches skipped between them."""
    data = path.read_bytes()
    parser = mavlink.MAVLink(None)
    records: list[TlogRecord] = []
    damage: list[TlogDamage] = []
    offset = 0
    last_us = 0
    while offset < len(data):
        problem, size, record = _read_record(parser, data, offset, last_us)
        if problem is not None:
            resume = _resynchronise(parser, data, offset + 1, last_us)
            damage.append(TlogDamage(offset, resume - offset, problem))
            offset = resume
            continue
        if record is not None:
            records.append(record)
            last_us = record.time_us
        offset += size
    return records, damage


def _resynchronise(parser, data: bytes, start: int, last_us: int) -> int:
    """The first offset from ``start`` where a whole record of a known message decodes (CRC checked), else the end.

    An unknown message id carries no CRC we can check, so it never counts as regained sync.
    """
    for offset in range(start, len(data)):
        problem, _, record = _read_record(parser, data, offset, last_us)
        if problem is None and record is not None and not isinstance(record.message, mavlink.MAVLink_unknown):
            return offset
    return len(data)


def damage_report(path: Path, damage: list[TlogDamage], kept: int) -> str | None:
    """One line on what was skipped, naming the first damaged offset; None for an undamaged log."""
    if not damage:
        return None
    skipped = sum(d.size for d in damage)
    first = damage[0]
    return (
        f"{path}: {first.problem} at byte offset {first.offset}; skipped {skipped} corrupt bytes "
        f"({len(damage)} stretch{'es' if len(damage) > 1 else ''}), reading on from the next good record; "
        f"kept {kept} records"
    )


def _read_record(parser, data: bytes, offset: int, last_us: int):
    """(problem, record size, record or None for an unknown message id)."""
    if offset + _TIMESTAMP.size + 1 > len(data):
        return "truncated record header", 0, None
    (time_us,) = _TIMESTAMP.unpack_from(data, offset)
    if not (_EARLIEST_US <= time_us <= _LATEST_US) or (last_us and time_us + _MAX_BACKWARDS_US < last_us):
        return f"implausible timestamp {time_us}", 0, None
    start = offset + _TIMESTAMP.size
    magic = data[start]
    if magic == _V1_MAGIC:
        if start + 2 > len(data):
            return "truncated MAVLink header", 0, None
        length = 6 + data[start + 1] + 2
    elif magic == _V2_MAGIC:
        if start + 3 > len(data):
            return "truncated MAVLink header", 0, None
        length = 10 + data[start + 1] + 2 + (13 if data[start + 2] & _V2_SIGNED else 0)
    else:
        return f"bad MAVLink start byte 0x{magic:02x}", 0, None
    if start + length > len(data):
        return "truncated MAVLink packet", 0, None
    packet = bytearray(data[start : start + length])
    size = _TIMESTAMP.size + length
    try:
        message = parser.decode(packet)
    except mavlink.MAVError as exc:
        if "unknown MAVLink message ID" in str(exc):
            return None, size, None
        return f"corrupt MAVLink packet ({exc})", 0, None
    return None, size, TlogRecord(offset, time_us, message)


class TlogReplay(RecordedTelemetry):
    """VehicleStates from a tlog: one per GLOBAL_POSITION_INT of the autopilot.

    Time is seconds since the log's first record (``start_unix_s`` holds that
    instant). Attitude comes from the latest ATTITUDE (invalid when older than
    2.5 s), battery from SYS_STATUS, mode and arming from the autopilot's
    HEARTBEAT. Gimbal angles are synthesised from ``camera`` (tlogs of these
    vehicles carry none), in the vehicle frame. ``damage`` lists the corrupt
    stretches skipped (``skipped_bytes`` in all), ``warning`` says so in one line.
    """

    def __init__(self, path: str | Path, camera: NadirCamera = NadirCamera(), max_gap_s: float = 3.0) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"tlog not found: {self.path}")
        records, damage = read_tlog_records(self.path)
        if not records:
            raise TlogError(f"{self.path}: no MAVLink records" + (f" ({damage[0].problem})" if damage else ""))
        self.damage = tuple(damage)
        self.skipped_bytes = sum(d.size for d in damage)
        self.warning = damage_report(self.path, damage, len(records))
        if self.warning:
            log.warning("%s", self.warning)
        self.start_unix_s = records[0].time_us / 1e6
        self.history = StateHistory(self._states(records, camera), max_gap_s=max_gap_s)

    def _states(self, records: list[TlogRecord], camera: NadirCamera) -> list[VehicleState]:
        states: list[VehicleState] = []
        autopilot: tuple[int, int] | None = None
        mode, armed, battery = "UNKNOWN", False, math.nan
        attitude: tuple[float, float, float, float] | None = None  # time, roll, pitch, yaw
        start_us = records[0].time_us
        for record in records:
            message = record.message
            kind = message.get_type()
            source = (message.get_srcSystem(), message.get_srcComponent())
            time_s = (record.time_us - start_us) / 1e6
            if kind == "HEARTBEAT":
                if is_autopilot_heartbeat(message) and autopilot in (None, source):
                    autopilot = source
                    mode, armed = mode_name(message), is_armed(message)
                continue
            if autopilot is not None and source != autopilot:
                continue
            if kind == "ATTITUDE":
                attitude = (time_s, math.degrees(message.roll), math.degrees(message.pitch), math.degrees(message.yaw))
            elif kind == "SYS_STATUS":
                battery = float(message.battery_remaining) if message.battery_remaining >= 0 else math.nan
            elif kind == "GLOBAL_POSITION_INT":
                fresh = attitude is not None and time_s - attitude[0] <= _ATTITUDE_MAX_AGE_S
                roll, pitch, yaw = attitude[1:] if fresh else (math.nan, math.nan, math.nan)
                states.append(
                    build_state(
                        RawFields(
                            time_s=time_s,
                            lat_deg=message.lat / 1e7,
                            lon_deg=message.lon / 1e7,
                            alt_amsl_m=message.alt / 1000.0,
                            alt_rel_m=message.relative_alt / 1000.0,
                            vel_ned_mps=(message.vx / 100.0, message.vy / 100.0, message.vz / 100.0),
                            roll_deg=roll,
                            pitch_deg=pitch,
                            yaw_deg=yaw,
                            gimbal_roll_deg=0.0,
                            gimbal_pitch_deg=camera.pitch_deg,
                            gimbal_yaw_deg=camera.yaw_deg,
                            gimbal_frame=GimbalFrame.VEHICLE,
                            battery_pct=battery,
                            flight_mode=mode,
                            armed=armed,
                        )
                    )
                )
        return states
