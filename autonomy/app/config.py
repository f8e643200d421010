"""Settings of the onboard application: where its inputs come from and how fast it runs."""

from __future__ import annotations

from pydantic import Field

from perception.configuration import StrictModel


class AppSettings(StrictModel):
    source: str = Field("0", min_length=1, description="camera: device index, video file, image folder or rtsp:// URL")
    mavlink_url: str = Field(
        "udpin://0.0.0.0:14540",
        min_length=1,
        description="MAVSDK connection URL, e.g. udpin://0.0.0.0:14540 or serial:///dev/ttyACM0:57600",
    )
    profile: str = Field(
        "configs/missions/follow_herd.yaml",
        min_length=1,
        description="mission profile YAML, or the name of a profile shipped in configs/missions/, e.g. orbit",
    )
    run_dir: str = Field("runs", min_length=1, description="folder that receives one run folder per start")
    connect_timeout_s: float = Field(30.0, gt=0.0, le=600.0, description="give up when no autopilot is heard this long")
    command_timeout_s: float = Field(
        3.0, gt=0.0, le=30.0, description="a MAVSDK command without an answer fails after this"
    )
    auto_arm: bool = Field(False, description="arm the vehicle at start (simulation); False waits for the pilot to arm")
    control_rate_hz: float = Field(10.0, ge=2.0, le=50.0, description="mission, governor and setpoint rate")
    geotag_height_m: float = Field(
        1.0,
        ge=0.0,
        le=10.0,
        description="height above ground of the point geotagged (a box centre lies about mid-body)",
    )
    max_animal_speed_mps: float = Field(
        8.0,
        gt=0.0,
        le=40.0,
        description="ground speeds above this are geotag noise: clamped before the governor extrapolates a track "
        "(at most standoff.cruise_speed_mps, so that an escape can outrun it)",
    )
    herd_fresh_s: float = Field(
        2.0,
        gt=0.0,
        le=60.0,
        description="tracks seen this recently count as the herd (the governor avoids every "
        "track for standoff.memory_s)",
    )
    herd_min_age_s: float = Field(
        1.0,
        ge=0.0,
        le=60.0,
        description="a track counts towards the herd once tracked this long (a brief false positive never does)",
    )
    search_gimbal_pitch_deg: float = Field(
        -25.0, ge=-90.0, le=0.0, description="gimbal pitch while no herd is in view (yaw follows the vehicle)"
    )
    worker_nice: int = Field(
        5,
        ge=0,
        le=19,
        description="niceness added to the camera and perception threads, so the control loop runs first",
    )
    resume_after_pilot_hold: bool = Field(
        False,
        description="re-enter offboard after a hold the pilot (or autopilot) chose with the link healthy; "
        "False leaves the vehicle to them for the rest of the run",
    )
    return_alt_agl_m: float = Field(
        100.0,
        ge=5.0,
        le=500.0,
        description="the governed return home climbs to this height above home ground first (never descends to it)",
    )
    perception_restart_s: float = Field(
        0.5, ge=0.0, le=60.0, description="pause before a failed perception worker is restarted"
    )
