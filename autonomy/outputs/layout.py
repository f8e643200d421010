"""File names of a run folder ``runs/<name>/`` and the geotag CSV columns."""

from __future__ import annotations

TRACKS_GEOJSON = "tracks.geojson"
GEOTAGS_CSV = "tracks_geo.csv"
TRACKS_MOT = "tracks.txt"
EVENTS_JSONL = "events.jsonl"
SUMMARY_JSON = "summary.json"
MANIFEST_JSON = "manifest.json"
CONFIG_JSON = "config.json"
FRAMES_CSV = "frames.csv"
LOG_JSONL = "log.jsonl"

GEOTAG_COLUMNS = ("time_s", "track_id", "species", "lat", "lon", "alt", "error_m", "confident")
FRAME_COLUMNS = ("frame", "time_s")

ALTITUDE_DATUM_MSL = "EGM96 mean sea level"
ALTITUDE_DATUM_HAE = "WGS84 ellipsoid"


def format_time_s(time_s: float) -> str:
    """The one spelling of a run-clock time, so CSV files can be joined on it."""
    return f"{time_s:.3f}"
