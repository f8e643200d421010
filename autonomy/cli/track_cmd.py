"""wildlive track: run a tracker over a video, a folder of frames, a camera or a detection file.

Outputs in --out: tracks.txt (MOT rows of confident tracks), summary.json
(status ok, interrupted or failed, with error when it failed) and, with
--render, annotated.mp4. Ctrl-C stops early and still writes valid outputs
for the frames done so far.

The WildLive tracker runs in the same pipeline as on the aircraft: threaded
as the pipeline config section says (by default a detection job every 2
frames carrying both frames' windows, applied on its own frame while LK runs
beside it, whatever the machine's load), or with --sync
one loop with detection inline on every frame. The baselines run that loop
too, detecting the whole frame on every frame.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path


from perception.baselines import baseline_factory, make_baseline, run_on_detection_rows
from perception.configuration import ConfigError
from perception.detector import DetectorConfig, DetectorError
from perception.frames import FrameSource, SourceError, VideoWriter
from perception.motio import MotFormatError, read_mot, write_mot
from perception.pipeline import FrameResult, PipelineConfig, TrackingPipeline, TrackingRun, open_pipeline_source
from perception.tracker import TrackerConfig, WildLiveTracker
from perception.tracker.annotate import annotate

from autonomy.cli.detector_choice import model_or_default, open_detector
from autonomy.cli.errors import CliError, os_error_line
from autonomy.cli.output_folder import output_folder
from autonomy.cli.progress import bar
from autonomy.config import load_config, override

log = logging.getLogger(__name__)

TRACKERS = ("wildlive", "sort", "bytetrack", "ocsort")
RENDER_MAX_WIDTH = 1920


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "track",
        help="track animals in a video, frame folder, camera or detection file",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "source", nargs="?", help="video file (mp4/mov/mkv), folder of frames, camera index or RTSP URL"
    )
    parser.add_argument(
        "--model",
        help="ONNX model path, or sim-gt:SCENE_DIR[?miss_rate=0.1&...] (simulated detector); default: detector.model",
    )
    parser.add_argument("--tracker", choices=TRACKERS, default="wildlive", help="tracker (default wildlive)")
    parser.add_argument(
        "--windows",
        type=float,
        help="re-detection windows per frame, on average: 0.5, 1, 2, 4 ... 24 (= full 4K frame); "
        "default: tracker.windows_per_frame (0.5 from HD up to below 4K, else 1)",
    )
    parser.add_argument("--out", default="runs/track", help="output folder (default runs/track)")
    parser.add_argument("--render", action="store_true", help="also write annotated.mp4")
    parser.add_argument("--detections", help="MOT detection file to feed a baseline tracker instead of a detector")
    parser.add_argument("--config", help="configuration YAML (default: built-in defaults)")
    parser.add_argument("--max-frames", type=int, help="stop after this many frames")
    parser.add_argument(
        "--sync",
        action="store_true",
        help="wildlive: synchronous pipeline, detection inline on every frame (reproducible); "
        "default: the config's pipeline section (threaded, a job every 2 frames)",
    )
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    if args.max_frames is not None and args.max_frames < 1:
        raise CliError(f"--max-frames must be >= 1, got {args.max_frames}")
    if args.detections:
        if args.tracker == "wildlive":
            raise CliError("--detections feeds a baseline: use --tracker sort, bytetrack or ocsort")
        if args.model:
            raise CliError("--detections and --model are alternatives; give one")
    elif not args.source:
        raise CliError("give SOURCE (or --detections DET.txt with a baseline tracker)")
    else:
        args.model = model_or_default(args.model, config.detector)

    if args.windows is not None:
        config = override(config, {"tracker.windows_per_frame": args.windows}, source=f"--windows {args.windows:g}")
    # The baselines take no late detections: they always run the synchronous loop.
    if args.sync or args.tracker != "wildlive":
        config = override(config, {"pipeline.threaded": False}, source="--sync")
    pipeline_config = config.pipeline

    run = _Run(output_folder(args.out), args, config.tracker)
    try:
        if args.detections:
            run.track_detection_file(Path(args.detections))
        else:
            run.track_source(pipeline_config, config.detector)
            if not run.frames and not run.interrupted:
                skipped = f" ({run.decode_errors} skipped as undecodable)" if run.decode_errors else ""
                raise CliError(f"{args.source}: no frame could be decoded{skipped}")
    except KeyboardInterrupt:
        run.interrupted = True
        raise
    except Exception as exc:
        run.error = _error_line(exc)
        raise
    finally:
        run.finish()
    print(json.dumps(run.summary, indent=2))
    return 130 if run.interrupted else 0


class _Run:
    """One tracking run: its outputs and its summary."""

    def __init__(self, out: Path, args: argparse.Namespace, tracker_config: TrackerConfig) -> None:
        self.out = out
        self.args = args
        self.tracker_config = tracker_config
        # The configured rate until the tracker, which knows the frame size, resolves an empty one.
        self.windows_per_frame = tracker_config.windows_per_frame
        self.tracks_file = (out / "tracks.txt").open("w")
        self.writer: VideoWriter | None = None
        self.frames = 0
        self.confirmed: set[int] = set()
        self.decode_errors = 0
        self.interrupted = False
        self.error: str | None = None
        self.started = time.perf_counter()
        self.summary: dict = {}
        self.extra: dict = {}
        self.sim_gt = False
        self.model = args.model or ""

    def track_source(self, pipeline_config: PipelineConfig, detector_config: DetectorConfig) -> None:
        # Opened before the detector loads, so that a bad source is reported first.
        try:
            source = open_pipeline_source(self.args.source, pipeline_config)
        except SourceError as exc:
            raise CliError(str(exc)) from None
        try:
            chosen = open_detector(self.args.model, detector_config)
            self.sim_gt = chosen.sim_gt
            tracker = None if self.args.tracker == "wildlive" else baseline_factory(self.args.tracker)
            try:
                pipeline = TrackingPipeline(chosen.detector, self.tracker_config, pipeline_config, make_tracker=tracker)
            except ValueError as exc:
                raise CliError(f"pipeline: {exc}") from None
            self._track(pipeline, source)
        finally:
            self.decode_errors = source.decode_errors
            source.close()

    def _track(self, pipeline: TrackingPipeline, source: FrameSource) -> None:
        with bar(source.frame_count, "track", say_empty=False) as progress:

            def on_frame(result: FrameResult) -> None:
                if self.args.render:
                    self._render(result, source.fps)
                progress.set_postfix(confirmed=len(run.confirmed), refresh=False)
                progress.update()

            run = TrackingRun(mot=self.tracks_file, on_frame=on_frame)
            try:
                pipeline.track(source, run, self.args.max_frames)
            except DetectorError as exc:
                raise CliError(f"{self.model}: {exc}") from None
            finally:
                self.frames, self.confirmed, self.interrupted = run.frames, run.confirmed, run.interrupted
                self._pipeline_summary(pipeline)
        if run.interrupted:
            log.warning("interrupted after %d frames; writing outputs for them", run.frames)

    def track_detection_file(self, path: Path) -> None:
        try:
            rows = read_mot(path)
        except (MotFormatError, FileNotFoundError) as exc:
            raise CliError(str(exc)) from None
        if self.args.max_frames:
            rows = rows[rows[:, 0] <= self.args.max_frames]
        tracked = run_on_detection_rows(make_baseline(self.args.tracker), rows)
        write_mot(self.tracks_file, tracked)
        self.frames = int(rows[:, 0].max()) if len(rows) else 0
        self.confirmed = set(tracked[:, 1].astype(int))

    def _pipeline_summary(self, pipeline: TrackingPipeline) -> None:
        stats = pipeline.stats
        self.extra.update(
            pipeline="threaded" if pipeline.config.threaded else "sync",
            steady_fps=round(stats.steady_fps, 3),
            detection_jobs=stats.detection_jobs,
            latency_p99_ms=round(stats.latency_ms(99), 3),
        )
        if isinstance(pipeline.tracker, WildLiveTracker):
            self.extra["coverage_period_frames"] = pipeline.tracker.coverage_period
            self.windows_per_frame = pipeline.tracker.windows_per_frame
            self.extra["blank_frames"] = pipeline.tracker.blank_frames

    def _render(self, result: FrameResult, fps: float) -> None:
        if self.writer is None:
            self.writer = VideoWriter(self.out / "annotated.mp4", fps)
        frame = result.frame.bgr()
        scale = min(1.0, RENDER_MAX_WIDTH / frame.shape[1])
        self.writer.write(annotate(frame, result.tracks, result.windows, scale, result.index, result.seconds))

    def finish(self) -> None:
        self.tracks_file.close()
        if self.writer is not None:
            self.writer.close()
        seconds = time.perf_counter() - self.started
        status = "interrupted" if self.interrupted else "failed" if self.error is not None else "ok"
        self.summary = {
            "status": status,
            **({"error": self.error} if self.error is not None else {}),
            "frames": self.frames,
            "seconds": round(seconds, 3),
            "fps": round(self.frames / seconds, 3) if seconds > 0 else 0.0,
            "tracks_confirmed": len(self.confirmed),
            "windows_per_frame": self.windows_per_frame if self.args.tracker == "wildlive" else None,
            "model": self.model or None,
            "tracker": self.args.tracker,
            "decode_errors": self.decode_errors,
            "sim_gt": self.sim_gt,
            "interrupted": self.interrupted,
            "source": str(self.args.source or self.args.detections),
            **self.extra,
        }
        (self.out / "summary.json").write_text(json.dumps(self.summary, indent=2) + "\n")


def _error_line(exc: Exception) -> str:
    """What went wrong, in one line: a CLI error's own words, otherwise the exception's type and message."""
    text = os_error_line(exc) if isinstance(exc, OSError) else str(exc)
    if not isinstance(exc, (CliError, ConfigError, OSError)):
        text = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    return text.strip().splitlines()[0] if text.strip() else type(exc).__name__
