"""Settings of the per-run output folder and its logs."""

from __future__ import annotations

from pydantic import Field

from perception.configuration import StrictModel


class OutputsConfig(StrictModel):
    flush_interval_s: float = Field(
        0.5,
        gt=0.0,
        le=1.0,
        description="append files are flushed and fsync'd at least this often (a crash loses at most this much)",
    )
    geoid_separation_m: float = Field(
        -15.0,
        ge=-110.0,
        le=90.0,
        description=(
            "geoid height N (EGM96 above the WGS84 ellipsoid) at the mission area, so h = H_msl + N; "
            "-15 approximates Ol Pejeta, Kenya: set it for your area"
        ),
    )
    log_max_bytes: int = Field(
        10_000_000,
        ge=10_000,
        le=1_000_000_000,
        description="a JSON-lines log file rotates when it would exceed this size",
    )
    log_backup_count: int = Field(5, ge=1, le=100, description="rotated log files kept beside the current one")
