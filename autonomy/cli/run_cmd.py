"""wildlive run: the onboard service on a companion computer.

Reads the camera (device index, video file, image folder or RTSP URL), runs
the detector and tracker, talks MAVLink to the autopilot through MAVSDK and
flies the mission profile, every setpoint checked by the safety governor
first. Before anything arms, the preflight checks run (the table goes to
stderr): any FAIL refuses the run with exit status 1 unless --force is given,
which is logged and recorded as a preflight_forced event naming the failed
checks. Where the config does not set camera.width and camera.height they are
taken from the camera's frames; a size it sets that the frames contradict is
an error, --force or not, as every geotag would be wrong. With
security.signing the link to the autopilot is MAVLink 2 signed. Every run
gets its own folder under app.run_dir with tracks, geotags, events, a
JSON-lines log and a summary. SIGINT or SIGTERM stops offboard, holds,
flushes the outputs and exits 0. After the mission returns home the service
waits for the vehicle to land (disarm) and exits.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path

from perception.camera import camera_for_frames
from perception.configuration import ConfigError
from perception.frames import SourceError, open_source

from autonomy.app import App, StampedSource
from autonomy.cli.errors import CheckFailed, CliError, ExitCode
from autonomy.cli.output_folder import output_folder
from autonomy.config import AppConfig, load_config, override
from autonomy.mission import load_profile
from autonomy.outputs.layout import create_run_folder
from autonomy.outputs.logs import attach_json_log
from autonomy.preflight import arming_allowed
from autonomy.preflight.runner import run_preflight
from autonomy.vehicle_link import LinkError

log = logging.getLogger(__name__)

_LANDED_POLL_S = 0.5


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "run",
        help="the onboard service: camera + detector + mission over MAVLink",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--config", required=True, help="configuration YAML, e.g. configs/onboard.yaml")
    parser.add_argument("--source", help="override app.source (camera index, video, folder, rtsp:// URL)")
    parser.add_argument(
        "--mavlink", help="override app.mavlink_url (udpin://0.0.0.0:14540, serial:///dev/ttyACM0:57600)"
    )
    parser.add_argument("--model", help="override detector.model (ONNX file)")
    parser.add_argument("--profile", help="override app.profile (mission profile YAML)")
    parser.add_argument("--out", type=Path, help="run folder (default <app.run_dir>/run-<timestamp>)")
    parser.add_argument(
        "--force",
        action="store_true",
        help="arm even when a preflight check FAILs (logged, and recorded in events.jsonl)",
    )
    parser.set_defaults(func=run)


def _resolved(args: argparse.Namespace) -> AppConfig:
    config = load_config(args.config)
    flags = (
        ("app.source", args.source),
        ("app.mavlink_url", args.mavlink),
        ("app.profile", args.profile),
        ("detector.model", args.model),
    )
    return override(config, {key: value for key, value in flags if value})


def run(args: argparse.Namespace) -> int:
    config = _resolved(args)
    if not config.detector.model:
        raise CliError("no detector model: set detector.model in the config or pass --model MODEL.onnx")
    out = output_folder(args.out) if args.out else create_run_folder(config.app.run_dir)
    handler = attach_json_log(out / "log.jsonl", config.outputs)
    try:
        return _fly(args, config, out)
    finally:
        logging.getLogger().removeHandler(handler)
        handler.close()


def preflight_gate(args: argparse.Namespace, config: AppConfig) -> dict[str, str]:
    """Run preflight; refuse (CheckFailed, exit 1) on a FAIL unless ``--force``; the failed checks overridden (name -> reason).

    It runs before the app's event loop: the vehicle checks bind the MAVLink endpoint while they run.
    """
    report = run_preflight(args.config, config)
    print(report.table(), file=sys.stderr, flush=True)
    if not arming_allowed(report, force=args.force):
        names = ", ".join(r.name for r in report.failures)
        raise CheckFailed(f"preflight failed: {names}; fix it or pass --force")
    return {r.name: r.reason for r in report.failures}


def _fly(args: argparse.Namespace, config: AppConfig, out: Path) -> int:
    forced = preflight_gate(args, config)
    profile = load_profile(config.app.profile)
    from perception.detector import DetectorError, load_detector

    try:
        detector = load_detector(config.detector)
    except (DetectorError, OSError) as exc:
        raise CliError(f"{config.detector.model}: {exc}") from None
    t0 = time.monotonic()

    def clock() -> float:
        return time.monotonic() - t0

    config, source = _open_camera(config, clock)
    app = App(config, profile, source, detector, out, clock=clock, model=config.detector.model, preflight_forced=forced)
    signed = "signed" if config.security.signing else "unsigned"
    print(
        f"wildlive run: profile {profile.name}, camera {config.app.source} "
        f"({config.camera.width}x{config.camera.height}), "
        f"vehicle {config.app.mavlink_url} ({signed})"
    )
    print(f"outputs in {out}/")
    try:
        summary = asyncio.run(_serve(app))
    except LinkError as exc:
        raise CliError(str(exc)) from None
    print(
        f"stopped ({summary['stop_reason']}): {summary['frames_processed']} frames, "
        f"{summary['tracks_geotagged']} tracks geotagged; summary in {out / 'summary.json'}"
    )
    return ExitCode.OK


def _open_camera(config: AppConfig, clock: Callable[[], float]) -> tuple[AppConfig, StampedSource]:
    """The opened source, and ``config`` with the camera at the size of its frames."""
    try:
        source = StampedSource(open_source(config.app.source), clock)
    except SourceError as exc:
        raise CliError(str(exc)) from None
    try:
        camera = camera_for_frames(config.camera, *source.frame_size())
    except SourceError as exc:
        source.close()
        raise CliError(str(exc)) from None
    except ConfigError as exc:
        source.close()
        raise CliError(f"{config.app.source}: {exc}") from None
    return override(config, {"camera": camera}), source


async def _serve(app: App) -> dict:
    task = asyncio.create_task(app.run())
    done = asyncio.create_task(app.mission_done.wait())
    finished, _ = await asyncio.wait({task, done}, return_when=asyncio.FIRST_COMPLETED)
    if task not in finished:
        # Returning home: stay up (logging, perception) until the vehicle has landed.
        while not task.done():
            state = app.vehicle_state()
            if state is not None and not state.armed and not state.stale:
                app.request_stop("mission complete, vehicle landed")
                break
            await asyncio.sleep(_LANDED_POLL_S)
    return await task
