"""Tracker settings; every constant of the method is a value here."""

from __future__ import annotations

from pydantic import Field

from perception.configuration import StrictModel


class TrackerConfig(StrictModel):
    points_per_track: int = Field(5, ge=1, le=100, description="Harris corners per animal (N)")
    lk_max_level: int = Field(5, ge=0, le=8, description="pyramidal LK maximum level")
    lk_window: int = Field(21, ge=5, le=101, description="LK window size in pixels")
    windows_per_frame: int = Field(1, ge=1, le=64, description="re-detection windows per frame (24 = full 4K frame)")
    window_size: int = Field(640, ge=64, le=4096, description="re-detection window size in pixels")
