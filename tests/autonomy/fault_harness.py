"""A fast closed-loop mission with fault hooks, in process or as a subprocess, and checks of its run folder.

:func:`faulty_loop` builds the demo's :class:`ClosedLoop` (small camera, fast
climb) and composes fault hooks around it from outside: a
:class:`sim.faults.MavlinkRelay` between vehicle and app, a
:class:`sim.faults.FaultyCamera` around the rendered camera, and an optional
detector wrapper. ``python -m tests.autonomy.fault_harness --out DIR`` flies
the same mission as a process (for the signal rows) and prints the monotonic
instant its run clock starts from, so a parent can put its own actions on
that clock.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from autonomy.outputs import layout
from autonomy.cli.demo_cmd import DEMO_WORLD, ClosedLoop, free_udp_port
from autonomy.config import AppConfig
from autonomy.mission import MissionPhase, MissionProfile
from sim.faults import FaultyCamera, MavlinkRelay
from tests.autonomy.test_app_closed_loop import FAST_CLIMB, events, fast_config, fast_profile

CLOCK_ZERO_PREFIX = "clock_zero_monotonic="


@dataclass
class FaultyLoop:
    loop: ClosedLoop
    relay: MavlinkRelay
    camera: FaultyCamera

    @property
    def out(self) -> Path:
        return self.loop.out

    def run(self, during, time_limit_s: float = 60.0) -> dict:
        self.relay.start()
        try:
            return self.loop.run(time_limit_s=time_limit_s, during=during)
        finally:
            self.relay.stop()


# Low flight (20 m floor, 25-30 m mission) so the take-off is seconds; the faults do not depend on height.
LOW_FLOOR_M = 20.0
LOW_ALT_M = 30.0


def low_config() -> AppConfig:
    config = fast_config()
    return config.model_copy(update={"standoff": config.standoff.model_copy(update={"min_agl_m": LOW_FLOOR_M})})


def low_profile(follow_s: float = 30.0) -> MissionProfile:
    profile = fast_profile(follow_s=follow_s)
    return profile.model_copy(
        update={
            "takeoff_alt_m": LOW_FLOOR_M + 5.0,
            "transit": profile.transit.model_copy(update={"altitude_agl_m": LOW_ALT_M}),
            "search": profile.search.model_copy(update={"altitude_agl_m": LOW_ALT_M}),
            "follow": profile.follow.model_copy(update={"altitude_agl_m": LOW_ALT_M}),
        }
    )


def cruising(loop: ClosedLoop) -> bool:
    """Past take-off, above the floor, flying the mission in offboard: where a fault matters most."""
    mission = loop.app.mission
    return (
        mission is not None
        and mission.phase not in (MissionPhase.PREFLIGHT, MissionPhase.TAKEOFF)
        and loop.vehicle.truth().mode == "OFFBOARD"
    )


def faulty_loop(
    out: Path,
    follow_s: float = 30.0,
    model: str | None = None,
    wrap_detector=None,
    config: AppConfig | None = None,
    profile: MissionProfile | None = None,
    world_path: Path = DEMO_WORLD,
) -> FaultyLoop:
    """The fast closed loop into ``out``, its MAVLink through a relay and its camera behind a fault switch.

    ``config`` and ``profile`` replace the low ones, ``world_path`` the demo world.
    """
    loop = ClosedLoop(
        out,
        world_path=world_path,
        config=config or low_config(),
        profile=profile or low_profile(follow_s),
        vehicle_params=FAST_CLIMB,
        model=model,
        wrap_detector=wrap_detector,
    )
    # The vehicle already sends to the app's port: the relay takes that port and the app listens behind it.
    vehicle_port = int(loop.config.app.mavlink_url.rsplit(":", 1)[1])
    app_port = free_udp_port()
    app_settings = loop.config.app.model_copy(update={"mavlink_url": f"udpin://127.0.0.1:{app_port}"})
    loop.config = loop.config.model_copy(update={"app": app_settings})
    loop.app.config = loop.config
    relay = MavlinkRelay(vehicle_port, app_port)
    camera = FaultyCamera(loop.camera)
    loop.app.source = camera
    return FaultyLoop(loop, relay, camera)


# ---- reading a run folder ---------------------------------------------------------------------


def first_event(out: Path, kind: str, after_s: float = -math.inf, **fields: object) -> dict | None:
    for event in events(out):
        if event["kind"] == kind and event["time_s"] >= after_s and all(event.get(k) == v for k, v in fields.items()):
            return event
    return None


def frame_times(out: Path) -> list[float]:
    """``time_s`` of every complete row of frames.csv (a last line without newline is not yet written)."""
    path = out / "frames.csv"
    if not path.is_file():
        return []
    text = path.read_text()
    lines = text.split("\n")[1:-1]
    return [float(line.split(",")[1]) for line in lines]


def validate_outputs(out: Path) -> list[str]:
    """Problems with the run folder's files as their formats' readers see them; empty when all parse."""
    problems: list[str] = []
    try:
        geojson = json.loads((out / "tracks.geojson").read_text())
        if geojson.get("type") != "FeatureCollection":
            problems.append("tracks.geojson is not a FeatureCollection")
        for feature in geojson.get("features", []):
            coordinates = feature["geometry"]["coordinates"]
            if len(coordinates) != 3 or not all(math.isfinite(c) for c in coordinates):
                problems.append(f"tracks.geojson: bad coordinates {coordinates}")
    except (OSError, ValueError, KeyError) as exc:
        problems.append(f"tracks.geojson: {exc}")
    for name, columns in (
        ("tracks_geo.csv", len(layout.GEOTAG_COLUMNS)),
        ("frames.csv", len(layout.FRAME_COLUMNS)),
        ("vehicle.csv", len(layout.VEHICLE_COLUMNS)),
    ):
        try:
            text = (out / name).read_text()
        except OSError as exc:
            problems.append(f"{name}: {exc}")
            continue
        if not text.endswith("\n"):
            problems.append(f"{name}: last line is incomplete")
        rows = list(csv.reader(text.splitlines()))
        if not rows or any(len(row) != columns for row in rows):
            problems.append(f"{name}: rows without {columns} columns")
        times = [float(row[1 if name == "frames.csv" else 0]) for row in rows[1:]]
        if any(b < a for a, b in zip(times, times[1:])):
            problems.append(f"{name}: time_s goes backwards")
    try:
        mot = (out / "tracks.txt").read_text().splitlines()
        if any(len(line.split(",")) != 10 for line in mot):
            problems.append("tracks.txt: rows without the 10 MOT columns")
    except OSError as exc:
        problems.append(f"tracks.txt: {exc}")
    try:
        lines = (out / "events.jsonl").read_text().splitlines()
        records = [json.loads(line) for line in lines]
        if any(b["time_s"] < a["time_s"] for a, b in zip(records, records[1:])):
            problems.append("events.jsonl: time_s goes backwards")
    except (OSError, ValueError) as exc:
        problems.append(f"events.jsonl: {exc}")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="fly the fast closed-loop mission (fault-matrix signal rows)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--follow-s", type=float, default=30.0)
    args = parser.parse_args(argv)
    loop = ClosedLoop(args.out, config=low_config(), profile=low_profile(args.follow_s), vehicle_params=FAST_CLIMB)
    print(f"{CLOCK_ZERO_PREFIX}{time.monotonic() - loop.clock():.6f}", flush=True)
    summary = loop.run(time_limit_s=120.0)
    print(json.dumps({"stop_reason": summary["stop_reason"]}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
