"""A run folder read back for the report: the flight, the animals, the events, in metres east and north of home.

Every file is optional but the summary: a run that crashed early still gets a report of what it wrote.
Truth (``world/``) exists only where the world was simulated (the demo, a replay of a rendered scene).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from autonomy.geo import LocalFrame
from autonomy.outputs import layout

TRUTH_FOLDER = "world"
TRUTH_VEHICLE = "vehicle.jsonl"
TRUTH_ANIMALS = "animals.csv"


class RunFolderError(ValueError):
    """The folder is not a run folder, or one of its files cannot be read."""


@dataclass(frozen=True)
class Path2D:
    """Positions over time in metres north and east of home, with a label per sample (mission phase or mode)."""

    time_s: np.ndarray
    north_m: np.ndarray
    east_m: np.ndarray
    height_m: np.ndarray
    label: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.time_s)

    def at(self, time_s: float) -> tuple[float, float] | None:
        """(north, east) at ``time_s``, interpolated; None outside the path's time span."""
        if not len(self) or time_s < self.time_s[0] or time_s > self.time_s[-1]:
            return None
        return float(np.interp(time_s, self.time_s, self.north_m)), float(np.interp(time_s, self.time_s, self.east_m))


@dataclass(frozen=True)
class Geotags:
    """Every geotag of the run (``tracks_geo.csv``), in metres north and east of home."""

    time_s: np.ndarray
    track_id: np.ndarray
    species: tuple[str, ...]
    north_m: np.ndarray
    east_m: np.ndarray
    error_m: np.ndarray
    confident: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)

    def confirmed_ids(self) -> list[int]:
        """The ids that were ever confident, ascending."""
        return [int(i) for i in np.unique(self.track_id[self.confident])]


@dataclass(frozen=True)
class TimedMark:
    """An event worth a marker: a governor intervention, a failsafe."""

    time_s: float
    kind: str
    detail: str


@dataclass(frozen=True)
class FrameTimes:
    """``frames.csv``: one row per processed frame; latency where the run recorded it."""

    frame: np.ndarray
    time_s: np.ndarray
    latency_s: np.ndarray | None


@dataclass(frozen=True)
class RunRecord:
    folder: Path
    summary: dict[str, object]
    home: LocalFrame | None
    standoff_m: float | None
    min_height_m: float | None
    geofence_ne: np.ndarray | None
    vehicle: Path2D | None
    truth_vehicle: Path2D | None
    truth_animals: dict[int, Path2D]
    geotags: Geotags
    frames: FrameTimes
    phases: tuple[tuple[float, str], ...]
    interventions: tuple[TimedMark, ...]
    failsafes: tuple[TimedMark, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)


def read_run(folder: Path | str) -> RunRecord:
    """The run folder ``folder`` read back; RunFolderError when it is not one."""
    folder = Path(folder)
    if not folder.is_dir():
        raise RunFolderError(f"{folder}: no such run folder")
    summary_path = folder / layout.SUMMARY_JSON
    if not summary_path.is_file():
        raise RunFolderError(f"{folder}: not a run folder (no {layout.SUMMARY_JSON})")
    summary = _json_object(summary_path)
    config = _json_object(folder / layout.CONFIG_JSON) if (folder / layout.CONFIG_JSON).is_file() else {}
    events = _json_lines(folder / layout.EVENTS_JSONL)
    notes: list[str] = []
    home = _home(events)
    if home is None:
        notes.append("no home position in events.jsonl: positions are not drawn")
    standoff = config.get("standoff", {}) if isinstance(config.get("standoff"), dict) else {}
    vehicle = _vehicle_csv(folder / layout.VEHICLE_CSV, home) if home else None
    truth = _truth(folder, summary, home) if home else (None, {})
    return RunRecord(
        folder=folder,
        summary=summary,
        home=home,
        standoff_m=_number(standoff.get("min_distance_m")),
        min_height_m=_number(standoff.get("min_agl_m")),
        geofence_ne=_geofence(config, home, notes) if home else None,
        vehicle=vehicle,
        truth_vehicle=truth[0],
        truth_animals=truth[1],
        geotags=_geotags(folder / layout.GEOTAGS_CSV, home),
        frames=_frames(folder / layout.FRAMES_CSV),
        phases=tuple(
            (float(e["time_s"]), str(e["to"]))
            for e in events
            if e.get("kind") == "mode_change" and e.get("source") == "mission" and "to" in e
        ),
        interventions=_interventions(folder / layout.COMMANDS_JSONL),
        failsafes=tuple(
            TimedMark(float(e["time_s"]), str(e["kind"]), str(e.get("reason", e.get("failsafe", ""))))
            for e in events
            if e.get("kind") in ("failsafe", "link_lost")
        ),
        notes=tuple(notes),
    )


def _json_object(path: Path) -> dict:
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunFolderError(f"{path}: not JSON ({exc})") from None
    if not isinstance(value, dict):
        raise RunFolderError(f"{path}: expected a JSON object")
    return value


def _json_lines(path: Path) -> list[dict]:
    """The JSON objects of a JSON-lines file; a torn last line (a crash mid-write) is left out."""
    if not path.is_file():
        return []
    records = []
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise RunFolderError(f"{path}: not UTF-8 text") from None
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if number == len(lines):
                break
            raise RunFolderError(f"{path}:{number}: not JSON") from None
        if isinstance(record, dict):
            records.append(record)
    return records


def _csv_rows(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            return [row for row in csv.DictReader(handle) if None not in row.values()]
    except UnicodeDecodeError:
        raise RunFolderError(f"{path}: not UTF-8 text") from None


def _number(value: object) -> float | None:
    return float(value) if isinstance(value, (int, float)) and math.isfinite(value) else None


def _home(events: list[dict]) -> LocalFrame | None:
    for event in events:
        home = event.get("home")
        if event.get("kind") == "mode_change" and isinstance(home, list) and len(home) == 3:
            return LocalFrame(float(home[0]), float(home[1]), float(home[2]))
    return None


def _geofence(config: dict, home: LocalFrame, notes: list[str]) -> np.ndarray | None:
    from autonomy.mission import load_profile

    profile_name = config.get("app", {}).get("profile") if isinstance(config.get("app"), dict) else None
    if not profile_name:
        return None
    try:
        profile = load_profile(profile_name)
    except (OSError, ValueError) as exc:
        notes.append(f"geofence not drawn: {exc}")
        return None
    lat_lon = np.array(profile.geofence_lat_lon(home))
    ned = home.to_ned_many(lat_lon[:, 0], lat_lon[:, 1], np.full(len(lat_lon), home.alt_amsl_m))
    return ned[:, :2]


def _path(
    rows: list[dict], home: LocalFrame, time_key: str, lat: str, lon: str, alt: str, height: str, label: str
) -> Path2D | None:
    if not rows:
        return None
    times = np.array([float(r[time_key]) for r in rows])
    ned = home.to_ned_many([float(r[lat]) for r in rows], [float(r[lon]) for r in rows], [float(r[alt]) for r in rows])
    return Path2D(
        times,
        ned[:, 0],
        ned[:, 1],
        np.array([float(r[height]) for r in rows]),
        tuple(str(r.get(label, "")) for r in rows),
    )


def _vehicle_csv(path: Path, home: LocalFrame) -> Path2D | None:
    return _path(_csv_rows(path), home, "time_s", "lat", "lon", "alt_amsl", "height_m", "phase")


def _truth(folder: Path, summary: dict, home: LocalFrame) -> tuple[Path2D | None, dict[int, Path2D]]:
    """The true vehicle and animal paths: the demo's ``world/``, or the rendered scene a replay was scored on."""
    world = folder / TRUTH_FOLDER
    if world.is_dir():
        vehicle = _path(_json_lines(world / TRUTH_VEHICLE), home, "time_s", "lat", "lon", "alt_amsl", "alt_agl", "mode")
        return vehicle, _animal_paths(world / TRUTH_ANIMALS, home, "alt")
    scene = summary.get("truth_scene")
    if isinstance(scene, str) and Path(scene).is_dir():
        telemetry = _json_lines(Path(scene) / "telemetry.jsonl")
        vehicle = _path(telemetry, home, "time_s", "lat", "lon", "alt_amsl_m", "alt_rel_m", "frame")
        return vehicle, _animal_paths(Path(scene) / TRUTH_ANIMALS, home, "alt_amsl_m")
    return None, {}


def _animal_paths(path: Path, home: LocalFrame, alt: str) -> dict[int, Path2D]:
    by_animal: dict[int, list[dict]] = {}
    for row in _csv_rows(path):
        by_animal.setdefault(int(row["animal_id"]), []).append({**row, "height": "0"})
    return {
        animal: _path(rows, home, "time_s", "lat", "lon", alt, "height", "species")
        for animal, rows in sorted(by_animal.items())
    }


def _geotags(path: Path, home: LocalFrame | None) -> Geotags:
    rows = _csv_rows(path)
    if home is not None and rows:
        ned = home.to_ned_many(
            [float(r["lat"]) for r in rows], [float(r["lon"]) for r in rows], [float(r["alt"]) for r in rows]
        )
    else:
        ned = np.zeros((len(rows), 3))
    return Geotags(
        time_s=np.array([float(r["time_s"]) for r in rows]),
        track_id=np.array([int(r["track_id"]) for r in rows], dtype=np.int64),
        species=tuple(r["species"] for r in rows),
        north_m=ned[:, 0],
        east_m=ned[:, 1],
        error_m=np.array([float(r["error_m"]) for r in rows]),
        confident=np.array([r["confident"] == "1" for r in rows], dtype=bool),
    )


def _frames(path: Path) -> FrameTimes:
    rows = _csv_rows(path)
    latency = None
    if rows and "latency_s" in rows[0]:
        latency = np.array([float(r["latency_s"]) for r in rows])
    return FrameTimes(
        np.array([int(r["frame"]) for r in rows], dtype=np.int64), np.array([float(r["time_s"]) for r in rows]), latency
    )


def _interventions(path: Path) -> tuple[TimedMark, ...]:
    """Setpoints the governor changed: every command whose action was not ``pass``."""
    return tuple(
        TimedMark(float(c["time_s"]), str(c.get("action")), "; ".join(map(str, c.get("reasons", []))))
        for c in _json_lines(path)
        if c.get("kind") == "setpoint" and c.get("action") not in (None, "pass")
    )
