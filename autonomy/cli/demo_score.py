"""Score a closed-loop run folder against the simulator's truth in its ``world/`` folder.

Reads only files, so anyone can re-check a demo's summary:

* ``tracks.txt`` (confident tracks, MOT) and ``world/gt.txt`` (true boxes):
  animals in view and confirmed, matched per frame by IoU;
* ``tracks_geo.csv`` + ``frames.csv``: each confident geotag is tied to its
  frame's track box, hence to a true animal in ``world/animals.csv``; its
  horizontal error is divided by the true slant range from the vehicle
  (``world/vehicle.jsonl``, interpolated to the geotag time);
* ``world/vehicle.jsonl`` + ``world/animals.csv``: the horizontal distance to
  the nearest animal while airborne, and the height above ground from the
  moment the take-off first reaches the minimum height to the start of the
  return (from ``events.jsonl``): take-off and landing at home must pass below it;
* identity: ``idf1`` and ``mota`` of ``tracks.txt`` against ``world/gt.txt``
  (IoU 0.5, the project's evaluation), ``ids_per_animal`` (the confirmed track
  ids that each animal in view got) and ``exported_animals`` (the entries the
  CoT and EarthRanger exports of this folder hold): a run that confirms every
  animal under a new id every few seconds shows a TAK user hundreds of animals.
"""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pymap3d

from perception.evaluation import evaluate_files

from autonomy.export.config import CotConfig
from autonomy.export.cot import run_cot_events
from autonomy.export.earthranger import run_observations
from autonomy.export.sightings import read_run
from autonomy.standoff import StandoffConfig

MATCH_IOU = 0.3
IDENTITY_IOU = 0.5  # MOTChallenge's threshold for idf1 and mota
IN_VIEW_MIN_FRAMES = 5  # seen (at least half visible) in this many frames: about a second at 5 Hz
IN_VIEW_MIN_VISIBILITY = 0.5
AIRBORNE_AGL_M = 1.0


@dataclass(frozen=True)
class _Box:
    key: int
    x1: float
    y1: float
    x2: float
    y2: float


def _iou(a: _Box, b: _Box) -> float:
    w = min(a.x2, b.x2) - max(a.x1, b.x1)
    h = min(a.y2, b.y2) - max(a.y1, b.y1)
    if w <= 0 or h <= 0:
        return 0.0
    inter = w * h
    return inter / ((a.x2 - a.x1) * (a.y2 - a.y1) + (b.x2 - b.x1) * (b.y2 - b.y1) - inter)


def mot_boxes(path: Path, min_visibility: float | None = None) -> dict[int, list[_Box]]:
    boxes: dict[int, list[_Box]] = defaultdict(list)
    if not path.is_file():
        return boxes
    for line in path.read_text().splitlines():
        fields = line.split(",")
        if len(fields) < 6:
            continue
        if min_visibility is not None and float(fields[8]) < min_visibility:
            continue
        frame, key = int(float(fields[0])), int(float(fields[1]))
        x, y, w, h = (float(v) for v in fields[2:6])
        boxes[frame].append(_Box(key, x, y, x + w, y + h))
    return boxes


def best_match(box: _Box, candidates: list[_Box]) -> int | None:
    best, best_iou = None, MATCH_IOU
    for other in candidates:
        iou = _iou(box, other)
        if iou >= best_iou:
            best, best_iou = other.key, iou
    return best


class _Vehicle:
    """The vehicle's true track, interpolated in time."""

    def __init__(self, path: Path) -> None:
        rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        if not rows:
            raise ValueError(f"{path}: no vehicle samples")
        self.t = np.array([r["time_s"] for r in rows])
        self.lat = np.array([r["lat"] for r in rows])
        self.lon = np.array([r["lon"] for r in rows])
        self.alt = np.array([r["alt_amsl"] for r in rows])
        self.agl = np.array([r["alt_agl"] for r in rows])

    def at(self, time_s: float) -> tuple[float, float, float, float]:
        return tuple(float(np.interp(time_s, self.t, v)) for v in (self.lat, self.lon, self.alt, self.agl))


def read_animals(path: Path) -> dict[int, dict[int, tuple[float, float, float, float]]]:
    """frame -> animal id -> (time_s, lat, lon, alt)."""
    table: dict[int, dict[int, tuple[float, float, float, float]]] = defaultdict(dict)
    with path.open() as handle:
        for row in csv.DictReader(handle):
            table[int(row["frame"])][int(row["animal_id"])] = (
                float(row["time_s"]),
                float(row["lat"]),
                float(row["lon"]),
                float(row.get("alt", row.get("alt_amsl_m"))),
            )
    return table


def _mission_window(events_path: Path, vehicle: _Vehicle, min_agl_m: float) -> tuple[float, float]:
    """From the take-off's first reaching ``min_agl_m`` to the start of the return, on the run clock."""
    takeoff, end = np.inf, np.inf
    for line in events_path.read_text().splitlines():
        event = json.loads(line)
        if event.get("kind") != "mode_change" or event.get("source") != "mission":
            continue
        if event.get("to") == "TAKEOFF" and takeoff == np.inf:
            takeoff = event["time_s"]
        if event.get("to") == "RTL" and end == np.inf:
            end = event["time_s"]
    reached = vehicle.t[(vehicle.t >= takeoff) & (vehicle.agl >= min_agl_m)]
    return (float(reached[0]) if reached.size else np.inf), end


def score_run(run_dir: Path | str, standoff: StandoffConfig, cot: CotConfig | None = None) -> dict:
    """The demo's truth-based metrics for ``run_dir``; ``cot`` is the export's CoT settings."""
    run_dir = Path(run_dir)
    world = run_dir / "world"
    truth_boxes = mot_boxes(world / "gt.txt")
    visible = mot_boxes(world / "gt.txt", min_visibility=IN_VIEW_MIN_VISIBILITY)
    track_boxes = mot_boxes(run_dir / "tracks.txt")
    animals = read_animals(world / "animals.csv")
    vehicle = _Vehicle(world / "vehicle.jsonl")

    seen_frames: dict[int, int] = defaultdict(int)
    for boxes in visible.values():
        for box in boxes:
            seen_frames[box.key] += 1
    in_view = {key for key, count in seen_frames.items() if count >= IN_VIEW_MIN_FRAMES}
    track_animal = match_tracks(track_boxes, truth_boxes)
    confirmed = set(track_animal.values())

    relative = geotag_errors(
        run_dir, track_animal, animals, lambda row_time_s, frame_time_s: vehicle.at(row_time_s)[:3]
    )

    min_distance = np.inf
    distance_violations = 0
    for frame_animals in animals.values():
        time_s = next(iter(frame_animals.values()))[0]
        lat, lon, alt, agl = vehicle.at(time_s)
        if agl < AIRBORNE_AGL_M:
            continue
        lats = np.array([a[1] for a in frame_animals.values()])
        lons = np.array([a[2] for a in frame_animals.values()])
        e, n, _ = pymap3d.geodetic2enu(lats, lons, alt, lat, lon, alt)
        nearest = float(np.min(np.hypot(e, n)))
        min_distance = min(min_distance, nearest)
        distance_violations += int(nearest < standoff.min_distance_m)

    start, end = _mission_window(run_dir / "events.jsonl", vehicle, standoff.min_agl_m)
    in_mission = (vehicle.t >= start) & (vehicle.t < end)
    mission_agl = vehicle.agl[in_mission]
    min_agl = float(mission_agl.min()) if mission_agl.size else None
    height_violations = int(np.sum((mission_agl < standoff.min_agl_m) | (mission_agl > standoff.max_agl_m)))
    return {
        "animals_in_view": len(in_view),
        "animals_confirmed": len(in_view & confirmed),
        "geotags_scored": len(relative),
        "geotag_error_rel_median": round(float(np.median(relative)), 5) if relative else None,
        "geotag_error_rel_p90": round(float(np.percentile(relative, 90)), 5) if relative else None,
        "min_animal_distance_m": round(min_distance, 2) if np.isfinite(min_distance) else None,
        "min_agl_m": round(min_agl, 2) if min_agl is not None else None,
        "standoff_violations": distance_violations + height_violations,
        **identity_scores(run_dir),
        "ids_per_animal": ids_per_animal(track_animal, in_view),
        "exported_animals": exported_animals(run_dir, cot or CotConfig()),
    }


def identity_scores(run_dir: Path) -> dict:
    """``idf1`` and ``mota`` of ``tracks.txt`` against ``world/gt.txt`` at IoU 0.5; None without truth."""
    truth = run_dir / "world" / "gt.txt"
    if not truth.is_file() or not truth.read_text().strip():
        return {"idf1": None, "mota": None}
    metrics = evaluate_files(truth, run_dir / "tracks.txt", IDENTITY_IOU)
    return {"idf1": round(metrics.idf1, 4), "mota": round(metrics.mota, 4)}


def ids_per_animal(track_animal: dict[tuple[int, int], int], in_view: set[int]) -> float | None:
    """Mean number of confirmed track ids per animal in view that has any.

    Each track id belongs to the animal its boxes overlapped in most frames, so
    a box brushing a neighbour for a frame gives that neighbour no id. Animals
    never confirmed are ``animals_confirmed``'s to count, not this mean's.
    """
    frames_on: dict[int, Counter] = defaultdict(Counter)
    for (_, track_id), animal in track_animal.items():
        frames_on[track_id][animal] += 1
    ids: Counter = Counter(counts.most_common(1)[0][0] for counts in frames_on.values())
    held = [ids[animal] for animal in in_view if ids[animal]]
    return round(sum(held) / len(held), 3) if held else None


def exported_animals(run_dir: Path, cot: CotConfig) -> int:
    """The distinct animals a CoT or an EarthRanger export of ``run_dir`` would hold (the larger)."""
    record = read_run(run_dir)
    markers = {ET.fromstring(event).get("uid") for event in run_cot_events(record, cot, 0.0)}
    subjects = {observation["manufacturer_id"] for observation in run_observations(record)}
    return max(len(markers), len(subjects))


def match_tracks(track_boxes: dict[int, list[_Box]], truth_boxes: dict[int, list[_Box]]) -> dict[tuple[int, int], int]:
    """(frame, track id) -> the true animal its box overlaps best (IoU >= MATCH_IOU)."""
    track_animal: dict[tuple[int, int], int] = {}
    for frame, boxes in track_boxes.items():
        for box in boxes:
            animal = best_match(box, truth_boxes.get(frame, []))
            if animal is not None:
                track_animal[(frame, box.key)] = animal
    return track_animal


def geotag_errors(run_dir: Path, track_animal: dict, animals: dict, vehicle_at) -> list[float]:
    """Each confident geotag's horizontal error over the true slant range.

    ``vehicle_at(row_time_s, frame_time_s)`` is the true vehicle (lat, lon, alt AMSL) for a geotag made at
    run-clock ``row_time_s`` of the frame the truth stamps ``frame_time_s``.
    """
    frame_of: dict[str, int] = {}
    with (run_dir / "frames.csv").open() as handle:
        for row in csv.DictReader(handle):
            frame_of[row["time_s"]] = int(row["frame"])
    relative: list[float] = []
    with (run_dir / "tracks_geo.csv").open() as handle:
        for row in csv.DictReader(handle):
            if row["confident"] != "1":
                continue
            frame = frame_of.get(row["time_s"])
            animal = track_animal.get((frame, int(row["track_id"])))
            if animal is None or animal not in animals.get(frame, {}):
                continue
            frame_time_s, lat, lon, alt = animals[frame][animal]
            v_lat, v_lon, v_alt = vehicle_at(float(row["time_s"]), frame_time_s)
            e, n, _ = pymap3d.geodetic2enu(float(row["lat"]), float(row["lon"]), alt, lat, lon, alt)
            slant = float(np.linalg.norm(pymap3d.geodetic2enu(v_lat, v_lon, v_alt, lat, lon, alt)))
            relative.append(float(np.hypot(e, n)) / slant)
    return relative
