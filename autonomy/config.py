"""The application's one configuration schema, composed from each layer's settings."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field

from perception.camera import CameraConfig
from perception.configuration import StrictModel, load_yaml
from perception.detector.config import DetectorConfig
from perception.tracker.config import TrackerConfig

DEFAULT_CONFIG_PATH = Path(__file__).resolve().parent.parent / "configs" / "default.yaml"


class AppConfig(StrictModel):
    camera: CameraConfig = Field(default_factory=CameraConfig, description="camera intrinsics")
    detector: DetectorConfig = Field(default_factory=DetectorConfig, description="object detector")
    tracker: TrackerConfig = Field(default_factory=TrackerConfig, description="WildLive tracker")


def load_config(path: Path | str | None = None) -> AppConfig:
    """Load a configuration file; without one, the schema's defaults."""
    if path is None:
        return AppConfig()
    return load_yaml(path, AppConfig)
