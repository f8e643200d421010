"""``wildlive replay --vehicle sim``: the simulated vehicle flies the recording; the app flies it through MAVSDK.

The recording's states become the vehicle's playback (``sim.vehicle``), and the
whole App talks to that vehicle over real MAVLink on loopback, as ``wildlive
run`` talks to an autopilot: telemetry, offboard setpoints, gimbal and mode
commands all cross the link. The vehicle runs on the wall clock, so this replay
runs in real time; every frame is still processed (lockstep), late if
perception is slower than the recording (a frame later than the app's
telemetry history, 120 s, finds no state to be geotagged with).

Time rule. Frame 1 is app time 0, a frame at video time ``t`` is handed on at
app time ``t``, and the vehicle is then at recording time ``offset_s + t``: the
same instants as a dry replay. The vehicle starts ``LEAD_S`` before frame 1,
``LEAD_S`` earlier in the recording, so that the app has connected and hears
telemetry by the time the first frame comes (its clock reads negative until
then). Every state MAVSDK reports is stamped at arrival on the app clock, so
a frame's capture time finds the pose the vehicle flew at that instant (its
attitude as of the last 20 Hz report).

Limit: the playback carries no gimbal attitude; the vehicle's gimbal follows
the app's commands. With ``camera.mount: gimbal`` the app geotags with the
attitude it commanded, not the one the frames were recorded at.

The run folder gets ``vehicle_commands.jsonl`` beside ``commands.jsonl``: each
command the vehicle received, at its receive time on the app clock (to one
vehicle step), as the MAVLink message it was.
"""

from __future__ import annotations

import asyncio
import collections
import dataclasses
import json
import logging
import math
import time
from pathlib import Path

import numpy as np

from sim.vehicle import SimVehicle

from autonomy.app import App
from autonomy.cli.demo_cmd import autopilot_signing_key, free_udp_port
from autonomy.cli.detector_choice import ChosenDetector
from autonomy.cli.errors import CliError
from autonomy.cli.replay_cmd import until_frames_end
from autonomy.cli.sim_vehicle import playback_from_states
from autonomy.config import AppConfig, override
from autonomy.mission import MissionProfile
from autonomy.outputs.jsonable import to_jsonable
from autonomy.replay import RecordedSource
from autonomy.telemetry.spec import ReplayTelemetry
from autonomy.vehicle_link import LinkError
from perception.camera import CameraMount

log = logging.getLogger(__name__)

VEHICLE_COMMANDS_JSONL = "vehicle_commands.jsonl"
LEAD_S = 3.0  # MAVSDK discovery, first telemetry and home take about a second; this leaves room on a busy machine
PLAYBACK_HZ = 50.0  # the vehicle's own step rate: sampling finer would add nothing it can fly
END_MARGIN_S = 5.0  # flown past the frames' nominal end, which a container's timestamps may overrun
CLOCK_LAG_WARN_S = 0.1  # a vehicle this far behind the wall clock flies the recording late


def replay_on_sim_vehicle(
    config: AppConfig,
    profile: MissionProfile,
    source: RecordedSource,
    detector: ChosenDetector,
    out: Path,
    telemetry: ReplayTelemetry,
    offset_s: float,
) -> dict:
    """Replay ``source`` with the simulated vehicle flying ``telemetry`` from ``offset_s``; the App's summary.

    The summary adds ``vehicle_commands_received`` (counts by kind, as commands.jsonl names them),
    ``vehicle_commands_dropped`` (beyond the vehicle's record), ``vehicle_rejected_unsigned`` (with
    ``security.signing`` the vehicle signs with the app's key and drops unsigned messages) and
    ``vehicle_clock_lag_s`` (how far the vehicle's simulated time fell behind the wall clock; the
    recording and the frames are aligned only while it is about 0).
    """
    try:
        playback = playback_from_states(_recorded_states(telemetry, source, offset_s))
    except ValueError as exc:
        raise CliError(f"telemetry ({telemetry.kind}) from {offset_s - LEAD_S:g} s: {exc}") from None
    port = free_udp_port()
    config = override(config, {"app.mavlink_url": f"udpin://127.0.0.1:{port}"})
    vehicle = SimVehicle(
        flavour="px4",
        target=f"udp://127.0.0.1:{port}",
        gimbal=config.camera.mount is CameraMount.GIMBAL,
        camera=config.camera,
        signing_key=autopilot_signing_key(config),
        playback=playback,
        playback_start_s=offset_s - LEAD_S,
    )
    # The vehicle steps before it sends: its first report is already one step into the recording. Its
    # clock (truth().time_s, read after a step) then reads app time + LEAD_S.
    origin_s = time.monotonic() + LEAD_S - vehicle.step_s
    vehicle.start()

    def clock() -> float:
        return time.monotonic() - origin_s

    try:
        app = App(config, profile, source, detector.detector, out, clock=clock, model=detector.name, lockstep=True)
        try:
            summary = asyncio.run(_replay(app, clock))
        except LinkError as exc:
            raise CliError(str(exc)) from None
        lag_s = clock() + LEAD_S - vehicle.truth().time_s
    finally:
        vehicle.stop()
    if lag_s > CLOCK_LAG_WARN_S:
        log.warning("the simulated vehicle fell %.2f s behind the wall clock: the recording was flown late", lag_s)
    received = vehicle.received_commands()
    with (out / VEHICLE_COMMANDS_JSONL).open("w", encoding="utf-8") as lines:
        for command in received:
            fields = command.message.to_dict()
            message = fields.pop("mavpackettype")
            # stamped with the vehicle's clock before the step that handled it
            handled_s = command.time_s + vehicle.step_s - LEAD_S
            record = {
                "time_s": round(handled_s, 6),
                "kind": command.kind,
                "message": message,
                "fields": to_jsonable(fields),
            }
            lines.write(json.dumps(record, allow_nan=False, separators=(",", ":")) + "\n")
    summary["vehicle_commands_received"] = dict(collections.Counter(command.kind for command in received))
    summary["vehicle_commands_dropped"] = vehicle.commands_dropped
    summary["vehicle_rejected_unsigned"] = vehicle.rejected_unsigned
    summary["vehicle_clock_lag_s"] = round(lag_s, 3)
    return summary


async def _replay(app: App, clock) -> dict:
    late = asyncio.create_task(_warn_if_late(app, clock))
    try:
        return await until_frames_end(app)
    finally:
        late.cancel()


async def _warn_if_late(app: App, clock) -> None:
    await app.started.wait()
    if clock() > 0.0:
        log.warning(
            "the app was ready %.2f s after frame 1's time (LEAD_S %.1f s): the first frames come late", clock(), LEAD_S
        )


def _recorded_states(telemetry: ReplayTelemetry, source: RecordedSource, offset_s: float):
    """The recording's states every 1/PLAYBACK_HZ over what the vehicle flies: from LEAD_S before frame 1 to
    past the last frame, within the recording's span (the playback holds its ends, as the recording does)."""
    frames = source.source.frame_count
    end_s = offset_s + frames / source.fps + END_MARGIN_S if frames else None
    first_s = offset_s - LEAD_S
    if telemetry.start_s is None:  # synthetic: it answers any time, so the frames say how long to fly
        if end_s is None:
            raise CliError(
                f"{source.source.name}: the frame count is unknown, so synthetic telemetry has no end "
                "for --vehicle sim to fly to"
            )
    else:
        end_s = telemetry.end_s if end_s is None else end_s
        first_s, end_s = (min(max(t, telemetry.start_s), telemetry.end_s) for t in (first_s, end_s))
    count = int(math.floor((end_s - first_s) * PLAYBACK_HZ)) + 1
    for time_s in first_s + np.arange(count) / PLAYBACK_HZ:
        yield dataclasses.replace(telemetry.source.state_at(float(time_s)), time_s=float(time_s))
