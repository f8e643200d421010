"""Telemetry of a rendered synthetic scene, read from its ``telemetry.jsonl`` (one record per frame).

Records carry time_s, lat, lon, alt_amsl_m, alt_rel_m, roll/pitch/yaw_deg,
gimbal_roll/pitch/yaw_deg and gimbal_frame (written by ``wildlive sim
render``). Velocity is not recorded, so it is differenced from successive
positions. A malformed line stops the read with an error naming the line.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pymap3d

from autonomy.telemetry.base import RecordedTelemetry, StateHistory
from autonomy.telemetry.validation import RawFields, build_state
from autonomy.types import GimbalFrame, VehicleState

# the renderer calls a body-fixed gimbal "body"
_GIMBAL_FRAMES = {"earth": GimbalFrame.EARTH, "body": GimbalFrame.VEHICLE, "vehicle": GimbalFrame.VEHICLE}
_REQUIRED = (
    "time_s",
    "lat",
    "lon",
    "alt_amsl_m",
    "alt_rel_m",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
    "gimbal_pitch_deg",
    "gimbal_yaw_deg",
)


def _number(record: dict, key: str) -> float:
    value = record.get(key, math.nan)
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan


class SyntheticTelemetry(RecordedTelemetry):
    """VehicleStates of a rendered scene; time is the scene's time_s."""

    def __init__(self, path: str | Path, max_gap_s: float = 1.0) -> None:
        path = Path(path)
        self.path = path / "telemetry.jsonl" if path.is_dir() else path
        if not self.path.is_file():
            raise FileNotFoundError(f"telemetry file not found: {self.path}")
        records = self._read()
        if not records:
            raise ValueError(f"{self.path}: no telemetry records")
        self.history = StateHistory(self._states(records), max_gap_s=max_gap_s)

    def _read(self) -> list[dict]:
        records = []
        with self.path.open(encoding="utf-8") as lines:
            for number, line in enumerate(lines, start=1):
                if not line.strip():
                    continue
                try:
                    record = json.loads(line)
                except json.JSONDecodeError as exc:
                    raise ValueError(f"{self.path}:{number}: not JSON ({exc.msg})") from None
                missing = [key for key in _REQUIRED if key not in record]
                if missing:
                    raise ValueError(f"{self.path}:{number}: missing {', '.join(missing)}")
                if record.get("gimbal_frame", "vehicle") not in _GIMBAL_FRAMES:
                    raise ValueError(f"{self.path}:{number}: unknown gimbal_frame {record['gimbal_frame']!r}")
                records.append(record)
        return records

    def _states(self, records: list[dict]) -> list[VehicleState]:
        states = []
        for index, record in enumerate(records):
            frame = _GIMBAL_FRAMES[record.get("gimbal_frame", "vehicle")]
            states.append(
                build_state(
                    RawFields(
                        time_s=_number(record, "time_s"),
                        lat_deg=_number(record, "lat"),
                        lon_deg=_number(record, "lon"),
                        alt_amsl_m=_number(record, "alt_amsl_m"),
                        alt_rel_m=_number(record, "alt_rel_m"),
                        vel_ned_mps=_velocity(records, index),
                        roll_deg=_number(record, "roll_deg"),
                        pitch_deg=_number(record, "pitch_deg"),
                        yaw_deg=_number(record, "yaw_deg"),
                        gimbal_roll_deg=_number(record, "gimbal_roll_deg") if "gimbal_roll_deg" in record else 0.0,
                        gimbal_pitch_deg=_number(record, "gimbal_pitch_deg"),
                        gimbal_yaw_deg=_number(record, "gimbal_yaw_deg"),
                        gimbal_frame=frame,
                        battery_pct=_number(record, "battery_pct"),
                        flight_mode=str(record.get("flight_mode", "SIMULATED")),
                        armed=bool(record.get("armed", True)),
                    )
                )
            )
        return states


def _velocity(records: list[dict], index: int) -> tuple[float, float, float]:
    """Central (or one-sided at the ends) difference of the positions around a record, in NED."""
    before = records[max(0, index - 1)]
    after = records[min(len(records) - 1, index + 1)]
    span = _number(after, "time_s") - _number(before, "time_s")
    if not span > 0:
        return (0.0, 0.0, 0.0) if len(records) == 1 else (math.nan,) * 3
    north, east, down = pymap3d.geodetic2ned(
        _number(after, "lat"),
        _number(after, "lon"),
        _number(after, "alt_amsl_m"),
        _number(before, "lat"),
        _number(before, "lon"),
        _number(before, "alt_amsl_m"),
    )
    return (float(north) / span, float(east) / span, float(down) / span)
