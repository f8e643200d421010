"""Telemetry made up from a ``synthetic:`` SPEC, for footage flown without a log.

``synthetic:lat=…,lon=…,alt=…,heading=…,pitch=…[,yaw=…,speed=…,course=…,hfov=…,ground=…]`` is a
vehicle ``alt`` metres above the ground, level, nose at ``heading``, hovering (``speed`` 0, the default)
or flying a straight line at ``speed`` m/s along ``course`` (default: ``heading``, nose first). The
camera sits at gimbal ``pitch`` (degrees, negative down) and ``yaw`` relative to the nose. ``ground`` is
the ground's height above mean sea level (default 0): it only shifts ``alt_amsl_m``, and matters where
a terrain model or a scene's truth is given in AMSL. ``hfov`` overrides ``camera.hfov_deg``.
"""

from __future__ import annotations

import math

from pydantic import Field, ValidationError

from perception.configuration import ConfigError, StrictModel, format_validation_error

from autonomy.geo import LocalFrame
from autonomy.telemetry.validation import RawFields, build_state
from autonomy.types import GimbalFrame, VehicleState

SYNTHETIC_PREFIX = "synthetic:"
FLIGHT_MODE = "SYNTHETIC"


def _angle(description: str, *default: float | None):
    """A field in degrees within +-360; required unless a default is given."""
    return Field(*default, ge=-360.0, le=360.0, allow_inf_nan=False, description=description)


class SyntheticSpec(StrictModel):
    lat: float = Field(ge=-90.0, le=90.0, allow_inf_nan=False, description="latitude at t = 0, degrees")
    lon: float = Field(ge=-180.0, le=180.0, allow_inf_nan=False, description="longitude at t = 0, degrees")
    alt: float = Field(gt=0.0, le=1000.0, allow_inf_nan=False, description="height above the ground, metres")
    heading: float = _angle("where the nose points, degrees clockwise from north")
    pitch: float = Field(
        ge=-90.0, le=30.0, allow_inf_nan=False, description="gimbal pitch, degrees, negative down (-90 straight down)"
    )
    yaw: float = _angle("gimbal yaw relative to the nose, degrees clockwise", 0.0)
    speed: float = Field(0.0, ge=0.0, le=40.0, allow_inf_nan=False, description="ground speed, m/s (0: hovering)")
    course: float | None = _angle("direction of travel, degrees clockwise from north (default: heading)", None)
    hfov: float | None = Field(
        None,
        ge=1.0,
        le=179.0,
        allow_inf_nan=False,
        description="horizontal field of view, degrees; overrides camera.hfov_deg",
    )
    ground: float = Field(
        0.0, ge=-500.0, le=9000.0, allow_inf_nan=False, description="height of the ground above mean sea level, metres"
    )


def parse_synthetic_spec(spec: str) -> SyntheticSpec:
    """The typed settings of ``synthetic:key=value,...``; a ConfigError (one line, naming the key) otherwise."""
    if not spec.startswith(SYNTHETIC_PREFIX):
        raise ConfigError(f"{spec!r}: a synthetic SPEC starts with {SYNTHETIC_PREFIX!r}")
    values: dict[str, str] = {}
    for part in spec[len(SYNTHETIC_PREFIX) :].split(","):
        key, equals, value = (text.strip() for text in part.partition("="))
        if not part.strip():
            raise ConfigError(f"{spec}: an empty entry between commas; write key=value,key=value")
        if not key:
            raise ConfigError(f"{spec}: {part.strip()!r} is not key=value")
        if not equals or not value:
            raise ConfigError(f"{spec}: {key}: no value; write {key}=VALUE")
        if key in values:
            raise ConfigError(f"{spec}: {key}: given twice")
        values[key] = value
    try:
        settings = SyntheticSpec.model_validate(values)
    except ValidationError as exc:
        problems = (line.removeprefix(f"{spec}: ") for line in format_validation_error(spec, exc).splitlines())
        raise ConfigError(f"{spec}: {'; '.join(problems)}") from None
    if settings.lat == 0.0 and settings.lon == 0.0:
        # autopilots report 0, 0 before their first fix, so telemetry reads it as no position at all
        raise ConfigError(f"{spec}: lat, lon: 0, 0 means 'no GPS fix'; give the footage's real position")
    return settings


class SpecTelemetry:
    """VehicleStates of a ``synthetic:`` SPEC at any time t (seconds; t = 0 is the position given)."""

    def __init__(self, spec: SyntheticSpec) -> None:
        self.spec = spec
        course = math.radians(spec.heading if spec.course is None else spec.course)
        self._velocity_ne = (spec.speed * math.cos(course), spec.speed * math.sin(course))
        self._origin = LocalFrame(spec.lat, spec.lon, spec.ground + spec.alt)

    def state_at(self, time_s: float) -> VehicleState:
        spec = self.spec
        north, east = (v * time_s for v in self._velocity_ne)
        lat, lon, _ = self._origin.to_geodetic(north, east, 0.0)
        return build_state(
            RawFields(
                time_s=time_s,
                lat_deg=lat,
                lon_deg=lon,
                # level flight at a constant height: not the tangent plane's, which rises off the curved Earth
                alt_amsl_m=spec.ground + spec.alt,
                alt_rel_m=spec.alt,
                vel_ned_mps=(*self._velocity_ne, 0.0),
                roll_deg=0.0,
                pitch_deg=0.0,
                yaw_deg=spec.heading,
                gimbal_roll_deg=0.0,
                gimbal_pitch_deg=spec.pitch,
                gimbal_yaw_deg=spec.yaw,
                gimbal_frame=GimbalFrame.VEHICLE,
                flight_mode=FLIGHT_MODE,
                armed=True,
            )
        )
