"""The demo's identity scores and limits on small run folders with known answers, and its choice of detector."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from autonomy.cli.demo_cmd import DEMO_CONFIG, LIMITS, SIM_GT, demo_model, format_table, passes
from autonomy.cli.demo_score import score_run
from autonomy.config import AppConfig, load_config
from autonomy.outputs.layout import GEOTAG_COLUMNS
from autonomy.standoff import StandoffConfig
from tests.helpers import REPO, SHARED

LAT, LON, GROUND_M = 0.02, 36.9, 1780.0
FRAMES = 30
ZEBRA = 22


def box(animal: int, frame: int) -> tuple[float, float, float, float]:
    """Animal ``animal``'s true box in ``frame``: side by side, walking right, never overlapping."""
    return 100.0 + 200.0 * animal + 2.0 * frame, 300.0, 60.0, 40.0


def write_run(folder: Path, animals: int, track_of, geotags: list[tuple[int, bool]] = ()) -> Path:
    """A run folder of ``FRAMES`` frames: ``track_of(animal, frame)`` is the track id drawn on that animal's
    true box (None: not tracked); ``geotags`` are (track id, confident) rows of tracks_geo.csv."""
    world = folder / "world"
    world.mkdir(parents=True)
    gt, tracks, animal_rows, frame_rows = [], [], [], []
    for frame in range(1, FRAMES + 1):
        time_s = f"{frame * 0.2:.3f}"
        frame_rows.append((frame, time_s))
        for animal in range(1, animals + 1):
            x, y, w, h = box(animal, frame)
            gt.append(f"{frame},{animal},{x},{y},{w},{h},1,{ZEBRA},1.000")
            animal_rows.append(
                (time_s, frame, animal, "zebra", f"{LAT + 0.001 * animal:.8f}", f"{LON:.8f}", f"{GROUND_M:.3f}")
            )
            track = track_of(animal, frame)
            if track is not None:
                tracks.append(f"{frame},{track},{x},{y},{w},{h},0.9,-1,-1,-1")
    (world / "gt.txt").write_text("\n".join(gt) + "\n")
    (folder / "tracks.txt").write_text("".join(line + "\n" for line in tracks))
    with (world / "animals.csv").open("w", newline="") as handle:
        csv.writer(handle).writerows([("time_s", "frame", "animal_id", "species", "lat", "lon", "alt"), *animal_rows])
    with (folder / "frames.csv").open("w", newline="") as handle:
        csv.writer(handle).writerows([("frame", "time_s"), *frame_rows])
    with (folder / "tracks_geo.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(GEOTAG_COLUMNS)
        for number, (track, confident) in enumerate(geotags, start=1):
            writer.writerow(
                (
                    f"{number * 0.2:.3f}",
                    track,
                    "zebra",
                    f"{LAT:.8f}",
                    f"{LON:.8f}",
                    f"{GROUND_M:.3f}",
                    "2.000",
                    int(confident),
                )
            )
    vehicle = [
        {"time_s": t, "lat": LAT - 0.0012, "lon": LON, "alt_amsl": GROUND_M + 80.0, "alt_agl": 80.0}
        for t in (0.0, 10.0)
    ]
    (world / "vehicle.jsonl").write_text("".join(json.dumps(row) + "\n" for row in vehicle))
    modes = [
        {"kind": "mode_change", "source": "mission", "to": to, "time_s": t}
        for to, t in (("TAKEOFF", 0.0), ("RTL", 9.0))
    ]
    (folder / "events.jsonl").write_text("".join(json.dumps(row) + "\n" for row in modes))
    (folder / "manifest.json").write_text(json.dumps({"time_origin_utc": "2025-01-01T06:00:00+00:00"}))
    return folder


def score(folder: Path) -> dict:
    return score_run(folder, StandoffConfig())


def test_an_animal_split_into_three_ids(tmp_path):
    # One zebra tracked on every frame, under id 1, then 2, then 3, ten frames each.
    summary = score(write_run(tmp_path, 1, lambda animal, frame: 1 + (frame - 1) // 10))
    assert summary["animals_in_view"] == 1 and summary["animals_confirmed"] == 1
    assert summary["ids_per_animal"] == 3
    # IDF1 matches the zebra to one id for 10 of 30 frames: 2 x 10 / (30 + 30); MOTA counts 2 switches in 30.
    assert summary["idf1"] == pytest.approx(20 / 60, abs=1e-4)
    assert summary["mota"] == pytest.approx(1 - 2 / 30, abs=1e-4)


def test_animals_held_by_one_id_each(tmp_path):
    summary = score(write_run(tmp_path, 3, lambda animal, frame: 10 + animal))
    assert summary["animals_in_view"] == 3 and summary["animals_confirmed"] == 3
    assert summary["ids_per_animal"] == 1
    assert summary["idf1"] == pytest.approx(1.0) and summary["mota"] == pytest.approx(1.0)


def test_a_track_belongs_to_the_animal_it_followed_longest(tmp_path):
    # Id 7 sits on zebra 2 for the first two frames, then on zebra 1 for the rest, while zebra 2 keeps
    # its own id 8 and zebra 1 had id 6 for those first two frames: zebra 1 got ids 6 and 7, zebra 2 only 8.
    def track_of(animal, frame):
        if animal == 1:
            return 6 if frame <= 2 else 7
        return 7 if frame <= 2 else 8

    summary = score(write_run(tmp_path, 2, track_of))
    assert summary["ids_per_animal"] == pytest.approx((2 + 1) / 2)


def test_animals_never_tracked_do_not_dilute_ids_per_animal(tmp_path):
    # Two zebras: one split into two ids, one never tracked. The untracked one is animals_confirmed's failure.
    summary = score(write_run(tmp_path, 2, lambda animal, frame: (1 if frame <= 15 else 2) if animal == 1 else None))
    assert summary["animals_in_view"] == 2 and summary["animals_confirmed"] == 1
    assert summary["ids_per_animal"] == 2


def test_exported_animals_counts_what_the_exports_would_hold(tmp_path):
    # Three confident ids (one geotagged three times) and one that never became confident.
    geotags = [(1, True), (1, True), (2, True), (3, False), (3, True), (1, True), (4, False), (4, False)]
    summary = score(write_run(tmp_path, 2, lambda animal, frame: animal, geotags))
    assert summary["exported_animals"] == 3


def test_a_run_with_no_tracks_scores_zero_identity(tmp_path):
    summary = score(write_run(tmp_path, 2, lambda animal, frame: None))
    assert summary["ids_per_animal"] is None and summary["exported_animals"] == 0
    assert summary["idf1"] == 0 and summary["mota"] == 0


def passing_summary(**changes) -> dict:
    """A summary meeting every limit of today's demo and the identity ones, with ``changes`` applied."""
    summary = {
        "animals_in_view": 10,
        "animals_confirmed": 10,
        "geotag_error_rel_median": 0.004,
        "standoff_violations": 0,
        "setpoint_max_gap_s": 0.1,
        "idf1": 0.9,
        "mota": 0.85,
        "ids_per_animal": 1.1,
        "exported_animals": 11,
    }
    summary.update(changes)
    return summary


@pytest.mark.parametrize("changes", [{"idf1": 0.8}, {"ids_per_animal": 1.5}, {"exported_animals": 12}])
def test_identity_limits_at_their_bounds_pass(changes):
    assert passes(passing_summary(**changes))


@pytest.mark.parametrize(
    "key, value",
    [("idf1", 0.79), ("idf1", None), ("ids_per_animal", 1.51), ("ids_per_animal", None), ("exported_animals", 13)],
)
def test_each_identity_limit_fails_the_demo(key, value):
    summary = passing_summary(**{key: value})
    assert not passes(summary)
    row = next(line for line in format_table(summary).splitlines() if line.startswith(key + " "))
    assert row.endswith("FAIL")
    assert sum(line.endswith("FAIL") for line in format_table(summary).splitlines()) == 1


def test_the_split_run_fails_the_demo_on_identity(tmp_path):
    summary = score(
        write_run(tmp_path, 1, lambda animal, frame: 1 + (frame - 1) // 10, [(1, True), (2, True), (3, True)])
    )
    summary["setpoint_max_gap_s"] = 0.1
    failed = {key for key, (test, _) in LIMITS.items() if not test(summary)}
    assert {"idf1", "ids_per_animal", "exported_animals"} <= failed


def test_the_demo_runs_the_configured_model_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    config = load_config(DEMO_CONFIG)
    expected = (REPO / config.detector.model).resolve()
    if not expected.is_file():
        pytest.skip(f"shared model {expected} is absent")
    model, line = demo_model(None, config)
    assert Path(model).resolve() == expected and expected.name in line and "sim-gt" not in line
    assert expected.parent == (SHARED / "models").resolve()


def test_the_demo_falls_back_to_sim_gt_only_without_a_model_file(tmp_path):
    assert demo_model(SIM_GT, load_config(DEMO_CONFIG))[0] is None
    missing = tmp_path / "absent.onnx"
    model, line = demo_model(None, AppConfig.model_validate({"detector": {"model": str(missing)}}))
    assert model is None and "sim-gt" in line and str(missing) in line
    # A model asked for by name is used as given: a missing one fails the demo when it loads, never sim-gt.
    assert demo_model(str(missing), load_config(DEMO_CONFIG)) == (str(missing), f"perception: ONNX model {missing}")
