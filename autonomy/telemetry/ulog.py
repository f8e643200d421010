"""Replay of a PX4 ULog flight log through pyulog.

Global position comes from the estimator's ``vehicle_global_position``; logs
without it (short bench logs where the estimator never converged) fall back to
the GPS receiver's own 3D fixes in ``vehicle_gps_position``. Attitude,
velocity, battery and mode are sampled at each position time from the latest
sample of their topics.

pyulog stops silently where a file ends inside a message; a log cut short
(a copy interrupted, a logger that lost power) is therefore detected here by
walking the message framing, and reported in ``warning`` and the log.
"""

from __future__ import annotations

import logging
import math
import struct
from pathlib import Path

import numpy as np
from pyulog import ULog

from autonomy.telemetry.base import RecordedTelemetry, StateHistory
from autonomy.telemetry.tlog import NadirCamera
from autonomy.telemetry.validation import RawFields, build_state
from autonomy.types import GimbalFrame, VehicleState

log = logging.getLogger(__name__)

_TOPICS = [
    "vehicle_global_position",
    "vehicle_gps_position",
    "vehicle_local_position",
    "vehicle_attitude",
    "vehicle_status",
    "battery_status",
    "home_position",
]
# PX4 vehicle_status.nav_state values, named as MAVSDK and QGroundControl name them
_NAV_STATES = {
    0: "MANUAL",
    1: "ALTCTL",
    2: "POSCTL",
    3: "MISSION",
    4: "HOLD",
    5: "RTL",
    10: "ACRO",
    12: "DESCEND",
    13: "TERMINATION",
    14: "OFFBOARD",
    15: "STABILIZED",
    17: "TAKEOFF",
    18: "LAND",
    19: "FOLLOW_TARGET",
    20: "PRECLAND",
    21: "ORBIT",
    22: "VTOL_TAKEOFF",
}
_ARMING_STATE_ARMED = 2
_GPS_FIX_3D = 3
_FILE_HEADER_BYTES = 16  # magic (7), version (1), start timestamp (8)
_MESSAGE_HEADER = struct.Struct("<HB")  # payload size, message type


class UlogReplay(RecordedTelemetry):
    """VehicleStates from a ULog; time is seconds since the log started."""

    def __init__(self, path: str | Path, camera: NadirCamera = NadirCamera(), max_gap_s: float = 1.0) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"ULog not found: {self.path}")
        try:
            ulog = ULog(str(self.path), _TOPICS)
        except Exception as exc:  # pyulog raises bare Exceptions on malformed files
            raise ValueError(f"{self.path}: not a readable ULog ({exc})") from exc
        self._start_us = ulog.start_timestamp
        self._topics = {d.name: d.data for d in ulog.data_list if d.multi_id == 0}
        damage = self._damage(ulog)
        self.history = StateHistory(self._states(camera), max_gap_s=max_gap_s)
        if not len(self.history):
            raise ValueError(
                f"{self.path}: the log has neither a global position estimate nor a 3D GPS fix"
                + (f" ({damage})" if damage else "")
            )
        self.warning = f"{self.path}: {damage}; states end at {self.history.end_s:.1f} s" if damage else None
        if self.warning:
            log.warning("%s", self.warning)

    def _damage(self, ulog: ULog) -> str | None:
        """What is wrong with a log cut short or holding corrupt messages; None for a whole log."""
        data = self.path.read_bytes()
        cut_at = _incomplete_message_offset(data)
        problems = []
        if cut_at is not None:
            problems.append(f"truncated: the file ends inside a message at byte offset {cut_at} of {len(data)}")
        if ulog.file_corruption:
            problems.append("corrupt messages were skipped")
        return "; ".join(problems) or None

    def _seconds(self, data: dict[str, np.ndarray]) -> np.ndarray:
        return (data["timestamp"].astype(np.int64) - self._start_us) / 1e6

    def _positions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(times, lat, lon, alt AMSL) from the global estimate, else from the GPS fixes."""
        glob = self._topics.get("vehicle_global_position")
        if glob is not None and len(glob["timestamp"]):
            return self._seconds(glob), glob["lat"].astype(float), glob["lon"].astype(float), glob["alt"].astype(float)
        gps = self._topics.get("vehicle_gps_position")
        if gps is None or not len(gps["timestamp"]):
            return (np.empty(0),) * 4
        log.info("%s: no vehicle_global_position; using vehicle_gps_position 3D fixes", self.path.name)
        fixed = gps["fix_type"] >= _GPS_FIX_3D
        if "latitude_deg" in gps:  # PX4 >= 1.15 logs degrees and metres
            lat, lon, alt = gps["latitude_deg"], gps["longitude_deg"], gps["altitude_msl_m"]
        else:
            lat, lon, alt = gps["lat"] / 1e7, gps["lon"] / 1e7, gps["alt"] / 1e3
        return self._seconds(gps)[fixed], lat[fixed].astype(float), lon[fixed].astype(float), alt[fixed].astype(float)

    def _latest(self, topic: str, times: np.ndarray) -> np.ndarray:
        """Index of the latest sample of topic at or before each time (-1 when none yet)."""
        data = self._topics.get(topic)
        if data is None or not len(data["timestamp"]):
            return np.full(len(times), -1)
        return np.searchsorted(self._seconds(data), times, side="right") - 1

    def _states(self, camera: NadirCamera) -> list[VehicleState]:
        times, lat, lon, alt = self._positions()
        home_alt = self._home_alt()
        local, attitude = self._topics.get("vehicle_local_position"), self._topics.get("vehicle_attitude")
        status, battery = self._topics.get("vehicle_status"), self._topics.get("battery_status")
        i_local, i_att = self._latest("vehicle_local_position", times), self._latest("vehicle_attitude", times)
        i_status, i_batt = self._latest("vehicle_status", times), self._latest("battery_status", times)
        states = []
        for k, time_s in enumerate(times):
            velocity = (math.nan,) * 3
            if i_local[k] >= 0:
                j = i_local[k]
                velocity = (float(local["vx"][j]), float(local["vy"][j]), float(local["vz"][j]))
            roll = pitch = yaw = math.nan
            if i_att[k] >= 0:
                j = i_att[k]
                roll, pitch, yaw = _euler_deg([float(attitude[f"q[{n}]"][j]) for n in range(4)])
            mode, armed = "UNKNOWN", False
            if i_status[k] >= 0:
                j = i_status[k]
                mode = _NAV_STATES.get(int(status["nav_state"][j]), f"NAV_STATE({int(status['nav_state'][j])})")
                armed = int(status["arming_state"][j]) == _ARMING_STATE_ARMED
            battery_pct = float(battery["remaining"][i_batt[k]]) * 100.0 if i_batt[k] >= 0 else math.nan
            states.append(
                build_state(
                    RawFields(
                        time_s=float(time_s),
                        lat_deg=float(lat[k]),
                        lon_deg=float(lon[k]),
                        alt_amsl_m=float(alt[k]),
                        alt_rel_m=float(alt[k]) - home_alt if math.isfinite(home_alt) else math.nan,
                        vel_ned_mps=velocity,
                        roll_deg=roll,
                        pitch_deg=pitch,
                        yaw_deg=yaw,
                        gimbal_roll_deg=0.0,
                        gimbal_pitch_deg=camera.pitch_deg,
                        gimbal_yaw_deg=camera.yaw_deg,
                        gimbal_frame=GimbalFrame.VEHICLE,
                        battery_pct=battery_pct,
                        flight_mode=mode,
                        armed=armed,
                    )
                )
            )
        return states

    def _home_alt(self) -> float:
        home = self._topics.get("home_position")
        if home is not None and len(home["timestamp"]):
            valid = home["valid_alt"] > 0
            if valid.any():
                return float(home["alt"][valid][0])
        local = self._topics.get("vehicle_local_position")
        if local is not None and len(local["timestamp"]):
            return float(local["ref_alt"][-1])
        return math.nan


def _incomplete_message_offset(data: bytes) -> int | None:
    """Where the last message starts when the file ends before that message does; None when it ends on a boundary."""
    offset = _FILE_HEADER_BYTES
    while offset + _MESSAGE_HEADER.size <= len(data):
        payload, _ = _MESSAGE_HEADER.unpack_from(data, offset)
        end = offset + _MESSAGE_HEADER.size + payload
        if end > len(data):
            return offset
        offset = end
    return offset if offset < len(data) else None


def _euler_deg(q: list[float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) degrees from PX4's [w, x, y, z] body-to-NED quaternion."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)
