"""The return home in closed loop: the app flies it through the governor, around the animals it remembers.

One nearly stationary elephant stands 30 m off the straight line from the
search point back home. The standoff is scaled down to 50 m (its slow approach
zone to the standoff itself, the growth of an unseen animal's keep-out to 10 m)
so that the whole mission takes about a minute; the geometry is what matters:
the autopilot's own straight return would pass the elephant at 30 m.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pymap3d
import pytest
import yaml

from autonomy.cli.demo_cmd import DEMO_WORLD, ClosedLoop
from autonomy.config import AppConfig
from autonomy.mission import MissionProfile, Place
from sim.closed_loop import LiveGtDetector
from tests.autonomy.fault_harness import first_event, low_config, low_profile
from tests.autonomy.test_app_closed_loop import FAST_CLIMB

ELEPHANT_NE = (90.0, 30.0)
SEARCH_NE = (180.0, 0.0)  # the straight line from here home passes the elephant 30 m to its west
# The way out first heads for the elephant, to see it well, then keeps 75 m or more from it.
OUTBOUND_NE = ((20.0, 0.0), (20.0, -90.0), (180.0, -90.0))
STANDOFF_M = 50.0
SCALED_STANDOFF = {"min_distance_m": STANDOFF_M, "approach_zone_m": STANDOFF_M, "memory_growth_cap_m": 10.0}


def one_elephant_world(folder: Path, north_m: float, east_m: float) -> Path:
    """The demo world with one elephant instead of the herd, walking so slowly (<= 0.08 m/s) it all but stands."""
    world = yaml.safe_load(DEMO_WORLD.read_text())
    world["herds"] = [
        {
            "species": "elephant",
            "count": 1,
            "center_north_m": north_m,
            "center_east_m": east_m,
            "spread_m": 1.0,
            "behaviour": "walk",
            "speed_m_s": 0.05,
        }
    ]
    path = folder / "world.yaml"
    path.write_text(yaml.safe_dump(world))
    return path


def lone_animal_profile(
    search_ne: tuple[float, float], search_timeout_s: float, via_ne: tuple[tuple[float, float], ...] = ()
) -> MissionProfile:
    """The low fast profile flying through ``via_ne`` to ``search_ne`` and loitering there.

    One animal is never a herd (two confident tracks are needed), so the mission only
    searches and then returns: the animal is something to avoid, not to follow.
    """
    profile = low_profile()
    places = tuple(Place(north_m=n, east_m=e) for n, e in (*via_ne, search_ne))
    return profile.model_copy(
        update={
            "transit": profile.transit.model_copy(update={"waypoints": places, "acceptance_radius_m": 20.0}),
            "search": profile.search.model_copy(
                update={"centre": places[-1], "timeout_s": search_timeout_s, "min_confident_tracks": 2}
            ),
        }
    )


def clean_detections(detector: LiveGtDetector) -> LiveGtDetector:
    """The simulated detector without its noise (false positives, misses, box jitter): one elephant, well placed.

    Perception noise is not what these tests are about, and every false detection or stray geotag
    would be avoided as an animal for ``standoff.memory_s``.
    """
    detector.config = detector.config.model_copy(
        update={"false_positive_rate": 0.0, "miss_rate": 0.0, "box_jitter_px": 0.0}
    )
    return detector


def looking_ahead(config: AppConfig, **standoff: float) -> AppConfig:
    """``config`` with a wide lens (60 degrees) looking 25 degrees down from about 30 m, and never higher.

    From that low a steeper gaze would miss an animal a hundred metres off, and a shallower one
    makes geotags very sensitive to the gimbal's angle.
    """
    return config.model_copy(
        update={
            "camera": config.camera.model_copy(update={"hfov_deg": 60.0}),
            "gimbal": config.gimbal.model_copy(update={"max_pitch_deg": -25.0}),
            "standoff": config.standoff.model_copy(update=standoff),
            "app": config.app.model_copy(update={"search_gimbal_pitch_deg": -25.0, "return_alt_agl_m": 35.0}),
        }
    )


def distances_to_animals(out: Path, after_s: float = -math.inf) -> list[tuple[float, float]]:
    """(time_s, horizontal metres from the airborne vehicle to the nearest animal) from the simulator's truth."""
    vehicle = [json.loads(line) for line in (out / "world" / "vehicle.jsonl").read_text().splitlines()]
    t = np.array([v["time_s"] for v in vehicle])
    lat, lon = np.array([v["lat"] for v in vehicle]), np.array([v["lon"] for v in vehicle])
    agl = np.array([v["alt_agl"] for v in vehicle])
    nearest: dict[float, float] = {}
    with (out / "world" / "animals.csv").open() as handle:
        for row in csv.DictReader(handle):
            time_s = float(row["time_s"])
            if time_s < after_s or np.interp(time_s, t, agl) < 1.0:
                continue
            e, n, _ = pymap3d.geodetic2enu(
                float(row["lat"]),
                float(row["lon"]),
                0.0,
                float(np.interp(time_s, t, lat)),
                float(np.interp(time_s, t, lon)),
                0.0,
            )
            nearest[time_s] = min(nearest.get(time_s, math.inf), float(math.hypot(e, n)))
    return sorted(nearest.items())


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_return_home_goes_round_a_confirmed_elephant_off_the_line_and_lands_at_home(tmp_path):
    """Seen on take-off, the elephant is remembered; the way out keeps wide of it, the way home must too."""
    config = looking_ahead(low_config(), **SCALED_STANDOFF)
    profile = lone_animal_profile(SEARCH_NE, search_timeout_s=2.0, via_ne=OUTBOUND_NE)
    loop = ClosedLoop(
        tmp_path / "run",
        world_path=one_elephant_world(tmp_path, *ELEPHANT_NE),
        config=config,
        profile=profile,
        vehicle_params=FAST_CLIMB,
        wrap_detector=clean_detections,
    )
    summary = loop.run(time_limit_s=240.0)
    out = loop.out
    assert summary["stop_reason"] == "mission complete", summary["stop_reason"]
    with (out / "tracks_geo.csv").open() as handle:
        assert any(row["confident"] == "1" for row in csv.DictReader(handle)), "the elephant was never confirmed"
    rtl = first_event(out, "mode_change", source="mission", to="RTL")
    land = first_event(out, "mode_change", source="mission", to="LAND")
    assert rtl is not None and rtl["reason"] == "search timed out"
    assert land is not None and land["time_s"] > rtl["time_s"]
    returning = [d for time_s, d in distances_to_animals(out, rtl["time_s"]) if time_s <= land["time_s"]]
    closest = min(returning)
    print(f"closest approach to the elephant on the way home: {closest:.1f} m")
    assert closest >= STANDOFF_M, f"the return passed {closest:.1f} m from the elephant"
    # The autopilot took over only for the landing, above home.
    truth = [json.loads(line) for line in (out / "world" / "vehicle.jsonl").read_text().splitlines()]
    handover = next(v for v in truth if v["time_s"] >= land["time_s"])
    north, east, _ = pymap3d.geodetic2ned(handover["lat"], handover["lon"], handover["alt_amsl"], *loop.vehicle.home)
    assert math.hypot(north, east) < 3.0 and handover["alt_agl"] > 30.0
    assert not any(v["mode"] == "RTL" for v in truth), "the autopilot's own return was never used"
    assert truth[-1]["mode"] == "LAND"
