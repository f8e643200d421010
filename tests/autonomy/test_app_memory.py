"""Animals are remembered in closed loop: an elephant that drops out of view is still avoided.

The mission flies to a point right on top of a nearly stationary elephant, so
only the governor keeps the vehicle away. Once the vehicle is held at the standoff the
detector goes blind (as if the elephant walked under a tree): the app must keep
avoiding where it was seen, for ``standoff.memory_s``.
"""

from __future__ import annotations

import asyncio

import pytest

from autonomy.cli.demo_cmd import ClosedLoop
from autonomy.mission import MissionPhase
from tests.autonomy.fault_harness import low_config
from tests.autonomy.test_app_closed_loop import FAST_CLIMB, events, until
from tests.autonomy.test_app_rtl import (
    SCALED_STANDOFF,
    STANDOFF_M,
    distances_to_animals,
    lone_animal_profile,
    looking_ahead,
    one_elephant_world,
    clean_detections,
)

ELEPHANT_NE = (90.0, 0.0)  # inside the 150 m approach zone from take-off: the vehicle closes in at under 2 m/s
BLIND_WATCH_S = 15.0  # three times as long as the 5 s the app used to remember a confirmed track


class Blindable:
    """Answers like ``detector`` until :meth:`blind`, then sees nothing at all."""

    def __init__(self, detector) -> None:
        self.detector = detector
        self.blinded = False

    def blind(self) -> None:
        self.blinded = True

    def detect_windows(self, frame, windows, context):
        found = self.detector.detect_windows(frame, windows, context)
        return [[] for _ in found] if self.blinded else found

    def detect_sliced(self, frame, context):
        found = self.detector.detect_sliced(frame, context)
        return [] if self.blinded else found


def held_off(loop: ClosedLoop) -> bool:
    """Past take-off, the elephant confirmed, and the governor has stopped the vehicle short of it."""
    truth = loop.vehicle.truth()
    stopped = truth.alt_agl > 20.0 and sum(v * v for v in truth.vel_ned[:2]) ** 0.5 < 0.5
    confirmed = any(track.confident for track in loop.app.geotracks.values())
    standoff = any(
        e["kind"] == "governor_intervention" and any("track" in r for r in e["reasons"]) for e in events(loop.out)
    )
    return stopped and confirmed and standoff and loop.app.mission.phase is MissionPhase.TRANSIT


@pytest.mark.slow
@pytest.mark.timeout(150)
def test_an_elephant_out_of_view_is_still_avoided(tmp_path):
    wrapped: list[Blindable] = []

    def wrap(detector):
        wrapped.append(Blindable(clean_detections(detector)))
        return wrapped[0]

    loop = ClosedLoop(
        tmp_path / "run",
        world_path=one_elephant_world(tmp_path, *ELEPHANT_NE),
        config=looking_ahead(low_config(), **{**SCALED_STANDOFF, "approach_zone_m": 150.0}),
        profile=lone_animal_profile(ELEPHANT_NE, search_timeout_s=300.0),
        vehicle_params=FAST_CLIMB,
        wrap_detector=wrap,
    )
    seen: dict[str, float] = {}

    async def script(loop: ClosedLoop) -> None:
        await until(lambda: held_off(loop), timeout_s=60.0)
        wrapped[0].blind()
        seen["blind_s"] = loop.clock()
        await asyncio.sleep(BLIND_WATCH_S)
        loop.app.request_stop("test complete")

    summary = loop.run(time_limit_s=110.0, during=script)
    assert summary["stop_reason"] == "test complete"
    after = [d for time_s, d in distances_to_animals(loop.out, seen["blind_s"])]
    closest = min(after)
    print(f"closest approach to the elephant after it dropped out of view: {closest:.1f} m over {BLIND_WATCH_S:.0f} s")
    assert closest >= STANDOFF_M, f"the vehicle came within {closest:.1f} m of the unseen elephant"
