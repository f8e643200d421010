"""File names of a run folder ``runs/<name>/`` and the geotag CSV columns."""

from __future__ import annotations

import time
from pathlib import Path

TRACKS_GEOJSON = "tracks.geojson"
GEOTAGS_CSV = "tracks_geo.csv"
TRACKS_MOT = "tracks.txt"
EVENTS_JSONL = "events.jsonl"
COMMANDS_JSONL = "commands.jsonl"
SUMMARY_JSON = "summary.json"
MANIFEST_JSON = "manifest.json"
CONFIG_JSON = "config.json"
FRAMES_CSV = "frames.csv"
VEHICLE_CSV = "vehicle.csv"
# Every track of every frame, tentative ones too, and the windows detected on it: what annotated.mp4 draws.
FRAME_TRACKS_TXT = "frame_tracks.txt"
WINDOWS_CSV = "windows.csv"
WINDOW_COLUMNS = ("frame", "x", "y", "width", "height", "kind")
LOG_JSONL = "log.jsonl"

GEOTAG_COLUMNS = ("time_s", "track_id", "species", "lat", "lon", "alt", "error_m", "confident")
FRAME_COLUMNS = ("frame", "time_s", "latency_s")
# The vehicle as the app saw it, once a control step: what the post-flight map draws as the flown path.
VEHICLE_COLUMNS = (
    "time_s",
    "lat",
    "lon",
    "alt_amsl",
    "height_m",
    "yaw_deg",
    "gimbal_pitch_deg",
    "gimbal_yaw_deg",
    "flight_mode",
    "phase",
)

ALTITUDE_DATUM_MSL = "EGM96 mean sea level"
ALTITUDE_DATUM_HAE = "WGS84 ellipsoid"


def format_time_s(time_s: float) -> str:
    """The one spelling of a run-clock time, so CSV files can be joined on it."""
    return f"{time_s:.3f}"


def create_run_folder(root: Path | str, prefix: str = "run", moment: float | None = None) -> Path:
    """A new folder ``root/<prefix>-YYYYmmdd-HHMMSS`` (local time of ``moment``, default now), created here.

    Starts within the same second get ``-2``, ``-3``, ... appended. The folder is claimed by
    creating it, so two processes starting together can never share one.
    """
    stem = time.strftime(f"{prefix}-%Y%m%d-%H%M%S", time.localtime(moment))
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    for number in range(1, 10_000):
        folder = root / (stem if number == 1 else f"{stem}-{number}")
        try:
            folder.mkdir()
            return folder
        except FileExistsError:
            continue
    raise FileExistsError(f"{root}: every run folder name for {stem} is taken")
