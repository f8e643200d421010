"""The app in closed loop with real MAVSDK and the simulated PX4: failsafes and fault handling.

These runs use a small camera and a fast climb so that each takes seconds,
not minutes; the full-size demo is tested in test_demo.py.
"""

from __future__ import annotations

import asyncio
import json
import time
from pathlib import Path

import pytest

from autonomy.cli.demo_cmd import DEMO_CONFIG, DEMO_PROFILE, ClosedLoop
from autonomy.config import AppConfig, load_config
from autonomy.mission import MissionProfile, load_profile
from tests.autonomy.fault_injection import FailsOnCall

# The vehicle climbs at 5 m/s and the governor allows it, so a 60 m take-off takes about 13 s.
FAST_CLIMB = {"MPC_Z_VEL_MAX_UP": 5.0}


def fast_config(width: int = 640, height: int = 360) -> AppConfig:
    config = load_config(DEMO_CONFIG)
    return config.model_copy(
        update={
            "camera": config.camera.model_copy(update={"width": width, "height": height}),
            "standoff": config.standoff.model_copy(update={"max_climb_mps": 5.0}),
            "app": config.app.model_copy(update={"command_timeout_s": 1.0}),
        }
    )


def fast_profile(follow_s: float = 10.0) -> MissionProfile:
    profile = load_profile(DEMO_PROFILE)
    return profile.model_copy(
        update={
            "takeoff_alt_m": 60.0,
            "follow": profile.follow.model_copy(update={"duration_s": follow_s}),
        }
    )


def events(run_dir: Path) -> list[dict]:
    path = run_dir / "events.jsonl"
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


async def until(predicate, timeout_s: float, poll_s: float = 0.05) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"condition not met within {timeout_s} s")
        await asyncio.sleep(poll_s)


def airborne_in_offboard(loop: ClosedLoop, agl_m: float = 5.0) -> bool:
    truth = loop.vehicle.truth()
    return truth.mode == "OFFBOARD" and truth.alt_agl > agl_m


def test_silent_vehicle_makes_the_app_hold_within_1_5_s(tmp_path):
    loop = ClosedLoop(tmp_path, config=fast_config(), profile=fast_profile(), vehicle_params=FAST_CLIMB)
    seen: dict[str, float] = {}

    async def go_silent(loop: ClosedLoop) -> None:
        await until(lambda: airborne_in_offboard(loop), timeout_s=30.0)
        loop.vehicle.stop()  # no more telemetry: as if the radio died
        seen["silent_at"] = loop.clock()
        await until(
            lambda: any(e["kind"] == "failsafe" and e["condition"] == "telemetry_stale" for e in events(tmp_path)),
            timeout_s=5.0,
        )
        loop.app.request_stop("test complete")

    summary = loop.run(time_limit_s=60.0, during=go_silent)
    failsafe = next(e for e in events(tmp_path) if e["kind"] == "failsafe" and e["condition"] == "telemetry_stale")
    assert failsafe["time_s"] - seen["silent_at"] < 1.5
    assert failsafe["action"].startswith("hold")
    assert summary["failsafes"] >= 1
    assert summary["stop_reason"] == "test complete"


def test_perception_failure_holds_logs_and_restarts_the_worker(tmp_path):
    wrapped: list[FailsOnCall] = []

    def wrap(detector):
        wrapped.append(FailsOnCall(detector))
        return wrapped[0]

    loop = ClosedLoop(
        tmp_path, config=fast_config(), profile=fast_profile(), vehicle_params=FAST_CLIMB, wrap_detector=wrap
    )
    counts: dict[str, int] = {}

    async def break_perception(loop: ClosedLoop) -> None:
        await until(lambda: airborne_in_offboard(loop), timeout_s=30.0)
        wrapped[0].arm()
        await until(lambda: any(e["kind"] == "perception_restarted" for e in events(tmp_path)), timeout_s=5.0)
        counts["after_restart"] = loop.app.stats.processed
        await until(lambda: loop.app.stats.processed >= counts["after_restart"] + 10, timeout_s=10.0)
        loop.app.request_stop("test complete")

    summary = loop.run(time_limit_s=60.0, during=break_perception)
    kinds = [(e["kind"], e.get("condition")) for e in events(tmp_path)]
    error = kinds.index(("perception_error", None))
    restart = kinds.index(("perception_restarted", None))
    stalled, clear = ("failsafe", "perception_stalled"), ("failsafe_cleared", "perception_stalled")
    # A slow first detection may stall perception at start-up too: the fault's hold is the one in force at the
    # restart, and it clears after it.
    hold = max(i for i in range(restart) if kinds[i] == stalled)
    assert not any(kinds[i] == clear for i in range(hold, restart)), "perception was held until the restart"
    cleared = next(i for i in range(restart, len(kinds)) if kinds[i] == clear)
    assert hold < restart < cleared and error < cleared
    assert not any(kinds[i] == clear for i in range(min(hold, error), error)), "held when the fault happened"
    assert summary["perception_failures"] == 1 and summary["perception_restarts"] == 1
    assert loop.app.stats.processed >= counts["after_restart"] + 10, "frames kept flowing after the restart"
    # The mission went on flying after the fault rather than ending.
    assert summary["stop_reason"] == "test complete"


@pytest.mark.timeout(120)
def test_sigterm_mid_mission_flushes_valid_outputs_and_stops_offboard(tmp_path):
    import signal
    import subprocess
    import sys

    out = tmp_path / "run"
    process = subprocess.Popen(
        [sys.executable, "-c", "from autonomy.cli import main; raise SystemExit(main())", "demo", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60.0
        while not any(e["kind"] == "mode_change" and e.get("to") == "OFFBOARD" for e in events(out)):
            assert process.poll() is None, process.stdout.read()
            assert time.monotonic() < deadline, "the demo never reached offboard"
            time.sleep(0.2)
        time.sleep(3.0)
        process.send_signal(signal.SIGTERM)
        output, _ = process.communicate(timeout=30.0)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, output
    geojson = json.loads((out / "tracks.geojson").read_text())
    assert geojson["type"] == "FeatureCollection"
    shutdown = [e for e in events(out) if e["kind"] == "shutdown"]
    assert shutdown and shutdown[0]["reason"] == "signal SIGTERM"
    assert shutdown[0]["offboard_was_active"] and shutdown[0]["offboard_stopped"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "signal SIGTERM"
    # The simulator's own record: the vehicle flew in OFFBOARD and was left in HOLD.
    modes = [json.loads(line)["mode"] for line in (out / "world" / "vehicle.jsonl").read_text().splitlines()]
    assert "OFFBOARD" in modes and modes[-1] == "HOLD"
    for path in (out / "tracks_geo.csv", out / "frames.csv"):
        lines = path.read_text().splitlines()
        assert lines and all(line.count(",") == lines[0].count(",") for line in lines)


def test_link_loss_is_left_to_the_autopilot_and_offboard_resumes_when_it_returns(tmp_path):
    loop = ClosedLoop(tmp_path, config=fast_config(), profile=fast_profile(), vehicle_params=FAST_CLIMB)

    async def cut_uplink(loop: ClosedLoop) -> None:
        await until(lambda: airborne_in_offboard(loop), timeout_s=30.0)
        loop.vehicle.set_uplink_lost(True)
        await until(lambda: loop.vehicle.truth().mode == "HOLD", timeout_s=3.0)  # the autopilot's failsafe
        await until(lambda: any(e["kind"] == "link_lost" for e in events(tmp_path)), timeout_s=5.0)
        await asyncio.sleep(1.0)
        loop.vehicle.set_uplink_lost(False)
        await until(lambda: any(e["kind"] == "link_restored" for e in events(tmp_path)), timeout_s=10.0)
        await until(lambda: loop.vehicle.truth().mode == "OFFBOARD", timeout_s=3.0)
        loop.app.request_stop("test complete")

    summary = loop.run(time_limit_s=60.0, during=cut_uplink)
    kinds = [e["kind"] for e in events(tmp_path)]
    assert kinds.index("link_lost") < kinds.index("link_restored")
    lost = next(e for e in events(tmp_path) if e["kind"] == "link_lost")
    assert lost["mode"] == "HOLD"
    assert "forced" not in kinds, "a link-loss hold is not a pilot takeover"
    assert summary["stop_reason"] == "test complete"
