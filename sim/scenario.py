"""Scenario schema for the synthetic aerial world.

A scenario fixes everything a render needs: the geodetic origin of the flat
ground, the camera intrinsics, the sun and ground texture, the herds and the
camera trajectory. Load one with :func:`load_scenario`, by file or by the name
of a shipped scenario (``herd_crossing``); errors name the file and the key
path.

A ``log`` trajectory flies the path of an autopilot log; its ``path`` is
relative to the scenario file, and ``origin: from_log`` puts the scenario's
origin at the log's first position, on the ground of its home.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Union

import pymap3d
import yaml
from pydantic import Field, ValidationError, ValidationInfo, field_validator, model_validator

from configs import locate
from perception.camera import CameraConfig
from perception.configuration import ConfigError, StrictModel, format_validation_error, read_yaml_mapping
from sim.log_path import LogPath, read_log_path

Species = Literal["zebra", "giraffe", "elephant"]
Behaviour = Literal["walk", "graze", "run"]


class OriginConfig(StrictModel):
    lat_deg: float = Field(0.02, ge=-89.0, le=89.0, description="latitude of the local ENU origin")
    lon_deg: float = Field(36.90, ge=-180.0, le=180.0, description="longitude of the local ENU origin")
    ground_alt_amsl_m: float = Field(
        1780.0, ge=-500.0, le=9000.0, description="altitude of the flat ground plane above sea level"
    )


class GroundConfig(StrictModel):
    sun_azimuth_deg: float = Field(
        135.0, ge=0.0, lt=360.0, description="direction the sun shines from, clockwise from north"
    )
    sun_elevation_deg: float = Field(55.0, ge=10.0, le=90.0, description="sun elevation above the horizon")
    bush_density_per_ha: float = Field(35.0, ge=0.0, le=400.0, description="bushes per hectare of ground")
    soil_fraction: float = Field(0.25, ge=0.0, le=0.9, description="fraction of the ground that is bare soil")


class HerdConfig(StrictModel):
    species: Species = Field(description="zebra, giraffe or elephant")
    count: int = Field(ge=1, le=200, description="number of animals in the herd")
    center_east_m: float = Field(0.0, ge=-5000.0, le=5000.0, description="herd centre east of the origin")
    center_north_m: float = Field(0.0, ge=-5000.0, le=5000.0, description="herd centre north of the origin")
    spread_m: float = Field(10.0, gt=0.0, le=500.0, description="radius the herd starts within")
    heading_deg: float = Field(0.0, ge=0.0, lt=360.0, description="travel direction, clockwise from north")
    behaviour: Behaviour = Field("walk", description="dominant behaviour: walk, graze or run")
    speed_m_s: float | None = Field(
        None, gt=0.0, le=15.0, description="herd travel speed; the species default when omitted"
    )
    goal_east_m: float | None = Field(
        None, ge=-5000.0, le=5000.0, description="travel towards this point (east) instead of a fixed heading"
    )
    goal_north_m: float | None = Field(
        None, ge=-5000.0, le=5000.0, description="travel towards this point (north) instead of a fixed heading"
    )

    @model_validator(mode="after")
    def _goal_pair(self) -> "HerdConfig":
        if (self.goal_east_m is None) != (self.goal_north_m is None):
            raise ValueError("goal_east_m and goal_north_m must be given together")
        return self


class _GimbalFields(StrictModel):
    alt_rel_m: float = Field(60.0, ge=2.0, le=1000.0, description="flight height above the ground")
    gimbal_pitch_deg: float = Field(
        -90.0, ge=-90.0, le=-20.0, description="gimbal pitch in the earth frame; -90 looks straight down"
    )


class HoverTrajectory(_GimbalFields):
    kind: Literal["hover"] = Field(description="hold one position")
    east_m: float = Field(0.0, ge=-5000.0, le=5000.0, description="position east of the origin")
    north_m: float = Field(0.0, ge=-5000.0, le=5000.0, description="position north of the origin")
    yaw_deg: float = Field(0.0, ge=0.0, lt=360.0, description="vehicle and gimbal yaw, clockwise from north")


class LinearTrajectory(_GimbalFields):
    kind: Literal["linear"] = Field(description="fly a straight line at constant speed")
    east_m: float = Field(0.0, ge=-5000.0, le=5000.0, description="start position east of the origin")
    north_m: float = Field(0.0, ge=-5000.0, le=5000.0, description="start position north of the origin")
    course_deg: float = Field(90.0, ge=0.0, lt=360.0, description="direction of travel, clockwise from north")
    speed_m_s: float = Field(5.0, ge=0.0, le=30.0, description="ground speed")
    gimbal_yaw_deg: float | None = Field(
        None, ge=0.0, lt=360.0, description="gimbal yaw in the earth frame; the course when omitted"
    )


class OrbitTrajectory(_GimbalFields):
    kind: Literal["orbit"] = Field(description="circle a point, camera aimed at it")
    center_east_m: float = Field(0.0, ge=-5000.0, le=5000.0, description="orbit centre east of the origin")
    center_north_m: float = Field(0.0, ge=-5000.0, le=5000.0, description="orbit centre north of the origin")
    radius_m: float = Field(40.0, gt=0.0, le=2000.0, description="orbit radius")
    rate_deg_s: float = Field(8.0, ge=-90.0, le=90.0, description="angular rate; positive is clockwise seen from above")
    start_bearing_deg: float = Field(
        180.0, ge=0.0, lt=360.0, description="bearing from the centre to the vehicle at t=0"
    )
    gimbal_pitch_deg: float | None = Field(  # type: ignore[assignment]
        None, ge=-90.0, le=-20.0, description="gimbal pitch; aimed at the centre when omitted"
    )


_MIN_LOG_HEIGHT_M = 2.0  # the lowest flight height the other trajectories allow
_MAX_LOCAL_M = 5000.0  # as far from the origin as herds and the other trajectories may be


class LogTrajectory(StrictModel):
    kind: Literal["log"] = Field(description="fly the path of an autopilot log (.tlog or .ulg)")
    path: str = Field(
        min_length=1,
        max_length=4096,
        description="the .tlog or .ulg file; a relative path is relative to the scenario file",
    )
    start_s: float = Field(
        0.0,
        ge=0.0,
        le=86400.0,
        description="seconds into the log (as the replay of that log counts them) of scene time 0",
    )
    gimbal_pitch_deg: float = Field(
        -90.0, ge=-90.0, le=-20.0, description="camera pitch relative to the body, fixed; -90 looks straight down"
    )
    gimbal_yaw_deg: float = Field(
        0.0, ge=-180.0, le=180.0, description="camera yaw relative to the nose, fixed, clockwise"
    )

    @field_validator("path")
    @classmethod
    def _readable_log(cls, value: str, info: ValidationInfo) -> str:
        path = Path(value).expanduser()
        if not path.is_absolute():
            path = Path((info.context or {}).get("scenario_dir", ".")) / path
        read_log_path(path)
        return str(path.resolve())

    @field_validator("start_s")
    @classmethod
    def _inside_log(cls, value: float, info: ValidationInfo) -> float:
        if "path" in info.data:  # else the path's own error says why
            log = read_log_path(info.data["path"])
            if not log.start_s <= value < log.end_s:
                raise ValueError(f"the log covers {log.start_s:.3f}..{log.end_s:.3f} s, so start_s must be inside it")
        return value

    @property
    def log(self) -> LogPath:
        return read_log_path(self.path)


Trajectory = Annotated[
    Union[HoverTrajectory, LinearTrajectory, OrbitTrajectory, LogTrajectory], Field(discriminator="kind")
]


class Scenario(StrictModel):
    name: str = Field(min_length=1, max_length=80, description="short scenario name")
    description: str = Field("", max_length=2000, description="what the scenario shows")
    seed: int = Field(0, ge=0, le=2**31 - 1, description="random seed for ground, herds and behaviour")
    duration_s: float = Field(10.0, gt=0.0, le=600.0, description="length of the default render")
    origin: OriginConfig = Field(
        default_factory=OriginConfig,
        description="geodetic origin of the ground; from_log: a log trajectory's first position, on its home's ground",
    )
    camera: CameraConfig = Field(default_factory=CameraConfig, description="camera intrinsics")
    ground: GroundConfig = Field(default_factory=GroundConfig, description="ground texture and sun")
    trajectory: Trajectory = Field(description="camera trajectory: hover, linear, orbit or log")
    herds: list[HerdConfig] = Field(min_length=1, max_length=50, description="herds in the world")

    @model_validator(mode="before")
    @classmethod
    def _origin_from_log(cls, data: Any, info: ValidationInfo) -> Any:
        if not (isinstance(data, dict) and data.get("origin") == "from_log"):
            return data
        trajectory = data.get("trajectory")
        if not (isinstance(trajectory, dict) and trajectory.get("kind") == "log"):
            return data  # the origin's own check says why
        try:
            log = LogTrajectory.model_validate(trajectory, context=info.context).log
        except ValidationError:
            # Validating the trajectory in its place names the problem with its key path.
            return {key: value for key, value in data.items() if key != "origin"}
        lat, lon, ground = log.home
        return {**data, "origin": {"lat_deg": lat, "lon_deg": lon, "ground_alt_amsl_m": ground}}

    @field_validator("origin", mode="before")
    @classmethod
    def _from_log_needs_a_log(cls, origin: Any) -> Any:
        if origin == "from_log":
            raise ValueError("from_log needs a trajectory of kind log")
        return origin

    @field_validator("trajectory")
    @classmethod
    def _log_covers_the_scene(cls, trajectory, info: ValidationInfo):
        if not isinstance(trajectory, LogTrajectory) or "duration_s" not in info.data:
            return trajectory
        log, start = trajectory.log, trajectory.start_s
        end = start + info.data["duration_s"]
        if end > log.end_s:
            raise ValueError(f"start_s + duration_s = {end:.3f} s runs past the end of the log at {log.end_s:.3f} s")
        origin = info.data.get("origin")
        for time_s in (start, end) if origin is not None else ():
            fix = log.at(time_s)
            east, north, _ = pymap3d.geodetic2enu(
                fix.lat_deg,
                fix.lon_deg,
                origin.ground_alt_amsl_m,
                origin.lat_deg,
                origin.lon_deg,
                origin.ground_alt_amsl_m,
            )
            if max(abs(east), abs(north)) > _MAX_LOCAL_M:
                raise ValueError(
                    f"the log at {time_s:.3f} s is {east / 1000:.1f} km east, {north / 1000:.1f} km "
                    f"north of the origin: put the origin near the log, or use origin: from_log"
                )
        lowest = log.min_alt_rel_m(start, end)
        if lowest < _MIN_LOG_HEIGHT_M:
            raise ValueError(
                f"the log flies {lowest:.2f} m above home between {start:.3f} and {end:.3f} s: "
                f"a camera needs at least {_MIN_LOG_HEIGHT_M:g} m above the ground"
            )
        return trajectory

    @property
    def frame_count(self) -> int:
        return max(1, round(self.duration_s * self.camera.fps))

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.model_dump(mode="json"), sort_keys=False)


def load_scenario(scenario: Path | str) -> Scenario:
    """Read a scenario YAML file, or the shipped scenario of a name; errors name the file and the key path."""
    path = locate(scenario, "scenarios")
    try:
        return Scenario.model_validate(read_yaml_mapping(path), context={"scenario_dir": path.parent})
    except ValidationError as exc:
        raise ConfigError(format_validation_error(str(path), exc)) from None
