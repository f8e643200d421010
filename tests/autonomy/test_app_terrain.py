"""Height above ground in closed loop: with geotag.dem_path the governor holds min AGL above the DEM's ground.

The DEM written here rises by 30 m on a ramp from 40 m to 60 m north of home;
the mission flies north at 30 m above home, which is at the plateau's ground.
(The simulated world stays flat: only the app's idea of the ground changes.) No
animal is in view, and the detector is blind so that no false detection turns
into an animal to keep away from.
"""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import numpy as np
import pymap3d
import pytest
import tifffile
import yaml

from autonomy.cli.demo_cmd import DEMO_WORLD, ClosedLoop
from autonomy.mission import Place
from autonomy.terrain import DemTerrain
from sim.scenario import load_scenario
from tests.autonomy.fault_harness import low_config, low_profile
from tests.autonomy.test_app_closed_loop import FAST_CLIMB, until
from tests.autonomy.test_app_memory import Blindable

STEP_DEG = 0.0001  # about 11 m
SIZE = 100
PLATEAU_M = 30.0
RAMP_NORTH_M = (40.0, 60.0)
WAYPOINT_NE = (150.0, 0.0)


def plateau_dem(path: Path, home: tuple[float, float, float]) -> Path:
    """A geographic WGS84 GeoTIFF around ``home``: its ground, then a ramp up to a plateau PLATEAU_M higher."""
    lat0, lon0, ground = home
    west, north = lon0 - SIZE / 2 * STEP_DEG, lat0 + SIZE / 2 * STEP_DEG
    rows, cols = np.mgrid[0:SIZE, 0:SIZE]
    lats, lons = north - (rows + 0.5) * STEP_DEG, west + (cols + 0.5) * STEP_DEG
    north_m, _, _ = pymap3d.geodetic2ned(lats, lons, ground, lat0, lon0, ground)
    rise = np.clip((north_m - RAMP_NORTH_M[0]) / (RAMP_NORTH_M[1] - RAMP_NORTH_M[0]), 0.0, 1.0)
    keys = [1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326]
    tifffile.imwrite(
        path,
        (ground + PLATEAU_M * rise).astype(np.float32),
        extratags=[
            (33550, "d", 3, (STEP_DEG, STEP_DEG, 0.0), False),
            (33922, "d", 6, (0.0, 0.0, 0.0, west, north, 0.0), False),
            (34735, "H", len(keys), keys, False),
        ],
    )
    return path


def blind(detector) -> Blindable:
    wrapped = Blindable(detector)
    wrapped.blind()
    return wrapped


def empty_world(folder: Path) -> Path:
    """The demo world with its herd moved 3 km south, out of every view of this flight."""
    world = yaml.safe_load(DEMO_WORLD.read_text())
    world["herds"][0]["center_north_m"] = -3000.0
    path = folder / "world.yaml"
    path.write_text(yaml.safe_dump(world))
    return path


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_with_a_dem_the_governor_keeps_min_agl_above_its_ground(tmp_path):
    world = empty_world(tmp_path)
    origin = load_scenario(world).origin
    home = (origin.lat_deg, origin.lon_deg, origin.ground_alt_amsl_m)
    dem = plateau_dem(tmp_path / "plateau.tif", home)
    config = low_config()
    config = config.model_copy(update={"geotag": config.geotag.model_copy(update={"dem_path": str(dem)})})
    profile = low_profile()
    profile = profile.model_copy(
        update={
            "transit": profile.transit.model_copy(
                update={"waypoints": (Place(north_m=WAYPOINT_NE[0], east_m=WAYPOINT_NE[1]),)}
            )
        }
    )
    loop = ClosedLoop(
        tmp_path / "run",
        world_path=world,
        config=config,
        profile=profile,
        vehicle_params=FAST_CLIMB,
        wrap_detector=blind,
    )

    def north_m() -> float:
        truth = loop.vehicle.truth()
        return float(pymap3d.geodetic2ned(truth.lat, truth.lon, truth.alt_amsl, *loop.vehicle.home)[0])

    async def script(loop: ClosedLoop) -> None:
        await until(lambda: north_m() > WAYPOINT_NE[0] - 20.0, timeout_s=80.0)
        await asyncio.sleep(1.0)
        loop.app.request_stop("test complete")

    summary = loop.run(time_limit_s=100.0, during=script)
    assert summary["stop_reason"] == "test complete"
    terrain = DemTerrain.from_geotiff(dem)
    truth = [json.loads(line) for line in (loop.out / "world" / "vehicle.jsonl").read_text().splitlines()]
    over = [t for t in truth if pymap3d.geodetic2ned(t["lat"], t["lon"], t["alt_amsl"], *home)[0] >= RAMP_NORTH_M[1]]
    assert over, "the vehicle never reached the plateau"
    lowest = min(t["alt_amsl"] - terrain.ground_amsl_m(t["lat"], t["lon"]) for t in over)
    print(f"lowest height above the DEM's ground over the plateau: {lowest:.1f} m")
    assert lowest >= config.standoff.min_agl_m, f"flew {lowest:.1f} m above the DEM's ground"
