"""The app's ground-station messages in closed loop: the followed herd's CAMERA_TRACKING_GEO_STATUS and the counts.

The app runs unsigned here, so its messages leave through MAVSDK's MavlinkDirect
plugin; the simulated autopilot records what it receives (``SimVehicle.heard``),
as the hop a real autopilot would route on to QGroundControl.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import yaml
from pymavlink.dialects.v20 import common as mavlink

from autonomy.cli.demo_cmd import DEMO_WORLD, ClosedLoop
from autonomy.geo import LocalFrame
from tests.autonomy.fault_harness import low_config, low_profile
from tests.autonomy.test_app_closed_loop import FAST_CLIMB, until

COUNTS = re.compile(r"^WL zebra (\d+)$")


def near_herd_world(folder: Path, north_m: float = 70.0) -> Path:
    """The demo world with its herd moved close to take-off, so the low fast mission sees it within seconds."""
    world = yaml.safe_load(DEMO_WORLD.read_text())
    world["herds"][0]["center_north_m"] = north_m
    path = folder / "world.yaml"
    path.write_text(yaml.safe_dump(world))
    return path


def test_followed_herd_and_confirmed_counts_reach_the_vehicle(tmp_path):
    config = low_config()
    config = config.model_copy(
        update={"gcs": config.gcs.model_copy(update={"tracking_interval_s": 0.5, "counts_interval_s": 1.0})}
    )
    loop = ClosedLoop(
        tmp_path / "run",
        world_path=near_herd_world(tmp_path),
        config=config,
        profile=low_profile(),
        vehicle_params=FAST_CLIMB,
    )
    seen: dict[str, object] = {}

    def active_status() -> bool:
        active = [
            m
            for m in loop.vehicle.heard("CAMERA_TRACKING_GEO_STATUS")
            if m.tracking_status == mavlink.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE
        ]
        if active:
            seen["status"] = active[-1]
            seen["animals"] = [(a.lat_deg, a.lon_deg) for a in loop.world.animals]
        return bool(active)

    def counts_text() -> bool:
        texts = [m.text for m in loop.vehicle.heard("STATUSTEXT") if COUNTS.match(m.text)]
        seen["counts"] = texts
        return bool(texts)

    async def watch(loop: ClosedLoop) -> None:
        await until(active_status, timeout_s=30.0)
        await until(counts_text, timeout_s=5.0)
        loop.app.request_stop("test complete")

    summary = loop.run(time_limit_s=60.0, during=watch)
    assert summary["stop_reason"] == "test complete"
    status = seen["status"]
    lat, lon = status.lat / 1e7, status.lon / 1e7
    frame = LocalFrame(lat, lon, status.alt)
    nearest_m = min(math.hypot(*frame.to_ned(a_lat, a_lon, status.alt)[:2]) for a_lat, a_lon in seen["animals"])
    # the centroid of a herd spread over ~10 m lies among its animals, not somewhere else on the map
    assert nearest_m < 20.0, f"reported herd centre {nearest_m:.1f} m from the nearest true animal"
    ground_amsl = loop.world.frame.ground_alt_amsl_m
    assert abs(status.alt - ground_amsl) < 5.0
    assert math.isfinite(status.h_acc) and status.h_acc > 0.0
    assert math.isfinite(status.dist) and status.dist > 0.0
    assert math.isnan(status.v_acc)  # flat-ground geotags: no vertical accuracy claimed
    assert int(COUNTS.match(seen["counts"][-1]).group(1)) >= 1
    assert loop.app.gcs.sent["CAMERA_TRACKING_GEO_STATUS"] >= 1 and loop.app.gcs.sent["STATUSTEXT"] >= 1
