"""wildlive track: run a tracker over a video, a folder of frames, a camera or a detection file.

Outputs in --out: tracks.txt (MOT rows of confident tracks), summary.json
and, with --render, annotated.mp4. Ctrl-C stops early and still writes valid
outputs for the frames done so far.

The WildLive tracker runs in the same pipeline as on the aircraft: threaded
and free-running as the pipeline config section says, or with --sync one
reproducible loop with detection inline.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import closing
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from perception.baselines import detections_by_frame, make_baseline
from perception.frames import FrameSource, SourceError, VideoWriter, open_source
from perception.motio import MotFormatError, format_mot_row, read_mot
from perception.pipeline import FrameResult, PipelineConfig, TrackingPipeline, open_pipeline_source
from perception.tracker import TrackerConfig
from perception.tracker.annotate import annotate
from perception.types import Track, Window

from autonomy.cli.detector_choice import model_or_default, open_detector
from autonomy.cli.errors import CliError
from autonomy.cli.output_folder import output_folder
from autonomy.config import load_config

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
    parser.add_argument("--model", help="ONNX model path, or sim-gt:SCENE_DIR[?miss_rate=0.1&...] (simulated detector); "
                        "default: detector.model")
    parser.add_argument("--tracker", choices=TRACKERS, default="wildlive", help="tracker (default wildlive)")
    parser.add_argument(
        "--windows", type=int, help="re-detection windows per frame: 1, 2, 4, 8, 16 or 24 (= full 4K frame)"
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
        "default: the config's pipeline section (threaded, free-running)",
    )
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    tracker_config = config.tracker
    if args.windows is not None:
        try:
            tracker_config = TrackerConfig.model_validate({**tracker_config.model_dump(), "windows_per_frame": args.windows})
        except ValidationError as exc:
            raise CliError(f"--windows {args.windows}: {exc.errors()[0]['msg']}") from None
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

    pipeline_config = config.pipeline.model_copy(update={"threaded": False}) if args.sync else config.pipeline

    run = _Run(output_folder(args.out), args, tracker_config, pipeline_config)
    try:
        if args.detections:
            run.track_detection_file(Path(args.detections))
        else:
            run.track_source()
    finally:
        run.finish()
    if not run.frames and not run.interrupted and not args.detections:
        skipped = f" ({run.decode_errors} skipped as undecodable)" if run.decode_errors else ""
        raise CliError(f"{args.source}: no frame could be decoded{skipped}")
    print(json.dumps(run.summary, indent=2))
    return 130 if run.interrupted else 0


class _Run:
    """One tracking run: the loop, its outputs and its summary."""

    def __init__(
        self, out: Path, args: argparse.Namespace, tracker_config: TrackerConfig, pipeline_config: PipelineConfig
    ) -> None:
        self.out = out
        self.args = args
        self.tracker_config = tracker_config
        self.pipeline_config = pipeline_config
        self.tracks_file = (out / "tracks.txt").open("w")
        self.writer: VideoWriter | None = None
        self.frames = 0
        self.confirmed: set[int] = set()
        self.decode_errors = 0
        self.interrupted = False
        self.started = time.perf_counter()
        self.summary: dict = {}
        self.extra: dict = {}
        self.sim_gt = False
        self.model = args.model or ""

    def track_source(self) -> None:
        wildlive = self.args.tracker == "wildlive"
        # Opened before the detector loads, so that a bad source is reported first.
        try:
            if wildlive:
                source = open_pipeline_source(self.args.source, self.pipeline_config)
            else:
                source = open_source(self.args.source)
        except SourceError as exc:
            raise CliError(str(exc)) from None
        try:
            detector = self._detector()
            if wildlive:
                self._track_wildlive(source, detector)
            else:
                self._loop(source, self._baseline_step(detector))
        finally:
            self.decode_errors = source.decode_errors
            source.close()

    def track_detection_file(self, path: Path) -> None:
        try:
            rows = read_mot(path)
        except (MotFormatError, FileNotFoundError) as exc:
            raise CliError(str(exc)) from None
        if self.args.max_frames:
            rows = rows[rows[:, 0] <= self.args.max_frames]
        baseline = make_baseline(self.args.tracker)
        progress = _Progress(int(rows[:, 0].max()) if len(rows) else 0)
        try:
            # update() runs on every frame from 1 to the last, empty frames included, as the baselines require.
            for frame, boxes in detections_by_frame(rows):
                self._write_baseline(frame, baseline.update_scored(boxes))
                self.frames += 1
                progress.show(frame, self.frames, len(self.confirmed))
        except KeyboardInterrupt:
            self.interrupted = True
        finally:
            progress.close()

    def _detector(self):
        chosen = open_detector(self.args.model, load_config(self.args.config).detector)
        self.sim_gt = chosen.sim_gt
        return chosen.detector

    def _baseline_step(self, detector) -> Callable[[int, np.ndarray], tuple[list[Track], list[Window]]]:
        baseline = make_baseline(self.args.tracker)

        def step(index: int, frame: np.ndarray) -> tuple[list[Track], list[Window]]:
            if self.sim_gt:
                detector.set_frame(index)
            detections = detector.detect_sliced(frame)
            boxes = np.array([[*d.box, d.score] for d in detections], dtype=np.float64).reshape(-1, 5)
            rows = self._write_baseline(index, baseline.update_scored(boxes))
            tracks = [
                Track(int(r[4]), tuple(r[:4]), -1, "", np.zeros((0, 2)), float(r[5]), True, 0)
                for r in rows
                if r[2] > r[0] and r[3] > r[1]
            ]
            return tracks, [Window(0, 0, frame.shape[1], frame.shape[0])]

        return step

    def _write_baseline(self, frame: int, output: np.ndarray) -> np.ndarray:
        rows = np.asarray(output, dtype=np.float64).reshape(-1, 6)
        for x1, y1, x2, y2, track_id, score in rows:
            self.confirmed.add(int(track_id))
            self.tracks_file.write(format_mot_row(frame, int(track_id), (x1, y1, x2, y2), score) + "\n")
        return rows

    def _pipeline(self, detector) -> TrackingPipeline:
        try:
            return TrackingPipeline(
                detector, self.tracker_config, self.pipeline_config, select_frame=detector.set_frame if self.sim_gt else None
            )
        except ValueError as exc:
            raise CliError(f"pipeline: {exc}") from None

    def _track_wildlive(self, source: FrameSource, detector) -> None:
        pipeline = self._pipeline(detector)
        progress = _Progress(source.frame_count)
        try:
            # closing() ends the generator, and with it the pipeline's threads, when the loop stops early.
            with closing(pipeline.run(source)) as results:
                for result in results:
                    self._write_wildlive(result)
                    self.frames += 1
                    if self.args.render:
                        self._render(result.frame.bgr(), result.tracks, result.windows, source.fps)
                    progress.show(result.index, self.frames, len(self.confirmed))
                    if self.args.max_frames is not None and self.frames >= self.args.max_frames:
                        break
        except KeyboardInterrupt:
            self.interrupted = True
            log.warning("interrupted after %d frames; writing outputs for them", self.frames)
        finally:
            progress.close()
            self._pipeline_summary(pipeline)

    def _write_wildlive(self, result: FrameResult) -> None:
        for track in result.tracks:
            if track.confident:
                self.confirmed.add(track.track_id)
                self.tracks_file.write(format_mot_row(result.index, track.track_id, track.box, track.score) + "\n")

    def _pipeline_summary(self, pipeline: TrackingPipeline) -> None:
        stats = pipeline.stats
        self.extra.update(
            pipeline="threaded" if self.pipeline_config.threaded else "sync",
            steady_fps=round(stats.steady_fps, 3),
            detection_jobs=stats.detection_jobs,
            latency_p99_ms=round(stats.latency_ms(99), 3),
        )
        if pipeline.tracker is not None:
            self.extra["coverage_period_frames"] = pipeline.tracker.coverage_period
            self.extra["blank_frames"] = pipeline.tracker.blank_frames

    def _loop(self, source: FrameSource, step) -> None:
        progress = _Progress(source.frame_count)
        try:
            for index, _, frame in _limited(source, self.args.max_frames):
                tracks, windows = step(index, frame)
                self.frames += 1
                if self.args.render:
                    self._render(frame, tracks, windows, source.fps)
                progress.show(index, self.frames, len(self.confirmed))
        except KeyboardInterrupt:
            self.interrupted = True
            log.warning("interrupted after %d frames; writing outputs for them", self.frames)
        finally:
            progress.close()

    def _render(self, frame: np.ndarray, tracks: list[Track], windows: list[Window], fps: float) -> None:
        if self.writer is None:
            self.writer = VideoWriter(self.out / "annotated.mp4", fps)
        scale = min(1.0, RENDER_MAX_WIDTH / frame.shape[1])
        self.writer.write(annotate(frame, tracks, windows, scale))

    def finish(self) -> None:
        self.tracks_file.close()
        if self.writer is not None:
            self.writer.close()
        seconds = time.perf_counter() - self.started
        self.summary = {
            "frames": self.frames,
            "seconds": round(seconds, 3),
            "fps": round(self.frames / seconds, 3) if seconds > 0 else 0.0,
            "tracks_confirmed": len(self.confirmed),
            "windows_per_frame": self.tracker_config.windows_per_frame if self.args.tracker == "wildlive" else None,
            "model": self.model or None,
            "tracker": self.args.tracker,
            "decode_errors": self.decode_errors,
            "sim_gt": self.sim_gt,
            "interrupted": self.interrupted,
            "source": str(self.args.source or self.args.detections),
            **self.extra,
        }
        (self.out / "summary.json").write_text(json.dumps(self.summary, indent=2) + "\n")


def _limited(source: FrameSource, limit: int | None) -> Iterator[tuple[int, float, np.ndarray]]:
    for count, item in enumerate(source, start=1):
        yield item
        if limit is not None and count >= limit:
            return


class _Progress:
    """A one-line progress bar on stderr, shown only when stderr is a terminal."""

    def __init__(self, total: int | None) -> None:
        self.total = total
        self.enabled = sys.stderr.isatty()
        self.started = time.perf_counter()

    def show(self, index: int, done: int, confirmed: int) -> None:
        if not self.enabled:
            return
        rate = done / max(time.perf_counter() - self.started, 1e-9)
        if self.total:
            filled = int(30 * min(index, self.total) / self.total)
            bar = f"[{'#' * filled}{'.' * (30 - filled)}] {index}/{self.total}"
        else:
            bar = f"frame {index}"
        sys.stderr.write(f"\r{bar}  {rate:5.1f} fps  {confirmed} confirmed ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
