"""`wildlive demo`: closed-loop SITL meets its summary limits; the approach world makes the governor push back.

The default tests shorten the mission (fast climb, short follow); the full
demo as `make demo` runs it is the slow test.
"""

from __future__ import annotations

import json
import math

import pytest

from autonomy.cli import main
from autonomy.cli.demo_cmd import ClosedLoop
from autonomy.mission import MissionProfile
from configs import shipped
from tests.autonomy.test_app_closed_loop import FAST_CLIMB, events, fast_config

SUMMARY_KEYS = (
    "animals_in_view",
    "animals_confirmed",
    "geotag_error_rel_median",
    "min_animal_distance_m",
    "min_agl_m",
    "standoff_violations",
    "setpoint_max_gap_s",
    "frames_dropped",
    "fps",
)


def assert_limits(summary: dict) -> None:
    assert set(SUMMARY_KEYS) <= set(summary)
    assert summary["animals_in_view"] >= 5
    assert summary["animals_confirmed"] >= 0.8 * summary["animals_in_view"]
    assert summary["geotags_scored"] >= 50
    assert summary["geotag_error_rel_median"] <= 0.01
    assert summary["standoff_violations"] == 0
    assert summary["min_animal_distance_m"] >= 100.0
    assert summary["min_agl_m"] >= 60.0
    assert summary["setpoint_max_gap_s"] < 0.5
    assert summary["frames"] > 0 and summary["fps"] > 0 and summary["frames_dropped"] >= 0


def test_short_closed_loop_demo_meets_the_summary_limits(short_demo_run):
    tmp_path, summary = short_demo_run
    assert_limits(summary)
    assert summary["stop_reason"] == "mission complete" and summary["mission_phase"] == "LAND"
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == summary
    phases = [e["to"] for e in events(tmp_path) if e["kind"] == "mode_change" and e.get("source") == "mission"]
    assert phases == ["TAKEOFF", "TRANSIT", "SEARCH", "FOLLOW", "RTL", "LAND"]
    for name in ("animals.csv", "gt.txt", "vehicle.jsonl"):
        assert (tmp_path / "world" / name).stat().st_size > 0
    samples = (tmp_path / "world" / "vehicle.jsonl").read_text().splitlines()
    times = [json.loads(line)["time_s"] for line in samples]
    assert len(times) / (times[-1] - times[0]) >= 10.0, "truth is recorded at 10 Hz or more"
    geojson = json.loads((tmp_path / "tracks.geojson").read_text())
    assert geojson["type"] == "FeatureCollection" and geojson["features"]


@pytest.mark.slow
def test_herd_walking_at_the_drone_makes_the_governor_push_it_back(tmp_path):
    # Hold a station 150 m out and never move it: only the governor can keep the herd at bay.
    profile = MissionProfile.model_validate(
        {
            "name": "observe_approach",
            "behaviour": "observe",
            "takeoff_alt_m": 60.0,
            "search": {"pattern": "loiter", "altitude_agl_m": 80.0, "timeout_s": 60.0},
            "observe": {"standoff_m": 150.0, "altitude_agl_m": 80.0, "duration_s": 22.0, "restation_m": 1000.0},
        }
    )
    loop = ClosedLoop(
        tmp_path,
        world_path=shipped("demo/approach_world.yaml"),
        profile=profile,
        config=fast_config(1920, 1080),
        vehicle_params=FAST_CLIMB,
    )
    summary = loop.run(time_limit_s=120.0)
    assert summary["standoff_violations"] == 0
    assert summary["min_animal_distance_m"] >= 100.0
    assert summary["min_agl_m"] >= 60.0
    standoff = [
        e
        for e in events(tmp_path)
        if e["kind"] == "governor_intervention"
        and any(r.startswith("standoff track") or "within" in r for r in e["reasons"])
    ]
    assert standoff, "the governor never acted on the approaching herd"
    # The herd comes from the north and the station never moves: only the governor sends the vehicle south.
    samples = [json.loads(line) for line in (tmp_path / "world" / "vehicle.jsonl").read_text().splitlines()]
    north_m = [(s["lat"] - samples[0]["lat"]) * math.radians(1.0) * 6_378_137.0 for s in samples]
    assert min(north_m) < -20.0, "the vehicle did not retreat from its station"


@pytest.mark.slow
@pytest.mark.timeout(360)
def test_full_demo_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert str(out / "summary.json") in printed
    summary = json.loads((out / "summary.json").read_text())
    assert ("perception: sim-gt" in printed) == summary["sim_gt"], "the demo says which detector it ran"
    assert_limits(summary)
    follow = [
        e
        for e in events(out)
        if e["kind"] == "mode_change" and e.get("to") in ("FOLLOW", "RTL") and e.get("source") == "mission"
    ]
    assert [e["to"] for e in follow] == ["FOLLOW", "RTL"]
    assert follow[1]["time_s"] - follow[0]["time_s"] == pytest.approx(60.0, abs=1.0)
