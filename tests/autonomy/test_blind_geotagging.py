"""Blind geotagging is a failsafe: the app in closed loop with a vehicle that sends no gimbal messages.

The world puts a herd under the route; the relay drops every GIMBAL_* message,
so the app finds no gimbal and the simulated one stays at its straight-down
rest. With a gimbal mount the app must hold with a failsafe event once the
animals are in view; with ``camera.mount: fixed`` (straight down) the same run
geotags them, and the first result after a perception stall is geotagged too.
"""

from __future__ import annotations

import asyncio
import csv
from pathlib import Path

import pytest
import yaml

from autonomy.cli.demo_cmd import DEMO_WORLD, ClosedLoop
from autonomy.failsafe import GEOTAG_UNAVAILABLE
from autonomy.mission import MissionPhase
from autonomy.mission.profile import Place
from perception.camera import CameraMount
from tests.autonomy.fault_harness import faulty_loop, first_event, low_config, low_profile
from tests.autonomy.test_app_closed_loop import until
from tests.autonomy.test_fault_matrix import Measured, check_held, speed_mps

HERD_NORTH_M = 60.0


def without_gimbal(message):
    """A vehicle with no gimbal: none of the gimbal protocol reaches the app."""
    return None if message.get_type().startswith("GIMBAL_") else message


def without_false_positives(detector):
    """The simulated detector without its false detections: every track in view is one of the herd."""
    detector.config = detector.config.model_copy(update={"false_positive_rate": 0.0})
    return detector


def herd_on_the_route(tmp_path: Path) -> Path:
    """The demo world with its zebras grazing HERD_NORTH_M north of home, where the mission flies."""
    scenario = yaml.safe_load(DEMO_WORLD.read_text())
    scenario["herds"] = [
        {**herd, "center_north_m": HERD_NORTH_M, "center_east_m": 0.0, "spread_m": 5.0, "behaviour": "graze"}
        for herd in scenario["herds"]
    ]
    path = tmp_path / "herd_on_the_route.yaml"
    path.write_text(yaml.safe_dump(scenario))
    return path


def blind_loop(tmp_path: Path, mount: CameraMount):
    config = low_config()
    camera = config.camera.model_copy(update={"mount": mount, "mount_pitch_deg": -90.0, "mount_yaw_deg": 0.0})
    profile = low_profile()
    over_the_herd = Place(north_m=HERD_NORTH_M, east_m=0.0)
    profile = profile.model_copy(
        update={
            "transit": profile.transit.model_copy(update={"waypoints": (over_the_herd,)}),
            "search": profile.search.model_copy(update={"centre": over_the_herd}),
        }
    )
    fl = faulty_loop(
        tmp_path / "run",
        config=config.model_copy(update={"camera": camera}),
        profile=profile,
        world_path=herd_on_the_route(tmp_path),
        wrap_detector=without_false_positives,
    )
    fl.relay.set_filter(without_gimbal)
    return fl


def airborne(loop: ClosedLoop) -> bool:
    mission = loop.app.mission
    return mission is not None and mission.phase not in (MissionPhase.PREFLIGHT, MissionPhase.TAKEOFF)


def geotag_rows(out: Path) -> list[dict]:
    with (out / "tracks_geo.csv").open() as file:
        return list(csv.DictReader(file))


@pytest.mark.slow  # 30 s of flight; test_failsafe checks the same failsafe on the app's inputs
def test_no_gimbal_attitude_with_animals_in_view_holds_with_a_failsafe_event(tmp_path):
    fl = blind_loop(tmp_path, CameraMount.GIMBAL)
    out = fl.out
    seen: dict[str, float] = {}
    measured = Measured()

    async def script(loop: ClosedLoop) -> None:
        await until(lambda: airborne(loop), timeout_s=30.0)
        await until(lambda: first_event(out, "failsafe", condition=GEOTAG_UNAVAILABLE) is not None, timeout_s=30.0)
        seen["speed"], seen["hold_s"] = speed_mps(loop), loop.clock()
        await asyncio.sleep(3.0)
        seen["held"] = check_held(loop, seen["speed"], loop.clock() - seen["hold_s"], measured)
        seen["still_holding"] = loop.app.failsafe.status().hold
        loop.app.request_stop("test complete")

    summary = fl.run(script, time_limit_s=60.0)
    event = first_event(out, "failsafe", condition=GEOTAG_UNAVAILABLE)
    assert event is not None, "the app flew on with animals in view it could not geotag"
    print(
        f"geotag_unavailable at {event['time_s']:.2f} s: {event['detail']}; "
        f"{seen['speed']:.2f} -> {seen['held']:.2f} m/s ({'; '.join(measured.notes)})"
    )
    assert "gimbal" in event["detail"] and event["action"].startswith("hold")
    assert not measured.problems, measured.problems
    assert seen["still_holding"], "the hold lasts while geotagging is unavailable"
    assert (out / "tracks.txt").read_text(), "the herd was tracked in view"
    assert summary["tracks_geotagged"] == 0 and geotag_rows(out) == []
    assert summary["stop_reason"] == "test complete"


@pytest.mark.slow
def test_fixed_mount_geotags_the_same_run_and_the_result_after_a_stall(tmp_path):
    fl = blind_loop(tmp_path, CameraMount.FIXED)
    out = fl.out
    stall: dict[str, float] = {}

    async def script(loop: ClosedLoop) -> None:
        await until(lambda: airborne(loop), timeout_s=30.0)
        await until(lambda: loop.app.geotracks, timeout_s=30.0)
        stall["from_s"] = loop.clock()
        fl.camera.freeze(True)
        await until(
            lambda: first_event(out, "failsafe", after_s=stall["from_s"], condition="perception_stalled") is not None,
            timeout_s=5.0,
        )
        stall["to_s"] = loop.clock()
        fl.camera.freeze(False)
        processed = loop.app.stats.processed
        await until(lambda: loop.app.stats.processed >= processed + 3, timeout_s=10.0)
        await asyncio.sleep(1.5)  # let the writer flush
        loop.app.request_stop("test complete")

    summary = fl.run(script, time_limit_s=60.0)
    assert first_event(out, "failsafe", condition=GEOTAG_UNAVAILABLE) is None
    assert summary["tracks_geotagged"] > 0
    # The first frame captured once the camera ran again, processed while the stall's hold was still in force.
    with (out / "frames.csv").open() as file:
        frame, stamp = next(
            (int(row["frame"]), row["time_s"]) for row in csv.DictReader(file) if float(row["time_s"]) >= stall["to_s"]
        )
    confident = sum(line.split(",")[0] == str(frame) for line in (out / "tracks.txt").read_text().splitlines())
    geotags = sum(row["time_s"] == stamp for row in geotag_rows(out))
    print(
        f"stall {stall['from_s']:.2f}-{stall['to_s']:.2f} s; first frame after it {frame} at {stamp} s: "
        f"{confident} confident tracks, {geotags} geotags; {summary['tracks_geotagged']} tracks geotagged"
    )
    assert confident > 0, "no animal in the first frame after the stall: nothing to check"
    assert geotags >= confident, "the result that ended the stall was not geotagged"
