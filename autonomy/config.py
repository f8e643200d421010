"""The application's one configuration schema, composed from each layer's settings."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TypeVar

from pydantic import BaseModel, Field, model_validator

from configs import shipped
from perception.camera import CameraConfig
from perception.configuration import ConfigError, StrictModel, load_yaml, validate_mapping
from perception.detector.config import DetectorConfig
from perception.pipeline.config import PipelineConfig
from perception.tracker.config import TrackerConfig

from autonomy.app.config import AppSettings
from autonomy.export.config import ExportConfig
from autonomy.failsafe import FailsafeConfig
from autonomy.gcs import GcsConfig
from autonomy.preflight.config import PreflightConfig
from autonomy.security.config import SecurityConfig
from autonomy.outputs.config import OutputsConfig
from autonomy.geotag import GeotagConfig
from autonomy.gimbal import GimbalConfig
from autonomy.standoff import StandoffConfig

DEFAULT_CONFIG_PATH = shipped("default.yaml")


class AppConfig(StrictModel):
    camera: CameraConfig = Field(default_factory=CameraConfig, description="camera intrinsics")
    detector: DetectorConfig = Field(default_factory=DetectorConfig, description="object detector")
    tracker: TrackerConfig = Field(default_factory=TrackerConfig, description="WildLive tracker")
    pipeline: PipelineConfig = Field(
        default_factory=PipelineConfig,
        description="camera-rate decode, detect and track pipeline (the onboard app and wildlive track)",
    )
    outputs: OutputsConfig = Field(default_factory=OutputsConfig, description="per-run output folder and logs")
    export: ExportConfig = Field(default_factory=ExportConfig, description="exports to TAK (CoT) and EarthRanger")
    geotag: GeotagConfig = Field(default_factory=GeotagConfig, description="pixel to ground geotagging")
    standoff: StandoffConfig = Field(default_factory=StandoffConfig, description="SafetyGovernor standoff limits")
    gimbal: GimbalConfig = Field(default_factory=GimbalConfig, description="gimbal pointing at the herd")
    app: AppSettings = Field(
        default_factory=AppSettings, description="onboard service: camera, MAVLink, mission, rates"
    )
    failsafe: FailsafeConfig = Field(default_factory=FailsafeConfig, description="companion-computer failsafes")
    preflight: PreflightConfig = Field(default_factory=PreflightConfig, description="wildlive preflight thresholds")
    security: SecurityConfig = Field(default_factory=SecurityConfig, description="MAVLink 2 message signing")
    gcs: GcsConfig = Field(default_factory=GcsConfig, description="tracking status and counts sent to the GCS")

    @model_validator(mode="after")
    def _governor_outruns_the_animals_it_is_told_of(self) -> "AppConfig":
        # An escape needs at least the speed of the fastest animal the app passes on.
        if self.app.max_animal_speed_mps > self.standoff.cruise_speed_mps:
            raise ValueError(
                f"app.max_animal_speed_mps ({self.app.max_animal_speed_mps:g}) is above standoff.cruise_speed_mps "
                f"({self.standoff.cruise_speed_mps:g}): the governor could not outrun an animal that fast"
            )
        return self


def load_config(path: Path | str | None = None) -> AppConfig:
    """Load a configuration file; without one, the schema's defaults."""
    if path is None:
        return AppConfig()
    return load_yaml(path, AppConfig)


M = TypeVar("M", bound=BaseModel)


def override(config: M, updates: Mapping[str, object], source: str = "command line") -> M:
    """``config`` with ``updates`` applied, validated as a configuration file's values are.

    Keys are dotted paths (``"app.control_rate_hz"``). ``model_copy(update=...)``
    would skip validation, so an out-of-range override would reach the app; here
    it is a ConfigError naming the key, as the same value in the YAML file is.
    What the file left unset stays unset (the camera size, say, is then taken
    from the frames).
    """
    data = config.model_dump(exclude_unset=True)
    for key, value in updates.items():
        *parents, leaf = key.split(".")
        if not _in_schema(config, [*parents, leaf]):
            raise ConfigError(f"{source}: {key}: unknown key")
        section = data
        for part in parents:
            child = section.get(part)
            section[part] = child.model_dump(exclude_unset=True) if isinstance(child, BaseModel) else child or {}
            section = section[part]
        section[leaf] = value
    return validate_mapping(data, type(config), source)


def _in_schema(config: BaseModel, path: list[str]) -> bool:
    node: object = config
    for part in path:
        if not isinstance(node, BaseModel) or part not in type(node).model_fields:
            return False
        node = getattr(node, part)
    return True
