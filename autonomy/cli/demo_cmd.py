"""wildlive demo: the closed-loop mission on one machine.

A simulated PX4 multicopter, the synthetic world rendered live at its pose
and gimbal angles, and the onboard app connected to the vehicle through real
MAVSDK over UDP on localhost. The follow_herd profile takes off, finds the
herd and follows it for about a minute, then returns; one line per mission
phase shows how far it got. Perception is the ONNX model of detector.model
(the shared COCO model beside the project, a relative path being taken from
the project root) or the one --model names; the simulated detector (sim-gt)
answers from the live truth only with --model sim-gt or when that model file
is missing. The run folder keeps the simulator's truth in world/ and the
summary scores the run against it, identities included; exit status 1 when a
score misses its limit. With security.signing in the configuration the
simulated autopilot signs with the same key and the app flies it through its
signing relay.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import socket
import time
from collections.abc import Awaitable, Callable
from pathlib import Path

from configs import shipped
from perception.configuration import ConfigError

from autonomy.app import App
from perception.detection import Detector
from autonomy.cli.demo_score import score_run
from autonomy.cli.detector_choice import configured_model
from autonomy.cli.errors import CheckFailed, CliError, ExitCode
from autonomy.cli.output_folder import output_folder
from autonomy.cli.progress import bar
from autonomy.cli.report_cmd import report_after_run
from autonomy.config import AppConfig, load_config, override
from autonomy.mission import MissionProfile, load_profile
from autonomy.outputs.atomic import atomic_write_json
from autonomy.outputs.layout import create_run_folder
from autonomy.outputs.logs import attach_json_log
from autonomy.security import SigningKeyError, load_signing_key

log = logging.getLogger(__name__)

DEMO_CONFIG = shipped("demo/app.yaml")
DEMO_WORLD = shipped("demo/follow_herd_world.yaml")
DEMO_PROFILE = shipped("missions/follow_herd.yaml")
RENDER_HZ = 5.0
PHASE_POLL_S = 0.5
SETTLE_AFTER_RTL_S = 2.0
SIM_GT = "sim-gt"
LIMITS = {  # summary key -> (test, limit text)
    "animals_confirmed": (
        lambda s: s["animals_in_view"] > 0 and s["animals_confirmed"] >= 0.8 * s["animals_in_view"],
        ">= 80% of animals_in_view",
    ),
    "geotag_error_rel_median": (
        lambda s: s["geotag_error_rel_median"] is not None and s["geotag_error_rel_median"] <= 0.01,
        "<= 0.01",
    ),
    "standoff_violations": (lambda s: s["standoff_violations"] == 0, "= 0"),
    "setpoint_max_gap_s": (lambda s: s["setpoint_max_gap_s"] is not None and s["setpoint_max_gap_s"] < 0.5, "< 0.5"),
    # Identities: what a TAK or EarthRanger user sees is one marker per track id, not per animal.
    "idf1": (lambda s: s["idf1"] is not None and s["idf1"] >= 0.80, ">= 0.80"),
    "ids_per_animal": (lambda s: s["ids_per_animal"] is not None and s["ids_per_animal"] <= 1.5, "<= 1.5"),
    "exported_animals": (
        lambda s: s["animals_in_view"] > 0 and s["exported_animals"] <= 1.2 * s["animals_in_view"],
        "<= 1.2 x animals_in_view",
    ),
}
TABLE_KEYS = (
    "animals_in_view",
    "animals_confirmed",
    "idf1",
    "mota",
    "ids_per_animal",
    "exported_animals",
    "geotag_error_rel_median",
    "min_animal_distance_m",
    "min_agl_m",
    "standoff_violations",
    "setpoint_max_gap_s",
    "frames",
    "frames_dropped",
    "fps",
    "governor_interventions",
    "failsafes",
    "duration_s",
)


def autopilot_signing_key(config: AppConfig) -> bytes | None:
    """With ``security.signing`` the simulated autopilot signs with the app's key, as a configured one would."""
    security = config.security
    if not security.signing:
        return None
    try:
        return load_signing_key(security.key_file)
    except SigningKeyError as exc:
        raise CliError(str(exc)) from None


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class ClosedLoop:
    """The simulated vehicle, the rendered world and the app, wired together for one run into ``out``.

    ``wrap_detector`` lets a caller put its own detector around the simulated
    one (fault injection); ``vehicle_params`` are set on the vehicle first.
    """

    def __init__(
        self,
        out: Path,
        world_path: Path = DEMO_WORLD,
        profile: MissionProfile | None = None,
        config: AppConfig | None = None,
        model: str | None = None,
        render_hz: float = RENDER_HZ,
        vehicle_params: dict[str, float] | None = None,
        wrap_detector: Callable[[Detector], Detector] | None = None,
        keep_video: bool = False,
    ) -> None:
        # The simulator is imported here, not at the top: `wildlive run` loads this module's parser only.
        from sim.closed_loop import ClosedLoopCamera, LiveGtDetector, TruthRecorder
        from sim.scenario import load_scenario
        from sim.vehicle import SimVehicle
        from sim.world import World

        config = config or load_config(DEMO_CONFIG)
        self.profile = profile or load_profile(DEMO_PROFILE)
        self.out = out
        self.world = World.from_scenario(load_scenario(world_path))
        origin = self.world.frame
        port = free_udp_port()
        self.config = override(config, {"app.mavlink_url": f"udpin://127.0.0.1:{port}"})
        self.vehicle = SimVehicle(
            flavour="px4",
            target=f"udp://127.0.0.1:{port}",
            home=(origin.lat_deg, origin.lon_deg, origin.ground_alt_amsl_m),
            gimbal=True,
            camera=self.config.camera,
            signing_key=autopilot_signing_key(self.config),
        )
        for name, value in (vehicle_params or {}).items():
            self.vehicle.set_param(name, value)
        t0 = time.monotonic()
        self.clock = lambda: time.monotonic() - t0
        out.mkdir(parents=True, exist_ok=True)
        self.camera = ClosedLoopCamera(
            self.world,
            self.vehicle,
            self.config.camera,
            render_hz,
            out / "world",
            self.clock,
            video_path=out / "video.mp4" if keep_video else None,
        )
        self.camera.warm_up()
        self.model = model
        if model:
            from perception.detector import DetectorError, load_detector

            try:
                detector = load_detector(self.config.detector, model=model)
            except (DetectorError, OSError) as exc:
                raise CliError(f"{model}: {exc}") from None
            model_name = model
        else:
            detector = LiveGtDetector(self.camera)
            model_name = detector.model
        if wrap_detector is not None:
            detector = wrap_detector(detector)
        self.recorder = TruthRecorder(self.vehicle, out / "world" / "vehicle.jsonl", rate_hz=20.0, clock=self.clock)
        self.app = App(self.config, self.profile, self.camera, detector, out, clock=self.clock, model=model_name)

    def run(self, time_limit_s: float = 240.0, during: Callable[["ClosedLoop"], Awaitable[None]] | None = None) -> dict:
        """Fly until the mission returns home (or ``time_limit_s``); score and write summary.json.

        ``during``, when given, runs beside the app once it has started (a test's fault script).
        """
        handler = attach_json_log(self.out / "log.jsonl", self.config.outputs)
        self.vehicle.start()
        self.recorder.start()
        try:
            summary = asyncio.run(self._fly(time_limit_s, during))
        finally:
            self.recorder.stop()
            self.vehicle.stop()
            logging.getLogger().removeHandler(handler)
            handler.close()
        summary.update(score_run(self.out, self.config.standoff, self.config.export.cot))
        summary["render_s_per_frame"] = round(self.camera.render_s / max(summary["frames"], 1), 4)
        # Where the appearance library has no view (elephants, steep views, no ../shared) animals are sprites.
        summary["animals_drawn_as"] = dict(self.camera.appearance_counts)
        summary["truth_samples"] = self.recorder.samples
        summary["sim_gt"] = not self.model
        atomic_write_json(self.out / "summary.json", summary)
        return summary

    async def _fly(self, time_limit_s: float, during) -> dict:
        app = self.app
        task = asyncio.create_task(app.run())
        done = asyncio.create_task(app.mission_done.wait())
        script = None
        if during is not None:
            await app.started.wait()
            script = asyncio.create_task(during(self))
        finished, _ = await asyncio.wait({task, done}, timeout=time_limit_s, return_when=asyncio.FIRST_COMPLETED)
        if task not in finished:
            if done in finished:
                await asyncio.sleep(SETTLE_AFTER_RTL_S)
                app.request_stop("mission complete")
            else:
                app.request_stop(f"demo time limit {time_limit_s:.0f} s")
        done.cancel()
        try:
            return await task
        finally:
            if script is not None:
                script.cancel()
                await asyncio.gather(script, return_exceptions=True)


def format_table(summary: dict) -> str:
    lines = [f"{'metric':<26} {'value':>12}  limit"]
    for key in TABLE_KEYS:
        value = summary.get(key)
        limit = ""
        if key in LIMITS:
            test, text = LIMITS[key]
            limit = f"{text}  {'ok' if test(summary) else 'FAIL'}"
        lines.append(f"{key:<26} {json.dumps(value):>12}  {limit}")
    return "\n".join(lines)


def passes(summary: dict) -> bool:
    return not missed_limits(summary)


def missed_limits(summary: dict) -> list[str]:
    return [key for key, (test, _) in LIMITS.items() if not test(summary)]


async def show_phases(loop: ClosedLoop) -> None:
    """One progress stage per mission phase entered, counting the frames processed in it, until cancelled."""
    app, shown, stage, counted = loop.app, 0, None, 0
    try:
        while True:
            for phase in app.phases_entered[shown:]:
                if stage is not None:
                    stage.close()
                stage = bar(None, f"demo phase {phase.value}")
                shown += 1
            if stage is not None:
                stage.update(app.stats.processed - counted)
            counted = app.stats.processed
            await asyncio.sleep(PHASE_POLL_S)
    finally:
        if stage is not None:
            stage.close()


def demo_model(requested: str | None, config: AppConfig) -> tuple[str | None, str]:
    """The ONNX model the demo runs (None: ``sim-gt``) and the line that tells the user which, and why.

    A model asked for with ``--model`` is used or the demo fails; only the
    configured default falls back to ``sim-gt`` when its file is not there.
    """
    if requested == SIM_GT:
        return None, "perception: sim-gt (simulated detector answering from the rendered truth), as --model asked"
    if requested:
        return requested, f"perception: ONNX model {requested}"
    if not config.detector.model:
        return None, "perception: sim-gt (simulated detector answering from the rendered truth): no detector.model"
    path = configured_model(config.detector)
    if not path.is_file():
        return None, (
            f"perception: sim-gt (simulated detector answering from the rendered truth): no model at {path}; "
            "give --model MODEL.onnx for a real one"
        )
    return str(path), f"perception: ONNX model {path} (detector.model)"


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "demo",
        help="closed-loop SITL: simulated PX4, live rendered world, the full app",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", type=Path, metavar="DIR", help="output folder (default runs/demo-<timestamp>/)")
    parser.add_argument(
        "--model",
        help="ONNX detector model, or sim-gt for the simulated detector "
        "(default: detector.model, sim-gt when that file is missing)",
    )
    parser.add_argument("--world", type=Path, default=DEMO_WORLD, help="world scenario YAML")
    parser.add_argument("--profile", type=Path, default=DEMO_PROFILE, help="mission profile YAML")
    parser.add_argument(
        "--keep-video",
        action="store_true",
        default=True,
        help="write what the camera saw to video.mp4 (frame k is frame k of world/gt.txt), to "
        "track or replay offline and for the report's annotated.mp4 (the default)",
    )
    parser.add_argument(
        "--no-video",
        dest="keep_video",
        action="store_false",
        help="keep no video: the report then has no annotated.mp4",
    )
    parser.add_argument(
        "--no-report",
        dest="report",
        action="store_false",
        help="write no report.html, map.png or annotated.mp4 after the flight",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from sim.scenario import load_scenario

    try:
        profile = load_profile(args.profile)
        load_scenario(args.world)
        config = load_config(DEMO_CONFIG)
    except ConfigError as exc:
        raise CliError(str(exc)) from None
    model, perception = demo_model(args.model, config)
    out = output_folder(args.out) if args.out else create_run_folder("runs", prefix="demo")
    print(perception)
    print(f"flying profile {profile.name} in closed loop; outputs in {out}/")
    closed_loop = ClosedLoop(out, args.world, profile, config=config, model=model, keep_video=args.keep_video)
    summary = closed_loop.run(during=show_phases)
    print(format_table(summary))
    print(f"summary: {out / 'summary.json'}")
    if args.report:
        report_after_run(out)
    if summary["stop_reason"].startswith("signal"):
        print(f"stopped early by {summary['stop_reason']}: outputs are flushed and valid")
        return ExitCode.OK
    missed = missed_limits(summary)
    if missed:
        raise CheckFailed(f"demo missed its limits: {', '.join(missed)}")
    return ExitCode.OK
