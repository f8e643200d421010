"""wildlive replay: re-fly a recorded flight offline through the whole app.

The recorded frames (a video, or a folder of images timed at camera.fps) go
through the same perception, geotagging, mission, safety governor, failsafes
and writers as wildlive run; only where telemetry and frames come from and
where commands go differ. Telemetry (--telemetry SPEC) is
synthetic:lat=..,lon=..,alt=..,heading=..,pitch=..[,yaw=..,speed=..,course=..,hfov=..],
a .tlog, a .ulg, or a rendered scene's telemetry.jsonl (or its folder); the
recording's time is the frames' time plus --offset. Every frame is
processed, on simulated time unless --realtime. --vehicle dry (the default)
records the commands and sends none; --vehicle sim flies the simulated
vehicle along the recorded path and talks to it through MAVSDK. The run
folder gets commands.jsonl (every command, as proposed and as governed)
beside the usual outputs.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import logging
import time
from pathlib import Path

from perception.frames import SourceError

from autonomy.app import App
from autonomy.cli.detector_choice import open_detector
from autonomy.cli.errors import CliError
from autonomy.cli.output_folder import output_folder
from autonomy.cli.report_cmd import report_after_run
from autonomy.cli.replay_score import score_scene_replay
from autonomy.config import AppConfig, load_config, override
from autonomy.mission import load_profile
from autonomy.outputs.atomic import atomic_write_json
from autonomy.outputs.layout import MANIFEST_JSON, SUMMARY_JSON, create_run_folder
from autonomy.outputs.logs import attach_json_log
from autonomy.replay import SimulatedTimeLoop, dry_vehicle, open_recording
from autonomy.telemetry.spec import ReplayTelemetry, open_telemetry
from autonomy.vehicle_link import LinkError
from perception.camera import CameraMount, camera_for_frames

log = logging.getLogger(__name__)

VEHICLES = ("dry", "sim")


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "replay",
        help="re-fly a recorded flight (video + telemetry) through the whole app",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("source", metavar="SOURCE", help="a video file or a folder of frames (4K or HD)")
    parser.add_argument(
        "--telemetry",
        required=True,
        metavar="SPEC",
        help="synthetic:lat=..,lon=..,alt=..,heading=..,pitch=..[,...], a .tlog, a .ulg, "
        "or a rendered scene's telemetry.jsonl or folder",
    )
    parser.add_argument("--config", help="configuration YAML (default: built-in defaults)")
    parser.add_argument("--model", help="override detector.model: an ONNX file, or sim-gt:SCENE_DIR (simulated)")
    parser.add_argument("--profile", help="override app.profile (mission profile YAML)")
    parser.add_argument("--out", type=Path, help="run folder (default <app.run_dir>/run-<timestamp>)")
    parser.add_argument(
        "--offset",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="telemetry time of the first frame: the recording's time is frame time + offset",
    )
    parser.add_argument(
        "--vehicle",
        choices=VEHICLES,
        default="dry",
        help="dry: record commands, send none (default); sim: the simulated vehicle over MAVSDK",
    )
    parser.add_argument(
        "--sync",
        action="store_true",
        help="synchronous perception (detection in the tracking thread): the same inputs give the same outputs",
    )
    parser.add_argument(
        "--realtime", action="store_true", help="pace the frames at their recorded rate on the wall clock"
    )
    parser.add_argument(
        "--truth",
        type=Path,
        metavar="SCENE_DIR",
        help="score against this rendered scene's truth (default: the telemetry's, when it is a scene)",
    )
    parser.add_argument(
        "--no-report",
        dest="report",
        action="store_false",
        help="write no report.html, map.png or annotated.mp4 after the replay",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    try:
        telemetry = open_telemetry(args.telemetry, config.camera)
    except (ValueError, OSError) as exc:
        raise CliError(str(exc)) from None
    try:
        source = open_recording(args.source, config.camera.fps)
    except (SourceError, ValueError) as exc:
        raise CliError(str(exc)) from None
    with contextlib.closing(source):
        config = _resolved(args, config, telemetry, source.size)
        if not config.detector.model:
            raise CliError("no detector model: set detector.model in the config or pass --model")
        out = _fresh_folder(args.out) if args.out else create_run_folder(config.app.run_dir)
        handler = attach_json_log(out / "log.jsonl", config.outputs)
        try:
            summary = _replay(args, config, telemetry, source, out)
        finally:
            logging.getLogger().removeHandler(handler)
            handler.close()
    print(
        f"replayed {summary['frames_processed']} of {summary['frames']} frames ({summary['telemetry']} telemetry): "
        f"{summary['animals_confirmed']} animals confirmed, {summary['geotags']} geotags, "
        f"{summary['commands']} commands; summary in {out / SUMMARY_JSON}"
    )
    if args.report:
        report_after_run(out)
    return 0


def _fresh_folder(path: Path) -> Path:
    """``--out``: a replay's outputs must not be appended to another run's."""
    out = output_folder(path)
    if (out / MANIFEST_JSON).exists():
        raise CliError(f"--out {out}: already holds a run ({MANIFEST_JSON}); choose another folder or remove it")
    return out


def _resolved(
    args: argparse.Namespace, config: AppConfig, telemetry: ReplayTelemetry, size: tuple[int, int]
) -> AppConfig:
    camera = config.camera
    if telemetry.kind == "synthetic":
        camera = override(camera, {"mount": CameraMount.GIMBAL})  # the spec gives the gimbal's angles
    if telemetry.hfov_deg is not None:
        camera = override(camera, {"hfov_deg": telemetry.hfov_deg}, "--telemetry")
    try:
        camera = camera_for_frames(camera, *size)
    except ValueError as exc:
        raise CliError(f"{args.source}: {exc}") from None
    flags = {"app.profile": args.profile, "detector.model": args.model}
    updates = {"camera": camera, **{key: value for key, value in flags.items() if value}}
    if args.sync:
        updates["pipeline.threaded"] = False
    return override(config, updates)


def _replay(args, config: AppConfig, telemetry: ReplayTelemetry, source, out: Path) -> dict:
    profile = load_profile(config.app.profile)
    detector = open_detector(config.detector.model, config.detector)
    if args.vehicle == "sim":
        from autonomy.cli.replay_sim import replay_on_sim_vehicle

        summary = replay_on_sim_vehicle(config, profile, source, detector, out, telemetry, args.offset)
    else:
        summary = _replay_dry(args, config, profile, source, detector, out, telemetry)
    summary.update(
        {
            "replay": True,
            "telemetry": telemetry.kind,
            "vehicle": args.vehicle,
            "telemetry_offset_s": args.offset,
            "sim_gt": detector.sim_gt,
            "recording": str(Path(args.source).resolve()),
        }
    )
    summary.setdefault("animals_confirmed", summary["tracks_confirmed"])
    truth = args.truth or telemetry.scene_dir
    if truth is not None:
        if not (Path(truth) / "animals.csv").is_file():
            raise CliError(f"--truth {truth}: not a rendered scene (no animals.csv)")
        summary.update(score_scene_replay(out, truth))
        summary["truth_scene"] = str(Path(truth).resolve())
    atomic_write_json(out / SUMMARY_JSON, summary)
    return summary


def _replay_dry(args, config: AppConfig, profile, source, detector, out: Path, telemetry: ReplayTelemetry) -> dict:
    if args.realtime:
        loop = asyncio.new_event_loop()
        t0 = time.monotonic()

        def clock() -> float:
            return time.monotonic() - t0

        hold = contextlib.nullcontext
    else:
        loop = SimulatedTimeLoop()
        clock, hold = loop.time, loop.hold
    app = App(
        config,
        profile,
        source,
        detector.detector,
        out,
        clock=clock,
        model=detector.name,
        vehicle=dry_vehicle(telemetry.source, args.offset),
        lockstep=True,
        hold_clock=hold,
    )
    with asyncio.Runner(loop_factory=lambda: loop) as runner:
        try:
            return runner.run(until_frames_end(app))
        except LinkError as exc:
            raise CliError(str(exc)) from None


async def until_frames_end(app: App) -> dict:
    """Run ``app`` until its frames run out (or it stops by itself); the summary."""
    task = asyncio.create_task(app.run())
    ended = asyncio.create_task(app.camera_ended.wait())
    await asyncio.wait({task, ended}, return_when=asyncio.FIRST_COMPLETED)
    if not task.done():
        app.request_stop("replay complete: no more frames")
    ended.cancel()
    return await task
