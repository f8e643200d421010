"""The flown path of an autopilot log (.tlog or .ulg), to render a scene along it.

Only what a camera pose needs is read: position (lat, lon, altitude AMSL and
above home), ground velocity and attitude, each at its own sample times, and
:meth:`LogPath.at` interpolates them (angles the short way round).

Log time runs on the clock the autonomy replay of the same file uses, so that a
scene rendered from ``start_s`` seconds into a log lines up with a replay of
that log given ``--offset start_s``:

* tlog: seconds since the log's first record (its 8-byte receive timestamps),
  whatever message that record holds. Position, velocity and altitude above
  home come from GLOBAL_POSITION_INT (but for 0, 0 before the first fix),
  attitude from ATTITUDE, both from the system that sends the first
  GLOBAL_POSITION_INT.
* ULog: seconds since the log's start timestamp. Position comes from
  ``vehicle_global_position`` (the GPS's 3D fixes when the estimator never
  published one), altitude above home from the first valid ``home_position``
  (else the local origin's ``ref_alt``), velocity from
  ``vehicle_local_position``, attitude from ``vehicle_attitude``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from pymavlink import mavutil
from pyulog import ULog

SUFFIXES = (".tlog", ".ulg")
_GPS_FIX_3D = 3
_ULOG_TOPICS = [
    "vehicle_global_position",
    "vehicle_gps_position",
    "vehicle_local_position",
    "vehicle_attitude",
    "home_position",
]


class LogPathError(ValueError):
    """The log cannot give a flown path; the message is one line naming the file."""


@dataclass(frozen=True)
class LogSample:
    """The logged vehicle at one instant (NED velocity, NED-style attitude in degrees)."""

    time_s: float
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float
    vel_ned_m_s: tuple[float, float, float]
    roll_deg: float
    pitch_deg: float
    yaw_deg: float


class LogPath:
    """Position, velocity and attitude series of one log, interpolated on demand."""

    def __init__(self, path: Path, positions: np.ndarray, velocities: np.ndarray, attitudes: np.ndarray):
        """``positions`` rows (t, lat, lon, alt_amsl, alt_rel), ``velocities`` (t, vn, ve, vd), ``attitudes`` (t, roll, pitch, yaw)."""
        self.path = path
        self._positions, self._velocities = _by_time(positions), _by_time(velocities)
        attitudes = _by_time(attitudes)
        # Unwrapped once, so interpolation between two samples either side of +-180 takes the short way.
        self._attitudes = np.column_stack([attitudes[:, 0], np.unwrap(attitudes[:, 1:], period=360.0, axis=0)])

    @property
    def start_s(self) -> float:
        """First time at which position, velocity and attitude are all logged."""
        return float(max(self._positions[0, 0], self._velocities[0, 0], self._attitudes[0, 0]))

    @property
    def end_s(self) -> float:
        """Last time at which position, velocity and attitude are all logged."""
        return float(min(self._positions[-1, 0], self._velocities[-1, 0], self._attitudes[-1, 0]))

    @property
    def home(self) -> tuple[float, float, float]:
        """Latitude and longitude of the first position sample, and the altitude AMSL of home below it."""
        _, lat, lon, alt, rel = self._positions[0]
        return float(lat), float(lon), float(alt - rel)

    def at(self, time_s: float) -> LogSample:
        if not self.start_s <= time_s <= self.end_s:
            raise ValueError(
                f"{self.path}: no log data at {time_s:.3f} s (it covers {self.start_s:.3f}..{self.end_s:.3f} s)"
            )
        lat, lon, alt, rel = _interp(self._positions, time_s)
        vn, ve, vd = _interp(self._velocities, time_s)
        roll, pitch, yaw = _interp(self._attitudes, time_s)
        return LogSample(time_s, lat, lon, alt, rel, (vn, ve, vd), _wrap(roll), _wrap(pitch), yaw % 360.0)

    def min_alt_rel_m(self, start_s: float, end_s: float) -> float:
        """Lowest height above home between the two times (linear between samples, so at a sample or an end)."""
        times = self._positions[:, 0]
        inside = self._positions[(times > start_s) & (times < end_s), 4]
        ends = [self.at(start_s).alt_rel_m, self.at(end_s).alt_rel_m]
        return float(min(ends + inside.tolist()))


def read_log_path(path: Path | str) -> LogPath:
    """The flown path of a .tlog or .ulg file; re-read only when the file changes."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise LogPathError(f"{path}: not a log this reads: the name must end in {' or '.join(SUFFIXES)}")
    try:
        stat = path.stat()
    except FileNotFoundError:
        raise LogPathError(f"{path}: file not found") from None
    except OSError as exc:
        raise LogPathError(f"{path}: cannot read: {exc.strerror}") from None
    if not path.is_file():
        raise LogPathError(f"{path}: not a file")
    return _read_cached(path.resolve(), stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=4)
def _read_cached(path: Path, _mtime_ns: int, _size: int) -> LogPath:
    try:
        series = _read_tlog(path) if path.suffix.lower() == ".tlog" else _read_ulog(path)
    except LogPathError:
        raise
    except OSError as exc:
        raise LogPathError(f"{path}: cannot read: {exc.strerror}") from None
    except Exception as exc:  # pymavlink and pyulog raise bare exceptions on malformed files
        raise LogPathError(f"{path}: not a readable {path.suffix} log ({' '.join(str(exc).split())})") from None
    return LogPath(path, *series)


def _read_tlog(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    link = mavutil.mavlink_connection(str(path), dialect="ardupilotmega", robust_parsing=True)
    try:
        start = _first_record_time(link)
        if start is None:
            raise LogPathError(f"{path}: no MAVLink records")
        positions, attitudes = [], []
        source = None
        while (message := link.recv_match(type=["GLOBAL_POSITION_INT", "ATTITUDE"])) is not None:
            sender = (message.get_srcSystem(), message.get_srcComponent())
            # tlog stamps are whole microseconds, which pymavlink's float seconds blur: count as the replay does.
            time_s = round((message._timestamp - start) * 1e6) / 1e6
            if message.get_type() == "GLOBAL_POSITION_INT":
                source = source or sender
                if sender == source and (message.lat, message.lon) != (0, 0):  # 0, 0: before the first fix
                    positions.append(
                        (
                            sender,
                            time_s,
                            message.lat / 1e7,
                            message.lon / 1e7,
                            message.alt / 1e3,
                            message.relative_alt / 1e3,
                            message.vx / 100,
                            message.vy / 100,
                            message.vz / 100,
                        )
                    )
            else:
                attitudes.append(
                    (sender, time_s, math.degrees(message.roll), math.degrees(message.pitch), math.degrees(message.yaw))
                )
    finally:
        link.close()
    if not positions:
        raise LogPathError(f"{path}: no GLOBAL_POSITION_INT messages")
    attitudes = [row[1:] for row in attitudes if row[0] == source]
    if not attitudes:
        raise LogPathError(f"{path}: no ATTITUDE messages from system {source[0]} component {source[1]}")
    rows = np.array([row[1:] for row in positions])
    return rows[:, :5], rows[:, [0, 5, 6, 7]], np.array(attitudes)


def _first_record_time(link) -> float | None:
    """Receive time of the first record that decodes, as the replay counts from it."""
    while (message := link.recv_match()) is not None:
        if message.get_type() != "BAD_DATA":
            return message._timestamp
    return None


def _read_ulog(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ulog = ULog(str(path), _ULOG_TOPICS)
    topics = {d.name: d.data for d in ulog.data_list if d.multi_id == 0 and len(d.data["timestamp"])}

    def seconds(data: dict) -> np.ndarray:
        return (data["timestamp"].astype(np.int64) - ulog.start_timestamp) / 1e6

    for topic in ("vehicle_local_position", "vehicle_attitude"):
        if topic not in topics:
            raise LogPathError(f"{path}: no {topic} messages")
    if "vehicle_global_position" in topics:
        glob = topics["vehicle_global_position"]
        times, lat, lon, alt = seconds(glob), glob["lat"], glob["lon"], glob["alt"]
    elif "vehicle_gps_position" in topics:
        gps = topics["vehicle_gps_position"]
        fixed = gps["fix_type"] >= _GPS_FIX_3D
        if "latitude_deg" in gps:  # PX4 >= 1.15 logs degrees and metres
            lat, lon, alt = gps["latitude_deg"], gps["longitude_deg"], gps["altitude_msl_m"]
        else:
            lat, lon, alt = gps["lat"] / 1e7, gps["lon"] / 1e7, gps["alt"] / 1e3
        times, lat, lon, alt = seconds(gps)[fixed], lat[fixed], lon[fixed], alt[fixed]
        if not len(times):
            raise LogPathError(f"{path}: no vehicle_global_position and no 3D fix in vehicle_gps_position")
    else:
        raise LogPathError(f"{path}: no vehicle_global_position or vehicle_gps_position messages")
    local, attitude = topics["vehicle_local_position"], topics["vehicle_attitude"]
    alt = np.asarray(alt, float)
    positions = np.column_stack([times, lat, lon, alt, alt - _home_alt(topics)])
    velocities = np.column_stack([seconds(local), local["vx"], local["vy"], local["vz"]])
    quaternions = np.column_stack([attitude[f"q[{n}]"] for n in range(4)])
    attitudes = np.column_stack([seconds(attitude), _euler_deg(quaternions)])
    return positions.astype(float), velocities.astype(float), attitudes.astype(float)


def _home_alt(topics: dict) -> float:
    home = topics.get("home_position")
    if home is not None and (home["valid_alt"] > 0).any():
        return float(home["alt"][home["valid_alt"] > 0][0])
    return float(topics["vehicle_local_position"]["ref_alt"][-1])


def _euler_deg(q: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) degrees, one row per PX4 [w, x, y, z] body-to-NED quaternion."""
    w, x, y, z = q.T.astype(float)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.degrees(np.column_stack([roll, pitch, yaw]))


def _by_time(rows: np.ndarray) -> np.ndarray:
    rows = np.asarray(rows, float)
    return rows[np.argsort(rows[:, 0], kind="stable")]


def _interp(series: np.ndarray, time_s: float) -> list[float]:
    return [float(np.interp(time_s, series[:, 0], series[:, k])) for k in range(1, series.shape[1])]


def _wrap(angle_deg: float) -> float:
    return (angle_deg + 180.0) % 360.0 - 180.0
