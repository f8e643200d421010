"""A recorded trajectory the simulated vehicle flies instead of its physics: SITL-style replay of a real flight.

A :class:`Playback` is a time-ordered sequence of :class:`PlaybackSample`
poses, interpolated between samples (angles and longitude the short way round)
and held at the end samples outside its span. :class:`PlaybackModel` stands in
for the physics model: its pose follows the playback on the vehicle's clock and
no setpoint, command or thrust moves it, so the whole MAVLink link can be
exercised against a flight that really happened. Fields are plain floats:
sim imports nothing from autonomy, and a caller converts its own records.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable
from dataclasses import dataclass, fields

import numpy as np
import pymap3d

from sim.vehicle.physics import Guidance, MotionLimits, wrap_deg

# Above this height over home a recorded flight counts as airborne: it is armed and in the air.
AIRBORNE_ALT_M = 1.0


@dataclass(frozen=True)
class PlaybackSample:
    """One recorded pose. Degrees, metres, m/s; roll, pitch, yaw as the vehicle reports them (yaw from north)."""

    time_s: float  # on the recording's own clock
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float  # above home, as GLOBAL_POSITION_INT's relative_alt
    vel_ned_mps: tuple[float, float, float]
    roll_deg: float
    pitch_deg: float
    yaw_deg: float
    # The recorded camera: the frames of a replay were taken at these angles, whatever the gimbal is told.
    # Earth frame (yaw from north); None where the recording has no gimbal.
    gimbal_pitch_deg: float | None = None
    gimbal_yaw_deg: float | None = None


class Playback:
    """Time-ordered samples with interpolation; strictly increasing times, every value finite."""

    def __init__(self, samples: Iterable[PlaybackSample]) -> None:
        self.samples = tuple(samples)
        if not self.samples:
            raise ValueError("a playback needs at least one sample")
        for index, sample in enumerate(self.samples):
            _check(index, sample)
            if index and not sample.time_s > self.samples[index - 1].time_s:
                raise ValueError(
                    f"playback sample {index}: time_s {sample.time_s} is not after "
                    f"the previous sample's {self.samples[index - 1].time_s}"
                )
        self._times = [sample.time_s for sample in self.samples]

    def __len__(self) -> int:
        return len(self.samples)

    @property
    def start_s(self) -> float:
        return self.samples[0].time_s

    @property
    def end_s(self) -> float:
        return self.samples[-1].time_s

    @property
    def home(self) -> tuple[float, float, float]:
        """(lat, lon, alt AMSL) of the ground under the first sample: where the recorded flight took off from."""
        first = self.samples[0]
        return first.lat_deg, first.lon_deg, first.alt_amsl_m - first.alt_rel_m

    def at(self, time_s: float) -> PlaybackSample:
        """The pose at ``time_s`` on the recording's clock; the end sample's pose outside the recording."""
        after = bisect.bisect_right(self._times, time_s)
        if after == 0:
            return _interpolate(self.samples[0], self.samples[0], 0.0, time_s)
        if after == len(self.samples):
            return _interpolate(self.samples[-1], self.samples[-1], 0.0, time_s)
        a, b = self.samples[after - 1], self.samples[after]
        return _interpolate(a, b, (time_s - a.time_s) / (b.time_s - a.time_s), time_s)


class PlaybackModel:
    """The vehicle's pose from a playback, in the local NED frame of ``home``, in place of the physics model.

    Vehicle time 0 is recording time ``start_s``. Guidance and thrust are
    ignored: the recording flies the vehicle, whatever the autopilot is told.
    """

    commanded = False  # the flight controller reads this: a disarmed recording does not fall

    def __init__(self, playback: Playback, home: tuple[float, float, float], start_s: float) -> None:
        if not math.isfinite(start_s):
            raise ValueError(f"playback start must be finite, got {start_s}")
        self.playback = playback
        self.home = home
        self.start_s = float(start_s)
        self._elapsed_s = 0.0
        self._place(playback.at(self.start_s))

    @property
    def on_ground(self) -> bool:
        return self.sample.alt_rel_m <= AIRBORNE_ALT_M

    @property
    def landed(self) -> bool:
        return self.on_ground

    @property
    def height_m(self) -> float:
        return self.sample.alt_rel_m

    def step(
        self,
        dt: float,
        guidance: Guidance | None,
        limits: MotionLimits,
        wind_ned: np.ndarray,
        thrust: bool,
    ) -> None:
        self._elapsed_s += dt
        self._place(self.playback.at(self.start_s + self._elapsed_s))

    def _place(self, sample: PlaybackSample) -> None:
        self.sample = sample
        self.position_ned = np.array(
            pymap3d.geodetic2ned(sample.lat_deg, sample.lon_deg, sample.alt_amsl_m, *self.home), dtype=float
        )
        self.velocity_ned = np.array(sample.vel_ned_mps, dtype=float)
        self.roll_deg = sample.roll_deg
        self.pitch_deg = sample.pitch_deg
        self.yaw_deg = sample.yaw_deg
        recorded = sample.gimbal_pitch_deg is not None and sample.gimbal_yaw_deg is not None
        self.recorded_gimbal = (sample.gimbal_pitch_deg, sample.gimbal_yaw_deg) if recorded else None


def _check(index: int, sample: PlaybackSample) -> None:
    for field in fields(PlaybackSample):
        value = getattr(sample, field.name)
        if value is None and field.name.startswith("gimbal_"):
            continue
        values = value if isinstance(value, tuple) else (value,)
        if len(values) != (3 if field.name == "vel_ned_mps" else 1) or not all(
            isinstance(v, (int, float)) and math.isfinite(v) for v in values
        ):
            raise ValueError(f"playback sample {index}: {field.name} must be finite, got {value!r}")
    if not -90.0 <= sample.lat_deg <= 90.0 or not -180.0 <= sample.lon_deg <= 180.0:
        raise ValueError(f"playback sample {index}: lat_deg, lon_deg {sample.lat_deg}, {sample.lon_deg} out of range")


def _interpolate(a: PlaybackSample, b: PlaybackSample, f: float, time_s: float) -> PlaybackSample:
    return PlaybackSample(
        time_s=time_s,
        lat_deg=_lerp(a.lat_deg, b.lat_deg, f),
        lon_deg=_lerp_angle(a.lon_deg, b.lon_deg, f),
        alt_amsl_m=_lerp(a.alt_amsl_m, b.alt_amsl_m, f),
        alt_rel_m=_lerp(a.alt_rel_m, b.alt_rel_m, f),
        vel_ned_mps=tuple(_lerp(va, vb, f) for va, vb in zip(a.vel_ned_mps, b.vel_ned_mps)),
        roll_deg=_lerp_angle(a.roll_deg, b.roll_deg, f),
        pitch_deg=_lerp_angle(a.pitch_deg, b.pitch_deg, f),
        yaw_deg=_lerp_angle(a.yaw_deg, b.yaw_deg, f),
        gimbal_pitch_deg=_lerp_optional(a.gimbal_pitch_deg, b.gimbal_pitch_deg, f, _lerp),
        gimbal_yaw_deg=_lerp_optional(a.gimbal_yaw_deg, b.gimbal_yaw_deg, f, _lerp_angle),
    )


def _lerp_optional(a: float | None, b: float | None, f: float, lerp) -> float | None:
    return None if a is None or b is None else lerp(a, b, f)


def _lerp(a: float, b: float, f: float) -> float:
    return a + f * (b - a)


def _lerp_angle(a: float, b: float, f: float) -> float:
    return wrap_deg(a + f * wrap_deg(b - a))
